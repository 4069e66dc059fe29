"""``empc run … --log LOG --mcap FILE``: the MCAP recording written while the run goes.

The recorder listens to the JSON Lines log (:attr:`~empc_core.observers.JsonlLog.listeners`)
and converts each line once the log has synced it, so the recording holds exactly what the
log holds, with the same times. It finishes a chunk and syncs the file at the end of every
step. MCAP's index and summary are written only when the file is closed: a recording whose
run was killed has every step before the kill in its chunks but no summary, and
``empc export LOG --to FILE --force`` rebuilds the whole file from the log, which is the
crash-safe record. A recording that cannot be written (a full disk) stops with a warning; the
run and its log go on.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any, Callable, TextIO

from ..errors import ConfigError
from ..logged import read_log
from .recording import Recording
from ..events import SESSION_END, SESSION_START, STEP_END

__all__ = ["LiveRecorder"]


class LiveRecorder:
    """Records the log's lines into the MCAP file ``path`` (new; it must not exist).

    It is also an observer (its :meth:`on_event` does nothing: it follows the log's lines),
    so that the session closes it with its other observers."""

    def __init__(self, path: str | Path, log: Any, robot_loader: Callable[[str], Any] | None = None,
                 stream: TextIO | None = None):
        from .mcap_out import McapSink

        self.path = Path(path)
        self._stream = stream or sys.stderr
        if self.path.exists():
            raise ConfigError(f"--mcap {self.path}: exists; remove it or give another file (empc export rebuilds "
                              "any recording from its log)")
        self._sessions = self._sessions_in(Path(log.path))
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "xb")
        except OSError as exc:
            raise ConfigError(f"--mcap {self.path}: cannot create the recording: {exc.strerror}") from None
        self.recording = Recording(McapSink(self._fh), str(log.path), robot_loader, self._note)
        self._failed = False
        self._closed = False
        log.listeners.append(self.on_line)

    @staticmethod
    def _sessions_in(path: Path) -> int:
        """How many sessions the log holds before this run (the run's session is the next)."""
        if not path.is_file() or path.stat().st_size == 0:
            return 0
        try:
            return len(read_log(path, warn=lambda text: None))
        except ConfigError:
            return 0

    def _note(self, text: str) -> None:
        print(f"warning: --mcap {self.path}: {text}", file=self._stream)

    def on_line(self, line: str) -> None:
        """Record one line the log has written (the log's listener)."""
        if self._failed or self._closed:
            return
        try:
            event = json.loads(line)
            if event.get("event") == SESSION_START.name or not self.recording.sessions:
                self._sessions += 1
                self.recording.begin(self._sessions)
            self.recording.feed(event)
            if event.get("event") in (STEP_END.name, SESSION_END.name):
                self.recording.sink.flush()
                self._fh.flush()
                os.fsync(self._fh.fileno())
        except Exception as exc:  # the recording is a copy: the run and its log go on
            self._failed = True
            self._note(f"the recording stopped: {type(exc).__name__}: {exc}; the log is complete, and "
                       f"`empc export {self.recording.log} --to {self.path} --force` rebuilds it")

    def on_event(self, event: dict[str, Any]) -> None:
        pass

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            if not self._failed:
                self.recording.finish()
        except Exception as exc:
            self._note(f"cannot finish the recording: {type(exc).__name__}: {exc}; rebuild it with "
                       f"`empc export {self.recording.log} --to {self.path} --force`")
        finally:
            self._fh.close()
