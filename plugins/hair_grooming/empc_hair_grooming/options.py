"""Options of the hair-grooming domain: a pydantic model merged over ``defaults.yaml``."""

from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from empc_core.interactions import InteractionSpec

from empc_core.defaults import DefaultedOptions, package_yaml

from .execution import ExecutionOptions
from .head import Head, Section
from .perception import PerceptionOptions
from .render import RenderOptions
from .stroke import StrokeOptions
from .tangle import TangleOptions

__all__ = ["SKILLS", "HairGroomingOptions", "grooming_defaults"]

SKILLS = ("detangle_spray", "comb", "smooth")


def grooming_defaults() -> dict[str, Any]:
    """A fresh copy of ``defaults.yaml``."""
    return package_yaml(__package__)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class HeadOptions(_Strict):
    centre_m: tuple[float, float, float] = Field(description="sphere centre in base_link [m]")
    radius_m: float = Field(gt=0, description="sphere radius [m]")
    yaw_deg: float = Field(description="face direction from the base's +x towards +y [deg]")


class SectionOptions(_Strict):
    theta_deg: float = Field(ge=0, le=180)
    phi_deg: float
    half_theta_deg: float = Field(gt=0)
    half_phi_deg: float = Field(gt=0, le=180)
    growth_deg: float


class HairGroomingOptions(DefaultedOptions):
    """Options of the domain; defaults in ``empc_hair_grooming/defaults.yaml``."""

    skills: dict[str, str]
    queries: dict[str, InteractionSpec]
    prompts: dict[str, str]
    styles: list[str] = Field(min_length=2)
    head: HeadOptions
    sections: dict[str, SectionOptions] = Field(min_length=1)
    tangle: TangleOptions
    stroke: StrokeOptions
    perception: PerceptionOptions
    execution: ExecutionOptions
    render: RenderOptions

    @classmethod
    def defaults(cls) -> dict[str, Any]:
        return grooming_defaults()

    @model_validator(mode="after")
    def _consistent(self) -> "HairGroomingOptions":
        missing = sorted(set(SKILLS) - set(self.skills))
        if missing:
            raise ValueError(f"skills {missing} are needed by the domain; skills are {sorted(self.skills)}")
        for name, q in self.queries.items():
            bad = sorted(set(q.assists) - set(self.skills))
            if bad:
                raise ValueError(f"query {name!r} assists unknown skills {bad}; skills are {sorted(self.skills)}")
        return self

    def build_head(self) -> Head:
        """The :class:`Head` the options describe (angles converted to radians)."""
        r = math.radians
        sections = [Section(name, r(s.theta_deg), r(s.phi_deg), r(s.half_theta_deg), r(s.half_phi_deg),
                            r(s.growth_deg)) for name, s in self.sections.items()]
        return Head(self.head.centre_m, self.head.radius_m, r(self.head.yaw_deg), sections)
