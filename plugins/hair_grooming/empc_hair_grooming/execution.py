"""Arm motions of the grooming skills on the Kinova Gen3, following the head's surface.

The comb is held like the feeding utensil (the tool frame ``utensil_tip``, 0.16 m out of the
flange); at a surface point its z axis points into the head (along the inward normal) and its
x axis along the stroke. Every attempt starts at the arm's home pose and moves in joint space to
an approach pose ``approach_clearance_m`` above the first point, then in Cartesian segments:

* ``comb`` / ``smooth``: down to the stroke's start, along ``waypoints`` points of the great
  circle to its end, each ``contact_clearance_m`` above the surface (``smooth`` one
  ``smooth_clearance_m`` above, a lighter pass), then back up to the approach clearance;
* ``detangle_spray``: to ``spray_distance_m`` from the section's centre, then back.

An approach pose without an IK solution, or a segment whose IK fails or jumps, gives a failed
plan with its reason; nothing here raises for an unreachable target.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from empc_core.plugins import load_robot
from empc_core.robots import KinematicChain, TrajectoryError
from empc_core.robots import MotionPlan, plan_cartesian_path, plan_joint_motion
from empc_core.robots.kinova_gen3 import HOME as _GEN3_HOME

from .head import Head

__all__ = ["ROBOT", "TOOL_FRAME", "HOME", "ExecutionOptions", "MotionPlan", "GroomingPlanner", "grooming_planner",
           "comb_pose"]

ROBOT = "kinova_gen3"
TOOL_FRAME = "utensil_tip"
# The arm's home pose (7,) [rad], the core's Gen3 model's.
HOME = tuple(float(x) for x in _GEN3_HOME)


class ExecutionOptions(BaseModel):
    """How the arm moves; defaults in ``defaults.yaml`` (``execution``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    approach_clearance_m: float = Field(gt=0, description="approach and lift poses above the surface [m]")
    contact_clearance_m: float = Field(ge=0, description="comb tip above the surface while combing [m]")
    smooth_clearance_m: float = Field(ge=0, description="comb tip above the surface while smoothing [m]")
    spray_distance_m: float = Field(gt=0, description="nozzle distance from the section's centre [m]")
    waypoints: int = Field(ge=2, le=50, description="surface points along a stroke")
    cart_speed_cap_m_s: float = Field(gt=0, description="largest speed of the comb tip [m/s]")
    dt_s: float = Field(gt=0, description="largest time between trajectory samples [s]")
    max_step_m: float = Field(gt=0, description="Cartesian interpolation step [m]")
    max_rot_step_rad: float = Field(gt=0, description="Cartesian interpolation step in orientation [rad]")
    max_joint_step_rad: float = Field(gt=0, description="largest joint change between Cartesian steps [rad]")
    ik_restarts: int = Field(ge=0, description="random restarts of the approach pose's IK (seeded: deterministic)")
    ik_max_iters: int = Field(ge=1, description="iterations per IK attempt")


def comb_pose(point, normal, direction) -> np.ndarray:
    """The (4, 4) base-frame pose of the comb tip at ``point`` (3,) [m]: z along ``−normal``,
    x along ``direction`` (3,) made orthogonal to the normal."""
    z = -np.asarray(normal, dtype=float)
    z = z / np.linalg.norm(z)
    x = np.asarray(direction, dtype=float) - (np.asarray(direction, dtype=float) @ z) * z
    if np.linalg.norm(x) < 1e-9:  # no usable direction: any x orthogonal to z
        x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
    x = x / np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    pose[:3, 3] = point
    return pose


class GroomingPlanner:
    """Plans the grooming motions around ``head`` for the arm registered as :data:`ROBOT`."""

    def __init__(self, head: Head, options: ExecutionOptions, chain: KinematicChain | None = None):
        self.head = head
        self.options = options
        self.chain: KinematicChain = chain if chain is not None else load_robot(ROBOT)
        self.home = np.array(HOME)

    def _plan(self, approach: np.ndarray, poses: list[np.ndarray], what: str) -> MotionPlan:
        o = self.options
        ik = self.chain.ik(approach, q0=self.home, frame=TOOL_FRAME, restarts=o.ik_restarts,
                           max_iters=o.ik_max_iters, rng=0)
        if not ik.success:
            return MotionPlan(False, f"out of reach of {ROBOT} (approach IK error {ik.position_error * 1e3:.1f} mm)",
                              ik.position_error)
        timing = {"cart_speed_cap": o.cart_speed_cap_m_s, "frame": TOOL_FRAME, "dt": o.dt_s}
        try:
            first = plan_joint_motion(self.chain, self.home, ik.q, **timing)
            act = plan_cartesian_path(self.chain, ik.q, poses, max_step=o.max_step_m,
                                      max_rot_step=o.max_rot_step_rad, max_joint_step=o.max_joint_step_rad, **timing)
        except (TrajectoryError, ValueError) as exc:
            return MotionPlan(False, f"{what} motion failed: {exc}", ik.position_error)
        return MotionPlan(True, "", ik.position_error, (("approach", first), ("act", act)))

    def stroke(self, stroke, clearance: float | None = None, what: str = "comb") -> MotionPlan:
        """The motion along ``stroke`` (2, 3) [m] at ``clearance`` [m] (default the contact one)."""
        o, head = self.options, self.head
        clearance = o.contact_clearance_m if clearance is None else clearance
        p = head.project(np.asarray(stroke, dtype=float).reshape(2, 3))
        if not np.all(np.isfinite(p)) or head.geodesic(p[0], p[1]) < 1e-6:
            return MotionPlan(False, f"{what} motion failed: the stroke has no length", 0.0)
        surface = head.arc(p[0], p[1], o.waypoints)
        normals = head.normal(surface)
        ahead = np.diff(surface, axis=0)
        directions = np.vstack([ahead, ahead[-1:]])
        poses = [comb_pose(s + clearance * n, n, d) for s, n, d in zip(surface, normals, directions)]
        approach = comb_pose(surface[0] + o.approach_clearance_m * normals[0], normals[0], directions[0])
        lift = comb_pose(surface[-1] + o.approach_clearance_m * normals[-1], normals[-1], directions[-1])
        return self._plan(approach, poses + [lift], what)

    def spray(self, point, direction) -> MotionPlan:
        """Aim the nozzle at ``point`` (3,) [m] from ``spray_distance_m`` along its normal, then back."""
        o, head = self.options, self.head
        p = head.project(point)
        n = head.normal(p)
        aim = comb_pose(p + o.spray_distance_m * n, n, direction)
        back = comb_pose(p + (o.spray_distance_m + o.approach_clearance_m) * n, n, direction)
        return self._plan(back, [aim, back], "spray")


@lru_cache(maxsize=1)
def _chain() -> KinematicChain:
    return load_robot(ROBOT)


def grooming_planner(head: Head, options: ExecutionOptions) -> GroomingPlanner:
    """A planner for ``head`` sharing one loaded robot model."""
    return GroomingPlanner(head, options, _chain())
