"""The monitor's picture of what the robot sees: a decision's camera frame with the item's mask,
the question's crop, the skill estimator's passes, their mean and spread, and the person's drawn
point (an :class:`empc_core.perception.Sight`).

Drawn with numpy alone, on the frame's own pixels (pixel (row i, column j) has its centre at
``(j + ½, i + ½)``):

* the mask: each mask pixel blended with :data:`MASK_COLOUR`, ``c' = round((1 − α) c + α m)``,
  ``α =`` :data:`MASK_ALPHA`;
* the crop's square: a one-pixel outline in :data:`BOX_COLOUR`;
* the estimator: every pass a dot of radius 1.5 px, the mean a disc of radius 4 px, and a ring of
  radius ``s_p`` (the spread, at least 3 px) about it, all in :data:`ESTIMATE_COLOUR`;
* the drawn point: a disc of radius 5 px in :data:`DRAWN_COLOUR`, drawn last.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["MASK_COLOUR", "MASK_ALPHA", "BOX_COLOUR", "ESTIMATE_COLOUR", "DRAWN_COLOUR", "sight_image",
           "sight_markdown"]

MASK_COLOUR = (0, 190, 255)
MASK_ALPHA = 0.45
BOX_COLOUR = (255, 255, 255)
ESTIMATE_COLOUR = (255, 140, 0)
DRAWN_COLOUR = (230, 0, 200)
ESTIMATE_RADIUS_PX = 4.0
PASS_RADIUS_PX = 1.5
RING_MIN_PX = 3.0
RING_WIDTH_PX = 1.5
DRAWN_RADIUS_PX = 5.0


def _window(image: np.ndarray, centre, reach: float):
    """The rows, columns and pixel-centre distances from ``centre`` of the pixels within
    ``reach`` of it (a view into ``image``), or None off the image."""
    h, w = image.shape[:2]
    u, v = float(centre[0]), float(centre[1])
    if not (np.isfinite(u) and np.isfinite(v)):
        return None
    j0, j1 = max(0, int(np.floor(u - reach))), min(w, int(np.ceil(u + reach)) + 1)
    i0, i1 = max(0, int(np.floor(v - reach))), min(h, int(np.ceil(v + reach)) + 1)
    if j0 >= j1 or i0 >= i1:
        return None
    rows, cols = np.mgrid[i0:i1, j0:j1]
    return (slice(i0, i1), slice(j0, j1)), np.hypot(cols + 0.5 - u, rows + 0.5 - v)


def _disc(image: np.ndarray, centre, radius: float, colour) -> None:
    found = _window(image, centre, radius)
    if found is not None:
        where, d = found
        image[where][d <= radius] = colour


def _ring(image: np.ndarray, centre, radius: float, width: float, colour) -> None:
    found = _window(image, centre, radius + width)
    if found is not None:
        where, d = found
        image[where][np.abs(d - radius) <= width / 2] = colour


def _box(image: np.ndarray, box, colour) -> None:
    h, w = image.shape[:2]
    u0, v0, u1, v1 = (int(np.floor(x)) for x in box)
    cu0, cu1 = max(0, u0), min(w - 1, u1)
    cv0, cv1 = max(0, v0), min(h - 1, v1)
    if cu0 > cu1 or cv0 > cv1:
        return
    for v in (v0, v1):
        if 0 <= v < h:
            image[v, cu0:cu1 + 1] = colour
    for u in (u0, u1):
        if 0 <= u < w:
            image[cv0:cv1 + 1, u] = colour


def sight_image(sight: Any, drawn_px=None) -> np.ndarray:
    """The frame of ``sight`` with its mask, crop, estimate and ``drawn_px`` ((N, 2) frame px,
    the person's points, or None) drawn on it (module docstring); (H, W, 3) uint8, a new array."""
    colour = np.asarray(sight.frame.colour)
    if colour.ndim == 2:
        colour = np.repeat(colour[..., None], 3, axis=-1)
    image = np.array(colour[..., :3], dtype=np.uint8)
    mask = sight.mask
    if mask is not None and np.shape(mask) == image.shape[:2]:
        mask = np.asarray(mask, dtype=bool)
        blended = (1.0 - MASK_ALPHA) * image[mask].astype(float) + MASK_ALPHA * np.asarray(MASK_COLOUR, dtype=float)
        image[mask] = np.clip(np.rint(blended), 0, 255).astype(np.uint8)
    if sight.box is not None:
        _box(image, sight.box, BOX_COLOUR)
    if sight.passes_px is not None:
        for point in np.asarray(sight.passes_px, dtype=float).reshape(-1, 2):
            _disc(image, point, PASS_RADIUS_PX, ESTIMATE_COLOUR)
        for point, spread in zip(sight.estimate_px, sight.spread_px):
            _ring(image, point, max(float(spread), RING_MIN_PX), RING_WIDTH_PX, ESTIMATE_COLOUR)
            _disc(image, point, ESTIMATE_RADIUS_PX, ESTIMATE_COLOUR)
    if drawn_px is not None:
        for point in np.asarray(drawn_px, dtype=float).reshape(-1, 2):
            _disc(image, point, DRAWN_RADIUS_PX, DRAWN_COLOUR)
    return image


def sight_markdown(sight: Any, t: Any, attempt: Any, drawn_px=None) -> str:
    """The picture's caption: which decision, the frame, the estimate ± spread and the drawn point [px]."""
    frame = sight.frame
    width, height = frame.size
    lines = [f"step {t}, attempt {attempt}: {frame.source or 'camera'} frame {width}×{height} px, "
             f"stamp {float(frame.stamp):.3f}"]
    if sight.passes_px is not None:
        est = "; ".join(f"({u:.1f}, {v:.1f}) ± {s:.1f}" for (u, v), s in zip(sight.estimate_px, sight.spread_px))
        lines.append(f"estimate (orange, {len(sight.passes_px)} passes): {est} px")
    if drawn_px is not None:
        lines.append("drawn (magenta): " + "; ".join(f"({u:.1f}, {v:.1f})" for u, v in np.asarray(drawn_px).reshape(-1, 2))
                     + " px")
    lines.append("mask: blue")
    return "\n\n".join(lines)
