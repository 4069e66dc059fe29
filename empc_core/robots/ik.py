"""Inverse kinematics of a :class:`~empc_core.robots.chain.KinematicChain` by damped least squares.

The pose error of ``frame`` at ``q`` against the target ``(R*, p*)`` is the 6-vector

    e(q) = [p* − p(q);  w · log(R* · R(q)ᵀ)]

(position [m], rotation vector [rad] scaled by ``w`` [m/rad] so both parts are lengths), in the
base frame like the geometric Jacobian ``J``. Each iteration takes the Levenberg–Marquardt step

    Δq = (J_wᵀ J_w + λ I)⁻¹ J_wᵀ e,   λ = ½ eᵀe + λ₀

with the damping tied to the remaining error (Sugihara, "Solvability-unconcerned inverse
kinematics by the Levenberg–Marquardt method", IEEE T-RO 2011): large far from the target,
where it keeps steps short, and vanishing near it, where convergence becomes quadratic. The
step is then projected onto the joint limits. An attempt that does not converge is restarted
from a random configuration inside the limits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import math
from dataclasses import dataclass

import numpy as np

from .rotations import _rotvec9, check_pose as _check_pose, frozen as _frozen

if TYPE_CHECKING:
    from .chain import KinematicChain

__all__ = ["IKResult", "solve_ik"]

_DAMPING_FLOOR = 1e-6  # λ₀ [m²]: keeps the normal equations well posed at a singularity
_STALL_RATIO = 0.95  # an attempt counts as stalled when ½eᵀe shrinks by less than 5 % ...
_STALL_ITERS = 8  # ... over this many iterations


@dataclass(frozen=True, eq=False)
class IKResult:
    """Outcome of :func:`solve_ik`.

    Attributes:
        q: (n,) joint positions [rad], inside the joint limits; the best found if not ``success``.
        success: whether ``position_error <= pos_tol`` and ``rotation_error <= rot_tol``.
        position_error: ``‖p* − p(q)‖`` [m].
        rotation_error: angle of ``R* · R(q)ᵀ`` [rad].
        iterations: iterations over all attempts.
        restarts: random restarts used (0 when the attempt from ``q0`` succeeded).
    """

    q: np.ndarray
    success: bool
    position_error: float
    rotation_error: float
    iterations: int
    restarts: int


def solve_ik(
    chain: KinematicChain,
    target,
    q0=None,
    frame: str | None = None,
    *,
    pos_tol: float = 1e-3,
    rot_tol: float = 1e-2,
    max_iters: int = 60,
    restarts: int = 30,
    rotation_weight: float = 0.2,
    rng: np.random.Generator | int | None = None,
) -> IKResult:
    """Joint positions ``q`` with ``chain.fk(q, frame) ≈ target``.

    Args:
        chain: the kinematic chain.
        target: (4, 4) desired pose of ``frame`` in the base frame.
        q0: (n,) start [rad], clipped into the limits; default the zero pose clipped into them.
        frame: a link or extra frame of ``chain``; default its tip link.
        pos_tol: position tolerance [m] for success.
        rot_tol: rotation tolerance [rad] for success.
        max_iters: iterations per attempt.
        restarts: random restarts after the attempt from ``q0`` fails; 0 keeps the solution
            on the branch reached from ``q0`` (as path following needs).
        rotation_weight: ``w`` [m/rad], the length that one radian of orientation error counts as.
        rng: generator or seed for the restarts; ``None`` seeds with 0, so results repeat.

    Returns:
        An :class:`IKResult`; ``q`` always lies inside the joint limits.
    """
    pose = _check_pose(target, "target")
    ref = chain._frame(frame)
    if not (pos_tol > 0 and rot_tol > 0):
        raise ValueError(f"pos_tol [m] and rot_tol [rad] must be > 0, got {pos_tol}, {rot_tol}")
    if max_iters < 1 or restarts < 0:
        raise ValueError(f"max_iters must be >= 1 and restarts >= 0, got {max_iters}, {restarts}")
    if not rotation_weight > 0:
        raise ValueError(f"rotation_weight must be > 0 [m/rad], got {rotation_weight}")
    lower, upper = chain.lower, chain.upper
    start = np.zeros(chain.dof) if q0 is None else np.asarray(q0, dtype=float)
    if start.shape != (chain.dof,) or not np.all(np.isfinite(start)):
        raise ValueError(f"q0 must be finite with shape ({chain.dof},), got shape {start.shape}")
    start = np.clip(start, lower, upper)
    generator = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(0 if rng is None else rng)
    # Continuous joints restart within one turn.
    low = np.where(np.isfinite(lower), lower, -math.pi)
    high = np.where(np.isfinite(upper), upper, math.pi)

    target_rows = tuple(tuple(float(x) for x in row) for row in pose[:3, :3])
    target_p = tuple(float(x) for x in pose[:3, 3])
    tol = (pos_tol, rot_tol)
    weights = np.array([1.0, 1.0, 1.0, rotation_weight, rotation_weight, rotation_weight])
    identity = np.eye(chain.dof)

    best = None
    iterations = 0
    for attempt in range(restarts + 1):
        q = start if attempt == 0 else generator.uniform(low, high)
        q, pos_err, rot_err, used = _attempt(
            chain, ref, q, target_rows, target_p, tol, weights, identity, lower, upper, max_iters
        )
        iterations += used
        if best is None or (pos_err + rotation_weight * rot_err) < (best[1] + rotation_weight * best[2]):
            best = (q, pos_err, rot_err)
        if pos_err <= pos_tol and rot_err <= rot_tol:
            return IKResult(_frozen(q), True, pos_err, rot_err, iterations, attempt)
    q, pos_err, rot_err = best
    return IKResult(_frozen(q), False, pos_err, rot_err, iterations, restarts)


def _attempt(chain, ref, q, target_rows, target_p, tol, weights, identity, lower, upper, max_iters):
    """One damped-least-squares descent from ``q``: returns (q, position error, rotation error,
    iterations)."""
    (t00, t01, t02), (t10, t11, t12), (t20, t21, t22) = target_rows
    pos_tol, rot_tol = tol
    history = []
    for it in range(max_iters + 1):
        rot, (px, py, pz), jac = chain._jacobian_scalar(q.tolist(), ref)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
        ex, ey, ez = target_p[0] - px, target_p[1] - py, target_p[2] - pz
        # R* · Rᵀ, entry (i, j) = row i of R* · row j of R
        wx, wy, wz = _rotvec9(
            t00 * r00 + t01 * r01 + t02 * r02,
            t00 * r10 + t01 * r11 + t02 * r12,
            t00 * r20 + t01 * r21 + t02 * r22,
            t10 * r00 + t11 * r01 + t12 * r02,
            t10 * r10 + t11 * r11 + t12 * r12,
            t10 * r20 + t11 * r21 + t12 * r22,
            t20 * r00 + t21 * r01 + t22 * r02,
            t20 * r10 + t21 * r11 + t22 * r12,
            t20 * r20 + t21 * r21 + t22 * r22,
        )
        pos_err = math.sqrt(ex * ex + ey * ey + ez * ez)
        rot_err = math.sqrt(wx * wx + wy * wy + wz * wz)
        if (pos_err <= pos_tol and rot_err <= rot_tol) or it == max_iters:
            break
        err = np.array((ex, ey, ez, wx, wy, wz)) * weights
        energy = 0.5 * float(err @ err)
        history.append(energy)
        if it >= _STALL_ITERS and energy > _STALL_RATIO * history[it - _STALL_ITERS]:
            break
        jw = jac * weights[:, None]
        step = np.linalg.solve(jw.T @ jw + (energy + _DAMPING_FLOOR) * identity, jw.T @ err)
        q = np.clip(q + step, lower, upper)
    return q, pos_err, rot_err, it
