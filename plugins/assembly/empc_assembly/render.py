"""The top-down image of the fixture around one hole, and its pixel mapping.

Seen from straight above with the arm at the bottom of the image: image up is base +x, image
left is base +y. Pixels are ``(u, v)`` [px], ``u`` to the right, ``v`` down; the centre of pixel
(row i, column j) is ``(j + 0.5, i + 0.5)`` — the format of a drawing answer (``docs/ui.md``).
The image shows the table, the fixture's top, every hole (dark), the part where it really is
(on the table or in the fixture) and, as an outline, where the robot's estimate would put it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .options import PartKind, RenderOptions
from .scene import Scene

__all__ = ["View", "footprint", "render_view"]


@dataclass(frozen=True, eq=False)
class View:
    """A square top-down image centred on ``centre`` (2,) [m], at ``px_per_m`` [px/m].

    ``image``: (N, N, 3) uint8 RGB, read-only."""

    centre: np.ndarray
    px_per_m: float
    image: np.ndarray

    @property
    def size(self) -> int:
        return int(self.image.shape[0])

    def to_px(self, xy) -> np.ndarray:
        """Base-frame points (M, 2) [m] as image points (M, 2) ``(u, v)`` [px]."""
        p = np.asarray(xy, dtype=float).reshape(-1, 2)
        n, s, c = self.size, self.px_per_m, self.centre
        return np.column_stack((0.5 * n - (p[:, 1] - c[1]) * s, 0.5 * n - (p[:, 0] - c[0]) * s))

    def from_px(self, uv) -> np.ndarray:
        """Image points (M, 2) ``(u, v)`` [px] as base-frame points (M, 2) [m]; inverse of :meth:`to_px`."""
        q = np.asarray(uv, dtype=float).reshape(-1, 2)
        n, s, c = self.size, self.px_per_m, self.centre
        return np.column_stack((c[0] - (q[:, 1] - 0.5 * n) / s, c[1] - (q[:, 0] - 0.5 * n) / s))


def footprint(points, centre, yaw: float, kind: PartKind, grow_m: float = 0.0) -> np.ndarray:
    """Whether base-frame points (M, 2) [m] lie in a ``kind`` footprint at ``centre`` (2,) [m]
    and ``yaw`` [rad], grown by ``grow_m`` [m] on every side; (M,) bool."""
    d = np.asarray(points, dtype=float).reshape(-1, 2) - np.asarray(centre, dtype=float)
    length, width = kind.size_m[0] + 2 * grow_m, kind.size_m[1] + 2 * grow_m
    if kind.shape == "cylinder":
        return np.hypot(d[:, 0], d[:, 1]) <= 0.5 * length
    c, s = np.cos(yaw), np.sin(yaw)
    along, across = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    return (np.abs(along) <= 0.5 * length) & (np.abs(across) <= 0.5 * width)


def render_view(scene: Scene, centre, options: RenderOptions, parts: dict[str, np.ndarray] | None = None,
                outline: tuple[str, np.ndarray, float] | None = None) -> View:
    """The image around ``centre`` (2,) [m].

    Args:
        scene: table, fixture, parts.
        centre: the image's centre in base_link [m].
        options: size and scale.
        parts: part name → (x, y, yaw) [m, m, rad] of each part lying in view (table or fixture).
        outline: ``(part name, xy (2,) [m], yaw [rad])``: where the robot would put that part.
    """
    n, s = options.image_px, options.px_per_m
    view = View(np.asarray(centre, dtype=float), s, np.zeros((n, n, 3), dtype=np.uint8))
    jj, ii = np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5)
    pts = view.from_px(np.column_stack((jj.ravel(), ii.ravel())))
    image = np.empty((n * n, 3), dtype=np.uint8)
    image[:] = scene.options.table.colour
    image[scene.in_fixture(pts)] = scene.options.fixture.colour
    for part in scene.parts:
        hole = footprint(pts, part.hole_xy, part.hole_yaw, part.kind, grow_m=part.kind.clearance_m)
        image[hole] = scene.options.fixture.hole_colour
    for name, pose in (parts or {}).items():
        part = scene.part(name)
        image[footprint(pts, pose[:2], float(pose[2]), part.kind)] = part.kind.colour
    if outline is not None:
        name, xy, yaw = outline
        kind = scene.part(name).kind
        ring = footprint(pts, xy, yaw, kind) & ~footprint(pts, xy, yaw, kind, grow_m=-1.5 / s)
        image[ring] = options.estimate_colour
    image = image.reshape(n, n, 3)
    image.setflags(write=False)
    return View(view.centre, s, image)
