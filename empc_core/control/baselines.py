"""The paper's baselines (section VII, ``paper-notes`` §6), each a rule on the decision state."""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field

from .policy import Decision, DecisionState, Policy

__all__ = [
    "AlwaysQuery",
    "NeverQuery",
    "TaskConfidenceAware",
    "WorkloadAware",
    "WorkloadAwareOptions",
    "RandomQuery",
    "Periodic",
]


def _assist(state: DecisionState) -> Decision:
    return Decision(state.cheapest_assistive(), forced=state.forced)


class AlwaysQuery(Policy):
    """Asks the task-assistive query before every attempt."""

    name = "AlwaysQuery"
    targets_read = frozenset()

    def decide(self, state: DecisionState) -> Decision:
        return _assist(state)


class NeverQuery(Policy):
    """Never asks, not even when the task-success constraint would force it."""

    name = "NeverQuery"
    targets_read = frozenset()

    def decide(self, state: DecisionState) -> Decision:
        return Decision(None, forced=state.forced)


class TaskConfidenceAware(Policy):
    """Asks the task-assistive query when ``C(φ, o) ≤ τ_c``."""

    name = "TaskConfidenceAware"
    targets_read = frozenset()

    def decide(self, state: DecisionState) -> Decision:
        return _assist(state) if state.confidence <= state.tau_c else Decision(None)


class WorkloadAwareOptions(BaseModel):
    model_config = ConfigDict(extra="forbid")
    gamma_scale: float = Field(ge=0, description="γ_scale: ask when 1 − C(φ, o) > γ_scale·w_t")


class WorkloadAware(Policy):
    """Banerjee et al. 2025: asks the task-assistive query when ``1 − C > γ_scale·w_t``."""

    name = "WorkloadAware"
    targets_read = frozenset()

    def __init__(self, options: WorkloadAwareOptions):
        self.gamma_scale = options.gamma_scale

    def decide(self, state: DecisionState) -> Decision:
        if 1.0 - state.confidence > self.gamma_scale * state.workload_now:
            return _assist(state)
        return Decision(None)


def _random_query(state: DecisionState) -> Decision:
    pool = state.task_assistive() if state.forced else state.feasible()
    if not pool:
        return Decision(None)
    return Decision(pool[int(state.rng.integers(len(pool)))], forced=state.forced)


class RandomQuery(Policy):
    """At a step's first attempt asks with probability ``g_des``, a type drawn uniformly from
    the feasible ones; later attempts ask only when the task-success constraint forces it."""

    name = "Random"
    targets_read = frozenset({"g_des"})

    def decide(self, state: DecisionState) -> Decision:
        if state.attempt == 0 and state.rng.random() < state.g_des:
            return _random_query(state)
        return _assist(state) if state.forced else Decision(None)


class Periodic(Policy):
    """Asks every ``round(1/g_des)`` steps (halves round up) (a type drawn uniformly from the feasible ones) at the
    step's first attempt; otherwise only when the task-success constraint forces it."""

    name = "Periodic"
    targets_read = frozenset({"g_des"})

    def decide(self, state: DecisionState) -> Decision:
        period = max(1, math.floor(1.0 / state.g_des + 0.5)) if state.g_des > 0 else 0
        if state.attempt == 0 and period and state.t % period == 0:
            return _random_query(state)
        return _assist(state) if state.forced else Decision(None)
