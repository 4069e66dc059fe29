"""The planned motion of one attempt, as a domain's execution reports it."""

from __future__ import annotations

from dataclasses import dataclass, field

from .trajectory import JointTrajectory, display_payload

__all__ = ["MotionPlan"]


@dataclass(frozen=True, eq=False)
class MotionPlan:
    """The planned motion of one attempt.

    Attributes:
        ok: every phase was planned.
        reason: why not, or ``""``.
        approach_ik_error_m: position error of the approach pose's IK solution [m].
        segments: ``(phase, trajectory)`` in execution order, e.g. ``"approach"`` (a joint move
            from home) then ``"act"``; only the phases that were planned.
    """

    ok: bool
    reason: str
    approach_ik_error_m: float
    segments: tuple[tuple[str, JointTrajectory], ...] = field(default_factory=tuple)

    @property
    def duration(self) -> float:
        """Total duration of the planned segments [s]."""
        return float(sum(traj.duration for _, traj in self.segments))

    def display(self, dt: float = 0.1) -> dict[str, list]:
        """The segments as a monitor's ``info["trajectory"]`` (see :func:`display_payload`)."""
        return display_payload((traj for _, traj in self.segments), dt)
