"""Comb strokes on a section: the ideal stroke and how good a given stroke is.

A stroke is its start and end point on the head's surface, (2, 3) [m] in base_link; the comb
runs along the great circle between them. The ideal stroke of a section passes through the
section's centre along the hair-growth direction and spans ``span`` of the section's extent
along it. A stroke is *usable* when both ends lie in the section, it is at least
``min_length_m`` long and its direction (start → end, in the tangent plane at its midpoint) is
within ``direction_tolerance_rad`` of the growth direction. Its quality is

    s = cos(direction error)² · min(1, length / ideal length)   (0 when not usable).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .head import Head, Section

__all__ = ["StrokeOptions", "StrokeJudgement", "ideal_stroke", "judge_stroke", "stroke_direction"]


class StrokeOptions(BaseModel):
    """What makes a stroke good; defaults in ``defaults.yaml`` (``stroke``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    span: float = Field(gt=0, le=1, description="the ideal stroke's length as a fraction of the section's extent")
    min_length_m: float = Field(gt=0, description="shortest usable stroke [m]")
    direction_tolerance_rad: float = Field(gt=0, le=math.pi, description="largest usable direction error [rad]")


@dataclass(frozen=True)
class StrokeJudgement:
    """The parts of a stroke's judgement.

    Attributes:
        inside: both ends lie in the section.
        length_m: great-circle length [m].
        direction_error_rad: angle between the stroke and the growth direction, in [0, π].
        usable: inside, long enough and well directed.
        quality: ``s`` of the module docstring, in [0, 1].
    """

    inside: bool
    length_m: float
    direction_error_rad: float
    usable: bool
    quality: float


def ideal_stroke(head: Head, section: Section, span: float) -> np.ndarray:
    """The ideal stroke (2, 3) [m]: centred on the section, along its growth direction."""
    centre = head.point(section.theta, section.phi)
    g = head.growth_direction(section)
    # The section's half-extent along g (angles to metres on the sphere).
    e_theta, e_phi = head.tangents(section.theta, section.phi)
    a, b = abs(float(g @ e_theta)), abs(float(g @ e_phi))
    half_m = head.radius * min(section.half_theta / max(a, 1e-9),
                               section.half_phi * math.sin(section.theta) / max(b, 1e-9))
    half_angle = span * half_m / head.radius
    n = head.normal(centre)
    ends = [head.centre + head.radius * (math.cos(half_angle) * n + sign * math.sin(half_angle) * g)
            for sign in (-1.0, 1.0)]
    return np.array(ends)


def stroke_direction(head: Head, stroke) -> tuple[np.ndarray, np.ndarray]:
    """The stroke's midpoint on the surface (3,) [m] and its unit direction there (3,)."""
    p = np.asarray(stroke, dtype=float).reshape(2, 3)
    mid = head.project(p.mean(axis=0))
    n = head.normal(mid)
    d = p[1] - p[0]
    d = d - (d @ n) * n
    norm = float(np.linalg.norm(d))
    return mid, (d / norm if norm > 1e-12 else d)


def judge_stroke(head: Head, section: Section, stroke, options: StrokeOptions) -> StrokeJudgement:
    """How good ``stroke`` (2, 3) [m] (ends on or near the surface) is on ``section``."""
    p = head.project(np.asarray(stroke, dtype=float).reshape(2, 3))
    inside = bool(np.all(head.inside(section, p)))
    length = head.geodesic(p[0], p[1])
    mid, d = stroke_direction(head, p)
    theta, phi = head.angles(mid)
    g = head.growth_direction(section, float(theta), float(phi))
    error = float(np.arccos(np.clip(d @ g, -1.0, 1.0))) if length > 1e-9 else math.pi
    usable = inside and length >= options.min_length_m and error <= options.direction_tolerance_rad
    ideal = ideal_stroke(head, section, options.span)
    ideal_length = head.geodesic(ideal[0], ideal[1])
    quality = math.cos(error) ** 2 * min(1.0, length / ideal_length) if usable else 0.0
    return StrokeJudgement(inside, float(length), error, bool(usable), float(quality))
