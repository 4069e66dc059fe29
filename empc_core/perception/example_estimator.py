"""An **example** skill estimator, so that the whole path runs without a trained model.

It is not a learned model and makes no claim to the paper's accuracy: it shows the contract a
lab's network fills (one stochastic prediction per call, from the crop, its mask and the skill).
One pass keeps each of the mask's pixels with probability ``1 − dropout`` (pixel dropout, the
stand-in for dropout in a network's layers), and predicts from the kept pixels' centre and main
axis (their covariance's first eigenvector):

* one point: the centre; angle: across the main axis for the skills listed in ``across`` (a
  fork's tines across a long piece), along it otherwise;
* two points: the centre ± a quarter of the extent along the main axis.

Points are pixels of the crop (``(u, v)``, tablet coordinates), angles image angles [rad]
(counter-clockwise on the screen from ``+u``). Without a mask it takes the pixels whose colour
is farther than ``colour_distance`` from the crop's border colour. Small or ragged masks give
more spread between passes, so the variance grows where the example is least sure.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .estimation import EstimateRequest, Prediction

__all__ = ["ExampleEstimatorOptions", "ExampleEstimator"]


class ExampleEstimatorOptions(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    dropout: float = Field(0.9, gt=0, lt=1, description="probability that a mask pixel is dropped in a pass")
    colour_distance: float = Field(40.0, gt=0, description="RGB distance from the border colour that is the item")
    across: tuple[str, ...] = Field((), description="skills whose angle is across the item's main axis (a fork's "
                                                    "tines across a long piece); the others' along it")


class ExampleEstimator:
    """The example estimator (module docstring)."""

    name = "example"

    def __init__(self, options: ExampleEstimatorOptions | None = None):
        self.options = options or ExampleEstimatorOptions()

    def _mask(self, request: EstimateRequest) -> np.ndarray:
        if request.mask is not None:
            return np.asarray(request.mask, dtype=bool)
        crop = np.asarray(request.crop, dtype=float)
        border = np.concatenate([crop[0], crop[-1], crop[:, 0], crop[:, -1]])
        background = np.median(border, axis=0)
        return np.linalg.norm(crop - background, axis=-1) > self.options.colour_distance

    def predict(self, request: EstimateRequest, rng: np.random.Generator) -> Prediction:
        rows, cols = np.nonzero(self._mask(request))
        if rows.size == 0:
            raise ValueError("the example estimator found no item on the crop")
        keep = rng.random(rows.size) >= self.options.dropout
        if keep.sum() < 3:
            keep[:] = True
        pixels = np.column_stack((cols[keep] + 0.5, rows[keep] + 0.5))
        centre = pixels.mean(axis=0)
        offsets = pixels - centre
        _, vectors = np.linalg.eigh(np.cov(offsets.T))
        along = vectors[:, 1]
        if along[0] < 0 or (along[0] == 0 and along[1] > 0):  # one sign for every pass (the eigenvector's is arbitrary)
            along = -along
        axis_angle = math.atan2(-along[1], along[0])  # on the screen, v down
        if request.points >= 2:
            reach = 0.25 * 2 * float(np.max(np.abs(offsets @ along)))
            points = np.vstack([centre + reach * along, centre - reach * along][: request.points])
        else:
            points = centre[None, :]
        if not request.angle:
            return Prediction(points)
        angle = axis_angle + (0.5 * math.pi if request.skill in self.options.across else 0.0)
        return Prediction(points, angle)
