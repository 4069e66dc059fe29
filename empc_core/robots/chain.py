"""Serial kinematic chains: joint table, forward kinematics and the geometric Jacobian.

A chain is a path of joints ``base → link_1 → … → link_m``. Joint ``j`` places its child link
at ``T_parent · T_origin(xyz, rpy) · Rot(axis, q_j)`` (the URDF convention: ``rpy`` is fixed-axis
roll-pitch-yaw, ``R = Rz(yaw)·Ry(pitch)·Rx(roll)``). Lengths are in [m], angles in [rad],
joint rates in [rad/s]; every pose is a homogeneous (4, 4) matrix in the base-link frame.

Forward kinematics is vectorised over a batch of configurations. Every joint rotation is
written as ``Rot(a, q) = U·Rz(q)·Uᵀ`` with a constant ``U`` (``U e_z = a``), so the running
rotation is kept as ``R·U``: each step is one constant 3×3 product over the whole batch (a
single matrix multiply) followed by a planar rotation of two columns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise
from typing import Mapping, Sequence

import numpy as np

from .ik import solve_ik
from .memo import argument_key, remembered
from .rotations import check_pose as _check_pose, frozen as _frozen, matrix_to_rotvec
from .rotations import rotvec_to_matrix, rpy_to_matrix

__all__ = [
    "Joint",
    "KinematicChain",
    "rpy_to_matrix",
    "rotvec_to_matrix",
    "matrix_to_rotvec",
]

_KINDS = ("revolute", "continuous", "fixed")


def _z_to_axis(axis: np.ndarray) -> np.ndarray:
    """A rotation ``U`` (3, 3) with ``U · e_z = axis`` (unit); the identity for ``+z``."""
    z = np.array([0.0, 0.0, 1.0])
    if np.allclose(axis, z, rtol=0.0, atol=1e-15):
        return np.eye(3)
    if np.allclose(axis, -z, rtol=0.0, atol=1e-15):
        return np.diag([1.0, -1.0, -1.0])
    w = np.cross(z, axis)
    return rotvec_to_matrix(w / np.linalg.norm(w) * math.acos(float(np.clip(axis[2], -1.0, 1.0))))


def _vector3(value, joint: str, field: str) -> tuple[float, float, float]:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"joint {joint!r}: {field} must be 3 numbers, got {value!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"joint {joint!r}: {field} must be 3 finite numbers, got {value!r}")
    return float(v[0]), float(v[1]), float(v[2])


@dataclass(frozen=True)
class Joint:
    """One joint of a serial chain, as in a URDF ``<joint>``.

    Attributes:
        name: joint name.
        parent, child: names of the parent and child links.
        origin_xyz: (3,) translation [m] of the joint frame in the parent link frame.
        origin_rpy: (3,) roll-pitch-yaw [rad] of the joint frame in the parent link frame.
        axis: (3,) rotation axis in the joint frame; normalised on construction (ignored for
            ``"fixed"``).
        kind: ``"revolute"`` (finite limits), ``"continuous"`` (unlimited) or ``"fixed"``.
        lower, upper: position limits [rad]; ``-inf``/``inf`` for continuous joints.
        velocity: speed limit [rad/s], > 0 (``inf`` for none).
    """

    name: str
    parent: str
    child: str
    origin_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    origin_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    kind: str = "revolute"
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"joint name must be a non-empty string, got {self.name!r}")
        for field in ("parent", "child"):
            value = getattr(self, field)
            if not isinstance(value, str) or not value:
                raise ValueError(f"joint {self.name!r}: {field} must be a non-empty link name, got {value!r}")
        if self.parent == self.child:
            raise ValueError(f"joint {self.name!r}: parent and child are the same link {self.parent!r}")
        if self.kind not in _KINDS:
            raise ValueError(f"joint {self.name!r}: kind must be one of {_KINDS}, got {self.kind!r}")
        object.__setattr__(self, "origin_xyz", _vector3(self.origin_xyz, self.name, "origin_xyz"))
        object.__setattr__(self, "origin_rpy", _vector3(self.origin_rpy, self.name, "origin_rpy"))
        lower, upper, velocity = float(self.lower), float(self.upper), float(self.velocity)
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "velocity", velocity)
        if self.kind == "fixed":
            return
        axis = np.asarray(_vector3(self.axis, self.name, "axis"))
        norm = float(np.linalg.norm(axis))
        if norm < 1e-9:
            raise ValueError(f"joint {self.name!r}: axis must be non-zero, got {self.axis!r}")
        object.__setattr__(self, "axis", tuple(float(a) for a in axis / norm))
        if self.kind == "revolute":
            if not (math.isfinite(lower) and math.isfinite(upper) and lower <= upper):
                raise ValueError(
                    f"joint {self.name!r}: a revolute joint needs finite limits lower <= upper [rad], "
                    f"got lower={self.lower!r}, upper={self.upper!r}"
                )
        elif lower != -math.inf or upper != math.inf:
            raise ValueError(
                f"joint {self.name!r}: a continuous joint is unlimited (lower=-inf, upper=inf), "
                f"got lower={self.lower!r}, upper={self.upper!r}; use kind='revolute' for limits"
            )
        if not velocity > 0.0:
            raise ValueError(f"joint {self.name!r}: velocity limit must be > 0 [rad/s], got {self.velocity!r}")

    @property
    def movable(self) -> bool:
        """Whether the joint has a degree of freedom (revolute or continuous)."""
        return self.kind != "fixed"


@dataclass(frozen=True, eq=False)
class _Step:
    """A joint compiled for the ``R·U`` recursion: ``p ← p + (R·U)·v``, ``(R·U) ← (R·U)·g``, then
    the planar rotation by ``q[index]`` (``index = -1`` for fixed joints)."""

    g: np.ndarray  # (3, 3) = U_parentᵀ · R_origin · U_child
    v: np.ndarray  # (3,)   = U_parentᵀ · xyz
    index: int
    g_rows: tuple  # g as nested float tuples for the scalar path
    v_tuple: tuple


@dataclass(frozen=True, eq=False)
class _FrameRef:
    """A named frame: fixed offset ``(g, v)`` from the ``R·U`` state of link ``link``."""

    link: int
    g: np.ndarray  # (3, 3) = U_linkᵀ · R_offset
    v: np.ndarray  # (3,)   = U_linkᵀ · p_offset
    g_rows: tuple
    v_tuple: tuple
    trivial: bool  # g = I and v = 0: the link frame itself with U = I


class KinematicChain:
    """A serial chain of :class:`Joint` objects with extra fixed frames.

    Args:
        joints: joints in order from the base; joint ``k``'s parent is joint ``k-1``'s child.
        frames: extra named frames, ``name → (link, T)`` with ``T`` the (4, 4) pose of the frame
            in that link's frame (e.g. a tool tip).

    Attributes:
        joints: the joint table, tuple.
        joint_names: names of the movable joints, in order (length ``dof``).
        lower, upper: (dof,) position limits [rad] (``±inf`` for continuous joints).
        velocity_limits: (dof,) speed limits [rad/s].
        link_names: every link from the base to the tip.
        frame_names: the extra frames' names.
        base_link, tip_link: the first and last link; ``tip_link`` is the default frame.
        dof: number of movable joints ``n``.
    """

    def __init__(
        self,
        joints: Sequence[Joint],
        frames: Mapping[str, tuple[str, np.ndarray]] | None = None,
    ) -> None:
        joints = tuple(joints)
        if not joints:
            raise ValueError("a kinematic chain needs at least one joint")
        for joint in joints:
            if not isinstance(joint, Joint):
                raise ValueError(f"joints must be Joint instances, got {type(joint).__name__}")
        names = [j.name for j in joints]
        if len(set(names)) != len(names):
            raise ValueError(f"joint names must be unique, got {names}")
        for prev, joint in pairwise(joints):
            if joint.parent != prev.child:
                raise ValueError(
                    f"joint {joint.name!r}: parent {joint.parent!r} is not the child {prev.child!r} of "
                    f"the preceding joint {prev.name!r}; list joints in order from the base"
                )
        links = (joints[0].parent,) + tuple(j.child for j in joints)
        if len(set(links)) != len(links):
            raise ValueError(f"a serial chain visits each link once, got {list(links)}")

        self.joints: tuple[Joint, ...] = joints
        self.link_names: tuple[str, ...] = links
        self.base_link: str = links[0]
        self.tip_link: str = links[-1]
        movable = [j for j in joints if j.movable]
        self.joint_names: tuple[str, ...] = tuple(j.name for j in movable)
        self.dof: int = len(movable)
        self.lower = _frozen(np.array([j.lower for j in movable]))
        self.upper = _frozen(np.array([j.upper for j in movable]))
        self.velocity_limits = _frozen(np.array([j.velocity for j in movable]))

        u_links = [np.eye(3)]
        steps = []
        index = 0
        for joint in joints:
            u_child = _z_to_axis(np.asarray(joint.axis)) if joint.movable else np.eye(3)
            g = u_links[-1].T @ rpy_to_matrix(joint.origin_rpy) @ u_child
            v = u_links[-1].T @ np.asarray(joint.origin_xyz)
            steps.append(_Step(_frozen(g), _frozen(v), index if joint.movable else -1, _rows(g), tuple(v.tolist())))
            index += joint.movable
            u_links.append(u_child)
        self._steps: tuple[_Step, ...] = tuple(steps)
        # Jacobian column of each movable joint: the link whose origin and z column it uses.
        self._joint_link = np.array([k + 1 for k, j in enumerate(joints) if j.movable], dtype=int)

        self._frames: dict[str, _FrameRef] = {}
        for k, link in enumerate(links):
            ut = u_links[k].T
            self._frames[link] = _frame_ref(k, ut, np.zeros(3))
        frame_names = []
        for name, spec in (frames or {}).items():
            if not isinstance(name, str) or not name:
                raise ValueError(f"frame names must be non-empty strings, got {name!r}")
            if name in self._frames:
                raise ValueError(f"frame {name!r} clashes with a link or frame of the same name")
            try:
                link, pose = spec
            except (TypeError, ValueError):
                raise ValueError(f"frame {name!r}: expected (link, (4, 4) pose), got {spec!r}") from None
            if link not in links:
                raise ValueError(f"frame {name!r}: unknown link {link!r}; links are {list(links)}")
            pose = _check_pose(pose, f"frame {name!r}")
            k = links.index(link)
            ut = u_links[k].T
            self._frames[name] = _frame_ref(k, ut @ pose[:3, :3], ut @ pose[:3, 3])
            frame_names.append(name)
        self.frame_names: tuple[str, ...] = tuple(frame_names)

    def __repr__(self) -> str:
        return f"KinematicChain(dof={self.dof}, links={list(self.link_names)}, frames={list(self.frame_names)})"

    def fk(self, q, frame: str | None = None) -> np.ndarray:
        """Pose of ``frame`` in the base frame.

        Args:
            q: joint positions [rad], shape (n,) or a batch (N, n).
            frame: a link or extra frame name; default the tip link.

        Returns:
            (4, 4) homogeneous transform for q of shape (n,), (N, 4, 4) for (N, n).
        """
        ref = self._frame(frame)
        q, batched = self._check_q(q)
        if not batched:
            rot, pos = self._frame_scalar(q.tolist(), ref)
            out = np.eye(4)
            out[:3, :3] = np.array(rot).reshape(3, 3)
            out[:3, 3] = pos
            return out
        (state,) = self._propagate(q, ref.link, keep=False)
        return self._pose_batch(state, ref)

    def fk_all(self, q) -> dict[str, np.ndarray]:
        """Poses of every link (base to tip) and every extra frame.

        Args:
            q: joint positions [rad], shape (n,) or (N, n).

        Returns:
            ``name → pose``, (4, 4) or (N, 4, 4) each, links first in chain order.
        """
        q, batched = self._check_q(q)
        states = self._propagate(q if batched else q[None, :], len(self.link_names) - 1)
        out = {name: self._pose_batch(states[ref.link], ref) for name, ref in self._frames.items()}
        return out if batched else {name: pose[0] for name, pose in out.items()}

    def jacobian(self, q, frame: str | None = None) -> np.ndarray:
        """Geometric Jacobian of ``frame`` in the base frame.

        Rows are ``[v; ω]``: the linear velocity [m/s] of the frame origin and the angular
        velocity [rad/s], both in base coordinates, per unit joint rate [rad/s]; columns of
        joints beyond the frame's link are zero.

        Args:
            q: joint positions [rad], shape (n,) or (N, n).
            frame: a link or extra frame name; default the tip link.

        Returns:
            (6, n), or (N, 6, n) for a batch.
        """
        ref = self._frame(frame)
        q, batched = self._check_q(q)
        if not batched:
            _, _, jac = self._jacobian_scalar(q.tolist(), ref)
            return jac
        states = self._propagate(q, ref.link)
        target = self._pose_batch(states[ref.link], ref)[:, :3, 3]
        jac = np.zeros((q.shape[0], 6, self.dof))
        lever = np.empty((3, q.shape[0]))
        for i, link in enumerate(self._joint_link):
            if link > ref.link:
                break
            cols, pos = states[link]
            z = cols[2]  # (3, N): world axis of joint i
            np.subtract(target.T, pos, out=lever)
            # z × lever, component by component (the products and differences np.cross forms)
            jac[:, 0, i] = z[1] * lever[2] - z[2] * lever[1]
            jac[:, 1, i] = z[2] * lever[0] - z[0] * lever[2]
            jac[:, 2, i] = z[0] * lever[1] - z[1] * lever[0]
            jac[:, 3:, i] = z.T
        return jac

    def within_limits(self, q, tol: float = 0.0):
        """Whether ``lower - tol <= q <= upper + tol`` for every joint.

        Args:
            q: joint positions [rad], shape (n,) or (N, n).
            tol: slack [rad], ≥ 0.

        Returns:
            ``bool`` for (n,), a (N,) bool array for (N, n).
        """
        q, batched = self._check_q(q)
        ok = np.all((q >= self.lower - tol) & (q <= self.upper + tol), axis=-1)
        return ok if batched else bool(ok)

    def ik(self, target, q0=None, frame: str | None = None, **options):
        """Joint positions that put ``frame`` at ``target`` (4, 4); see :func:`empc_core.robots.ik.solve_ik`
        for ``options`` and the returned :class:`~empc_core.robots.ik.IKResult`.

        The result is remembered for the same arguments (:mod:`.memo`) unless ``rng`` is a
        Generator (whose state the restarts advance)."""
        key = argument_key(target, q0, frame, options)
        return remembered(self, "ik", key, lambda: solve_ik(self, target, q0=q0, frame=frame, **options))

    def _frame(self, frame: str | None) -> _FrameRef:
        name = self.tip_link if frame is None else frame
        try:
            return self._frames[name]
        except (KeyError, TypeError):
            raise KeyError(f"unknown frame {name!r}; known frames are {list(self._frames)}") from None

    def _check_q(self, q) -> tuple[np.ndarray, bool]:
        arr = np.asarray(q, dtype=float)
        if arr.ndim == 1 and arr.shape[0] == self.dof:
            return arr, False
        if arr.ndim == 2 and arr.shape[1] == self.dof:
            return arr, True
        raise ValueError(f"q must have shape ({self.dof},) or (N, {self.dof}), got {arr.shape}")

    def _propagate(self, q: np.ndarray, last_link: int, keep: bool = True) -> list[tuple[np.ndarray, np.ndarray]]:
        """Batched ``R·U`` states of links ``0..last_link`` (only the last one unless ``keep``).

        Each state is ``(cols, p)``: ``cols`` (3, 3, N) with ``cols[k]`` the k-th column of
        ``R·U`` as a (3, N) block, and ``p`` (3, N) the link origin [m]. The batch axis is last
        and every update writes into preallocated buffers: large temporaries would cost more
        in allocation than the arithmetic.
        """
        n = q.shape[0]
        depth = last_link + 1 if keep else min(last_link + 1, 2)
        cols = np.empty((depth, 3, 3, n))
        pos = np.empty((depth, 3, n))
        cols[0] = np.eye(3)[:, :, None]
        pos[0] = 0.0
        qt = np.ascontiguousarray(q.T)
        cos, sin = np.cos(qt), np.sin(qt)
        tx, ty = np.empty((3, n)), np.empty((3, n))
        for k, step in enumerate(self._steps[:last_link]):
            src, dst = (k, k + 1) if keep else (k % 2, (k + 1) % 2)
            flat = cols[src].reshape(3, -1)
            np.matmul(step.v, flat, out=pos[dst].reshape(-1))
            pos[dst] += pos[src]
            np.matmul(step.g.T, flat, out=cols[dst].reshape(3, -1))
            if step.index >= 0:
                c, s = cos[step.index], sin[step.index]
                x, y = cols[dst, 0], cols[dst, 1]
                np.multiply(s, y, out=tx)
                np.multiply(s, x, out=ty)
                x *= c
                x += tx
                y *= c
                y -= ty
        if keep:
            return [(cols[k], pos[k]) for k in range(depth)]
        return [(cols[last_link % 2], pos[last_link % 2])]

    @staticmethod
    def _pose_batch(state: tuple[np.ndarray, np.ndarray], ref: _FrameRef) -> np.ndarray:
        cols, pos = state
        n = pos.shape[1]
        out = np.zeros((n, 4, 4))
        flat = cols.reshape(3, -1)
        out[:, :3, :3] = (ref.g.T @ flat).reshape(3, 3, n).transpose(2, 1, 0)
        out[:, :3, 3] = (pos + (ref.v @ flat).reshape(3, n)).T
        out[:, 3, 3] = 1.0
        return out

    def _states_scalar(self, q: list, last_link: int) -> list[tuple[tuple, tuple]]:
        """Scalar twin of :meth:`_propagate` for one configuration, in plain floats: ``(r, p)`` per
        link with ``r`` the row-major nine entries of ``R·U`` (the IK loop calls this; numpy's
        per-call overhead would dominate 3×3 arithmetic)."""
        r = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        p = (0.0, 0.0, 0.0)
        states = [(r, p)]
        cos, sin = math.cos, math.sin
        for step in self._steps[:last_link]:
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
            (g00, g01, g02), (g10, g11, g12), (g20, g21, g22) = step.g_rows
            vx, vy, vz = step.v_tuple
            p = (
                p[0] + r00 * vx + r01 * vy + r02 * vz,
                p[1] + r10 * vx + r11 * vy + r12 * vz,
                p[2] + r20 * vx + r21 * vy + r22 * vz,
            )
            if step.index >= 0:
                c, s = cos(q[step.index]), sin(q[step.index])
                g00, g01 = c * g00 + s * g01, c * g01 - s * g00
                g10, g11 = c * g10 + s * g11, c * g11 - s * g10
                g20, g21 = c * g20 + s * g21, c * g21 - s * g20
            r = (
                r00 * g00 + r01 * g10 + r02 * g20,
                r00 * g01 + r01 * g11 + r02 * g21,
                r00 * g02 + r01 * g12 + r02 * g22,
                r10 * g00 + r11 * g10 + r12 * g20,
                r10 * g01 + r11 * g11 + r12 * g21,
                r10 * g02 + r11 * g12 + r12 * g22,
                r20 * g00 + r21 * g10 + r22 * g20,
                r20 * g01 + r21 * g11 + r22 * g21,
                r20 * g02 + r21 * g12 + r22 * g22,
            )
            states.append((r, p))
        return states

    @staticmethod
    def _offset_scalar(state: tuple[tuple, tuple], ref: _FrameRef) -> tuple[tuple, tuple]:
        r, p = state
        if ref.trivial:
            return r, p
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
        (g00, g01, g02), (g10, g11, g12), (g20, g21, g22) = ref.g_rows
        vx, vy, vz = ref.v_tuple
        return (
            (
                r00 * g00 + r01 * g10 + r02 * g20,
                r00 * g01 + r01 * g11 + r02 * g21,
                r00 * g02 + r01 * g12 + r02 * g22,
                r10 * g00 + r11 * g10 + r12 * g20,
                r10 * g01 + r11 * g11 + r12 * g21,
                r10 * g02 + r11 * g12 + r12 * g22,
                r20 * g00 + r21 * g10 + r22 * g20,
                r20 * g01 + r21 * g11 + r22 * g21,
                r20 * g02 + r21 * g12 + r22 * g22,
            ),
            (
                p[0] + r00 * vx + r01 * vy + r02 * vz,
                p[1] + r10 * vx + r11 * vy + r12 * vz,
                p[2] + r20 * vx + r21 * vy + r22 * vz,
            ),
        )

    def _frame_scalar(self, q: list, ref: _FrameRef) -> tuple[tuple, tuple]:
        """Rotation (nine floats, row-major) and origin (three floats) of a frame at one ``q``."""
        return self._offset_scalar(self._states_scalar(q, ref.link)[ref.link], ref)

    def _jacobian_scalar(self, q: list, ref: _FrameRef) -> tuple[tuple, tuple, np.ndarray]:
        """Frame rotation (nine floats), origin (three floats) and (6, n) Jacobian at one ``q``."""
        states = self._states_scalar(q, ref.link)
        rot, (px, py, pz) = self._offset_scalar(states[ref.link], ref)
        jac = [[0.0] * self.dof for _ in range(6)]
        jv0, jv1, jv2, jw0, jw1, jw2 = jac
        for i, link in enumerate(self._joint_link):
            if link > ref.link:
                break
            r, (ox, oy, oz) = states[link]
            zx, zy, zz = r[2], r[5], r[8]  # third column of R·U: the joint axis in the base frame
            dx, dy, dz = px - ox, py - oy, pz - oz
            jv0[i] = zy * dz - zz * dy
            jv1[i] = zz * dx - zx * dz
            jv2[i] = zx * dy - zy * dx
            jw0[i], jw1[i], jw2[i] = zx, zy, zz
        return rot, (px, py, pz), np.array(jac)


def _rows(m: np.ndarray) -> tuple:
    return tuple(tuple(float(x) for x in row) for row in m)


def _frame_ref(link: int, g: np.ndarray, v: np.ndarray) -> _FrameRef:
    trivial = bool(np.array_equal(g, np.eye(3)) and not np.any(v))
    return _FrameRef(link, _frozen(g), _frozen(v), _rows(g), tuple(v.tolist()), trivial)
