"""The fake robot's watchdog: the logic of the package a lab deploys on its robot
(``ros2/empc_watchdog``, :class:`empc_watchdog.Watchdog`), driven by the fake robot the way the
rclpy node drives it there.

Every ``check_period_s`` on the fake robot's loop it hands the logic the heartbeats the fake
robot heard (their receipt times), each action's goals as ``action_msgs/msg/GoalStatus``
values, and answers its requests as the real servers would: a cancel of every goal of the
trajectory controller (or of a skill action) ends the goal in progress ``canceled`` and answers
``ERROR_NONE`` with the goals cancelled (``rcl_action_process_cancel_request``); an action the
fake robot does not offer has no cancel service (``without: [cancel]`` drops only the clients'
cancels, those that come through rosbridge: the watchdog calls the action's own cancel service,
so it still cancels, as it would on a robot whose rosbridge drops cancels); deactivating the
trajectory controller aborts its goal and makes it refuse new ones ("Can't accept new action
goals. Controller is not running.", ``JointTrajectoryController``) until :meth:`FakeWatchdog.reactivate`; deactivating it
again answers ``ok = false`` (``STRICT``). :meth:`FakeWatchdog.rehearse_cancels` makes the next
cancels go wrong (rejected, or unanswered), to rehearse the retries and the last resort.
"""

from __future__ import annotations

import asyncio
import time
from collections import deque
from typing import Any

from empc_watchdog import CancelCode, CancelRequest, GoalStatus, SwitchRequest, Watchdog, WatchdogParams
from empc_watchdog.node import NODE_NAME

from ..errors import EmpcError

__all__ = ["FakeWatchdog", "DEFAULT_TIMEOUT_S"]

#: The watchdog's heartbeat timeout as shipped (``heartbeat_timeout_s``) [s].
DEFAULT_TIMEOUT_S = WatchdogParams().heartbeat_timeout_s

_STATUS = {"executing": GoalStatus.EXECUTING, "succeeded": GoalStatus.SUCCEEDED, "canceled": GoalStatus.CANCELED,
           "aborted": GoalStatus.ABORTED}


class FakeWatchdog:
    """The watchdog of ``fake`` (a :class:`~empc_core.rehearse.fake_robot.FakeRobot`).

    Its parameters are the package's defaults but for what the fake robot's options say:
    ``watchdog_s`` (the heartbeat timeout; 0: no watchdog), the heartbeat topic, the trajectory
    action and every skill action (the lab lists its skill servers in ``skill_actions``).

    Attributes:
        logic: the :class:`empc_watchdog.Watchdog` (None while there is no watchdog).
        requests: ``(monotonic time [s], request)`` of every request the logic made.
        controller_active: whether the trajectory controller is active.
        failed: why the watchdog stopped working (``""`` while it works); the fake robot then
            refuses every goal.
    """

    def __init__(self, fake: Any, **params: Any):
        self.fake = fake
        self.overrides = params
        self.logic: Watchdog | None = None
        self.requests: list[tuple[float, CancelRequest | SwitchRequest]] = []
        self.controller_active = True
        self.failed = ""
        self._rehearsed: deque[str] = deque()
        self._heard: float | None = None
        try:
            self.params()
        except ValueError as exc:
            raise EmpcError(f"fake robot: its watchdog cannot run with these options: {exc}") from None

    def params(self) -> WatchdogParams | None:
        """The parameters the fake robot's options give now (None: no watchdog)."""
        o = self.fake.options
        if o.watchdog_s <= 0 or self._without("watchdog"):
            return None
        timeout = float(o.watchdog_s)
        fields = {"heartbeat_topic": o.heartbeat_topic, "heartbeat_timeout_s": timeout,
                  "check_period_s": min(WatchdogParams().check_period_s, timeout / 2),
                  "trajectory_action": o.trajectory_action, "skill_actions": tuple(o.skills), **self.overrides}
        return WatchdogParams(**fields)

    # -- the loop (the fake robot's) -------------------------------------------------------

    def announce(self) -> None:
        """Join the robot's graph: rosapi then lists the watchdog as a subscriber of the heartbeat.
        The fake robot calls it before it says it is serving (the node is up with the robot),
        so a client never asks the graph before the watchdog is in it."""
        params = self.params()
        if params is not None:
            self.fake.add_internal_subscriber(params.heartbeat_topic, "/" + NODE_NAME, "std_msgs/msg/Header")

    async def run(self) -> None:
        """Check every ``check_period_s`` until cancelled."""
        try:
            self.announce()
            while True:
                self.step(time.monotonic())
                await asyncio.sleep(self.logic.params.check_period_s if self.logic is not None else 0.02)
        except Exception as exc:  # a watchdog that stopped working must not look like one that works
            self.failed = f"{type(exc).__name__}: {exc}"
            self.fake._note(f"watchdog: stopped working ({self.failed}); every goal is refused")

    def step(self, now: float) -> None:
        """One check at ``now`` (monotonic [s]): what the node's timer does."""
        params = self.params()
        if params is None:
            self.logic = None
            return
        if self.logic is None or (self.logic.params != params and not self.logic.busy()):
            previous, self.logic = self.logic, Watchdog(params)
            if previous is not None and previous.last_heartbeat is not None:
                self.logic.on_heartbeat(previous.last_heartbeat)
        logic = self.logic
        beats = self.fake.heartbeats
        if beats and beats[-1] != self._heard:
            self._heard = beats[-1]
            logic.on_heartbeat(beats[-1])
        for action in logic.params.actions:
            # an action server's status array lists a goal once its goal handle exists (kortex: after
            # accept_delay_s), as the real watchdog hears it on <action>/_action/status
            logic.on_status(action, {g.id: _STATUS[g.status] for g in self.fake.goals
                                     if g.action == action and g.status in _STATUS and g.accepted_at is not None}, now)
        for request in logic.tick(now):
            self.requests.append((now, request))
            self._serve(request, now)
        for note in logic.drain_notes():
            self.fake._note(f"watchdog: {note.text}")

    # -- the servers' side -------------------------------------------------------------------

    def _serve(self, request: CancelRequest | SwitchRequest, now: float) -> None:
        fake, logic = self.fake, self.logic
        if isinstance(request, SwitchRequest):
            if not self.controller_active:
                logic.on_switch_answer(request.id, False, f"Could not deactivate controller '{request.deactivate[0]}' "
                                                          "since it is not active", now)
                return
            self.controller_active = False
            goal = fake._goal
            if goal is not None and goal.record.action == fake.options.trajectory_action:
                fake._end_goal("aborted", "Current goal cancelled during deactivate transition.")
            logic.on_switch_answer(request.id, True, "", now)
            return
        offered = (request.action == fake.options.trajectory_action and not self._without("trajectory_action")) \
            or request.action in fake.options.skills
        if not offered:
            logic.on_request_failed(request.id, f"no service {request.service}", now)
            return
        if self._rehearsed:
            answer = self._rehearsed.popleft()
            if answer == "rejected":
                logic.on_cancel_answer(request.id, CancelCode.ERROR_REJECTED, [], now)
            return  # "unanswered": the logic's cancel_timeout_s runs out
        goal, cancelled = fake._goal, []
        if goal is not None and goal.record.action == request.action:
            cancelled.append(goal.record.id)
            silent = now - logic.last_heartbeat if logic.last_heartbeat is not None else None
            fake._end_goal("canceled", "canceled by the watchdog: "
                           + (f"no heartbeat for {silent:.2f} s" if silent is not None else "no heartbeat yet"))
        logic.on_cancel_answer(request.id, CancelCode.ERROR_NONE, cancelled, now)

    def _without(self, part: str) -> bool:
        """Whether the fake robot was started without ``part`` (its ``without`` option)."""
        return part in self.fake.options.without

    # -- rehearsing ----------------------------------------------------------------------------

    def rehearse_cancels(self, *answers: str) -> None:
        """The next cancel requests go wrong, one per answer: ``"rejected"`` (``ERROR_REJECTED``)
        or ``"unanswered"`` (no answer)."""
        for answer in answers:
            if answer not in ("rejected", "unanswered"):
                raise ValueError(f"a rehearsed cancel is 'rejected' or 'unanswered', not {answer!r}")
        self._rehearsed.extend(answers)

    def reactivate(self) -> None:
        """The trajectory controller activated again, by hand (``ros2 control switch_controllers --activate``)."""
        self.controller_active = True

    def refusal(self, action: str) -> str:
        """Why a goal on ``action`` is refused now (``""``: it is not)."""
        if self.failed:
            return f"the watchdog stopped working ({self.failed})"
        if action == self.fake.options.trajectory_action and not self.controller_active:
            return "Can't accept new action goals. Controller is not running."
        return ""

