"""From per-rollout metrics of every job to the simulation study's tables: tuning, pooling, statistics."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np
from scipy.stats import mannwhitneyu

from ..metrics import METRIC_NAMES

__all__ = ["TABLE1_METRICS", "METRIC_COLUMNS", "StudyResults", "metric_row", "mann_whitney"]

#: The metrics of the paper's Table I, in its order (Skill Success is not in it).
TABLE1_METRICS = ("engagement_acc", "workload_compliance", "satisfaction")

#: The metric columns of every CSV, in the order of the CSV contract: the mean and population
#: std of each of Table I's metrics, then the mean Skill Success.
METRIC_COLUMNS = (*(f"{m}_{s}" for m in TABLE1_METRICS for s in ("mean", "std")), "skill_success_mean")

_IDX = {n: i for i, n in enumerate(METRIC_NAMES)}


def metric_row(values: np.ndarray) -> list[float]:
    """``METRIC_COLUMNS`` of per-rollout metrics (shape (N, 4)); std is the population std."""
    mean, std = values.mean(axis=0), values.std(axis=0)
    out: list[float] = []
    for col in METRIC_COLUMNS:
        name, stat = col.rsplit("_", 1)
        out.append(float((mean if stat == "mean" else std)[_IDX[name]]))
    return out


def mann_whitney(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sided Mann-Whitney U p-value of two samples (1.0 when both are constant and equal)."""
    if np.all(a == a[0]) and np.all(b == a[0]):
        return 1.0
    return float(mannwhitneyu(a, b, alternative="two-sided").pvalue)


@dataclass
class StudyResults:
    """Per-rollout metrics by ``(method, g_des, p_success, tau_w)``, tuned methods resolved to
    their best value per condition (``chosen``), and the appendix sweeps by
    ``(sweep value, g_des, p_success, tau_w)``."""

    main: dict[tuple, np.ndarray]
    chosen: dict[tuple, float]
    impact: dict[tuple, np.ndarray]
    lambda_g: dict[tuple, np.ndarray]

    @classmethod
    def from_jobs(cls, raw: dict[tuple, np.ndarray], tuned: dict[str, list[float]]) -> "StudyResults":
        main, chosen, impact, lam = {}, {}, {}, {}
        best: dict[tuple, tuple[float, float]] = {}
        sat = _IDX["satisfaction"]
        for (label, g, p, w), values in raw.items():
            tag = label[0]
            if tag == "A2":
                impact[(label[1], g, p, w)] = values
            elif tag == "A3":
                lam[(label[1], g, p, w)] = values
            elif len(label) == 1:
                main[(tag, g, p, w)] = values
            else:
                score = float(values[:, sat].mean())
                key = (tag, g, p, w)
                # Ties go to the value listed first, so the choice does not depend on run order.
                order = tuned[tag].index(label[1])
                if key not in best or (score, -order) > best[key]:
                    best[key] = (score, -order)
                    main[key] = values
                    chosen[key] = label[1]
        return cls(main, chosen, impact, lam)

    def pooled(self, method: str, g_des=None, p_success=None, tau_w=None, table=None) -> np.ndarray:
        """All rollouts of ``method`` (or sweep value) over the conditions that match."""
        src = self.main if table is None else table
        parts = [v for (m, g, p, w), v in src.items()
                 if m == method and (g_des is None or g == g_des) and (p_success is None or p == p_success)
                 and (tau_w is None or w == tau_w)]
        if not parts:
            raise KeyError(f"no results for {method!r} at g_des={g_des}, p_success={p_success}, tau_w={tau_w}")
        return np.concatenate(parts)

    def satisfaction(self, *args, **kw) -> np.ndarray:
        return self.pooled(*args, **kw)[:, _IDX["satisfaction"]]

    @staticmethod
    def values(keys: Iterable[tuple], position: int) -> list:
        return sorted({k[position] for k in keys})
