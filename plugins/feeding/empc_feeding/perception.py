"""The skill-parameter estimator and the confidence built on it (the paper's appendix).

The estimator stands in for the transformer that predicts a skill's parameters from the item's
crop, run with dropout active: it makes ``passes`` stochastic predictions (16 in the paper),
takes their mean as the action and their variance as its uncertainty. One prediction is

    ideal action + s · b + s · ε_k,   b ~ N(0, bias²),   ε_k ~ N(0, dropout²),

with the food type's ``bias`` and ``dropout`` (per axis, [m] for points, [rad] for angles), ``b``
shared by the passes of one estimate and ``ε_k`` drawn per pass. ``s = exp(N(0, view_sigma²))``
is how hard this view is (glare, occlusion, a piece half hidden): it scales both parts, since a
view that misleads the model also makes it less certain, which is what lets the variance predict
a miss.

The confidence is binary: 1 iff the point variance (and, for skills with an angle, the angle
variance) is within its threshold and, for the skills with a failure-identification check
(skewer and scoop; not twirl), every predicted point lies in the item's segmentation mask.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from empc_core.domain import Attempt, ConfidenceModel

from .acquisition import Action
from .geometry import wrap_angle
from .plates import FoodType
from .render import Crop

__all__ = ["PerceptionOptions", "Perception", "SkillEstimator", "Assessment", "EstimatorConfidence"]


class PerceptionOptions(BaseModel):
    """The estimator and the confidence thresholds; defaults in ``defaults.yaml`` (``perception``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    passes: int = Field(ge=2, le=1024, description="stochastic forward passes per estimate")
    view_sigma: float = Field(ge=0, description="log-normal sigma of the view difficulty s")
    max_point_variance_m2: float = Field(gt=0, description="largest point variance with confidence 1 [m²]")
    max_angle_variance_rad2: float = Field(gt=0, description="largest angle variance with confidence 1 [rad²]")
    mask_check: tuple[str, ...] = Field(description="skills whose predicted points must lie in the item's mask")


@dataclass(frozen=True, eq=False)
class Perception:
    """What the robot perceives before an attempt (``Attempt.observation``).

    Attributes:
        skill: the skill estimated for.
        point_passes: (K, P, 2) predicted points of every pass, plate frame [m].
        angle_passes: (K,) predicted roll of every pass [rad], or ``None`` for a scoop.
        action: the estimate: the passes' mean (the angle's mean is taken modulo π).
        point_variance: mean squared distance of a pass's point from the mean point, averaged
            over the P points [m²].
        angle_variance: mean squared angle deviation modulo π [rad²], or ``None`` for a scoop.
        crop: the item's crop and segmentation mask.
    """

    skill: str
    point_passes: np.ndarray
    angle_passes: np.ndarray | None
    action: Action
    point_variance: float
    angle_variance: float | None
    crop: Crop


class SkillEstimator:
    """Draws the estimator's passes for one attempt (see the module docstring)."""

    def __init__(self, options: PerceptionOptions):
        self.options = options

    def estimate(self, ideal: Action, skill: str, food: FoodType, crop: Crop, rng: np.random.Generator) -> Perception:
        """The estimate of ``ideal`` for ``skill`` on an item of ``food``.

        Args:
            ideal: the ideal action, points (P, 2) [m] in the plate frame and roll [rad].
            skill: ``"scoop"`` estimates the two points only; other skills also the roll.
            food: the food type's errors.
            crop: the item's crop and segmentation mask, kept in the perception.
            rng: the attempt's world stream; a skill always takes the same number of draws, so
                the draws after it (a slip in execution) do not depend on the estimate.
        """
        k = self.options.passes
        view = math.exp(rng.normal(0.0, self.options.view_sigma))
        shared = rng.normal(0.0, food.bias_m, ideal.points.shape)
        points = ideal.points + view * (shared + rng.normal(0.0, food.dropout_m, (k,) + ideal.points.shape))
        mean_points = points.mean(axis=0)
        point_variance = float(np.mean(np.sum((points - mean_points) ** 2, axis=-1)))
        if skill == "scoop":
            return Perception(skill, points, None, Action.scoop(*mean_points), point_variance, None, crop)
        angles = ideal.angle + view * (rng.normal(0.0, food.angle_bias_rad) + rng.normal(0.0, food.angle_dropout_rad, k))
        # The mean of angles modulo π: the circular mean of the doubled angles, halved.
        mean_angle = 0.5 * math.atan2(float(np.mean(np.sin(2 * angles))), float(np.mean(np.cos(2 * angles))))
        angle_variance = float(np.mean(wrap_angle(angles - mean_angle) ** 2))
        return Perception(skill, points, angles, Action(mean_points, mean_angle), point_variance, angle_variance, crop)


@dataclass(frozen=True)
class Assessment:
    """The parts of the confidence.

    Attributes:
        point_variance_ok: point variance within ``max_point_variance_m2``.
        angle_variance_ok: angle variance within ``max_angle_variance_rad2`` (True for a scoop).
        in_mask: every predicted point lies in the mask; ``None`` for a skill without the check.
        confident: all of them (the binary confidence).
    """

    point_variance_ok: bool
    angle_variance_ok: bool
    in_mask: bool | None
    confident: bool


class EstimatorConfidence(ConfidenceModel):
    """``C = 1`` iff the estimate's variances are within the thresholds and (skewer, scoop) its
    points lie in the item's mask. Reads only ``attempt.observation`` (a :class:`Perception`)."""

    def __init__(self, options: PerceptionOptions):
        self.options = options

    def assess(self, perception: Perception) -> Assessment:
        """Each test of the confidence on ``perception``."""
        o = self.options
        point_ok = perception.point_variance <= o.max_point_variance_m2
        angle_ok = perception.angle_variance is None or perception.angle_variance <= o.max_angle_variance_rad2
        in_mask = None
        if perception.skill in o.mask_check:
            in_mask = bool(np.all(perception.crop.in_mask(perception.action.points)))
        return Assessment(point_ok, angle_ok, in_mask, point_ok and angle_ok and in_mask is not False)

    def confidence(self, attempt: Attempt, rng: np.random.Generator) -> float:
        return float(self.assess(attempt.observation).confident)
