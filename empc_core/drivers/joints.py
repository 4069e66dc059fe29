"""Joint angles as a real arm reports them, and the check every goal passes before it is sent.

ros2_kortex reports every joint wrapped to [−π, π] (``kortex_driver/src/hardware_interface.cpp``,
``read()``: ``KortexMathUtil::wrapRadiansFromMinusPiToPi``). For a continuous joint (the Gen3's
joints 1, 3, 5, 7) a reading q_m and q_m + 2πk are the same pose; the plan's positions are not
wrapped (the feeding HOME has joint_3 = 3.14, at the wrap), so a reading is taken on the branch
nearest the position the plan expects there (:func:`unwrap_near`). Joints with limits inside
(−π, π) are never changed.

:func:`check_goal` is what a goal must pass before it leaves: no joint moves more than π between
consecutive points, or away from the measured start, and the flange's path stays within a
length; with the robot model and the points' times, every point within the joints' position
limits and no joint faster than its velocity limit (times a margin). The trajectory controller
checks none of these (ros2_controllers' ``validate_trajectory_msg`` checks joint names, times and
sizes only) and ros2_kortex forwards what it is given, so the driver does. A goal that fails is
never sent; the reason names the joint and the numbers.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

__all__ = ["wrap_to_pi", "unwrap_near", "continuous_mask", "check_goal", "flange_path_length"]

TWO_PI = 2.0 * math.pi


def wrap_to_pi(q: Any) -> np.ndarray:
    """``q`` (n,) [rad] wrapped to [−π, π] as ros2_kortex reports joint positions
    (``KortexMathUtil::wrapRadiansFromMinusPiToPi``: whole turns off while above π or below −π;
    a value inside [−π, π] is left as it is)."""
    q = np.asarray(q, dtype=float)
    turns = np.where(q > math.pi, np.ceil((q - math.pi) / TWO_PI),
                     np.where(q < -math.pi, np.floor((q + math.pi) / TWO_PI), 0.0))
    return q - TWO_PI * turns


def continuous_mask(names: Sequence[str], continuous: Sequence[str]) -> np.ndarray:
    """(n,) booleans: which of ``names`` are continuous joints (named in ``continuous``)."""
    wanted = set(continuous)
    return np.array([n in wanted for n in names], dtype=bool)


def unwrap_near(measured: Any, expected: Any, continuous: Any) -> np.ndarray:
    """``measured`` (n,) [rad] with every continuous joint (``continuous`` (n,) booleans) moved
    by a whole number of turns to the branch nearest ``expected`` (n,) [rad]:
    q = q_m + 2π·round((q_e − q_m) / 2π). Other joints are returned as measured."""
    q = np.array(measured, dtype=float)
    e = np.asarray(expected, dtype=float)
    mask = np.asarray(continuous, dtype=bool)
    turns = np.round((e - q) / TWO_PI)
    q[mask] += TWO_PI * turns[mask]
    return q


def flange_path_length(chain: Any, positions: np.ndarray, frame: str | None = None) -> float:
    """Length [m] of the polyline through ``frame``'s origin (default the chain's last frame) at
    each row of ``positions`` (K, n) [rad]."""
    poses = chain.fk(np.asarray(positions, dtype=float), frame)
    points = poses[:, :3, 3]
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


def check_goal(start: Any, points: Any, names: Sequence[str], *, what: str = "the motion",
               max_joint_step_rad: float = math.pi, chain: Any = None, max_path_m: float | None = None,
               frame: str | None = None, times: Any = None, max_speed_factor: float | None = None) -> str:
    """Why the goal through ``points`` (K, n) [rad] must not be sent from the measured ``start``
    (n,) [rad] (joints ``names``), or ``""`` when it may.

    Refused: a joint that moves more than ``max_joint_step_rad`` (default π) between two
    consecutive points (the first from ``start``), or that is ever more than that from
    ``start``; with ``chain``: a point outside a joint's position limits (``chain.lower``,
    ``chain.upper``, 1e-6 rad of slack), with ``max_path_m`` a flange path (``frame``'s origin
    through ``start`` and every point) longer than ``max_path_m`` [m], and with ``times`` (K,)
    [s after the goal's start, the start at 0] and ``max_speed_factor`` a joint moving between
    two points (the first from ``start``) faster than ``max_speed_factor`` times its velocity
    limit (``chain.velocity_limits`` [rad/s])."""
    q0 = np.asarray(start, dtype=float)
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if pts.size == 0:
        return ""
    path = np.vstack([q0, pts])
    steps = np.abs(np.diff(path, axis=0))
    k, j = np.unravel_index(int(np.argmax(steps)), steps.shape)
    if steps[k, j] > max_joint_step_rad:
        where = "from where the arm is to the first point" if k == 0 else f"between points {k} and {k + 1}"
        return (f"{what} would turn {names[j]} by {steps[k, j]:.3f} rad {where} (at most {max_joint_step_rad:.3f} "
                f"rad), so it was not sent")
    away = np.abs(pts - q0)
    k, j = np.unravel_index(int(np.argmax(away)), away.shape)
    if away[k, j] > max_joint_step_rad:
        return (f"{what} would take {names[j]} {away[k, j]:.3f} rad from where the arm is ({q0[j]:.3f} → "
                f"{pts[k, j]:.3f} rad at point {k + 1}; at most {max_joint_step_rad:.3f} rad), so it was not sent")
    if chain is not None:
        low, high = np.asarray(chain.lower, dtype=float), np.asarray(chain.upper, dtype=float)
        outside = (pts < low - 1e-6) | (pts > high + 1e-6)
        if outside.any():
            k, j = (int(i[0]) for i in np.nonzero(outside))
            return (f"{what} would take {names[j]} to {pts[k, j]:.3f} rad at point {k + 1}, outside its limits "
                    f"[{low[j]:.3f}, {high[j]:.3f}] rad, so it was not sent")
    if chain is not None and times is not None and max_speed_factor is not None:
        t = np.concatenate([[0.0], np.asarray(times, dtype=float)])
        dt = np.diff(t)
        if np.any(dt <= 0):
            return f"{what} has points whose times do not increase strictly from its start, so it was not sent"
        speeds = steps / dt[:, None]
        limit = np.asarray(chain.velocity_limits, dtype=float)
        k, j = np.unravel_index(int(np.argmax(speeds / limit)), speeds.shape)
        if speeds[k, j] > max_speed_factor * limit[j]:
            where = "from where the arm is to the first point" if k == 0 else f"between points {k} and {k + 1}"
            return (f"{what} would move {names[j]} at {speeds[k, j]:.2f} rad/s {where}, faster than its limit "
                    f"{limit[j]:.2f} rad/s (at most {max_speed_factor:g} times it), so it was not sent")
    if chain is not None and max_path_m is not None:
        length = flange_path_length(chain, path, frame)
        if length > max_path_m:
            return (f"{what} would move the flange {length:.2f} m (at most {max_path_m:g} m in one motion), so it "
                    "was not sent")
    return ""
