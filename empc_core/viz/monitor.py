"""The operator's monitor: an observer that serves the run live in a browser.

``on_event`` runs in the session thread and only queues the event (and, when the operator
paused or slowed the run, waits there). A background thread folds the queued events into a
:class:`~.state.MonitorState` and redraws at most ``rate_hz`` times per second, so bursts of
events are drawn once, never one by one, and drawing never holds up the session.

Shown: step / attempt / skill / confidence / retries; live curves of ``g_t``, ``g_des``,
``w_t`` and ``τ_w`` (the last ``window_steps`` steps) with a marker per query, one series per
query type; the last decision
explained (chosen query, planned sequence, predicted ``g`` and ``w``, each cost term, whether
the task-success constraint forced it); pause / resume and the run speed; and, when the domain
names a robot (its ``robot`` attribute, a registered robot name, with ``robot_home`` joint
positions [rad]), the arm, animated along any ``info["trajectory"]`` an attempt reports, or,
once the run's driver streams joint states (a real arm, or the simulated one moving in real
time), posed from those as they come, with the planned arm beside it (green, no axes) playing
each motion's plan as the driver starts it (:meth:`~empc_core.drivers.Driver.add_motion_listener`).

What the robot sees: when an attempt's observation (which the ``decision`` event carries,
:class:`empc_core.events.Event`) offers a ``sight`` (an :class:`empc_core.perception.Sight`, as
the embodied feeding domain's does with a camera), the
"Camera" folder shows the frame the decision used with the item's mask, the question's crop,
the estimator's passes, mean and spread, and the person's drawn points (:mod:`.sight`), and the
3D scene the camera's frustum with that picture at its pose. The contact points of each motion
(its ``parameters["points_m"]``, or an attempt's ``info["points_m"]``, base frame [m]) are red
spheres in the 3D scene.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .curves import CurveBuffer
from .explain import decision_markdown, metrics_markdown, status_markdown
from .pacing import Pacer
from .server import server_url, start_server
from .state import MonitorState, Trajectory
from ..events import ANSWER, ATTEMPT, CAMERA_FRAME, CONTINUE, DECISION, SIGHT, STEP_END, STOP
from ..run_control import RUN_ENDED

if TYPE_CHECKING:
    import viser

    from ..drivers.base import Driver
    from ..run_control import RunControl
    from ..tablet import TabletResponder
    from .arm import ArmView

__all__ = ["MonitorOptions", "MonitorObserver", "chart_series", "add_scene_object", "drops_line"]

log = logging.getLogger(__name__)

CONTACT_COLOR = (230, 30, 30)
CONTACT_RADIUS_M = 0.006
_MARKER_COLORS = ("#2f9e44", "#ae3ec9", "#e03131", "#1098ad", "#f08c00", "#5c7cfa")


class MonitorOptions(BaseModel):
    """Where the monitor is served and how it paces the run."""

    model_config = ConfigDict(extra="forbid")

    host: str = Field("127.0.0.1", description="address to bind; 0.0.0.0 serves every interface")
    port: int = Field(8080, ge=0, le=65535, description="port (0: any free port; a busy one moves to the next)")
    rate_hz: float = Field(20.0, gt=0, le=60, description="most redraws per second [Hz]")
    arm_hz: float = Field(6.0, gt=0, le=60, description="most re-posings of the arm per second [Hz]")
    detail_hz: float = Field(4.0, gt=0, le=60, description="most redraws of the decision's explanation per second [Hz]")
    window_steps: int = Field(100, ge=1, description="the chart shows the last this many steps")
    speed: float = Field(0.0, ge=0, description="run speed limit [steps/s]; 0: none")
    robot: str | None = Field(None, description="registered robot to draw; default: the domain's `robot`")


def drops_line(drops: Sequence[dict[str, Any]]) -> str:
    """The tablet's dropped connections for the operator (the tablet's ``link_drop`` records):
    how many, and how long each of the last three lasted [s]; ``""`` with none."""
    if not drops:
        return ""
    last = ", ".join(f"{d['duration_s']:.1f} s" + (f" (question {d['question']} open)" if d.get("question") else "")
                     for d in drops[-3:])
    lead = "the last three" if len(drops) > 3 else "lasting"
    return f"\n\n{len(drops)} connection drop{'s' if len(drops) != 1 else ''}, {lead}: {last}"


def chart_series(query_names: Sequence[str]) -> tuple[dict[str, Any], ...]:
    """uPlot series for :meth:`CurveBuffer.arrays`: x, the four curves, a marker per query type."""
    lines = (
        {"label": "step"},
        {"label": "g_t", "stroke": "#1c7ed6", "width": 2},
        {"label": "g_des", "stroke": "#1c7ed6", "width": 1.5, "dash": (6, 4)},
        {"label": "w_t", "stroke": "#f76707", "width": 2},
        {"label": "τ_w", "stroke": "#f76707", "width": 1.5, "dash": (6, 4)},
    )
    markers = tuple(
        {"label": name, "stroke": color, "width": 0,
         "points": {"show": True, "size": 11, "width": 2, "stroke": color, "fill": color}}
        for name, color in ((n, _MARKER_COLORS[i % len(_MARKER_COLORS)]) for i, n in enumerate(query_names))
    )
    return lines + markers


class MonitorObserver:
    """Observer serving the monitor view; start it with :meth:`start` (or it starts itself at
    the first event and prints its address).

    Attributes:
        pacer: pause / resume and the speed limit the session thread obeys.
        state: what is drawn (read it only from the drawing thread, or after :meth:`close`).
        frames: redraws so far.
        live: True: a person follows the run as it happens (the session's simulated arm then
            moves in real time).
    """

    live = True

    def __init__(self, options: MonitorOptions | None = None):
        self.options = options or MonitorOptions()
        self.pacer = Pacer(self.options.speed)
        self.state = MonitorState()
        self.frames = 0
        self.server: "viser.ViserServer | None" = None
        self._robot_name = self.options.robot
        self._robot_home: Sequence[float] | None = None
        self._cond = threading.Condition()
        self._queue: list[dict[str, Any]] = []
        self._restart = False
        self._closing = False
        self._thread: threading.Thread | None = None
        self._chart: Any = None
        self._chart_series = 0
        self._arm: "ArmView | None" = None
        self._trajectory_seen = 0
        self._trajectory_start = 0.0
        self._arm_at_end = True  # the last drawn pose is the trajectory's end (its animation is done)
        self._drawing = False
        self._scene_objects: list[dict[str, Any]] = []
        self.control: "RunControl | None" = None
        self.tablet: "TabletResponder | None" = None
        self._dirty = False
        self._frozen: float | None = None  # arm playback held at this many seconds in (Stop)
        self._stop_button: Any = None
        self._tablet_text: Any = None
        self._tablet_image: Any = None
        self._tablet_qr: Any = None
        self._tablet_answer: Any = None
        self._answer_shown: int | None = None
        self.bound_host: str | None = None
        self._decision_shown: Any = ()
        # how to build the robot to draw by name (``empc_core.plugins.load_robot``), handed down by
        # whoever builds the monitor (the runner, ``--ui``, replay): the monitor knows no registry
        self.robot_loader: Callable[[str], Any] | None = None
        self._arm_drawn = 0.0
        self._detail_drawn = 0.0
        self._joint_state: tuple[tuple[str, ...], np.ndarray] | None = None  # the driver's latest
        self._joint_map: tuple[tuple[str, ...], np.ndarray | None] | None = None
        # what the robot sees (module docstring): sights by (t, attempt) until their decision is drawn
        self._sights: dict[tuple[Any, Any], Any] = {}
        self._sight: tuple[Any, Any, Any] | None = None  # (Sight, t, attempt) of the last decision
        self._drawn_px: np.ndarray | None = None
        self._sight_serial = self._sight_shown = 0
        self._camera_folder: Any = None
        self._camera_image: Any = None
        self._camera_text: Any = None
        self._frustum: Any = None
        self._contact: np.ndarray | None = None  # (P, 3) [m]
        self._contact_serial = self._contact_shown = 0
        self._contact_handles: list[Any] = []
        self._planned_arm: "ArmView | None" = None
        # (Trajectory, joint names, start [monotonic], plan seconds per second)
        self._plan: tuple[Any, tuple[str, ...], float, float] | None = None
        self._logged_frames: dict[str, Any] = {}  # a replayed log's camera frames by digest (the last 8)

    def bind(self, domain: Any, control: "RunControl | None" = None, tablet: "TabletResponder | None" = None,
             driver: "Driver | None" = None) -> None:
        """Take the robot to draw from ``domain`` (its ``robot`` and ``robot_home``), unless
        the options name one; with ``control`` (the session's), the Stop / Continue button
        acts on the run and a Stop freezes the arm's playback at once; with ``tablet``, the
        monitor shows its connections, its address as a QR code and the user's last answer;
        with ``driver``, the arm is posed from the joint states it streams, once it streams any.
        Bound again after :meth:`start` (a study's next run), it redraws the scene if the
        domain's robot or objects differ."""
        scene = (self._robot_name, self._robot_home, self._scene_objects)
        if self._robot_name is None or (domain is not None and self.options.robot is None):
            self._robot_name = getattr(domain, "robot", None) if domain is not None else self._robot_name
        self._robot_home = getattr(domain, "robot_home", None) if domain is not None else self._robot_home
        self._scene_objects = (list(getattr(domain, "scene_objects", None) or []) if domain is not None
                               else self._scene_objects)
        server = self.server
        if server is not None and domain is not None and scene != (self._robot_name, self._robot_home,
                                                                   self._scene_objects):
            # bound again once serving (a study's next run, another plate): draw the new scene
            with self._cond:
                self._arm = None
            server.scene.reset()
            self._build_scene(server)
        if control is not None:
            self.control = control
            control.add_listener(self._on_control)
        if tablet is not None:
            self.tablet = tablet
            tablet.add_listener(self._wake)
        if driver is not None and getattr(self, "_driver", None) is not driver:
            self._driver = driver
            driver.add_state_listener(self._on_joint_state)
            if hasattr(driver, "add_motion_listener"):
                driver.add_motion_listener(self._on_motion)

    def _see(self, decision: dict[str, Any]) -> None:
        """Keep the ``sight`` of the attempt ``decision`` was made for (the observation the
        session's ``decision`` event carries, read in the session's thread); it is shown when the
        decision is drawn."""
        observation = getattr(decision, "observation", None)  # (a plain dict, e.g. a replay's: none)
        if observation is None:
            return
        try:
            sight = getattr(observation, "sight", None)
        except Exception:  # a domain's view must not end its run
            log.exception("monitor: the attempt's sight could not be read")
            return
        if sight is not None:
            with self._cond:
                self._sights[(decision.get("t"), decision.get("attempt"))] = sight

    def _on_motion(self, motion: Any) -> None:
        """A motion the driver starts (session thread): its plan is drawn beside the measured
        arm, its contact points in the scene."""
        from ..robots.trajectory import display_payload

        trajectory = Trajectory.from_info({"trajectory": display_payload(traj for _, traj in motion.segments)})
        points = _points_m((motion.parameters or {}).get("points_m"))
        with self._cond:
            if trajectory is not None:
                speed = float(getattr(getattr(self, "_driver", None), "playback_speed", 1.0) or 1.0)
                self._plan = (trajectory, tuple(motion.joint_names), time.monotonic(), speed)
            if points is not None:
                self._contact, self._contact_serial = points, self._contact_serial + 1
            self._dirty = True
            self._cond.notify_all()

    def _on_joint_state(self, names: Sequence[str], positions: np.ndarray) -> None:
        """The driver's latest joint positions (its thread): drawn at the next frame."""
        with self._cond:
            self._joint_state = (tuple(names), np.asarray(positions, dtype=float))
            self._dirty = True
            self._cond.notify_all()

    def _live_q(self) -> np.ndarray | None:
        """The arm's joint positions (n,) [rad] from the driver's last state, in the chain's
        order; None without one, or when it does not name the chain's joints."""
        state, arm = self._joint_state, self._arm
        if state is None or arm is None:
            return None
        names, positions = state
        if self._joint_map is None or self._joint_map[0] != names:
            index = {n: i for i, n in enumerate(names)}
            order = [index.get(n) for n in arm.chain.joint_names]
            self._joint_map = (names, None if None in order else np.array(order))
            if self._joint_map[1] is None:
                log.warning("monitor: the driver's joint states name %s, not the arm's %s; the arm follows the "
                            "logged trajectories instead", list(names), list(arm.chain.joint_names))
        order = self._joint_map[1]
        return None if order is None else positions[order]

    def _wake(self) -> None:
        with self._cond:
            self._dirty = True
            self._cond.notify_all()

    def _on_control(self, kind: str, source: str) -> None:
        """Stop freezes the arm where it is, at once; Continue plays on from there."""
        now = time.monotonic()
        with self._cond:
            if kind == STOP.name and self._frozen is None:
                self._frozen = now - self._trajectory_start
            elif kind == CONTINUE.name and self._frozen is not None:
                self._trajectory_start = now - self._frozen
                self._frozen = None
        self._wake()

    @property
    def url(self) -> str | None:
        """The monitor's address once started."""
        return None if self.server is None else server_url(self.server)

    def start(self, host: str | None = None, port: int | None = None) -> str:
        """Serve the monitor (``host``/``port`` override the options) and start drawing; the
        address. Idempotent."""
        if self.server is not None:
            return server_url(self.server)
        self.bound_host = host or self.options.host
        server = start_server(self.bound_host, self.options.port if port is None else port, "empc monitor")
        self.server = server
        self._build_gui(server)
        self._build_scene(server)
        self._thread = threading.Thread(target=self._draw_loop, name="empc-monitor", daemon=True)
        self._thread.start()
        return server_url(server)

    def on_event(self, event: dict[str, Any]) -> None:
        if self.server is None and not self._closing:
            print(f"monitor: {self.start()}", flush=True)
        if DECISION.is_(event):
            self._see(event)
        with self._cond:
            self._queue.append(event)
            self._cond.notify_all()
        kind = event.get("event")
        if kind == DECISION.name:
            self.pacer.before_decision()
        elif kind == STEP_END.name:
            self.pacer.after_step()

    def show(self, events: list[dict[str, Any]]) -> None:
        """Draw ``events`` from a blank state, dropping what was shown (a replay's slider)."""
        with self._cond:
            self._queue = list(events)
            self._restart = True
            self._cond.notify_all()

    def flush(self, timeout: float = 5.0) -> bool:
        """Wait until every queued event has been drawn (tests, replays); False on timeout [s]."""
        deadline = time.monotonic() + timeout
        with self._cond:
            return self._cond.wait_for(lambda: not (self._queue or self._restart or self._drawing),
                                       deadline - time.monotonic())

    def close(self) -> None:
        """Draw what is queued, stop drawing and stop the server (a run still going stops with
        :class:`~.pacing.RunStopped` at its next event). Idempotent."""
        self.pacer.stop()
        with self._cond:
            self._closing = True
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        server, self.server = self.server, None
        if server is not None:
            server.stop()

    # -- drawing thread --------------------------------------------------------------------

    def _plan_playing(self) -> bool:
        plan = self._plan
        return (plan is not None and self._joint_state is not None
                and (time.monotonic() - plan[2]) * plan[3] <= plan[0].duration + plan[3] / self.options.arm_hz)

    def _animating(self) -> bool:
        if self._plan_playing():
            return True
        traj = self.state.trajectory
        if self._arm is None or traj is None or traj.dof != self._arm.chain.dof:
            return False
        if self._frozen is not None:
            return self._trajectory_seen != self.state.trajectory_serial
        # (until a drawn frame has posed the arm at the end: a frame throttled by arm_hz just before
        # the end would otherwise leave the arm short of it)
        return self._trajectory_seen != self.state.trajectory_serial or not self._arm_at_end

    def _draw_loop(self) -> None:
        period = 1.0 / self.options.rate_hz
        next_frame = 0.0
        while True:
            with self._cond:
                busy = self._animating() or self._detail_pending()
                self._cond.wait_for(lambda: self._closing or self._queue or self._restart or self._dirty
                                    or self._animating(), timeout=period if busy else None)
                if self._closing and not self._queue:
                    return
            delay = next_frame - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            with self._cond:
                events, self._queue = self._queue, []
                if self._restart:
                    self.state, self._restart = MonitorState(), False
                    self._sight, self._drawn_px, self._contact = None, None, None
                    self._sight_serial += 1
                    self._contact_serial += 1
                self._drawing, self._dirty = True, False
            try:
                for event in events:
                    self.state.apply(event)
                    self._follow(event)
                with self.server.atomic():  # one frame reaches the browser as one update
                    self._draw()
                self.server.flush()
            except Exception:  # a drawing failure must not end the monitor
                log.exception("monitor: drawing failed")
            finally:
                with self._cond:
                    self._drawing = False
                    self._cond.notify_all()
            self.frames += 1
            next_frame = time.monotonic() + period

    def _follow(self, event: dict[str, Any]) -> None:
        """What the robot saw and where it made contact, from one event (drawing thread)."""
        kind = event.get("event")
        if kind == DECISION.name:
            key = (event.get("t"), event.get("attempt"))
            with self._cond:
                sight = self._sights.pop(key, None)
                self._sights = {k: v for k, v in self._sights.items() if k != key and _later(k, key)}
            if sight is not None:
                self._sight, self._drawn_px = (sight, key[0], key[1]), None
                self._sight_serial += 1
        elif kind == CAMERA_FRAME.name:  # (a replayed log, run with --pictures)
            from .sight import logged_frame

            frame = logged_frame(event)
            if frame is not None:
                if len(self._logged_frames) >= 8:
                    self._logged_frames.pop(next(iter(self._logged_frames)))
                self._logged_frames[str(event.get("digest"))] = frame
        elif kind == SIGHT.name:
            from .sight import logged_sight

            frame = self._logged_frames.get(str(event.get("digest")))
            sight = logged_sight(event, frame) if frame is not None else None
            if sight is not None:
                self._sight, self._drawn_px = (sight, event.get("t"), event.get("attempt")), None
                self._sight_serial += 1
        elif kind == ANSWER.name and self._sight is not None and (event.get("t"), event.get("attempt")) == self._sight[1:]:
            value = event.get("value")
            if isinstance(value, dict) and isinstance(value.get("points"), list) and value["points"]:
                try:
                    self._drawn_px = self._sight[0].to_frame(value["points"])
                except (TypeError, ValueError):
                    return
                self._sight_serial += 1
        elif kind == ATTEMPT.name:
            info = event.get("info")
            points = _points_m(info.get("points_m")) if isinstance(info, dict) else None
            if points is not None and (self._contact is None or not np.array_equal(points, self._contact)):
                self._contact, self._contact_serial = points, self._contact_serial + 1

    @staticmethod
    def _set(handle: Any, name: str, value: Any) -> None:
        """Send a GUI property only when it changed (the browser re-renders what it is sent)."""
        if getattr(handle, name) != value:
            setattr(handle, name, value)

    def _detail_pending(self) -> bool:
        return self.state.decision is not self._decision_shown

    def _draw(self) -> None:
        state = self.state
        self._set(self._status, "content", self._status_text())
        now = time.monotonic()
        if self._detail_pending() and (now - self._detail_drawn >= 1.0 / self.options.detail_hz
                                       or state.finished or self._frozen is not None):
            # the explanation table at most detail_hz times a second: nobody reads it faster,
            # and re-rendering it would starve the status line and the chart
            self._decision_shown, self._detail_drawn = state.decision, now
            self._set(self._decision, "content", decision_markdown(state.decision))
        self._set(self._metrics, "content", metrics_markdown(state.metrics))
        self._set(self._metrics, "visible", state.metrics is not None)
        self._draw_chart(state.curves)
        live = self._live_q()
        if live is not None:  # the driver streams where the arm is: draw that, never a replay after it
            self._trajectory_seen = state.trajectory_serial
            self._arm_at_end = True
            now = time.monotonic()
            if now - self._arm_drawn >= 1.0 / self.options.arm_hz:
                self._arm_drawn = now
                self._arm.show(live)
                self._draw_plan(now)
            else:
                self._dirty = True  # (drawn at a later frame)
        elif self._arm is not None and state.trajectory is not None and state.trajectory.dof == self._arm.chain.dof:
            if self._trajectory_seen != state.trajectory_serial:
                self._trajectory_seen = state.trajectory_serial
                self._trajectory_start = time.monotonic()
                if self._frozen is not None:
                    self._frozen = 0.0
                self._arm_at_end = False
            now = time.monotonic()
            if now - self._arm_drawn >= 1.0 / self.options.arm_hz or self._frozen is not None:
                # the arm is re-posed at most arm_hz times a second: each pose costs the browser a
                # render of the whole 3D view, which would starve the text and the chart
                self._arm_drawn = now
                elapsed = self._frozen if self._frozen is not None else now - self._trajectory_start
                measured = self._in_chain_order(state.measured, state.measured_names, elapsed)
                self._arm_at_end = elapsed >= max(state.trajectory.duration,
                                                  state.measured.duration if state.measured is not None else 0.0)
                if measured is not None:  # a logged real arm: as measured, and the plan beside it
                    self._arm.show(measured)
                    self._show_planned(state.trajectory.at(elapsed))
                else:
                    self._arm.show(state.trajectory.at(elapsed))
                    if self._planned_arm is not None and self._plan is None:
                        self._planned_arm.visible = False
        self._draw_controls()
        self._draw_tablet()
        self._draw_sight()
        self._draw_contact()

    def _draw_plan(self, now: float) -> None:
        """The planned arm beside the measured one, where the plan puts it ``now``."""
        plan, arm = self._plan, self._arm
        if plan is None or arm is None:
            return
        trajectory, names, start, speed = plan
        q = self._in_chain_order(trajectory, names, (now - start) * speed)
        if q is not None:
            self._show_planned(q)

    def _in_chain_order(self, trajectory: Trajectory | None, names: Sequence[str], elapsed: float) -> np.ndarray | None:
        """``trajectory`` (its columns the joints ``names``) ``elapsed`` s in, in the drawn arm's
        joint order; None without one, or when it does not name the arm's joints."""
        arm = self._arm
        if trajectory is None or arm is None or trajectory.dof != len(names):
            return None
        index = {n: i for i, n in enumerate(names)}
        order = [index.get(n) for n in arm.chain.joint_names]
        if None in order:
            return None
        return trajectory.at(elapsed)[np.array(order)]

    def _show_planned(self, q: np.ndarray) -> None:
        """The planned arm (green, no axes) at joint positions ``q`` [rad], beside the measured one."""
        if self._planned_arm is None:
            from .arm import ArmView

            self._planned_arm = ArmView(self.server.scene, self._arm.chain, q, prefix="/planned",
                                        color=ArmView.PLANNED_COLOR, show_axes=False)
        else:
            self._planned_arm.show(q)
            if not self._planned_arm.visible:
                self._planned_arm.visible = True

    def _draw_sight(self) -> None:
        """The last decision's camera frame with its mask, estimate and drawn points, and the
        camera's frustum in the 3D scene."""
        if self._camera_image is None or self._sight_serial == self._sight_shown:
            return
        self._sight_shown = self._sight_serial
        if self._sight is None:
            self._set(self._camera_folder, "visible", False)
            if self._frustum is not None:
                self._frustum.visible = False
            return
        from .sight import sight_image, sight_markdown

        sight, t, attempt = self._sight
        image = sight_image(sight, self._drawn_px)
        self._camera_image.image = image
        self._set(self._camera_text, "content", sight_markdown(sight, t, attempt, self._drawn_px))
        self._set(self._camera_folder, "visible", True)
        self._set(self._camera_image, "visible", True)
        frame = sight.frame
        if self._frustum is not None:
            self._frustum.remove()
            self._frustum = None
        if frame.pose is None:  # (a log from before frames carried their pose)
            return
        pose = np.asarray(frame.pose, dtype=float)
        width, height = frame.size
        fov = 2.0 * float(np.arctan2(0.5 * height, float(frame.info.k[1, 1])))
        from viser import transforms

        wxyz = transforms.SO3.from_matrix(pose[:3, :3]).wxyz
        # viser's frustum looks along its +z with +y down, the optical frame's axes; a quarter of
        # the picture's resolution is enough at its size
        self._frustum = self.server.scene.add_camera_frustum(
            "/camera", fov=fov, aspect=width / height, scale=0.08, color=(40, 40, 40), image=image[::4, ::4],
            format="jpeg", wxyz=wxyz, position=pose[:3, 3])

    def _draw_contact(self) -> None:
        """A red sphere at each contact point of the last motion (base frame [m])."""
        if self._contact_serial == self._contact_shown or self.server is None:
            return
        self._contact_shown = self._contact_serial
        points = self._contact if self._contact is not None else np.zeros((0, 3))
        while len(self._contact_handles) > len(points):
            self._contact_handles.pop().remove()
        for k, point in enumerate(points):
            if k < len(self._contact_handles):
                self._contact_handles[k].position = tuple(float(x) for x in point)
            else:
                self._contact_handles.append(self.server.scene.add_icosphere(
                    f"/contact/{k}", radius=CONTACT_RADIUS_M, color=CONTACT_COLOR,
                    position=tuple(float(x) for x in point)))

    def _draw_chart(self, curves: CurveBuffer) -> None:
        if not len(curves):
            if self._chart is not None:
                self._chart.remove()
                self._chart = None
            return
        data = curves.arrays(float(self.options.window_steps))
        if self._chart is not None and self._chart_series != len(data):
            self._chart.remove()
            self._chart = None
        if self._chart is None:
            with self._chart_folder:
                self._chart = self.server.gui.add_uplot(
                    data, chart_series(curves.query_names), title="engagement and workload",
                    scales={"x": {"time": False}, "y": {"range": (0.0, 1.05)}}, aspect=1.6,
                )
            self._chart_series = len(data)
        else:
            self._chart.data = data

    # -- layout ----------------------------------------------------------------------------

    def _build_gui(self, server: "viser.ViserServer") -> None:
        gui = server.gui
        gui.main_panel.dock_right()
        gui.main_panel.set_width(480)
        self._status = gui.add_markdown(status_markdown(self.state))
        self._chart_folder = gui.add_folder("Curves")
        with self._chart_folder:
            gui.add_markdown("x: task step (retries inside it); markers: queries asked, by type")
        with gui.add_folder("Last decision"):
            self._decision = gui.add_markdown(decision_markdown(None))
        with gui.add_folder("Run"):
            self._build_controls(gui)
            self._metrics = gui.add_markdown("", visible=False)
        if self.tablet is not None:
            self._build_tablet(gui)
        else:
            self._build_answers(gui)
        self._camera_folder = gui.add_folder("Camera", visible=False)
        with self._camera_folder:
            self._camera_text = gui.add_markdown("")
            self._camera_image = gui.add_image(np.zeros((8, 8, 3), dtype=np.uint8), label="what the robot sees",
                                               format="jpeg", visible=False)
        self._sight_shown = -1  # (drawn at the first frame)

    def set_protocol(self, text: str) -> None:
        """Where a study's protocol is (shown above the run's status), e.g. "P07: part 3 of 9"."""
        self.protocol = text
        self._wake()

    def _status_text(self) -> str:
        control = self.control
        where = f"**Protocol:** {self.protocol}\n\n" if getattr(self, "protocol", "") else ""
        if control is not None and control.stopped_by and not self.state.finished:
            why = f": {control.reason}" if control.reason else ""
            refused = f"\n\nContinue refused: {control.refused}" if control.refused else ""
            then = RUN_ENDED if control.final else "Continue resumes"
            return where + status_markdown(self.state, f"**stopped** by the {control.stopped_by}{why} "
                                                       f"({then}){refused}")
        return where + status_markdown(self.state, "paused" if self.pacer.paused else "running")

    def _draw_controls(self) -> None:
        button, control = self._stop_button, self.control
        if button is None or control is None:
            return
        label = "Continue" if control.stopped else "Stop"
        if button.label != label:
            button.label = label
            button.icon = "player-play" if control.stopped else "player-stop"
            button.color = "green" if control.stopped else "red"
        ended = bool(control.stopped and control.final)  # the run has ended early: nothing to go on with
        if button.disabled != ended:
            button.disabled = ended

    def _build_answers(self, gui: "viser.GuiApi") -> None:
        """Without a live tablet (a replay, a monitor of its own): the last answer from the log."""
        with gui.add_folder("Answers"):
            self._tablet_answer = gui.add_markdown("No answer yet.")
            self._tablet_image = gui.add_image(np.zeros((8, 8, 3), dtype=np.uint8), label="drawn points",
                                               visible=False)

    def _draw_logged_answer(self) -> None:
        """The last answered query as the log tells it: who answered what, and drawn points on
        a blank surface of the picture's size (a log holds no pictures)."""
        if self._tablet_answer is None:
            return
        answered = self.state.answered
        if len(answered) == self._answer_shown:
            return
        self._answer_shown = len(answered)
        if not answered:
            self._set(self._tablet_answer, "content", "No answer yet.")
            self._set(self._tablet_image, "visible", False)
            return
        from ..pictures.marks import blank_canvas, draw_marks
        from ..pictures.images import summarize

        query, answer = answered[-1]
        said = (f"{summarize(answer.get('value'))} ({answer.get('source', '?')})" if answer.get("answered")
                else f"no answer: {answer.get('reason', '')}")
        self._set(self._tablet_answer, "content",
                  f"query {answer.get('query_id', '?')} (`{answer.get('query')}`) at step {answer.get('t')}: {said}")
        value = answer.get("value")
        size = query.get("image_size")
        if isinstance(value, dict) and isinstance(value.get("points"), list) and size:
            width, height = int(size[0]), int(size[1])
            self._tablet_image.image = draw_marks(blank_canvas(height, width), value["points"], value.get("angle"))
            self._set(self._tablet_image, "visible", True)
        else:
            self._set(self._tablet_image, "visible", False)

    def _draw_tablet(self) -> None:
        tablet = self.tablet
        if tablet is None:
            self._draw_logged_answer()
            return
        if self._tablet_text is None:
            return
        n = tablet.connections
        lost = f" ({tablet.lost_links} link{'s' if tablet.lost_links != 1 else ''} lost so far)" if tablet.lost_links else ""
        text = (f"**Tablet: {n} connected**" if n else "**Tablet: not connected**") + lost + drops_line(tablet.drops)
        text += f"\n\n`{tablet.url}`"
        if self._tablet_text.content != text:
            self._tablet_text.content = text
        if tablet.last is not None and tablet.last.outcome and tablet.last.number != self._answer_shown:
            self._answer_shown = tablet.last.number
            self._show_answer(tablet.last)

    def _show_answer(self, question: Any) -> None:
        """The last question's picture with what the user drew on it (or chose)."""
        from ..pictures.marks import draw_marks
        from ..pictures.images import summarize

        image = question.image
        answer = question.answer
        if answer is not None and isinstance(answer.value, dict) and image is not None:
            image = draw_marks(image, answer.value.get("points", []), answer.value.get("angle"))
        said = summarize(answer.value) if answer is not None else question.outcome
        self._tablet_answer.content = f"question {question.number} ({question.request.query.name}): {said}"
        if image is None:
            self._tablet_image.visible = False
            return
        self._tablet_image.image = image
        self._tablet_image.visible = True

    def _build_tablet(self, gui: "viser.GuiApi") -> None:
        """Connections, the address as a QR code, and the user's last answer."""
        tablet = self.tablet
        with gui.add_folder("Tablet"):
            self._tablet_text = gui.add_markdown("")
            url = tablet.url
            if url:
                from ..tablet.access import qr_matrix

                qr = np.asarray(qr_matrix(url), dtype=np.uint8)
                pixels = np.repeat(np.repeat(255 - 255 * qr, 6, axis=0), 6, axis=1)
                self._tablet_qr = gui.add_image(np.stack([pixels] * 3, axis=-1), label="scan to open the tablet")
            self._tablet_answer = gui.add_markdown("No answer yet.")
            self._tablet_image = gui.add_image(np.zeros((8, 8, 3), dtype=np.uint8), label="last answer",
                                               visible=False)

    def _build_controls(self, gui: "viser.GuiApi") -> None:
        """Stop / Continue (or Pause / Resume without a session's control) and the run speed."""
        if self.control is not None:
            control = self.control
            self._stop_button = gui.add_button("Stop", icon="player-stop", color="red")

            @self._stop_button.on_click
            def _(_event) -> None:
                if control.stopped:
                    control.resume("monitor")  # a guard may refuse: the status says why
                else:
                    control.stop("monitor")
                self._wake()
        pause = gui.add_button("Pause", icon="player-pause", visible=self.control is None)
        unlimited = gui.add_checkbox("Unlimited speed", self.pacer.speed == 0)
        speed = gui.add_slider("Speed [steps/s]", 0.1, 50.0, 0.1, min(50.0, self.pacer.speed or 1.0),
                               disabled=self.pacer.speed == 0)

        @pause.on_click
        def _(_event) -> None:
            if self.pacer.paused:
                self.pacer.resume()
                pause.label, pause.icon = "Pause", "player-pause"
            else:
                self.pacer.pause()
                pause.label, pause.icon = "Resume", "player-play"
            self._status.content = self._status_text()

        @unlimited.on_update
        def _(_event) -> None:
            speed.disabled = unlimited.value
            self.pacer.set_speed(0.0 if unlimited.value else float(speed.value))

        @speed.on_update
        def _(_event) -> None:
            if not unlimited.value:
                self.pacer.set_speed(float(speed.value))

    def _build_scene(self, server: "viser.ViserServer") -> None:
        # (a new scene: what was drawn in the last one is drawn again at the next frame)
        self._contact_handles, self._planned_arm, self._frustum = [], None, None
        self._contact_shown = self._sight_shown = -1
        server.scene.add_grid("/floor", width=1.5, height=1.5, cell_size=0.1)
        server.initial_camera.position = (1.2, -1.2, 0.9)
        server.initial_camera.look_at = (0.0, 0.0, 0.4)
        for i, obj in enumerate(self._scene_objects):
            try:
                add_scene_object(server.scene, f"/scene/{i}_{obj.get('name', 'object')}", obj)
            except (KeyError, TypeError, ValueError) as exc:  # a bad object must not hide the rest
                log.warning("monitor: cannot draw scene object %r: %s", obj.get("name"), exc)
        if not self._robot_name:
            return
        from .arm import ArmView

        if self.robot_loader is None:  # nobody above told the monitor how to build robots
            log.warning("monitor: cannot draw robot %r: no robot loader was given", self._robot_name)
            return
        try:
            chain = self.robot_loader(self._robot_name)
        except Exception as exc:  # the monitor still shows everything else
            log.warning("monitor: cannot draw robot %r: %s", self._robot_name, exc)
            return
        home = np.zeros(chain.dof) if self._robot_home is None else np.asarray(self._robot_home, dtype=float)
        self._arm = ArmView(server.scene, chain, home)


def _points_m(value: Any) -> np.ndarray | None:
    """Contact points (P, 3) [m] from a domain's ``points_m``, or None when absent or malformed."""
    if value is None:
        return None
    try:
        points = np.asarray(value, dtype=float).reshape(-1, 3)
    except (TypeError, ValueError):
        return None
    return points if len(points) and np.all(np.isfinite(points)) else None


def _later(key: tuple[Any, Any], than: tuple[Any, Any]) -> bool:
    """Whether attempt ``key`` (t, attempt) comes after ``than`` (sights of earlier ones are dropped)."""
    try:
        return (int(key[0]), int(key[1])) > (int(than[0]), int(than[1]))
    except (TypeError, ValueError):
        return False


def add_scene_object(scene: "viser.SceneApi", name: str, obj: dict[str, Any]) -> None:
    """Draw one of a domain's ``scene_objects``: ``{"shape": "box" | "cylinder" | "sphere",
    "position": (x, y, z) [m], "color": (r, g, b) 0-255, "yaw": rad about z}`` with
    ``"dimensions": (x, y, z)`` [m] for a box, ``"radius"`` and ``"height"`` [m] for a cylinder
    (its axis along z) and ``"radius"`` for a sphere."""
    shape = obj["shape"]
    yaw = float(obj.get("yaw", 0.0))
    wxyz = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
    position = tuple(float(v) for v in obj["position"])
    color = tuple(int(c) for c in obj.get("color", (200, 200, 200)))
    if shape == "box":
        scene.add_box(name, color=color, dimensions=tuple(obj["dimensions"]), wxyz=wxyz, position=position)
    elif shape == "cylinder":
        # viser's cylinder runs along its local z axis
        scene.add_cylinder(name, radius=float(obj["radius"]), height=float(obj["height"]), color=color,
                           wxyz=wxyz, position=position)
    elif shape == "sphere":
        scene.add_icosphere(name, radius=float(obj["radius"]), color=color, position=position)
    else:
        raise ValueError(f"shape {shape!r} is not one of box, cylinder, sphere")
