"""What the monitor shows, built from session events alone (live, or replayed from a log).

Applying events is cheap and never draws: the monitor folds every queued event into one
:class:`MonitorState` and then draws that state once per frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..logged import Trajectory
from .curves import CurveBuffer
from ..events import (ANSWER, ARM_MEASURED, ATTEMPT, CONTINUE, DECISION, G_DES_CHANGE, MOTION_STOPPED,
                      PLAN_REVISION, QUERY, SESSION_END, SESSION_START, STEP_END, STOP)

__all__ = ["MonitorState"]


@dataclass
class MonitorState:
    """The monitor's view model: status line, curves, last decision, trajectory, result."""

    domain: str = ""
    policy: str = ""
    steps: int = 0
    t: int = 0
    attempt: int = 0
    skill: str = ""
    target: str = ""
    confidence: float | None = None
    g_des: float | None = None
    tau_w: float | None = None
    engagement: float | None = None
    workload: float | None = None
    retries_used: int = 0
    last_query: str | None = None
    last_query_id: int | None = None
    last_answer: dict[str, Any] | None = None
    last_query_event: dict[str, Any] | None = None
    answered: list[tuple[dict[str, Any], dict[str, Any]]] = field(default_factory=list)
    stopped_by: str | None = None
    stop_reason: str = ""  # the logged stop's reason (e.g. the watchdog's, before Start)
    robot: str | None = None
    robot_home: list[float] | None = None
    decision: dict[str, Any] | None = None
    outcome: str = ""
    outcome_at: tuple[int, int] = (0, 0)
    metrics: dict[str, float] | None = None
    finished: bool = False
    events: int = 0
    trajectory: Trajectory | None = None
    trajectory_serial: int = 0
    #: the arm as the driver measured it during the attempt of :attr:`trajectory` (its
    #: ``arm_measured`` samples, times from the first [s]), with the joints they name; None when
    #: the log has none (the simulated arm)
    measured: Trajectory | None = None
    measured_names: tuple[str, ...] = ()
    _measured_pending: tuple[Any, Trajectory, tuple[str, ...]] | None = None
    curves: CurveBuffer = field(default_factory=CurveBuffer)
    plan: list[str] = field(default_factory=list)
    revisions: list[dict[str, Any]] = field(default_factory=list)

    def upcoming(self, n: int = 3) -> list[str]:
        """The targets of the next ``n`` steps after the current one, as the run follows the plan."""
        return self.plan[self.t:self.t + n] if self.t >= 0 else []

    def apply(self, event: dict[str, Any]) -> None:
        """Fold one event into the state."""
        self.events += 1
        self.curves.apply(event)
        kind = event.get("event")
        if kind == SESSION_START.name:
            self.domain, self.policy = str(event.get("domain", "")), str(event.get("policy", ""))
            self.steps = int(event.get("T", 0))
            self.g_des, self.tau_w = event.get("g_des"), event.get("tau_w")
            self.t = self.attempt = self.retries_used = 0
            self.decision = self.last_answer = self.metrics = None
            self.last_query, self.last_query_id, self.outcome, self.finished = None, None, "", False
            self.stopped_by, self.stop_reason, self.last_query_event, self.answered = None, "", None, []
            self.robot, self.robot_home = event.get("robot"), event.get("robot_home")
            self.plan, self.revisions = [str(x) for x in event.get("targets") or []], []
            self.measured, self.measured_names, self._measured_pending = None, (), None
        elif kind == PLAN_REVISION.name:
            self.plan = [str(x) for x in event.get("targets") or self.plan]
            self.revisions.append(event)
        elif kind == G_DES_CHANGE.name:
            self.g_des = event["g_des"]
        elif kind == DECISION.name:
            if int(event["t"]) != self.t:
                self.target = ""
            self.t, self.attempt = int(event["t"]), int(event["attempt"])
            self.retries_used = self.attempt
            self.skill = str(event.get("skill", ""))
            self.confidence = event.get("confidence")
            self.g_des, self.tau_w = event.get("g_des"), event.get("tau_w")
            self.engagement, self.workload = event.get("engagement_before"), event.get("workload_before")
            self.decision = event
        elif kind == QUERY.name:
            self.last_query, self.last_query_id = event.get("query"), event.get("query_id")
            self.last_query_event = event
        elif kind == ANSWER.name:
            self.last_answer = event
            if self.last_query_event is not None:
                self.answered.append((self.last_query_event, event))
        elif kind == ATTEMPT.name:
            self.target = str(event.get("target", ""))
            self.outcome = "success" if event.get("success") else (event.get("reason") or "failed")
            self.outcome_at = (int(event["t"]), int(event["attempt"]))
            trajectory = Trajectory.from_info(event.get("info"))
            pending, self._measured_pending = self._measured_pending, None
            if trajectory is not None:
                self.trajectory = trajectory
                self.trajectory_serial += 1
                same = pending is not None and pending[0] == (event.get("t"), event.get("attempt"))
                self.measured, self.measured_names = (pending[1], pending[2]) if same else (None, ())
        elif kind == ARM_MEASURED.name:
            samples = event.get("samples")
            try:
                times = [float(at) for at, _ in samples]
                positions = [[float(x) for x in q] for _, q in samples]
            except (TypeError, ValueError):
                return
            measured = Trajectory.from_info({"trajectory": {"times": times, "positions": positions}})
            names = tuple(str(n) for n in event.get("joint_names") or ())
            if measured is not None and len(names) == measured.dof:
                self._measured_pending = ((event.get("t"), event.get("attempt")), measured, names)
        elif kind == STEP_END.name:
            self.engagement, self.workload = event.get("engagement"), event.get("workload")
        elif kind == MOTION_STOPPED.name:
            self.outcome = (f"motion stopped by the {event.get('source', '?')} after {float(event.get('played_s', 0)):.1f} s"
                            " (done again after Continue)")
            self.outcome_at = (int(event["t"]), int(event["attempt"]))
        elif kind == STOP.name:
            self.stopped_by = str(event.get("source", "?"))
            self.stop_reason = str(event.get("reason") or "")
        elif kind == CONTINUE.name:
            self.stopped_by, self.stop_reason = None, ""
        elif kind == SESSION_END.name:
            self.metrics = event.get("metrics")
            self.finished = True
