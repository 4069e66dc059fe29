"""The ``ros2`` driver: a ROS 2 robot through rosbridge (roslibpy ≥ 2.1, the optional extra ``ros``).

* At connect, rosapi is asked (:mod:`.graph`) for the type of every topic the driver subscribes
  to and who publishes it, for every action server it sends goals to and for who subscribes to
  the heartbeat; a topic missing, of another type or published by nothing but rosbridge (rosapi
  lists a topic a client subscribes to), a missing action server or the watchdog's node
  (``watchdog_node``) not among the heartbeat's subscribers (``require_watchdog``) refuses the
  start, naming it. ``empc preflight`` runs the same checks one by one (:mod:`.preflight`).
* Each segment of a motion is a ``control_msgs/action/FollowJointTrajectory`` goal on
  ``trajectory_action`` (default the Gen3's ``/joint_trajectory_controller/follow_joint_trajectory``,
  joints ``joint_1`` … ``joint_7``), sent only when the arm is within ``start_tolerance_rad`` of
  where the segment starts (read from ``joint_states_topic``). ros2_kortex reports every joint
  wrapped to [−π, π]: a continuous joint's reading is taken on the branch nearest the plan
  (:mod:`.joints`), the goal is moved by whole turns onto the branch the arm reports (the
  controller starts from the reported state), and no goal leaves that turns a joint more than π
  between points or from the arm, or moves the flange more than ``max_flange_path_m``. After a
  goal the robot reports succeeded, the arm must be within ``arrival_tolerance_rad`` of its last
  point, else the run holds (a motion the arm did not make is no success). A skill listed in
  ``skills`` is instead one goal of that skill's own action, filled from its template
  (:func:`~empc_core.drivers.goals.fill_template`). Goal ids are unique across processes.
* Stop cancels the goal in progress at once, from the thread that pressed, and the cancel is
  sent again every ``cancel_repeat_s`` until the goal ends (rosbridge 2.1 drops a cancel that
  comes before the goal handle); the motion ends ``stopped`` when the robot confirms (or after
  ``cancel_timeout_s``).
* The run is held (``control.stop("robot", reason)``) when the robot reports a fault on
  ``fault_topic`` (``fault_topic_type``, default picknik_reset_fault_controller's
  ``example_interfaces/msg/Bool`` on ros2_kortex's ``/fault_controller/internal_fault``) or its
  e-stop on ``estop_topic``, aborts or refuses a goal, a goal gets no answer or outlives
  ``duration × goal_timeout_factor + goal_timeout_margin_s`` (the reason names the action
  server), rosbridge sends an error ``status`` about one of our topics or actions, or the link
  to rosbridge is lost (closed, or WebSocket pings unanswered for ``ping_timeout_s``). The
  driver reconnects with backoff (``reconnect_max_delay_s`` at most) and never goes on by
  itself: the run waits for Continue.
* A ``std_msgs/msg/Header`` heartbeat goes to ``heartbeat_topic`` at ``heartbeat_hz`` (≥ 10 Hz)
  while the run may move, and stops the moment it is held, ends or the process dies, so a
  watchdog on the robot (docs/robots.md) can stop the arm: rosbridge does not cancel a goal
  when its client disconnects.
* ``joint_states_topic`` is streamed to the driver's state listeners (the monitor draws the arm)
  at most every ``state_throttle_ms`` (rosbridge's ``throttle_rate``, ``queue_length``), and
  logged at ``log_state_hz`` (``arm_measured``). At the end of a run that was not held the arm
  goes back to the domain's safe pose (``return_home``), through the same checks.

roslibpy runs its asyncio transport on a thread of its own; its callbacks arrive there.
"""

from __future__ import annotations

import logging
import math
import threading
import time
import uuid
from contextlib import contextmanager
from typing import Any, Iterator
from urllib.parse import urlparse

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from .base import Driver, DriverError, DriverRun
from .goals import TemplateError, fill_template, follow_joint_trajectory_goal, heartbeat_msg
from .graph import (FAULT_HINT, ROSAPI, WATCHDOG_NODE, action_problems, listener_problem, publisher_problem,
                    topic_problems)
from .joints import check_goal, continuous_mask, unwrap_near
from .motion import Motion, MotionOutcome
from ..robots.trajectory import JointTrajectory

__all__ = ["SkillAction", "Ros2DriverOptions", "Ros2Driver", "GEN3_JOINTS", "goal_id"]

log = logging.getLogger(__name__)

GEN3_JOINTS = tuple(f"joint_{i}" for i in range(1, 8))
_SUCCEEDED, _CANCELED, _ABORTED = 4, 5, 6
#: The duration [s] of the goal that holds the arm where it is (:meth:`Ros2Driver._anchor`).
_ANCHOR_S = 0.2
#: What the hold's reason says when that goal could not be sent or did not end well.
_NOT_HELD = ("The controller may still command the motion's end: clearing a fault on the robot would move the arm "
             "there. Keep clear of the arm. ")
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
    fault_topic: str | None = Field("/fault_controller/internal_fault", description="a Bool; true holds the run")
    fault_topic_type: str = Field("example_interfaces/msg/Bool", description="its type (picknik_reset_fault_"
                                                                             "controller publishes example_interfaces/msg/Bool)")
    estop_topic: str | None = Field(None, description="a Bool; true (pressed) holds the run")
    estop_topic_type: str = Field("std_msgs/msg/Bool", description="its type")
    check_graph: bool = Field(True, description="at connect, ask rosapi for every topic's type and publishers and "
                                                "every action server, and refuse to start when one is missing, of "
                                                "another type or published by nothing but rosbridge")
    require_watchdog: bool = Field(True, description="refuse to start when the watchdog's node (watchdog_node) does "
                                                     "not subscribe to the heartbeat (rosapi's /rosapi/subscribers)")
    watchdog_node: str = Field(WATCHDOG_NODE, description="the robot-side watchdog's node, its full name as "
                                                          "rosapi lists it (the shipped ros2/empc_watchdog's: "
                                                          "/empc_watchdog); another subscriber of the heartbeat "
                                                          "is no watchdog")
    rosapi_timeout_s: float = Field(3.0, gt=0, description="how long a rosapi call may take at connect [s]")
    state_throttle_ms: int = Field(50, ge=0, le=1000, description="joint states at most this often [ms] (rosbridge's "
                                                                  "throttle_rate: 20 Hz, not the controller's 1 kHz)")
    fault_throttle_ms: int = Field(50, ge=0, le=150, description="fault and e-stop states at most this often [ms]")
    queue_length: int = Field(1, ge=0, le=100, description="rosbridge's queue of each subscription (the newest only)")
    continuous_joints: list[str] | None = Field(None, description="joints without end stops, read wrapped to "
                                                                  "[-pi, pi] (default: the robot model's continuous "
                                                                  "joints, joint_1/3/5/7 on the Gen3)")
    max_flange_path_m: float = Field(1.0, gt=0, description="the longest flange path of one goal [m]; a longer goal "
                                                            "is not sent")
    max_speed_factor: float = Field(1.1, ge=1, description="a goal moving a joint faster than this times its "
                                                           "velocity limit is not sent (the trajectory controller "
                                                           "checks no speed)")
    arrival_tolerance_rad: float = Field(0.05, gt=0, description="after a goal succeeded, the arm must be this "
                                                                 "close to its last point [rad], else the run holds")
    cancel_repeat_s: float = Field(0.1, gt=0, le=1, description="Stop repeats the cancel this often until the goal "
                                                                "ends [s] (rosbridge 2.1 drops a cancel that comes "
                                                                "before the goal handle)")
    log_state_hz: float = Field(10.0, ge=0, le=50, description="measured joint states logged per second during a "
                                                               "run (arm_measured; 0: none)")
    return_home: bool = Field(True, description="at the end of a run that was not held, the arm goes back to the "
                                                "domain's safe pose (through the same checks)")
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

    @field_validator("watchdog_node")
    @classmethod
    def _node_name(cls, node: str) -> str:
        if not node.startswith("/") or node.endswith("/") or " " in node:
            raise ValueError(f"watchdog_node must be a node's full name, as rosapi lists it (e.g. {WATCHDOG_NODE}, "
                             f"/lab/empc_watchdog), not {node!r}")
        return node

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
        self.heard = False  # feedback or a result came: the action server answered
        self.cancels = 0
        self.sent_at = time.monotonic()
        self.last: np.ndarray | None = None  # a trajectory goal's last point, as planned (n,) [rad]


def _status(goal: _Goal) -> int | None:
    """The ``action_msgs/msg/GoalStatus`` the robot reported ``goal`` ended with (None: no result)."""
    kind, payload = goal.result if goal.result is not None else ("", None)
    status = payload.get("status") if kind == "result" and hasattr(payload, "get") else None
    return getattr(status, "value", status)


def _cancelled(goal: _Goal) -> bool:
    """Whether the robot reported ``goal`` cancelled (status 5, not aborted or succeeded)."""
    return _status(goal) == _CANCELED


def goal_id(action: str) -> str:
    """A goal's rosbridge id, unique across processes and restarts (rosbridge keeps its goal
    handlers in a class-level table keyed by it; roslibpy's counter restarts at 1)."""
    return f"send_action_goal:{action}:{uuid.uuid4().hex}"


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
        self._chain: Any = None
        self._safe_pose: np.ndarray | None = None
        self._expected: tuple[tuple[str, ...], np.ndarray] | None = None  # where the plan says the arm is
        self.distro = ""
        self.watchdogs: list[str] = []
        self.status_errors: list[str] = []
        self._measured: list[tuple[float, tuple[float, ...]]] = []
        self._measured_at = -math.inf
        self._graph_problem = ""  # (after a reconnection, until the graph is checked again)
        self.cancel_confirmed: bool | None = None  # whether the robot ended the last cancelled goal
        self.cancels_sent = 0  # cancels sent for it
        self._beat_through_stop_until = 0.0  # (monotonic [s]) preflight's stop check: see heartbeat_through_stop

    needs_robot = True

    def use_robot(self, chain: Any, safe_pose: Any = None) -> None:
        """The arm's model (continuous joints, the flange path of a goal) and the domain's safe pose."""
        self._chain = chain
        self._safe_pose = None if safe_pose is None else np.asarray(safe_pose, dtype=float)

    def _continuous(self, names: tuple[str, ...]) -> np.ndarray:
        """Which of the robot's joints ``names`` are continuous (the option, else the model's)."""
        if self.options.continuous_joints is not None:
            return continuous_mask(names, self.options.continuous_joints)
        chain = self._chain
        if chain is None:
            return np.zeros(len(names), dtype=bool)
        model = [str(n) for n, low, high in zip(chain.joint_names, chain.lower, chain.upper)
                 if not (math.isfinite(low) and math.isfinite(high))]
        domain = list(chain.joint_names)
        robot = list(self.options.joint_names) if self.options.joint_names is not None else domain
        by_robot = {robot[i]: domain[i] for i in range(min(len(robot), len(domain)))}
        return np.array([by_robot.get(n, n) in model for n in names], dtype=bool)

    def link_state(self) -> str:
        """The link in one line: where, ROS, the watchdog, the fault topic."""
        o = self.options
        parts = [f"connected to {o.url}" if self.connected else f"not connected to {o.url}"]
        if self.distro:
            parts.append(f"ROS 2 {self.distro}")
        if self.watchdogs:
            parts.append(f"watchdog heard ({', '.join(self.watchdogs)} subscribes to {o.heartbeat_topic})")
        elif not o.require_watchdog:
            parts.append("no watchdog checked (require_watchdog: false)")
        if o.fault_topic:
            parts.append(("fault topic OK" if o.check_graph else "fault topic not checked")
                         + (" (the robot reports a fault)" if self._fault else ""))
        return "; ".join(parts)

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
                factory.on("ready", lambda proto: (driver._hook_status(proto), ready.set()))
                super().connect()

        driver = self

        port = url.port or (443 if url.scheme == "wss" else 80)
        ros = _Ros(url.hostname, port, is_secure=url.scheme == "wss", transport="asyncio")
        if not ready.wait(o.connect_timeout_s):
            ros.factory._stop = True  # roslibpy keeps retrying otherwise (no public way to stop it)
            raise DriverError(f"cannot reach rosbridge at {o.url} within {o.connect_timeout_s:g} s: is rosbridge_server "
                              "running there (ros2 launch rosbridge_server rosbridge_websocket_launch.xml), or "
                              "`empc fake-robot` to rehearse?")
        self._ros = ros
        self.connected = True
        try:
            self._check_graph()
        except DriverError:
            self.close()
            raise
        ros.factory.on("ready", self._on_ready)
        ros.on("close", self._on_close)
        topics = [(o.joint_states_topic, "sensor_msgs/msg/JointState", self._on_joint_state, o.state_throttle_ms),
                  (o.fault_topic, o.fault_topic_type, self._on_fault, o.fault_throttle_ms),
                  (o.estop_topic, o.estop_topic_type, self._on_estop, o.fault_throttle_ms)]
        for name, kind, callback, throttle in topics:
            if name:
                topic = roslibpy.Topic(ros, name, kind, throttle_rate=throttle, queue_length=o.queue_length)
                topic.subscribe(callback)
                self._topics.append(topic)
        self._heartbeat_topic = roslibpy.Topic(ros, o.heartbeat_topic, "std_msgs/msg/Header")
        self._heartbeat_topic.advertise()
        log.warning("driver ros2: %s", self.link_state())

    def expected_topics(self) -> dict[str, str]:
        """The topics the driver subscribes to, with the types it expects."""
        o = self.options
        return {t: k for t, k in ((o.joint_states_topic, "sensor_msgs/msg/JointState"),
                                  (o.fault_topic, o.fault_topic_type), (o.estop_topic, o.estop_topic_type)) if t}

    def expected_actions(self) -> list[str]:
        """The action servers the driver sends goals to."""
        o = self.options
        return [o.trajectory_action] + sorted({s.action for s in o.skills.values()})

    def rosapi(self, which: str, args: dict[str, Any] | None = None) -> dict[str, Any]:
        """Call rosapi's ``which`` service (:data:`~.graph.ROSAPI`) and return its answer;
        :class:`DriverError` saying which service did not answer."""
        name, kind = ROSAPI[which]
        roslibpy = self._roslibpy
        try:
            answer = roslibpy.Service(self._ros, name, kind).call(roslibpy.ServiceRequest(args or {}),
                                                                   timeout=self.options.rosapi_timeout_s)
        except Exception as exc:
            raise DriverError(f"rosapi did not answer {name} within {self.options.rosapi_timeout_s:g} s ({exc}): is "
                              "rosapi running beside rosbridge (rosbridge_websocket_launch.xml starts both)?") from None
        return dict(answer)

    def publisher_problems(self, topics: dict[str, Any]) -> list[str]:
        """Each topic the driver subscribes to that ``topics`` (``/rosapi/topics``' answer) lists
        with the expected type and that nothing but rosbridge publishes (``/rosapi/publishers``):
        rosapi lists a topic once a client subscribes to it, publisher or not. The fault topic's
        problem says what likely causes it (:data:`~.graph.FAULT_HINT`)."""
        graph = dict(zip(topics.get("topics", []), topics.get("types", [])))
        problems = []
        for topic, kind in self.expected_topics().items():
            if graph.get(topic) != kind:  # (missing or of another type: topic_problems says so)
                continue
            publishers = self.rosapi("publishers", {"topic": topic}).get("publishers", [])
            hint = FAULT_HINT if topic == self.options.fault_topic else ""
            problem = publisher_problem(topic, kind, publishers, hint)
            if problem:
                problems.append(problem)
        return problems

    def _check_graph(self) -> None:
        """Refuse to start (:class:`DriverError`) when a topic or action the run uses is missing,
        of another type or published by nothing but rosbridge, or the watchdog's node does not
        listen to the heartbeat."""
        o = self.options
        if not (o.check_graph or o.require_watchdog):
            return
        version = self.rosapi("ros_version")
        self.distro = str(version.get("distro", ""))
        problems: list[str] = []
        if o.check_graph:
            topics = self.rosapi("topics")
            problems += topic_problems(self.expected_topics(), topics.get("topics", []), topics.get("types", []))
            problems += self.publisher_problems(topics)
            servers = self.rosapi("action_servers").get("action_servers", [])
            problems += action_problems(self.expected_actions(), servers)
        if o.require_watchdog:
            subscribers = self.rosapi("subscribers", {"topic": o.heartbeat_topic}).get("subscribers", [])
            self.watchdogs = [s for s in subscribers if s == o.watchdog_node]
            problem = listener_problem(o.heartbeat_topic, subscribers, o.watchdog_node)
            if problem:
                problems.append(problem)
        if problems:
            raise DriverError(f"the robot at {o.url} is not ready for this run: " + "; ".join(problems))

    def _hook_status(self, proto: Any) -> None:
        """Read rosbridge's ``status`` messages on this connection (roslibpy 2.1 has no handler
        for them and drops them; it has no public way to add one)."""
        handlers = getattr(proto, "_message_handlers", None)
        if isinstance(handlers, dict):
            handlers["status"] = self._on_status

    def _on_status(self, message: Any) -> None:
        """A rosbridge ``status`` message: logged; an error about one of our subscriptions or
        goals holds the run."""
        level, text, sid = str(message.get("level", "")), str(message.get("msg", "")), str(message.get("id", ""))
        log.warning("driver ros2: rosbridge says (%s) %s", level or "status", text)
        if level not in ("error", "err"):
            return
        ours = [t for t in (*self.expected_topics(), *self.expected_actions()) if t in text or t in sid]
        if ours:
            self.status_errors.append(text)
            self.hold(f"rosbridge reports an error on {ours[0]}: {text}")

    def _on_ready(self, proto: Any) -> None:
        self._hook_status(proto)
        if not self.connected:
            self.connected = True
            self._graph_problem = "the robot's graph is being checked again after the reconnection; press Continue " \
                                  "in a moment"
            log.warning("driver ros2: reconnected: %s; the run stays held until Continue", self.link_state())
            threading.Thread(target=self._recheck_graph, name="empc-ros2-recheck", daemon=True).start()

    def _recheck_graph(self) -> None:
        """After a reconnection (its own thread: rosapi answers on roslibpy's): the graph checked
        again, as at connect (the robot's computer may have restarted without a part); until it
        passes, no motion starts."""
        try:
            self._check_graph()
        except DriverError as exc:
            self._graph_problem = f"after the reconnection, {exc}"
            self.hold(self._graph_problem)
            return
        self._graph_problem = ""
        log.warning("driver ros2: the robot's graph checked again after the reconnection: %s", self.link_state())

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

    def end_run(self) -> None:
        """The run ended: when it was not held and went to its end, the arm goes back to the
        domain's safe pose (``return_home``) through the same checks as every goal. A held run,
        or one that ended early (:attr:`ended_by`: Ctrl-C, SIGTERM, an error), leaves the arm
        where it is: only a person decides to move it then. A goal still running (the run ended
        in the middle of a motion, or an interruption cut the way home) is cancelled first, and
        the cancel awaited: nothing moves after the run."""
        try:
            self._cancel_running("the run ended")
            self._return_home()
        finally:
            try:
                self._cancel_running("the way to the safe pose was interrupted")
            finally:
                super().end_run()

    def _cancel_running(self, why: str) -> None:
        """Cancel the goal still running, if any, and wait for the robot to confirm it (up to
        ``cancel_timeout_s``, the cancel sent again every ``cancel_repeat_s``)."""
        with self._lock:
            goal = self._goal
        if goal is None or goal.done.is_set() or goal.unsent:
            return
        if not goal.stop_requested:
            goal.stop_requested = True
            goal.event.set()
            self._cancel(goal)
        ended = self._confirm_cancel(goal)
        with self._lock:
            if self._goal is goal:
                self._goal = None
        if ended:
            log.warning("driver ros2: %s during a motion; it was cancelled: the arm stays where it stopped, not at its "
                        "safe pose", why)
        else:
            log.warning("driver ros2: %s during a motion; its cancel was sent %d times and the robot did not confirm it "
                        "within %g s: check the arm, it may still be moving", why, goal.cancels,
                        self.options.cancel_timeout_s)

    def _return_home(self) -> None:
        control, chain, home = self.control, self._chain, self._safe_pose
        if not self.options.return_home or control is None or chain is None or home is None or not self.connected:
            return
        names = tuple(chain.joint_names)
        if self.ended_by:
            log.warning("driver ros2: the run ended early (%s); the arm stays where it is, not at its safe pose: "
                        "bring it there yourself once it is safe", self.ended_by)
            return
        if control.stopped or control.closed:
            log.warning("driver ros2: the run ended held; the arm stays where it is, not at its safe pose: bring it "
                        "there yourself once it is safe")
            return
        here = self.live_positions(names)
        if here is None or np.max(np.abs(np.array(here) - home)) <= self.options.start_tolerance_rad / 2:
            return
        from ..robots.trajectory import plan_joint_motion

        motion = Motion("safe", names, (("home", plan_joint_motion(chain, np.array(here), home)),))
        log.warning("driver ros2: the run is over; the arm goes back to its safe pose (%.1f s)", motion.duration)
        outcome = self.run(motion)
        if not outcome.done:
            log.warning("driver ros2: the arm did not reach its safe pose: %s", outcome.reason or outcome.status)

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
        now = time.monotonic()
        self._state = (now, state)
        self.publish_state(tuple(state), np.array(list(state.values())))
        hz = self.options.log_state_hz
        if hz > 0 and self.control is not None and now - self._measured_at >= 1.0 / hz and len(self._measured) < 100_000:
            names = self._logged_names()
            q = self._unwrapped(state, names) if names else None
            if q is not None:
                self._measured_at = now
                self._measured.append((time.time(), q))

    def _logged_names(self) -> tuple[str, ...]:
        if self.options.joint_names is not None:
            return tuple(self.options.joint_names)
        return tuple(self._chain.joint_names) if self._chain is not None else ()

    def take_measured(self) -> tuple[tuple[str, ...], list[tuple[float, tuple[float, ...]]]]:
        samples, self._measured = self._measured, []
        return self._logged_names(), samples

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

    @contextmanager
    def heartbeat_through_stop(self, limit_s: float) -> Iterator[None]:
        """For ``empc preflight``'s ``stop`` check only: within this block, for at most ``limit_s``
        [s], the heartbeat goes on while the run is held by Stop (never while disconnected,
        closing, faulted or e-stopped), so the robot's watchdog, which cancels when the heartbeat
        stops, cannot be what ends the goal: the check sees whether Stop's own cancel reached the
        robot. When the block ends, the heartbeat stops (the run is held) and the watchdog cancels
        whatever still runs."""
        self._beat_through_stop_until = time.monotonic() + limit_s
        try:
            yield
        finally:
            self._beat_through_stop_until = 0.0

    def _may_beat(self) -> bool:
        """Whether a heartbeat may go out now: the run may move, or (:meth:`heartbeat_through_stop`)
        it is held by Stop only."""
        if self.may_move():
            return True
        return (time.monotonic() < self._beat_through_stop_until and self.connected and not self._fault
                and not self._estop and not self._closed.is_set())

    def _heartbeat_loop(self) -> None:
        period = 1.0 / self.options.heartbeat_hz
        due = time.monotonic()
        while not self._closed.is_set():
            self._beat_now()
            due += period
            self._closed.wait(max(0.0, due - time.monotonic()))
            due = max(due, time.monotonic() - period)

    def _beat_now(self) -> None:
        """Publish one heartbeat, if the run may move (any thread; :meth:`_may_beat`)."""
        ros = self._ros
        if ros is None or not self._may_beat():
            return
        message = self._roslibpy.Message({"op": "publish", "topic": self.options.heartbeat_topic,
                                          "msg": heartbeat_msg(), "latch": False})

        def send(proto: Any) -> Any:
            if self._may_beat():  # checked again as it goes out: never a heartbeat queued across a drop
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
        goal.cancels += 1
        message = self._roslibpy.Message({"op": "cancel_action_goal", "id": goal.id, "action": goal.action})

        def send(proto: Any) -> Any:
            proto.send_ros_message(message)
            return proto

        ros.factory.on_ready(send)  # queued across a drop on purpose: the goal may still be running

    def _send_goal(self, action: str, action_type: str, args: dict[str, Any], held: bool = False) -> _Goal:
        """Send a goal (``held``: also while the run is held, for a goal that moves nothing:
        :meth:`_anchor`)."""
        ros = self._ros
        goal = _Goal(goal_id(action), action)
        message = self._roslibpy.Message({"op": "send_action_goal", "id": goal.id, "action": action,
                                          "action_type": action_type, "args": args, "feedback": True})

        def finish(kind: str, payload: Any) -> None:
            self._goal_ended = time.monotonic()
            goal.heard = True
            goal.result = (kind, payload)
            goal.done.set()
            goal.event.set()

        def heard(_feedback: Any) -> None:
            goal.heard = True

        def send(proto: Any) -> Any:
            control = self.control
            with self._lock:
                wanted = self._goal is goal and not goal.stop_requested and not goal.lost
            if wanted and not held and control is not None and control.stopped:  # Stop came as it was going out
                goal.stop_requested = goal.unsent = True
                goal.done.set()
                goal.event.set()
                wanted = False
            if wanted:  # a goal queued across a drop is never sent after it
                proto.send_ros_action_goal(message, lambda r: finish("result", r), heard,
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

    def _reference(self, names: tuple[str, ...]) -> np.ndarray | None:
        """Where the plan says the arm is (the last goal's last point, else the safe pose), for
        the robot's joints ``names`` [rad]; None when unknown."""
        if self._expected is not None and self._expected[0] == names:
            return self._expected[1]
        if self._safe_pose is not None and self._safe_pose.shape == (len(names),):
            return self._safe_pose
        return None

    def _unwrapped(self, state: dict[str, float] | None, names: tuple[str, ...],
                   near: np.ndarray | None = None) -> tuple[float, ...] | None:
        """``state``'s positions of ``names`` with every continuous joint on the branch nearest
        ``near`` (default: :meth:`_reference`) [rad]; None without them all."""
        if state is None or not all(n in state for n in names):
            return None
        q = np.array([state[n] for n in names])
        near = self._reference(names) if near is None else near
        if near is not None:
            q = unwrap_near(q, near, self._continuous(names))
        return tuple(float(x) for x in q)

    def _positions(self, motion: Motion) -> tuple[float, ...] | None:
        """Where the arm stands after the last goal: from a joint state heard after it ended (the
        next motion starts there, not where the arm was a state earlier), else the last one;
        continuous joints unwrapped near where the plan put them."""
        names = self._robot_names(motion)
        state = self._fresh_state() or (self._state[1] if self._state is not None else None)
        return self._unwrapped(state, names)

    def live_positions(self, joint_names) -> tuple[float, ...] | None:
        """The arm's joint state now (heard within ``state_timeout_s``; ``joint_names`` are the
        domain's, mapped by the ``joint_names`` option; continuous joints unwrapped near where
        the plan last put them), or None."""
        names = tuple(self.options.joint_names) if self.options.joint_names is not None else tuple(joint_names)
        if len(names) != len(tuple(joint_names)) or not self.options.joint_states_topic:
            return None
        return self._unwrapped(self._fresh_state(), names)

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
        if self._graph_problem:
            return self._graph_problem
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
            what = f"{motion.skill} {phase}"
            sent, problem = self._goal_trajectory(trajectory, names, what)
            if problem:
                self.hold(problem)
                return self._stopped(problem, played, phase, motion)
            self._beat_now()  # a heartbeat just before the goal: the robot's watchdog has heard one
            goal = self._send_goal(o.trajectory_action, o.trajectory_action_type,
                                   follow_joint_trajectory_goal(sent, names))
            goal.last = np.array(trajectory.positions[-1], dtype=float)
            limit = trajectory.duration * o.goal_timeout_factor + o.goal_timeout_margin_s
            ended = self._await(goal, limit, what, played, trajectory.duration, phase, motion)
            self._expected = (names, np.array(trajectory.positions[-1], dtype=float))
            if ended is None:
                ended = self._arrived(trajectory.positions[-1], names, what, played + trajectory.duration, phase,
                                      motion)
            if ended is not None:
                return ended
            played += trajectory.duration
        return MotionOutcome("done", "", played, self._positions(motion), phase, time.time())

    def _goal_trajectory(self, trajectory: Any, names: tuple[str, ...], what: str) -> tuple[Any, str]:
        """The segment as it is sent (continuous joints moved by whole turns onto the branch the
        arm reports, so that the controller, which starts from the reported state, takes the
        short way) and why it must not be sent (``""`` when it may)."""
        o = self.options
        if not o.joint_states_topic:
            return trajectory, ""
        state = self._fresh_state()
        if state is None:
            return trajectory, (f"no joint state on {o.joint_states_topic} for {o.state_timeout_s:g} s: cannot tell "
                                "where the arm is, so the motion was not sent")
        missing = [n for n in names if n not in state]
        if missing:
            return trajectory, f"the joint states on {o.joint_states_topic} lack {', '.join(missing)}"
        reading = np.array([state[n] for n in names])
        start = np.asarray(trajectory.positions[0], dtype=float)
        here = unwrap_near(reading, start, self._continuous(names))
        offsets = np.abs(here - start)
        worst = int(np.argmax(offsets))
        if offsets[worst] > o.start_tolerance_rad:
            return trajectory, (f"the arm is {offsets[worst]:.3f} rad from where the {what} motion starts "
                                f"({names[worst]}; at most {o.start_tolerance_rad:g} rad), so it was not sent: bring "
                                "the arm to its home pose, then press Continue")
        shift = reading - here  # whole turns on the continuous joints, 0 elsewhere
        sent = type(trajectory)(trajectory.times, trajectory.positions + shift, trajectory.velocities)
        problem = check_goal(reading, sent.positions[1:], names, what=f"the {what} motion",
                             chain=self._chain if self._chain is not None and self._chain.dof == len(names) else None,
                             max_path_m=o.max_flange_path_m, times=sent.times[1:],
                             max_speed_factor=o.max_speed_factor)
        if problem:
            problem += ": bring the arm to its home pose, then press Continue"
        return sent, problem

    def _arrived(self, last: np.ndarray, names: tuple[str, ...], what: str, played: float, phase: str,
                 motion: Motion) -> MotionOutcome | None:
        """After a goal the robot reports succeeded: None when the arm is at its last point
        ``last`` (n,) [rad]; else the run holds (a motion the arm did not make is no success)."""
        o = self.options
        if not o.joint_states_topic:
            return None
        q = self._unwrapped(self._fresh_state(), names, near=np.asarray(last, dtype=float))
        if q is None:
            reason = (f"the robot reports the {what} motion succeeded, and no joint state came after it on "
                      f"{o.joint_states_topic}: cannot tell whether the arm moved")
        else:
            offsets = np.abs(np.array(q) - np.asarray(last, dtype=float))
            worst = int(np.argmax(offsets))
            if offsets[worst] <= o.arrival_tolerance_rad:
                return None
            reason = (f"the robot reports the {what} motion succeeded, yet the arm is {offsets[worst]:.3f} rad from "
                      f"where it ends ({names[worst]}; at most {o.arrival_tolerance_rad:g} rad): it did not make the "
                      "motion. " + self._anchor(names, what) + "Check the arm (a fault?), then press Continue")
        self.hold(reason)
        return self._stopped(reason, played, phase, motion)

    def _short_of(self, goal: _Goal, motion: Motion) -> bool:
        """Whether the arm is farther than ``arrival_tolerance_rad`` from the last point of the
        trajectory ``goal`` the robot reports succeeded (False for a skill's goal, or without a
        joint state)."""
        if goal.last is None or not self.options.joint_states_topic:
            return False
        q = self._unwrapped(self._fresh_state(), self._robot_names(motion), near=goal.last)
        return q is not None and float(np.max(np.abs(np.array(q) - goal.last))) > self.options.arrival_tolerance_rad

    def _anchor(self, names: tuple[str, ...], what: str) -> str:
        """After a goal the robot reports succeeded with the arm short of its end: make the
        trajectory controller's command where the arm is, and say so (a sentence for the hold's
        reason).

        The controller goes on commanding a succeeded goal's last point wherever the arm is
        (ros2_controllers' ``set_success_trajectory_point``), and ros2_kortex sends that command
        to the actuators the moment a fault is reset (``hardware_interface.cpp``, ``reset_fault``
        then ``write()``): the arm would jump to the end of the motion it did not make. A goal
        of one point where the arm stands, sent even while the run is held, moves nothing and
        leaves that point as the command (a cancel of it, by Stop or the robot's watchdog, does
        the same: the controller then holds the measured position)."""
        o = self.options
        state = self._fresh_state()
        if state is None or not all(n in state for n in names):
            log.error("driver ros2: after the %s motion, no joint state to hold the arm where it is: the trajectory "
                      "controller may still command the motion's end, and clearing a fault would move the arm there",
                      what)
            return _NOT_HELD
        reading = np.array([state[n] for n in names], dtype=float)  # (as reported: the controller starts there)
        hold = JointTrajectory(np.array([0.0, _ANCHOR_S]), np.vstack([reading, reading]), np.zeros((2, reading.size)))
        goal = self._send_goal(o.trajectory_action, o.trajectory_action_type,
                               follow_joint_trajectory_goal(hold, names), held=True)
        ended = goal.done.wait(_ANCHOR_S * o.goal_timeout_factor + o.goal_timeout_margin_s)
        with self._lock:
            if self._goal is goal:
                self._goal = None
        status = _status(goal) if ended else None
        if status in (_SUCCEEDED, _CANCELED):
            log.warning("driver ros2: after the %s motion the trajectory controller holds the arm where it is "
                        "(a goal to its measured position, %s)", what, _STATUS_WORDS[status])
            return "The controller now holds the arm where it is, so clearing a fault does not move it. "
        log.error("driver ros2: after the %s motion, the goal holding the arm where it is did not succeed (%s): the "
                  "trajectory controller may still command the motion's end, and clearing a fault would move the arm "
                  "there", what, goal.result if ended else "no answer")
        return _NOT_HELD

    def _await(self, goal: _Goal, limit: float, what: str, played: float, duration: float, phase: str,
               motion: Motion) -> MotionOutcome | None:
        """Wait for ``goal``; None when it succeeded, else the outcome that ends the motion."""
        o = self.options
        goal.event.wait(limit)
        elapsed = min(duration, time.monotonic() - goal.sent_at)
        self.cancel_confirmed = None
        try:
            if goal.result is None:
                if goal.lost:
                    return self._stopped(self.stop_reason(), played + elapsed, phase, motion)
                if not goal.stop_requested:  # past its time limit: cancelled, and the run held
                    if goal.heard:
                        reason = f"the {what} motion did not finish within {limit:.1f} s; it was cancelled"
                    else:
                        reason = (f"the action server {goal.action} did not answer the {what} goal within {limit:.1f} "
                                  "s (rosbridge without #1139/#1156 never answers a goal the server rejects, nor one "
                                  "to a missing server); it was cancelled")
                    self.hold(reason)  # (on_stop sends the cancel)
                    if not goal.stop_requested:
                        goal.stop_requested = True
                        self._cancel(goal)
                ended = self._confirm_cancel(goal)
                self.cancel_confirmed, self.cancels_sent = goal.unsent or _cancelled(goal), goal.cancels
                if ended and _status(goal) == _SUCCEEDED and self._short_of(goal, motion):  # (its cancel came too late)
                    self._anchor(self._robot_names(motion), what)
                if not ended:
                    log.warning("driver ros2: the robot did not confirm the cancel of the %s motion within %g s "
                                "(%d cancels sent); check the arm", what, o.cancel_timeout_s, goal.cancels)
                return self._stopped(self.stop_reason(), played + elapsed, phase, motion)
            kind, payload = goal.result
            if goal.stop_requested:  # confirmed only by a goal the robot reports cancelled
                self.cancel_confirmed, self.cancels_sent = _cancelled(goal), goal.cancels
            if kind == "error":
                values = payload.get("values") if isinstance(payload, dict) else payload
                reason = f"the robot refused the {what} motion: {values}"
                self.hold(reason)
                return self._stopped(reason, played, phase, motion)
            status = getattr(payload.get("status"), "value", payload.get("status"))
            values = payload.get("values") if isinstance(payload.get("values"), dict) else {}
            if status == _SUCCEEDED and int(values.get("error_code", 0) or 0) == 0:
                if goal.stop_requested:  # it ended before the cancel took: held all the same
                    if self._short_of(goal, motion):  # (stopped short by a fault the cancel came too late for)
                        self._anchor(self._robot_names(motion), what)
                    return self._stopped(self.stop_reason(), played + elapsed, phase, motion)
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
            with self._lock:  # a goal the robot has not ended stays known (end_run cancels it again)
                if self._goal is goal and (goal.done.is_set() or goal.unsent):
                    self._goal = None

    def _confirm_cancel(self, goal: _Goal) -> bool:
        """Wait for the goal to end after its cancel, sending the cancel again every
        ``cancel_repeat_s`` (rosbridge 2.1 drops one that came before the goal handle, #1013);
        False when it did not end within ``cancel_timeout_s``."""
        o = self.options
        if goal.unsent:
            return True
        deadline = time.monotonic() + o.cancel_timeout_s
        while not goal.done.wait(min(o.cancel_repeat_s, max(0.0, deadline - time.monotonic()))):
            if time.monotonic() >= deadline or goal.lost or self._ros is None:
                return goal.done.is_set()
            self._cancel(goal)
        return True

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
