"""What an engagement estimator is given and gives back.

The session tells an estimator what happened (a query answered or missed, with its response
time and correctness; a self-report) and asks it for ``g_t``: a mean and an uncertainty
(:class:`Estimate`), and the model E-MPC plans with (:class:`PlanningModel`: ``g_{t_k}``,
``t_k``, ``exp(−λ_g·seconds_per_step)`` and ``K(q)``). The same inputs come from the simulated
user (``signals``) and from the tablet (a person's times, answers and lapses).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..domain import InteractionType, QuerySet
from ..models import EngagementParams, EngagementState
from ..models.true_user import TrueEngagement

__all__ = ["AnswerSignal", "Estimate", "PlanningModel", "EstimatorContext"]


@dataclass(frozen=True)
class AnswerSignal:
    """One query's outcome as the session saw it.

    Attributes:
        t: the task step (1-based).
        query: the query type asked (with its calibrated ``K(q)``).
        answered: whether an answer came (``False``: the question lapsed or was missed).
        response_time_s: the answer's response time [s]; ``None`` when unknown or unanswered.
        correct: whether the answer was right; ``None`` when unknown.
        n_options: how many options a choice question showed (``None``: not a choice).
        could_lapse: whether the question could lapse (engagement-only, not forced).
    """

    t: int
    query: InteractionType
    answered: bool
    response_time_s: float | None = None
    correct: bool | None = None
    n_options: int | None = None
    could_lapse: bool = False


@dataclass(frozen=True)
class Estimate:
    """``g_t`` as estimated: ``mean``, standard deviation ``sd`` and the 90 % interval
    [``lo``, ``hi``] (all in [0, 1])."""

    mean: float
    sd: float
    lo: float
    hi: float


@dataclass(frozen=True)
class PlanningModel:
    """The engagement model E-MPC plans with: ``state`` (``g_{t_k}``, ``t_k``), ``step_decay``
    ``= exp(−λ_g·seconds_per_step)`` and ``impacts`` ``K(q)`` per query name (``None``: the
    calibrated ones)."""

    state: EngagementState
    step_decay: float
    impacts: dict[str, float] | None = None


@dataclass(frozen=True)
class EstimatorContext:
    """What an estimator is built from at the start of a run.

    Attributes:
        params: the calibrated ``λ_g`` [1/s], ``seconds_per_step`` [s], ``g_0``.
        queries: the query set with the calibrated ``K(q)``.
        truth: the simulated person's true engagement, or ``None`` (a real person).
        profile: the per-user state a previous session saved (``--estimator-state``, formerly ``--user-profile``), or ``None``.
        seed: the run's seed (for an estimator's own randomness).
    """

    params: EngagementParams
    queries: QuerySet
    truth: TrueEngagement | None = None
    profile: dict[str, Any] | None = None
    seed: int = 0
