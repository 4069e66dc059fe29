"""Time-parametrised joint trajectories with joint-speed and Cartesian-speed caps.

A geometric path is a polyline through joint-space knots ``q_0 … q_K`` with the uniform
parameter ``s ∈ [0, 1]`` (knot ``j`` at ``s = j/K``). It is timed by the minimum-jerk profile

    s(τ) = 10τ³ − 15τ⁴ + 6τ⁵,   ṡ = s'(τ)/T = 30τ²(1 − τ)²/T,   τ = t/T ∈ [0, 1],

which starts and stops at rest with zero acceleration. The duration ``T`` [s] is the shortest
for which every joint speed ``|dq_i/ds|·ṡ`` stays within its limit [rad/s] and the linear
speed ``‖J_v(q)·dq/ds‖·ṡ`` of the tool frame within the Cartesian cap [m/s]. The joint bound is
exact (the largest ``s'`` over each knot interval is known in closed form); the Cartesian speed
varies with ``q`` and is evaluated on a dense grid and at every returned sample, and ``T`` is
lengthened by 1 % beyond the grid's need to cover the variation between grid points.
"""

from __future__ import annotations

from collections.abc import Iterable

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import EmpcError
from .chain import KinematicChain
from .rotations import check_pose as _check_pose, matrix_to_rotvec, rotvec_to_matrix
from .ik import solve_ik
from .memo import argument_key, remembered

__all__ = ["JointTrajectory", "TrajectoryError", "plan_joint_motion", "plan_cartesian_path", "display_payload"]

_GRID_PER_SEGMENT = 16  # Cartesian-speed checks per knot interval (at least _GRID_MIN overall)
_GRID_MIN = 257  # odd, so the grid holds τ = ½, where s' peaks
_MARGIN = 1.01  # duration factor over the Cartesian grid's requirement


class TrajectoryError(EmpcError):
    """No trajectory was found; ``waypoint_index`` names the Cartesian waypoint whose segment
    failed (``None`` when no waypoint is involved)."""

    def __init__(self, message: str, waypoint_index: int | None = None) -> None:
        super().__init__(message)
        self.waypoint_index = waypoint_index


@dataclass(frozen=True, eq=False)
class JointTrajectory:
    """Joint positions and velocities sampled in time.

    Attributes:
        times: (M,) sample times [s], from 0, strictly increasing.
        positions: (M, n) joint positions [rad].
        velocities: (M, n) joint velocities [rad/s].
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray

    def __post_init__(self) -> None:
        times = np.array(self.times, dtype=float)
        positions = np.array(self.positions, dtype=float)
        velocities = np.array(self.velocities, dtype=float)
        if times.ndim != 1 or times.size == 0:
            raise ValueError(f"times must have shape (M,) with M >= 1, got {times.shape}")
        if times[0] != 0.0 or np.any(np.diff(times) <= 0.0):
            raise ValueError("times must start at 0 and increase strictly [s]")
        if positions.ndim != 2 or positions.shape[0] != times.size:
            raise ValueError(f"positions must have shape ({times.size}, n), got {positions.shape}")
        if velocities.shape != positions.shape:
            raise ValueError(f"velocities must have shape {positions.shape}, got {velocities.shape}")
        for name, value in (("times", times), ("positions", positions), ("velocities", velocities)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def duration(self) -> float:
        """``times[-1]`` [s]."""
        return float(self.times[-1])

    def sample(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Positions [rad] and velocities [rad/s] at time(s) ``t`` [s], linearly interpolated
        between samples and held constant outside ``[0, duration]``.

        Returns:
            Two arrays of shape ``shape(t) + (n,)``.
        """
        t = np.asarray(t, dtype=float)
        flat = t.reshape(-1)
        cols = [
            np.stack([np.interp(flat, self.times, series[:, i]) for i in range(series.shape[1])], axis=-1)
            for series in (self.positions, self.velocities)
        ]
        shape = t.shape + (self.positions.shape[1],)
        return cols[0].reshape(shape), cols[1].reshape(shape)


def plan_joint_motion(
    chain: KinematicChain,
    q_start,
    q_goal,
    *,
    cart_speed_cap: float = 0.15,
    frame: str | None = None,
    dt: float = 0.01,
) -> JointTrajectory:
    """Straight line in joint space from ``q_start`` to ``q_goal`` (n,) [rad], minimum-jerk timed.

    Args:
        chain: the kinematic chain.
        q_start, q_goal: (n,) joint positions [rad] inside the limits.
        cart_speed_cap: bound on the linear speed of ``frame`` [m/s] (``inf`` for none).
        frame: the tool frame whose speed is capped; default the chain's tip link.
        dt: largest sample spacing [s].

    Returns:
        A :class:`JointTrajectory` sampled every ``≤ dt`` from rest to rest; a single sample
        when start and goal coincide.
    """
    key = argument_key(q_start, q_goal, cart_speed_cap, frame, dt)
    return remembered(chain, "joint_motion", key,
                      lambda: _plan_joint_motion(chain, q_start, q_goal, cart_speed_cap, frame, dt))


def _plan_joint_motion(chain: KinematicChain, q_start, q_goal, cart_speed_cap: float, frame: str | None,
                       dt: float) -> JointTrajectory:
    _check_rates(cart_speed_cap, dt)
    start = _check_configuration(chain, q_start, "q_start")
    goal = _check_configuration(chain, q_goal, "q_goal")
    return _time_scale(chain, np.stack((start, goal)), frame, cart_speed_cap, dt)


def plan_cartesian_path(
    chain: KinematicChain,
    q_start,
    waypoints,
    *,
    cart_speed_cap: float = 0.15,
    frame: str | None = None,
    dt: float = 0.01,
    max_step: float = 0.005,
    max_rot_step: float = 0.05,
    max_joint_step: float = 0.2,
    ik_options: dict | None = None,
) -> JointTrajectory:
    """Straight Cartesian segments from the pose at ``q_start`` through ``waypoints``.

    Each segment moves the origin of ``frame`` on a straight line and its orientation about a
    fixed axis (geodesic), split into steps of at most ``max_step`` [m] and ``max_rot_step``
    [rad]; each intermediate pose is solved by IK from the previous solution without random
    restarts, so the arm stays on one branch. Each segment is timed as in
    :func:`plan_joint_motion` and comes to rest at its waypoint.

    Args:
        chain: the kinematic chain.
        q_start: (n,) joint positions [rad] inside the limits.
        waypoints: sequence of (4, 4) target poses of ``frame`` in the base frame.
        cart_speed_cap: bound on the linear speed of ``frame`` [m/s].
        frame: the tool frame; default the chain's tip link.
        dt: largest sample spacing [s].
        max_step, max_rot_step: interpolation steps [m], [rad].
        max_joint_step: largest joint change [rad] between consecutive steps; a larger one is a
            jump between IK branches (e.g. through a singularity) and fails the segment.
        ik_options: keyword arguments for :func:`~empc_core.robots.ik.solve_ik` (tolerances,
            iterations); ``restarts`` defaults to 0 here.

    Raises:
        TrajectoryError: IK failed or jumped; ``waypoint_index`` is the waypoint whose segment failed.
    """
    key = argument_key(q_start, waypoints, cart_speed_cap, frame, dt, max_step, max_rot_step, max_joint_step,
                       ik_options)
    return remembered(chain, "cartesian_path", key, lambda: _plan_cartesian_path(
        chain, q_start, waypoints, cart_speed_cap, frame, dt, max_step, max_rot_step, max_joint_step, ik_options))


def _plan_cartesian_path(chain: KinematicChain, q_start, waypoints, cart_speed_cap: float, frame: str | None,
                         dt: float, max_step: float, max_rot_step: float, max_joint_step: float,
                         ik_options: dict | None) -> JointTrajectory:
    _check_rates(cart_speed_cap, dt)
    for name, value in (("max_step", max_step), ("max_rot_step", max_rot_step), ("max_joint_step", max_joint_step)):
        if not value > 0:
            raise ValueError(f"{name} must be > 0, got {value}")
    poses = [_check_pose(w, f"waypoint {i}") for i, w in enumerate(waypoints)]
    q = _check_configuration(chain, q_start, "q_start")
    options = {"restarts": 0, **(ik_options or {})}
    current = chain.fk(q, frame)
    pieces = []
    for index, pose in enumerate(poses):
        knots = [q]
        for target in _interpolate(current, pose, max_step, max_rot_step):
            result = solve_ik(chain, target, q0=knots[-1], frame=frame, **options)
            if not result.success:
                raise TrajectoryError(
                    f"waypoint {index}: IK failed on the way to it (position error "
                    f"{result.position_error:.4g} m, rotation error {result.rotation_error:.4g} rad)",
                    waypoint_index=index,
                )
            jump = float(np.max(np.abs(result.q - knots[-1])))
            if jump > max_joint_step:
                raise TrajectoryError(
                    f"waypoint {index}: the IK solution jumps {jump:.3g} rad in one step "
                    f"(> max_joint_step = {max_joint_step} rad); the segment passes a singularity "
                    "or a joint limit",
                    waypoint_index=index,
                )
            knots.append(result.q)
        pieces.append(_time_scale(chain, np.stack(knots), frame, cart_speed_cap, dt))
        q, current = knots[-1], pose
    if not pieces:
        return JointTrajectory(np.zeros(1), q[None, :], np.zeros((1, chain.dof)))
    return _concatenate(pieces)


def _interpolate(start: np.ndarray, goal: np.ndarray, max_step: float, max_rot_step: float) -> list[np.ndarray]:
    """Poses (4, 4) after ``start`` up to and including ``goal`` on the straight-line/geodesic
    segment, spaced at most ``max_step`` [m] and ``max_rot_step`` [rad]."""
    delta_p = goal[:3, 3] - start[:3, 3]
    delta_w = matrix_to_rotvec(goal[:3, :3] @ start[:3, :3].T)
    count = max(
        1,
        math.ceil(float(np.linalg.norm(delta_p)) / max_step),
        math.ceil(float(np.linalg.norm(delta_w)) / max_rot_step),
    )
    poses = []
    for k in range(1, count + 1):
        u = k / count
        pose = np.eye(4)
        pose[:3, :3] = rotvec_to_matrix(u * delta_w) @ start[:3, :3]
        pose[:3, 3] = start[:3, 3] + u * delta_p
        poses.append(pose)
    poses[-1] = goal
    return poses


def _min_jerk(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``s(τ)`` and ``s'(τ) = ds/dτ`` of the minimum-jerk profile."""
    return tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau)), 30.0 * tau**2 * (1.0 - tau) ** 2


def _min_jerk_inverse(s: np.ndarray) -> np.ndarray:
    """``τ`` with ``s(τ) = s`` by bisection (``s`` is increasing on [0, 1])."""
    low, high = np.zeros_like(s), np.ones_like(s)
    for _ in range(60):
        mid = 0.5 * (low + high)
        below = _min_jerk(mid)[0] < s
        low, high = np.where(below, mid, low), np.where(below, high, mid)
    return 0.5 * (low + high)


@lru_cache(maxsize=256)
def _knot_times(count: int) -> np.ndarray:
    """``τ`` of the knots ``s = j/count``, ``j = 0..count`` (read-only; the same for every path of
    ``count`` intervals)."""
    tau = _min_jerk_inverse(np.arange(count + 1) / count)
    tau.setflags(write=False)
    return tau


def _path(knots: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positions (G, n) and tangents ``dq/ds`` (G, n) of the knot polyline at ``s`` (G,)."""
    count = knots.shape[0] - 1
    x = s * count
    j = np.clip(np.floor(x).astype(int), 0, count - 1)
    delta = knots[j + 1] - knots[j]
    return knots[j] + (x - j)[:, None] * delta, delta * count


def _time_scale(chain: KinematicChain, knots: np.ndarray, frame: str | None, cap: float, dt: float) -> JointTrajectory:
    """Minimum-jerk timing of the knot polyline (K+1, n) under the joint and Cartesian caps."""
    count = knots.shape[0] - 1
    tangents = np.diff(knots, axis=0) * count  # (K, n), dq/ds per interval
    if not np.any(tangents):
        return JointTrajectory(np.zeros(1), knots[:1], np.zeros((1, chain.dof)))
    # Joints: the steepest s'(τ) over each interval's preimage [τ(j/K), τ((j+1)/K)]; s' peaks at τ = ½.
    tau_knots = _knot_times(count)
    peak = _min_jerk(np.clip(0.5, tau_knots[:-1], tau_knots[1:]))[1]  # (K,)
    duration = float(np.max(np.abs(tangents) / chain.velocity_limits * peak[:, None]))

    def cartesian_duration(tau: np.ndarray) -> float:
        """The duration [s] at which the frame's largest speed over ``tau`` equals the cap."""
        s, ds = _min_jerk(tau)
        q, tangent = _path(knots, s)
        jv = chain.jacobian(q, frame)[:, :3, :]
        return float(np.max(np.linalg.norm(np.einsum("gij,gj->gi", jv, tangent), axis=1) * ds)) / cap

    if math.isfinite(cap):
        grid = np.linspace(0.0, 1.0, max(_GRID_MIN, _GRID_PER_SEGMENT * count + 1))
        duration = max(duration, _MARGIN * cartesian_duration(grid))
    if duration == 0.0:
        raise ValueError(
            "the motion has no speed bound: give the moving joints finite velocity limits "
            "or the frame a finite cart_speed_cap"
        )
    tau = np.linspace(0.0, 1.0, math.ceil(duration / dt) + 1)
    # The returned samples themselves must respect the cap, not only the grid.
    while math.isfinite(cap) and (needed := cartesian_duration(tau)) > duration:
        duration = _MARGIN * needed
        tau = np.linspace(0.0, 1.0, math.ceil(duration / dt) + 1)
    s, ds = _min_jerk(tau)
    positions, tangent = _path(knots, s)
    positions = np.clip(positions, chain.lower, chain.upper)  # the polyline is inside; this removes rounding
    return JointTrajectory(tau * duration, positions, tangent * (ds / duration)[:, None])


def _concatenate(pieces: list[JointTrajectory]) -> JointTrajectory:
    """Join rest-to-rest pieces end to start, dropping each repeated junction sample."""
    times, positions, velocities = [pieces[0].times], [pieces[0].positions], [pieces[0].velocities]
    offset = pieces[0].duration
    for piece in pieces[1:]:
        times.append(piece.times[1:] + offset)
        positions.append(piece.positions[1:])
        velocities.append(piece.velocities[1:])
        offset += piece.duration
    return JointTrajectory(np.concatenate(times), np.concatenate(positions), np.concatenate(velocities))


def _check_configuration(chain: KinematicChain, q, name: str) -> np.ndarray:
    arr = np.asarray(q, dtype=float)
    if arr.shape != (chain.dof,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be {chain.dof} finite joint positions [rad], got shape {arr.shape}")
    if not chain.within_limits(arr):
        outside = [
            n
            for n, v, lo, hi in zip(chain.joint_names, arr, chain.lower, chain.upper, strict=True)
            if not lo <= v <= hi
        ]
        raise ValueError(f"{name} is outside the joint limits at {outside}")
    return arr


def _check_rates(cap: float, dt: float) -> None:
    if not cap > 0:
        raise ValueError(f"cart_speed_cap must be > 0 [m/s], got {cap}")
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be a finite number > 0 [s], got {dt}")


def display_payload(trajectories: Iterable[JointTrajectory], dt: float = 0.1) -> dict[str, list]:
    """Trajectories played one after another, resampled every ``dt`` [s], as the JSON-ready
    ``{"times": (M,) [s], "positions": (M, n) [rad]}`` a monitor animates (an attempt's
    ``info["trajectory"]``); empty lists when there is none. A monitor draws at ≤ 20 Hz, so finer
    samples would only bloat the event log."""
    times: list[float] = []
    positions: list[list[float]] = []
    offset = 0.0
    for traj in trajectories:
        t = np.append(np.arange(0.0, traj.duration, dt), traj.duration)
        t = t[np.r_[True, np.diff(t) > 1e-9]]
        if times:  # a trajectory starts where the previous one ended
            t = t[1:]
        q = np.stack([np.interp(t, traj.times, traj.positions[:, j]) for j in range(traj.positions.shape[1])], axis=1)
        times.extend((t + offset).tolist())
        positions.extend(q.tolist())
        offset += traj.duration
    return {"times": times, "positions": positions}
