"""The ros2 driver against the fake robot, on loopback (issue 20): a whole feeding run as
FollowJointTrajectory goals, Stop cancelling the goal, a fault and a dropped bridge holding the
run until Continue, the heartbeat stopping when the run is held or its process is killed, and
the goals the driver must not send."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("roslibpy")
pytest.importorskip("websockets")

from empc_core.config import parse_run_config  # noqa: E402
from empc_core.drivers import DriverError, DriverRun, Motion  # noqa: E402
from empc_core.drivers.ros2 import Ros2Driver, Ros2DriverOptions  # noqa: E402
from empc_core.plugins import load_robot  # noqa: E402
from empc_core.robots import plan_joint_motion  # noqa: E402
from empc_core.run_control import RunControl  # noqa: E402
from empc_core.runner import build_session  # noqa: E402
from empc_core.robots.kinova_gen3 import HOME  # noqa: E402
from robot_harness import GEN3, feeding_yaml, direct, events, feeding, finish, run_in_thread, simulated, start_fake_robot, wait_for  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def fake():
    # a watchdog of 1 s, not 0.5: a loaded test machine may hold a thread that long (the kill test uses 0.5)
    robot = start_fake_robot(watchdog_s=1.0)
    yield robot
    robot.stop()


@pytest.mark.realtime
def test_a_whole_feeding_run_goes_through_the_driver_as_joint_trajectory_goals(fake):
    session = feeding(fake, steps=3)
    result = session.run()
    session.driver.close()
    goals = [g for g in fake.goals if g.action == "/joint_trajectory_controller/follow_joint_trajectory"]
    assert goals and all(g.status == "succeeded" for g in goals)
    for g in goals:
        assert g.joint_names == GEN3
        assert g.times[0] > 0 and np.all(np.diff(g.times) > 0)  # strictly increasing point times
        trajectory = g.args["trajectory"]
        assert trajectory["joint_names"] == list(GEN3) and len(trajectory["points"]) == g.times.size
    attempts = sum(s.attempts for s in result.steps)
    assert len(goals) >= 2 * attempts  # approach and act of every attempt (and the way back home between)
    assert result.steps == simulated(3).steps  # the robot did every motion: the run is the simulated one
    assert len(fake.heartbeats) > 0 and session.driver.heartbeats == len(fake.heartbeats)


@pytest.mark.realtime
def test_stop_cancels_the_goal_and_the_attempt_is_done_again_after_continue(fake):
    fake.options.speed = 2.0  # the goal runs long enough to be caught
    session = feeding(fake)

    def press():  # the way the tablet does, while the robot executes the first goal
        wait_for(lambda: any(g.status == "executing" for g in fake.goals), what="a goal")
        time.sleep(0.1)
        session.control.stop("tablet")
        wait_for(lambda: "motion_stopped" in [e["event"] for e in events(session)], what="the stopped motion")
        fake.options.speed = 20.0  # the rest of the run at the fixture's pace: only this goal had to be long
        time.sleep(0.3)
        session.control.resume("tablet")

    threading.Thread(target=press, daemon=True).start()
    result = session.run()
    session.driver.close()
    cancelled = [g for g in fake.goals if g.status == "canceled"]
    assert len(cancelled) == 1 and cancelled[0].cancel_received_at is not None
    assert cancelled[0].cancel_received_at - cancelled[0].received_at < cancelled[0].times[-1] / 2.0
    log = events(session)
    kinds = [e["event"] for e in log]
    i = kinds.index("motion_stopped")
    assert log[i - 1]["event"] == "stop" and log[i]["source"] == "tablet"
    assert kinds[i + 1:i + 4] == ["continue", "safe_motion", "motion"]
    after = [g for g in fake.goals if g.received_at > cancelled[0].ended_at]
    assert after and after[0].status == "succeeded"  # the safe motion, from where the arm stopped
    assert np.max(np.abs(after[0].positions[-1] - HOME)) < 1e-6
    assert result.steps == simulated().steps


@pytest.mark.realtime
def test_a_fault_holds_the_run_until_it_is_cleared_and_continue_is_pressed(fake):
    session = feeding(fake)
    thread, out = run_in_thread(session)
    wait_for(lambda: any(g.status == "executing" for g in fake.goals), what="a goal")
    fake.inject_fault()
    wait_for(lambda: session.control.stopped_by == "robot", what="the hold")
    assert "internal fault" in session.control.reason
    goals = len(fake.goals)
    time.sleep(0.5)
    assert len(fake.goals) == goals  # held: nothing sent
    fake.clear_fault()
    time.sleep(0.3)
    assert session.control.stopped and len(fake.goals) == goals  # cleared, still held until Continue
    session.control.resume("monitor")
    result = finish(session, thread, out)
    stop = next(e for e in events(session) if e["event"] == "stop")
    assert stop["source"] == "robot" and "fault" in stop["reason"]
    assert next(e for e in events(session) if e["event"] == "motion_stopped")["source"] == "robot"
    assert result.steps == simulated().steps


@pytest.mark.realtime
@pytest.mark.parametrize("mode", ["close", "silent"])
def test_a_dropped_bridge_holds_the_run_reconnects_and_goes_on_only_after_continue(fake, mode):
    session = feeding(fake)
    thread, out = run_in_thread(session)
    wait_for(lambda: any(g.status == "executing" for g in fake.goals), what="a goal")
    driver = session.driver
    fake.drop(mode, down_s=1.0)
    wait_for(lambda: session.control.stopped_by == "robot", what="the hold")
    assert "lost the connection" in session.control.reason and fake.url in session.control.reason
    wait_for(lambda: driver.connected, timeout=20, what="the reconnection")
    goals = len(fake.goals)
    time.sleep(1.5)
    assert session.control.stopped and len(fake.goals) == goals  # back, and still held: nothing moves
    assert not any(h > time.monotonic() - 1.0 for h in fake.heartbeats)  # nor a heartbeat while held
    session.control.resume("monitor")
    result = finish(session, thread, out)
    assert result.steps == simulated().steps


@pytest.mark.realtime
def test_the_heartbeat_stops_the_moment_the_run_is_held(fake):
    session = feeding(fake)
    thread, out = run_in_thread(session)
    wait_for(lambda: any(g.status == "executing" for g in fake.goals), what="a goal")
    started = time.monotonic()
    wait_for(lambda: sum(h > started for h in fake.heartbeats) >= 11, timeout=5,
             what="ten heartbeats while the run may move")
    # at least 10 Hz while the run may move: the median gap, which one stall of this busy process
    # (a gap of 0.4 s seen on two cores running four test workers) does not move
    beats = [h for h in fake.heartbeats if h > started][:11]
    assert float(np.median(np.diff(beats))) <= 0.1
    pressed = time.monotonic()
    session.control.stop("tablet")
    time.sleep(1.0)
    late = [h for h in fake.heartbeats if h > pressed]
    assert len(late) <= 1  # at most the one already on the wire as Stop was pressed, at 20 Hz
    session.control.resume("tablet")
    finish(session, thread, out)
    assert any(h > pressed + 1.0 for h in fake.heartbeats)  # and again after Continue


@pytest.mark.subprocess
def test_when_the_run_is_killed_the_heartbeat_stops_and_the_robots_watchdog_cancels_the_goal(fake, tmp_path):
    config = feeding_yaml(fake, tmp_path / "feeding_ros2.yaml", steps=3)
    fake.options.speed = 0.5  # a slow arm: the goal is still running when the run dies
    fake.options.watchdog_s = 0.5  # ADA's (the shipped watchdog's is 0.4: tests/test_watchdog_fake_robot.py)
    process = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "run", str(config), "--quiet"],
                               cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: any(g.status == "executing" for g in fake.goals), timeout=60, what="a goal")
        time.sleep(0.3)
        os.kill(process.pid, signal.SIGKILL)
        killed = time.monotonic()
        process.wait(10)
        goal = next(g for g in fake.goals if g.ended_at is None or g.status == "canceled")
        wait_for(lambda: goal.status == "canceled", timeout=5, what="the watchdog")
    finally:
        if process.poll() is None:
            process.kill()
    assert goal.reason.startswith("canceled by the watchdog: no heartbeat")
    assert not any(h > killed + 0.05 for h in fake.heartbeats)
    assert goal.ended_at - fake.heartbeats[-1] <= fake.options.watchdog_s + 0.1


@pytest.mark.subprocess
@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
def test_ctrl_c_of_a_run_in_the_terminal_during_a_motion_cancels_it_at_once(fake, tmp_path, signum, code):
    # empc run without --ui: the signal comes out of the driver's wait for its goal in the
    # terminal's thread; the session stops the run (the goal is cancelled and the cancel
    # awaited) before the process ends, long before the robot's watchdog would miss the heartbeat,
    # and nothing is sent after it (no way home: the run ended early)
    config = feeding_yaml(fake, tmp_path / "feeding_ros2.yaml", steps=3)
    fake.options.speed = 0.5  # a slow arm: the goal is still running when the signal comes
    fake.options.watchdog_s = 30.0  # (not the robot's watchdog: the run's own cancel)
    log = tmp_path / "run.jsonl"
    process = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "run", str(config), "--quiet", "--log", str(log)],
                               cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: any(g.status == "executing" and g.accepted_at for g in fake.goals), timeout=60,
                 what="a goal")
        time.sleep(0.3)
        goal = next(g for g in fake.goals if g.status == "executing")
        process.send_signal(signum)
        sent = time.monotonic()
        exit_code = process.wait(20)
        exited = time.monotonic()
        said = process.stderr.read()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert exit_code == code, said
    assert goal.status == "canceled" and sent < goal.cancel_received_at < goal.ended_at < exited
    assert goal.ended_at - sent < 2.0, "cancelled at once, not by the robot's watchdog"
    assert [g for g in fake.goals if g.received_at > sent] == [], "nothing was sent after the signal"
    assert "interrupted: the arm was told to stop where it is and will not move by itself" in said
    events = [json.loads(line) for line in log.read_text().splitlines()]
    stops = [e for e in events if e["event"] == "stop"]
    assert [(e["source"], e["before"]) for e in stops] == [("operator", "end")]


# ---------------------------------------------------------------- what the driver must not send


def move(start, offset=0.3, joint=0):
    chain = load_robot("kinova_gen3")
    goal = np.array(start, dtype=float)
    goal[joint] += offset
    return Motion("skewer", GEN3, (("approach", plan_joint_motion(chain, start, goal, dt=0.02)),))


def test_a_motion_that_does_not_start_where_the_arm_is_is_not_sent(fake):
    driver, control = direct(fake)
    wait_for(lambda: driver._state is not None, what="a joint state")
    elsewhere = np.array(HOME) + [0.3, 0, 0, 0, 0, 0, 0]
    outcome = driver.run(move(elsewhere))
    driver.close()
    assert outcome.stopped and fake.goals == []
    assert control.stopped_by == "robot"
    assert "the arm is 0.300 rad from where the skewer approach motion starts (joint_1" in control.reason


@pytest.mark.realtime
def test_a_goal_the_robot_refuses_or_that_runs_too_long_holds_the_run(fake):
    driver, control = direct(fake, goal_timeout_factor=1.0, goal_timeout_margin_s=0.2)
    wait_for(lambda: driver._state is not None, what="a joint state")
    fake.options.speed = 0.2  # five times slower than planned: past its time limit
    outcome = driver.run(move(HOME))
    assert outcome.stopped and "did not finish within" in control.reason
    assert fake.goals[-1].status == "canceled"  # the driver cancelled it
    control.resume("monitor")
    fake.options.speed = 20.0
    wait_for(lambda: np.max(np.abs(np.array(driver.live_positions(GEN3)) - fake.positions)) < 1e-6,
             what="the arm's state")
    chain = load_robot("kinova_gen3")
    here = fake.positions.copy()
    fast = plan_joint_motion(chain, here, here + [0.3, 0, 0, 0, 0, 0, 0], dt=0.02)
    factor = 2.0 / np.max(np.abs(fast.velocities) / chain.velocity_limits)  # twice the fastest joint's limit
    rushed = type(fast)(fast.times / factor, fast.positions, fast.velocities * factor)
    driver.close()
    driver, control = direct(fake, chain=True)  # (the robot model: its limits)
    wait_for(lambda: driver._state is not None, what="a joint state")
    sent = len(fake.goals)
    outcome = driver.run(Motion("skewer", GEN3, (("approach", rushed),)))
    driver.close()
    # the trajectory controller checks no speed (ros2_controllers' validate_trajectory_msg): the driver refuses it
    assert outcome.stopped and len(fake.goals) == sent
    assert control.reason.startswith("the skewer approach motion would move joint_1 at ")
    assert "faster than its limit 1.40 rad/s (at most 1.1 times it), so it was not sent" in control.reason
    driver, control = direct(fake)
    wait_for(lambda: driver._state is not None, what="a joint state")
    fake.options.like = "plain"  # a rosbridge that answers a rejected goal (kortex mode: tests/test_kortex_rehearsal.py)
    fake.press_estop()  # (an e-stop the driver is not told of: estop_topic unset)
    outcome = driver.run(Motion("skewer", GEN3, (("approach", fast),)))
    driver.close()
    assert outcome.stopped and control.reason == ("the robot refused the skewer approach motion: goal rejected: the "
                                                  "e-stop is pressed")


def test_a_skill_mapped_to_an_action_of_its_own_is_one_goal_filled_from_its_template(fake):
    fake.options.skills = {"/AcquireFood": {"type": "ada_feeding_msgs/action/AcquireFood", "duration_s": 0.4,
                                            "result": {"success": True}}}
    from empc_core.rehearse.fake_robot import FakeSkill

    fake.options.skills = {k: FakeSkill(**v) for k, v in fake.options.skills.items()}
    skills = {"skewer": {"action": "/AcquireFood", "type": "ada_feeding_msgs/action/AcquireFood",
                         "goal": {"food": "${food}", "points": "${points_m}", "plan": "${trajectory}"},
                         "success_field": "success"}}
    driver, control = direct(fake, skills=skills)
    motion = move(HOME)
    motion = Motion("skewer", GEN3, motion.segments, {"food": "turkey", "points_m": [[0.4, 0.0, 0.03]]}, "turkey_1")
    outcome = driver.run(motion)
    assert outcome.done
    goal = fake.goals[-1]
    assert goal.action == "/AcquireFood" and goal.args["food"] == "turkey"
    assert goal.args["points"] == [[0.4, 0.0, 0.03]] and goal.args["plan"]["joint_names"] == list(GEN3)
    outcome = driver.run(Motion("skewer", GEN3, motion.segments, {"points_m": []}, "turkey_1"))
    driver.close()
    assert outcome.stopped and "asks for ${food}; the skewer motion has points_m" in control.reason


def test_without_rosbridge_the_driver_says_what_to_check():
    driver = Ros2Driver(Ros2DriverOptions(url="ws://127.0.0.1:9", connect_timeout_s=1))
    with pytest.raises(DriverError, match=r"cannot reach rosbridge at ws://127.0.0.1:9 within 1 s: is "
                                          r"rosbridge_server running there"):
        driver.begin_run(DriverRun(RunControl()))
    driver.close()


def test_the_driver_options_are_validated():
    from empc_core.errors import ConfigError

    with pytest.raises(ConfigError, match=r"<test>: driver.options.url: url must be a WebSocket address, "
                                          r"ws://HOST:PORT or wss://HOST:PORT \(got 'http://127.0.0.1:9090'\)"):
        build_session(parse_run_config({"domain": {"name": "feeding"}, "driver": {"name": "ros2", "options": {
            "url": "http://127.0.0.1:9090"}}}), "<test>")
    with pytest.raises(ConfigError, match=r"driver.options.heartbeat_hz: Input should be greater than or equal "
                                          r"to 10"):
        build_session(parse_run_config({"domain": {"name": "feeding"}, "driver": {"name": "ros2", "options": {
            "heartbeat_hz": 5}}}), "<test>")


# ---------------------------------------------------------------- the two commands of docs/robots.md


@pytest.mark.subprocess
def test_configs_feeding_ros2_runs_against_the_fake_robot_command(tmp_path):
    """``empc fake-robot configs/feeding_ros2.yaml`` and ``empc run configs/feeding_ros2.yaml``,
    on a free port (the config's own 9090 may be taken) and with 2 steps."""
    import re

    import yaml

    config = ROOT / "configs" / "feeding_ros2.yaml"
    fake = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "fake-robot", str(config), "--port", "0",
                             "--speed", "20"], cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        first = fake.stdout.readline() + fake.stdout.readline()
        match = re.search(r"rehearsal tool, not ROS\): kinova_gen3 \(7 joints\) at its home pose, rosbridge "
                          r"protocol on (ws://127\.0\.0\.1:\d+)", first)
        assert match, first
        data = yaml.safe_load(config.read_text())
        data["driver"]["options"]["url"] = match.group(1)
        data["task"] = {"steps": 2}
        copy = tmp_path / "feeding_ros2.yaml"
        copy.write_text(yaml.safe_dump(data))
        run = subprocess.run([sys.executable, "-m", "empc_core.cli", "run", str(copy)], cwd=ROOT,
                             capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr
        assert "Skill Success" in run.stdout
        fake.stdin.write("status\nquit\n")
        fake.stdin.flush()
        out = fake.communicate(timeout=20)[0]
    finally:
        if fake.poll() is None:
            fake.kill()
    assert "succeeded" in out and "no goal executing" in out


@pytest.mark.subprocess
def test_the_fake_robot_command_refuses_what_it_cannot_stand_in_for(tmp_path):
    run = subprocess.run([sys.executable, "-m", "empc_core.cli", "fake-robot", str(ROOT / "configs" / "feeding.yaml")],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert run.returncode == 2
    assert run.stderr.strip() == (f"error: {ROOT / 'configs' / 'feeding.yaml'}: driver: the fake robot stands in "
                                  "for the ros2 driver's robot; this run config has driver None")
    run = subprocess.run([sys.executable, "-m", "empc_core.cli", "fake-robot", "--host", "0.0.0.0"],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "host '0.0.0.0' is not a loopback address" in run.stderr
