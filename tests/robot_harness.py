"""What the tests of the ros2 driver against the fake robot share (loopback only): the Gen3's
joint names, a fake robot started on a free port, a feeding run through the driver or without
it, a driver with a run of its own, waiting on a condition, a run in a thread."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any, Callable

import yaml

from empc_core.config import parse_run_config
from empc_core.drivers import DriverRun
from empc_core.drivers.ros2 import Ros2Driver, Ros2DriverOptions
from empc_core.plugins import load_robot
from empc_core.rehearse.fake_robot import FakeRobot, FakeRobotOptions
from empc_core.robots.kinova_gen3 import HOME
from empc_core.run_control import RunControl
from empc_core.runner import build_session
from empc_core.testing import EventRecorder

__all__ = ["GEN3", "TRAJECTORY", "wait_for", "start_fake_robot", "feeding_config", "feeding_yaml", "feeding", "simulated", "events",
           "direct", "run_in_thread", "finish"]

#: The Gen3's joints as ros2_kortex names them.
GEN3 = tuple(f"joint_{i}" for i in range(1, 8))
#: The joint trajectory controller's action.
TRAJECTORY = "/joint_trajectory_controller/follow_joint_trajectory"


def wait_for(predicate: Callable[[], Any], timeout: float = 15.0, what: str = "it", poll: float = 0.01) -> None:
    """Poll ``predicate`` every ``poll`` [s] until it is true; AssertionError naming ``what`` after ``timeout`` [s]."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(poll)


def start_fake_robot(home=HOME, **options: Any) -> FakeRobot:
    """A fake robot (the Gen3, like kortex unless ``like`` says otherwise) serving on a free
    loopback port, its trajectories played 20 times faster; the caller stops it."""
    robot = FakeRobot(load_robot("kinova_gen3"), home, FakeRobotOptions(**{"port": 0, "speed": 20.0, **options}))
    robot.start()
    return robot


def feeding_config(steps: int, driver: dict[str, Any] | None = None):
    """The embodied feeding run the driver tests use (thanksgiving plate, seed 1), through ``driver`` if given."""
    return parse_run_config({
        "domain": {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving"}},
        **({"driver": driver} if driver else {}),
        "user": {"g_des": 0.5, "tau_w": 0.5, "impacts": {"draw_points": 1.0, "shape_mcq": 0.5}},
        "task": {"steps": steps}, "seed": 1})


def feeding_yaml(fake: FakeRobot, path: Path, steps: int = 3) -> Path:
    """That run through the ros2 driver at ``fake`` as a config file at ``path`` (for ``empc run`` in a process of its own)."""
    path.write_text(yaml.safe_dump({
        "domain": {"name": "feeding", "options": {"model": "embodied", "plate": "thanksgiving"}},
        "driver": {"name": "ros2", "options": {"url": fake.url}},
        "user": {"g_des": 0.5, "tau_w": 0.5, "impacts": {"draw_points": 1.0, "shape_mcq": 0.5}},
        "task": {"steps": steps}, "seed": 1}, sort_keys=False))
    return path


def feeding(fake: FakeRobot, steps: int = 2, **options: Any):
    """That run's session through the ros2 driver at ``fake``, with an :class:`EventRecorder`."""
    cfg = feeding_config(steps, {"name": "ros2", "options": {"url": fake.url, "connect_timeout_s": 5, **options}})
    return build_session(cfg, "<test>", extra_observers=[EventRecorder()])


def simulated(steps: int = 2):
    """The same run without a driver: what the driver's run must equal."""
    return build_session(feeding_config(steps), "<test>").run()


def events(session) -> list[dict[str, Any]]:
    """The events the session's :class:`EventRecorder` saw."""
    return next(o for o in session.observers if isinstance(o, EventRecorder)).events


def direct(fake: FakeRobot, chain: bool = False, **options: Any) -> tuple[Ros2Driver, RunControl]:
    """A ros2 driver at ``fake`` with a run of its own (Stop reaches it), without a session;
    ``chain``: it is given the Gen3 and its home pose, as a session gives it."""
    control = RunControl()
    driver = Ros2Driver(Ros2DriverOptions(url=fake.url, connect_timeout_s=5, **options))
    if chain:
        driver.use_robot(load_robot("kinova_gen3"), HOME)
    control.add_listener(lambda kind, source: driver.on_stop(source) if kind == "stop" else None)
    driver.begin_run(DriverRun(control))
    return driver, control


def run_in_thread(session) -> tuple[threading.Thread, dict[str, Any]]:
    """``session.run()`` in a daemon thread; its result or exception lands in the dict."""
    out: dict[str, Any] = {}

    def go() -> None:
        try:
            out["result"] = session.run()
        except BaseException as exc:  # re-raised by finish
            out["error"] = exc

    thread = threading.Thread(target=go, daemon=True)
    thread.start()
    return thread, out


def finish(session, thread: threading.Thread, out: dict[str, Any], timeout: float = 60.0):
    """Wait for :func:`run_in_thread`'s run, close its driver, and return its result (or raise its error)."""
    thread.join(timeout)
    session.driver.close()
    assert not thread.is_alive(), "the run did not finish"
    if "error" in out:
        raise out["error"]
    return out["result"]
