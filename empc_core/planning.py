"""``empc plan``: one decision from a JSON state, so that any robot stack can call the controller
and a person can see why it asked. The schema is documented in ``docs/cli.md``."""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .config import EngagementConfig, TaskConfig, WorkloadConfig, format_validation_error
from .control.policy import DecisionState
from .defaults import deep_merge, load_defaults
from .domain import QuerySet
from .interactions import InteractionSpec
from .errors import ConfigError
from .models import EngagementParams, EngagementState, WorkloadModel
from .plugins import get_registry
from .components import build_component

__all__ = ["PlanRequest", "plan_from_json", "plan", "MAX_SEQUENCES"]

MAX_SEQUENCES = 10**9
"""Most action sequences ``(|Q| + 1)^L`` a plan may have: the exact solver's worst case searches
them all, so a state past this is refused before anything is allocated."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class QuerySpec(InteractionSpec):
    """An interaction type of the state: its name and the shared schema (:class:`InteractionSpec`)."""

    name: str = Field(min_length=1)


class EngagementNow(_Strict):
    g_tk: float = Field(ge=0, le=1, description="engagement at the last query")
    steps_since_query: int = Field(ge=0, description="t − t_k (0: a query was already asked in this step)")


class PolicySpec(_Strict):
    name: str = "empc"
    options: dict[str, Any] = Field(default_factory=dict)


class PlanRequest(_Strict):
    """The state of one decision. Model parameters default to ``empc_core/defaults/run.yaml``."""

    queries: list[QuerySpec] = Field(min_length=1)
    skills: list[str] = Field(min_length=1, description="skill of the current step, then of each later step")
    attempt: int = Field(0, ge=0, strict=True, description="retries already used at this step (at most "
                                                           "task.max_retries)")
    confidence: float = Field(ge=0, le=1)
    predicted_confidence: list[Annotated[float, Field(ge=0, le=1)] | None] = Field(
        default_factory=list, description="for the later steps: none, or one per later step (None: unknown)")
    g_des: float = Field(ge=0, le=1)
    tau_w: float = Field(ge=0, le=1)
    engagement: EngagementNow
    history: list[list[float]] = Field(default_factory=list, description="[q_d, q_rd] per step, newest (current step) first")
    task: TaskConfig
    engagement_model: EngagementConfig
    workload: WorkloadConfig
    policy: PolicySpec = Field(default_factory=PolicySpec)

    @model_validator(mode="after")
    def _fits(self) -> "PlanRequest":
        if self.attempt > self.task.max_retries:
            raise ValueError(f"attempt: {self.attempt} is more than task.max_retries ({self.task.max_retries}): the "
                             "step has no such attempt")
        later = len(self.skills) - 1
        if self.predicted_confidence and len(self.predicted_confidence) != later:
            raise ValueError(f"predicted_confidence: {len(self.predicted_confidence)} value(s) for {later} later "
                             "step(s) (skills after the first); give one per later step, or none")
        return self


def _defaults() -> dict[str, Any]:
    d = load_defaults("run.yaml")
    return {"task": d["task"], "engagement_model": d["engagement"], "workload": d["workload"]}


def plan(request: PlanRequest, source: str = "<state>") -> dict[str, Any]:
    """The decision for ``request`` with its explanation (JSON-ready)."""
    queries = QuerySet(q.interaction(q.name) for q in request.queries)
    kernel = request.workload.kernel()
    history = np.zeros_like(kernel)
    if len(request.history) > kernel.shape[0]:
        raise ConfigError(f"{source}: history: at most {kernel.shape[0]} steps (workload.horizon), got {len(request.history)}")
    for j, q in enumerate(request.history):
        if len(q) != 2 or min(q) < 0:
            raise ConfigError(f"{source}: history[{j}]: must be [q_d, q_rd] with values ≥ 0, got {q}")
        history[j] = q
    e = request.engagement_model
    params = EngagementParams(e.lambda_g, e.seconds_per_step, e.g0)
    state = DecisionState(
        t=1, T=len(request.skills), attempt=request.attempt, skills=request.skills, confidence=request.confidence,
        predicted_confidence=list(request.predicted_confidence), queries=queries,
        engagement=EngagementState(request.engagement.g_tk, 1 - request.engagement.steps_since_query),
        step_decay=params.step_decay, workload=WorkloadModel(kernel, request.workload.bias), history=history,
        g_des=request.g_des, tau_w=request.tau_w, tau_c=request.task.tau_c, tau_r=request.task.max_retries,
    )
    policy = build_component(get_registry(), "policy", "policy", request.policy.name, request.policy.options, source)
    horizon = min(int(getattr(getattr(policy, "options", None), "horizon", 1)), len(request.skills))
    sequences = (len(queries) + 1) ** horizon
    if sequences > MAX_SEQUENCES:
        raise ConfigError(f"{source}: queries × horizon: {len(queries)} query types and no query over a horizon of "
                          f"{horizon} steps make {len(queries) + 1}^{horizon} = {sequences:.3g} action sequences, more "
                          f"than the {MAX_SEQUENCES:.0e} the exact solver may search; use fewer query types or a "
                          "shorter policy.options.horizon")
    decision = policy.decide(state)
    return {
        "policy": policy.name,
        "query": decision.query.name if decision.query else None,
        "task_assistive": bool(decision.query and decision.query.is_task_assistive(request.skills[0])),
        "forced": decision.forced,
        "engagement_now": state.g_now,
        "workload_now": state.workload_now,
        **decision.explanation,
    }


def plan_from_json(text: str, source: str = "<stdin>") -> dict[str, Any]:
    """Parse and validate a JSON state (defaults merged in) and decide."""
    def refuse(constant: str):
        raise ConfigError(f"{source}: {constant} is not a finite number; JSON states take finite numbers only")

    def once(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        seen: dict[str, Any] = {}
        for key, value in pairs:
            if key in seen:
                raise ConfigError(f"{source}: the key {key!r} is given twice in one object; give it once")
            seen[key] = value
        return seen

    try:
        data = json.loads(text, parse_constant=refuse, object_pairs_hook=once)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{source}: invalid JSON: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{source}: nested too deeply to read") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: the state must be a JSON object, got {type(data).__name__}")
    try:
        request = PlanRequest.model_validate(deep_merge(_defaults(), data))
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source, model=PlanRequest)) from None
    return plan(request, source)
