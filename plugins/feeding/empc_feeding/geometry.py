"""Planar geometry of food items: the four shapes, item frames and angles modulo a period.

An item lies flat on the plate. Its frame has its origin at the item's centre and its first axis
along the item's length (the item's yaw [rad] from the plate's +x axis towards +y); points in
that frame are ``(along, across)`` [m]. A shape is the set of points of the item's footprint for
its ``size = (length, width)`` [m]:

* ``round``: the ellipse with axes ``length`` and ``width``;
* ``square``: the rectangle ``length × width``;
* ``long``: the capsule (a rectangle with semicircular ends) of total length ``length``;
* ``irregular``: the ellipse with ``lobes`` dents, as deep as ``lobe_depth`` of the radius
  (broccoli, stuffing, a pile of noodles).

Scaling a shape about its centre by ``scale`` gives the acquirable region of an item (the part a
utensil can act on without sliding off its edge).
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

__all__ = ["SHAPES", "GeometryOptions", "to_item_frame", "inside_shape", "wrap_angle"]

SHAPES: tuple[str, ...] = ("round", "square", "long", "irregular")


class GeometryOptions(BaseModel):
    """How the ``irregular`` shape is drawn; defaults in ``defaults.yaml`` (``geometry``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    irregular_lobes: int = Field(ge=2, description="dents around an irregular item's outline")
    irregular_lobe_depth: float = Field(ge=0, lt=1, description="depth of a dent as a fraction of the radius")


def to_item_frame(points, pose) -> np.ndarray:
    """Plate-frame points (N, 2) [m] in the frame of an item at ``pose = (x [m], y [m], yaw [rad])``.

    Returns:
        (N, 2) ``(along, across)`` coordinates [m].
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    x, y, yaw = (float(v) for v in pose)
    c, s = np.cos(yaw), np.sin(yaw)
    dx, dy = p[:, 0] - x, p[:, 1] - y
    return np.stack((c * dx + s * dy, -s * dx + c * dy), axis=1)


def inside_shape(local, shape: str, size, geometry: GeometryOptions, scale: float = 1.0) -> np.ndarray:
    """Whether item-frame points lie in ``shape`` of ``size`` scaled by ``scale`` about its centre.

    Args:
        local: (N, 2) item-frame points [m].
        shape: one of :data:`SHAPES`.
        size: ``(length, width)`` [m], ``length ≥ width > 0``.
        geometry: the irregular shape's lobes.
        scale: > 0; 1 is the footprint itself (the segmentation mask), < 1 a shrunk region.

    Returns:
        (N,) bool.
    """
    q = np.asarray(local, dtype=float).reshape(-1, 2)
    half_l, half_w = 0.5 * scale * float(size[0]), 0.5 * scale * float(size[1])
    u, v = q[:, 0], q[:, 1]
    if shape == "square":
        return (np.abs(u) <= half_l) & (np.abs(v) <= half_w)
    if shape == "long":
        return np.hypot(np.maximum(np.abs(u) - (half_l - half_w), 0.0), v) <= half_w
    rho = np.hypot(u / half_l, v / half_w)  # 1 on the ellipse
    if shape == "round":
        return rho <= 1.0
    if shape == "irregular":
        phi = np.arctan2(v / half_w, u / half_l)
        dent = geometry.irregular_lobe_depth * 0.5 * (1.0 - np.cos(geometry.irregular_lobes * phi))
        return rho <= 1.0 - dent
    raise ValueError(f"unknown shape {shape!r}; shapes are {list(SHAPES)}")


def wrap_angle(angle, period: float = np.pi):
    """``angle`` [rad] reduced to ``[-period/2, period/2)``; a float for a scalar, else an array.

    A fork's tines, a spoon's scooping line and a twirl look the same turned by half a turn, so
    angles of the feeding skills compare modulo π."""
    wrapped = np.mod(np.asarray(angle, dtype=float) + 0.5 * period, period) - 0.5 * period
    return float(wrapped) if wrapped.ndim == 0 else wrapped
