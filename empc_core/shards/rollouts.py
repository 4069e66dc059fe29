"""What a worker does with a shard: build each unit's session and run its seeds."""

from __future__ import annotations

import numpy as np

from ..experiments.metrics import METRIC_NAMES
from .units import Shard

__all__ = ["ROLLOUT_COLUMNS", "run_shard"]

#: One row per rollout: the four metrics (fractions in [0, 1]), then the run's counts: task
#: steps, attempts over all steps, queries answered, steps that succeeded.
ROLLOUT_COLUMNS = (*METRIC_NAMES, "steps", "attempts", "queries", "steps_succeeded")


def run_shard(shard: Shard) -> list[np.ndarray]:
    """Per unit of ``shard``, an array of shape (rollouts, len(ROLLOUT_COLUMNS)): row ``i`` is
    the rollout with seed ``unit.start + i``."""
    from ..config import parse_run_config
    from ..runner import build_session

    out = []
    for unit, run, label in zip(shard.units, shard.runs, shard.labels):
        session = build_session(parse_run_config(run, label or "shard"))
        rows = np.empty((unit.rollouts, len(ROLLOUT_COLUMNS)))
        for i, seed in enumerate(range(unit.start, unit.stop)):
            result = session.run(seed)
            m = result.metrics
            steps = result.steps
            rows[i] = (*(getattr(m, name) for name in METRIC_NAMES), len(steps),
                       sum(s.attempts for s in steps), sum(len(s.queries) for s in steps),
                       sum(s.success for s in steps))
        out.append(rows)
    return out
