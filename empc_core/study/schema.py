"""The study file: a user-study protocol in YAML, validated like run configs.

Every error names the file, the key path, the value and what is allowed (see
``docs/study.md`` for the schema and ``configs/study_paper.yaml`` for the paper's study).
"""

from __future__ import annotations


from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..config import Component, RunConfig, format_validation_error, parse_run_config, read_yaml
from ..defaults import deep_merge
from ..errors import ConfigError
from .instruments import INSTRUMENTS, Item

__all__ = ["Condition", "BetweenFactor", "CalibrationItem", "Questionnaire", "Questionnaires", "Population",
           "SimulatedGaze", "GazeSettings", "StudyConfig", "load_study", "parse_study", "set_key"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Condition(_Strict):
    """One method the participant tries: a name shown in the outputs and a policy."""

    name: str = Field(pattern=r"^[A-Za-z][A-Za-z0-9_.+-]*$", max_length=40,
                      description="name in the outputs (letters, digits, _ . + -)")
    policy: Component


class BetweenFactor(_Strict):
    """A between-subject factor: a run-config key set per participant (e.g. the plate)."""

    key: str = Field(pattern=r"^[a-z_][a-z0-9_]*(\.[a-z_][a-z0-9_]*)*$",
                     description="dotted key path of the run config, e.g. domain.options.plate")
    levels: list[Any] = Field(min_length=1)


class CalibrationItem(Item):
    """A calibration question; its answer (0–100 %) sets ``maps_to`` of every condition's run:
    ``impacts.QUERY`` (the query impact ``K(q)`` = answer / 100), ``g_des`` or ``tau_w``.
    ``demo``: a query type shown as an example above the question."""

    maps_to: str = Field(pattern=r"^(g_des|tau_w|impacts\.[A-Za-z0-9_]+)$",
                         description="g_des, tau_w or impacts.QUERY_TYPE")
    demo: str | None = Field(None, description="query type whose example is shown with the question")

    @model_validator(mode="after")
    def _a_level(self) -> "CalibrationItem":
        if self.kind != "level":
            raise ValueError(f"calibration item {self.id!r}: kind must be 'level' (0-100 %), got {self.kind!r}")
        return self


class Questionnaire(_Strict):
    """An instrument by name, or items of the study's own under a name."""

    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    items: list[Item] | None = None

    def resolved(self, conditions: list[str]) -> tuple[Item, ...]:
        """The items, ``{conditions}`` replaced by the condition names."""
        from .instruments import expand_conditions, instrument_items

        if self.items is None:
            return instrument_items(self.name, conditions)
        return expand_conditions(self.items, conditions)


def _questionnaires(value: Any) -> Any:
    if isinstance(value, list):
        return [{"name": v} if isinstance(v, str) else v for v in value]
    return value


class Questionnaires(_Strict):
    after_condition: list[Questionnaire] = Field(default_factory=list)
    after_study: list[Questionnaire] = Field(default_factory=list)

    _names = field_validator("after_condition", "after_study", mode="before")(lambda cls, v: _questionnaires(v))

    @field_validator("after_condition", "after_study")
    @classmethod
    def _known(cls, value: list[Questionnaire]) -> list[Questionnaire]:
        seen = set()
        for q in value:
            if q.items is None and q.name not in INSTRUMENTS:
                raise ValueError(f"unknown instrument {q.name!r}; known: {', '.join(sorted(INSTRUMENTS))} "
                                 "(or give items: [...] of your own)")
            if q.name in seen:
                raise ValueError(f"questionnaire {q.name!r} is given twice")
            seen.add(q.name)
        return value


class Population(_Strict):
    """Simulated participants (``--simulated N``): a test harness and a power-analysis tool,
    not a claim about people (``docs/study.md`` states the model). Ranges are uniform
    ``[low, high]``."""

    impacts: dict[str, tuple[float, float]] = Field(
        default_factory=dict, description="true K(q) per query type, U(low, high)")
    g_des: tuple[float, float] = (0.4, 0.9)
    tau_w: tuple[float, float] = (0.3, 0.8)
    calibration_noise: float = Field(0.1, ge=0, le=1, description="sd of the calibration answers around the truth")
    rating_noise: float = Field(0.6, ge=0, le=5, description="sd of a 1-5 answer around the model's value")
    person_bias: float = Field(0.4, ge=0, le=5, description="sd of a participant's offset on every 1-5 answer")
    workload_slack: float = Field(0.1, ge=0, le=1,
                                  description="share of steps over the true tau_w a participant still calls acceptable")
    responder: Component = Field(default_factory=lambda: Component(name="simulated_user", options={
        "choice_error": 0.1, "point_noise_px": 4.0, "angle_noise_rad": 0.1,
        "response_time_s": 6.0, "response_time_sigma": 0.4}))
    seed: int = Field(0, ge=0)

    @field_validator("impacts", "g_des", "tau_w")
    @classmethod
    def _ranges(cls, value):
        pairs = value.values() if isinstance(value, dict) else [value]
        for low, high in pairs:
            if not 0.0 <= low <= high <= 1.0:
                raise ValueError(f"a range is [low, high] with 0 <= low <= high <= 1, got [{low}, {high}]")
        return value


_PAPER_CLOSE = {"robot": 0.6443, "plate": 0.1151, "tablet": 0.0927, "no_hit": 0.1479}
_PAPER_DEVIATED = {"robot": 0.7335, "plate": 0.0433, "tablet": 0.0414, "no_hit": 0.1818}


class SimulatedGaze(_Strict):
    """Synthetic head poses of simulated participants (``--simulated N``): a test harness for
    the gaze analysis, not a claim about people. Each frame looks at a target drawn from
    ``close`` or ``deviated`` (by the participant's *true* ``|g_t − g_des|`` against the study's
    threshold; defaults: the paper's rates), its yaw and pitch the target's direction plus
    N(0, ``spread_deg``); a "no hit" frame looks anywhere outside every target; ``no_face``
    of the frames have no face."""

    frames_per_step: int = Field(30, ge=1, le=2000)
    directions: dict[str, tuple[float, float]] = Field(
        default_factory=lambda: {"robot": (-55.0, -35.0), "plate": (-20.0, -50.0), "tablet": (25.0, -40.0)},
        description="each target's (yaw, pitch) [deg] as the camera sees the head")
    spread_deg: float = Field(4.0, gt=0, le=30)
    close: dict[str, float] = Field(default_factory=lambda: dict(_PAPER_CLOSE))
    deviated: dict[str, float] = Field(default_factory=lambda: dict(_PAPER_DEVIATED))
    no_face: float = Field(0.02, ge=0, lt=1)

    @model_validator(mode="after")
    def _shares(self) -> "SimulatedGaze":
        for name in ("close", "deviated"):
            shares = getattr(self, name)
            wanted = set(self.directions) | {"no_hit"}
            if set(shares) != wanted:
                raise ValueError(f"gaze.simulated.{name}: give a share for each of {sorted(wanted)}, got {sorted(shares)}")
            if any(v < 0 for v in shares.values()) or abs(sum(shares.values()) - 1.0) > 1e-6:
                raise ValueError(f"gaze.simulated.{name}: shares are >= 0 and add up to 1, got {shares}")
        return self


class GazeSettings(_Strict):
    """Where the participant looks (docs/study.md, Gaze): the camera, consent, the gaze
    calibration and the analysis' threshold."""

    camera: int | str = Field(0, description="OpenCV camera: a device number (0: the first webcam) or a stream URL")
    fps: float = Field(15.0, ge=5, le=60, description="frames per second to read and estimate")
    width: int = Field(640, ge=160, le=3840)
    height: int = Field(480, ge=120, le=2160)
    record_video: bool = Field(False, description="also keep the video (MJPG .avi) in the participant's folder, "
                               "with their consent; head poses are kept either way")
    calibration_seconds: float = Field(4.0, ge=1, le=30, description="seconds of looking at each target")
    targets: list[str] = Field(default_factory=lambda: ["robot", "plate", "tablet"], min_length=1)
    threshold: float = Field(0.3, ge=0, le=1, description="|g_t - g_des| above it is deviated (the paper: 0.3)")
    simulated: SimulatedGaze = Field(default_factory=SimulatedGaze)

    @model_validator(mode="after")
    def _targets(self) -> "GazeSettings":
        from ..gaze.targets import TASK_TARGETS

        unknown = [t for t in self.targets if t not in TASK_TARGETS]
        if unknown or len(set(self.targets)) != len(self.targets):
            raise ValueError(f"gaze.targets: {self.targets}; give each of {list(TASK_TARGETS)} at most once "
                             "(the paper's task objects)")
        if set(self.targets) != set(self.simulated.directions):
            raise ValueError(f"gaze.simulated.directions: give one for each of gaze.targets {self.targets}, "
                             f"got {sorted(self.simulated.directions)}")
        return self


class StudyConfig(_Strict):
    """One user study: the base run, the conditions, counterbalancing, calibration,
    questionnaires, and the simulated population."""

    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", max_length=80)
    run: dict[str, Any] = Field(description="the base run config (merged over the run defaults)")
    conditions: list[Condition] = Field(min_length=1, max_length=12)
    between: BetweenFactor | None = None
    counterbalance: Literal["williams"] = "williams"
    calibration: list[CalibrationItem] = Field(default_factory=list)
    questionnaires: Questionnaires = Field(default_factory=Questionnaires)
    simulated: Population = Field(default_factory=Population)
    gaze: GazeSettings | None = Field(None, description="record head pose on camera (docs/study.md, Gaze)")

    @model_validator(mode="after")
    def _unique(self) -> "StudyConfig":
        names = [c.name for c in self.conditions]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"conditions: {twice[0]!r} is given twice; give each condition once")
        targets = [c.maps_to for c in self.calibration]
        twice = sorted({t for t in targets if targets.count(t) > 1})
        if twice:
            raise ValueError(f"calibration: two items map to {twice[0]!r}; give each target once")
        ids = [c.id for c in self.calibration]
        if len(set(ids)) != len(ids):
            raise ValueError("calibration: item ids must differ")
        return self

    @property
    def condition_names(self) -> list[str]:
        return [c.name for c in self.conditions]

    def base_run(self, source: str) -> RunConfig:
        return parse_run_config(self.run, f"{source}: run")


def set_key(data: dict[str, Any], dotted: str, value: Any) -> dict[str, Any]:
    """A copy of ``data`` with ``dotted`` (``a.b.c``) set to ``value``."""
    head, _, rest = dotted.partition(".")
    out = dict(data)
    out[head] = set_key(dict(out.get(head) or {}), rest, value) if rest else value
    return out


def _check_against_run(study: StudyConfig, source: str) -> None:
    """The base run and every condition's run validate; the between factor's key exists."""
    base = study.base_run(source)
    for i, condition in enumerate(study.conditions):
        data = deep_merge(study.run, {"policy": condition.policy.model_dump()})
        parse_run_config(data, f"{source}: conditions[{i}] ({condition.name})")
    if study.between is not None:
        dumped = base.model_dump()
        node: Any = dumped
        parts = study.between.key.split(".")
        for j, part in enumerate(parts):
            if isinstance(node, dict) and (part in node or (j == len(parts) - 1 and parts[j - 1] == "options")):
                node = node.get(part)
                continue
            raise ConfigError(f"{source}: between.key: {study.between.key!r} is not a key of the run config "
                              f"(at {part!r}; allowed there: {', '.join(sorted(node)) if isinstance(node, dict) else 'none'})")
        for k, level in enumerate(study.between.levels):
            parse_run_config(set_key(study.run, study.between.key, level), f"{source}: between.levels[{k}]")


def parse_study(data: dict[str, Any], source: str = "<study>") -> StudyConfig:
    """Validate a study mapping (and every run it implies)."""
    try:
        study = StudyConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source, model=StudyConfig)) from None
    _check_against_run(study, source)
    return study


def load_study(path: str | Path) -> StudyConfig:
    """Read and validate the study file at ``path``."""
    return parse_study(read_yaml(path), str(path))


