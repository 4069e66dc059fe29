"""A drawing answer's marks on the question's picture (the monitor shows what the user drew).

Pixel coordinates are continuous: ``(0, 0)``
is the image's top-left corner, ``x`` grows to the right and ``y`` downwards [px]; the
centre of pixel ``(i, j)`` (row, column) is ``(j + 0.5, i + 0.5)``. An angle is in [rad],
0 along ``+x`` (to the right) and positive counter-clockwise as seen on the screen.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = ["draw_marks", "blank_canvas"]

_POINT_FILL = np.array([255, 214, 0], dtype=np.uint8)
_POINT_EDGE = np.array([20, 20, 20], dtype=np.uint8)
_ANGLE_COLOR = np.array([230, 30, 120], dtype=np.uint8)


def blank_canvas(height: int = 480, width: int = 640) -> np.ndarray:
    """A light grey canvas with a faint 40 px grid, (height, width, 3) uint8: the drawing
    surface of a points query that comes without an image."""
    canvas = np.full((height, width, 3), 236, dtype=np.uint8)
    canvas[::40, :] = 210
    canvas[:, ::40] = 210
    return canvas


def draw_marks(image: np.ndarray, points: Sequence[Sequence[float]], angle: float | None = None) -> np.ndarray:
    """A copy of ``image`` (H, W, 3) uint8 with the marks: each point [px] as a disc (the first
    one larger), consecutive points joined by a line, and, when ``angle`` [rad] is given, an
    arrow through the first point along that angle."""
    out = np.array(image[..., :3], dtype=np.uint8, copy=True)
    height, width = out.shape[:2]
    radius = max(4.0, min(height, width) / 40.0)
    thickness = max(1.5, radius / 3.0)
    for (xa, ya), (xb, yb) in zip(points[:-1], points[1:]):
        _segment(out, (xa, ya), (xb, yb), thickness, _POINT_EDGE)
    if angle is not None and points:
        x0, y0 = points[0]
        half = 0.35 * min(height, width)
        dx, dy = math.cos(angle), -math.sin(angle)
        _segment(out, (x0 - half * dx, y0 - half * dy), (x0 + half * dx, y0 + half * dy), thickness, _ANGLE_COLOR)
        tip = (x0 + half * dx, y0 + half * dy)
        for side in (1.0, -1.0):
            back = (tip[0] - 2.5 * radius * (dx - side * 0.6 * dy), tip[1] - 2.5 * radius * (dy + side * 0.6 * dx))
            _segment(out, back, tip, thickness, _ANGLE_COLOR)
    for k, (x, y) in enumerate(points):
        r = radius * (1.0 if k == 0 else 0.8)
        _disc(out, (x, y), r, _POINT_EDGE)
        _disc(out, (x, y), r - max(1.5, r / 4.0), _POINT_FILL)
    return out


def _window(out: np.ndarray, xs: Sequence[float], ys: Sequence[float], pad: float):
    """Pixel-centre grids of the part of ``out`` within ``pad`` [px] of the given extent."""
    height, width = out.shape[:2]
    x0, x1 = max(0, int(math.floor(min(xs) - pad))), min(width, int(math.ceil(max(xs) + pad)) + 1)
    y0, y1 = max(0, int(math.floor(min(ys) - pad))), min(height, int(math.ceil(max(ys) + pad)) + 1)
    if x0 >= x1 or y0 >= y1:
        return None
    yy, xx = np.mgrid[y0:y1, x0:x1]
    return (slice(y0, y1), slice(x0, x1)), xx + 0.5, yy + 0.5


def _disc(out: np.ndarray, centre: Sequence[float], r: float, color: np.ndarray) -> None:
    window = _window(out, [centre[0]], [centre[1]], r + 1.0)
    if window is not None:
        region, cx, cy = window
        out[region][np.hypot(cx - centre[0], cy - centre[1]) <= r] = color


def _segment(out: np.ndarray, a: Sequence[float], b: Sequence[float], thickness: float, color: np.ndarray) -> None:
    window = _window(out, [a[0], b[0]], [a[1], b[1]], thickness + 1.0)
    if window is None:
        return
    region, cx, cy = window
    ab = np.array([b[0] - a[0], b[1] - a[1]])
    length2 = float(ab @ ab)
    s = np.zeros_like(cx) if length2 == 0 else np.clip(((cx - a[0]) * ab[0] + (cy - a[1]) * ab[1]) / length2, 0, 1)
    dist = np.hypot(cx - (a[0] + s * ab[0]), cy - (a[1] + s * ab[1]))
    out[region][dist <= thickness] = color
