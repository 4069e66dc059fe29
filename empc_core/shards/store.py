"""``OUT/.shards/``: every finished shard as ``<name>.json``, and ``RUN.json`` saying which
command's shards they are.

Each file is written atomically (complete or absent), so a command killed at any moment leaves
only whole shards. A shard file holds its rollouts' rows as JSON numbers, which read back to the
very same floats.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from ..atomic import write_text_atomic
from .units import FORMAT, Shard, canonical_json

__all__ = ["SHARDS_DIR", "RUN_FILE", "ShardStore"]

SHARDS_DIR = ".shards"
RUN_FILE = "RUN.json"


class ShardStore:
    """The shards of one command in ``out/.shards``.

    Attributes:
        folder: ``out/.shards``.
        identity: hex digest of the command's kind and its shards' names, in order.
        command: the command as people read it, e.g. ``empc sweep grid.yaml --rollouts 4``.
    """

    def __init__(self, out: str | Path, kind: str, shards: Sequence[Shard], command: str):
        self.folder = Path(out) / SHARDS_DIR
        self.command = command
        self.identity = hashlib.sha256(canonical_json([FORMAT, kind, [s.name for s in shards]]).encode()).hexdigest()
        self._kind = kind
        self._count = len(shards)

    def open(self, fresh: bool = False) -> str:
        """Keep the folder's shards if they are of this very command, else empty it; returns
        what was done, in a sentence (empty when there was nothing there)."""
        previous = self._previous()
        has_files = self.folder.is_dir() and any(self.folder.iterdir())
        note = ""
        if fresh and has_files:
            note = f"{self.folder}: starting afresh (--fresh): its shards are removed"
        elif previous is not None and previous.get("identity") != self.identity:
            note = (f"{self.folder}: the shards there are of another configuration "
                    f"(`{previous.get('command', '?')}`, begun {previous.get('started', '?')}); starting afresh")
        elif previous is None and has_files:
            note = f"{self.folder}: holds no {RUN_FILE} (not shards of an empc command); starting afresh"
        if note:
            shutil.rmtree(self.folder)
        if note or previous is None:
            write_text_atomic(self.folder / RUN_FILE, json.dumps(
                {"format": FORMAT, "kind": self._kind, "command": self.command, "identity": self.identity,
                 "shards": self._count, "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}, indent=2) + "\n")
        return note

    def _previous(self) -> dict | None:
        try:
            data = json.loads((self.folder / RUN_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        return data if isinstance(data, dict) else None

    def path(self, shard: Shard) -> Path:
        return self.folder / f"{shard.name}.json"

    def load(self, shard: Shard) -> list[np.ndarray] | None:
        """The stored rows of ``shard`` (one array per unit), or ``None`` when it is not there
        or does not match the shard (then it is run again)."""
        try:
            data = json.loads(self.path(shard).read_text(encoding="utf-8"))
            rows = [np.asarray(r, dtype=float) for r in data["rows"]]
        except (OSError, ValueError, KeyError, TypeError):
            return None
        if data.get("name") != shard.name or len(rows) != len(shard.units) or any(
                r.ndim != 2 or r.shape[0] != u.rollouts for r, u in zip(rows, shard.units)):
            return None
        return rows

    def save(self, shard: Shard, rows: list[np.ndarray]) -> None:
        units = [{"condition": u.condition, "start": u.start, "stop": u.stop} for u in shard.units]
        write_text_atomic(self.path(shard), json.dumps(
            {"name": shard.name, "units": units, "rows": [r.tolist() for r in rows]}, separators=(",", ":")) + "\n")

    def finished(self) -> int:
        """How many shard files the folder holds."""
        return sum(1 for p in self.folder.glob("*.json") if p.name != RUN_FILE)
