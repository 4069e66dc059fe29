"""The watchdog's logic, in plain Python (no ROS import): when the run's heartbeat falls
silent, stop every action that can move the arm, check that it stopped, and if it did not,
take the trajectory controller away.

It is written without I/O: the caller hands it what it hears (:meth:`Watchdog.on_heartbeat`,
:meth:`Watchdog.on_status`, the answers) with the time ``now`` (a monotonic clock [s]), calls
:meth:`Watchdog.tick` every ``check_period_s`` and sends the requests it returns. The rclpy
node (:mod:`empc_watchdog.node`) and empc's fake robot drive the same class, so a rehearsal
runs the code the lab deploys.

What it does:

* **The heartbeat is lost** when none was heard for ``heartbeat_timeout_s``. Then every action
  in :attr:`~empc_watchdog.params.WatchdogParams.actions` (the trajectory controller's and each
  skill server's) gets an ``action_msgs/srv/CancelGoal`` request with goal id and stamp zero
  ("cancel all goals").
* **Each answer is checked.** ``ERROR_NONE`` (also with an empty ``goals_canceling``: nothing
  was running), ``ERROR_UNKNOWN_GOAL_ID`` and ``ERROR_GOAL_TERMINATED`` are accepted; then every
  goal that was running must reach a terminal state on the action's status topic within
  ``stop_timeout_s``. ``ERROR_REJECTED`` (rclcpp answers it when the server refused every cancel),
  no answer within ``cancel_timeout_s``, a service that is not there, or a goal still running
  after ``stop_timeout_s`` is a failed attempt; the request is sent again, ``cancel_attempts``
  times in all.
* **A goal accepted while the heartbeat is silent** (the trajectory controller accepts goals
  from anyone; ``guard_before_first_heartbeat``: also before the first heartbeat) is seen on the
  status topic as ``ACCEPTED`` or ``EXECUTING`` and cancelled the same way.
* **The last resort**, when the cancels of any action failed (``deactivate_on_failure``):
  ``controller_manager_msgs/srv/SwitchController`` deactivating the trajectory controller,
  ``STRICT``; the controller aborts its goal and holds its last command
  (``JointTrajectoryController::on_deactivate``) and refuses new goals while inactive. Its answer
  (``ok``) is checked and the request sent again ``switch_attempts`` times; then the watchdog
  says to press the e-stop. It never reactivates the controller by itself.

A cancel started goes on until it is answered and checked, even when the heartbeat comes back
meanwhile: a motion cancelled by mistake only holds the run, a motion not cancelled moves the arm.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Hashable, Iterable, Mapping

from .params import WatchdogParams

__all__ = ["GoalStatus", "CancelCode", "STRICT", "CancelRequest", "SwitchRequest", "Note", "Watchdog"]


class GoalStatus:
    """``action_msgs/msg/GoalStatus`` values."""

    UNKNOWN, ACCEPTED, EXECUTING, CANCELING, SUCCEEDED, CANCELED, ABORTED = range(7)
    RUNNING = frozenset({ACCEPTED, EXECUTING, CANCELING})  # the arm may still move
    NAMES = {0: "UNKNOWN", 1: "ACCEPTED", 2: "EXECUTING", 3: "CANCELING", 4: "SUCCEEDED", 5: "CANCELED",
             6: "ABORTED"}


class CancelCode:
    """``action_msgs/srv/CancelGoal`` response ``return_code`` values."""

    ERROR_NONE, ERROR_REJECTED, ERROR_UNKNOWN_GOAL_ID, ERROR_GOAL_TERMINATED = range(4)
    NAMES = {0: "ERROR_NONE", 1: "ERROR_REJECTED", 2: "ERROR_UNKNOWN_GOAL_ID", 3: "ERROR_GOAL_TERMINATED"}


#: ``controller_manager_msgs/srv/SwitchController`` ``STRICT`` (the same on Humble and Jazzy).
STRICT = 2


@dataclass(frozen=True)
class CancelRequest:
    """Cancel every goal of ``action`` (``<action>/_action/cancel_goal``, goal id and stamp zero)."""

    id: int
    action: str

    @property
    def service(self) -> str:
        return f"{self.action}/_action/cancel_goal"


@dataclass(frozen=True)
class SwitchRequest:
    """Deactivate ``deactivate`` through ``<controller_manager>/switch_controller``."""

    id: int
    controller_manager: str
    deactivate: tuple[str, ...]
    strictness: int
    timeout_s: float

    @property
    def service(self) -> str:
        return f"{self.controller_manager}/switch_controller"


@dataclass(frozen=True)
class Note:
    """A line for the log: ``level`` is ``"info"``, ``"warning"`` or ``"error"``; ``at`` the time [s]."""

    level: str
    text: str
    at: float


def _short(goal_id: Hashable) -> str:
    if isinstance(goal_id, (bytes, bytearray)):
        return goal_id.hex()[:8]
    if isinstance(goal_id, tuple) and all(isinstance(b, int) for b in goal_id):
        return bytes(goal_id).hex()[:8]
    return str(goal_id)


@dataclass
class _Campaign:
    """Cancelling every goal of one action until it is checked or the attempts are spent."""

    why: str
    attempt: int = 0
    request: CancelRequest | None = None
    sent_at: float = 0.0
    answered_at: float | None = None
    watch: set = field(default_factory=set)


@dataclass
class _Guard:
    """One action the watchdog cancels."""

    action: str
    goals: dict[Hashable, int] = field(default_factory=dict)  # goal id → GoalStatus, from its status topic
    campaign: _Campaign | None = None
    failed: bool = False

    def running(self) -> set:
        return {g for g, s in self.goals.items() if s in GoalStatus.RUNNING}

    def started(self) -> set:
        """Goals running that nobody asked to cancel (ACCEPTED or EXECUTING)."""
        return {g for g, s in self.goals.items() if s in (GoalStatus.ACCEPTED, GoalStatus.EXECUTING)}


class Watchdog:
    """The logic (see the module); ``params`` a :class:`~empc_watchdog.params.WatchdogParams`.

    Attributes:
        state: ``"waiting"`` (no heartbeat heard yet), ``"alive"`` or ``"silent"``.
        last_heartbeat: when the last heartbeat was heard [s], or None.
        deactivated: whether the last resort deactivated the trajectory controller.
        gave_up: whether the last resort failed too (the e-stop is all that is left).
        notes: what happened, for the log (:meth:`drain_notes` takes them).
    """

    def __init__(self, params: WatchdogParams | None = None):
        self.params = params or WatchdogParams()
        self.state = "waiting"
        self.last_heartbeat: float | None = None
        self.silent_since: float | None = None
        self.deactivated = False
        self.gave_up = False
        self.notes: list[Note] = []
        self._guards = {a: _Guard(a) for a in self.params.actions}
        self._next_id = 0
        self._switch: SwitchRequest | None = None
        self._switch_attempt = 0
        self._switch_sent_at = 0.0
        self._last_resort_latched = False  # (once per silence)
        self._switch_pending = False

    # -- what it hears ---------------------------------------------------------------------

    def on_heartbeat(self, now: float) -> None:
        """A heartbeat heard at ``now`` [s] (its receipt time: the laptop's clock is not ours)."""
        if self.state == "silent":
            self._note("info", now, f"heartbeat back after {now - self.silent_since:.2f} s"
                       + (f"; {self.params.trajectory_controller} stays deactivated until it is reactivated by hand"
                          if self.deactivated else ""))
        elif self.state == "waiting":
            self._note("info", now, f"heartbeat heard on {self.params.heartbeat_topic}: watching")
        self.state, self.last_heartbeat, self.silent_since = "alive", now, None

    def on_status(self, action: str, statuses: Mapping[Hashable, int], now: float) -> None:
        """The goals ``action`` tracks now (its ``_action/status``: goal id → GoalStatus)."""
        guard = self._guards.get(action)
        if guard is not None:
            guard.goals = {g: int(s) for g, s in statuses.items()}

    def on_cancel_answer(self, request_id: int, return_code: int, goals_canceling: Iterable[Hashable],
                         now: float) -> None:
        """The answer to :class:`CancelRequest` ``request_id``."""
        guard = self._guard_of(request_id)
        if guard is None:
            return  # an answer that came after it was given up
        campaign = guard.campaign
        name = CancelCode.NAMES.get(return_code, str(return_code))
        if return_code == CancelCode.ERROR_REJECTED:
            self._failed(guard, now, "the action server rejected it (ERROR_REJECTED)")
        elif return_code in (CancelCode.ERROR_NONE, CancelCode.ERROR_UNKNOWN_GOAL_ID,
                             CancelCode.ERROR_GOAL_TERMINATED):
            campaign.answered_at = now
            campaign.watch = guard.running() | set(goals_canceling)
            self._note("info", now, f"cancel of every goal of {guard.action} answered {name}"
                       + (f" for {', '.join(sorted(map(_short, goals_canceling)))}" if goals_canceling else
                          " (no goal to cancel)"))
        else:
            self._failed(guard, now, f"it answered an unknown return code {name}")

    def on_switch_answer(self, request_id: int, ok: bool, message: str, now: float) -> None:
        """The answer to :class:`SwitchRequest` ``request_id`` (``message``: Jazzy's, ``""`` on Humble)."""
        if self._switch is None or self._switch.id != request_id:
            return
        if ok:
            self._switch, self._switch_pending = None, False
            self.deactivated = True
            c = self.params.trajectory_controller
            self._note("error", now, f"{c} is deactivated: the arm takes no trajectory now. Check the arm, then "
                                     f"reactivate it by hand: ros2 control switch_controllers --activate {c}")
        else:
            self._switch_failed(now, f"ok = false{': ' + message if message else ''}")

    def on_request_failed(self, request_id: int, why: str, now: float) -> None:
        """A request that could not be sent or failed without an answer (e.g. no such service)."""
        guard = self._guard_of(request_id)
        if guard is not None:
            self._failed(guard, now, why)
        elif self._switch is not None and self._switch.id == request_id:
            self._switch_failed(now, why)

    # -- what it does ----------------------------------------------------------------------

    def silent(self, now: float) -> bool:
        """Whether no heartbeat was heard within ``heartbeat_timeout_s`` of ``now`` (or none at all)."""
        return self.last_heartbeat is None or now - self.last_heartbeat > self.params.heartbeat_timeout_s

    def tick(self, now: float) -> list[CancelRequest | SwitchRequest]:
        """Check the heartbeat and the answers at ``now`` [s]; the requests to send now."""
        p, requests = self.params, []
        if self.state == "alive" and self.silent(now):
            self.state, self.silent_since = "silent", self.last_heartbeat
            self._last_resort_latched = False
            self._note("warning", now, f"no heartbeat on {p.heartbeat_topic} for {now - self.last_heartbeat:.2f} s: "
                                       f"cancelling every goal of {', '.join(self._guards)}")
            for guard in self._guards.values():
                self._start(guard, "the heartbeat is lost", now)
        guarding = self.state == "silent" or (self.state == "waiting" and p.guard_before_first_heartbeat)
        for guard in self._guards.values():
            if guarding and guard.campaign is None and not guard.failed:  # (failed: the last resort's)
                started = guard.started()
                if started:
                    when = "before any heartbeat" if self.state == "waiting" else "while the heartbeat is silent"
                    self._note("warning", now, f"goal {', '.join(sorted(map(_short, started)))} accepted on "
                                               f"{guard.action} {when}: cancelling")
                    self._start(guard, f"a goal accepted {when}", now)
            self._step(guard, now, requests)
        if any(g.failed for g in self._guards.values()) and not self._last_resort_latched:
            self._last_resort_latched = True
            if p.deactivate_on_failure and not self._switch_pending:
                self._note("error", now, f"the cancels failed: last resort, deactivating {p.trajectory_controller} "
                                         f"through {p.controller_manager}/switch_controller")
                self._switch, self._switch_attempt, self._switch_pending, self.gave_up = None, 0, True, False
            elif not p.deactivate_on_failure:
                self._note("error", now, "the cancels failed and deactivate_on_failure is false: press the e-stop")
        if self._switch_pending:
            self._step_switch(now, requests)
        return requests

    def drain_notes(self) -> list[Note]:
        """The notes since the last call."""
        notes, self.notes = self.notes, []
        return notes

    def busy(self) -> bool:
        """Whether a cancel or the last resort is still under way."""
        return any(g.campaign is not None for g in self._guards.values()) or self._switch_pending

    # -- inside ----------------------------------------------------------------------------

    def _note(self, level: str, now: float, text: str) -> None:
        self.notes.append(Note(level, text, now))

    def _guard_of(self, request_id: int) -> _Guard | None:
        for guard in self._guards.values():
            c = guard.campaign
            if c is not None and c.request is not None and c.request.id == request_id and c.answered_at is None:
                return guard
        return None

    def _new_id(self) -> int:
        self._next_id += 1
        return self._next_id

    def _start(self, guard: _Guard, why: str, now: float) -> None:
        if guard.campaign is None:
            guard.campaign, guard.failed = _Campaign(why), False

    def _step(self, guard: _Guard, now: float, requests: list[Any]) -> None:
        c, p = guard.campaign, self.params
        if c is None:
            return
        if c.request is None:
            c.attempt += 1
            c.request, c.sent_at, c.answered_at, c.watch = CancelRequest(self._new_id(), guard.action), now, None, set()
            requests.append(c.request)
        elif c.answered_at is None:
            if now - c.sent_at > p.cancel_timeout_s:
                self._failed(guard, now, f"no answer within {p.cancel_timeout_s:g} s")
                self._step(guard, now, requests)
        else:
            still = c.watch & guard.running()
            if not still:
                guard.campaign = None
                self._note("info", now, f"every goal of {guard.action} has ended")
            elif now - c.answered_at > p.stop_timeout_s:
                words = ", ".join(f"{_short(g)} {GoalStatus.NAMES.get(guard.goals[g], guard.goals[g])}"
                                  for g in sorted(still, key=_short))
                self._failed(guard, now, f"goal {words} {p.stop_timeout_s:g} s after the cancel was accepted")
                self._step(guard, now, requests)

    def _failed(self, guard: _Guard, now: float, why: str) -> None:
        c, n = guard.campaign, self.params.cancel_attempts
        if c.attempt >= n:
            guard.campaign, guard.failed = None, True
            self._note("error", now, f"cancel of every goal of {guard.action} failed ({why}); attempt {c.attempt} of "
                                     f"{n}: giving up on it")
        else:
            self._note("warning", now, f"cancel of every goal of {guard.action} failed ({why}); attempt {c.attempt} "
                                       f"of {n}: sending it again")
            c.request = None

    def _step_switch(self, now: float, requests: list[Any]) -> None:
        p = self.params
        if self._switch is None:
            self._switch_attempt += 1
            self._switch = SwitchRequest(self._new_id(), p.controller_manager, (p.trajectory_controller,), STRICT,
                                         p.switch_timeout_s)
            self._switch_sent_at = now
            requests.append(self._switch)
        elif now - self._switch_sent_at > p.switch_timeout_s + p.cancel_timeout_s:
            self._switch_failed(now, f"no answer within {p.switch_timeout_s + p.cancel_timeout_s:g} s")
            if self._switch_pending:
                self._step_switch(now, requests)

    def _switch_failed(self, now: float, why: str) -> None:
        p = self.params
        if self._switch_attempt >= p.switch_attempts:
            self._switch, self._switch_pending, self.gave_up = None, False, True
            self._note("error", now, f"could not deactivate {p.trajectory_controller} ({why}; attempt "
                                     f"{self._switch_attempt} of {p.switch_attempts}): the arm may still move, "
                                     "press the e-stop")
        else:
            self._note("warning", now, f"deactivating {p.trajectory_controller} failed ({why}); attempt "
                                       f"{self._switch_attempt} of {p.switch_attempts}: sending it again")
            self._switch = None
