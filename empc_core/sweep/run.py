"""``empc sweep SWEEP.yaml --out DIR``: every point's rollouts as shards on an executor, then
``sweep.csv``, ``sweep_summary.csv`` and, last, ``MANIFEST.json``."""

from __future__ import annotations

from pathlib import Path

from ..atomic import begin_outputs, finish_outputs, write_csv_atomic
from ..errors import ConfigError
from ..shards import Condition, ExecutionSettings, run_conditions
from .load import describe_point, load_sweep
from .tables import summary_table, tidy_table

__all__ = ["SWEEP_FILES", "run_sweep"]

#: What a finished sweep folder holds besides ``MANIFEST.json`` (and ``.shards/``).
SWEEP_FILES = ("sweep.csv", "sweep_summary.csv")


def run_sweep(path: str | Path, out: str | Path, rollouts: int | None = None,
              settings: ExecutionSettings | None = None, progress: bool = True) -> dict[str, int]:
    """Run the sweep of ``path`` into ``out`` (``rollouts`` overrides the file's); returns the
    number of points and of rollouts. Shards of the same command in ``out/.shards`` are resumed."""
    sweep = load_sweep(path)
    n = rollouts if rollouts is not None else sweep.spec.rollouts
    if n < 1:
        raise ConfigError(f"--rollouts must be ≥ 1, got {n}")
    out = begin_outputs(out)
    conditions = [Condition(run, n, f"point {i} ({describe_point(point)})")
                  for i, (point, run) in enumerate(zip(sweep.points, sweep.runs))]
    command = f"empc sweep {path} --rollouts {n}"
    rows = run_conditions(conditions, out, "sweep", command, settings,
                          progress=f"sweep: {len(conditions)} points × {n}" if progress else None)
    for name, (header, table) in zip(SWEEP_FILES, (tidy_table(sweep.keys, sweep.points, rows),
                                                   summary_table(sweep.keys, sweep.points, rows))):
        write_csv_atomic(out / name, header, table)
    finish_outputs(out, command, SWEEP_FILES)
    return {"points": len(conditions), "rollouts": len(conditions) * n}
