"""Rotations and rigid transforms shared by the chain and its inverse kinematics (the floor
both build on): roll-pitch-yaw and rotation-vector conversions, pose checks, frozen arrays.

Angles in [rad]; a pose is a homogeneous (4, 4) matrix.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["rpy_to_matrix", "rotvec_to_matrix", "matrix_to_rotvec", "check_pose", "frozen"]


def _skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rpy_to_matrix(rpy) -> np.ndarray:
    """Rotation matrix (3, 3) of URDF roll-pitch-yaw angles ``rpy`` (3,) [rad].

    ``R = Rz(yaw) · Ry(pitch) · Rx(roll)`` (rotations about the fixed parent axes).
    """
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotvec_to_matrix(w) -> np.ndarray:
    """Rotation matrix (3, 3) of a rotation vector ``w`` (3,) = angle [rad] · unit axis (Rodrigues)."""
    w = np.asarray(w, dtype=float).reshape(3)
    theta = float(np.linalg.norm(w))
    if theta < 1e-12:
        return np.eye(3) + _skew(w)
    k = _skew(w / theta)
    return np.eye(3) + math.sin(theta) * k + (1.0 - math.cos(theta)) * (k @ k)


def matrix_to_rotvec(rot) -> np.ndarray:
    """Rotation vector (3,) [rad] of a rotation matrix ``rot`` (3, 3): the inverse of
    :func:`rotvec_to_matrix`, with angle in ``[0, π]``. Accurate near 0 and near π."""
    m = np.asarray(rot, dtype=float).reshape(3, 3)
    return np.array(_rotvec9(*(float(x) for x in m.ravel())))


def _rotvec9(m00, m01, m02, m10, m11, m12, m20, m21, m22) -> tuple[float, float, float]:
    """Log map of a row-major 3×3 rotation given as nine floats (a scalar path for the IK loop)."""
    vx, vy, vz = 0.5 * (m21 - m12), 0.5 * (m02 - m20), 0.5 * (m10 - m01)  # sin θ · axis
    s = math.sqrt(vx * vx + vy * vy + vz * vz)
    c = max(-1.0, min(1.0, 0.5 * (m00 + m11 + m22 - 1.0)))
    theta = math.atan2(s, c)
    if c > -0.9:
        if s < 1e-15:
            return vx, vy, vz
        f = theta / s
        return f * vx, f * vy, f * vz
    # Near θ = π the skew part vanishes; read the axis from the symmetric part
    # a·aᵀ = (sym(R) − c·I) / (1 − c), from its largest diagonal entry.
    d = 1.0 - c
    axx, ayy, azz = (m00 - c) / d, (m11 - c) / d, (m22 - c) / d
    if axx >= ayy and axx >= azz:
        ax = math.sqrt(max(axx, 0.0))
        ay, az = 0.5 * (m01 + m10) / d / ax, 0.5 * (m02 + m20) / d / ax
    elif ayy >= azz:
        ay = math.sqrt(max(ayy, 0.0))
        ax, az = 0.5 * (m01 + m10) / d / ay, 0.5 * (m12 + m21) / d / ay
    else:
        az = math.sqrt(max(azz, 0.0))
        ax, ay = 0.5 * (m02 + m20) / d / az, 0.5 * (m12 + m21) / d / az
    n = math.sqrt(ax * ax + ay * ay + az * az)
    if ax * vx + ay * vy + az * vz < 0.0:
        n = -n
    f = theta / n
    return f * ax, f * ay, f * az


def frozen(a: np.ndarray) -> np.ndarray:
    """``a``, made read-only."""
    a.setflags(write=False)
    return a


def check_pose(pose, what: str) -> np.ndarray:
    """A rigid (4, 4) transform as a float array, or ValueError naming ``what``."""
    try:
        t = np.array(pose, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected a (4, 4) pose, got {pose!r}") from None
    if t.shape != (4, 4) or not np.all(np.isfinite(t)):
        raise ValueError(f"{what}: expected a finite (4, 4) pose, got shape {t.shape}")
    rot = t[:3, :3]
    # np.allclose's test |a − b| <= atol + rtol·|b| (rtol 1e-5), written out: the same verdicts
    # on finite arrays at a fraction of the cost; an orthonormal block's determinant is ±1, so
    # its sign is that of the triple product.
    (a, b, c), (d, e, f), (g, h, i) = rot.tolist()
    if not (bool(np.all(np.abs(rot @ rot.T - _EYE3) <= _ROTATION_TOL))
            and a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) > 0):
        raise ValueError(f"{what}: the upper-left 3×3 block is not a rotation matrix")
    if not bool(np.all(np.abs(t[3] - _LAST_ROW) <= _LAST_ROW_TOL)):
        raise ValueError(f"{what}: the last row must be (0, 0, 0, 1), got {t[3].tolist()}")
    return t


_EYE3 = frozen(np.eye(3))
_ROTATION_TOL = frozen(1e-6 + 1e-5 * np.abs(_EYE3))
_LAST_ROW = frozen(np.array([0.0, 0.0, 0.0, 1.0]))
_LAST_ROW_TOL = frozen(1e-8 + 1e-5 * np.abs(_LAST_ROW))
