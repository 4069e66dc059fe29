"""What a worker does with a shard: build each unit's session and run its seeds."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..metrics import METRIC_NAMES
from .trajectories import metrics_row, shared_key, step_counts, trajectory_of
from .units import Shard

__all__ = ["ROLLOUT_COLUMNS", "run_shard"]

#: One row per rollout: the four metrics (fractions in [0, 1]), then the run's counts: task
#: steps, attempts over all steps, queries answered, steps that succeeded.
ROLLOUT_COLUMNS = (*METRIC_NAMES, "steps", "attempts", "queries", "steps_succeeded")


class _LazySession:
    """The unit's session, built at its first simulated run (a unit whose runs are all
    remembered builds none)."""

    def __init__(self, run: dict[str, Any], label: str):
        self.run_config, self.label, self.session = run, label, None

    def get(self):
        if self.session is None:
            from ..config import parse_run_config
            from ..runner import build_session

            self.session = build_session(parse_run_config(self.run_config, self.label or "shard"))
        return self.session

    def steps(self, seed: int) -> list:
        return self.get().run(seed).steps


def run_shard(shard: Shard, notes: Any = None) -> list[np.ndarray]:
    """Per unit of ``shard``, an array of shape (rollouts, len(ROLLOUT_COLUMNS)): row ``i`` is
    the rollout with seed ``unit.start + i``. ``notes``: a :class:`.progress.RolloutNotes`
    told of every finished rollout (for a progress bar; it changes nothing else).

    A run whose policy does not read ``g_des`` or ``τ_w`` is simulated once per process for
    every value of them (:mod:`.trajectories`); its rows are the same numbers either way."""
    out = []
    for unit, run, label in zip(shard.units, shard.runs, shard.labels):
        lazy = _LazySession(run, label)
        shared = shared_key(run)
        rows = np.empty((unit.rollouts, len(ROLLOUT_COLUMNS)))
        for i, seed in enumerate(range(unit.start, unit.stop)):
            if shared is None:
                result = lazy.get().run(seed)
                rows[i] = (*(getattr(result.metrics, name) for name in METRIC_NAMES), *step_counts(result.steps))
                if notes is not None:
                    notes.done()
                continue
            key, unread = shared
            traj = trajectory_of(key, seed, lazy.steps)
            rows[i] = metrics_row(traj, METRIC_NAMES, run["user"]["g_des"] if "g_des" in unread else None,
                                  run["user"]["tau_w"] if "tau_w" in unread else None)
            if notes is not None:
                notes.done()
        out.append(rows)
    return out
