"""The ``ros2`` driver: a ROS 2 robot through rosbridge (roslibpy ≥ 2.1, the optional extra ``ros``).

* Each segment of a motion is a ``control_msgs/action/FollowJointTrajectory`` goal on
  ``trajectory_action`` (default the Gen3's ``/joint_trajectory_controller/follow_joint_trajectory``,
  joints ``joint_1`` … ``joint_7``), sent only when the arm is within ``start_tolerance_rad`` of
  where the segment starts (read from ``joint_states_topic``); a skill listed in ``skills`` is
  instead one goal of that skill's own action, filled from its template
  (:func:`~empc_core.drivers.goals.fill_template`).
* Stop cancels the goal in progress at once, from the thread that pressed; the motion ends
  ``stopped`` when the robot confirms (or after ``cancel_timeout_s``).
* The run is held (``control.stop("robot", reason)``) when the robot reports a fault on
  ``fault_topic`` (``std_msgs/msg/Bool``, default ros2_kortex's
  ``/fault_controller/internal_fault``) or its e-stop on ``estop_topic``, aborts or refuses a
  goal, a goal outlives ``duration × goal_timeout_factor + goal_timeout_margin_s``, or the link
  to rosbridge is lost (closed, or WebSocket pings unanswered for ``ping_timeout_s``). The
  driver reconnects with backoff (``reconnect_max_delay_s`` at most) and never goes on by
  itself: the run waits for Continue.
* A ``std_msgs/msg/Header`` heartbeat goes to ``heartbeat_topic`` at ``heartbeat_hz`` (≥ 10 Hz)
  while the run may move, and stops the moment it is held, ends or the process dies, so a
  watchdog on the robot (docs/robots.md) can stop the arm: rosbridge does not cancel a goal
  when its client disconnects.
* ``joint_states_topic`` is streamed to the driver's state listeners (the monitor draws the arm).

roslibpy runs its asyncio transport on a thread of its own; its callbacks arrive there.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from typing import Any
from urllib.parse import urlparse

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from .base import Driver, DriverError, DriverRun
from .goals import TemplateError, fill_template, follow_joint_trajectory_goal, heartbeat_msg
from .motion import Motion, MotionOutcome

__all__ = ["SkillAction", "Ros2DriverOptions", "Ros2Driver", "GEN3_JOINTS"]

log = logging.getLogger(__name__)

GEN3_JOINTS = tuple(f"joint_{i}" for i in range(1, 8))
_SUCCEEDED, _CANCELED, _ABORTED = 4, 5, 6
_STATUS_WORDS = {0: "unknown", 1: "accepted", 2: "executing", 3: "canceling", 4: "succeeded", 5: "canceled",
                 6: "aborted"}


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SkillAction(_Strict):
    """A skill carried out by an action server of the lab's own (e.g. ADA's ``AcquireFood``)."""

    action: str = Field(description="the action's name, e.g. /AcquireFood")
    type: str = Field(description="its type, e.g. ada_feeding_msgs/action/AcquireFood")
    goal: dict[str, Any] = Field(default_factory=dict, description='the goal; "${name}" strings are the motion\'s '
                                                                   "parameters (docs/robots.md)")
    success_field: str | None = Field(None, description="a boolean field of the result saying whether the skill "
                                                        "succeeded (none: success when the goal succeeds)")
    timeout_s: float = Field(120.0, gt=0, description="the goal's time limit [s]")


class Ros2DriverOptions(_Strict):
    """Options of the ``ros2`` driver (docs/robots.md, "Running on a real arm")."""

    url: str = Field("ws://127.0.0.1:9090", description="rosbridge's WebSocket address")
    joint_names: list[str] | None = Field(None, description="the robot's joint names in the order of the domain's "
                                                            "(default: the domain's own, joint_1 … joint_7 on the Gen3)")
    trajectory_action: str = "/joint_trajectory_controller/follow_joint_trajectory"
    trajectory_action_type: str = "control_msgs/action/FollowJointTrajectory"
    joint_states_topic: str | None = Field("/joint_states", description="sensor_msgs/msg/JointState (none: no check "
                                                                        "of where the arm is, no live arm)")
    fault_topic: str | None = Field("/fault_controller/internal_fault", description="std_msgs/msg/Bool; true holds "
                                                                                    "the run")
    estop_topic: str | None = Field(None, description="std_msgs/msg/Bool; true (pressed) holds the run")
    heartbeat_topic: str = Field("/empc/heartbeat", description="std_msgs/msg/Header, published while the run may move")
    heartbeat_hz: float = Field(20.0, ge=10, le=200, description="heartbeats per second [Hz]")
    connect_timeout_s: float = Field(10.0, gt=0, description="how long the first connection may take [s]")
    goal_timeout_factor: float = Field(1.5, ge=1, description="a goal's time limit: its duration times this ...")
    goal_timeout_margin_s: float = Field(5.0, ge=0, description="... plus this [s]")
    cancel_timeout_s: float = Field(2.0, gt=0, description="how long to wait for the robot to confirm a cancel [s]")
    start_tolerance_rad: float = Field(0.05, gt=0, description="largest joint offset [rad] between the arm and the "
                                                               "start of a segment it is sent")
    state_timeout_s: float = Field(1.0, gt=0, description="a joint state older than this [s] is not trusted")
    ping_interval_s: float = Field(1.0, gt=0, description="WebSocket ping interval [s]")
    ping_timeout_s: float = Field(2.0, gt=0, description="a link whose pings go unanswered this long is lost [s]")
    reconnect_max_delay_s: float = Field(5.0, gt=0, description="longest wait between reconnection attempts [s]")
    skills: dict[str, SkillAction] = Field(default_factory=dict, description="skills sent to actions of their own")

    @field_validator("url")
    @classmethod
    def _websocket(cls, url: str) -> str:
        parsed = urlparse(url)
        if parsed.scheme not in ("ws", "wss") or not parsed.hostname:
            raise ValueError("url must be a WebSocket address, ws://HOST:PORT or wss://HOST:PORT")
        try:
            parsed.port
        except ValueError:
            raise ValueError("url has an invalid port") from None
        return url


class _Goal:
    """A goal sent: set ``event`` when its result comes, on Stop, or when the link is lost."""

    def __init__(self, goal_id: str, action: str):
        self.id, self.action = goal_id, action
        self.event = threading.Event()
        self.done = threading.Event()
        self.result: tuple[str, Any] | None = None
        self.stop_requested = False
        self.unsent = False  # Stop came before it went out: there is nothing to cancel
        self.lost = False
        self.sent_at = time.monotonic()


class Ros2Driver(Driver):
    """The ``ros2`` driver (see the module).

    Attributes:
        heartbeats: heartbeats published so far.
        connected: whether the link to rosbridge is up.
    """

    name = "ros2"

    def __init__(self, options: Ros2DriverOptions | None = None):
        super().__init__()
        self.options = options or Ros2DriverOptions()
        self.heartbeats = 0
        self.connected = False
        self._ros: Any = None
        self._roslibpy: Any = None
        self._lock = threading.Lock()
        self._goal: _Goal | None = None
        self._state: tuple[float, dict[str, float]] | None = None
        self._goal_ended = 0.0  # (monotonic [s]) a joint state older than this is from before it
        self._fault = False
        self._estop = False
        self._closed = threading.Event()
        self._closing = False
        self._beat: threading.Thread | None = None
        self._topics: list[Any] = []
        self._heartbeat_topic: Any = None
        self._url = urlparse(self.options.url)

    # -- connection ------------------------------------------------------------------------

    def begin_run(self, run: DriverRun) -> None:
        super().begin_run(run)
        if self._ros is None:
            self._connect()
        if self._beat is None:
            self._beat = threading.Thread(target=self._heartbeat_loop, name="empc-ros2-heartbeat", daemon=True)
            self._beat.start()

    def _connect(self) -> None:
        try:
            import roslibpy
        except ImportError:
            raise DriverError("the ros2 driver needs roslibpy: pip install 'empc[ros]'") from None
        self._roslibpy = roslibpy
        o, url = self.options, self._url
        ready = threading.Event()

        class _Ros(roslibpy.Ros):
            def connect(self) -> None:  # the link's liveness and backoff, set before the first connection
                factory = self.factory
                factory.setProtocolOptions(autoPingInterval=o.ping_interval_s, autoPingTimeout=o.ping_timeout_s)
                factory.initialDelay, factory.factor, factory.maxDelay = 0.5, 2.0, o.reconnect_max_delay_s
                factory.on("ready", lambda _proto: ready.set())
                super().connect()

        port = url.port or (443 if url.scheme == "wss" else 80)
        ros = _Ros(url.hostname, port, is_secure=url.scheme == "wss", transport="asyncio")
        if not ready.wait(o.connect_timeout_s):
            ros.factory._stop = True  # roslibpy keeps retrying otherwise (no public way to stop it)
            raise DriverError(f"cannot reach rosbridge at {o.url} within {o.connect_timeout_s:g} s: is rosbridge_server "
                              "running there (ros2 launch rosbridge_server rosbridge_websocket_launch.xml), or "
                              "`empc fake-robot` to rehearse?")
        self._ros = ros
        self.connected = True
        ros.factory.on("ready", self._on_ready)
        ros.on("close", self._on_close)
        topics = [(o.joint_states_topic, "sensor_msgs/msg/JointState", self._on_joint_state),
                  (o.fault_topic, "std_msgs/msg/Bool", self._on_fault),
                  (o.estop_topic, "std_msgs/msg/Bool", self._on_estop)]
        for name, kind, callback in topics:
            if name:
                topic = roslibpy.Topic(ros, name, kind)
                topic.subscribe(callback)
                self._topics.append(topic)
        self._heartbeat_topic = roslibpy.Topic(ros, o.heartbeat_topic, "std_msgs/msg/Header")
        self._heartbeat_topic.advertise()
        log.info("driver ros2: connected to rosbridge at %s", o.url)

    def _on_ready(self, _proto: Any) -> None:
        if not self.connected:
            self.connected = True
            log.warning("driver ros2: reconnected to rosbridge at %s; the run stays held until Continue",
                        self.options.url)

    def _on_close(self, _proto: Any) -> None:
        was, self.connected = self.connected, False
        if self._closing or not was:  # (a reconnection attempt that failed: said already)
            return
        self.hold(f"lost the connection to the robot (rosbridge at {self.options.url}); the arm's watchdog stops it "
                  "when the heartbeat stops. Reconnecting; press Continue once the robot is back")
        with self._lock:  # (held first: the motion ends with the reason)
            goal = self._goal
        if goal is not None:
            goal.lost = True
            goal.event.set()

    def close(self) -> None:
        self._closing = True
        self._closed.set()
        ros, self._ros = self._ros, None
        if ros is not None:
            ros.factory._stop = True  # no more reconnection attempts (roslibpy has no public switch)
            try:
                ros.close(timeout=2)
            except Exception:  # already gone
                pass
        self.connected = False

    # -- topics (roslibpy's thread) ------------------------------------------------------

    def _on_joint_state(self, msg: dict[str, Any]) -> None:
        names, positions = msg.get("name") or [], msg.get("position") or []
        if len(names) != len(positions):
            return
        state = {str(n): float(p) for n, p in zip(names, positions)}
        self._state = (time.monotonic(), state)
        self.publish_state(tuple(state), np.array(list(state.values())))

    def _on_fault(self, msg: dict[str, Any]) -> None:
        fault = bool(msg.get("data"))
        if fault and not self._fault:
            self._fault = True
            self.hold(f"the robot reports an internal fault ({self.options.fault_topic}); clear it on the robot, then "
                      "press Continue")
        elif not fault and self._fault:
            self._fault = False
            log.warning("driver ros2: the robot's fault is cleared; the run stays held until Continue")

    def _on_estop(self, msg: dict[str, Any]) -> None:
        pressed = bool(msg.get("data"))
        if pressed and not self._estop:
            self._estop = True
            self.hold(f"the robot's e-stop is pressed ({self.options.estop_topic}); release it, then press Continue")
        elif not pressed:
            self._estop = False

    # -- heartbeat -------------------------------------------------------------------------

    def may_move(self) -> bool:
        """Whether the run may move now: in progress, not held, connected, no fault."""
        control = self.control
        return (control is not None and not control.stopped and not control.closed and self.connected
                and not self._fault and not self._estop and not self._closed.is_set())

    def _heartbeat_loop(self) -> None:
        period = 1.0 / self.options.heartbeat_hz
        due = time.monotonic()
        while not self._closed.is_set():
            self._beat_now()
            due += period
            self._closed.wait(max(0.0, due - time.monotonic()))
            due = max(due, time.monotonic() - period)

    def _beat_now(self) -> None:
        """Publish one heartbeat, if the run may move (any thread)."""
        ros = self._ros
        if ros is None or not self.may_move():
            return
        message = self._roslibpy.Message({"op": "publish", "topic": self.options.heartbeat_topic,
                                          "msg": heartbeat_msg(), "latch": False})

        def send(proto: Any) -> Any:
            if self.may_move():  # checked again as it goes out: never a heartbeat queued across a drop
                proto.send_ros_message(message)
                with self._lock:
                    self.heartbeats += 1
            return proto

        ros.factory.on_ready(send)

    # -- motions ---------------------------------------------------------------------------

    def on_stop(self, source: str) -> None:
        with self._lock:
            goal = self._goal
        if goal is None or goal.done.is_set():
            return
        first = not goal.stop_requested
        goal.stop_requested = True
        goal.event.set()
        if first:
            self._cancel(goal)

    def _cancel(self, goal: _Goal) -> None:
        ros = self._ros
        if ros is None:
            return
        message = self._roslibpy.Message({"op": "cancel_action_goal", "id": goal.id, "action": goal.action})

        def send(proto: Any) -> Any:
            proto.send_ros_message(message)
            return proto

        ros.factory.on_ready(send)  # queued across a drop on purpose: the goal may still be running

    def _send_goal(self, action: str, action_type: str, args: dict[str, Any]) -> _Goal:
        ros = self._ros
        goal = _Goal(f"send_action_goal:{action}:{ros.id_counter}", action)
        message = self._roslibpy.Message({"op": "send_action_goal", "id": goal.id, "action": action,
                                          "action_type": action_type, "args": args, "feedback": True})

        def finish(kind: str, payload: Any) -> None:
            self._goal_ended = time.monotonic()
            goal.result = (kind, payload)
            goal.done.set()
            goal.event.set()

        def send(proto: Any) -> Any:
            control = self.control
            with self._lock:
                wanted = self._goal is goal and not goal.stop_requested and not goal.lost
            if wanted and control is not None and control.stopped:  # Stop came as it was going out
                goal.stop_requested = goal.unsent = True
                goal.done.set()
                goal.event.set()
                wanted = False
            if wanted:  # a goal queued across a drop is never sent after it
                proto.send_ros_action_goal(message, lambda r: finish("result", r), lambda _f: None,
                                           lambda e: finish("error", e))
            return proto

        with self._lock:
            self._goal = goal
        ros.factory.on_ready(send)
        return goal

    def _stopped(self, reason: str, played: float, phase: str, motion: Motion) -> MotionOutcome:
        ended = time.time()
        return MotionOutcome("stopped", reason, played, self._positions(motion), phase, ended)

    def _robot_names(self, motion: Motion) -> tuple[str, ...]:
        names = self.options.joint_names
        return tuple(names) if names is not None else motion.joint_names

    def _positions(self, motion: Motion) -> tuple[float, ...] | None:
        """Where the arm stands after the last goal: from a joint state heard after it ended (the
        next motion starts there, not where the arm was a state earlier), else the last one."""
        names = self._robot_names(motion)
        state = self._fresh_state() or (self._state[1] if self._state is not None else None)
        return None if state is None else (tuple(state[n] for n in names) if all(n in state for n in names) else None)

    def live_positions(self, joint_names) -> tuple[float, ...] | None:
        """The arm's joint state now (heard within ``state_timeout_s``; ``joint_names`` are the
        domain's, mapped by the ``joint_names`` option), or None."""
        names = tuple(self.options.joint_names) if self.options.joint_names is not None else tuple(joint_names)
        if len(names) != len(tuple(joint_names)) or not self.options.joint_states_topic:
            return None
        state = self._fresh_state()
        return None if state is None else (tuple(state[n] for n in names) if all(n in state for n in names) else None)

    def _fresh_state(self) -> dict[str, float] | None:
        """A joint state heard after the last goal ended and within ``state_timeout_s``, waiting
        up to that long for one; None without."""
        if not self.options.joint_states_topic:
            return None
        limit = self.options.state_timeout_s
        deadline = time.monotonic() + limit
        while True:
            state, now = self._state, time.monotonic()
            if state is not None and state[0] > self._goal_ended and now - state[0] <= limit:
                return state[1]
            if now >= deadline or self._closed.is_set():
                return None
            time.sleep(0.005)

    def _unfit(self, motion: Motion) -> str:
        """Why the arm must not move now (``""`` when it may)."""
        if not self.connected:
            return f"not connected to the robot (rosbridge at {self.options.url}); press Continue once it is back"
        if self._fault:
            return f"the robot still reports a fault ({self.options.fault_topic}); clear it, then press Continue"
        if self._estop:
            return f"the robot's e-stop is still pressed ({self.options.estop_topic})"
        return ""

    def execute(self, motion: Motion) -> MotionOutcome:
        problem = self._unfit(motion)
        if problem:
            self.hold(problem)
            return self._stopped(problem, 0.0, "", motion)
        spec = self.options.skills.get(motion.skill)
        if spec is not None:
            return self._execute_skill(motion, spec)
        names = self._robot_names(motion)
        if len(names) != len(motion.joint_names):
            reason = (f"the {motion.skill} motion moves {len(motion.joint_names)} joints; driver option joint_names "
                      f"names {len(names)}")
            self.hold(reason)
            return self._stopped(reason, 0.0, "", motion)
        o, played, phase = self.options, 0.0, ""
        for phase, trajectory in motion.segments:
            if trajectory.times.size < 2:
                continue  # a segment that does not move
            control = self.control
            if control is not None and (control.stopped or control.closed):  # stopped between two goals
                return self._stopped(self.stop_reason(), played, phase, motion)
            problem = self._check_start(trajectory.positions[0], names, phase, motion)
            if problem:
                self.hold(problem)
                return self._stopped(problem, played, phase, motion)
            self._beat_now()  # a heartbeat just before the goal: the robot's watchdog has heard one
            goal = self._send_goal(o.trajectory_action, o.trajectory_action_type,
                                   follow_joint_trajectory_goal(trajectory, names))
            limit = trajectory.duration * o.goal_timeout_factor + o.goal_timeout_margin_s
            ended = self._await(goal, limit, f"{motion.skill} {phase}", played, trajectory.duration, phase, motion)
            if ended is not None:
                return ended
            played += trajectory.duration
        return MotionOutcome("done", "", played, self._positions(motion), phase, time.time())

    def _check_start(self, start: np.ndarray, names: tuple[str, ...], phase: str, motion: Motion) -> str:
        if not self.options.joint_states_topic:
            return ""
        state = self._fresh_state()
        if state is None:
            return (f"no joint state on {self.options.joint_states_topic} for {self.options.state_timeout_s:g} s: "
                    "cannot tell where the arm is, so the motion was not sent")
        missing = [n for n in names if n not in state]
        if missing:
            return f"the joint states on {self.options.joint_states_topic} lack {', '.join(missing)}"
        offsets = np.abs(np.array([state[n] for n in names]) - start)
        worst = int(np.argmax(offsets))
        if offsets[worst] > self.options.start_tolerance_rad:
            return (f"the arm is {offsets[worst]:.3f} rad from where the {motion.skill} {phase} motion starts "
                    f"({names[worst]}; at most {self.options.start_tolerance_rad:g} rad), so it was not sent: bring "
                    "the arm to its home pose, then press Continue")
        return ""

    def _await(self, goal: _Goal, limit: float, what: str, played: float, duration: float, phase: str,
               motion: Motion) -> MotionOutcome | None:
        """Wait for ``goal``; None when it succeeded, else the outcome that ends the motion."""
        o = self.options
        finished = goal.event.wait(limit)
        elapsed = min(duration, time.monotonic() - goal.sent_at)
        try:
            if goal.result is None:
                if goal.lost:
                    return self._stopped(self.stop_reason(), played + elapsed, phase, motion)
                if not goal.stop_requested:  # past its time limit: cancelled, and the run held
                    reason = f"the {what} motion did not finish within {limit:.1f} s; it was cancelled"
                    self.hold(reason)  # (on_stop sends the cancel)
                    if not goal.stop_requested:
                        goal.stop_requested = True
                        self._cancel(goal)
                if not goal.done.wait(o.cancel_timeout_s):
                    log.warning("driver ros2: the robot did not confirm the cancel of the %s motion within %g s; "
                                "check the arm", what, o.cancel_timeout_s)
                    return self._stopped(self.stop_reason(), played + elapsed, phase, motion)
                return self._stopped(self.stop_reason(), played + elapsed, phase, motion)
            kind, payload = goal.result
            if kind == "error":
                values = payload.get("values") if isinstance(payload, dict) else payload
                reason = f"the robot refused the {what} motion: {values}"
                self.hold(reason)
                return self._stopped(reason, played, phase, motion)
            status = getattr(payload.get("status"), "value", payload.get("status"))
            values = payload.get("values") if isinstance(payload.get("values"), dict) else {}
            if status == _SUCCEEDED and int(values.get("error_code", 0) or 0) == 0:
                return None
            if goal.stop_requested:
                return self._stopped(self.stop_reason(), played + elapsed, phase, motion)
            words = _STATUS_WORDS.get(status, str(status))
            detail = values.get("error_string") or (f"error_code {values['error_code']}" if "error_code" in values
                                                    else "no reason given")
            reason = f"the robot {words} the {what} motion ({detail})"
            self.hold(reason)
            return self._stopped(reason, played + elapsed, phase, motion)
        finally:
            with self._lock:
                if self._goal is goal:
                    self._goal = None

    def _execute_skill(self, motion: Motion, spec: SkillAction) -> MotionOutcome:
        try:
            args = fill_template(spec.goal, motion, self._robot_names(motion))
        except TemplateError as exc:
            reason = f"skill {motion.skill!r}: {exc}"
            self.hold(reason)
            return self._stopped(reason, 0.0, motion.skill, motion)
        self._beat_now()
        goal = self._send_goal(spec.action, spec.type, args)
        ended = self._await(goal, spec.timeout_s, f"{motion.skill} ({spec.action})", 0.0, math.inf, motion.skill, motion)
        if ended is not None:
            return ended
        played = time.monotonic() - goal.sent_at
        values = goal.result[1].get("values") if goal.result is not None else {}
        if spec.success_field and not (isinstance(values, dict) and values.get(spec.success_field)):
            return MotionOutcome("failed", f"{spec.action} reports {spec.success_field} = false", played,
                                 self._positions(motion), motion.skill, time.time())
        return MotionOutcome("done", "", played, self._positions(motion), motion.skill, time.time())
