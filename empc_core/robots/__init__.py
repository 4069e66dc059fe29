"""Robot models (numpy only): serial kinematic chains, inverse kinematics and trajectories.

Plugins register robots through the ``empc_register_robots`` hook; ``load_robot(name)`` builds
one by its registered name, e.g. ``load_robot(name)`` for a robot a plugin registered.
"""

from __future__ import annotations

from typing import Any

from .chain import Joint, KinematicChain
from .ik import IKResult, solve_ik
from .motion import MotionPlan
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
    "load_robot",
]


def load_robot(name: str, **options: Any) -> KinematicChain:
    """The robot registered as ``name``, built with ``options``; an unknown name lists the
    registered robots."""
    from ..plugins import get_registry

    return get_registry().get("robot", name).factory(**options)
