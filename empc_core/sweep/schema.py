"""The sweep file (``empc sweep SWEEP.yaml``), validated like a run config: every error names the
file, the key path, the value and what is allowed.

::

    base: feeding.yaml          # a run config: a path (relative to this file) or a mapping
    rollouts: 10                # seeded rollouts per point (seeds 0 .. rollouts - 1)
    mode: grid                  # grid: every combination; sample: `points` random points
    seed: 0                     # seeds the values drawn from distributions
    sweep:                      # run-config key path -> values
      user.g_des: [0.2, 0.5, 0.8]
      policy.name: [empc, random]
      engagement.lambda_g: {log_uniform: [1/240, 1/15], n: 5}
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, field_validator, model_validator

__all__ = ["Uniform", "LogUniform", "IntUniform", "Choice", "Distribution", "Values", "SweepFile", "number"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


def number(value: Any) -> float:
    """A bound: a number, or a fraction written ``p/q`` (``1/240``)."""
    if isinstance(value, bool):
        raise ValueError(f"{value!r} is not a number")
    if isinstance(value, (int, float)):
        out = float(value)
    elif isinstance(value, str):
        try:
            out = float(Fraction(value.replace(" ", "")))
        except (ValueError, ZeroDivisionError):
            raise ValueError(f"{value!r} is not a number or a fraction such as 1/240") from None
    else:
        raise ValueError(f"{value!r} is not a number")
    if not math.isfinite(out):
        raise ValueError(f"{value!r} is not finite")
    return out


class _Draws(_Strict):
    n: int | None = Field(None, ge=1, le=100_000, description="values drawn (mode grid; not with mode sample)")


class _Bounds(_Draws):
    @staticmethod
    def _pair(v: Any) -> list[float]:
        if not isinstance(v, list) or len(v) != 2:
            raise ValueError(f"give two bounds [low, high], got {v!r}")
        low, high = (number(x) for x in v)
        if not low < high:
            raise ValueError(f"the low bound must be below the high one, got [{low}, {high}]")
        return [low, high]


class Uniform(_Bounds):
    """Uniform on ``[low, high)``."""

    uniform: list[float]

    @field_validator("uniform", mode="before")
    @classmethod
    def _bounds(cls, v):
        return cls._pair(v)


class LogUniform(_Bounds):
    """``exp`` of a uniform draw on ``[log low, log high)``; both bounds > 0."""

    log_uniform: list[float]

    @field_validator("log_uniform", mode="before")
    @classmethod
    def _bounds(cls, v):
        pair = cls._pair(v)
        if pair[0] <= 0:
            raise ValueError(f"log_uniform bounds must be > 0, got [{pair[0]}, {pair[1]}]")
        return pair


class IntUniform(_Bounds):
    """A whole number in ``[low, high]``, each equally likely."""

    int_uniform: list[int]

    @field_validator("int_uniform", mode="before")
    @classmethod
    def _bounds(cls, v):
        pair = cls._pair(v)
        if any(x != int(x) for x in pair):
            raise ValueError(f"int_uniform bounds must be whole numbers, got {v!r}")
        return [int(x) for x in pair]


class Choice(_Draws):
    """One of the values listed, each equally likely."""

    choice: list[Any] = Field(min_length=1)


Distribution = Union[Uniform, LogUniform, IntUniform, Choice]


def _shape(values: Any) -> str:
    if isinstance(values, dict):
        return next((k for k in ("choice", "int_uniform", "log_uniform", "uniform") if k in values), "uniform")
    return "values"


#: A swept key's values: a list, or one distribution (the tag names it in error paths).
Values = Annotated[Union[Annotated[list[Any], Tag("values")], Annotated[Uniform, Tag("uniform")],
                         Annotated[LogUniform, Tag("log_uniform")], Annotated[IntUniform, Tag("int_uniform")],
                         Annotated[Choice, Tag("choice")]], Discriminator(_shape)]


class SweepFile(_Strict):
    """A sweep: the base run config, the swept key paths and how points are made."""

    base: str | dict[str, Any] = Field(description="a run config: a path (relative to the sweep file) or a mapping")
    rollouts: int = Field(ge=1, le=1_000_000, description="seeded rollouts per point")
    mode: Literal["grid", "sample"] = Field("grid", description="grid: every combination; sample: random points")
    points: int | None = Field(None, ge=1, le=1_000_000, description="points drawn (mode sample)")
    seed: int = Field(0, ge=0, description="seeds the values drawn")
    sweep: dict[str, Values] = Field(min_length=1, description="run-config key path -> values or a distribution")

    @field_validator("sweep", mode="before")
    @classmethod
    def _known_shapes(cls, v):
        if not isinstance(v, dict):
            return v
        for path, values in v.items():
            if isinstance(values, dict):
                kinds = sorted(set(values) - {"n"})
                known = ("choice", "int_uniform", "log_uniform", "uniform")
                if len(kinds) != 1 or kinds[0] not in known:
                    raise ValueError(f"{path}: give a list of values or one distribution, one of {', '.join(known)} "
                                     f"(with n, the values to draw, in mode grid); got keys {sorted(values)}")
            elif not isinstance(values, list):
                raise ValueError(f"{path}: give a list of values or a distribution, got {values!r}")
            elif not values:
                raise ValueError(f"{path}: the list of values is empty")
        return v

    @model_validator(mode="after")
    def _mode(self) -> "SweepFile":
        draws = {p: d for p, d in self.sweep.items() if not isinstance(d, list)}
        if self.mode == "grid":
            if self.points is not None:
                raise ValueError("points is for mode sample; in mode grid every combination is a point")
            missing = [p for p, d in draws.items() if d.n is None]
            if missing:
                raise ValueError(f"sweep.{missing[0]}: a distribution in mode grid needs n, the values to draw")
        else:
            if self.points is None:
                raise ValueError("mode sample needs points, how many random points to run")
            given = [p for p, d in draws.items() if d.n is not None]
            if given:
                raise ValueError(f"sweep.{given[0]}: n is for mode grid; in mode sample each point draws one value "
                                 "of every key (points sets how many)")
        return self
