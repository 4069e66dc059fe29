"""Built-in observers: an append-only JSON Lines log and a per-step table on the terminal."""

from __future__ import annotations

import json
import os
import sys
import time
import uuid
from pathlib import Path
from typing import Any, Callable, TextIO

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from .events import ATTEMPT, DECISION, G_DES_CHANGE, MOTION_STOPPED, PLAN_REVISION, SESSION_START, STEP_END

from .errors import ConfigError, EmpcError

__all__ = ["JsonlLogOptions", "JsonlLog", "StepTable", "to_json"]


def _default(obj: Any):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (set, frozenset, tuple)):
        return list(obj)
    return str(obj)


def to_json(event: dict[str, Any]) -> str:
    """One event as a compact JSON line (numpy values converted)."""
    return json.dumps(event, default=_default, ensure_ascii=False)


class JsonlLogOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    path: Path = Field(description="file the session is appended to, one JSON event per line")


class JsonlLog:
    """Appends each event as one line and flushes and syncs it at once, so a crash loses nothing
    that happened before it and a reader can follow the file live. Each line carries the run's
    ``run_id`` and its ``logged_at`` time; appending to a log whose last line was cut starts on a
    new line.

    ``listeners`` are called with each line (without its newline) once it is synced: a live
    recorder built from the log's own lines holds exactly what the log holds (``empc run
    --mcap``, :mod:`empc_core.export`)."""

    def __init__(self, options: JsonlLogOptions):
        path = Path(options.path)
        if path.parent and not path.parent.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_dir():
            raise ConfigError(f"{path}: is a directory; --log takes a file to append the session to")
        try:
            self._fh = open(path, "a+b")
        except OSError as exc:
            raise ConfigError(f"{path}: cannot open the log to append to it: {exc.strerror}") from None
        self._fh.seek(0, os.SEEK_END)
        if self._fh.tell() > 0:  # a log cut mid-line (power loss, a full disk): start on a line of its own
            self._fh.seek(-1, os.SEEK_END)
            last = self._fh.read(1)
            self._fh.seek(0, os.SEEK_END)
            if last != b"\n":
                self._fh.write(b"\n")
        self.run_id = ""
        self.path = path
        self._failed = False
        self.listeners: list[Callable[[str], None]] = []

    def on_event(self, event: dict[str, Any]) -> None:
        """Append ``event`` with the run's id (new at every ``session_start``) and the time it
        was written (``logged_at``, seconds since the epoch)."""
        if event.get("event") == SESSION_START.name or not self.run_id:
            self.run_id = uuid.uuid4().hex[:12]
        line = to_json({**event, "run_id": self.run_id, "logged_at": round(time.time(), 3)})
        try:
            self._fh.write((line + "\n").encode("utf-8"))
            self._fh.flush()
            os.fsync(self._fh.fileno())
        except OSError as exc:
            self._failed = True
            raise EmpcError(f"{self.path}: cannot write the log: {exc.strerror}; the run stopped here, and every "
                            "line before this one is complete") from None
        for listener in self.listeners:
            listener(line)

    def close(self) -> None:
        try:
            self._fh.close()
        except OSError:
            if not self._failed:  # a failure already reported needs no second report
                raise


def _fit(text: str, width: int) -> str:
    """``text`` in exactly ``width`` columns: padded, or cut with an ellipsis."""
    text = str(text)
    return f"{text:<{width}}" if len(text) <= width else text[: width - 1] + "…"


class StepTable:
    """Prints one row per attempt and per step as the run goes."""

    HEADER = f"{'t':>3} {'try':>3} {'skill':<10} {'conf':>5} {'query':<14} {'forced':<6} {'ok':<3} {'g_t':>6} {'g_des':>5} {'w_t':>6} {'tau_w':>5}"

    def __init__(self, options: Any = None, stream: TextIO | None = None):
        self.stream = stream or sys.stdout
        self._pending: dict[str, Any] = {}

    def on_event(self, event: dict[str, Any]) -> None:
        kind = event["event"]
        if kind == SESSION_START.name:
            print(f"domain {event['domain']}, policy {event['policy']}, T={event['T']}, "
                  f"g_des={event['g_des']}, tau_w={event['tau_w']}", file=self.stream)
            print(self.HEADER, file=self.stream)
        elif kind == DECISION.name:
            self._pending = event
        elif kind == ATTEMPT.name:
            d = self._pending
            print(f"{event['t']:>3} {event['attempt']:>3} {_fit(event['skill'], 10)} {d.get('confidence', float('nan')):>5.2f} "
                  f"{_fit(d.get('query') or '-', 14)} {'yes' if d.get('forced') else 'no':<6} "
                  f"{'yes' if event['success'] else 'no':<3}"
                  + (f"  ({event['reason']})" if event.get("reason") else ""), file=self.stream)
        elif kind == MOTION_STOPPED.name:
            print(f"{event['t']:>3} {event['attempt']:>3} {_fit(event['skill'], 10)} motion stopped by the "
                  f"{event.get('source', '?')} after {float(event.get('played_s', 0.0)):.1f} s; held, done again after "
                  "Continue" + (f"  ({event['reason']})" if event.get("reason") else ""), file=self.stream)
        elif kind == STEP_END.name:
            print(f"{'':>3} {'':>3} {'step end':<10} {'':>5} {'':<14} {'':<6} {'':<3} {event['engagement']:>6.3f} "
                  f"{event['g_des']:>5.2f} {event['workload']:>6.3f} {event['tau_w']:>5.2f}", file=self.stream)
        elif kind == G_DES_CHANGE.name:
            print(f"{event['t']:>3}     g_des -> {event['g_des']} ({event['source']})", file=self.stream)
        elif kind == PLAN_REVISION.name:
            rest = ", ".join(event.get("targets", [])[int(event["t"]):int(event["t"]) + 3])
            print(f"{event['t']:>3}     plan revised ({event.get('reason') or event['query']})"
                  + (f"; next: {rest}" if rest else ""), file=self.stream)

    def close(self) -> None:
        self.stream.flush()
