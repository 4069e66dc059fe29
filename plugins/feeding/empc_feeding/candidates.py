"""Spots a person can choose instead of pointing precisely: candidate points from an item's
segmentation mask, and the directions a utensil can be turned to.

The candidates come from the mask alone (what a segmentation model gives a real system): its
centre and points along and across its main axis, every one on the mask and at least
``spacing_px`` from the others, so each can be a large button on the picture. The centre of a
convex or star-shaped item lies in its acquirable region, so the right spot is always among
them (``tests/test_candidates.py`` checks every item of every plate preset), and the spots off
the centre let the person choose otherwise.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["mask_candidates", "LINE_DIRECTIONS", "ANGLE_PROMPT"]

# A fork's row of tines looks the same turned by half a turn: four lines cover every direction
# to within 22.5 degrees (image angles [rad], counter-clockwise from the right).
LINE_DIRECTIONS: tuple[dict, ...] = (
    {"label": "Up and down", "angle": math.pi / 2},
    {"label": "Slanting up to the right", "angle": math.pi / 4},
    {"label": "Side to side", "angle": 0.0},
    {"label": "Slanting up to the left", "angle": 3 * math.pi / 4},
)
ANGLE_PROMPT = "How should the fork be turned?"


def mask_candidates(mask: np.ndarray, spacing_px: float, count: int = 7, at_least: int = 1) -> list[list[float]]:
    """Up to ``count`` candidate points ``[[u, v], ...]`` [px] on the ``(H, W)`` bool ``mask``,
    numbered in reading order (top to bottom, then left to right).

    The mask's centre (the mean of its pixel centres) comes first; then points along the mask's
    main axis (its covariance's first eigenvector) and across it, ``spacing_px`` apart, out to
    80 % of the mask's extent each way; a point is kept when it falls on the mask and is at
    least ``spacing_px`` from every point kept before it. When that gives fewer than
    ``at_least`` points (a scoop needs a start and an end on a small item), the points along
    the axis are taken half a spacing off the centre instead (``±spacing/2``, ``±3·spacing/2``,
    …), still ``spacing_px`` apart, when that gives more. An empty mask has none.
    """
    spots = _spots(mask, spacing_px, count, 0.0)
    if len(spots) < at_least:
        shifted = _spots(mask, spacing_px, count, 0.5)
        spots = shifted if len(shifted) > len(spots) else spots
    return spots


def _spots(mask: np.ndarray, spacing_px: float, count: int, shift: float) -> list[list[float]]:
    """The spots of :func:`mask_candidates`, the points along the axis at ``(k + shift)``
    spacings from the centre (``shift`` 0: the centre itself first)."""
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        return []
    pixels = np.column_stack((cols + 0.5, rows + 0.5))
    centre = pixels.mean(axis=0)
    offsets = pixels - centre
    if len(pixels) > 1:
        _, vectors = np.linalg.eigh(np.cov(offsets.T))
        along, across = vectors[:, 1], vectors[:, 0]  # eigh sorts the eigenvalues ascending
    else:
        along, across = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    reach_along = 0.8 * np.max(np.abs(offsets @ along))
    reach_across = 0.8 * np.max(np.abs(offsets @ across))
    wanted = [centre] if shift == 0.0 else []
    steps = [k + shift for k in range(0 if shift else 1, int(reach_along // spacing_px) + 2)]
    for d in (d * spacing_px for d in steps if d * spacing_px <= max(reach_along, spacing_px * shift)):
        wanted += [centre + d * along, centre - d * along]
    if shift == 0.0:
        for k in range(1, int(reach_across // spacing_px) + 1):
            wanted += [centre + k * spacing_px * across, centre - k * spacing_px * across]
    height, width = mask.shape
    kept: list[np.ndarray] = []
    for point in wanted:
        u, v = int(math.floor(point[0])), int(math.floor(point[1]))
        if not (0 <= u < width and 0 <= v < height and mask[v, u]):
            continue
        if all(np.hypot(*(point - other)) >= spacing_px - 1e-6 for other in kept):
            kept.append(point)
        if len(kept) == count:
            break
    kept.sort(key=lambda p: (round(p[1] / spacing_px), p[0]))
    return [[round(float(p[0]), 1), round(float(p[1]), 1)] for p in kept]
