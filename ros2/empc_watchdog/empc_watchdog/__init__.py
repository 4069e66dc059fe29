"""empc's robot-side watchdog: stops the arm when the run's heartbeat falls silent.

``params`` and ``logic`` are plain Python (no ROS import), tested without ROS and run by empc's
fake robot; ``node`` is the thin rclpy layer a lab runs (``ros2 launch empc_watchdog
empc_watchdog.launch.py``). See empc's docs/robots.md.
"""

from .logic import CancelCode, CancelRequest, GoalStatus, Note, SwitchRequest, Watchdog
from .params import WatchdogParams, describe

__all__ = ["Watchdog", "WatchdogParams", "describe", "CancelRequest", "SwitchRequest", "Note", "GoalStatus",
           "CancelCode"]

__version__ = "0.1.0"
