"""The cropped bounding-box image of an item, its segmentation mask and the pixel mapping.

The plate is seen from straight above with the arm at the bottom of the image: image up is the
plate's +x, image left its +y. A crop is square, centred on the item. Pixel coordinates are
``(u, v)`` [px], ``u`` to the right (columns) and ``v`` down (rows); pixel ``(row i, column j)``
covers ``[j, j+1) × [i, i+1)``, its centre is ``(j + 0.5, i + 0.5)``. An angle on the image is
0 along ``+u`` and positive counter-clockwise as seen on the screen (the tablet's convention);
a plate angle is 0 along +x (image up), so ``image angle = plate angle + π/2``.

The image shows the plate (and the table beyond its rim) and the item in its food's colour; the
mask is the item's footprint, what a segmentation model returns for it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .geometry import GeometryOptions, inside_shape, to_item_frame, wrap_angle
from .plates import RGB, FoodItem, FoodType, Plate

__all__ = ["RenderOptions", "Crop", "render_crop", "render_plate"]


class RenderOptions(BaseModel):
    """How the plate image is drawn; defaults in ``defaults.yaml`` (``render``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    crop_px: int = Field(ge=8, le=2048, description="side of the square crop [px]")
    px_per_m: float = Field(gt=0, description="image scale [px/m]")
    plate_colour: RGB = Field(description="RGB of the plate, 0-255")
    table_colour: RGB = Field(description="RGB of the table beyond the plate's rim, 0-255")


@dataclass(frozen=True, eq=False)
class Crop:
    """A square crop of the plate image around one item.

    Attributes:
        centre: (2,) plate-frame point [m] at the crop's centre.
        px_per_m: image scale [px/m].
        image: (H, W, 3) uint8 RGB, ``H = W``.
        mask: (H, W) bool, the item's segmentation mask.

    The arrays are read-only: one crop serves every attempt and query on its item.
    """

    centre: np.ndarray
    px_per_m: float
    image: np.ndarray
    mask: np.ndarray

    def to_px(self, points) -> np.ndarray:
        """Plate-frame points (N, 2) [m] as image points (N, 2) ``(u, v)`` [px]."""
        return _to_px(points, self.centre, self.px_per_m, self.mask.shape[0])

    def from_px(self, pixels) -> np.ndarray:
        """Image points (N, 2) ``(u, v)`` [px] as plate-frame points (N, 2) [m]; inverse of :meth:`to_px`."""
        return _from_px(pixels, self.centre, self.px_per_m, self.mask.shape[0])

    @staticmethod
    def angle_to_image(angle: float) -> float:
        """A plate-frame angle [rad] as an image angle [rad] in ``[-π, π)``."""
        return float(wrap_angle(angle + 0.5 * np.pi, 2.0 * np.pi))

    @staticmethod
    def angle_from_image(angle: float) -> float:
        """An image angle [rad] as a plate-frame angle [rad] in ``[-π, π)``; inverse of :meth:`angle_to_image`."""
        return float(wrap_angle(angle - 0.5 * np.pi, 2.0 * np.pi))

    def in_mask(self, points) -> np.ndarray:
        """Whether plate-frame points (N, 2) [m] fall on a mask pixel; (N,) bool (False off the crop)."""
        uv = np.floor(self.to_px(points)).astype(int)
        h, w = self.mask.shape
        on = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        hit = np.zeros(len(uv), dtype=bool)
        hit[on] = self.mask[uv[on, 1], uv[on, 0]]
        return hit


def render_crop(plate: Plate, item: FoodItem, food: FoodType, options: RenderOptions,
                geometry: GeometryOptions) -> Crop:
    """The crop around ``item`` (drawn in ``food``'s colour) on ``plate``."""
    n = options.crop_px
    centre = np.array(item.pose[:2], dtype=float)
    jj, ii = np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5)  # pixel centres, row by row
    points = _from_px(np.column_stack((jj.ravel(), ii.ravel())), centre, options.px_per_m, n)
    mask = inside_shape(to_item_frame(points, item.pose), item.shape, item.size, geometry).reshape(n, n)
    on_plate = (np.hypot(points[:, 0], points[:, 1]) <= plate.radius).reshape(n, n)
    image = np.empty((n, n, 3), dtype=np.uint8)
    image[:] = options.table_colour
    image[on_plate] = options.plate_colour
    image[mask] = food.colour
    image.setflags(write=False)
    mask.setflags(write=False)
    centre.setflags(write=False)
    return Crop(centre, options.px_per_m, image, mask)


def _to_px(points, centre: np.ndarray, px_per_m: float, n: int) -> np.ndarray:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.column_stack((0.5 * n - (p[:, 1] - centre[1]) * px_per_m, 0.5 * n - (p[:, 0] - centre[0]) * px_per_m))


def _from_px(pixels, centre: np.ndarray, px_per_m: float, n: int) -> np.ndarray:
    q = np.asarray(pixels, dtype=float).reshape(-1, 2)
    return np.column_stack((centre[0] - (q[:, 1] - 0.5 * n) / px_per_m, centre[1] - (q[:, 0] - 0.5 * n) / px_per_m))


_HIGHLIGHT = np.array([255, 213, 0], dtype=np.uint8)
_OUTLINE = np.array([25, 25, 25], dtype=np.uint8)


def render_plate(plate: Plate, foods: dict[str, FoodType], options: RenderOptions, geometry: GeometryOptions,
                 highlight: FoodItem | None = None, size_px: int = 320) -> np.ndarray:
    """The whole plate seen from above, ``size_px`` square (H, W, 3) uint8, in the crop's
    orientation (image up = the plate's +x), every item in its food's colour and ``highlight``
    ringed in yellow: the tablet's "where it is on the plate" picture."""
    n = int(size_px)
    px_per_m = n / (2.15 * plate.radius)
    centre = np.zeros(2)
    jj, ii = np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5)
    points = _from_px(np.column_stack((jj.ravel(), ii.ravel())), centre, px_per_m, n)
    image = np.empty((n * n, 3), dtype=np.uint8)
    image[:] = options.table_colour
    image[np.hypot(points[:, 0], points[:, 1]) <= plate.radius] = options.plate_colour
    for item in plate.items:
        image[inside_shape(to_item_frame(points, item.pose), item.shape, item.size, geometry)] = foods[item.food].colour
    if highlight is not None:
        r = 0.5 * max(highlight.size) * px_per_m + 6.0
        d = np.hypot(*(points - np.asarray(highlight.pose[:2])).T) * px_per_m
        image[(d >= r - 1.5) & (d <= r + 5.5)] = _OUTLINE
        image[(d >= r) & (d <= r + 4.0)] = _HIGHLIGHT
    return image.reshape(n, n, 3)
