"""The ``true_state`` estimator: the simulated user's true engagement (simulation only).

E-MPC with this estimator plans with the person's true ``g_{t_k}``, ``λ_g`` and ``K(q)``: what
knowing the state would give *this controller*. It is a reference, not a bound: a method that
plans differently can do better (in ``empc robustness`` NoFakeQueries does, where the true
impacts make the easy question lower engagement), and so can a filter when E-MPC's one-step
model of the task is wrong.

It reads :class:`~empc_core.models.true_user.TrueEngagement`, which only a simulated responder
has; with a real person (the tablet, the terminal) there is none, and the run is refused.
(``oracle``, its former name, is refused with this one.)
"""

from __future__ import annotations

import math

from ..errors import ConfigError
from .base import Estimate, EstimatorBase, EstimatorContext, PlanningModel

__all__ = ["TrueStateEstimator", "true_state_estimator"]


class TrueStateEstimator(EstimatorBase):
    """Reports the true ``g_t`` and plans with the true ``λ_g`` and ``K(q)``; the session
    updates the truth itself, so :meth:`observe_answer` does nothing."""

    name = "true_state"

    def __init__(self, context: EstimatorContext):
        if context.truth is None:
            raise ConfigError(f"estimator {self.name!r} needs the simulated user's true engagement; this run's "
                              "responder has none (a real person's is unknown): use open_loop or particle")
        self.truth = context.truth

    @property
    def state(self):
        return self.truth.state

    def observe_answer(self, signal) -> None:
        """The truth has already moved (the session updates it)."""

    def value(self, t: int) -> float:
        return self.truth.value(t)

    def estimate(self, t: int) -> Estimate:
        g = self.truth.value(t)
        return Estimate(g, 0.0, g, g)

    def planning(self) -> PlanningModel:
        p = self.truth.params
        return PlanningModel(self.truth.state, math.exp(-p.lambda_g * p.seconds_per_step), dict(self.truth.impacts))

    def profile(self) -> dict:
        return {"estimator": self.name}


def true_state_estimator(options, context: EstimatorContext) -> TrueStateEstimator:
    """Registry factory of ``true_state`` (no options)."""
    return TrueStateEstimator(context)


true_state_estimator.needs_true_state = True  # build_session refuses it with a responder without one
