"""Deprecated: the metrics moved to :mod:`empc_core.metrics` (the session computes them, so they
live in the core, below it).

``from empc_core.experiments.metrics import compute_metrics, METRIC_NAMES, …`` keeps working and
warns (a :class:`FutureWarning`); import them from :mod:`empc_core.metrics` instead.
"""

from __future__ import annotations

from ..deprecation import warn_moved
from ..metrics import (
    METRIC_LABELS,
    METRIC_NAMES,
    METRICS,
    WORKLOAD_TOLERANCE,
    Metric,
    Metrics,
    complies,
    compute_metrics,
    engagement_accuracy,
    metric,
    satisfaction,
    skill_success,
    workload_compliance,
)

__all__ = ["Metric", "METRICS", "METRIC_NAMES", "METRIC_LABELS", "metric", "skill_success", "engagement_accuracy",
           "workload_compliance", "satisfaction", "complies", "WORKLOAD_TOLERANCE", "Metrics", "compute_metrics"]

warn_moved("empc_core.experiments.metrics", "empc_core.metrics")
