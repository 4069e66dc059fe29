"""The tangle detector, the stroke planner's ensemble and the binary confidence on them.

Before an attempt the robot looks at the section. ``view = exp(N(0, view_sigma²))`` is how hard
this view is. The tangle detector reads ``τ̂ = clip(τ + view · N(0, detector_sigma²), 0, 1)``.
The stroke planner proposes ``passes`` strokes (an ensemble): each end of the ideal stroke
(2, 3) [m] moved in the tangent plane by ``σ · (b + ε_k)``, ``b ~ N(0, bias²)`` shared, ``ε_k ~
N(0, 1)`` per pass, ``σ = view · stroke_sigma_m · (1 + tangle_gain · τ)`` (tangled hair hides
the growth direction); the robot's stroke is the ensemble's mean projected on the head and its
uncertainty the mean squared distance of a pass's ends from the mean [m²].

Confidence (binary): ``comb`` needs the stroke variance at most ``max_stroke_variance_m2`` and
``τ̂`` at most ``max_comb_tangle``. ``detangle_spray`` and ``smooth`` are confident (1): neither
has a learned part a person's answer could correct (the spray's only risk is a clogged nozzle, the
smoothing pass's a snag on the tangle left, ``tangle.py``), so no query is task-assistive for them
and a low confidence could only make the task-success constraint ask for help nobody can give.
:meth:`GroomingConfidence.floor` declares it: 1 for every skill but ``comb``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from empc_core.domain import Attempt, ConfidenceModel

from .head import Head

__all__ = ["PerceptionOptions", "Perception", "TangleDetector", "GroomingConfidence"]


class PerceptionOptions(BaseModel):
    """Detector, ensemble and thresholds; defaults in ``defaults.yaml`` (``perception``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    passes: int = Field(ge=2, le=1024, description="strokes in the planner's ensemble")
    view_sigma: float = Field(ge=0, description="log-normal sigma of the view difficulty")
    detector_sigma: float = Field(ge=0, description="std of the tangle detector's error at view 1")
    stroke_sigma_m: float = Field(ge=0, description="std of a proposed stroke end at view 1, no tangle [m]")
    stroke_bias: float = Field(ge=0, description="std of the shared bias, in units of stroke_sigma_m")
    tangle_gain: float = Field(ge=0, description="growth of the stroke noise per unit tangle")
    max_stroke_variance_m2: float = Field(gt=0, description="largest stroke variance with confidence 1 [m²]")
    max_comb_tangle: float = Field(ge=0, le=1, description="largest estimated tangle with confidence 1 for comb")

    @model_validator(mode="before")
    @classmethod
    def _removed_keys(cls, data: Any) -> Any:
        if isinstance(data, dict) and "max_smooth_tangle" in data:
            raise ValueError("max_smooth_tangle was removed in 0.2.0: smooth is always confident (no answer can "
                             "prevent its snag), so there is nothing to set; delete the key")
        return data


@dataclass(frozen=True, eq=False)
class Perception:
    """What the robot perceives before an attempt (``Attempt.observation``).

    Attributes:
        skill, section: what the attempt does, where.
        tangle_estimate: ``τ̂`` in [0, 1].
        passes: (K, 2, 3) proposed strokes [m].
        stroke: (2, 3) the planner's stroke, on the surface [m].
        stroke_variance_m2: the ensemble's spread [m²].
    """

    skill: str
    section: str
    tangle_estimate: float
    passes: np.ndarray
    stroke: np.ndarray
    stroke_variance_m2: float


class TangleDetector:
    """Draws the detector's reading and the stroke ensemble (see the module docstring)."""

    def __init__(self, head: Head, options: PerceptionOptions):
        self.head = head
        self.options = options

    def perceive(self, skill: str, section: str, tangle: float, ideal, rng: np.random.Generator) -> Perception:
        """The perception of ``section`` with true tangle ``tangle`` and ideal stroke ``ideal`` (2, 3) [m];
        always the same number of draws from ``rng``."""
        o, head = self.options, self.head
        view = math.exp(rng.normal(0.0, o.view_sigma))
        estimate = float(np.clip(tangle + view * rng.normal(0.0, o.detector_sigma), 0.0, 1.0))
        sigma = view * o.stroke_sigma_m * (1.0 + o.tangle_gain * tangle)
        ideal = np.asarray(ideal, dtype=float).reshape(2, 3)
        noise = sigma * (o.stroke_bias * rng.normal(size=(1, 2, 3)) + rng.normal(size=(o.passes, 2, 3)))
        normals = head.normal(ideal)
        noise = noise - np.sum(noise * normals, axis=-1, keepdims=True) * normals  # tangent plane
        passes = head.project(ideal + noise)
        mean = passes.mean(axis=0)
        variance = float(np.mean(np.sum((passes - mean) ** 2, axis=-1)))
        return Perception(skill, section, estimate, passes, head.project(mean), variance)


class GroomingConfidence(ConfidenceModel):
    """Binary confidence from the perception's thresholds; reads only ``attempt.observation``."""

    def __init__(self, options: PerceptionOptions):
        self.options = options

    def confident(self, perception: Perception) -> bool:
        o = self.options
        if perception.skill == "comb":
            return perception.stroke_variance_m2 <= o.max_stroke_variance_m2 and \
                perception.tangle_estimate <= o.max_comb_tangle
        return True

    def confidence(self, attempt: Attempt, rng: np.random.Generator) -> float:
        return float(self.confident(attempt.observation))

    def floor(self, skill: str) -> float | None:
        """``comb`` may be unsure (0); every other skill is always confident (1)."""
        return 0.0 if skill == "comb" else 1.0
