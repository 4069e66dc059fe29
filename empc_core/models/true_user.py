"""The simulated user's true engagement: eq. 1 with the person's own ``λ_g``, ``K(q)`` and ``g_0``.

The controller knows only the calibration (the run's ``engagement`` and ``user.impacts``); a
simulated user whose true values differ is how ``empc robustness`` measures a wrong
calibration. With the true values equal to the calibration, this is exactly the open-loop model
(the same floating-point operations), so recording it changes no number of the paper study.
"""

from __future__ import annotations

from .engagement import EngagementParams, EngagementState, OpenLoopEngagement

__all__ = ["TrueEngagement"]


class TrueEngagement:
    """``g_t`` of the person as it really evolves.

    Attributes:
        params: the true ``λ_g`` [1/s], ``seconds_per_step`` [s] and ``g_0``.
        impacts: the true ``K(q)`` ∈ [0, 1] per query name.
    """

    def __init__(self, params: EngagementParams, impacts: dict[str, float]):
        self.params = params
        self.impacts = dict(impacts)
        self._model = OpenLoopEngagement(params)

    @property
    def state(self) -> EngagementState:
        """``g_{t_k}`` and ``t_k`` of the true engagement."""
        return self._model.state

    def observe(self, t: int, query: str) -> float:
        """The person answered query ``query`` at step ``t``; returns the true ``g_t``."""
        return self._model.observe(t, self.impacts[query])

    def value(self, t: int) -> float:
        """The true ``g_t``."""
        return self._model.value(t)
