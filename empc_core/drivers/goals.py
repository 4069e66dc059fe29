"""ROS 2 messages of a motion, as rosbridge carries them (JSON): a joint trajectory goal, a skill
goal filled from a template, a heartbeat.

``control_msgs/action/FollowJointTrajectory`` goals carry a ``trajectory_msgs/msg/JointTrajectory``:
``joint_names`` and ``points``, each with ``positions`` [rad], ``velocities`` [rad/s] and
``time_from_start`` (``builtin_interfaces/msg/Duration``: ``sec``, ``nanosec``). The trajectory's
first sample (time 0) is where the arm already is and is left out, so every point's time is
strictly after the goal's start and strictly increasing.

A skill goal template is any JSON value in which a string ``"${name}"`` stands for the motion's
parameter ``name`` (its value, of any type), ``"${trajectory}"`` for the motion's whole joint
trajectory (a ``JointTrajectory`` message) and ``"${skill}"``, ``"${target}"`` for those.
"""

from __future__ import annotations

import math
import re
import time
from typing import Any, Sequence

import numpy as np

from ..robots.trajectory import JointTrajectory
from .motion import Motion

__all__ = ["duration_msg", "trajectory_msg", "follow_joint_trajectory_goal", "fill_template", "TemplateError",
           "heartbeat_msg", "placeholders"]

_PLACEHOLDER = re.compile(r"^\$\{([A-Za-z_][A-Za-z0-9_]*)\}$")


class TemplateError(ValueError):
    """A template names a parameter the motion does not have."""


def duration_msg(seconds: float) -> dict[str, int]:
    """``builtin_interfaces/msg/Duration`` of ``seconds`` (≥ 0) [s]."""
    nanos = int(round(seconds * 1e9))
    return {"sec": nanos // 1_000_000_000, "nanosec": nanos % 1_000_000_000}


def _points(trajectory: JointTrajectory, offset: float, skip_first: bool) -> list[dict[str, Any]]:
    points = []
    for i in range(1 if skip_first else 0, trajectory.times.size):
        points.append({"positions": [float(x) for x in trajectory.positions[i]],
                       "velocities": [float(x) for x in trajectory.velocities[i]],
                       "accelerations": [], "effort": [],
                       "time_from_start": duration_msg(offset + float(trajectory.times[i]))})
    return points


def trajectory_msg(segments: Sequence[JointTrajectory], joint_names: Sequence[str]) -> dict[str, Any]:
    """``trajectory_msgs/msg/JointTrajectory`` of ``segments`` played one after another, from
    where the first starts (its time-0 sample left out); an empty header (start at once)."""
    points: list[dict[str, Any]] = []
    offset = 0.0
    for trajectory in segments:
        points += _points(trajectory, offset, skip_first=True)
        offset += trajectory.duration
    return {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}, "joint_names": list(joint_names),
            "points": points}


def follow_joint_trajectory_goal(trajectory: JointTrajectory, joint_names: Sequence[str],
                                 goal_time_tolerance_s: float = 0.5) -> dict[str, Any]:
    """A ``control_msgs/action/FollowJointTrajectory`` goal for one segment."""
    return {"trajectory": trajectory_msg([trajectory], joint_names),
            "goal_time_tolerance": duration_msg(goal_time_tolerance_s)}


def placeholders(template: Any) -> set[str]:
    """The parameter names ``template`` asks for."""
    if isinstance(template, str):
        match = _PLACEHOLDER.match(template)
        return {match.group(1)} if match else set()
    if isinstance(template, dict):
        return set().union(*(placeholders(v) for v in template.values())) if template else set()
    if isinstance(template, list):
        return set().union(*(placeholders(v) for v in template)) if template else set()
    return set()


def fill_template(template: Any, motion: Motion, joint_names: Sequence[str]) -> Any:
    """``template`` with every ``"${name}"`` replaced (see the module); :class:`TemplateError`
    names a parameter the motion lacks and the ones it has."""
    if isinstance(template, str):
        match = _PLACEHOLDER.match(template)
        if match is None:
            return template
        name = match.group(1)
        if name == "trajectory":
            return trajectory_msg([traj for _, traj in motion.segments], joint_names)
        if name in ("skill", "target"):
            return getattr(motion, name)
        if name not in motion.parameters:
            raise TemplateError(f"the goal template asks for ${{{name}}}; the {motion.skill} motion has "
                                f"{', '.join(sorted(motion.parameters)) or 'no parameters'} (and trajectory, skill, "
                                "target)")
        return _jsonable(motion.parameters[name])
    if isinstance(template, dict):
        return {k: fill_template(v, motion, joint_names) for k, v in template.items()}
    if isinstance(template, list):
        return [fill_template(v, motion, joint_names) for v in template]
    return template


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        raise TemplateError(f"a goal cannot carry {value!r}")
    return value


def heartbeat_msg(frame_id: str = "empc") -> dict[str, Any]:
    """A ``std_msgs/msg/Header`` stamped now (wall clock)."""
    now = time.time()
    return {"stamp": {"sec": int(now), "nanosec": int((now % 1.0) * 1e9)}, "frame_id": frame_id}
