"""The plate as a scene for a camera to look at (:mod:`empc_core.perception.fake_camera`).

The plate's top is at its centre's height in ``base_link``; the table ``table_below_m`` lower;
each item a flat-topped piece ``item_height_m`` tall over its footprint (the outline of
:mod:`.geometry`), in its food's colour, as the monitor's 3-D scene draws it.
"""

from __future__ import annotations

import numpy as np

from empc_core.perception import Scene, SceneItem, look_at

from .geometry import GeometryOptions, inside_shape, to_item_frame
from .plates import FoodType, Plate
from .render import RenderOptions

__all__ = ["plate_scene", "overhead_pose"]


def plate_scene(plate: Plate, foods: dict[str, FoodType], render: RenderOptions, geometry: GeometryOptions,
                item_height_m: float = 0.02, table_below_m: float = 0.015) -> Scene:
    """``plate`` and its items as a :class:`~empc_core.perception.Scene` (base frame [m])."""
    cx, cy, cz = plate.centre

    def outline(item):
        def inside(xy: np.ndarray) -> np.ndarray:
            local = to_item_frame(np.asarray(xy) - [cx, cy], item.pose)
            return inside_shape(local, item.shape, item.size, geometry)
        return inside

    items = tuple(SceneItem(item.name, tuple(foods[item.food].colour), cz + item_height_m, outline(item),
                            (cx + item.pose[0], cy + item.pose[1], 0.5 * float(np.hypot(*item.size)) + 1e-3))
                  for item in plate.items)
    return Scene(cz - table_below_m, tuple(render.table_colour), (cx, cy, cz), plate.radius,
                 tuple(render.plate_colour), items)


def overhead_pose(plate: Plate, height_m: float = 0.35, offset=(0.0, 0.0)) -> np.ndarray:
    """A camera ``height_m`` above the plate's centre (moved by ``offset`` (dx, dy) [m]) looking at
    it, the image's up along the base's +x (the tablet's orientation): (4, 4)."""
    cx, cy, cz = plate.centre
    return look_at((cx + offset[0], cy + offset[1], cz + height_m), (cx, cy, cz), up=(1.0, 0.0, 0.0))
