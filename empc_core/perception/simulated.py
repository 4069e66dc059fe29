"""Today's simulated perception as registered built-ins: the ``simulated`` skill estimator and
the ``true_masks`` segmenter. Both read what only a simulation knows (``needs_truth``).

The simulated estimator stands in for the transformer. One prediction is

    ideal + s · b + s · ε_k,   b ~ N(0, bias²),   ε_k ~ N(0, dropout²),

``b`` shared by the passes of one estimate, ``ε_k`` drawn per pass, ``s = exp(N(0, view_sigma²))``
how hard this view is (it scales both parts: a view that misleads the model also makes it less
certain, which is what lets the variance predict a miss). Its passes are drawn at once
(:meth:`SimulatedEstimator.predict_passes`) in the order the feeding domain always drew them,
so runs give the same numbers as before the estimator became a registered kind.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .estimation import EstimateRequest, Prediction

__all__ = ["SimulatedTruth", "SimulatedEstimatorOptions", "SimulatedEstimator"]


@dataclass(frozen=True, eq=False)
class SimulatedTruth:
    """What the simulated estimator reads (``EstimateRequest.truth``).

    Attributes:
        points: (P, 2) the ideal action's points, in the units of the estimate.
        angle: the ideal action's angle [rad] (ignored for a skill without one).
        bias: std of the shared point error per axis; dropout: std of a pass's point about it.
        angle_bias, angle_dropout: the same for the angle [rad].
    """

    points: np.ndarray
    angle: float
    bias: float
    dropout: float
    angle_bias: float
    angle_dropout: float


class SimulatedEstimatorOptions(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    view_sigma: float = Field(0.35, ge=0, description="log-normal sigma of the view difficulty s")


class SimulatedEstimator:
    """The simulated estimator (module docstring); refuses a request without :class:`SimulatedTruth`."""

    name = "simulated"
    needs_truth = True

    def __init__(self, options: SimulatedEstimatorOptions | None = None):
        self.options = options or SimulatedEstimatorOptions()

    def predict_passes(self, request: EstimateRequest, passes: int, rng: np.random.Generator):
        """All ``passes`` predictions: (K, P, 2) points and (K,) angles (None without an angle)."""
        truth = request.truth
        if not isinstance(truth, SimulatedTruth):
            raise ValueError("the simulated skill estimator needs the simulation's ideal action (SimulatedTruth); "
                             "on a robot, configure a lab's estimator or the example one")
        view = math.exp(rng.normal(0.0, self.options.view_sigma))
        ideal = np.asarray(truth.points, dtype=float)
        shared = rng.normal(0.0, truth.bias, ideal.shape)
        points = ideal + view * (shared + rng.normal(0.0, truth.dropout, (passes,) + ideal.shape))
        if not request.angle:
            return points, None
        angles = truth.angle + view * (rng.normal(0.0, truth.angle_bias) + rng.normal(0.0, truth.angle_dropout, passes))
        return points, angles

    def predict(self, request: EstimateRequest, rng: np.random.Generator) -> Prediction:
        """One prediction (one pass with its own view and shared error)."""
        points, angles = self.predict_passes(request, 1, rng)
        return Prediction(points[0], None if angles is None else float(angles[0]))
