"""Work cut into shards: conditions (one resolved run config and its rollouts) into rollout
ranges, packed in a fixed order into shards named by a hash of what determines them.

A rollout's result is a function of its resolved run config and its index (the session's seed)
alone, so a shard's result is a function of its name: the same name may be reused by any later
command, on any executor.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any, Sequence

__all__ = ["FORMAT", "DEFAULT_SHARD_SIZE", "Condition", "Unit", "Shard", "cut_shards", "canonical_json"]

#: Bumped when what a shard holds changes meaning; part of every shard's name.
FORMAT = 1

#: Rollouts per shard unless ``--shard-size`` says otherwise: tens of milliseconds to seconds
#: of work each (the paper's conditions take 0.1 to 3 ms per rollout), so that a scheduler's
#: per-task cost is small beside the work, and a killed command loses little.
DEFAULT_SHARD_SIZE = 256


def canonical_json(value: Any) -> str:
    """``value`` as JSON with sorted keys and no spaces: equal values give equal text (floats in
    their shortest round-trip form)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


@dataclass(frozen=True)
class Condition:
    """``rollouts`` seeded rollouts (seeds ``0 .. rollouts - 1``) of one resolved run config.

    Attributes:
        run: the run config merged over the defaults and validated (a JSON-able dict).
        rollouts: how many rollouts.
        label: how messages name it (e.g. ``EMPC, g_des=0.5, p_success=0.8, tau_w=0.5``); not
            part of any name.
    """

    run: dict[str, Any]
    rollouts: int
    label: str = ""


@dataclass(frozen=True)
class Unit:
    """Rollouts ``start .. stop - 1`` of condition number ``condition``."""

    condition: int
    start: int
    stop: int

    @property
    def rollouts(self) -> int:
        return self.stop - self.start


@dataclass(frozen=True)
class Shard:
    """Units run together as one task. ``runs`` holds each unit's resolved run config, so a
    shard is all a worker needs.

    Attributes:
        name: hex digest of the format, the versions, and each unit's run config and rollout range.
        index: position among the command's shards (the canonical order).
        units: the rollout ranges, in order.
        runs: ``runs[i]`` is the run config of ``units[i]``.
        labels: ``labels[i]`` names ``units[i]``'s condition.
    """

    name: str
    index: int
    units: tuple[Unit, ...]
    runs: tuple[dict[str, Any], ...]
    labels: tuple[str, ...]

    @property
    def rollouts(self) -> int:
        return sum(u.rollouts for u in self.units)

    def describe(self) -> str:
        """``shard 3 (9f2c…): rollouts 0-1 of <label>`` and how many more conditions it holds."""
        first = self.units[0]
        more = len(self.units) - 1
        return (f"shard {self.index} ({self.name[:12]}): rollouts {first.start}-{first.stop - 1} of "
                f"{self.labels[0] or f'condition {first.condition}'}"
                + (f" and {more} more condition{'s' if more > 1 else ''}" if more else ""))


def cut_shards(conditions: Sequence[Condition], shard_size: int = DEFAULT_SHARD_SIZE,
               versions: dict[str, str] | None = None, piece: int | None = None) -> list[Shard]:
    """Cut each condition into ranges of at most ``shard_size`` rollouts and pack them, in the
    conditions' order, into shards of at most ``shard_size`` rollouts (a range that does not fit
    starts the next shard). ``versions`` (package -> version) enter every name.

    ``piece``: cut every condition into ranges of at most ``piece`` rollouts instead, and pack
    them seeds first (rollouts ``0 .. piece - 1`` of every condition, then the next ``piece``
    of every condition, …), so that the conditions meeting the same seeds run in the same
    shard, one after the other: what a worker remembers of one seed's runs (the planned motions
    of an embodied domain, :mod:`empc_core.robots.memo`) is used by every condition before it
    is forgotten. No number depends on the cut."""
    if shard_size < 1:
        raise ValueError(f"shard_size must be ≥ 1, got {shard_size}")
    if piece is not None and piece < 1:
        raise ValueError(f"piece must be ≥ 1, got {piece}")
    pieces: list[Unit] = []
    if piece is None:
        for i, cond in enumerate(conditions):
            for start in range(0, cond.rollouts, shard_size):
                pieces.append(Unit(i, start, min(cond.rollouts, start + shard_size)))
    else:
        size = min(piece, shard_size)
        for start in range(0, max((c.rollouts for c in conditions), default=0), size):
            for i, cond in enumerate(conditions):
                if start < cond.rollouts:
                    pieces.append(Unit(i, start, min(cond.rollouts, start + size)))
    groups: list[list[Unit]] = []
    filled = shard_size
    for unit in pieces:
        if filled + unit.rollouts > shard_size:
            groups.append([])
            filled = 0
        groups[-1].append(unit)
        filled += unit.rollouts
    stamp = canonical_json({"format": FORMAT, "versions": dict(sorted((versions or {}).items()))})
    shards = []
    for index, units in enumerate(groups):
        runs = tuple(conditions[u.condition].run for u in units)
        h = hashlib.sha256(stamp.encode())
        for unit, run in zip(units, runs):
            h.update(canonical_json([run, unit.start, unit.stop]).encode())
        shards.append(Shard(h.hexdigest()[:32], index, tuple(units), runs,
                            tuple(conditions[u.condition].label for u in units)))
    return shards
