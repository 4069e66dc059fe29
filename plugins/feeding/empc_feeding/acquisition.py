"""What a skill's action is, the ideal one for an item, and when an action acquires the item.

An action is what the skill-parameter estimator predicts and what a user draws:

* ``skewer``, ``twirl``: one point and the utensil roll angle (the direction of the fork's row
  of tines in the plate plane, from +x towards +y);
* ``scoop``: the start and end points; the roll follows the scooping direction.

The ideal action puts the point at the item's centre with the tines across the item's length
(roll = yaw + π/2), or scoops along the item's length over ``scoop_span`` of it. An action
acquires the item when every point lies in the item's acquirable region (its shape shrunk by
``region_scale[shape]`` about its centre) and its angle is within ``angle_tolerance_rad[shape]``
of the ideal one, modulo π (a round item has no preferred angle: its tolerance is π/2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from .geometry import SHAPES, GeometryOptions, inside_shape, to_item_frame, wrap_angle
from .plates import FoodItem

__all__ = ["AcquisitionOptions", "Action", "ideal_action", "Judgement", "judge"]

_Shape = Literal["round", "square", "long", "irregular"]


class AcquisitionOptions(BaseModel):
    """What counts as a successful bite; defaults in ``defaults.yaml`` (``acquisition``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    region_scale: dict[_Shape, float] = Field(description="acquirable region = the shape scaled by this about its centre")
    angle_tolerance_rad: dict[_Shape, float] = Field(description="largest roll or scooping-direction error [rad]")
    scoop_span: float = Field(gt=0, le=1, description="fraction of the item's length an ideal scoop runs over")
    slip_probability: float = Field(ge=0, le=1, description="P(a correctly placed bite still falls off)")

    @model_validator(mode="after")
    def _every_shape(self) -> "AcquisitionOptions":
        for name in ("region_scale", "angle_tolerance_rad"):
            table = getattr(self, name)
            missing = [s for s in SHAPES if s not in table]
            if missing:
                raise ValueError(f"{name} needs a value for every shape; missing {missing}")
        if not all(0 < v <= 1 for v in self.region_scale.values()):
            raise ValueError(f"region_scale values must lie in (0, 1], got {self.region_scale}")
        if not all(v >= 0 for v in self.angle_tolerance_rad.values()):
            raise ValueError(f"angle_tolerance_rad values must be >= 0 [rad], got {self.angle_tolerance_rad}")
        return self


@dataclass(frozen=True)
class Action:
    """A skill's parameters in the plate frame.

    Attributes:
        points: (P, 2) [m]; P = 1 (skewer, twirl) or 2 (scoop: start, end).
        angle: utensil roll [rad]; for a scoop the direction from start to end.
    """

    points: np.ndarray
    angle: float

    @classmethod
    def scoop(cls, start, end) -> "Action":
        """A scoop from ``start`` to ``end`` (2,) [m]; the roll is the scooping direction."""
        points = np.array([start, end], dtype=float)
        d = points[1] - points[0]
        return cls(points, math.atan2(d[1], d[0]))


def ideal_action(item: FoodItem, skill: str, options: AcquisitionOptions) -> Action:
    """The action that acquires ``item`` best (see the module docstring)."""
    x, y, yaw = item.pose
    centre = np.array([x, y])
    if skill == "scoop":
        half = 0.5 * options.scoop_span * item.size[0] * np.array([math.cos(yaw), math.sin(yaw)])
        return Action.scoop(centre - half, centre + half)
    return Action(centre[None, :], float(wrap_angle(yaw + 0.5 * math.pi, 2.0 * math.pi)))


@dataclass(frozen=True)
class Judgement:
    """Whether an action acquires its item, and by how much it missed.

    Attributes:
        inside_region: every point lies in the acquirable region.
        point_error_m: largest distance of a point from the ideal one [m].
        angle_error_rad: roll or direction error modulo π, in ``[-π/2, π/2)`` [rad].
        angle_ok: ``|angle_error_rad|`` within the shape's tolerance.
    """

    inside_region: bool
    point_error_m: float
    angle_error_rad: float
    angle_ok: bool

    @property
    def acquired(self) -> bool:
        return self.inside_region and self.angle_ok


def judge(action: Action, item: FoodItem, skill: str, options: AcquisitionOptions,
          geometry: GeometryOptions) -> Judgement:
    """Judge ``action`` on ``item`` by the item's geometry."""
    ideal = ideal_action(item, skill, options)
    local = to_item_frame(action.points, item.pose)
    inside = bool(np.all(inside_shape(local, item.shape, item.size, geometry, options.region_scale[item.shape])))
    error = float(np.max(np.linalg.norm(action.points - ideal.points, axis=1)))
    angle_error = float(wrap_angle(action.angle - ideal.angle))
    return Judgement(inside, error, angle_error, abs(angle_error) <= options.angle_tolerance_rad[item.shape])
