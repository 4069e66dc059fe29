"""The one interface every query policy implements, and the state it decides from."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from ..domain import InteractionType, QuerySet
from ..models import EngagementState, WorkloadModel
from .targets import TARGETS

__all__ = ["DecisionState", "Decision", "Policy"]


@dataclass
class DecisionState:
    """Everything a policy may read before attempt ``attempt`` of step ``t``.

    Attributes:
        t: task step, 1-based; ``T`` steps in all.
        attempt: retries already used at this step, ``r ∈ 0..τ_r``.
        skills: the skill of every step ``1..T`` (``skills[t − 1]`` runs now).
        confidence: ``C(φ_t, o_t)`` of the attempt about to run.
        predicted_confidence: the confidence model's prediction for steps ``t+1..T``
            (``None``: no prediction).
        queries: the query set with this user's impacts ``K(q)``.
        engagement: ``g_{t_k}``, ``t_k`` from the engagement estimator.
        step_decay: ``exp(−λ_g·seconds_per_step)``.
        workload: the workload model; ``history`` is (H, 2), newest first, with
            ``history[0]`` the queries already asked in step ``t``.
        g_des, tau_w, tau_c, tau_r: the user's targets and the task thresholds.
        rng: the policy's own random stream (seeded per run).
        explain: whether the decision should carry an explanation (someone is watching).
        retry_counts: per skill, what this run's finished steps of it showed:
            ``(steps, forced, low_first, forced_after_low)`` — steps finished, steps that needed
            a forced query (eq. 6), steps whose first attempt had confidence ``≤ τ_c``, and of
            those the ones that needed a forced query (the retry-aware prediction reads them).
    """

    t: int
    T: int
    attempt: int
    skills: Sequence[str]
    confidence: float
    predicted_confidence: Sequence[float | None]
    queries: QuerySet
    engagement: EngagementState
    step_decay: float
    workload: WorkloadModel
    history: np.ndarray
    g_des: float
    tau_w: float
    tau_c: float
    tau_r: int
    rng: np.random.Generator = field(default_factory=np.random.default_rng)
    explain: bool = True
    retry_counts: Mapping[str, tuple[int, int, int, int]] = field(default_factory=dict)

    @property
    def skill(self) -> str:
        return self.skills[self.t - 1]

    @property
    def forced(self) -> bool:
        """The task-success constraint (eq. 6): confidence ``≤ τ_c`` and retries used up."""
        return self.confidence <= self.tau_c and self.attempt >= self.tau_r

    @property
    def workload_now(self) -> float:
        """``w_t`` with what was asked so far in this step (unclipped)."""
        return float(self.workload.workload(self.history))

    @property
    def g_now(self) -> float:
        """``g_t`` if nothing more is asked now."""
        return self.engagement.at(self.t, self.step_decay)

    def task_assistive(self, skill: str | None = None) -> list[InteractionType]:
        """``Q^{assist, φ}`` for ``skill`` (default: the current one)."""
        return self.queries.task_assistive(self.skill if skill is None else skill)

    def feasible(self, skill: str | None = None) -> list[InteractionType]:
        """``Q^{feas, φ}``: the interactions that assist no skill (engagement-only queries among
        them) and those task-assistive for ``skill``."""
        s = self.skill if skill is None else skill
        return [q for q in self.queries if q.unforced or q.is_task_assistive(s)]

    def cheapest_assistive(self) -> InteractionType | None:
        """The task-assistive query for the current skill that adds the least workload."""
        options = self.task_assistive()
        if not options:
            return None
        w0 = self.workload.kernel[0]
        return min(options, key=lambda q: float(w0 @ q.vector))


@dataclass
class Decision:
    """A policy's choice: the query to ask (``None``: proceed without asking), whether the
    task-success constraint forced it, and an explanation for people and logs."""

    query: InteractionType | None
    forced: bool = False
    explanation: dict[str, Any] = field(default_factory=dict)


class Policy(ABC):
    """Decides, before every attempt, whether to ask and which query."""

    #: Name used in logs and tables; set by the registry factory.
    name: str = "policy"

    #: The user's targets (``"g_des"``, ``"tau_w"``) this policy's decisions depend on; every
    #: target unless a policy says otherwise. A policy that leaves one out promises to decide
    #: the same whatever its value: the session hands it an
    #: :class:`~empc_core.control.targets.UnreadTarget` there (any use raises), and a study
    #: simulates its runs once for all values of that target (docs/plugin-api.md).
    targets_read: frozenset[str] = TARGETS

    def reset(self, seed: int | None = None) -> None:
        """Called at the start of each run."""

    @abstractmethod
    def decide(self, state: DecisionState) -> Decision:
        """The query for the attempt about to run."""
