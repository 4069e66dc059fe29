"""The paper's four metrics (section VII, ``paper-notes`` §6): their names, labels and units,
declared once here, and their values, vectorised over rollouts.

:data:`METRICS` is the one declaration every table, figure, log and view reads: the name a CSV
column, a log's ``session_end.metrics`` key and :class:`Metrics`' field go by, the label people
read, what it measures. Each is a fraction in [0, 1], higher is better.

Every function takes arrays whose last axis is the task step ``t = 1..T`` and returns one value
per rollout (the leading shape). The session computes them after every run, so they live in the
core, below it."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = [
    "Metric",
    "METRICS",
    "METRIC_NAMES",
    "METRIC_LABELS",
    "metric",
    "skill_success",
    "engagement_accuracy",
    "workload_compliance",
    "satisfaction",
    "complies",
    "WORKLOAD_TOLERANCE",
    "Metrics",
    "compute_metrics",
]


@dataclass(frozen=True)
class Metric:
    """What one metric is called and measures.

    ``name`` is its key (CSV columns ``<name>_mean``, the log's metrics, :class:`Metrics`' field);
    ``label`` how people read it (the terminal, the monitor, reports); ``short`` a label for
    narrow places (table headers, figure axes); ``meaning`` what it measures, in the paper's
    symbols; ``unit`` and ``higher_is_better`` how to read its value."""

    name: str
    label: str
    short: str
    meaning: str
    unit: str = "fraction in [0, 1]"
    higher_is_better: bool = True


METRICS: tuple[Metric, ...] = (
    Metric("skill_success", "Skill Success", "Skill Success",
           "steps that succeeded within the retries"),
    Metric("engagement_acc", "Engagement Accuracy", "Engagement Acc.",
           "1 - RMS(g_t - g_des): engagement on target"),
    Metric("workload_compliance", "Workload Compliance", "Compliance",
           "steps with workload w_t <= tau_w"),
    Metric("satisfaction", "Satisfaction", "Satisfaction",
           "mean over steps of 1 - |g_t - g_des|, 0 where w_t > tau_w or the step failed"),
)
"""The four metrics, in the order of a rollout's row (``METRIC_NAMES``)."""

METRIC_NAMES: tuple[str, ...] = tuple(m.name for m in METRICS)
"""``("skill_success", "engagement_acc", "workload_compliance", "satisfaction")``."""

METRIC_LABELS: dict[str, str] = {m.name: m.label for m in METRICS}
"""``name -> label``, e.g. ``"engagement_acc" -> "Engagement Accuracy"``."""

_BY_NAME = {m.name: m for m in METRICS}


def metric(name: str) -> Metric:
    """The :class:`Metric` called ``name``; a ``KeyError`` naming the four otherwise."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"{name!r} is not a metric; the metrics are {', '.join(METRIC_NAMES)}") from None


def skill_success(success: np.ndarray) -> np.ndarray:
    """Fraction of steps whose skill succeeded within ``τ_r`` retries."""
    return np.mean(np.asarray(success, dtype=float), axis=-1)


def engagement_accuracy(engagement: np.ndarray, g_des: np.ndarray) -> np.ndarray:
    """``1 − sqrt(mean_t (g_t − g_des)²)``."""
    return 1.0 - np.sqrt(np.mean((np.asarray(engagement) - g_des) ** 2, axis=-1))


WORKLOAD_TOLERANCE = 1e-9
"""``w_t ≤ τ_w`` is tested as ``w_t ≤ τ_w + 1e-9``: a window of loads that sums to exactly
``τ_w`` on paper (twenty loads of 0.025 add to 0.5000000000000001 in floating point) complies."""


def complies(workload: np.ndarray, tau_w: np.ndarray) -> np.ndarray:
    """``w_t ≤ τ_w`` per step, with :data:`WORKLOAD_TOLERANCE` for floating-point sums."""
    return np.asarray(workload) <= np.asarray(tau_w) + WORKLOAD_TOLERANCE


def workload_compliance(workload: np.ndarray, tau_w: np.ndarray) -> np.ndarray:
    """Fraction of steps with ``w_t ≤ τ_w``."""
    return np.mean(complies(workload, tau_w), axis=-1)


def satisfaction(engagement, workload, g_des, tau_w, success) -> np.ndarray:
    """``mean_t s_t`` with ``s_t = 1 − |g_t − g_des|`` if ``w_t ≤ τ_w`` and step ``t``
    succeeded, else 0."""
    ok = complies(workload, tau_w) & np.asarray(success, dtype=bool)
    return np.mean(np.where(ok, 1.0 - np.abs(np.asarray(engagement) - g_des), 0.0), axis=-1)


@dataclass(frozen=True)
class Metrics:
    """The four metrics of one rollout, fractions in [0, 1]; the fields are :data:`METRIC_NAMES`."""

    skill_success: float
    engagement_acc: float
    workload_compliance: float
    satisfaction: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def compute_metrics(engagement, workload, g_des, tau_w, success) -> Metrics:
    """All four metrics of one rollout from its per-step arrays (shape (T,)).

    The same numbers as the four functions above (``np.mean`` is the sum over ``T``, divided by
    ``T``), with what they share computed once: the session calls this after every run."""
    e = np.asarray(engagement)
    if e.ndim == 1 and e.size:
        n = e.shape[0]
        add = np.add.reduce
        diff = e - g_des
        within = complies(workload, tau_w)
        ok = within & np.asarray(success, dtype=bool)
        return Metrics(
            skill_success=float(add(np.asarray(success, dtype=float)) / n),
            engagement_acc=float(1.0 - np.sqrt(add(diff**2) / n)),
            workload_compliance=float(add(within, dtype=float) / n),
            satisfaction=float(add(np.where(ok, 1.0 - np.abs(diff), 0.0)) / n),
        )
    return Metrics(
        skill_success=float(skill_success(success)),
        engagement_acc=float(engagement_accuracy(engagement, g_des)),
        workload_compliance=float(workload_compliance(workload, tau_w)),
        satisfaction=float(satisfaction(engagement, workload, g_des, tau_w, success)),
    )
