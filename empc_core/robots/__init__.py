"""Robot models (numpy only): serial kinematic chains, inverse kinematics and trajectories.

Plugins register robots through the ``empc_register_robots`` hook;
``empc_core.plugins.load_robot(name)`` builds one by its registered name. This package knows no
registry: it is a floor the registry builds on.
"""

from __future__ import annotations

from typing import Any

from .. import compat
from .chain import Joint, KinematicChain
from .ik import IKResult, solve_ik
from .motion import MotionPlan
from .retreat import from_where_the_arm_is, plan_retreat, retreat_from_stop
from .trajectory import JointTrajectory, TrajectoryError, display_payload, plan_cartesian_path, plan_joint_motion

__all__ = [
    "Joint",
    "KinematicChain",
    "IKResult",
    "solve_ik",
    "JointTrajectory",
    "TrajectoryError",
    "plan_joint_motion",
    "plan_cartesian_path",
    "display_payload",
    "MotionPlan",
    "plan_retreat",
    "retreat_from_stop",
    "from_where_the_arm_is",
]


def __getattr__(name: str) -> Any:
    return compat.old_attribute(__name__, name)  # load_robot, a former name (empc_core.compat)
