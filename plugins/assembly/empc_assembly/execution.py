"""Arm motions of the assembly skills on the registered ``kinova_gen3``.

Every attempt starts at the arm's home pose. The tool (the robot's ``tool_frame``, taken as the
gripper's TCP, which holds a part at its mid-height) points straight down with its x axis at the
part's yaw. A motion is a joint-space move from home to an approach pose, IK-solved, then
straight Cartesian segments through the skill's waypoints (:class:`Waypoint` list). An approach
pose without IK solution, or a Cartesian segment whose IK fails or jumps, gives a failed
:class:`MotionPlan` with its reason; nothing here raises for an unreachable target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from empc_core.plugins import load_robot
from empc_core.robots import IKResult, KinematicChain, TrajectoryError
from empc_core.robots import MotionPlan, plan_cartesian_path, plan_joint_motion
from empc_core.robots.kinova_gen3 import HOME as _GEN3_HOME

from .options import ExecutionOptions

__all__ = ["ROBOT", "HOME", "Waypoint", "MotionPlan", "ArmPlanner", "arm_planner", "tool_pose",
           ]

ROBOT = "kinova_gen3"

HOME: tuple[float, ...] = tuple(float(x) for x in _GEN3_HOME)  # [rad]: the arm's rest pose, the core's Gen3 model's



def tool_pose(point, yaw: float) -> np.ndarray:
    """(4, 4) base-frame pose of the tool at ``point`` (3,) [m], pointing down (z along −z of
    the base), its x axis at ``yaw`` [rad] from base +x towards +y."""
    c, s = math.cos(yaw), math.sin(yaw)
    pose = np.eye(4)
    pose[:3, :3] = [[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]]
    pose[:3, 3] = point
    return pose


@dataclass(frozen=True)
class Waypoint:
    """A tool pose: ``point`` (x, y, z) [m] in base_link and ``yaw`` [rad]."""

    point: tuple[float, float, float]
    yaw: float


class ArmPlanner:
    """Plans approach + Cartesian motions for :data:`ROBOT` (``load_robot`` at construction)."""

    def __init__(self, options: ExecutionOptions):
        self.options = options
        self.chain: KinematicChain = load_robot(ROBOT)
        self.home = np.array(HOME)

    def approach(self, waypoint: Waypoint) -> IKResult:
        """IK of ``waypoint`` from home."""
        return self.chain.ik(tool_pose(waypoint.point, waypoint.yaw), q0=self.home, frame=self.options.tool_frame)

    def plan(self, approach: Waypoint, waypoints: list[Waypoint], what: str) -> MotionPlan:
        """Joint move home → ``approach``, then Cartesian segments through ``waypoints``;
        ``what`` names the skill in a failure's reason."""
        o = self.options
        if not np.all(np.isfinite(approach.point)):
            return MotionPlan(False, f"{what}: target is not finite", math.nan)
        ik = self.approach(approach)
        if not ik.success:
            x, y, z = approach.point
            return MotionPlan(False, f"{what}: ({x:.3f}, {y:.3f}, {z:.3f}) m is out of reach of {ROBOT} "
                                     f"(approach IK error {ik.position_error * 1e3:.1f} mm)", float(ik.position_error))
        timing = {"cart_speed_cap": o.cart_speed_cap_m_s, "frame": o.tool_frame, "dt": o.dt_s}
        first = plan_joint_motion(self.chain, self.home, ik.q, **timing)
        if not waypoints:
            return MotionPlan(True, "", float(ik.position_error), (("approach", first),))
        try:
            act = plan_cartesian_path(self.chain, ik.q, [tool_pose(w.point, w.yaw) for w in waypoints],
                                      max_step=o.max_step_m, max_rot_step=o.max_rot_step_rad, **timing)
        except TrajectoryError as exc:
            return MotionPlan(False, f"{what}: motion failed: {exc}", float(ik.position_error),
                              (("approach", first),))
        return MotionPlan(True, "", float(ik.position_error), (("approach", first), ("act", act)))


@lru_cache(maxsize=8)
def arm_planner(options: ExecutionOptions) -> ArmPlanner:
    """One planner per set of options (loading the robot and planning are deterministic)."""
    return ArmPlanner(options)
