"""The ensemble pose estimator and the binary confidence built on its variance.

An estimate of a planar pose (x, y, yaw) is ``estimates`` noisy members (an ensemble, or
Monte-Carlo passes); member ``k`` is

    true pose + s · c · (b + ε_k),   b ~ N(0, bias²),   ε_k ~ N(0, spread²),

with the part kind's ``bias_m`` / ``spread_m`` (yaw: ``yaw_bias_rad`` / ``yaw_spread_rad``), the
skill's ``skill_noise_scale`` ``c`` and the view difficulty ``s = exp(N(0, view_sigma²))`` of this
attempt. ``b`` is shared by the members, so the mean misses by about ``s·c·bias``; since ``s``
scales both parts, a large ensemble variance predicts a large miss — which is what makes the
variance a usable confidence. Every estimate takes the same number of draws (yaw is drawn also
for parts whose yaw does not matter), so the draws after it are policy-independent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from empc_core.domain import Attempt, ConfidenceModel

from .options import PartKind, PerceptionOptions

__all__ = ["PoseEstimate", "PoseEstimator", "VarianceConfidence", "wrap_angle"]


def wrap_angle(a):
    """Angles [rad] wrapped to ``[-π, π)``."""
    return (np.asarray(a, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, eq=False)
class PoseEstimate:
    """One ensemble estimate of a planar pose.

    Attributes:
        members_xy: (K, 2) member positions [m]; ``members_yaw`` (K,) member yaws [rad].
        xy: (2,) the members' mean [m]; ``yaw`` their circular mean [rad].
        point_variance: mean squared distance of a member from ``xy`` [m²].
        yaw_variance: mean squared wrapped deviation of a member's yaw from ``yaw`` [rad²].
        keyed: whether the yaw matters (and enters the confidence).
    """

    members_xy: np.ndarray
    members_yaw: np.ndarray
    xy: np.ndarray
    yaw: float
    point_variance: float
    yaw_variance: float
    keyed: bool

    def summary(self) -> dict[str, float | list[float]]:
        """The mean and variances as JSON-serialisable values."""
        return {"estimate_xy_m": self.xy.tolist(), "estimate_yaw_rad": float(self.yaw),
                "point_variance_m2": self.point_variance, "yaw_variance_rad2": self.yaw_variance}


class PoseEstimator:
    """Draws ensemble estimates (see the module docstring)."""

    def __init__(self, options: PerceptionOptions):
        self.options = options

    def estimate(self, xy, yaw: float, kind: PartKind, skill: str, rng: np.random.Generator) -> PoseEstimate:
        """An estimate of the true pose ``xy`` (2,) [m], ``yaw`` [rad] of a ``kind`` part (or its
        hole) for ``skill``, drawn from the attempt's stream ``rng``."""
        o = self.options
        k = o.estimates
        scale = math.exp(rng.normal(0.0, o.view_sigma)) * o.skill_noise_scale[skill]
        xy = np.asarray(xy, dtype=float)
        members = xy + scale * (rng.normal(0.0, kind.bias_m, 2) + rng.normal(0.0, kind.spread_m, (k, 2)))
        yaws = yaw + scale * (rng.normal(0.0, kind.yaw_bias_rad) + rng.normal(0.0, kind.yaw_spread_rad, k))
        mean_xy = members.mean(axis=0)
        mean_yaw = math.atan2(float(np.mean(np.sin(yaws))), float(np.mean(np.cos(yaws))))
        point_variance = float(np.mean(np.sum((members - mean_xy) ** 2, axis=1)))
        yaw_variance = float(np.mean(wrap_angle(yaws - mean_yaw) ** 2))
        return PoseEstimate(members, yaws, mean_xy, mean_yaw, point_variance, yaw_variance, kind.keyed)


class VarianceConfidence(ConfidenceModel):
    """``C = 1`` iff the estimate's point variance is at most ``max_point_variance_m2`` and, for
    a keyed part, its yaw variance at most ``max_yaw_variance_rad2``; else 0. Reads only
    ``attempt.observation`` (an :class:`AssemblyObservation` with ``estimate``)."""

    def __init__(self, options: PerceptionOptions):
        self.options = options

    def confident(self, estimate: PoseEstimate) -> bool:
        """The binary confidence of ``estimate``."""
        o = self.options
        point_ok = estimate.point_variance <= o.max_point_variance_m2
        yaw_ok = not estimate.keyed or estimate.yaw_variance <= o.max_yaw_variance_rad2
        return bool(point_ok and yaw_ok)

    def confidence(self, attempt: Attempt, rng: np.random.Generator) -> float:
        return float(self.confident(attempt.observation.estimate))
