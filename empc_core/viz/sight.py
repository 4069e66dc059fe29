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

A replayed log gives the same picture from its ``camera_frame`` and ``sight`` events
(:func:`logged_frame`, :func:`logged_sight`; ``run --pictures``), on the logged JPEG of the frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["MASK_COLOUR", "MASK_ALPHA", "BOX_COLOUR", "ESTIMATE_COLOUR", "DRAWN_COLOUR", "sight_image",
           "sight_markdown", "logged_frame", "logged_sight"]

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
        drawn = "; ".join(f"({u:.1f}, {v:.1f})" for u, v in np.asarray(drawn_px, dtype=float).reshape(-1, 2))
        lines.append(f"drawn (magenta): {drawn} px")
    lines.append("mask: blue")
    return "\n\n".join(lines)


def _decode(data: str) -> np.ndarray:
    import base64
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(base64.b64decode(data))))


def logged_frame(event: dict[str, Any]) -> Any:
    """The frame of a logged ``camera_frame`` event (an :class:`empc_core.perception.Frame`: the
    logged JPEG's colour, no depth, its ``k`` and ``pose`` when logged), or None when it cannot
    be read."""
    from ..perception import CameraInfo, Frame

    try:
        colour = _decode(event["data"])[..., :3]
        h, w = colour.shape[:2]
        k = np.asarray(event["k"], dtype=float).reshape(3, 3) if "k" in event else np.array(
            [[1.0, 0.0, w / 2], [0.0, 1.0, h / 2], [0.0, 0.0, 1.0]])
        pose = np.asarray(event["pose"], dtype=float).reshape(4, 4) if "pose" in event else None
    except (KeyError, TypeError, ValueError, OSError):
        return None
    return Frame(colour, np.zeros((h, w), dtype=np.float32), CameraInfo(w, h, k, str(event.get("frame_id", ""))),
                 pose, float(event.get("stamp", 0.0)), str(event.get("source", "camera")))


def logged_sight(event: dict[str, Any], frame: Any) -> Any:
    """The :class:`empc_core.perception.Sight` of a logged ``sight`` event on ``frame`` (its
    ``camera_frame``'s), or None when it cannot be read."""
    from ..perception import Sight

    try:
        mask = _decode(event["mask"]).astype(bool) if "mask" in event else None
        if mask is not None and mask.shape != frame.colour.shape[:2]:
            mask = None
        passes = np.asarray(event["passes_px"], dtype=float) if "passes_px" in event else None
        if passes is not None and (passes.ndim != 3 or passes.shape[-1] != 2):
            passes = None
        origin = tuple(float(v) for v in event.get("origin", (0.0, 0.0)))[:2]
        return Sight(frame, mask, passes, origin, float(event.get("scale", 1.0)), int(event.get("crop_px", 0)))
    except (KeyError, TypeError, ValueError, OSError):
        return None
