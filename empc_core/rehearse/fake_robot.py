"""A fake robot to rehearse on: the rosbridge v2 protocol on loopback, an arm played by its
kinematic model. It is a rehearsal tool, not ROS.

It speaks what the ``ros2`` driver (through roslibpy) and a lab's rosbridge_server exchange,
over WebSocket, JSON: ``advertise`` / ``publish`` (the run's heartbeat), ``subscribe`` with
``throttle_rate`` and ``queue_length`` (the arm's ``sensor_msgs/msg/JointState``, the fault and
e-stop Bools), ``send_action_goal`` / ``cancel_action_goal`` answered with ``action_feedback`` and
``action_result`` (a ``control_msgs/action/FollowJointTrajectory`` controller, and named skill
actions that take a set time), and ``call_service`` for rosapi (``/rosapi/topics``,
``/rosapi/topic_type``, ``/rosapi/subscribers``, ``/rosapi/publishers``, ``/rosapi/action_servers``,
``/rosapi/get_ros_version``), whose answers reflect the real subscriptions: rosbridge's own
(``/rosbridge_websocket``) while a client subscribes, and the robot's nodes registered with
:meth:`FakeRobot.add_internal_subscriber` (the watchdog, ``/empc_watchdog``). Like rosapi, its
topics include one only a client subscribes to (rosbridge subscribes with the client's type even
when nothing publishes it); its publishers are the robot's nodes (``/joint_state_broadcaster``,
the fault controller) and rosbridge for what a client advertises. A goal is checked as the
trajectory controller checks it (joint names, points, times increasing; ``like: plain`` also
refuses a position outside the limits or a speed over them, which ros2_controllers'
``validate_trajectory_msg`` does not: like kortex such a goal is played as sent, and only the
driver's own check keeps it from the arm) and played in real time (or ``speed`` times
faster), publishing joint states and feedback; a cancel stops the arm where it is. The
robot-side watchdog a lab deploys (``ros2/empc_watchdog``) runs here too, its own logic
(:mod:`.fake_watchdog`): when the heartbeat has been silent for ``watchdog_s`` it cancels the goal
in progress, and any goal accepted while it stays silent.

``like: kortex`` (the default) rehearses ros2_kortex behind rosbridge 2.1, as their sources read
(docs/robots.md): joint readings wrapped to [−π, π] (``hardware_interface.cpp`` ``read()``), the
controller interpolating from the wrapped reading, joint and fault states at the controller's
1 kHz (``state_hz``), the fault as ``example_interfaces/msg/Bool``; a fault stops the arm while
the trajectory controller runs out its goal and reports success; a rejected goal or one to a
missing server gets no reply (before rosbridge #1139); a cancel that comes within
``accept_delay_s`` of its goal, before the goal handle, is dropped (#1013); a subscription of the
wrong type gets nothing (with ``status_messages``, a ``status`` message). ``like: plain`` is an
idealised robot (no wrap, goals abort on a fault and refusals are answered). ``without`` leaves
parts out (:data:`PARTS`), so that each check of ``empc preflight`` can be seen to fail.
:meth:`FakeRobot.inject_fault`, :meth:`FakeRobot.press_estop` and :meth:`FakeRobot.drop` (close
the link, or stop answering without closing it) rehearse what goes wrong. There is no ROS
underneath: no DDS, no controller manager, no physics, no tolerances but the ones above; a run
that works here has been rehearsed, not validated on a robot.

Everything the robot heard is recorded (goals with their times, cancels, heartbeats) for tests
and benchmarks. It binds loopback only: it has no access control.
"""

from __future__ import annotations

import asyncio
import ipaddress
import json
import logging
import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from http import HTTPStatus
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..errors import EmpcError
from .fake_watchdog import DEFAULT_TIMEOUT_S, FakeWatchdog
from ..drivers.graph import ROSBRIDGE_NODE
from ..drivers.joints import wrap_to_pi

__all__ = ["FakeRobotOptions", "FakeSkill", "GoalRecord", "FakeRobot", "GOAL_STATUS", "PARTS"]

log = logging.getLogger(__name__)

#: ``action_msgs/msg/GoalStatus`` values.
GOAL_STATUS = {"unknown": 0, "accepted": 1, "executing": 2, "canceling": 3, "succeeded": 4, "canceled": 5,
               "aborted": 6}

#: Parts of the robot the fake robot can be started without (``without``), to see a check fail
#: (``cancel``: the clients' cancels are dropped, as by a rosbridge that drops them; the watchdog's,
#: through the action's own cancel service, still work).
PARTS = ("rosapi", "joint_states", "fault_topic", "trajectory_action", "watchdog", "cancel")


class FakeSkill(BaseModel):
    """A named skill action the fake robot accepts: it takes ``duration_s`` and moves nothing."""

    model_config = ConfigDict(extra="forbid")

    type: str = Field(description="the action's type, e.g. ada_feeding_msgs/action/AcquireFood")
    duration_s: float = Field(2.0, gt=0, le=600, description="how long the skill takes [s]")
    result: dict[str, Any] = Field(default_factory=dict, description="the result's values")


class FakeRobotOptions(BaseModel):
    """Where the fake robot serves and what it offers (the ``ros2`` driver's defaults)."""

    model_config = ConfigDict(extra="forbid")

    host: str = Field("127.0.0.1", description="loopback address to bind (127.0.0.0/8 or ::1)")
    port: int = Field(9090, ge=0, le=65535, description="port (0: any free port)")
    speed: float = Field(1.0, gt=0, le=100, description="trajectories play this many times faster than real time")
    like: Literal["kortex", "plain"] = Field(
        "kortex", description="kortex: ros2_kortex behind rosbridge 2.1 (wrapped joint readings, faults that only "
                              "stop the arm while the controller reports success, no reply to a rejected goal, an "
                              "early cancel dropped); plain: an idealised robot (goals abort on a fault, refusals "
                              "are answered)")
    state_hz: float = Field(1000.0, gt=0, le=2000, description="joint states (and, like kortex, fault states) "
                                                               "published per second while serving [Hz]")
    fault_topic_type: str = Field("example_interfaces/msg/Bool", description="the fault topic's type "
                                                                             "(picknik_reset_fault_controller's)")
    accept_delay_s: float = Field(0.005, ge=0, le=5, description="time from a goal's arrival to its goal handle [s]; "
                                                                 "like kortex, a cancel in between is dropped")
    status_messages: bool = Field(False, description="answer a type conflict with a rosbridge 'status' message "
                                                     "(rosbridge 2.1 only logs it on the robot)")
    distro: str = Field("humble", description="the ROS distribution /rosapi/get_ros_version reports")
    without: list[Literal["rosapi", "joint_states", "fault_topic", "trajectory_action", "watchdog", "cancel"]] = \
        Field(default_factory=list, description="parts left out, to rehearse what a check says without them")
    feedback_hz: float = Field(10.0, gt=0, le=100, description="action feedback per second [Hz]")
    watchdog_s: float = Field(DEFAULT_TIMEOUT_S, ge=0, description="the watchdog cancels the goals after this long "
                                                                   "without a heartbeat [s] (0: no watchdog)")
    max_speed_factor: float = Field(1.1, ge=1, description="plain: refuse a goal moving a joint faster than this "
                                                           "times its velocity limit (like kortex, no speed or "
                                                           "position limit is checked)")
    trajectory_action: str = "/joint_trajectory_controller/follow_joint_trajectory"
    trajectory_action_type: str = "control_msgs/action/FollowJointTrajectory"
    joint_states_topic: str = "/joint_states"
    fault_topic: str | None = "/fault_controller/internal_fault"
    estop_topic: str | None = None
    heartbeat_topic: str = "/empc/heartbeat"
    skills: dict[str, FakeSkill] = Field(default_factory=dict, description="named skill actions by action name")


@dataclass
class GoalRecord:
    """One goal the fake robot received (monotonic times [s] of this process).

    Attributes:
        id: the goal's rosbridge id; action: its action name.
        received_at: when it arrived; cancel_received_at: when its cancel arrived (or None).
        joint_names: its joints (a trajectory goal); times: (K,) its points' times [s];
        positions: (K, n) [rad].
        status: ``"rejected"``, ``"executing"``, ``"succeeded"``, ``"canceled"``, ``"aborted"``.
        reason: why it was rejected or aborted; ended_at: when it ended (or None).
        args: the goal as sent (JSON).
        accepted_at: when its goal handle existed (None: never accepted).
        cancels_dropped: cancels that came before the goal handle and were dropped (like rosbridge 2.1).
        answered: whether the client got an ``action_result`` (like rosbridge 2.1, a rejected goal gets none).
        start: (n,) [rad] the joint state the robot reported when the goal arrived.
    """

    id: str
    action: str
    received_at: float
    joint_names: tuple[str, ...] = ()
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    status: str = "executing"
    reason: str = ""
    cancel_received_at: float | None = None
    ended_at: float | None = None
    args: Any = None
    accepted_at: float | None = None
    cancels_dropped: int = 0
    answered: bool = True
    start: np.ndarray = field(default_factory=lambda: np.zeros(0))


class _Rejected(Exception):
    """A goal the controller refuses; the message says why."""


class _Goal:
    """A goal being played: its record, the client it answers, the playback task."""

    def __init__(self, record: GoalRecord, conn: Any, duration: float):
        self.record = record
        self.conn = conn
        self.duration = duration
        self.started = time.monotonic()
        self.task: asyncio.Task | None = None


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _seconds(duration: Any) -> float:
    """A ``builtin_interfaces/Duration`` (``sec``/``nanosec``, or ROS 1's ``secs``/``nsecs``) [s]."""
    if not isinstance(duration, dict):
        raise _Rejected(f"time_from_start must be a Duration {{sec, nanosec}}, got {duration!r}")
    sec = duration.get("sec", duration.get("secs", 0))
    nanosec = duration.get("nanosec", duration.get("nsecs", 0))
    return float(sec) + float(nanosec) * 1e-9


def _stamp() -> dict[str, int]:
    now = time.time()
    return {"sec": int(now), "nanosec": int((now % 1.0) * 1e9)}


class FakeRobot:
    """The fake robot around ``chain`` (a :class:`~empc_core.robots.KinematicChain`), its arm at
    ``home`` (n,) [rad]; serve it with :meth:`start` (a thread of its own) or :meth:`serve`.

    Attributes:
        goals: every goal received, in order (:class:`GoalRecord`).
        heartbeats: receipt times (monotonic [s]) of the last 100 000 heartbeats.
        positions: the arm's joint positions now (n,) [rad].
        fault, estop: whether an internal fault or the e-stop is active.
        log: ``(monotonic time, what happened)`` lines.
        on_note: called with every line as it is logged (the command prints them), or None.
    """

    def __init__(self, chain: Any, home: Any = None, options: FakeRobotOptions | None = None):
        self.options = options or FakeRobotOptions()
        if not _is_loopback(self.options.host):
            raise EmpcError(f"fake robot: host {self.options.host!r} is not a loopback address; it is a rehearsal "
                            "tool without access control and binds 127.0.0.1 (or another 127.x.x.x, ::1) only")
        self.chain = chain
        self.joint_names = tuple(chain.joint_names)
        n = len(self.joint_names)
        q = np.zeros(n) if home is None else np.asarray(home, dtype=float)
        if q.shape != (n,) or not np.all(np.isfinite(q)) or not chain.within_limits(q):
            raise EmpcError(f"fake robot: home must be {n} finite joint positions [rad] within the limits of "
                            f"{', '.join(self.joint_names)}; got {home!r}")
        self.positions = q.copy()
        #: The trajectory controller's command (n,) [rad]: what the hardware sends the actuators
        #: while it is not in fault (ros2_kortex's ``write()``): the goal's point of the moment
        #: while one plays, its last point after it succeeded (ros2_controllers'
        #: ``set_success_trajectory_point``), the arm's measured position after a cancel or an
        #: abort (``set_hold_position``).
        self.command = q.copy()
        #: ``(monotonic time, from (n,), to (n,))`` of every move of the arm to :attr:`command`
        #: when a fault was cleared with the arm away from it (:meth:`clear_fault`).
        self.jumps: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.goals: list[GoalRecord] = []
        self.heartbeats: deque[float] = deque(maxlen=100_000)
        self.fault = False
        self.estop = False
        self.log: list[tuple[float, str]] = []
        self.on_note: Any = None
        self.port: int | None = None
        self._conns: set[Any] = set()
        self._silent: set[Any] = set()
        self._subs: dict[str, set[Any]] = {}
        self._sub_options: dict[tuple[str, Any], dict[str, Any]] = {}
        self._internal_subs: dict[str, dict[str, str]] = {}
        self._advertised: dict[str, str] = {}
        self.status_sent: list[dict[str, Any]] = []
        self._down_until = 0.0
        self._goal: _Goal | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: Any = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._stopping: asyncio.Event | None = None
        self._lock = threading.Lock()
        self.watchdog = FakeWatchdog(self)

    @property
    def kortex(self) -> bool:
        """Whether the fake robot behaves like ros2_kortex behind rosbridge 2.1 (``like: kortex``)."""
        return self.options.like == "kortex"

    def reading(self) -> np.ndarray:
        """The joint positions (n,) [rad] the robot reports: like kortex, wrapped to [−π, π]
        (every joint, as ``hardware_interface.cpp`` ``read()`` does)."""
        return wrap_to_pi(self.positions) if self.kortex else self.positions.copy()

    # -- the ROS graph as rosapi sees it -------------------------------------------------------

    def add_internal_subscriber(self, topic: str, node_name: str, msg_type: str | None = None) -> None:
        """Register a node of the robot's own (e.g. the watchdog, ``/empc_watchdog``) as a
        subscriber of ``topic`` (of ``msg_type``, default the topic's): ``/rosapi/subscribers``
        lists it, and ``/rosapi/topics`` lists the topic while anyone subscribes to it."""
        self._internal_subs.setdefault(topic, {})[node_name] = msg_type or self._topic_type(topic) or ""

    def remove_internal_subscriber(self, topic: str, node_name: str) -> None:
        """Undo :meth:`add_internal_subscriber` (the node went away)."""
        self._internal_subs.get(topic, {}).pop(node_name, None)

    def _own_topics(self) -> dict[str, str]:
        """The topics the robot's own nodes publish, with their types."""
        o, parts = self.options, self.options.without
        topics = {"/rosout": "rcl_interfaces/msg/Log", "/parameter_events": "rcl_interfaces/msg/ParameterEvent"}
        if "joint_states" not in parts:
            topics[o.joint_states_topic] = "sensor_msgs/msg/JointState"
        if o.fault_topic and "fault_topic" not in parts:
            topics[o.fault_topic] = o.fault_topic_type
        if o.estop_topic:
            topics[o.estop_topic] = "std_msgs/msg/Bool"
        return topics

    def _topic_type(self, topic: str) -> str | None:
        own = self._own_topics()
        if topic in own:
            return own[topic]
        if topic in self._advertised:
            return self._advertised[topic]
        types = [t for t in self._internal_subs.get(topic, {}).values() if t]
        return types[0] if types else self._client_subscribed().get(topic)

    def _client_subscribed(self) -> dict[str, str]:
        """The topics clients subscribe to, with the type each subscription gave: rosbridge's
        subscription (``internal/subscribers.py``) makes one with that type even when nothing
        publishes the topic, and the graph then holds it."""
        topics: dict[str, str] = {}
        for (topic, conn), sub in self._sub_options.items():
            if conn in self._subs.get(topic, ()) and sub.get("type"):
                topics.setdefault(topic, str(sub["type"]))
        return topics

    def graph_topics(self) -> dict[str, str]:
        """Every topic in the graph (published, advertised through the bridge, subscribed by a
        node of the robot's or by a client through the bridge) with its type, as
        ``/rosapi/topics`` lists them (``proxy.py`` ``get_topics_and_types``: publishers and
        subscribers alike)."""
        topics = dict(self._own_topics())
        topics.update({t: k for t, k in self._advertised.items() if t not in topics})
        for topic, nodes in self._internal_subs.items():
            if nodes and topic not in topics:
                topics[topic] = next((k for k in nodes.values() if k), "")
        topics.update({t: k for t, k in self._client_subscribed().items() if t not in topics})
        return topics

    def _own_publishers(self) -> dict[str, str]:
        """The node publishing each of the robot's own topics (ros2_control names a controller's
        node after the controller: picknik_reset_fault_controller's ``~/internal_fault`` is
        ``/fault_controller/internal_fault``)."""
        o = self.options
        nodes = {o.joint_states_topic: "/joint_state_broadcaster"}
        if o.fault_topic:
            nodes[o.fault_topic] = o.fault_topic.rsplit("/", 1)[0] or "/fault_controller"
        if o.estop_topic:
            nodes[o.estop_topic] = "/estop_monitor"
        return nodes

    def publishers(self, topic: str) -> list[str]:
        """The node names publishing ``topic``, as ``/rosapi/publishers`` lists them: the robot's
        own nodes for its topics (``/rosout`` and ``/parameter_events``: every node's), and
        rosbridge's for a topic a client advertised through it; none for a topic only
        subscribed to."""
        own = self._own_topics()
        nodes: set[str] = set()
        if topic in ("/rosout", "/parameter_events"):
            nodes = {n for t, n in self._own_publishers().items() if t in own}
            nodes |= {n for subs in self._internal_subs.values() for n in subs} | {ROSBRIDGE_NODE, "/rosapi"}
        elif topic in own:
            nodes.add(self._own_publishers().get(topic, "/robot"))
        if topic in self._advertised:
            nodes.add(ROSBRIDGE_NODE)
        return sorted(nodes)

    def subscribers(self, topic: str) -> list[str]:
        """The node names subscribing to ``topic``, as ``/rosapi/subscribers`` lists them: the
        robot's own (:meth:`add_internal_subscriber`) and rosbridge's, while a client subscribes."""
        nodes = sorted(self._internal_subs.get(topic, {}))
        if self._subs.get(topic):
            nodes.append(ROSBRIDGE_NODE)
        return nodes

    def action_servers(self) -> list[str]:
        """The action servers ``/rosapi/action_servers`` lists."""
        o = self.options
        servers = [] if "trajectory_action" in o.without else [o.trajectory_action]
        return sorted(servers + list(o.skills))

    def _rosapi(self, service: str, args: Any) -> tuple[bool, Any]:
        """A rosapi service's answer (rosapi_msgs/srv/*, rosbridge_suite 2.1): (result, values)."""
        args = args if isinstance(args, dict) else {}
        topics = self.graph_topics()
        if service == "/rosapi/topics":
            return True, {"topics": list(topics), "types": list(topics.values())}
        if service == "/rosapi/topic_type":
            return True, {"type": topics.get(str(args.get("topic", "")), "")}
        if service == "/rosapi/subscribers":
            return True, {"subscribers": self.subscribers(str(args.get("topic", "")))}
        if service == "/rosapi/publishers":
            return True, {"publishers": self.publishers(str(args.get("topic", "")))}
        if service == "/rosapi/action_servers":
            return True, {"action_servers": self.action_servers()}
        if service == "/rosapi/get_ros_version":
            return True, {"version": 2, "distro": self.options.distro}
        return False, f"Service {service} does not exist"

    # -- serving ---------------------------------------------------------------------------

    @property
    def url(self) -> str:
        return f"ws://{self.options.host}:{self.port}"

    def start(self) -> str:
        """Serve in a thread of its own; the address (``ws://127.0.0.1:PORT``)."""
        if self._thread is None:
            self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), name="empc-fake-robot",
                                            daemon=True)
            self._thread.start()
            if not self._ready.wait(10) or self.port is None:
                raise EmpcError(f"fake robot: could not serve on {self.options.host}:{self.options.port}")
        return self.url

    def serve(self, on_ready: Any = None) -> None:
        """Serve in this thread until :meth:`stop` (or Ctrl-C); ``on_ready(url)`` once bound."""
        self._on_ready = on_ready
        asyncio.run(self._main())

    def stop(self) -> None:
        """Stop serving (the goal in progress ends where the arm is)."""
        loop, stopping = self._loop, self._stopping
        if loop is not None and stopping is not None and not loop.is_closed():
            loop.call_soon_threadsafe(stopping.set)
        if self._thread is not None:
            self._thread.join(5)

    async def _main(self) -> None:
        from websockets.asyncio.server import serve

        self._loop = asyncio.get_running_loop()
        self._stopping = asyncio.Event()
        try:
            server = await serve(self._handle, self.options.host, self.options.port,
                                 process_request=self._admit, max_size=2**24)
        except OSError as exc:
            self._ready.set()
            raise EmpcError(f"fake robot: cannot listen on {self.options.host}:{self.options.port}: "
                            f"{exc.strerror}") from None
        self._server = server
        self.port = server.sockets[0].getsockname()[1]
        self.watchdog.announce()  # (in the graph before anyone is told the robot serves)
        self._note(f"serving the rosbridge protocol on {self.url}")
        self._ready.set()
        on_ready = getattr(self, "_on_ready", None)
        if on_ready is not None:
            on_ready(self.url)
        publisher = asyncio.create_task(self._publish_states())
        watchdog = asyncio.create_task(self.watchdog.run())
        try:
            await self._stopping.wait()
        finally:
            publisher.cancel()
            watchdog.cancel()
            if self._goal is not None:
                self._end_goal("aborted", "the fake robot stopped serving")
            server.close()
            await server.wait_closed()

    def _admit(self, connection: Any, request: Any) -> Any:
        if time.monotonic() < self._down_until:
            return connection.respond(HTTPStatus.SERVICE_UNAVAILABLE, "the link is down (a rehearsed drop)\n")
        return None

    async def _handle(self, conn: Any) -> None:
        self._conns.add(conn)
        self._note("a client connected")
        try:
            async for text in conn:
                if conn in self._silent:
                    continue
                try:
                    message = json.loads(text)
                except (TypeError, ValueError):
                    self._note(f"ignored a message that is not JSON: {str(text)[:80]!r}")
                    continue
                if isinstance(message, dict):
                    await self._dispatch(conn, message)
        except Exception as exc:  # a connection closed mid-message
            self._note(f"a connection ended: {type(exc).__name__}")
        finally:
            self._conns.discard(conn)
            self._silent.discard(conn)
            for subscribers in self._subs.values():
                subscribers.discard(conn)
            for key in [k for k in self._sub_options if k[1] is conn]:
                del self._sub_options[key]
            self._note("a client disconnected")

    async def _dispatch(self, conn: Any, m: dict[str, Any]) -> None:
        op, o = m.get("op"), self.options
        if op == "cancel_action_goal":
            self._on_cancel(m)
        elif op == "publish":
            if m.get("topic") == o.heartbeat_topic:
                self.heartbeats.append(time.monotonic())
        elif op == "subscribe":
            await self._on_subscribe(conn, m)
        elif op == "unsubscribe":
            topic = str(m.get("topic"))
            self._subs.get(topic, set()).discard(conn)
            self._sub_options.pop((topic, conn), None)
        elif op == "send_action_goal":
            await self._new_goal(conn, m)
        elif op == "advertise":
            self._advertised[str(m.get("topic"))] = str(m.get("type", ""))
        elif op in ("unadvertise", "advertise_service", "unadvertise_service"):
            pass
        elif op == "call_service":
            service = str(m.get("service"))
            if service.startswith("/rosapi/") and "rosapi" not in o.without:
                result, values = self._rosapi(service, m.get("args"))
            else:
                result, values = False, f"the fake robot offers no service {service!r}"
            await self._send(conn, {"op": "service_response", "id": m.get("id"), "service": service,
                                    "values": values, "result": result})
        else:
            self._note(f"ignored op {op!r}")

    def _on_cancel(self, m: dict[str, Any]) -> None:
        """A ``cancel_action_goal``. Like rosbridge 2.1 (issue #1013), a cancel that comes before
        the goal handle exists is dropped; ``without: [cancel]`` ignores every cancel."""
        received = time.monotonic()
        record = next((r for r in reversed(self.goals) if r.id == m.get("id")), None)
        if record is not None and record.cancel_received_at is None:
            record.cancel_received_at = received
        if "cancel" in self.options.without:
            self._note(f"ignored the cancel of goal {m.get('id')} (started without cancel)")
            return
        goal = self._goal
        if goal is not None and goal.record.id == m.get("id"):
            self._end_goal("canceled", "canceled by the client")
        elif record is not None and record.accepted_at is None and record.status == "executing":
            record.cancels_dropped += 1
            self._note(f"dropped a cancel of goal {record.id}: it came before the goal handle (rosbridge 2.1)")

    async def _on_subscribe(self, conn: Any, m: dict[str, Any]) -> None:
        """A ``subscribe``: with its ``throttle_rate`` [ms] and ``queue_length``; a type that is
        not the topic's is a type conflict: no subscription (and, with ``status_messages``, a
        ``status`` message saying so)."""
        o = self.options
        topic, wanted = str(m.get("topic")), m.get("type")
        actual = self._topic_type(topic)
        if wanted and actual and wanted != actual:
            text = (f"subscribe: Tried to register topic {topic} with type {wanted} but it is already established "
                    f"with type {actual}")
            self._note(text)
            if o.status_messages:
                status = {"op": "status", "level": "error", "msg": text, **({"id": m["id"]} if "id" in m else {})}
                self.status_sent.append(status)
                await self._send(conn, status)
            return
        self._subs.setdefault(topic, set()).add(conn)
        self._sub_options[(topic, conn)] = {"type": wanted or actual, "throttle_rate": int(m.get("throttle_rate") or 0),
                                            "queue_length": int(m.get("queue_length") or 0), "last": -math.inf}
        if topic == o.fault_topic and not self.kortex:
            await self._send(conn, self._bool(topic, self.fault))
        elif topic == o.estop_topic:
            await self._send(conn, self._bool(topic, self.estop))

    def subscription(self, topic: str) -> list[dict[str, Any]]:
        """The options of every client subscription to ``topic`` (type, throttle_rate, queue_length)."""
        return [dict(v) for (t, _), v in self._sub_options.items() if t == topic]

    # -- goals -----------------------------------------------------------------------------

    async def _new_goal(self, conn: Any, m: dict[str, Any]) -> None:
        o = self.options
        action, goal_id = str(m.get("action")), str(m.get("id"))
        record = GoalRecord(goal_id, action, time.monotonic(), args=m.get("args"), start=self.reading())
        self.goals.append(record)
        try:
            if action not in self.action_servers():
                raise _Rejected(f"no action server {action!r} (the fake robot offers "
                                + ", ".join(repr(a) for a in self.action_servers()) + ")")
            if action == o.trajectory_action:
                duration = self._check_trajectory(record, m)
            else:
                duration = o.skills[action].duration_s / o.speed
            self._check_ready(action)
        except _Rejected as exc:
            record.status, record.reason, record.ended_at = "rejected", str(exc), time.monotonic()
            if self.kortex:  # rosbridge 2.1 never answers a rejected goal nor one to a missing server (#1139)
                record.answered = False
                self._note(f"refused goal {goal_id}: {exc} (no reply, as rosbridge 2.1)")
                return
            self._note(f"refused goal {goal_id}: {exc}")
            await self._send(conn, {"op": "action_result", "id": goal_id, "action": action,
                                    "values": f"goal rejected: {exc}", "status": GOAL_STATUS["unknown"],
                                    "result": False})
            return
        if self.kortex and o.accept_delay_s > 0:
            asyncio.get_running_loop().call_later(o.accept_delay_s, self._accept, record, conn, duration)
        else:
            self._accept(record, conn, duration)

    def _accept(self, record: GoalRecord, conn: Any, duration: float) -> None:
        """The goal handle exists: the goal plays (loop thread)."""
        if record.status != "executing" or self._loop is None or self._loop.is_closed():
            return
        record.accepted_at = time.monotonic()
        if self._goal is not None:
            self._end_goal("aborted", "preempted by a new goal")
        goal = self._goal = _Goal(record, conn, duration)
        self._note(f"goal {record.id} on {record.action}: {duration:.2f} s")
        goal.task = asyncio.create_task(self._play(goal))

    def _check_ready(self, action: str) -> None:
        if self.fault and not self.kortex:  # (kortex's trajectory controller does not know of the fault)
            raise _Rejected("the robot is in fault; clear the fault first")
        if self.estop:
            raise _Rejected("the e-stop is pressed")
        refusal = self.watchdog.refusal(action)
        if refusal:
            raise _Rejected(refusal)

    def _check_trajectory(self, record: GoalRecord, m: dict[str, Any]) -> float:
        """Validate a FollowJointTrajectory goal against the robot model; its duration [s]."""
        args = m.get("args")
        trajectory = args.get("trajectory") if isinstance(args, dict) else None
        if not isinstance(trajectory, dict):
            raise _Rejected("the goal has no trajectory")
        names = trajectory.get("joint_names")
        if not isinstance(names, list) or sorted(map(str, names)) != sorted(self.joint_names):
            raise _Rejected(f"joint_names {names!r} are not the robot's joints {list(self.joint_names)}")
        points = trajectory.get("points")
        if not isinstance(points, list) or not points:
            raise _Rejected("the trajectory has no points")
        order = [list(map(str, names)).index(n) for n in self.joint_names]
        try:
            times = np.array([_seconds(p.get("time_from_start")) for p in points])
            positions = np.array([[float(p["positions"][i]) for i in order] for p in points])
        except (KeyError, IndexError, TypeError, ValueError, AttributeError):
            raise _Rejected(f"every point needs {len(names)} positions and a time_from_start") from None
        if not np.all(np.isfinite(positions)) or not np.all(np.isfinite(times)):
            raise _Rejected("the trajectory holds a value that is not finite")
        if times[0] < 0 or np.any(np.diff(times) <= 0):
            raise _Rejected("time_from_start must increase strictly from >= 0")
        all_times = np.concatenate([[0.0], times])
        all_positions = np.vstack([self.reading(), positions])  # (kortex: from the wrapped reading, as the JTC)
        dt = np.diff(all_times)
        if dt[0] == 0.0:  # the first point at t = 0 must be where the arm is
            if np.max(np.abs(all_positions[1] - all_positions[0])) > 1e-3:
                raise _Rejected("the first point is at time 0 but not where the arm is")
            dt, all_positions = dt[1:], all_positions[1:]
        if not self.kortex:  # (ros2_controllers' validate_trajectory_msg checks neither: like kortex, played as sent)
            self._refuse_beyond_limits(positions, all_positions, dt, len(points))
        record.joint_names, record.times, record.positions = tuple(map(str, names)), times, positions
        return float(times[-1]) / self.options.speed

    def _refuse_beyond_limits(self, positions: np.ndarray, path: np.ndarray, dt: np.ndarray, points: int) -> None:
        """``like: plain``: refuse a goal whose ``positions`` (K, n) [rad] leave the joints' limits,
        or that moves a joint along ``path`` (from where the arm is, (K+1, n) or (K, n)) in steps
        of ``dt`` [s] faster than ``max_speed_factor`` times its velocity limit."""
        chain = self.chain
        low, high = np.asarray(chain.lower), np.asarray(chain.upper)
        outside = np.flatnonzero(np.any((positions < low - 1e-6) | (positions > high + 1e-6), axis=0))
        if outside.size:
            raise _Rejected(f"{self.joint_names[outside[0]]} leaves its position limits")
        speeds = np.abs(np.diff(path, axis=0)) / dt[:, None]
        limit = np.asarray(chain.velocity_limits) * self.options.max_speed_factor
        worst = np.unravel_index(int(np.argmax(speeds / limit)), speeds.shape)
        if speeds[worst] > limit[worst[1]]:
            where = "from where the arm is to the first point" if worst[0] == 0 and dt.size == points else \
                f"between points {worst[0]} and {worst[0] + 1}"
            raise _Rejected(f"{self.joint_names[worst[1]]} would move at {speeds[worst]:.2f} rad/s {where}; its "
                            f"limit is {limit[worst[1]] / self.options.max_speed_factor:.2f} rad/s")

    async def _play(self, goal: _Goal) -> None:
        o = self.options
        record = goal.record
        start_q = self.reading()  # the controller starts from the joint state (kortex's: wrapped)
        knots_t = np.concatenate([[0.0], record.times / o.speed]) if record.times.size else None
        knots_q = np.vstack([start_q, record.positions]) if knots_t is not None else None
        period = 1.0 / o.feedback_hz
        next_feedback = 0.0
        while self._goal is goal:
            elapsed = time.monotonic() - goal.started
            if knots_t is not None:
                self.command = np.array([np.interp(elapsed, knots_t, knots_q[:, j]) for j in range(knots_q.shape[1])])
                if not (self.kortex and self.fault):  # faulted, kortex sends no commands: the arm stays
                    self.positions = self.command.copy()
            if elapsed >= goal.duration:
                self._end_goal("succeeded", "")
                return
            if elapsed >= next_feedback:
                next_feedback = elapsed + period
                await self._feedback(goal, elapsed)
            await asyncio.sleep(min(1.0 / o.state_hz, max(0.0, goal.duration - elapsed)))

    async def _feedback(self, goal: _Goal, elapsed: float) -> None:
        record = goal.record
        if record.action == self.options.trajectory_action:
            actual = self._point(self.reading(), elapsed * self.options.speed)
            values = {"header": {"stamp": _stamp(), "frame_id": ""}, "joint_names": list(self.joint_names),
                      "desired": actual, "actual": actual,
                      "error": self._point(np.zeros(len(self.joint_names)), 0.0)}
        else:
            values = {"progress": min(1.0, elapsed / goal.duration)}
        await self._send(goal.conn, {"op": "action_feedback", "id": record.id, "action": record.action,
                                     "values": values})

    @staticmethod
    def _point(q: np.ndarray, t: float) -> dict[str, Any]:
        return {"positions": [float(x) for x in q], "velocities": [], "accelerations": [], "effort": [],
                "time_from_start": {"sec": int(t), "nanosec": int((t % 1.0) * 1e9)}}

    def _end_goal(self, status: str, reason: str) -> None:
        """End the goal in progress (loop thread): the arm stays where it is; answer the client."""
        goal = self._goal
        if goal is None:
            return
        self._goal = None
        record = goal.record
        record.status, record.reason, record.ended_at = status, reason, time.monotonic()
        if status == "succeeded" and record.positions.size:
            # (the controller goes on commanding the goal's last point, wherever the arm is)
            self.command = np.array(record.positions[-1], dtype=float)
        else:  # canceled or aborted: the controller holds the arm where it is measured
            self.command = self.positions.copy()
        if goal.task is not None and goal.task is not asyncio.current_task():
            goal.task.cancel()
        self._note(f"goal {record.id} {status}" + (f": {reason}" if reason else ""))
        if record.action == self.options.trajectory_action:
            codes = {"succeeded": 0, "canceled": 0, "aborted": -4}
            values = {"error_code": codes[status], "error_string": reason}
        else:
            values = dict(self.options.skills[record.action].result) if status == "succeeded" else {}
        message = {"op": "action_result", "id": record.id, "action": record.action, "values": values,
                   "status": GOAL_STATUS[status], "result": True}
        asyncio.ensure_future(self._send(goal.conn, message))

    # -- topics ----------------------------------------------------------------------------

    async def _publish_states(self) -> None:
        """Joint states at ``state_hz`` (joint_state_broadcaster at the controller's rate) and,
        like kortex, the fault state as often (picknik_reset_fault_controller publishes it every
        update); each subscription gets them at most once per its ``throttle_rate``."""
        o = self.options
        period = 1.0 / o.state_hz
        due = time.monotonic()
        while True:
            if "joint_states" not in o.without and self._subs.get(o.joint_states_topic):
                msg = {"op": "publish", "topic": o.joint_states_topic,
                       "msg": {"header": {"stamp": _stamp(), "frame_id": ""}, "name": list(self.joint_names),
                               "position": [float(x) for x in self.reading()], "velocity": [], "effort": []}}
                await self._publish(o.joint_states_topic, msg)
            if self.kortex and o.fault_topic and "fault_topic" not in o.without and self._subs.get(o.fault_topic):
                await self._publish(o.fault_topic, self._bool(o.fault_topic, self.fault))
            due += period
            now = time.monotonic()
            due = max(due, now - period)
            await asyncio.sleep(max(0.0, due - now))

    async def _publish(self, topic: str, msg: dict[str, Any]) -> None:
        """``msg`` to every subscriber of ``topic`` whose ``throttle_rate`` [ms] allows it now."""
        now = time.monotonic()
        for conn in list(self._subs.get(topic, ())):
            options = self._sub_options.get((topic, conn))
            if options is not None:
                if (now - options["last"]) * 1e3 < options["throttle_rate"]:
                    continue
                options["last"] = now
            await self._send(conn, msg)

    def publish(self, topic: str, msg: dict[str, Any]) -> None:
        """Publish ``msg`` on ``topic`` to whoever subscribed, from any thread: a fake sensor
        beside the arm (e.g. :class:`empc_core.perception.fake_camera_node.FakeCameraPublisher`).
        Nothing happens when the fake robot is not serving."""
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        message = {"op": "publish", "topic": topic, "msg": msg}

        async def send() -> None:
            for conn in list(self._subs.get(topic, ())):
                await self._send(conn, message)

        asyncio.run_coroutine_threadsafe(send(), loop)

    def _bool(self, topic: str, value: bool) -> dict[str, Any]:
        return {"op": "publish", "topic": topic, "msg": {"data": bool(value)}}

    async def _send(self, conn: Any, message: dict[str, Any]) -> None:
        if conn in self._silent or conn not in self._conns:
            return
        try:
            await conn.send(json.dumps(message))
        except Exception:  # the client is gone; its handler cleans up
            pass

    async def _announce(self, topic: str | None, value: bool) -> None:
        if topic is None or (topic == self.options.fault_topic and ("fault_topic" in self.options.without
                                                                     or self.kortex)):
            return  # (like kortex, the fault topic is published every update by _publish_states, in order)
        for conn in list(self._subs.get(topic, ())):
            await self._send(conn, self._bool(topic, value))

    def _note(self, text: str) -> None:
        self.log.append((time.monotonic(), text))
        log.info("fake robot: %s", text)
        if self.on_note is not None:
            self.on_note(text)

    # -- what goes wrong (any thread) -------------------------------------------------------

    def _call(self, fn: Any) -> None:
        loop = self._loop
        if loop is None or loop.is_closed():
            raise EmpcError("fake robot: not serving")
        done = threading.Event()

        def run() -> None:
            try:
                result = fn()
                if asyncio.iscoroutine(result):
                    asyncio.ensure_future(result).add_done_callback(lambda _: done.set())
                    return
            except Exception:
                log.exception("fake robot: a rehearsed event failed")
            done.set()

        loop.call_soon_threadsafe(run)
        done.wait(5)

    def inject_fault(self) -> None:
        """An internal fault: the arm stops and the fault topic says ``true`` until
        :meth:`clear_fault`. Like kortex, the trajectory controller does not know: the goal in
        progress runs out its time and reports success, and new goals are accepted (and do not
        move the arm); plain, the goal aborts and new ones are refused."""

        async def fault() -> None:
            self.fault = True
            self._note("internal fault")
            if not self.kortex:
                self._end_goal("aborted", "internal fault")
            await self._announce(self.options.fault_topic, True)

        self._call(fault)

    def clear_fault(self) -> None:
        """The fault reset (ros2_kortex's ``reset_fault``: ``ClearFaults``, then low-level
        servoing again): the hardware sends the trajectory controller's :attr:`command` to the
        actuators at once. An arm that a fault stopped short of a goal the controller then
        reported succeeded moves to that goal's last point, at the actuators' speed (recorded in
        :attr:`jumps`); after a cancel the command is where the arm is, and nothing moves."""

        async def clear() -> None:
            self.fault = False
            # (kortex sends every command wrapped to one turn: a whole turn apart is the same angle)
            delta = wrap_to_pi(self.command - self.positions)
            away = float(np.max(np.abs(delta))) if delta.size else 0.0
            if away > 1e-9:
                moved = self.positions + delta
                self.jumps.append((time.monotonic(), self.positions.copy(), moved))
                self._note(f"fault cleared: the arm moved {away:.3f} rad at once, to the trajectory controller's "
                           "command (a goal it reported succeeded while the arm was stopped)")
                self.positions = moved
            else:
                self._note("fault cleared")
            await self._announce(self.options.fault_topic, False)

        self._call(clear)

    def press_estop(self, pressed: bool = True) -> None:
        """The e-stop pressed (the goal in progress aborts, goals are refused) or released."""

        async def estop() -> None:
            self.estop = pressed
            self._note("e-stop " + ("pressed" if pressed else "released"))
            if pressed:
                self._end_goal("aborted", "e-stop pressed")
            await self._announce(self.options.estop_topic, pressed)

        self._call(estop)

    def drop(self, mode: str = "close", down_s: float = 2.0) -> None:
        """Lose the link to every client: ``"close"`` cuts the connections at once (no closing
        handshake); ``"silent"`` stops reading and answering them, without closing, until the
        client gives up (a link that stops forwarding). New connections are refused for
        ``down_s`` [s]. The goal in progress goes on, as rosbridge does not cancel it: only the
        watchdog stops the arm."""
        if mode not in ("close", "silent"):
            raise ValueError(f"mode must be 'close' or 'silent', got {mode!r}")

        def cut() -> None:
            self._down_until = time.monotonic() + down_s
            self._note(f"link dropped ({mode}) for {down_s} s")
            for conn in list(self._conns):
                if mode == "close":
                    conn.transport.abort()
                else:
                    self._silent.add(conn)
                    conn.transport.pause_reading()
            if mode == "silent":  # a link that never comes back for those connections: let them go
                asyncio.get_running_loop().call_later(down_s, self._abort_silent)

        self._call(cut)

    def _abort_silent(self) -> None:
        for conn in list(self._silent):
            conn.transport.abort()
