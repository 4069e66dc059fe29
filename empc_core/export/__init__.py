"""Session logs in the formats robotics labs already look at: MCAP for Foxglove and rosbag2.

* :mod:`.log` — the JSON Lines log read back, each event with its line; bad lines named.
* :mod:`.messages` — events to timed, format-neutral messages (numbers, joints, frames, pictures).
* :mod:`.schemas` — the JSON Schemas of the MCAP channels.
* :mod:`.mcap_out`, :mod:`.rosbag2_out` — the two writers (optional extras ``export``, ``rosbag2``).
* :mod:`.recording` — what an export and a live recording share.
* :mod:`.export` — ``empc export``; :mod:`.live` — ``empc run --mcap``.
* :mod:`.pictures` — the question pictures in the log (``empc run --pictures``).
"""

from .export import FORMATS, export_log
from .live import LiveRecorder
from ..logged import LoggedSession, read_log
from .messages import Message, SessionConverter
from .pictures import PictureLog

__all__ = ["FORMATS", "export_log", "LiveRecorder", "LoggedSession", "read_log", "Message", "SessionConverter",
           "PictureLog"]
