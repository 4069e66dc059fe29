"""Kinematic description of the Kinova Gen3 7-DoF arm (with vision module) holding a utensil.

Registered by the core as the robot ``kinova_gen3``, so that every domain plugin can use the arm
without depending on another (feeding holds a fork, hair grooming a comb, assembly a tool, all at
``utensil_tip``).

The joint table is transcribed from Kinova's ``kortex_description`` (``arms/gen3/7dof``): joint
origins (xyz [m], rpy [rad]), axes, position limits [rad] and velocity limits [rad/s]. The
rpy values keep the description's rounded ``3.1416`` and ``1.5708`` (not exact π and π/2) so
forward kinematics matches it to rounding; the sub-1e-15 entries are kept as written.

Named poses are those of the arm's MoveIt configuration.
"""

from __future__ import annotations

import math

import numpy as np

from .chain import Joint, KinematicChain, rpy_to_matrix

__all__ = ["kinova_gen3", "HOME", "RETRACT", "UTENSIL_FRAME", "DEFAULT_UTENSIL_OFFSET"]

UTENSIL_FRAME = "utensil_tip"
DEFAULT_UTENSIL_OFFSET = (0.0, 0.0, 0.16)  # [m] in end_effector_link; an assumed fork length

HOME = np.array([0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57])  # [rad]
RETRACT = np.array([0.0, -0.35, 3.14, -2.54, 0.0, -0.87, 1.57])  # [rad]
HOME.setflags(write=False)
RETRACT.setflags(write=False)

_SHOULDER_SPEED = 1.3963  # [rad/s], joints 1-4
_WRIST_SPEED = 1.2218  # [rad/s], joints 5-7
_INF = math.inf

# name, parent, child, origin xyz [m], origin rpy [rad], kind, lower, upper [rad], velocity [rad/s]
_JOINTS = (
    ("joint_1", "base_link", "shoulder_link",
     (0.0, 0.0, 0.15643), (3.1416, 2.7629e-18, -4.9305e-36), "continuous", -_INF, _INF, _SHOULDER_SPEED),
    ("joint_2", "shoulder_link", "half_arm_1_link",
     (0.0, 0.005375, -0.12838), (1.5708, 2.1343e-17, -1.1102e-16), "revolute", -2.24, 2.24, _SHOULDER_SPEED),
    ("joint_3", "half_arm_1_link", "half_arm_2_link",
     (0.0, -0.21038, -0.006375), (-1.5708, 1.2326e-32, -2.9122e-16), "continuous", -_INF, _INF, _SHOULDER_SPEED),
    ("joint_4", "half_arm_2_link", "forearm_link",
     (0.0, 0.006375, -0.21038), (1.5708, -6.6954e-17, -1.6653e-16), "revolute", -2.57, 2.57, _SHOULDER_SPEED),
    ("joint_5", "forearm_link", "spherical_wrist_1_link",
     (0.0, -0.20843, -0.006375), (-1.5708, 2.2204e-16, -6.373e-17), "continuous", -_INF, _INF, _WRIST_SPEED),
    ("joint_6", "spherical_wrist_1_link", "spherical_wrist_2_link",
     (0.0, 0.00017505, -0.10593), (1.5708, 9.2076e-28, -8.2157e-15), "revolute", -2.09, 2.09, _WRIST_SPEED),
    ("joint_7", "spherical_wrist_2_link", "bracelet_link",
     (0.0, -0.10593, -0.00017505), (-1.5708, -5.5511e-17, 9.6396e-17), "continuous", -_INF, _INF, _WRIST_SPEED),
)  # fmt: skip

# The flange: a fixed joint from the bracelet (this rpy is exact π in the description).
_FLANGE = ("end_effector", "bracelet_link", "end_effector_link", (0.0, 0.0, -0.061525), (3.14159265358979, 0.0, 0.0))

# Vision-module frames on the flange: name -> (origin xyz [m], rpy [rad]) in end_effector_link.
_CAMERA_FRAMES = {
    "camera_link": ((0.0, 0.05639, -0.00305), (3.14159265358979, 3.14159265358979, 0.0)),
    "camera_depth_frame": ((0.0275, 0.066, -0.00305), (3.14159265358979, 3.14159265358979, 0.0)),
    "camera_color_frame": ((0.0, 0.05639, -0.00305), (3.14159265358979, 3.14159265358979, 0.0)),
}


def kinova_gen3(utensil_offset=DEFAULT_UTENSIL_OFFSET) -> KinematicChain:
    """The Gen3 7-DoF chain ``base_link → … → bracelet_link → end_effector_link`` (the flange).

    Frames beyond the links: the vision module's ``camera_link``, ``camera_depth_frame`` and
    ``camera_color_frame``, and ``utensil_tip``, the utensil's tip (feeding's fork).

    The utensil is assumed rigidly mounted on the flange and pointing along its z axis, so
    ``utensil_tip`` is the flange frame translated by ``utensil_offset`` (3,) [m] expressed in
    ``end_effector_link``, with the flange's orientation. The default, 0.16 m straight out,
    is an assumed holder-plus-fork length, not a measured one: pass the measured offset of the
    actual mount.

    Returns:
        A :class:`~empc_core.robots.chain.KinematicChain` with ``dof = 7``; joints 1, 3, 5, 7
        are continuous, joints 2, 4, 6 limited to ±2.24, ±2.57, ±2.09 rad.
    """
    offset = np.asarray(utensil_offset, dtype=float)
    if offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise ValueError(f"utensil_offset must be 3 finite numbers [m], got {utensil_offset!r}")
    joints = [
        Joint(name, parent, child, xyz, rpy, (0.0, 0.0, 1.0), kind, lower, upper, velocity)
        for name, parent, child, xyz, rpy, kind, lower, upper, velocity in _JOINTS
    ]
    name, parent, child, xyz, rpy = _FLANGE
    joints.append(Joint(name, parent, child, xyz, rpy, kind="fixed"))
    frames = {name: ("end_effector_link", _pose(xyz, rpy)) for name, (xyz, rpy) in _CAMERA_FRAMES.items()}
    frames[UTENSIL_FRAME] = ("end_effector_link", _pose(offset, (0.0, 0.0, 0.0)))
    return KinematicChain(joints, frames)


def _pose(xyz, rpy) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = rpy_to_matrix(rpy)
    pose[:3, 3] = xyz
    return pose
