"""The work cell: table, fixture with its holes, and the parts, in the arm's base_link [m]."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .options import AssemblyOptions, PartKind

__all__ = ["Part", "Scene"]


@dataclass(frozen=True, eq=False)
class Part:
    """One part and where it goes.

    Attributes:
        name: the part's name.
        kind_name: its kind's name; ``kind`` the kind itself.
        xy: (2,) centre of its footprint on the table [m]; ``yaw`` its yaw [rad].
        hole: the fixture hole it goes into; ``hole_xy`` (2,) [m], ``hole_yaw`` [rad] in base_link.
    """

    name: str
    kind_name: str
    kind: PartKind
    xy: np.ndarray
    yaw: float
    hole: str
    hole_xy: np.ndarray
    hole_yaw: float

    @property
    def height(self) -> float:
        """The part's height [m]."""
        return float(self.kind.size_m[2])


class Scene:
    """Table, fixture and parts of the options, with heights:

    * the table's top at ``table.top_z_m``;
    * the fixture's top at ``fixture_top_z`` = table top + fixture height.
    """

    def __init__(self, options: AssemblyOptions):
        self.options = options
        fixture = options.fixture
        self.table_top_z = float(options.table.top_z_m)
        self.fixture_top_z = self.table_top_z + float(fixture.size_m[2])
        self.fixture_centre = np.array(fixture.centre, dtype=float)
        parts = []
        for p in options.parts:
            hole = fixture.holes[p.hole]
            parts.append(Part(p.name, p.kind, options.part_kinds[p.kind], np.array(p.position, dtype=float),
                              float(p.yaw), p.hole, self.fixture_centre + np.array(hole.offset, dtype=float),
                              float(hole.yaw)))
        self.parts: tuple[Part, ...] = tuple(parts)
        self._by_name = {p.name: p for p in parts}

    def part(self, name: str) -> Part:
        return self._by_name[name]

    @property
    def part_names(self) -> list[str]:
        return [p.name for p in self.parts]

    def in_fixture(self, xy) -> np.ndarray:
        """Whether base-frame points (N, 2) [m] lie on the fixture's top; (N,) bool."""
        p = np.asarray(xy, dtype=float).reshape(-1, 2) - self.fixture_centre
        half = 0.5 * np.array(self.options.fixture.size_m[:2])
        return np.all(np.abs(p) <= half, axis=1)

    def scene_objects(self) -> list[dict[str, Any]]:
        """Table (box), fixture (box) and the parts at their table poses, for a monitor's 3D
        view: positions in base_link [m], colours RGB 0-255 (JSON-serialisable)."""
        o = self.options
        t, f = o.table, o.fixture
        objects: list[dict[str, Any]] = [
            {"name": "table", "shape": "box", "dimensions": list(t.size_m), "yaw": 0.0,
             "position": [t.centre[0], t.centre[1], self.table_top_z - 0.5 * t.size_m[2]], "color": list(t.colour)},
            {"name": "fixture", "shape": "box", "dimensions": list(f.size_m), "yaw": 0.0,
             "position": [f.centre[0], f.centre[1], self.table_top_z + 0.5 * f.size_m[2]], "color": list(f.colour)},
        ]
        for part in self.parts:
            length, width, height = part.kind.size_m
            centre = [float(part.xy[0]), float(part.xy[1]), self.table_top_z + 0.5 * height]
            if part.kind.shape == "cylinder":
                objects.append({"name": part.name, "shape": "cylinder", "radius": 0.5 * length, "height": height,
                                "position": centre, "color": list(part.kind.colour)})
            else:
                objects.append({"name": part.name, "shape": "box", "dimensions": [length, width, height],
                                "yaw": part.yaw, "position": centre, "color": list(part.kind.colour)})
        return objects
