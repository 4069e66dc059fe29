"""Where the tool goes for each skill: an approach pose and Cartesian waypoints (base_link [m]).

Heights: the tool holds a part at its mid-height ``h/2``; the table's top is ``z_t``, the
fixture's top ``z_f``; ``a`` is ``approach_height_m``.

* pick: approach ``a`` above the grasp pose (``z_t + h/2``), down, up.
* align: approach ``a`` above the hover pose (the part's bottom ``hover_height_m`` above ``z_f``),
  down to the hover pose.
* insert: approach the hover pose, down to ``insert_depth_m`` below ``z_f``, release, up by ``a``.
* fasten: approach ``a`` above the part's top, down, turn by ``fasten_turn_rad`` (quarter turns
  at most per segment), up.
* verify: the camera pose ``inspect_height_m`` above the part; a correction then goes down to the
  part, moves it laterally to where it should be, and up.
"""

from __future__ import annotations

import math

import numpy as np

from .execution import Waypoint
from .options import ExecutionOptions
from .scene import Part, Scene

__all__ = ["pick_motion", "align_motion", "insert_motion", "fasten_motion", "verify_motion"]

Motion = tuple[Waypoint, list[Waypoint]]


def _wp(xy, z: float, yaw: float) -> Waypoint:
    return Waypoint((float(xy[0]), float(xy[1]), float(z)), float(yaw))


def pick_motion(scene: Scene, o: ExecutionOptions, part: Part, xy, yaw: float) -> Motion:
    z = scene.table_top_z + 0.5 * part.height
    return _wp(xy, z + o.approach_height_m, yaw), [_wp(xy, z, yaw), _wp(xy, z + o.approach_height_m, yaw)]


def _hover_z(scene: Scene, o: ExecutionOptions, part: Part) -> float:
    return scene.fixture_top_z + o.hover_height_m + 0.5 * part.height


def align_motion(scene: Scene, o: ExecutionOptions, part: Part, xy, yaw: float) -> Motion:
    z = _hover_z(scene, o, part)
    return _wp(xy, z + o.approach_height_m, yaw), [_wp(xy, z, yaw)]


def insert_motion(scene: Scene, o: ExecutionOptions, part: Part, xy, yaw: float) -> Motion:
    z_in = scene.fixture_top_z - o.insert_depth_m + 0.5 * part.height
    return _wp(xy, _hover_z(scene, o, part), yaw), [_wp(xy, z_in, yaw), _wp(xy, z_in + o.approach_height_m, yaw)]


def fasten_motion(scene: Scene, o: ExecutionOptions, part: Part, xy, yaw: float) -> Motion:
    z = scene.fixture_top_z - o.insert_depth_m + part.height
    count = max(1, math.ceil(o.fasten_turn_rad / (0.5 * math.pi)))
    turns = [yaw + o.fasten_turn_rad * k / count for k in range(count + 1)]
    return (_wp(xy, z + o.approach_height_m, yaw),
            [_wp(xy, z, a) for a in turns] + [_wp(xy, z + o.approach_height_m, turns[-1])])


def verify_motion(scene: Scene, o: ExecutionOptions, part: Part, xy, yaw: float, correct_to=None) -> Motion:
    """The inspection; with ``correct_to`` (2,) [m], the part (grasped at ``xy``) is moved there."""
    z_part = scene.fixture_top_z - o.insert_depth_m + 0.5 * part.height
    look = _wp(xy, z_part + 0.5 * part.height + o.inspect_height_m, yaw)
    if correct_to is None:
        return look, []
    to = np.asarray(correct_to, dtype=float)
    return look, [_wp(xy, z_part, yaw), _wp(to, z_part, yaw), _wp(to, z_part + o.approach_height_m, yaw)]
