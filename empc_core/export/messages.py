"""From logged events to timed messages, one format-neutral stream per session.

:class:`SessionConverter` takes one session's events in log order, one at a time (the live
recorder feeds it each line as the log writes it, an export the lines read back: the same
messages either way) and returns the messages each event gives:

========================  ===========  ==========================================================
topic                     kind         from
========================  ===========  ==========================================================
``/events/<event>``       event        every event as logged, with its ``session`` (from 1)
``/engagement``           engagement   ``step_end``: g_t, g_des, the estimator's mean, sd, interval
``/workload``             workload     ``step_end``: w_t, tau_w
``/arm/joint_states``     joint_state  ``session_start``'s ``robot_home``; every knot of an
                                       ``attempt``'s ``info["trajectory"]`` (positions [rad])
``/tf``                   transforms   the arm's link frames at each of those joint positions (the
                                       robot ``session_start`` names, by forward kinematics;
                                       translations to 0.1 µm, quaternions to 1e-8)
``/arm/clock``            event        each ``attempt`` with a trajectory: which clock laid its knots
                                       (``log`` or ``model``) and by how much it was shifted [s]
``/arm/measured``         joint_state  ``arm_measured``: the joint states a driver measured (the
                                       real arm), at their wall-clock times
``/query/image``          image        a ``picture`` event (``which: image``): the picture asked on
``/query/context``        image        a ``picture`` event (``which: context``)
``/answer/marks``         image        an ``answer`` with drawn points: the marks on the picture
                                       (on a blank surface of its size when the log has no picture)
``/camera/image``         image        a ``camera_frame`` event: the camera frame a decision used
                                       (JPEG), at the frame's own stamp, in its optical frame
========================  ===========  ==========================================================

Times are the events' wall-clock ``logged_at`` [s since the epoch] in integer nanoseconds. A
trajectory's knots are timed from the start of its motion (the ``motion`` event of the same
step and attempt; without one, the attempt's end minus the trajectory's duration): the **log
clock**. A run that was not played in real time (headless: each motion is logged milliseconds
after the one before, whatever its planned duration) is laid out on the **model clock** instead:
a motion that would start before the one before it ended starts 1 ms after it, so that every
channel's times only go forward; ``/arm/clock`` says which clock each motion used. The
measured joint states of ``arm_measured`` keep their own times, and a sample older than the one
before it on ``/arm/measured`` is left out; so is a camera frame on ``/camera/image`` not
newer than the one before it (the same frame used by two decisions is logged once).
"""

from __future__ import annotations

import base64
import io
from dataclasses import dataclass
from typing import Any, Callable, NamedTuple

import numpy as np

from ..events import (ANSWER, ARM_CLOCK, ARM_MEASURED, ATTEMPT, CAMERA_FRAME, MOTION, PICTURE, QUERY, SESSION_START,
                      STEP_END, event_topic)
from ..logged import Trajectory

__all__ = ["Message", "JointSample", "Transform", "ImageData", "SessionConverter", "to_ns", "KINDS"]

KINDS = ("event", "engagement", "workload", "joint_state", "transforms", "image")

#: the camera frames' topic, as ``camera_frame`` declares it (:mod:`empc_core.events`)
(CAMERA_IMAGE,) = CAMERA_FRAME.channels


def to_ns(seconds: float) -> int:
    """Wall-clock seconds (the log keeps milliseconds) as integer nanoseconds."""
    return int(round(float(seconds) * 1e3)) * 1_000_000


@dataclass(frozen=True)
class Message:
    """One timed message: ``topic``, ``kind`` (one of :data:`KINDS`), ``time_ns`` [ns since the
    epoch] and its ``data`` (a dict for event, engagement and workload; :class:`JointSample`,
    a tuple of :class:`Transform` or :class:`ImageData` for the others)."""

    topic: str
    kind: str
    time_ns: int
    data: Any


@dataclass(frozen=True)
class JointSample:
    """Joint ``names`` and ``positions`` [rad], both of length n."""

    names: tuple[str, ...]
    positions: tuple[float, ...]


class Transform(NamedTuple):
    """``child`` in ``parent``'s frame: ``translation`` (3,) [m] and ``rotation`` (x, y, z, w)."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


@dataclass(frozen=True)
class ImageData:
    """A compressed picture: ``format`` (``png`` or ``jpeg``), its bytes, ``frame_id`` (which
    question it belongs to, e.g. ``query_3``; for a camera frame its optical frame)."""

    format: str
    data: bytes
    frame_id: str


def _robot_or_none(name: str) -> Any:
    from ..plugins import load_robot

    try:
        return load_robot(name)
    except Exception:  # an uninstalled plugin or a renamed robot: joint positions without frames
        return None


class SessionConverter:
    """The messages of one session's events (see the module's table).

    Args:
        session: the session's place in its log, from 1; every JSON message carries it.
        robot_loader: ``name → KinematicChain or None`` for the ``/tf`` frames (default: the
            registered robots; ``None`` when the name is unknown).
        warn: told once of what cannot be drawn (an unknown robot, a trajectory of another
            number of joints than the robot has).
    """

    def __init__(self, session: int, robot_loader: Callable[[str], Any] | None = None,
                 warn: Callable[[str], None] | None = None):
        self.session = int(session)
        self.run_id = ""
        self._robot_loader = robot_loader or _robot_or_none
        self._warn = warn or (lambda text: None)
        self._chain: Any = None
        self._joint_names: tuple[str, ...] | None = None
        self._motion_ns: dict[tuple[int, int], int] = {}
        self._arm_free_ns = -1  # when the last laid-out motion ends [ns]: the next starts after it
        self._measured_ns = -1
        self._camera_ns = -1
        self._queries: dict[int, dict[str, Any]] = {}
        self._pictures: dict[int, bytes] = {}
        self._warned: set[str] = set()

    def feed(self, event: dict[str, Any]) -> list[Message]:
        """The messages of ``event`` (one logged event, with its ``logged_at``)."""
        kind = str(event["event"])
        stamp = to_ns(event["logged_at"])
        self.run_id = str(event.get("run_id", self.run_id))
        out = [Message(event_topic(kind), "event", stamp, {**event, "session": self.session})]
        if kind == SESSION_START.name:
            out += self._start(event, stamp)
        elif kind == STEP_END.name:
            out += self._numbers(event, stamp)
        elif kind == MOTION.name:
            self._motion_ns[(int(event["t"]), int(event["attempt"]))] = stamp
        elif kind == ATTEMPT.name:
            out += self._trajectory(event, stamp)
        elif kind == ARM_MEASURED.name:
            out += self._measured(event)
        elif kind == QUERY.name and "query_id" in event:
            self._queries[int(event["query_id"])] = event
        elif kind == PICTURE.name:
            out += self._picture(event, stamp)
        elif kind == CAMERA_FRAME.name:
            out += self._camera(event)
        elif kind == ANSWER.name:
            out += self._marks(event, stamp)
        return out

    # -- the arm
    def _start(self, event: dict[str, Any], stamp: int) -> list[Message]:
        robot = event.get("robot")
        self._chain = self._robot_loader(str(robot)) if robot else None
        if robot and self._chain is None:
            self._note(f"robot {robot!r} is not installed here: /arm/joint_states without /tf frames")
        self._joint_names = tuple(self._chain.joint_names) if self._chain is not None else None
        home = event.get("robot_home")
        if not isinstance(home, list) or not home:
            return []
        try:
            q = np.asarray(home, dtype=float).reshape(1, -1)
        except (TypeError, ValueError):
            return []
        if not np.all(np.isfinite(q)):
            return []
        return self._joints(q, np.array([stamp], dtype=np.int64))

    def _trajectory(self, event: dict[str, Any], stamp: int) -> list[Message]:
        trajectory = Trajectory.from_info(event.get("info"))
        if trajectory is None:
            return []
        logged = self._motion_ns.get((int(event["t"]), int(event["attempt"])))
        if logged is None:
            logged = stamp - int(round(trajectory.duration * 1e9))
        start = max(logged, self._arm_free_ns + 1_000_000) if self._arm_free_ns >= 0 else logged
        times = start + np.round(trajectory.times * 1e9).astype(np.int64)
        self._arm_free_ns = int(times[-1])
        clock = {"event": ARM_CLOCK.name, "session": self.session, "run_id": self.run_id, "t": int(event["t"]),
                 "attempt": int(event["attempt"]), "clock": "log" if start == logged else "model",
                 "shift_s": round((start - logged) * 1e-9, 3), "logged_at": round(start * 1e-9, 3)}
        return [Message("/arm/clock", "event", start, clock)] + self._joints(trajectory.positions, times)

    def _measured(self, event: dict[str, Any]) -> list[Message]:
        names = tuple(str(n) for n in event.get("joint_names") or ())
        out = []
        for sample in event.get("samples") or ():
            try:
                at, q = float(sample[0]), tuple(float(x) for x in sample[1])
            except (TypeError, ValueError, IndexError):
                continue
            when = to_ns(at)
            if len(q) != len(names) or when <= self._measured_ns:
                continue
            self._measured_ns = when
            out.append(Message("/arm/measured", "joint_state", when, JointSample(names, q)))
        return out

    def _joints(self, positions: np.ndarray, times: np.ndarray) -> list[Message]:
        n = positions.shape[1]
        names = self._joint_names
        chain = self._chain
        if names is None or len(names) != n:
            if names is not None:
                self._note(f"a trajectory has {n} joints and robot {chain!r} has {len(names)}: "
                           "/arm/joint_states names them joint_1 ..., without /tf frames")
            names, chain = tuple(f"joint_{k + 1}" for k in range(n)), None
        out = []
        frames = self._frames(chain, positions) if chain is not None else None
        if frames is not None:  # (K,) tuples of Transform, one per knot
            columns = [[Transform(parent, child, tuple(a), tuple(b))
                        for a, b in zip(np.round(xyz, 7).tolist(), np.round(quat, 8).tolist())]
                       for parent, child, xyz, quat in frames]
            knots = list(zip(*columns))
        for k, (when, q) in enumerate(zip(times.tolist(), positions.tolist())):
            out.append(Message("/arm/joint_states", "joint_state", when, JointSample(names, tuple(q))))
            if frames is not None:
                out.append(Message("/tf", "transforms", when, knots[k]))
        return out

    @staticmethod
    def _frames(chain: Any, positions: np.ndarray) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
        """Each link in the one before it, each extra frame in the tip link: (parent, child,
        (K, 3) translations [m], (K, 4) quaternions x, y, z, w)."""
        from scipy.spatial.transform import Rotation

        poses = chain.fk_all(positions)
        pairs = list(zip(chain.link_names[:-1], chain.link_names[1:]))
        pairs += [(chain.tip_link, name) for name in chain.frame_names]
        out = []
        for parent, child in pairs:
            relative = np.linalg.solve(poses[parent], poses[child])  # inv(T_parent) @ T_child, (K, 4, 4)
            out.append((parent, child, relative[:, :3, 3], Rotation.from_matrix(relative[:, :3, :3]).as_quat()))
        return out

    # -- the numbers
    def _numbers(self, event: dict[str, Any], stamp: int) -> list[Message]:
        head = {"session": self.session, "run_id": self.run_id, "t": int(event["t"])}
        engagement = {**head, "g_t": float(event["engagement"]), "g_des": float(event["g_des"])}
        for key in ("estimate", "estimate_sd", "estimate_lo", "estimate_hi"):
            if isinstance(event.get(key), (int, float)):
                engagement[key] = float(event[key])
        workload = {**head, "w_t": float(event["workload"]), "tau_w": float(event["tau_w"])}
        return [Message("/engagement", "engagement", stamp, engagement),
                Message("/workload", "workload", stamp, workload)]

    # -- the pictures
    def _picture(self, event: dict[str, Any], stamp: int) -> list[Message]:
        try:
            data = base64.b64decode(str(event["data"]), validate=True)
        except (KeyError, ValueError):
            self._note(f"a picture of query {event.get('query_id')} is not base64 data; left out")
            return []
        which = "context" if event.get("which") == "context" else "image"
        query_id = int(event.get("query_id", 0))
        if which == "image":
            self._pictures[query_id] = data
        return [Message(f"/query/{which}", "image", stamp,
                        ImageData(str(event.get("format", "png")), data, f"query_{query_id}"))]

    def _camera(self, event: dict[str, Any]) -> list[Message]:
        try:
            data = base64.b64decode(str(event["data"]), validate=True)
            when = to_ns(float(event["stamp"]))
        except (KeyError, TypeError, ValueError):
            self._note(f"a camera frame of step {event.get('t')} has no stamp or no base64 data; left out")
            return []
        if when <= self._camera_ns:
            return []
        self._camera_ns = when
        return [Message(CAMERA_IMAGE, "image", when,
                        ImageData(str(event.get("format", "jpeg")), data, str(event.get("frame_id") or "camera")))]

    def _marks(self, event: dict[str, Any], stamp: int) -> list[Message]:
        value = event.get("value")
        if not event.get("answered") or not isinstance(value, dict) or not isinstance(value.get("points"), list):
            return []
        from PIL import Image

        from ..pictures.marks import blank_canvas, draw_marks
        from ..pictures.images import png_bytes

        query_id = int(event.get("query_id", 0))
        picture = self._pictures.get(query_id)
        if picture is not None:
            canvas = np.asarray(Image.open(io.BytesIO(picture)).convert("RGB"))
        else:
            size = self._queries.get(query_id, {}).get("image_size")
            canvas = blank_canvas(int(size[1]), int(size[0])) if isinstance(size, list) and len(size) == 2 \
                else blank_canvas()
        try:
            points = [(float(x), float(y)) for x, y in value["points"]]
            angle = value.get("angle")
            drawn = draw_marks(canvas, points, float(angle) if isinstance(angle, (int, float)) else None)
        except (TypeError, ValueError):
            self._note(f"the answer to query {query_id} has points that are not [x, y] pairs; no marks drawn")
            return []
        return [Message("/answer/marks", "image", stamp, ImageData("png", png_bytes(drawn), f"query_{query_id}"))]

    def _note(self, text: str) -> None:
        if text not in self._warned:
            self._warned.add(text)
            self._warn(text)
