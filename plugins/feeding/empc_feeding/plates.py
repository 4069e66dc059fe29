"""Plates and the food on them: food types, items and the presets of ``plates.yaml``.

A plate lies flat on the table. Its frame has its origin at the plate's centre, given in the
arm's ``base_link`` frame, and its axes parallel to the base's (x away from the arm, y to its
left, z up), so a plate point ``(x, y)`` [m] is the base point ``centre + (x, y, 0)``. Each item
is one portion of a food (a portion gives many bites, so a plan may visit it again).
"""

from __future__ import annotations

import copy
import math
from functools import lru_cache
from importlib.resources import files
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from empc_core.defaults import fresh_copy
from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["RGB", "FoodType", "FoodItem", "Plate", "plates_file", "food_types", "resolve_plate"]

_Channel = Annotated[int, Field(ge=0, le=255)]
RGB = tuple[_Channel, _Channel, _Channel]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class FoodType(_Strict):
    """What a food looks like and how well the skill-parameter estimator handles it.

    The estimator's error on one attempt has two parts: a part shared by all its stochastic
    passes (what averaging cannot remove, ``bias_*``) and the spread of the passes about it
    (``dropout_*``, what Monte-Carlo dropout measures). Both are standard deviations per axis at
    an ordinary view; a harder view scales both (``perception.view_sigma``).
    """

    colour: RGB = Field(description="RGB of the food in the plate image, 0-255")
    bias_m: float = Field(ge=0, description="std of the estimate's shared position error, per axis [m]")
    dropout_m: float = Field(ge=0, description="std of one pass about the estimate, per axis [m]")
    angle_bias_rad: float = Field(ge=0, description="std of the estimate's shared angle error [rad]")
    angle_dropout_rad: float = Field(ge=0, description="std of one pass's angle about the estimate [rad]")


class FoodItem(_Strict):
    """One item on a plate."""

    name: str = Field(min_length=1, description="unique on its plate")
    food: str = Field(description="a key of food_types")
    shape: Literal["round", "square", "long", "irregular"]
    size: tuple[float, float] = Field(description="(length, width) [m], length >= width > 0")
    pose: tuple[float, float, float] = Field(description="(x [m], y [m], yaw [rad]) in the plate frame")
    skill: Literal["skewer", "scoop", "twirl"] = Field(description="the acquisition skill it needs")

    @model_validator(mode="after")
    def _size(self) -> "FoodItem":
        length, width = self.size
        if not length >= width > 0:
            raise ValueError(f"item {self.name!r}: size must be (length, width) with length >= width > 0 [m], "
                             f"got {list(self.size)}")
        return self


class Plate(_Strict):
    """A plate: its name, its centre in ``base_link`` [m], its radius [m] and its items."""

    name: str = Field(min_length=1)
    centre: tuple[float, float, float] = Field(description="(x, y, z) [m] of the plate's centre in base_link")
    radius: float = Field(gt=0, description="[m]")
    items: tuple[FoodItem, ...] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique(self) -> "Plate":
        names = [item.name for item in self.items]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"plate {self.name!r}: item names must be unique, repeated: {twice}")
        return self

    def item(self, name: str) -> FoodItem:
        """The item called ``name``."""
        for item in self.items:
            if item.name == name:
                return item
        raise KeyError(f"plate {self.name!r} has no item {name!r}; items are {[i.name for i in self.items]}")

    def to_base(self, points) -> np.ndarray:
        """Plate-frame points (N, 2) [m] as base_link points (N, 3) [m] on the plate's surface."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return np.column_stack((p[:, 0] + self.centre[0], p[:, 1] + self.centre[1], np.full(len(p), self.centre[2])))

    def extent(self, item: FoodItem) -> float:
        """How far from the plate's centre the item's bounding circle (half its diagonal about
        its centre) reaches [m]."""
        return math.hypot(item.pose[0], item.pose[1]) + math.hypot(*item.size) / 2.0

    def on_plate(self, item: FoodItem) -> bool:
        """Whether the item's bounding circle lies on the plate."""
        return self.extent(item) <= self.radius


@lru_cache(maxsize=None)
def _parsed() -> dict[str, Any]:
    return yaml.safe_load(files(__package__).joinpath("plates.yaml").read_text(encoding="utf-8"))


def plates_file() -> dict[str, Any]:
    """A fresh copy of ``plates.yaml``: ``food_types`` and the preset ``plates`` by name."""
    return copy.deepcopy(_parsed())


def food_types() -> dict[str, Any]:
    """A fresh copy of ``plates.yaml``'s ``food_types`` alone (what every feeding config reads;
    the presets are read by name, :func:`resolve_plate`)."""
    return fresh_copy(_parsed()["food_types"])


def resolve_plate(value: "str | Plate") -> Plate:
    """The plate ``value`` names (a preset of ``plates.yaml``) or ``value`` itself."""
    if isinstance(value, Plate):
        return value
    presets = _parsed()["plates"]
    if value not in presets:
        raise ValueError(f"unknown plate {value!r}; presets are {sorted(presets)}, or give a plate inline")
    return Plate.model_validate({"name": value, **presets[value]})
