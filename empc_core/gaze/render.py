"""Frames of a known head turn, made from one photograph of a face: the face region is mapped
onto an ellipsoid (a rough head), turned by a known pitch, yaw and roll, and seen again by an
orthographic camera; the rest of the photograph stays as it was.

This is how the project tests head pose on real facial texture without shipping or downloading
any video: the photograph is scikit-image's ``astronaut()`` (in the ``test`` extra). It is an
approximation of a turning head — an ellipsoid has no nose of its own, so the nose's depth comes
from the photograph's shading alone — and ``docs/study.md`` states the error it leaves.
"""

from __future__ import annotations

import numpy as np

from .headpose import rotation_from_euler

__all__ = ["turn_face"]


def turn_face(image: np.ndarray, centre: tuple[float, float], axes: tuple[float, float, float],
              pitch: float = 0.0, yaw: float = 0.0, roll: float = 0.0) -> np.ndarray:
    """``image`` (shape (H, W, 3), uint8) with the ellipsoid of semi-axes ``axes`` = (a, b, c)
    pixels (across, down, deep) centred at ``centre`` = (x, y) turned by pitch, yaw, roll [deg]
    (the conventions of :mod:`.headpose`); the same shape and dtype."""
    import cv2

    h, w = image.shape[:2]
    cx, cy = centre
    a, b, c = axes
    rt = rotation_from_euler(pitch, yaw, roll).T  # camera -> object
    u, v = np.meshgrid(np.arange(w, dtype=np.float64) - cx, np.arange(h, dtype=np.float64) - cy)
    # the ray (u, v, s) in the object's frame: o + s·d
    o = u[..., None] * rt[:, 0] + v[..., None] * rt[:, 1]
    d = rt[:, 2]
    scale = np.array([1 / a ** 2, 1 / b ** 2, 1 / c ** 2])
    qa = float(np.sum(d * d * scale))
    qb = 2 * np.sum(o * d * scale, axis=-1)
    qc = np.sum(o * o * scale, axis=-1) - 1
    disc = qb ** 2 - 4 * qa * qc
    hit = disc >= 0
    s = (-qb - np.sqrt(np.where(hit, disc, 0))) / (2 * qa)  # the nearer intersection (toward the camera)
    p = o + s[..., None] * d
    map_x = np.where(hit, p[..., 0] + cx, u + cx).astype(np.float32)
    map_y = np.where(hit, p[..., 1] + cy, v + cy).astype(np.float32)
    return cv2.remap(image, map_x, map_y, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
