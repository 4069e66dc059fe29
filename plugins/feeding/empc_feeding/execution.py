"""Arm motions of the acquisition skills on the Kinova Gen3: approach, act, lift.

Every attempt starts at the arm's home pose: the Gen3 model's ``HOME``, or the joint positions
``home_rad`` of the options (a perception pose, e.g. the wrist camera looking down at the plate,
:func:`perception_home`). With ``end_at_home`` every attempt's motion ends with a joint move
back to it (``"home"``), so the next attempt looks at the plate from there. The utensil points straight down (its z axis along
the base's −z) with its x axis at the action's roll angle in the table plane. The arm moves in
joint space to the approach pose ``approach_height_m`` above the first point, then in straight
Cartesian segments:

* ``skewer``: down to the food, back up;
* ``scoop``: down to the start point, along the table to the end point, up;
* ``twirl``: down to the food, a turn of ``twirl_turn_rad`` about the utensil's axis, up.

Points of contact are ``contact_height_m`` above the plate's surface. A target whose approach
pose has no IK solution, or a segment whose IK fails or jumps, gives a failed plan with its
reason; nothing here raises for an unreachable target.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from empc_core.plugins import load_robot
from empc_core.robots import IKResult, KinematicChain, TrajectoryError
from empc_core.robots import MotionPlan, plan_cartesian_path, plan_joint_motion
from empc_core.robots.kinova_gen3 import HOME, UTENSIL_FRAME

from .acquisition import AcquisitionOptions, ideal_action
from .plates import Plate

__all__ = ["ROBOT", "ExecutionOptions", "MotionPlan", "ArmPlanner", "arm_planner", "utensil_pose", "placement_problems",
           "perception_home"]

ROBOT = "kinova_gen3"


class ExecutionOptions(BaseModel):
    """How the arm moves; defaults in ``defaults.yaml`` (``execution``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    approach_height_m: float = Field(gt=0, description="height of the approach pose above the contact point [m]")
    contact_height_m: float = Field(ge=0, description="height of the utensil tip above the plate at contact [m]")
    twirl_turn_rad: float = Field(gt=0, description="how far the utensil turns about its axis when twirling [rad]")
    cart_speed_cap_m_s: float = Field(gt=0, description="largest speed of the utensil tip [m/s]")
    dt_s: float = Field(gt=0, description="largest time between trajectory samples [s]")
    max_step_m: float = Field(gt=0, description="Cartesian interpolation step [m]")
    max_rot_step_rad: float = Field(gt=0, description="Cartesian interpolation step in orientation [rad]")
    home_rad: tuple[float, ...] | None = Field(None, description="the arm's home pose q_home (n,) [rad], where "
                                               "every attempt's motion starts and the arm returns after a Stop; "
                                               "None: the arm model's HOME")
    end_at_home: bool = Field(False, description="every attempt's motion ends with a joint move back to the home "
                                                 "pose (a wrist camera looks at the plate from there)")

    @field_validator("home_rad")
    @classmethod
    def _within_the_arm(cls, home):
        if home is None:
            return None
        chain = load_robot(ROBOT)
        q = np.asarray(home, dtype=float)
        if q.shape != (chain.dof,) or not np.all(np.isfinite(q)):
            raise ValueError(f"home_rad must be {chain.dof} finite joint positions [rad] of {ROBOT} "
                             f"({', '.join(chain.joint_names)}), got {list(home)!r}")
        outside = [f"{name} = {x:g} (limits {low:g} .. {high:g})" for name, x, low, high
                   in zip(chain.joint_names, q, chain.lower, chain.upper) if not low <= x <= high]
        if outside:
            raise ValueError(f"home_rad is outside {ROBOT}'s joint limits: {'; '.join(outside)}")
        return tuple(float(x) for x in q)


def utensil_pose(point, roll: float) -> np.ndarray:
    """The (4, 4) base-frame pose of the utensil tip at ``point`` (3,) [m], pointing down, its x
    axis at ``roll`` [rad] from the base's +x towards +y."""
    c, s = math.cos(roll), math.sin(roll)
    pose = np.eye(4)
    pose[:3, :3] = [[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]]  # columns x, y = z × x, z = −e_z
    pose[:3, 3] = point
    return pose


class ArmPlanner:
    """Plans the skills' motions for the arm registered as :data:`ROBOT`."""

    def __init__(self, options: ExecutionOptions):
        self.options = options
        self.chain: KinematicChain = load_robot(ROBOT)
        self.home = np.array(HOME if options.home_rad is None else options.home_rad, dtype=float)
        self.home.setflags(write=False)

    def approach(self, point, roll: float) -> IKResult:
        """IK of the approach pose above ``point`` (3,) [m] with roll ``roll`` [rad], from home."""
        target = utensil_pose(np.asarray(point, dtype=float) + [0.0, 0.0, self.options.approach_height_m], roll)
        return self.chain.ik(target, q0=self.home, frame=UTENSIL_FRAME)

    def plan(self, skill: str, points, roll: float) -> MotionPlan:
        """The motion of ``skill`` through contact points (P, 3) [m] (base frame) at roll ``roll``."""
        o = self.options
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        ik = self.approach(p[0], roll)
        if not ik.success:
            return MotionPlan(False, f"out of reach of {ROBOT} (approach IK error {ik.position_error * 1e3:.1f} mm)",
                              ik.position_error)
        timing = {"cart_speed_cap": o.cart_speed_cap_m_s, "frame": UTENSIL_FRAME, "dt": o.dt_s}
        approach = plan_joint_motion(self.chain, self.home, ik.q, **timing)
        lift = np.array([0.0, 0.0, o.approach_height_m])
        if skill == "scoop":
            waypoints = [utensil_pose(p[0], roll), utensil_pose(p[1], roll), utensil_pose(p[1] + lift, roll)]
        elif skill == "twirl":
            # Quarter turns at most per segment: a geodesic of half a turn or more is ambiguous.
            count = math.ceil(o.twirl_turn_rad / (0.5 * math.pi))
            turns = [roll + o.twirl_turn_rad * k / count for k in range(count + 1)]
            waypoints = [utensil_pose(p[0], a) for a in turns] + [utensil_pose(p[0] + lift, turns[-1])]
        else:
            waypoints = [utensil_pose(p[0], roll), utensil_pose(p[0] + lift, roll)]
        try:
            act = plan_cartesian_path(self.chain, ik.q, waypoints, max_step=o.max_step_m,
                                      max_rot_step=o.max_rot_step_rad, **timing)
        except TrajectoryError as exc:
            return MotionPlan(False, f"{skill} motion failed: {exc}", ik.position_error, (("approach", approach),))
        segments = (("approach", approach), ("act", act))
        if o.end_at_home:  # back to the home pose, to look at the plate from there
            segments += (("home", plan_joint_motion(self.chain, act.positions[-1], self.home, **timing)),)
        return MotionPlan(True, "", ik.position_error, segments)


@lru_cache(maxsize=8)
def arm_planner(options: ExecutionOptions) -> ArmPlanner:
    """One planner per set of options (loading the robot and planning are deterministic)."""
    return ArmPlanner(options)


def placement_problems(plate: Plate, acquisition: AcquisitionOptions, execution: ExecutionOptions) -> list[str]:
    """One line per item that is off its plate or whose ideal action the arm cannot approach."""
    planner = arm_planner(execution)
    problems = []
    for item in plate.items:
        where = "({:.3f}, {:.3f}, {:.3f})".format(*plate.to_base([item.pose[:2]])[0])
        action = ideal_action(item, item.skill, acquisition)
        contact = plate.to_base(action.points) + [0.0, 0.0, execution.contact_height_m]
        solutions = [planner.approach(point, action.angle) for point in contact]
        worst = max(solutions, key=lambda r: r.position_error)
        if not all(r.success for r in solutions):
            problems.append(f"item {item.name!r} at {where} is out of reach of {ROBOT} "
                            f"(approach IK error {worst.position_error * 1e3:.1f} mm)")
        elif not plate.on_plate(item):
            problems.append(f"item {item.name!r} at {where} is not on plate {plate.name!r}: it reaches "
                            f"{plate.extent(item):.3f} m from the centre, the radius is {plate.radius} m")
    return problems


def perception_home(plate: Plate, height_m: float = 0.35, frame: str = "camera_color_frame") -> np.ndarray:
    """Joint positions q (n,) [rad] of :data:`ROBOT` that hold the camera frame ``frame`` (the
    wrist camera's optical frame, z along the view) ``height_m`` [m] straight above the plate's
    centre looking down, the image's up along the base's +x: the inverse kinematics of that pose
    (:func:`.camera_scene.overhead_pose`) from the model's ``HOME``. Raises ``ValueError`` when
    it has no solution."""
    from .camera_scene import overhead_pose

    chain = load_robot(ROBOT)
    solved = chain.ik(overhead_pose(plate, height_m), q0=np.array(HOME), frame=frame)
    if not solved.success:
        raise ValueError(f"{ROBOT} cannot hold {frame} {height_m} m above plate {plate.name!r} looking down "
                         f"(IK error {solved.position_error * 1e3:.1f} mm)")
    return solved.q
