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

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from empc_core.domain import Attempt, ConfidenceModel
from empc_core.perception import EstimateRequest, SimulatedEstimator, SimulatedEstimatorOptions, SimulatedTruth, estimate

from .acquisition import Action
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

    @property
    def camera_frame(self):
        """The camera frame the crop was cut from (an :class:`empc_core.perception.Frame`), or
        None for a drawn crop: ``run --pictures`` logs it (:mod:`empc_core.export.pictures`)."""
        return getattr(self.crop, "frame", None)

    @property
    def sight(self):
        """What the robot saw for this attempt, for the operator's monitor (an
        :class:`empc_core.perception.Sight`: the frame, the item's mask on it, the estimator's
        passes in frame pixels and the crop's place on it), or None for a drawn crop."""
        frame = self.camera_frame
        if frame is None:
            return None
        from empc_core.perception import Sight

        crop = self.crop
        passes = np.asarray(self.point_passes, dtype=float)  # (K, P, 2) on the crop [px] with a camera
        return Sight(frame, crop.frame_mask, crop.to_frame(passes.reshape(-1, 2)).reshape(passes.shape),
                     tuple(crop.origin), float(crop.scale), int(crop.image.shape[1]))

    @property
    def camera_box(self) -> tuple[float, float, float, float] | None:
        """The crop's square on the camera frame, ``(u0, v0, u1, v1)`` [px], or None."""
        if self.camera_frame is None:
            return None
        (u0, v0), side = self.crop.origin, self.crop.scale * self.crop.image.shape[1]
        return (u0, v0, u0 + side, v0 + side)


class SkillEstimator:
    """Draws the estimator's passes for one attempt (see the module docstring): the core's
    ``simulated`` skill estimator (:class:`empc_core.perception.SimulatedEstimator`), run through
    the core's passes and mean/variance (:func:`empc_core.perception.estimate`)."""

    def __init__(self, options: PerceptionOptions):
        self.options = options
        self._simulated = SimulatedEstimator(SimulatedEstimatorOptions(view_sigma=options.view_sigma))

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
        request = EstimateRequest(crop.image, crop.mask, skill, skill, points=len(ideal.points),
                                  angle=skill != "scoop",
                                  truth=SimulatedTruth(ideal.points, ideal.angle, food.bias_m, food.dropout_m,
                                                       food.angle_bias_rad, food.angle_dropout_rad))
        est = estimate(self._simulated, request, self.options.passes, rng)
        if skill == "scoop":
            return Perception(skill, est.point_passes, None, Action.scoop(*est.points), est.point_variance, None, crop)
        return Perception(skill, est.point_passes, est.angle_passes, Action(est.points, est.angle), est.point_variance,
                          est.angle_variance, crop)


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
