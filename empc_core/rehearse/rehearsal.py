"""``empc fake-robot``: the fake robot (:mod:`.fake_robot`) as a command, to rehearse a run of
the ``ros2`` driver without a robot. It is a rehearsal tool, not ROS.

Given a run config whose ``driver`` is ``ros2``, the fake robot takes everything from it: the
domain's arm and home pose, the address (a loopback one), the action, topic and skill names;
otherwise ``--robot`` and ``--home``. While it serves, lines typed on its terminal rehearse what
goes wrong: ``fault``, ``clear``, ``estop``, ``release``, ``drop [S]`` (cut the link for S
seconds), ``silent [S]`` (stop answering without closing), ``reactivate`` (the trajectory
controller activated again by hand after the watchdog's last resort), ``status``, ``quit``.

With ``--camera`` (:func:`wrist_camera_from`) it also publishes a wrist camera looking at the
config's domain (its ``camera_scene()``: the embodied feeding domain's plate), drawn from the
arm's ``camera_color_frame`` at its joint positions as it moves, under the ``gen3_vision``
preset's topics (:meth:`empc_core.perception.fake_camera_node.FakeCameraPublisher.on_arm`).
"""

from __future__ import annotations

import sys
import threading
from pathlib import Path
from typing import Any, Sequence, TextIO
from urllib.parse import urlparse

from ..errors import ConfigError, EmpcError
from ..operator_signals import operator_signals
from .fake_robot import FakeRobot, FakeRobotOptions, FakeSkill

__all__ = ["fake_robot_from", "serve_fake_robot", "wrist_camera_from", "COMMANDS"]

COMMANDS = "fault, clear, estop, release, drop [S], silent [S], reactivate, status, quit"


def fake_robot_from(config: Path | None, robot: str | None = None, home: Sequence[float] | None = None,
                    host: str | None = None, port: int | None = None, speed: float = 1.0,
                    watchdog_s: float | None = None, **more: Any) -> tuple[FakeRobot, str]:
    """The fake robot a run config's ``ros2`` driver expects (or, without a config, ``robot`` at
    ``home``) and a line saying what it is; the flags given override the config (``watchdog_s``
    None: the watchdog's own heartbeat timeout). ``more`` are further
    :class:`~.fake_robot.FakeRobotOptions` (``like``, ``without``, ``fault_topic_type``,
    ``status_messages``, ``state_hz``), those that are not None."""
    from ..plugins import get_registry

    reg = get_registry()
    options: dict[str, Any] = {"speed": speed, **({"watchdog_s": watchdog_s} if watchdog_s is not None else {})}
    name, pose = robot or "kinova_gen3", home
    if config is not None:
        from ..config import load_run_config
        from ..domain import DomainContext
        from ..components import build_component

        cfg = load_run_config(config)
        if cfg.driver is None or cfg.driver.name != "ros2":
            raise ConfigError(f"{config}: driver: the fake robot stands in for the ros2 driver's robot; this run "
                              f"config has driver {cfg.driver.name if cfg.driver else None!r}")
        driver = build_component(reg, "driver", "driver", cfg.driver.name, cfg.driver.options, str(config))
        o = driver.options
        url = urlparse(o.url)
        options.update(host=url.hostname, port=url.port or 80, trajectory_action=o.trajectory_action,
                       trajectory_action_type=o.trajectory_action_type,
                       joint_states_topic=o.joint_states_topic or "/joint_states", fault_topic=o.fault_topic,
                       estop_topic=o.estop_topic, heartbeat_topic=o.heartbeat_topic,
                       skills={s.action: FakeSkill(type=s.type, **({"result": {s.success_field: True}}
                                                                   if s.success_field else {}))
                               for s in o.skills.values()})
        domain = build_component(reg, "domain", "domain", cfg.domain.name, cfg.domain.options, str(config),
                                 DomainContext(steps=cfg.task.steps))
        name = robot or getattr(domain, "robot", None) or name
        pose = home if home is not None else getattr(domain, "robot_home", None)
    options.update({k: v for k, v in more.items() if v is not None})
    if host is not None:
        options["host"] = host
    if port is not None:
        options["port"] = port
    chain = reg.get("robot", name).factory()
    fake = FakeRobot(chain, pose, FakeRobotOptions(**options))
    what = f"{name} ({chain.dof} joints) at " + ("its home pose" if pose is not None else "zero")
    return fake, what


def wrist_camera_from(config: Path | None, fake: FakeRobot, frame: str = "camera_color_frame",
                      rate_hz: float = 5.0) -> Any:
    """The fake robot's wrist camera (a :class:`~empc_core.perception.fake_camera_node.FakeCameraPublisher`,
    not started) looking at the scene of ``config``'s domain (its ``camera_scene()``), from the
    arm's ``frame``; a :class:`~empc_core.errors.ConfigError` saying why when there is nothing to look at."""
    from ..perception.fake_camera_node import FakeCameraPublisher

    if config is None:
        raise ConfigError("fake-robot --camera: the camera needs a run config whose domain it can look at "
                          "(e.g. configs/feeding_ros2.yaml)")
    from ..config import load_run_config
    from ..domain import DomainContext
    from ..plugins import get_registry
    from ..runner import build_component

    cfg = load_run_config(config)
    domain = build_component(get_registry(), "domain", "domain", cfg.domain.name, cfg.domain.options, str(config),
                             DomainContext(steps=cfg.task.steps))
    scene = getattr(domain, "camera_scene", None)
    if scene is None:
        raise ConfigError(f"{config}: domain {cfg.domain.name!r} gives no camera_scene() for the fake robot's camera "
                          "to look at (the embodied feeding domain does)")
    try:
        fake.chain.fk(fake.positions, frame)
    except (KeyError, ValueError) as exc:
        raise ConfigError(f"fake-robot --camera: the arm has no frame {frame!r} to hold the camera ({exc})") from None
    return FakeCameraPublisher.on_arm(fake, scene(), frame, rate_hz)


def serve_fake_robot(fake: FakeRobot, what: str, commands: TextIO | None = None, out: TextIO | None = None) -> None:
    """Serve ``fake`` until ``quit`` or Ctrl-C, printing what happens and reading ``commands``
    (default: this terminal) for rehearsed faults and drops."""
    out = out or sys.stdout
    commands = commands if commands is not None else sys.stdin
    fake.on_note = lambda text: print(f"fake robot: {text}", file=out, flush=True)

    def ready(url: str) -> None:
        like = f"like {fake.options.like}" + (f", without {', '.join(fake.options.without)}"
                                              if fake.options.without else "")
        print(f"fake robot (a rehearsal tool, not ROS): {what}, rosbridge protocol on {url} ({like})", file=out,
              flush=True)
        print(f"type {COMMANDS}", file=out, flush=True)
        threading.Thread(target=_console, args=(fake, commands, out), name="empc-fake-robot-console",
                         daemon=True).start()

    try:
        with operator_signals():  # (Ctrl-C and SIGTERM end it even as a script's background job)
            fake.serve(on_ready=ready)
    except KeyboardInterrupt:
        pass


def _console(fake: FakeRobot, commands: TextIO, out: TextIO) -> None:
    for line in commands:
        words = line.split()
        if not words:
            continue
        word, rest = words[0].lower(), words[1:]
        try:
            seconds = float(rest[0]) if rest else 2.0
            if word == "fault":
                fake.inject_fault()
            elif word == "clear":
                fake.clear_fault()
            elif word == "estop":
                fake.press_estop(True)
            elif word == "release":
                fake.press_estop(False)
            elif word in ("drop", "silent"):
                fake.drop("close" if word == "drop" else "silent", seconds)
            elif word == "reactivate":
                fake.watchdog.reactivate()
                print("fake robot: the trajectory controller is active", file=out, flush=True)
            elif word == "status":
                goal = next((g for g in reversed(fake.goals) if g.status == "executing"), None)
                print(f"fake robot: joints {[round(float(q), 3) for q in fake.positions]}, "
                      f"{'fault, ' if fake.fault else ''}{'e-stop, ' if fake.estop else ''}"
                      f"{'' if fake.watchdog.controller_active else 'trajectory controller deactivated, '}"
                      f"{len(fake.goals)} goals, " + (f"goal {goal.id} executing" if goal else "no goal executing"),
                      file=out, flush=True)
            elif word in ("quit", "exit"):
                fake.stop()
                return
            else:
                print(f"fake robot: unknown command {word!r}; type {COMMANDS}", file=out, flush=True)
        except (ValueError, EmpcError) as exc:
            print(f"fake robot: {exc}", file=out, flush=True)
