"""The sweep's two CSVs: one row per rollout (tidy), and one row per point with the mean,
the sample standard deviation and the 95 % interval of the mean of every metric."""

from __future__ import annotations

import json
import math
from typing import Any, Sequence

import numpy as np
from scipy.stats import t as student_t

from ..metrics import METRIC_NAMES
from ..shards import ROLLOUT_COLUMNS

__all__ = ["COUNT_NAMES", "value_text", "tidy_table", "summary_table", "interval"]

#: The run's counts per rollout (whole numbers): task steps, attempts, queries answered, steps that succeeded.
COUNT_NAMES = tuple(c for c in ROLLOUT_COLUMNS if c not in METRIC_NAMES)


def value_text(value: Any) -> str:
    """A swept value as a CSV cell: a float in its shortest exact form (``0.004166666666666667``),
    ``true``/``false``, a string as it is, a list or mapping as JSON."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, dict)):
        return json.dumps(value, sort_keys=True, separators=(",", ":"))
    return str(value)


def tidy_table(keys: Sequence[str], points: Sequence[dict], rows: Sequence[np.ndarray]) -> tuple[list[str], list[list]]:
    """``point, <keys>, rollout, <metrics>, <counts>``: one row per rollout (the rollout is its seed)."""
    header = ["point", *keys, "rollout", *ROLLOUT_COLUMNS]
    out = []
    n_metrics = len(METRIC_NAMES)
    for i, (point, values) in enumerate(zip(points, rows)):
        cells = [value_text(point[k]) for k in keys]
        for seed, row in enumerate(values):
            out.append([i, *cells, seed, *(float(v) for v in row[:n_metrics]), *(int(v) for v in row[n_metrics:])])
    return header, out


def interval(values: np.ndarray, level: float = 0.95) -> tuple[float | None, float | None, float | None]:
    """(sample sd, low, high) of the Student-t interval of the mean at ``level``; ``None`` for one value."""
    n = len(values)
    if n < 2:
        return None, None, None
    mean = float(values.mean())
    sd = float(values.std(ddof=1))
    half = float(student_t.ppf(0.5 + level / 2, n - 1)) * sd / math.sqrt(n)
    return sd, mean - half, mean + half


def summary_table(keys: Sequence[str], points: Sequence[dict], rows: Sequence[np.ndarray]) -> tuple[list[str], list[list]]:
    """``point, <keys>, rollouts``, then per metric ``_mean, _sd, _ci95_low, _ci95_high``
    (sd with ``ddof = 1``; the interval is Student's t for the mean), then each count's mean."""
    header = ["point", *keys, "rollouts"]
    for m in METRIC_NAMES:
        header += [f"{m}_mean", f"{m}_sd", f"{m}_ci95_low", f"{m}_ci95_high"]
    header += [f"{c}_mean" for c in COUNT_NAMES]
    out = []
    for i, (point, values) in enumerate(zip(points, rows)):
        row: list[Any] = [i, *(value_text(point[k]) for k in keys), len(values)]
        for j, _ in enumerate(METRIC_NAMES):
            column = values[:, j]
            row += [float(column.mean()), *interval(column)]
        row += [float(values[:, len(METRIC_NAMES) + j].mean()) for j, _ in enumerate(COUNT_NAMES)]
        out.append(row)
    return header, out
