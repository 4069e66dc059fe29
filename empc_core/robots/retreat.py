"""The way back to a safe state from where a stopped motion left the arm, and the way to where
a planned motion starts from where the arm is.

A retreat moves the tool frame by a fixed offset in a straight Cartesian line (out of the food,
away from the head, up from the part), keeping its orientation, then goes home in joint space,
minimum-jerk timed like every other motion (:mod:`.trajectory`). When the straight line cannot
be followed (IK fails or jumps), or the offset is zero, the retreat is the joint move alone.
"""

from __future__ import annotations

import numpy as np

from .chain import KinematicChain
from .motion import MotionPlan
from .trajectory import TrajectoryError, plan_cartesian_path, plan_joint_motion

__all__ = ["plan_retreat", "retreat_from_stop", "from_where_the_arm_is"]


def plan_retreat(chain: KinematicChain, q_from, q_home, offset, *, frame: str | None = None,
                 cart_speed_cap: float = 0.1, dt: float = 0.02, max_step: float = 0.01,
                 max_rot_step: float = 0.1) -> MotionPlan:
    """The retreat from ``q_from`` (n,) [rad]: ``frame`` moved by ``offset`` (3,) [m] in the base
    frame (phase ``"retreat"``), then a joint move to ``q_home`` (n,) [rad] (phase ``"home"``).

    ``q_from`` is clipped into the joint limits first (a stopped arm may sit a rounding outside).
    """
    q = np.clip(np.asarray(q_from, dtype=float), chain.lower, chain.upper)
    shift = np.asarray(offset, dtype=float)
    if shift.shape != (3,) or not np.all(np.isfinite(shift)):
        raise ValueError(f"offset must be 3 finite numbers [m], got {offset!r}")
    timing = {"cart_speed_cap": cart_speed_cap, "frame": frame, "dt": dt}
    segments = []
    reason = ""
    if np.linalg.norm(shift) > 0.0:
        pose = chain.fk(q, frame)
        target = pose.copy()
        target[:3, 3] += shift
        try:
            away = plan_cartesian_path(chain, q, [target], max_step=max_step, max_rot_step=max_rot_step, **timing)
            segments.append(("retreat", away))
            q = np.array(away.positions[-1])
        except TrajectoryError as exc:
            reason = f"no straight retreat ({exc}); straight home in joint space"
    segments.append(("home", plan_joint_motion(chain, q, q_home, **timing)))
    return MotionPlan(True, reason, 0.0, tuple(segments))


def retreat_from_stop(chain: KinematicChain, stopped_at, q_home, offset, *, home_tolerance: float = 1e-6,
                      **retreat) -> MotionPlan | None:
    """The retreat (:func:`plan_retreat`) from where a stopped motion left the arm, ``stopped_at``
    (n,) [rad] (``MotionOutcome.positions``), to ``q_home`` (n,) [rad]; None when that is unknown
    (None) or the arm is home already (every joint within ``home_tolerance`` [rad]).

    ``offset`` is the tool's move (3,) [m] in the base frame, or a function of the clipped joint
    positions (n,) [rad] giving it (a retreat that depends on where the tool is); ``retreat``
    holds :func:`plan_retreat`'s keywords (``frame``, ``cart_speed_cap``, ``dt``, ``max_step``,
    ``max_rot_step``).
    """
    if stopped_at is None:
        return None
    q = np.clip(np.asarray(stopped_at, dtype=float), chain.lower, chain.upper)
    if np.max(np.abs(q - np.asarray(q_home, dtype=float))) < home_tolerance:
        return None
    shift = offset(q) if callable(offset) else offset
    return plan_retreat(chain, q, q_home, shift, **retreat)


def from_where_the_arm_is(chain: KinematicChain, here, segments, *, tolerance: float = 1e-3,
                          cart_speed_cap: float = 0.1, frame: str | None = None, dt: float = 0.02) -> tuple:
    """``segments`` (``(phase, JointTrajectory)``, planned from their first sample, e.g. the home
    pose) preceded by a joint move ``("return", …)`` from ``here`` (n,) [rad] to where they start,
    when the arm is more than ``tolerance`` [rad] away from it; unchanged when ``here`` is None
    (unknown) or close enough."""
    segments = tuple(segments)
    if here is None or not segments:
        return segments
    start = np.asarray(segments[0][1].positions[0], dtype=float)
    q = np.clip(np.asarray(here, dtype=float), chain.lower, chain.upper)
    if np.max(np.abs(q - start)) <= tolerance:
        return segments
    back = plan_joint_motion(chain, q, start, cart_speed_cap=cart_speed_cap, frame=frame, dt=dt)
    return (("return", back),) + segments
