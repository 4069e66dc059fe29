"""The assembly domain's options: a pydantic model merged over ``defaults.yaml``."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from empc_core.interactions import InteractionSpec

from empc_core.defaults import DefaultedOptions, package_yaml

__all__ = [
    "RGB",
    "PartKind",
    "PartOptions",
    "HoleOptions",
    "FixtureOptions",
    "TableOptions",
    "PerceptionOptions",
    "ExecutionOptions",
    "RenderOptions",
    "AssemblyOptions",
    "SKILLS",
    "assembly_defaults",
]

SKILLS = ("pick", "align", "insert", "fasten", "verify")

RGB = tuple[int, int, int]
XY = tuple[float, float]


def assembly_defaults() -> dict[str, Any]:
    """A fresh copy of ``defaults.yaml``."""
    return package_yaml(__package__)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PartKind(_Strict):
    """A kind of part: footprint, tolerances [m], [rad] and the estimator's errors (per axis)."""

    shape: Literal["cylinder", "box"]
    size_m: tuple[float, float, float] = Field(description="footprint length, width, height [m]")
    keyed: bool = Field(description="whether the part's yaw matters")
    needs_fasten: bool
    clearance_m: float = Field(gt=0)
    yaw_tolerance_rad: float = Field(gt=0)
    grasp_tolerance_m: float = Field(gt=0)
    driver_tolerance_m: float = Field(ge=0)
    bias_m: float = Field(ge=0)
    spread_m: float = Field(ge=0)
    yaw_bias_rad: float = Field(ge=0)
    yaw_spread_rad: float = Field(ge=0)
    colour: RGB


class PartOptions(_Strict):
    name: str
    kind: str
    position: XY = Field(description="(x, y) on the table [m]")
    yaw: float = Field(0.0, description="[rad]")
    hole: str


class HoleOptions(_Strict):
    offset: XY = Field(description="(x, y) from the fixture's centre [m]")
    yaw: float = Field(0.0, description="[rad]")


class FixtureOptions(_Strict):
    centre: XY
    size_m: tuple[float, float, float]
    colour: RGB
    hole_colour: RGB
    holes: dict[str, HoleOptions] = Field(min_length=1)


class TableOptions(_Strict):
    centre: XY
    size_m: tuple[float, float, float]
    top_z_m: float
    colour: RGB


class PerceptionOptions(_Strict):
    estimates: int = Field(ge=2, le=1024, description="ensemble members per estimate")
    view_sigma: float = Field(ge=0, description="log-normal sigma of the view difficulty")
    max_point_variance_m2: float = Field(gt=0, description="largest point variance with C = 1 [m²]")
    max_yaw_variance_rad2: float = Field(gt=0, description="largest yaw variance with C = 1 (keyed parts) [rad²]")
    skill_noise_scale: dict[str, float] = Field(description="estimator error scale per skill")


class ExecutionOptions(_Strict):
    tool_frame: str
    approach_height_m: float = Field(gt=0)
    hover_height_m: float = Field(gt=0)
    insert_depth_m: float = Field(gt=0)
    fasten_turn_rad: float = Field(gt=0)
    settle_sigma_m: float = Field(ge=0, description="std per axis of a released part's settling [m]")
    inspect_height_m: float = Field(gt=0)
    cart_speed_cap_m_s: float = Field(gt=0)
    dt_s: float = Field(gt=0)
    max_step_m: float = Field(gt=0)
    max_rot_step_rad: float = Field(gt=0)


class RenderOptions(_Strict):
    image_px: int = Field(ge=16, le=2048)
    px_per_m: float = Field(gt=0)
    estimate_colour: RGB


class AssemblyOptions(DefaultedOptions):
    """Options of the assembly domain; defaults in ``empc_assembly/defaults.yaml``.

    Checked here: the five skills are declared, queries assist known skills, every part's kind
    and hole exist and each hole takes at most one part. Reach is not checked at load time: a
    part or hole out of reach gives failed attempts with the reason."""

    skills: dict[str, str]
    queries: dict[str, InteractionSpec]
    prompts: dict[str, str | dict[str, str]] = Field(description="per query; a dict gives one prompt per skill")
    part_kinds: dict[str, PartKind] = Field(min_length=1)
    parts: list[PartOptions] = Field(min_length=1)
    table: TableOptions
    fixture: FixtureOptions
    perception: PerceptionOptions
    execution: ExecutionOptions
    render: RenderOptions

    model_config = ConfigDict(extra="forbid", frozen=True)

    @classmethod
    def defaults(cls) -> dict[str, Any]:
        return assembly_defaults()

    @model_validator(mode="after")
    def _consistent(self) -> "AssemblyOptions":
        problems = []
        missing = [s for s in SKILLS if s not in self.skills]
        if missing:
            problems.append(f"skills {missing} are needed by the task plan")
        for name, q in self.queries.items():
            bad = sorted(set(q.assists) - set(self.skills))
            if bad:
                problems.append(f"query {name!r} assists unknown skills {bad}")
        missing_scale = [s for s in SKILLS if s not in self.perception.skill_noise_scale]
        if missing_scale:
            problems.append(f"perception.skill_noise_scale lacks {missing_scale}")
        names, holes = set(), set()
        for part in self.parts:
            if part.name in names:
                problems.append(f"part {part.name!r} is declared twice")
            names.add(part.name)
            if part.kind not in self.part_kinds:
                problems.append(f"part {part.name!r} has kind {part.kind!r}; known are {sorted(self.part_kinds)}")
            if part.hole not in self.fixture.holes:
                problems.append(f"part {part.name!r} goes into hole {part.hole!r}; "
                                f"the fixture has {sorted(self.fixture.holes)}")
            elif part.hole in holes:
                problems.append(f"hole {part.hole!r} takes more than one part")
            holes.add(part.hole)
        if problems:
            raise ValueError("; ".join(problems))
        return self
