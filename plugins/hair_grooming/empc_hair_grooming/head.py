"""The head model: a sphere in the arm's base frame with hair sections on its surface.

Head frame: origin at the sphere's centre, ``x_h`` the face direction (``yaw`` [rad] from the
base's +x towards +y), ``z_h`` the base's +z, ``y_h = z_h × x_h`` (the person's left). A surface
point has polar angle ``θ`` from ``z_h`` (0 at the top of the head) and azimuth ``φ`` from
``x_h`` towards ``y_h`` (0 the face, ±π the back of the head). A section is the patch
``|θ − θ_c| ≤ Δθ``, ``|wrap(φ − φ_c)| ≤ Δφ``; its hair grows at ``growth`` [rad] from the local
``e_θ`` (down the head) towards ``e_φ``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Section", "Head", "wrap_angle"]


def wrap_angle(a):
    """``a`` [rad] wrapped into ``[−π, π)``."""
    return (np.asarray(a, dtype=float) + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class Section:
    """One hair section: a patch of the head's surface (angles [rad])."""

    name: str
    theta: float
    phi: float
    half_theta: float
    half_phi: float
    growth: float


class Head:
    """A spherical head of ``radius`` [m] centred at ``centre`` (3,) [m] in base_link."""

    def __init__(self, centre, radius: float, yaw: float, sections: list[Section]):
        self.centre = np.asarray(centre, dtype=float).reshape(3)
        self.radius = float(radius)
        c, s = math.cos(yaw), math.sin(yaw)
        # Columns: x_h, y_h, z_h in the base frame.
        self.axes = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self.sections = {sec.name: sec for sec in sections}

    def section(self, name: str) -> Section:
        return self.sections[name]

    def direction(self, theta, phi) -> np.ndarray:
        """Unit outward normals (..., 3) at angles ``theta``, ``phi`` [rad] (base frame)."""
        theta, phi = np.asarray(theta, dtype=float), np.asarray(phi, dtype=float)
        local = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=-1)
        return local @ self.axes.T

    def point(self, theta, phi) -> np.ndarray:
        """Surface points (..., 3) [m] at ``theta``, ``phi`` [rad]."""
        return self.centre + self.radius * self.direction(theta, phi)

    def angles(self, points) -> tuple[np.ndarray, np.ndarray]:
        """``(θ, φ)`` [rad] of the directions from the centre to ``points`` (..., 3) [m]."""
        local = (np.asarray(points, dtype=float) - self.centre) @ self.axes
        r = np.linalg.norm(local, axis=-1)
        theta = np.arccos(np.clip(local[..., 2] / np.maximum(r, 1e-12), -1.0, 1.0))
        return theta, np.arctan2(local[..., 1], local[..., 0])

    def project(self, points) -> np.ndarray:
        """``points`` (..., 3) [m] moved radially onto the surface."""
        d = np.asarray(points, dtype=float) - self.centre
        return self.centre + self.radius * d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)

    def normal(self, points) -> np.ndarray:
        """Unit outward normals (..., 3) at (or radially above) ``points`` (..., 3) [m]."""
        d = np.asarray(points, dtype=float) - self.centre
        return d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)

    def tangents(self, theta: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
        """The unit tangents ``e_θ`` (down the head) and ``e_φ`` (3,) at ``theta``, ``phi`` [rad]."""
        e_theta = np.array([math.cos(theta) * math.cos(phi), math.cos(theta) * math.sin(phi), -math.sin(theta)])
        e_phi = np.array([-math.sin(phi), math.cos(phi), 0.0])
        return self.axes @ e_theta, self.axes @ e_phi

    def growth_direction(self, section: Section, theta: float | None = None, phi: float | None = None) -> np.ndarray:
        """The unit hair-growth direction (3,) of ``section`` at ``theta``, ``phi`` (default its centre)."""
        e_theta, e_phi = self.tangents(section.theta if theta is None else theta, section.phi if phi is None else phi)
        return math.cos(section.growth) * e_theta + math.sin(section.growth) * e_phi

    def inside(self, section: Section, points, margin: float = 0.0) -> np.ndarray:
        """Whether each of ``points`` (..., 3) lies in ``section`` grown by ``margin`` [rad]."""
        theta, phi = self.angles(points)
        return (np.abs(theta - section.theta) <= section.half_theta + margin) & (
            np.abs(wrap_angle(phi - section.phi)) <= section.half_phi + margin)

    def section_of(self, points) -> list[str | None]:
        """The first section containing each of ``points`` (N, 3), or ``None``."""
        names = []
        for p in np.asarray(points, dtype=float).reshape(-1, 3):
            names.append(next((s.name for s in self.sections.values() if self.inside(s, p)), None))
        return names

    def geodesic(self, a, b) -> float:
        """Great-circle distance [m] between surface points ``a`` and ``b`` (3,)."""
        na, nb = self.normal(a), self.normal(b)
        return self.radius * float(np.arccos(np.clip(np.dot(na, nb), -1.0, 1.0)))

    def arc(self, a, b, count: int) -> np.ndarray:
        """``count`` ≥ 2 surface points (count, 3) [m] on the great circle from ``a`` to ``b``."""
        na, nb = self.normal(a), self.normal(b)
        omega = math.acos(float(np.clip(np.dot(na, nb), -1.0, 1.0)))
        u = np.linspace(0.0, 1.0, count)[:, None]
        if omega < 1e-9:
            dirs = na + u * (nb - na)
        else:
            dirs = (np.sin((1 - u) * omega) * na + np.sin(u * omega) * nb) / math.sin(omega)
        return self.centre + self.radius * dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)
