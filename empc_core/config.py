"""YAML run configs, validated by pydantic.

A run config is merged over the packaged defaults (``empc_core/defaults/run.yaml``), so every
number of the paper lives in YAML. Unknown keys are rejected; every error names the file, the key
path, the value and what is allowed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from .defaults import deep_merge, load_defaults
from .errors import ConfigError
from .safety import SafetyConfig
from .safe_yaml import load_yaml_file

__all__ = [
    "Component",
    "TaskConfig",
    "EngagementConfig",
    "WorkloadConfig",
    "GDesChange",
    "UserConfig",
    "RunConfig",
    "read_yaml",
    "load_run_config",
    "parse_run_config",
    "format_validation_error",
    "distinct",
    "DistinctFloats",
]


def distinct(values: list[Any]) -> list[Any]:
    """``values`` when none is given twice; else ``ValueError`` naming the first repeated one (a
    grid or a list of conditions that repeats a value would count its rollouts twice in every
    table and test)."""
    seen: set = set()
    for v in values:
        if v in seen:
            raise ValueError(f"{v:g} is given twice; give each value once (a repeated one would count its rollouts "
                             "twice in the tables and tests)" if isinstance(v, float) else
                             f"{v!r} is given twice; give each value once")
        seen.add(v)
    return values


#: A list of numbers none of which is given twice (:func:`distinct`).
DistinctFloats = Annotated[list[float], AfterValidator(distinct)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Component(_Strict):
    """A registered component by name, with its plugin-defined options."""

    name: str = Field(description="registered name (see `empc plugins`)")
    options: dict[str, Any] = Field(default_factory=dict, description="validated by the component's own options model")


class PerceptionConfig(_Strict):
    """The robot's own perception (docs/perception.md): where frames come from, who finds the
    items in them and who estimates a skill's parameters. Without it a domain keeps its simulated
    perception."""

    camera: Component = Field(description="a registered camera (`empc plugins`): fake, ros2, or a lab's")
    segmenter: Component = Field(default_factory=lambda: Component(name="classical"),
                                 description="a registered segmenter (default classical, OpenCV)")
    skill_estimator: Component = Field(description="a registered skill estimator: the lab's model, or example "
                                                   "(an example, not a model)")
    passes: int = Field(16, ge=2, le=1024, description="estimator passes per estimate (16 in the paper)")
    max_frame_age_s: float = Field(1.0, gt=0, description="a frame older than this is never used [s]")
    wait_s: float = Field(2.0, ge=0, description="how long to wait for a usable frame before holding the run [s]")
    depth_search_px: float = Field(3.0, ge=0, le=50, description="how far from a drawn point its depth may be "
                                                                 "taken [px]")


class TaskConfig(_Strict):
    steps: int = Field(ge=1, le=10_000, description="T, planning steps of the task")
    max_retries: int = Field(ge=0, le=100, description="τ_r, retries after a first failure")
    tau_c: float = Field(ge=0, le=1, description="τ_c, confidence threshold of the task-success constraint")


class EngagementConfig(_Strict):
    lambda_g: float = Field(gt=0, description="λ_g, engagement decay rate [1/s]")
    seconds_per_step: float = Field(gt=0, description="duration of one task step [s]")
    g0: float = Field(ge=0, le=1, description="initial engagement g_0")


class WorkloadConfig(_Strict):
    horizon: int = Field(ge=1, le=1000, description="H, steps of interaction history that count")
    weights: float | list[float] | list[list[float]] = Field(
        description="w_j: one number (every lag, both components), H numbers (per lag), or H pairs [w_d, w_rd]"
    )
    bias: float = Field(description="γ·w_init + w_0")

    @field_validator("weights")
    @classmethod
    def _shape(cls, weights, info):
        horizon = info.data.get("horizon")
        if horizon is not None:
            _kernel(weights, horizon)
        return weights

    def kernel(self) -> np.ndarray:
        """The per-lag weights as shape (H, 2)."""
        return _kernel(self.weights, self.horizon)


def _kernel(weights, horizon: int) -> np.ndarray:
    try:
        w = np.asarray(weights, dtype=float)
    except ValueError:
        raise ValueError(f"weights must be one number, {horizon} numbers or {horizon} pairs (horizon = {horizon})") from None
    if w.ndim == 0:
        k = np.full((horizon, 2), float(w))
    elif w.ndim == 1 and w.shape[0] == horizon:
        k = np.repeat(w[:, None], 2, axis=1)
    elif w.ndim == 2 and w.shape == (horizon, 2):
        k = w
    else:
        raise ValueError(
            f"weights must be one number, {horizon} numbers or {horizon} pairs (horizon = {horizon}); got shape {w.shape}"
        )
    if np.any(k < 0):
        raise ValueError("weights must be ≥ 0")
    return k


class GDesChange(_Strict):
    step: int = Field(ge=1, description="task step from whose first decision the new g_des holds")
    g_des: float = Field(ge=0, le=1)


class UserConfig(_Strict):
    g_des: float = Field(ge=0, le=1, description="desired engagement g_des")
    tau_w: float = Field(ge=0, le=1, description="workload threshold τ_w")
    impacts: dict[str, float] = Field(default_factory=dict, description="calibrated impact K(q) ∈ [0, 1] per query type")
    g_des_schedule: list[GDesChange] = Field(default_factory=list)
    schedule_overrides_user: bool = Field(
        False, description="a scripted g_des change applies even after the user chose a g_des themselves")

    @field_validator("impacts")
    @classmethod
    def _impacts(cls, v: dict[str, float]) -> dict[str, float]:
        for name, k in v.items():
            if not 0.0 <= k <= 1.0:
                raise ValueError(f"impact of {name!r} must lie in [0, 1], got {k}")
        return v


class RunConfig(_Strict):
    """One run: which domain, policy, responder, observers and robot driver, and the model parameters."""

    domain: Component
    policy: Component
    responder: Component
    observers: list[Component] = Field(default_factory=list)
    estimator: Component = Field(default_factory=lambda: Component(name="open_loop"),
                                 description="the engagement estimator (default open_loop, the paper's)")
    driver: Component | None = Field(None, description="the robot driver carrying out the motions (default: the "
                                                       "simulated arm; docs/robots.md)")
    perception: PerceptionConfig | None = Field(None, description="the robot's camera, segmenter and skill "
                                                                  "estimator (default: the domain's simulated "
                                                                  "perception; docs/perception.md)")
    task: TaskConfig
    engagement: EngagementConfig
    workload: WorkloadConfig
    user: UserConfig
    seed: int = Field(ge=0)
    safety: SafetyConfig = Field(default_factory=SafetyConfig,
                                 description="the safety watchdog: docs/ui.md, Safety")

    @model_validator(mode="after")
    def _schedule_within_the_task(self) -> "RunConfig":
        steps = [change.step for change in self.user.g_des_schedule]
        late = [s for s in steps if s > self.task.steps]
        if late:
            raise ValueError(f"user.g_des_schedule: step {late[0]} is past the task's last step "
                             f"(task.steps = {self.task.steps}); steps run from 1 to {self.task.steps}")
        twice = sorted({s for s in steps if steps.count(s) > 1})
        if twice:
            raise ValueError(f"user.g_des_schedule: step {twice[0]} is given twice; give each step once")
        return self


def _allowed_keys(model: type[BaseModel], loc: tuple) -> list[str] | None:
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(str(part))
        if field is None:
            return None
        ann = field.annotation
        inner = getattr(ann, "__args__", None)
        candidates = [ann] + list(inner or [])
        nxt = next((c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)), None)
        if nxt is None:
            return None
        model = nxt
    return sorted(model.model_fields)


def format_validation_error(exc: ValidationError, source: str, prefix: str = "", model: type[BaseModel] | None = None) -> str:
    """One line per problem: ``file: key.path: message (got value)``, listing the allowed keys
    for an unknown one."""
    lines = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        path = prefix + ".".join(str(p) for p in loc) if loc else prefix.rstrip(".") or "(top level)"
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            allowed = _allowed_keys(model, loc) if model is not None else None
            msg = f"unknown key {loc[-1]!r}" + (f"; allowed keys: {', '.join(allowed)}" if allowed else "")
            lines.append(f"{source}: {path}: {msg}")
            continue
        if err["type"] == "missing":
            lines.append(f"{source}: {path}: {msg}")
            continue
        if err["type"] == "value_error":
            msg = msg.removeprefix("Value error, ")
            if not loc:  # a rule across keys: the message names them
                lines.append(f"{source}: {prefix.rstrip('.') + ': ' if prefix else ''}{msg}")
                continue
        got = repr(err.get("input"))
        lines.append(f"{source}: {path}: {msg} (got {got if len(got) <= 120 else got[:117] + '...'})")
    return "\n".join(lines)


def read_yaml(path: str | Path) -> dict[str, Any]:
    """A YAML mapping from ``path``, read by the rules of :mod:`.safe_yaml` (size, UTF-8, nesting,
    aliases, duplicate keys, finite numbers, YAML 1.2 booleans); anything else is a
    :class:`ConfigError` naming the file."""
    p = Path(path)
    data = load_yaml_file(p)
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: the top level must be a mapping of keys, got {type(data).__name__}")
    return data


def parse_run_config(data: dict[str, Any], source: str = "<config>") -> RunConfig:
    """Merge ``data`` over the defaults and validate it."""
    merged = deep_merge(load_defaults("run.yaml"), data)
    try:
        return RunConfig.model_validate(merged)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source, model=RunConfig)) from None


def load_run_config(path: str | Path) -> RunConfig:
    """Read, merge over the defaults and validate the run config at ``path``."""
    return parse_run_config(read_yaml(path), str(path))
