"""A log's sessions as messages in a sink, one event at a time: what an export and a live
recording share, so that both write the same messages for the same log lines."""

from __future__ import annotations

from typing import Any, Callable

from .messages import SessionConverter
from ..events import PICTURE, SESSION_END, SESSION_START, STEP_END

__all__ = ["Recording", "PICTURES_LOGGED", "PICTURES_SIZES_ONLY"]

PICTURES_LOGGED = "the question pictures as logged (picture events)"
PICTURES_SIZES_ONLY = ("the log holds no question pictures (run with --pictures to log them): the marks are "
                       "drawn on a blank surface of the picture's size")


class Recording:
    """Feeds events to a :class:`~.messages.SessionConverter` per session and writes what they
    give to ``sink`` (an MCAP or rosbag2 sink). Call :meth:`begin` with a session's place in the
    log before its first event, :meth:`feed` with each event, :meth:`finish` once at the end."""

    def __init__(self, sink: Any, log: str, robot_loader: Callable[[str], Any] | None = None,
                 warn: Callable[[str], None] | None = None):
        self.sink = sink
        self.log = log
        self._robot_loader = robot_loader
        self._warn = warn
        self._converter: SessionConverter | None = None
        self.sessions: dict[int, dict[str, Any]] = {}
        self.pictures = False
        self.messages = 0

    def begin(self, index: int) -> None:
        self._converter = SessionConverter(index, self._robot_loader, self._warn)
        self.sessions[index] = {"run_id": "", "steps": 0, "finished": False}

    def feed(self, event: dict[str, Any]) -> None:
        if self._converter is None:
            self.begin(1)
        converter = self._converter
        summary = self.sessions[converter.session]
        kind = event.get("event")
        if kind == SESSION_START.name:
            summary.update(domain=event.get("domain", ""), policy=event.get("policy", ""), seed=event.get("seed", ""))
        elif kind == STEP_END.name:
            summary["steps"] += 1
        elif kind == SESSION_END.name:
            summary["finished"] = True
        elif kind == PICTURE.name:
            self.pictures = True
        for message in converter.feed(event):
            self.sink.write(message)
            self.messages += 1
        summary["run_id"] = converter.run_id

    def metadata(self) -> dict[str, dict[str, str]]:
        """What the file says of itself: its log, whether it holds the pictures, and per session
        its run id, domain, policy, seed, finished steps and whether it finished."""
        out = {"empc": {"log": self.log, "sessions": ",".join(str(i) for i in self.sessions),
                        "unfinished_sessions": ",".join(str(i) for i, s in self.sessions.items() if not s["finished"]),
                        "pictures": PICTURES_LOGGED if self.pictures else PICTURES_SIZES_ONLY}}
        for index, summary in self.sessions.items():
            out[f"empc.session.{index}"] = {key: str(value).lower() if isinstance(value, bool) else str(value)
                                            for key, value in summary.items()}
        return out

    def finish(self) -> None:
        self.sink.finish(self.metadata())
