"""``empc preflight CONFIG``: the robot checked in seconds, before a participant arrives.

One line per check, in order, each ``ok``, ``FAIL`` or ``skip`` (a check that cannot run once an
earlier one failed), for the run config's ``ros2`` driver:

1. ``rosbridge``: the WebSocket answers at the driver's ``url``;
2. ``rosapi``: ``/rosapi/get_ros_version`` answers (the ROS distribution; rosbridge's own version
   cannot be read through rosapi: docs/robots.md says which it must be);
3. ``topics``: every topic the driver subscribes to is there with the type it expects, and a
   node other than rosbridge publishes it (rosapi lists a topic once a client subscribes to it,
   as the driver has by then);
4. ``actions``: every action server the driver sends goals to is there;
5. ``watchdog``: the watchdog's node (the driver's ``watchdog_node``) subscribes to the heartbeat
   (any other subscriber is named, and does not count);
6. ``joint states``: one came within ``state_timeout_s``;
7. ``start pose``: the arm is within ``start_tolerance_rad`` of the domain's home pose;
8. ``stop``: Stop → cancel round trip on a goal that holds the arm where it is; the heartbeat
   goes on until the cancel is confirmed or timed out (``heartbeat_through_stop``), so the
   robot's watchdog cannot be the one that cancels: this checks the direct path alone.

:func:`preflight` returns the lines and whether every check passed; the command exits 1 when one
failed. Nothing moves: the only goal is one that holds the arm where it is, and it is cancelled.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..errors import ConfigError
from .base import DriverError, DriverRun
from .graph import action_problems, listener_problem, listeners, topic_problems
from .motion import Motion

__all__ = ["Check", "preflight", "CHECKS"]

CHECKS = ("rosbridge", "rosapi", "topics", "actions", "watchdog", "joint states", "start pose", "stop")


@dataclass(frozen=True)
class Check:
    """One check's verdict: ``name`` (one of :data:`CHECKS`), ``status`` (``ok``, ``FAIL``,
    ``skip``) and what it found."""

    name: str
    status: str
    detail: str

    @property
    def line(self) -> str:
        return f"{self.status:<4}  {self.name}: {self.detail}"


def _build(config: Path) -> tuple[Any, Any]:
    """The config's ros2 driver and its domain."""
    from ..config import load_run_config
    from ..domain import DomainContext
    from ..plugins import get_registry
    from ..components import build_component

    cfg = load_run_config(config)
    if cfg.driver is None or cfg.driver.name != "ros2":
        raise ConfigError(f"{config}: driver: preflight checks the ros2 driver's robot; this run config has driver "
                          f"{cfg.driver.name if cfg.driver else None!r}")
    reg = get_registry()
    options = {**cfg.driver.options, "check_graph": False, "require_watchdog": False}  # checked one by one here
    driver = build_component(reg, "driver", "driver", "ros2", options, str(config))
    domain = build_component(reg, "domain", "domain", cfg.domain.name, cfg.domain.options, str(config),
                             DomainContext(steps=cfg.task.steps))
    return driver, domain


def preflight(config: Path, say: Callable[[str], None] | None = None) -> tuple[list[Check], bool]:
    """Run every check of the module against the robot of ``config``; ``say(line)`` is called
    with each line as it is decided. Returns the checks and whether all passed."""
    driver, domain = _build(config)
    checks: list[Check] = []

    def record(name: str, ok: bool | None, detail: str) -> bool:
        check = Check(name, "ok" if ok else ("skip" if ok is None else "FAIL"), detail)
        checks.append(check)
        if say is not None:
            say(check.line)
        return bool(ok)

    def skip_rest(reason: str) -> None:
        for name in CHECKS[len(checks):]:
            record(name, None, reason)

    o = driver.options
    robot = getattr(domain, "robot", None)
    home = getattr(domain, "robot_home", None)
    if robot:
        from ..plugins import load_robot

        driver.use_robot(load_robot(str(robot)), home)
    from ..run_control import RunControl

    control = RunControl()
    control.add_listener(lambda kind, source: driver.on_stop(source) if kind == "stop" else None)
    try:
        quiet = logging.getLogger("empc_core.drivers.ros2")
        level, quiet.level = quiet.level, logging.ERROR  # (its connect line says the checks are off: they run here)
        try:
            driver.begin_run(DriverRun(control))
        except DriverError as exc:
            record("rosbridge", False, str(exc))
            skip_rest("rosbridge is not reachable")
            return checks, False
        finally:
            quiet.setLevel(level)
        record("rosbridge", True, f"reachable at {o.url}")
        try:
            version = driver.rosapi("ros_version")
        except DriverError as exc:
            record("rosapi", False, str(exc))
            skip_rest("rosapi does not answer")
            return checks, False
        record("rosapi", True, f"ROS {version.get('version', '?')} {version.get('distro', '')}; rosbridge's own "
                               "version cannot be read through rosapi: it must answer rejected goals (#1139, Humble "
                               "#1156; docs/robots.md)")
        _graph_checks(driver, record)
        _arm_checks(driver, control, home, record)
    finally:
        driver.close()
    return checks, all(c.status == "ok" for c in checks)


def _graph_checks(driver: Any, record: Callable[[str, bool | None, str], bool]) -> None:
    o = driver.options
    done: list[str] = []

    def check(name: str, ok: bool, detail: str) -> None:
        done.append(name)
        record(name, ok, detail)

    try:
        topics = driver.rosapi("topics")
        problems = topic_problems(driver.expected_topics(), topics.get("topics", []), topics.get("types", []))
        problems += driver.publisher_problems(topics)
        check("topics", not problems, "; ".join(problems) or ", ".join(f"{t} ({k})" for t, k in
                                                                        driver.expected_topics().items()))
        servers = driver.rosapi("action_servers").get("action_servers", [])
        problems = action_problems(driver.expected_actions(), servers)
        check("actions", not problems, "; ".join(problems) or ", ".join(driver.expected_actions()))
        subscribers = driver.rosapi("subscribers", {"topic": o.heartbeat_topic}).get("subscribers", [])
        problem = listener_problem(o.heartbeat_topic, subscribers, o.watchdog_node)
        others = [s for s in listeners(subscribers) if s != o.watchdog_node]
        also = f"; also {', '.join(others)} (not the watchdog)" if others else ""
        check("watchdog", not problem, problem or f"{o.watchdog_node} subscribes to {o.heartbeat_topic}{also}")
    except DriverError as exc:
        for name in ("topics", "actions", "watchdog"):
            if name not in done:
                record(name, False, str(exc))


def _arm_checks(driver: Any, control: Any, home: Any, record: Callable[[str, bool | None, str], bool]) -> None:
    o = driver.options
    chain = driver._chain
    names = tuple(o.joint_names) if o.joint_names is not None else (tuple(chain.joint_names) if chain else ())
    here = driver.live_positions(chain.joint_names) if chain is not None else None
    if here is None:
        record("joint states", False, f"no joint state of {', '.join(names) or 'the arm'} on {o.joint_states_topic} "
                                      f"within {o.state_timeout_s:g} s")
        record("start pose", None, "where the arm is is unknown")
        record("stop", None, "where the arm is is unknown")
        return
    state = driver._state
    age = (time.monotonic() - state[0]) * 1e3 if state is not None else float("nan")
    record("joint states", True, f"heard on {o.joint_states_topic}, the last {age:.0f} ms ago")
    q = np.array(here)
    if home is None:
        record("start pose", None, "the domain names no home pose")
    else:
        offsets = np.abs(q - np.asarray(home, dtype=float))
        worst = int(np.argmax(offsets))
        record("start pose", bool(offsets[worst] <= o.start_tolerance_rad),
               f"the arm is {offsets[worst]:.3f} rad from the home pose at most ({chain.joint_names[worst]}; "
               f"allowed {o.start_tolerance_rad:g} rad)")
    _stop_check(driver, control, chain, q, record)


def _stop_check(driver: Any, control: Any, chain: Any, q: np.ndarray,
                record: Callable[[str, bool | None, str], bool]) -> None:
    """A goal that holds the arm where it is for 2 s, cancelled by Stop 0.2 s after it left; the
    heartbeat beats on until the cancel is confirmed or timed out (a watchdog cancelling on a
    silent heartbeat would otherwise pass the check with every client cancel dropped)."""
    from ..robots.trajectory import JointTrajectory

    o = driver.options
    hold = JointTrajectory(np.array([0.0, 1.0, 2.0]), np.vstack([q, q, q]), np.zeros((3, q.size)))
    motion = Motion("preflight", tuple(chain.joint_names), (("hold", hold),))
    out: dict[str, Any] = {}
    thread = threading.Thread(target=lambda: out.update(outcome=driver.run(motion)), daemon=True)
    thread.start()
    deadline = time.monotonic() + 3.0
    while driver._goal is None and time.monotonic() < deadline and thread.is_alive():
        time.sleep(0.005)
    time.sleep(0.2)
    with driver.heartbeat_through_stop(o.cancel_timeout_s + 3.0):
        pressed = time.monotonic()
        control.stop("preflight", "the Stop round trip")
        thread.join(o.cancel_timeout_s + 3.0)
        took = time.monotonic() - pressed
    outcome = out.get("outcome")
    if outcome is None or not outcome.stopped:
        record("stop", False, f"the hold goal did not end stopped ({outcome.reason if outcome else 'no outcome'})")
    elif not driver.cancel_confirmed:
        record("stop", False, f"the robot did not report the goal cancelled within {o.cancel_timeout_s:g} s of Stop "
                              f"({driver.cancels_sent} cancels sent; {outcome.reason}): Stop does not reach this arm")
    else:
        record("stop", True, f"Stop → cancel confirmed in {took * 1e3:.0f} ms (a goal holding the arm where it is)")
