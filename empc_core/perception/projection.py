"""Drawn points back into 3-D: a pixel through the aligned depth, the intrinsics and the camera
pose to the robot's base frame, and a drawn angle to a rotation on the plate.

Pixels are in the tablet's coordinates (:mod:`.frames`: pixel (row i, column j) covers
``[j, j+1) × [i, i+1)``); ``K``'s are the ROS / OpenCV ones, where pixel column j is centred at
``u = j``, so ``u_K = u - 0.5``. For a pixel ``(u, v)`` with depth ``z`` [m] (the optical
z-coordinate, as RealSense and the Gen3's vision module give aligned depth):

    p_camera = z · ((u_K - c_x) / f_x, (v_K - c_y) / f_y, 1),   p_base = R · p_camera + t,

``(R, t)`` the optical frame's pose in the base frame at the frame's time. A pixel without depth
(0 or NaN: a shiny spot, an edge) takes the depth of the nearest pixel with one within
``radius_px``; with none, :class:`NoDepth` says why, for the question to ask again.

A drawn angle ``θ`` (on the screen, counter-clockwise from ``+u``) is a direction on the image;
the utensil's rotation is that direction projected on the plate: the line through the drawn
point along ``θ`` is cast onto the plane through the 3-D point with normal ``n`` (the plate's,
default the base's z), and its heading there (about ``n``, from the base's x towards its y,
modulo π) is the rotation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .frames import Frame

__all__ = ["NoDepth", "BasePoint", "back_project", "project", "valid_depth", "nearest_depth", "pixel_to_base",
           "ray_to_plane", "drawn_angle_to_yaw"]


class NoDepth(ValueError):
    """A drawn pixel has no valid depth within the search radius; the message says so in words."""


@dataclass(frozen=True)
class BasePoint:
    """A drawn pixel in 3-D.

    Attributes:
        point: (3,) in the base frame [m].
        depth_m: the depth used [m].
        depth_pixel: ``(column, row)`` of the pixel whose depth was used.
        offset_px: how far that pixel's centre is from the drawn point [px] (0 < ... when the
            drawn pixel had no depth of its own).
    """

    point: np.ndarray
    depth_m: float
    depth_pixel: tuple[int, int]
    offset_px: float


def back_project(pixels, depth_m, k: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) ``(u, v)`` [px, tablet coordinates] at optical depths (N,) [m] as points
    (N, 3) in the optical frame [m]."""
    uv = np.asarray(pixels, dtype=float).reshape(-1, 2)
    z = np.asarray(depth_m, dtype=float).reshape(-1)
    fx, fy, cx, cy = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
    x = (uv[:, 0] - 0.5 - cx) / fx
    y = (uv[:, 1] - 0.5 - cy) / fy
    return np.column_stack((x * z, y * z, z))


def project(points_base, pose: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Base-frame points (N, 3) [m] on the image of a camera at ``pose`` (4, 4) with ``k``:
    pixels (N, 2) ``(u, v)`` [px, tablet coordinates] and their optical depths (N,) [m]."""
    p = np.asarray(points_base, dtype=float).reshape(-1, 3)
    r, t = pose[:3, :3], pose[:3, 3]
    cam = (p - t) @ r  # R^T (p - t), row by row
    z = cam[:, 2]
    u = k[0, 0] * cam[:, 0] / z + k[0, 2] + 0.5
    v = k[1, 1] * cam[:, 1] / z + k[1, 2] + 0.5
    return np.column_stack((u, v)), z


def valid_depth(depth: np.ndarray) -> np.ndarray:
    """(H, W) bool: where the depth [m] is finite and positive."""
    return np.isfinite(depth) & (depth > 0)


def nearest_depth(depth: np.ndarray, pixel, radius_px: float) -> tuple[float, tuple[int, int], float] | None:
    """The depth [m] of the pixel nearest ``pixel`` ``(u, v)`` [px] whose depth is valid, within
    ``radius_px`` of it (pixel centres), its ``(column, row)`` and its distance [px]: the drawn
    pixel itself first (distance 0), then the nearest centre, ties in reading order; None when
    there is none."""
    u, v = float(pixel[0]), float(pixel[1])
    h, w = depth.shape
    j0, i0 = int(math.floor(u)), int(math.floor(v))
    if 0 <= j0 < w and 0 <= i0 < h and np.isfinite(depth[i0, j0]) and depth[i0, j0] > 0:
        return float(depth[i0, j0]), (j0, i0), 0.0
    r = int(math.ceil(radius_px)) + 1
    rows = np.arange(max(0, i0 - r), min(h, i0 + r + 1))
    cols = np.arange(max(0, j0 - r), min(w, j0 + r + 1))
    if rows.size == 0 or cols.size == 0:
        return None
    jj, ii = np.meshgrid(cols, rows)
    d = np.hypot(jj + 0.5 - u, ii + 0.5 - v)
    ok = valid_depth(depth[ii, jj]) & (d <= radius_px)
    if not ok.any():
        return None
    flat = np.flatnonzero(ok.ravel())
    best = flat[np.argmin(d.ravel()[flat])]  # argmin keeps the first of equals: reading order
    i, j = int(ii.ravel()[best]), int(jj.ravel()[best])
    return float(depth[i, j]), (j, i), float(d.ravel()[best])


def pixel_to_base(frame: Frame, pixel, radius_px: float = 3.0) -> BasePoint:
    """The drawn ``pixel`` ``(u, v)`` [px] of ``frame`` as a base-frame point (see the module
    docstring); :class:`NoDepth` when no pixel within ``radius_px`` has a depth."""
    width, height = frame.size
    u, v = float(pixel[0]), float(pixel[1])
    if not (math.isfinite(u) and math.isfinite(v) and 0 <= u < width and 0 <= v < height):
        raise NoDepth(f"the point ({u:.0f}, {v:.0f}) is not on the {width}x{height} picture")
    found = nearest_depth(frame.depth, (u, v), radius_px)
    if found is None:
        raise NoDepth(f"the camera measured no depth within {radius_px:g} px of the point ({u:.0f}, {v:.0f}); "
                      "please choose a spot nearby")
    z, used, offset = found
    cam = back_project([[u, v]], [z], frame.info.k)[0]
    point = frame.pose[:3, :3] @ cam + frame.pose[:3, 3]
    return BasePoint(point, z, used, offset)


def ray_to_plane(frame: Frame, pixel, plane_point, plane_normal=(0.0, 0.0, 1.0)) -> np.ndarray | None:
    """Where the ray of ``pixel`` ``(u, v)`` [px] meets the plane through ``plane_point`` (3,) [m]
    with normal ``plane_normal`` (base frame); (3,) [m], or None when the ray is parallel to it or
    meets it behind the camera."""
    k, pose = frame.info.k, frame.pose
    direction = pose[:3, :3] @ back_project([pixel], [1.0], k)[0]
    origin = pose[:3, 3]
    n = np.asarray(plane_normal, dtype=float)
    denom = float(direction @ n)
    if abs(denom) < 1e-12:
        return None
    s = float((np.asarray(plane_point, dtype=float) - origin) @ n) / denom
    return origin + s * direction if s > 0 else None


def drawn_angle_to_yaw(frame: Frame, pixel, image_angle: float, point_base, plane_normal=(0.0, 0.0, 1.0),
                       step_px: float = 10.0) -> float:
    """The utensil's rotation [rad] for a line drawn at ``image_angle`` [rad] (screen,
    counter-clockwise from ``+u``) through ``pixel``, whose 3-D point is ``point_base`` (3,) [m]:
    the line's heading on the plane through that point with normal ``plane_normal``, about the
    normal from the base's x towards its y, in ``[-π/2, π/2)`` (a utensil's line looks the same
    turned by half a turn). The base's x and y must not be parallel to the normal."""
    u, v = float(pixel[0]), float(pixel[1])
    ahead = (u + step_px * math.cos(image_angle), v - step_px * math.sin(image_angle))
    behind = (u - step_px * math.cos(image_angle), v + step_px * math.sin(image_angle))
    a = ray_to_plane(frame, ahead, point_base, plane_normal)
    b = ray_to_plane(frame, behind, point_base, plane_normal)
    if a is None or b is None:
        raise NoDepth("the drawn direction cannot be placed on the plate from this view")
    n = np.asarray(plane_normal, dtype=float)
    n = n / np.linalg.norm(n)
    line = a - b
    line = line - (line @ n) * n
    ex = np.array([1.0, 0.0, 0.0]) - n[0] * n
    ex /= np.linalg.norm(ex)
    ey = np.cross(n, ex)
    yaw = math.atan2(float(line @ ey), float(line @ ex))
    return float(np.mod(yaw + 0.5 * math.pi, math.pi) - 0.5 * math.pi)
