"""What an engagement estimator is given and gives back.

The session tells an estimator what happened (a query answered or missed, with its response
time and correctness; a self-report) and asks it for ``g_t``: a mean and an uncertainty
(:class:`Estimate`), and the model E-MPC plans with (:class:`PlanningModel`: ``g_{t_k}``,
``t_k``, ``exp(−λ_g·seconds_per_step)`` and ``K(q)``). The same inputs come from the simulated
user (``signals``) and from the tablet (a person's times, answers and lapses).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Protocol, runtime_checkable

from ..domain import InteractionType, QuerySet
from ..models import EngagementParams, EngagementState
from ..models.true_user import TrueEngagement

__all__ = ["AnswerSignal", "Estimate", "PlanningModel", "EstimatorContext", "Estimator", "EstimatorBase",
           "EstimatorCalls"]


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


@runtime_checkable
class Estimator(Protocol):
    """What the session calls on every estimator of ``g_t`` (``docs/plugin-api.md``,
    ``empc_register_estimators``): its ``state`` (``g_{t_k}``, ``t_k``), its ``value(t)`` and
    ``observe_answer(signal)`` (every query's outcome). An estimator that defines
    ``observe(t, impact)`` instead (an answered query of impact ``K(q)``, the open-loop
    interface) gets ``observe_answer`` from :class:`EstimatorBase`, as it gets every optional
    member it does not define, with the default the session uses."""

    state: EngagementState

    def value(self, t: int) -> float: ...

    def observe_answer(self, signal: AnswerSignal) -> None: ...


class EstimatorBase:
    """The optional members of an estimator, each with the default the session uses when an
    estimator does not define it. Inheriting from it is a convenience, not a requirement: the
    session takes an estimator that does not through :class:`EstimatorCalls` with the same
    defaults."""

    def observe(self, t: int, impact: float | None) -> float:  # pragma: no cover - the required member
        raise NotImplementedError(f"{type(self).__name__} defines neither observe nor observe_answer")

    def observe_answer(self, signal: AnswerSignal) -> None:
        """Every query's outcome (answered or missed). Default: an answered query is observed
        with its calibrated impact, ``observe(t, K(q))``; a missed one changes nothing."""
        if signal.answered:
            self.observe(signal.t, signal.query.impact)

    def observe_report(self, t: int, value: float) -> None:
        """A self-reported ``g_t`` in [0, 1] at the end of step ``t``. Default: ignored."""

    def observe_gaze(self, t: int, on_target: int, frames: int, g_des: float) -> None:
        """Of step ``t``'s camera frames with a face, how many looked at a task target.
        Default: ignored."""

    def estimate(self, t: int) -> Estimate | None:
        """``g_t`` with its uncertainty, logged in ``step_end``. Default: None (none logged)."""
        return None

    def planning(self) -> PlanningModel | None:
        """The model E-MPC plans with. Default: None, the estimator's ``state`` with the
        calibrated decay and impacts."""
        return None

    def profile(self) -> dict[str, Any] | None:
        """What it learned of the person, for their next session (JSON-serialisable). Default:
        None (nothing kept)."""
        return None


_OPTIONAL = ("observe_answer", "observe_report", "observe_gaze", "estimate", "planning", "profile")


@dataclass(frozen=True)
class EstimatorCalls:
    """An estimator's members as the session calls them: its own where it defines them, else
    :class:`EstimatorBase`'s defaults. Made once per run by :meth:`of`, the one place that
    looks at which optional members an estimator has."""

    estimator: Any
    observe_answer: Callable[[AnswerSignal], None]
    observe_report: Callable[[int, float], None]
    observe_gaze: Callable[[int, int, int, float], None]
    estimate: Callable[[int], Estimate | None]
    planning: Callable[[], PlanningModel | None]
    profile: Callable[[], dict[str, Any] | None]

    @classmethod
    def of(cls, estimator: Any) -> "EstimatorCalls":
        if isinstance(estimator, EstimatorBase):
            return cls(estimator, *(getattr(estimator, name) for name in _OPTIONAL))
        defaults = _Defaults(estimator)
        return cls(estimator, *(getattr(estimator, name, None) or getattr(defaults, name) for name in _OPTIONAL))


class _Defaults(EstimatorBase):
    """:class:`EstimatorBase`'s defaults for an estimator that does not inherit from it."""

    def __init__(self, estimator: Any):
        self._estimator = estimator

    def observe(self, t: int, impact: float | None) -> float:
        return self._estimator.observe(t, impact)
