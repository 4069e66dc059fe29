"""Rollouts finished inside shards still running, for the progress bar of a command.

A worker appends the number of rollouts it has finished to its shard's note file, at most every
quarter second (:class:`RolloutNotes`); the command reads the notes of the shards not yet done
(:func:`rollouts_noted`) between results. Notes are best effort and never change a result: a
worker that cannot write them (on another machine, where the command's temporary folder does not
exist) is counted when its shard finishes, as before.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

__all__ = ["RolloutNotes", "rollouts_noted"]


class RolloutNotes:
    """Counts a shard's finished rollouts into the note file ``path`` (None: nowhere).

    Args:
        path: the shard's note file; written only when its folder exists already.
        every: seconds between two appends at most (the count is kept in between).
    """

    def __init__(self, path: str | None, every: float = 0.25):
        self.path = path if path and os.path.isdir(os.path.dirname(path)) else None
        self.every = every
        self._pending = 0
        self._last = time.monotonic()

    def done(self, rollouts: int = 1) -> None:
        """``rollouts`` more are finished."""
        if self.path is None:
            return
        self._pending += rollouts
        if time.monotonic() - self._last >= self.every:
            self.flush()

    def flush(self) -> None:
        if self.path is None or not self._pending:
            return
        try:
            with open(self.path, "a", encoding="ascii") as fh:
                fh.write(f"{self._pending}\n")
        except OSError:
            self.path = None  # best effort: the shard is counted when it finishes
            return
        self._pending = 0
        self._last = time.monotonic()


def rollouts_noted(path: Path) -> int:
    """The rollouts the note file ``path`` counts (0 when there is none; a line being written
    is not counted yet)."""
    try:
        text = path.read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError):
        return 0
    return sum(int(line) for line in text.split("\n")[:-1] if line.isdigit())
