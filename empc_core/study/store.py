"""One participant's folder: everything written as it happens, nothing ever overwritten.

``DIR/ID/``:

* ``participant.json`` — the pseudonymous ID, the enrolment number, the assigned order and
  between-subject level, the study file's SHA-256 (written once, atomically);
* ``protocol.jsonl`` — append-only, one JSON event a line, each synced to disk: every part's
  start and end, every answer as it is given (item, value, response time, wall-clock time),
  every Stop and Continue;
* ``calibration.json``, ``questionnaire-K-CONDITION-NAME.json``, ``post-NAME.json`` — each
  part's answers once the part is complete (atomically);
* ``run-K-CONDITION.jsonl`` — the session log of the K-th condition (append-only; a resumed
  run appends to it).

``DIR/enrolment.jsonl`` numbers the participants in the order they first start (append-only,
under a lock).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import re
import time
from pathlib import Path
from typing import Any

from ..atomic import write_text_atomic
from ..errors import ConfigError
from ..observers import JsonlLog, JsonlLogOptions

__all__ = ["ParticipantStore", "enrol", "read_events", "study_digest", "check_participant_id"]

_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,31}$")


def check_participant_id(pid: str) -> str:
    """A pseudonymous participant ID: 1–32 letters, digits, ``_`` or ``-`` (e.g. ``P07``)."""
    if not _ID.match(pid or ""):
        raise ConfigError(f"--participant {pid!r}: give a pseudonymous ID of 1 to 32 letters, digits, _ or - "
                          "(e.g. P07); never a name or anything else that identifies the person")
    return pid


def study_digest(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_events(path: Path) -> list[dict[str, Any]]:
    """The complete JSON events of an append-only file (a line cut by a crash is skipped)."""
    if not path.exists():
        return []
    events = []
    for line in path.read_bytes().split(b"\n"):
        if not line.strip():
            continue
        try:
            event = json.loads(line)
        except (UnicodeDecodeError, json.JSONDecodeError):
            continue
        if isinstance(event, dict) and "event" in event:
            events.append(event)
    return events


def enrol(out: Path, pid: str, index: int | None = None) -> int:
    """``pid``'s enrolment number (0, 1, …): the one given before, or the next free one
    (``index``: this one, for simulated participants, whose number is their name's)."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "enrolment.jsonl"
    with open(out / ".enrolment.lock", "a+b") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        events = read_events(path)
        for event in events:
            if event.get("participant") == pid:
                return int(event["index"])
        taken = {int(e["index"]): e.get("participant") for e in events}
        if index is None:
            index = max(taken, default=-1) + 1
        elif index in taken:
            raise ConfigError(f"{path}: number {index} is {taken[index]!r}'s; simulated participants need a folder "
                              "of their own (give another --out)")
        log = JsonlLog(JsonlLogOptions(path=path))
        try:
            log.on_event({"event": "enrolled", "participant": pid, "index": index})
        finally:
            log.close()
        return index


class ParticipantStore:
    """The folder of participant ``pid`` under ``out``."""

    def __init__(self, out: Path, pid: str):
        self.pid = check_participant_id(pid)
        self.root = Path(out) / pid
        self.root.mkdir(parents=True, exist_ok=True)
        self._log: JsonlLog | None = None

    # -- the protocol log --------------------------------------------------------------------

    @property
    def protocol_path(self) -> Path:
        return self.root / "protocol.jsonl"

    def events(self) -> list[dict[str, Any]]:
        return read_events(self.protocol_path)

    def log(self, event: dict[str, Any]) -> None:
        """Append ``event`` (with ``at``, wall-clock seconds since the epoch) and sync it."""
        if self._log is None:
            self._log = JsonlLog(JsonlLogOptions(path=self.protocol_path))
        self._log.on_event({**event, "at": round(time.time(), 3)})

    def done_parts(self) -> set[str]:
        return {e["part"] for e in self.events() if e.get("event") == "part_done"}

    def answers(self, part: str) -> dict[str, dict[str, Any]]:
        """The answers given so far in ``part``, by item id (the last one counts)."""
        return {e["item"]: e for e in self.events() if e.get("event") == "answer" and e.get("part") == part}

    def close(self) -> None:
        if self._log is not None:
            self._log.close()
            self._log = None

    # -- files -----------------------------------------------------------------------------

    def write_json(self, name: str, data: Any) -> Path:
        """Write ``name`` once, atomically; a file already there is never overwritten."""
        path = self.root / name
        if path.exists():
            raise ConfigError(f"{path}: already written; a completed part is never overwritten")
        write_text_atomic(path, json.dumps(data, indent=2, ensure_ascii=False) + "\n")
        return path

    def read_json(self, name: str) -> Any:
        path = self.root / name
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            raise ConfigError(f"{path}: cannot read it ({exc}); it was written atomically, so something else "
                              "changed it") from None

    def file(self, name: str) -> Path:
        return self.root / name


