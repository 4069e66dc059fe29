"""The skill estimator and the paper's confidence on it.

A skill estimator predicts a skill's parameters from an item's crop and the skill's description
(in the paper, a vision-language-action transformer run with dropout active). The lab's model
is a Python object with one method, :meth:`SkillEstimator.predict`, giving **one** stochastic
prediction; the core runs it ``passes`` times (16 in the paper, Monte-Carlo dropout), takes the
mean as the action and the variance as the uncertainty (:func:`estimate`), and the paper's rule
(:func:`assess`) makes the binary confidence:

    C = 1  iff  Var_points ≤ σ²_p,max  and  Var_angle ≤ σ²_θ,max  and (skewer, scoop) every
                predicted point lies in the item's mask.

With K passes of P points each, ``x_k ∈ R^{P×2}``: ``x̄ = (1/K) Σ_k x_k`` and
``Var_points = (1/(K P)) Σ_k Σ_p ‖x_kp − x̄_p‖²``; angles (modulo ``period``, π for a utensil's
line) average circularly, ``θ̄ = atan2(mean sin(2π θ_k/period), mean cos(2π θ_k/period)) ·
period/2π``, and ``Var_angle = (1/K) Σ_k wrap(θ_k − θ̄)²``. The points and angles are in the
estimator's units (pixels of the crop for a lab's model, or whatever the thresholds are in).

A model that can run its passes at once (a batch through the network) may also give
:meth:`SkillEstimator.predict_passes`; the wrapper uses it when it is there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["EstimateRequest", "Prediction", "SkillEstimator", "Estimate", "Assessment", "estimate", "assess",
           "circular_mean", "wrap"]


@dataclass(frozen=True, eq=False)
class EstimateRequest:
    """What an estimator is given for one estimate.

    Attributes:
        crop: (H, W, 3) uint8 RGB, the item's bounding-box image.
        mask: (H, W) bool, the item's segmentation mask on the crop, or None.
        skill: the skill's name (``"skewer"``, ``"scoop"``, ...).
        description: the skill's text, as a language-conditioned model reads it.
        points: how many points the skill needs (P).
        angle: whether the skill has an angle.
        truth: what only a simulation knows (the ideal action, the error model); None on a robot.
            An estimator that needs it sets ``needs_truth = True`` and is refused without it.
    """

    crop: np.ndarray
    mask: np.ndarray | None
    skill: str
    description: str
    points: int = 1
    angle: bool = True
    truth: Any = None


@dataclass(frozen=True, eq=False)
class Prediction:
    """One stochastic prediction: ``points`` (P, 2) and ``angle`` (or None for a skill without one)."""

    points: np.ndarray
    angle: float | None = None


@runtime_checkable
class SkillEstimator(Protocol):
    """A lab's skill-parameter model. ``predict(request, rng)`` returns one stochastic
    :class:`Prediction` (dropout active); ``rng`` is the attempt's stream, for a model whose
    randomness the run should reproduce (a torch model may use its own)."""

    def predict(self, request: EstimateRequest, rng: np.random.Generator) -> Prediction: ...


@dataclass(frozen=True, eq=False)
class Estimate:
    """The estimate of ``passes`` predictions.

    Attributes:
        point_passes: (K, P, 2) every pass's points.
        angle_passes: (K,) every pass's angle, or None.
        points: (P, 2) their mean, the action's points.
        angle: the circular mean of the angles modulo ``period``, or None.
        point_variance: mean squared distance of a pass's point from the mean point (see the module).
        angle_variance: mean squared wrapped deviation of the angles, or None.
    """

    point_passes: np.ndarray
    angle_passes: np.ndarray | None
    points: np.ndarray
    angle: float | None
    point_variance: float
    angle_variance: float | None
    extra: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Assessment:
    """The parts of the confidence: ``point_variance_ok``, ``angle_variance_ok`` (True without an
    angle), ``in_mask`` (None for a skill without the check) and ``confident`` (all of them)."""

    point_variance_ok: bool
    angle_variance_ok: bool
    in_mask: bool | None
    confident: bool


def wrap(angle, period: float = math.pi):
    """``angle`` reduced to ``[-period/2, period/2)``."""
    wrapped = np.mod(np.asarray(angle, dtype=float) + 0.5 * period, period) - 0.5 * period
    return float(wrapped) if wrapped.ndim == 0 else wrapped


def circular_mean(angles, period: float = math.pi) -> float:
    """The mean of ``angles`` modulo ``period`` (for π: the circular mean of the doubled angles, halved)."""
    a = np.asarray(angles, dtype=float)
    scale = 2.0 * math.pi / period
    return math.atan2(float(np.mean(np.sin(scale * a))), float(np.mean(np.cos(scale * a)))) / scale


def estimate(estimator: Any, request: EstimateRequest, passes: int, rng: np.random.Generator,
             period: float = math.pi) -> Estimate:
    """Run ``estimator`` ``passes`` times on ``request`` and combine (the module docstring).

    Raises ``ValueError`` naming the estimator when a prediction is not ``points`` (P, 2) finite
    (and, for a skill with an angle, a finite angle)."""
    if passes < 2:
        raise ValueError(f"passes must be at least 2 for a variance, got {passes}")
    name = getattr(estimator, "name", type(estimator).__name__)
    batch = getattr(estimator, "predict_passes", None)
    if batch is not None:
        points, angles = batch(request, passes, rng)
        points = np.asarray(points, dtype=float)
        angles = None if angles is None else np.asarray(angles, dtype=float)
    else:
        got = [estimator.predict(request, rng) for _ in range(passes)]
        try:
            points = np.stack([np.asarray(p.points, dtype=float).reshape(request.points, 2) for p in got])
        except (ValueError, TypeError, AttributeError):
            raise ValueError(f"skill estimator {name!r}: each prediction must have {request.points} point(s) (u, v)") \
                from None
        angles = np.array([float(p.angle) for p in got]) if request.angle and all(
            p.angle is not None for p in got) else None
    if points.shape != (passes, request.points, 2) or not np.all(np.isfinite(points)):
        raise ValueError(f"skill estimator {name!r}: the passes' points must be finite, shape "
                         f"({passes}, {request.points}, 2); got {points.shape}")
    if request.angle and (angles is None or angles.shape != (passes,) or not np.all(np.isfinite(angles))):
        raise ValueError(f"skill estimator {name!r}: skill {request.skill!r} needs a finite angle in every pass")
    mean_points = points.mean(axis=0)
    point_variance = float(np.mean(np.sum((points - mean_points) ** 2, axis=-1)))
    if not request.angle:
        return Estimate(points, None, mean_points, None, point_variance, None)
    mean_angle = circular_mean(angles, period)
    angle_variance = float(np.mean(wrap(angles - mean_angle, period) ** 2))
    return Estimate(points, angles, mean_points, mean_angle, point_variance, angle_variance)


def assess(est: Estimate, max_point_variance: float, max_angle_variance: float,
           points_in_mask: np.ndarray | None) -> Assessment:
    """The paper's rule on ``est``: ``points_in_mask`` is (P,) bool, whether each of the mean
    points lies in the item's mask, for a skill with the check (skewer, scoop), else None."""
    point_ok = est.point_variance <= max_point_variance
    angle_ok = est.angle_variance is None or est.angle_variance <= max_angle_variance
    in_mask = None if points_in_mask is None else bool(np.all(points_in_mask))
    return Assessment(point_ok, angle_ok, in_mask, point_ok and angle_ok and in_mask is not False)
