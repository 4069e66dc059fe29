"""A session log read back: its sessions, each event with the line it came from; an attempt's
logged joint trajectory (:class:`Trajectory`), as the export and the monitor both read it.

The JSON Lines log (``empc run --log``, :class:`~empc_core.observers.JsonlLog`) is the crash-safe
record: a kill can cut its last line, and a session cut short has no ``session_end``. Both are
exported as far as they go, with a warning naming the file and the line; a file without a
single event is an error (an export of nothing would look like a file that is fine).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from .errors import ConfigError
from .events import SESSION_END, SESSION_START, STEP_END

__all__ = ["LoggedSession", "read_log", "parse_line", "NOT_JSON", "log_bytes", "log_rows", "Trajectory"]

NOT_JSON = "not a complete JSON event"
"""What :func:`parse_line` says of a line that is not JSON (e.g. the last one, cut by a kill)."""


@dataclass
class LoggedSession:
    """One session of a log: its events (each a dict as logged) and their line numbers (from 1).

    Attributes:
        index: the session's place in the log, from 1 (as ``empc replay --session`` counts).
        finished: whether it ends with its ``session_end``.
    """

    index: int
    events: list[dict[str, Any]] = field(default_factory=list)
    lines: list[int] = field(default_factory=list)

    @property
    def finished(self) -> bool:
        return bool(self.events) and self.events[-1].get("event") == SESSION_END.name

    @property
    def run_id(self) -> str:
        return str(self.events[0].get("run_id", "")) if self.events else ""


def parse_line(raw: bytes) -> dict[str, Any] | str:
    """One log line as its event, or why it is not one (a sentence)."""
    try:
        event = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return NOT_JSON
    if not isinstance(event, dict) or not isinstance(event.get("event"), str):
        return 'not an event (a JSON object with an "event" key)'
    return event


def log_bytes(path: str | Path, give: str = "a JSON Lines session log (empc run --log)") -> tuple[Path, bytes]:
    """The log file at ``path`` and its bytes; :class:`~empc_core.errors.ConfigError` naming the
    file when it cannot be read (a folder: ``give`` says what to give instead)."""
    p = Path(path)
    try:
        return p, p.read_bytes()
    except IsADirectoryError:
        raise ConfigError(f"{p}: is a directory; give {give}") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc.strerror}") from None


def log_rows(raw: bytes) -> Iterator[tuple[int, dict[str, Any] | str]]:
    """Each non-blank line of a log's bytes: its number (from 1) and its event, or why it is not
    one (:func:`parse_line`)."""
    for number, row in enumerate(raw.split(b"\n"), 1):
        if row.strip():
            yield number, parse_line(row)


def read_log(path: str | Path, warn: Callable[[str], None] | None = None) -> list[LoggedSession]:
    """The sessions of the log at ``path``, in file order.

    A line that is not an event is skipped with a warning naming it (the last line cut by a
    kill says so); so is an event without its wall-clock ``logged_at`` (it takes the time of the
    event before it). A session without ``session_end`` is kept, with a warning naming the line
    it stops at. Raises :class:`~empc_core.errors.ConfigError` when the file cannot be read or
    holds no event."""
    warn = warn or (lambda text: print(f"warning: {text}", file=sys.stderr))
    p, raw = log_bytes(path)
    last = max((i for i, row in enumerate(raw.split(b"\n"), 1) if row.strip()), default=0)
    sessions: list[LoggedSession] = []
    skipped = 0
    previous_time: float | None = None
    for number, event in log_rows(raw):
        if isinstance(event, str):
            skipped += 1
            cut = number == last and not raw.endswith(b"\n")
            warn(f"{p}:{number}: {event}" + (" (the last line, cut short by a kill or a full disk?)" if cut else "")
                 + "; skipped")
            continue
        stamp = event.get("logged_at")
        if not isinstance(stamp, (int, float)) or isinstance(stamp, bool) or stamp != stamp or stamp < 0:
            if previous_time is None:
                raise ConfigError(f"{p}:{number}: logged_at: {stamp!r} is not a wall-clock time (seconds since the "
                                  "epoch, ≥ 0), and no event before it has one; a log written by empc run --log "
                                  "stamps every event")
            warn(f"{p}:{number}: logged_at: {stamp!r} is not a wall-clock time (seconds since the epoch); "
                 f"the event takes the time of the one before it")
            event = {**event, "logged_at": previous_time}
        previous_time = float(event["logged_at"])
        if event["event"] == SESSION_START.name or not sessions:
            sessions.append(LoggedSession(len(sessions) + 1))
        sessions[-1].events.append(event)
        sessions[-1].lines.append(number)
    if not sessions:
        what = "is empty" if not raw.strip() else f"has {skipped} line(s) and none of them is an event"
        raise ConfigError(f"{p}: {what}: there is nothing to export (no file written)")
    for session in sessions:
        if not session.finished:
            steps = [e["t"] for e in session.events if e["event"] == STEP_END.name]
            warn(f"{p}:{session.lines[-1]}: session {session.index} (from line {session.lines[0]}) is unfinished: "
                 f"it stops here, after step {steps[-1] if steps else 0}, without its session_end (the run did "
                 "not finish); it is exported as far as it goes and marked unfinished")
        if session.events[0]["event"] != SESSION_START.name:
            warn(f"{p}:{session.lines[0]}: session {session.index} has no session_start (the log's start is "
                 "missing); it is exported without the session's settings")
    return sessions


@dataclass(frozen=True)
class Trajectory:
    """A joint trajectory carried by an ``attempt`` event's ``info["trajectory"]``.

    Attributes:
        times: (K,) strictly increasing knot times [s].
        positions: (K, n) joint positions [rad] at the knots.
    """

    times: np.ndarray
    positions: np.ndarray

    @classmethod
    def from_info(cls, info: Any) -> "Trajectory | None":
        """The trajectory in ``info`` (``{"times": [...], "positions": [[...], ...]}``), or None
        when there is none or it is malformed (a monitor never fails on a domain's payload)."""
        if not isinstance(info, dict) or not isinstance(info.get("trajectory"), dict):
            return None
        spec = info["trajectory"]
        try:
            times = np.asarray(spec["times"], dtype=float).reshape(-1)
            positions = np.asarray(spec["positions"], dtype=float)
        except (KeyError, TypeError, ValueError):
            return None
        if positions.ndim != 2 or len(times) != len(positions) or len(times) == 0:
            return None
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(positions))) or np.any(np.diff(times) <= 0):
            return None
        return cls(times - times[0], positions)

    @property
    def dof(self) -> int:
        """Joints per knot."""
        return int(self.positions.shape[1])

    @property
    def duration(self) -> float:
        """Length of the trajectory [s]."""
        return float(self.times[-1])

    def at(self, elapsed: float) -> np.ndarray:
        """Joint positions (n,) [rad] ``elapsed`` seconds in, linear between knots and held at
        either end."""
        return np.array([np.interp(elapsed, self.times, self.positions[:, j]) for j in range(self.positions.shape[1])])
