"""The ``open_loop`` estimator: eq. 1 from ``g_0`` with the calibration (the paper's, the default)."""

from __future__ import annotations

from ..models import OpenLoopEngagement
from .base import Estimate, EstimatorBase, EstimatorContext

__all__ = ["OpenLoopEstimator", "open_loop_estimator"]


class OpenLoopEstimator(OpenLoopEngagement, EstimatorBase):
    """:class:`~empc_core.models.OpenLoopEngagement` with the estimator's reporting: its ``g_t``
    is certain in its own eyes (sd 0, the interval a point)."""

    def estimate(self, t: int) -> Estimate:
        g = self.value(t)
        return Estimate(g, 0.0, g, g)

    def profile(self) -> dict:
        """Nothing is learned open loop: the profile names the estimator only."""
        return {"estimator": "open_loop"}


def open_loop_estimator(options, context: EstimatorContext) -> OpenLoopEstimator:
    """Registry factory of ``open_loop`` (no options)."""
    return OpenLoopEstimator(context.params)
