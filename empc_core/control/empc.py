"""The E-MPC policy (paper eq. 5–7) and its ablations as flags on the same controller."""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..domain import QueryType
from ..errors import InfeasibleProblemError
from . import solve
from .policy import Decision, DecisionState, Policy
from .problem import MPCProblem, evaluate

__all__ = ["EMPCOptions", "EMPC"]


class EMPCOptions(BaseModel):
    """Options of E-MPC; the defaults live in ``empc_core/defaults/run.yaml``."""

    model_config = ConfigDict(extra="forbid")

    horizon: int = Field(ge=1, le=12, description="prediction horizon L [steps], cut at the task end")
    lambda_w: float = Field(ge=0, description="weight λ_w of the workload penalty")
    engagement_cost: bool = Field(True, description="false: the NoEngagementTrack ablation")
    workload_cost: bool = Field(True, description="false: the NoWorkloadCst ablation")
    fake_queries: bool = Field(True, description="false: the NoFakeQueries ablation (no engagement-only queries)")
    cache_size: int = Field(100_000, ge=0, description="decisions remembered per policy (exact: keyed by the whole problem)")


class EMPC(Policy):
    """Engagement-aware MPC: asks the first action of the exact optimum of eq. 7."""

    name = "EMPC"

    def __init__(self, options: EMPCOptions):
        self.options = options
        self._cache: OrderedDict[bytes, tuple] = OrderedDict()

    def actions(self, state: DecisionState) -> list[QueryType | None]:
        """The action set: the no-query action, then the query types this variant may ask."""
        return [None] + [q for q in state.queries if self.options.fake_queries or not q.engagement_only]

    def problem(self, state: DecisionState) -> tuple[MPCProblem, list[QueryType | None]]:
        """The optimisation of eq. 7 at this decision, with the constraint of eq. 6 per step."""
        actions = self.actions(state)
        length = min(self.options.horizon, state.T - state.t + 1)
        allowed = np.zeros((length, len(actions)), dtype=bool)
        for l in range(length):
            skill = state.skills[state.t - 1 + l]
            if l == 0:
                forced = state.forced
            else:
                c = state.predicted_confidence[l - 1] if l - 1 < len(state.predicted_confidence) else None
                forced = c is not None and c <= state.tau_c and state.tau_r == 0
            allowed[l, 0] = not forced
            for a, q in enumerate(actions[1:], start=1):
                allowed[l, a] = q.is_task_assistive(skill) or (not forced and q.engagement_only)
            if not allowed[l].any():
                raise InfeasibleProblemError(
                    f"step {state.t + l}: skill {skill!r} needs a task-assistive query but the query set "
                    f"has none for it ({[q.name for q in state.queries]})"
                )
        loads = np.array([[0.0, 0.0]] + [q.vector for q in actions[1:]])
        impacts = np.array([0.0] + [q.impact for q in actions[1:]])
        problem = MPCProblem(
            loads=loads,
            impacts=impacts,
            allowed=allowed,
            g_tk=state.engagement.g_tk,
            age=state.t - state.engagement.t_k,
            step_decay=state.step_decay,
            kernel=state.workload.kernel,
            bias=state.workload.bias,
            history=state.history,
            g_des=state.g_des,
            tau_w=state.tau_w,
            w_engagement=1.0 if self.options.engagement_cost else 0.0,
            lambda_w=self.options.lambda_w if self.options.workload_cost else 0.0,
        )
        return problem, actions

    def decide(self, state: DecisionState) -> Decision:
        problem, actions = self.problem(state)
        key = b"".join(
            np.asarray(x, dtype=float).tobytes()
            for x in (problem.impacts, problem.loads, problem.allowed, problem.history, problem.kernel,
                      (problem.g_tk, problem.age, problem.g_des, problem.tau_w, problem.step_decay, problem.bias))
        )
        hit = self._cache.get(key)
        if hit is None:
            solution = solve(problem)
            ev = evaluate(problem, np.array([solution.sequence]))
            hit = (solution, ev)
            if self.options.cache_size:
                self._cache[key] = hit
                if len(self._cache) > self.options.cache_size:
                    self._cache.popitem(last=False)
        solution, ev = hit
        names = [None if a is None else a.name for a in actions]
        return Decision(
            query=actions[solution.first],
            forced=bool(not problem.allowed[0, 0]),
            explanation={
                "planned": [names[a] for a in solution.sequence],
                "cost": solution.cost,
                "engagement_cost": ev.engagement_cost[0].tolist(),
                "workload_cost": ev.workload_cost[0].tolist(),
                "predicted_engagement": ev.engagement[0].tolist(),
                "predicted_workload": ev.workload[0].tolist(),
            },
        )
