"""What a driver carries out and how it ended: one motion of an attempt in a driver-neutral form.

A domain plans its arm's motion and hands it to the run's driver as a :class:`Motion`: the
planned joint trajectory (segments played one after another, each from rest to rest) and the
skill with its parameters, so a driver that maps skills to actions of its own (a lab's skill
servers) can send those instead. The driver answers with a :class:`MotionOutcome`: ``done``,
``stopped`` (Stop was pressed, a fault or a lost link held the run: the motion was cancelled
where it was) or ``failed`` (the motion ran and the robot's own skill reports that it failed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..robots.motion import MotionPlan
from ..robots.trajectory import JointTrajectory

__all__ = ["MOTION_STATUSES", "MotionStatus", "Motion", "MotionOutcome"]

MotionStatus = Literal["done", "stopped", "failed"]
MOTION_STATUSES: tuple[str, ...] = ("done", "stopped", "failed")


@dataclass(frozen=True, eq=False)
class Motion:
    """One motion of an attempt, in a driver-neutral form.

    Attributes:
        skill: the skill it carries out (``"skewer"``), or a name of the domain's own for a
            motion that is no skill's (``"safe"``: back to a safe state after a Stop).
        joint_names: the arm's joints (n,), in the order of the trajectories' columns
            (``joint_1`` … ``joint_7`` for the Kinova Gen3).
        segments: ``(phase, trajectory)`` pairs played one after another (e.g.
            ``("approach", …), ("act", …)``); each :class:`~empc_core.robots.JointTrajectory`
            has times from 0 [s] and positions (M, n) [rad], and starts where the previous ended.
        parameters: the skill's parameters, JSON-serialisable (e.g. ``points_m``, ``angle_rad``):
            what a driver that maps the skill to an action of its own fills its goal with.
        target: what the motion acts on (the step's target, e.g. ``"turkey_3"``).
    """

    skill: str
    joint_names: tuple[str, ...]
    segments: tuple[tuple[str, JointTrajectory], ...] = ()
    parameters: dict[str, Any] = field(default_factory=dict)
    target: str = ""

    def __post_init__(self) -> None:
        names = tuple(self.joint_names)
        if not all(isinstance(n, str) and n for n in names) or len(set(names)) != len(names):
            raise ValueError(f"joint_names must be distinct non-empty strings, got {list(self.joint_names)!r}")
        segments = tuple((str(phase), traj) for phase, traj in self.segments)
        for phase, traj in segments:
            if not isinstance(traj, JointTrajectory):
                raise ValueError(f"segment {phase!r}: a JointTrajectory is needed, got {type(traj).__name__}")
            if traj.positions.shape[1] != len(names):
                raise ValueError(f"segment {phase!r} moves {traj.positions.shape[1]} joints; joint_names has "
                                 f"{len(names)}")
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "segments", segments)

    @classmethod
    def from_plan(cls, plan: MotionPlan, skill: str, joint_names, parameters: dict[str, Any] | None = None,
                  target: str = "") -> "Motion":
        """The motion of a domain's :class:`~empc_core.robots.MotionPlan` (its planned segments)."""
        return cls(skill, tuple(joint_names), plan.segments, dict(parameters or {}), target)

    @property
    def duration(self) -> float:
        """The segments' total duration [s]."""
        return float(sum(traj.duration for _, traj in self.segments))

    def start(self) -> np.ndarray | None:
        """Joint positions (n,) [rad] where the motion starts; None without segments."""
        return np.array(self.segments[0][1].positions[0]) if self.segments else None

    def at(self, elapsed: float) -> tuple[str, np.ndarray]:
        """The phase and joint positions (n,) [rad] ``elapsed`` seconds in (held at either end)."""
        if not self.segments:
            raise ValueError("a motion without segments has no positions")
        offset = 0.0
        for phase, traj in self.segments:
            if elapsed <= offset + traj.duration:
                return phase, traj.sample(max(0.0, elapsed - offset))[0]
            offset += traj.duration
        phase, traj = self.segments[-1]
        return phase, np.array(traj.positions[-1])


@dataclass(frozen=True)
class MotionOutcome:
    """How a motion ended.

    Attributes:
        status: ``"done"``, ``"stopped"`` (cancelled where it was: Stop, a fault, a lost link,
            a timeout; the run is held) or ``"failed"`` (it ran and the robot's own skill says
            it failed).
        reason: why it stopped or failed, in words (``""`` when done).
        played_s: how far into the motion it got [s].
        positions: the arm's joint positions when it ended [rad], in the motion's
            ``joint_names`` order, or None when unknown.
        phase: the segment it ended in (``""`` when unknown).
        ended_at: wall-clock time it ended, seconds since the epoch (0 when unknown).
        joint_names: the joints ``positions`` are of (the motion's; ``Driver.run`` fills them in).
    """

    status: MotionStatus
    reason: str = ""
    played_s: float = 0.0
    positions: tuple[float, ...] | None = None
    phase: str = ""
    ended_at: float = 0.0
    joint_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "joint_names", tuple(self.joint_names))
        if self.status not in MOTION_STATUSES:
            raise ValueError(f"status {self.status!r} is not one of {list(MOTION_STATUSES)}")
        if self.positions is not None:
            object.__setattr__(self, "positions", tuple(float(x) for x in self.positions))
        if not math.isfinite(self.played_s) or self.played_s < 0:
            raise ValueError(f"played_s must be a finite number >= 0 [s], got {self.played_s}")

    @property
    def done(self) -> bool:
        return self.status == "done"

    @property
    def stopped(self) -> bool:
        return self.status == "stopped"

    @property
    def failed(self) -> bool:
        return self.status == "failed"

    def as_event(self) -> dict[str, Any]:
        """The fields a ``motion_stopped`` event carries: ``played_s``, ``phase``, ``at`` (when
        it ended) and ``positions`` with their ``joint_names`` when known."""
        return {"played_s": round(self.played_s, 3), "phase": self.phase, "at": round(self.ended_at, 3),
                **({"positions": list(self.positions), "joint_names": list(self.joint_names)}
                   if self.positions is not None else {})}

    @classmethod
    def from_event(cls, event: dict[str, Any]) -> "MotionOutcome":
        """The outcome a ``motion_stopped`` event records (a resumed run reads it from the log)."""
        positions = event.get("positions")
        return cls("stopped", str(event.get("reason", "")), float(event.get("played_s", 0.0)),
                   tuple(positions) if isinstance(positions, list) else None, str(event.get("phase", "")),
                   float(event.get("at", 0.0)), tuple(event.get("joint_names") or ()))
