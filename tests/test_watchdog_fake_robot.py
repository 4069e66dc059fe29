"""The robot-side watchdog's logic (ros2/empc_watchdog) run by the fake robot, on loopback: empc
killed mid-motion and the goal cancelled within 0.5 s; a goal sent while the heartbeat is silent
cancelled; cancels that fail retried, then the trajectory controller deactivated and refusing
goals until it is reactivated by hand."""

from __future__ import annotations

import asyncio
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

from empc_watchdog import CancelRequest, SwitchRequest  # noqa: E402

from empc_core.drivers import DriverRun, Motion  # noqa: E402
from empc_core.rehearse.fake_robot import FakeRobot, FakeRobotOptions  # noqa: E402
from empc_core.rehearse.fake_watchdog import FakeWatchdog  # noqa: E402
from empc_core.drivers.goals import follow_joint_trajectory_goal  # noqa: E402
from empc_core.rehearse.rehearsal import fake_robot_from  # noqa: E402
from empc_core.drivers.ros2 import Ros2Driver, Ros2DriverOptions  # noqa: E402
from empc_core.plugins import load_robot  # noqa: E402
from empc_core.robots import plan_joint_motion  # noqa: E402
from empc_core.run_control import RunControl  # noqa: E402
from empc_core.robots.kinova_gen3 import HOME  # noqa: E402
from robot_harness import GEN3, feeding_yaml, TRAJECTORY, direct, start_fake_robot  # noqa: E402
from robot_harness import wait_for as harness_wait_for  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TRAJ = TRAJECTORY


def wait_for(predicate, timeout=15.0, what="it"):
    harness_wait_for(predicate, timeout, what, poll=0.005)


@pytest.fixture
def fake():
    robot = start_fake_robot()
    yield robot
    robot.stop()


def trajectory(offset=0.3, joint=0, start=HOME):
    goal = np.array(start, dtype=float)
    goal[joint] += offset
    return plan_joint_motion(load_robot("kinova_gen3"), np.array(start, dtype=float), goal, dt=0.02)


def requests(fake, kind, after=0.0):
    return [(t, r) for t, r in fake.watchdog.requests if isinstance(r, kind) and t >= after]


@pytest.mark.realtime
@pytest.mark.subprocess
def test_empc_killed_mid_motion_the_watchdog_cancels_the_goal_within_half_a_second(fake, tmp_path):
    assert fake.options.watchdog_s == 0.4  # the shipped watchdog's heartbeat_timeout_s
    config = feeding_yaml(fake, tmp_path / "feeding_ros2.yaml", steps=3)
    fake.options.speed = 0.5  # a slow arm: the goal still runs when empc dies
    process = subprocess.Popen([sys.executable, "-m", "empc_core.cli", "run", str(config), "--quiet"],
                               cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(lambda: any(g.status == "executing" for g in fake.goals), timeout=60, what="a goal")
        time.sleep(0.3)
        goal = next(g for g in fake.goals if g.status == "executing")
        os.kill(process.pid, signal.SIGKILL)
        killed = time.monotonic()
        process.wait(10)
        wait_for(lambda: goal.status != "executing", timeout=5, what="the watchdog")
        moving_at_cancel = fake.positions.copy()
        time.sleep(0.2)
    finally:
        if process.poll() is None:
            process.kill()
    (cancelled_at, cancel), *_ = requests(fake, CancelRequest, after=killed)
    last_beat = fake.heartbeats[-1]
    assert last_beat <= killed + 0.05  # nothing heard from a dead process
    assert cancel.action == TRAJ
    assert cancelled_at - last_beat > 0.4  # not before the heartbeat is lost ...
    assert cancelled_at - killed <= 0.5  # ... and within 0.5 s of empc's death
    assert goal.status == "canceled" and goal.reason.startswith("canceled by the watchdog: no heartbeat for 0.4")
    assert goal.ended_at - killed <= 0.5
    assert np.allclose(fake.positions, moving_at_cancel)  # the arm stays where the cancel stopped it
    assert requests(fake, SwitchRequest) == []  # the cancel was answered and the goal ended: no last resort


def send_goal_without_heartbeat(fake, goal_id="rogue:1", timeout=5.0):
    """A client that sends a trajectory goal and never a heartbeat; the result it gets
    (TimeoutError when none comes within ``timeout`` [s])."""
    from websockets.sync.client import connect

    with connect(fake.url) as ws:
        ws.send(json.dumps({"op": "send_action_goal", "id": goal_id, "action": TRAJ,
                            "action_type": "control_msgs/action/FollowJointTrajectory",
                            "args": follow_joint_trajectory_goal(trajectory(), GEN3), "feedback": False}))
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            message = json.loads(ws.recv(timeout=max(0.01, deadline - time.monotonic())))
            if message.get("op") == "action_result":
                return message
    raise AssertionError("no result")


@pytest.mark.realtime
def test_a_goal_sent_while_the_heartbeat_is_silent_is_accepted_by_the_controller_and_cancelled(fake):
    fake.options.speed = 1.0  # a goal of seconds: on a loaded machine one of 0.1 s could end before any check
    result = send_goal_without_heartbeat(fake)
    (record,) = fake.goals
    assert result["status"] == 5  # CANCELED
    assert record.status == "canceled" and record.reason == "canceled by the watchdog: no heartbeat yet"
    notes = [(round(t - record.received_at, 3), text) for t, text in fake.log]
    assert record.ended_at - record.received_at < 0.5, notes  # at the watchdog's next checks (every 0.02 s; the 0.5 s)
    assert any("accepted on " + TRAJ + " before any heartbeat: cancelling" in text for _, text in fake.log)


def driver_for(fake):
    return direct(fake)


@pytest.mark.realtime
def test_cancels_that_fail_are_retried_then_the_controller_is_deactivated_and_refuses_goals_until_reactivated(fake):
    fake.options.speed = 1.0
    fake.watchdog.rehearse_cancels("rejected", "unanswered", "rejected")
    driver, control = driver_for(fake)
    import threading

    motion = Motion("skewer", GEN3, (("approach", trajectory(offset=1.0)),))
    outcome = {}
    thread = threading.Thread(target=lambda: outcome.setdefault("o", driver.execute(motion)), daemon=True)
    thread.start()
    wait_for(lambda: any(g.status == "executing" for g in fake.goals), what="the goal")
    goal = fake.goals[-1]
    lost = time.monotonic()
    driver._closed.set()  # the heartbeat stops (empc hangs), the goal goes on: as rosbridge leaves it
    wait_for(lambda: goal.status != "executing", timeout=5, what="the last resort")
    thread.join(5)
    driver.close()
    cancels = requests(fake, CancelRequest, after=lost)
    (switched_at, switch), = requests(fake, SwitchRequest, after=lost)
    assert [r.action for _, r in cancels] == [TRAJ] * 3
    assert (switch.service, switch.deactivate, switch.strictness) == (
        "/controller_manager/switch_controller", ("joint_trajectory_controller",), 2)
    assert goal.status == "aborted" and goal.reason == "Current goal cancelled during deactivate transition."
    assert switched_at - cancels[0][0] < 1.0  # rejected, 0.25 s unanswered, rejected: then at once
    assert not fake.watchdog.controller_active
    notes = [text for _, text in fake.log]
    assert any("reactivate it by hand: ros2 control switch_controllers --activate joint_trajectory_controller" in n
               for n in notes)
    assert outcome["o"].status == "stopped"  # the driver holds the run: the robot aborted its motion

    driver, control = driver_for(fake)  # empc again: the controller refuses goals until reactivated by hand
    try:
        start = fake.positions.copy()
        refused = driver.execute(Motion("skewer", GEN3, (("approach", trajectory(offset=0.1, start=start)),)))
        assert refused.status == "stopped"
        record = fake.goals[-1]  # refused by the controller; rosbridge 2.1 (kortex mode) never answers a refusal
        assert record.status == "rejected" and "Can't accept new action goals. Controller is not running." in \
            record.reason and not record.answered
        assert "did not answer" in refused.reason
        assert control.stopped
        fake.watchdog.reactivate()
        control.resume("tablet")
        done = driver.execute(Motion("skewer", GEN3, (("approach", trajectory(offset=0.1, start=start)),)))
        assert done.status == "done"
    finally:
        driver.close()


class _Announcing:
    """Stands in for a fake robot whose rosapi lists internal subscribers."""

    def __init__(self, watchdog_s):
        self.options = FakeRobotOptions(port=0, watchdog_s=watchdog_s)
        self.heartbeats, self.goals, self.log, self.announced = [], [], [], []

    def add_internal_subscriber(self, topic, node_name, msg_type=None):
        self.announced.append((topic, node_name))
        assert msg_type in (None, "std_msgs/msg/Header")

    def _note(self, text):
        self.log.append(text)


@pytest.mark.parametrize("watchdog_s, announced", [(0.4, [("/empc/heartbeat", "/empc_watchdog")]), (0.0, [])])
def test_the_fake_robots_watchdog_is_announced_as_the_heartbeats_subscriber_only_when_it_runs(watchdog_s, announced):
    robot = _Announcing(watchdog_s)
    watchdog = FakeWatchdog(robot)

    async def briefly():
        task = asyncio.create_task(watchdog.run())
        await asyncio.sleep(0.05)
        task.cancel()

    # on a thread of its own, as the fake robot runs its loop: a browser test before this one in
    # the same worker leaves Playwright's loop running in the main thread, where asyncio.run refuses
    runner = threading.Thread(target=lambda: asyncio.run(briefly()))
    runner.start()
    runner.join(10)
    assert robot.announced == announced
    assert watchdog.requests == []  # no goal, no heartbeat: nothing to cancel
    assert (watchdog.logic is None) == (watchdog_s == 0)


def test_the_fake_robot_takes_the_watchdogs_parameters_from_its_options():
    fake, _ = fake_robot_from(None)
    assert fake.options.watchdog_s == 0.4
    fake.options.skills = {"/AcquireFood": {"type": "ada_feeding_msgs/action/AcquireFood"}}
    params = fake.watchdog.params()
    assert params.actions == (TRAJ, "/AcquireFood") and params.heartbeat_timeout_s == 0.4
    fake.options.watchdog_s = 0.1  # a shorter timeout checks at least twice within it
    assert fake.watchdog.params().check_period_s == 0.02
    fake.options.watchdog_s = 0.03
    assert fake.watchdog.params().check_period_s == 0.015
    with pytest.raises(ValueError, match="rehearsed cancel is 'rejected' or 'unanswered', not 'lost'"):
        fake.watchdog.rehearse_cancels("lost")


def test_the_fake_robots_terminal_reactivates_the_controller_after_the_last_resort():
    import io

    from empc_core.rehearse.rehearsal import _console

    fake, _ = fake_robot_from(None)
    fake.watchdog.controller_active = False  # as the last resort leaves it
    out = io.StringIO()
    _console(fake, io.StringIO("status\nreactivate\nstatus\n"), out)
    first, reactivated, second = out.getvalue().splitlines()
    assert "trajectory controller deactivated, " in first
    assert reactivated == "fake robot: the trajectory controller is active"
    assert "deactivated" not in second and fake.watchdog.controller_active


def test_options_the_watchdog_cannot_run_with_are_refused_and_a_watchdog_that_fails_refuses_every_goal(fake):
    from empc_core.errors import EmpcError

    with pytest.raises(EmpcError, match="fake robot: its watchdog cannot run with these options: parameter "
                                        "heartbeat_topic: 'empc/heartbeat' is not allowed; a name starting with /"):
        FakeRobot(load_robot("kinova_gen3"), HOME, FakeRobotOptions(port=0, heartbeat_topic="empc/heartbeat"))
    fake.options.heartbeat_topic = "empc/heartbeat"  # changed while it serves: its next check fails
    wait_for(lambda: fake.watchdog.failed, timeout=10, what="the watchdog to fail")
    fake.options.like = "plain"  # a rosbridge that answers a refused goal (#1139): the refusal's words reach the client
    result = send_goal_without_heartbeat(fake)
    assert result["result"] is False and "the watchdog stopped working (ValueError: parameter heartbeat_topic" in \
        result["values"]
    fake.options.like = "kortex"  # rosbridge 2.1: no reply, the refusal only in the robot's record
    with pytest.raises(TimeoutError):
        send_goal_without_heartbeat(fake, goal_id="rogue:2", timeout=0.5)
    record = fake.goals[-1]
    assert record.status == "rejected" and not record.answered
    assert "the watchdog stopped working (ValueError: parameter heartbeat_topic" in record.reason


@pytest.mark.realtime
def test_a_skill_goal_is_cancelled_by_the_watchdog_too(fake):
    from empc_core.rehearse.fake_robot import FakeSkill

    fake.options.skills = {"/AcquireFood": FakeSkill(type="ada_feeding_msgs/action/AcquireFood", duration_s=30)}
    control = RunControl()
    driver = Ros2Driver(Ros2DriverOptions(url=fake.url, connect_timeout_s=5, skills={
        "skewer": {"action": "/AcquireFood", "type": "ada_feeding_msgs/action/AcquireFood"}}))
    driver.begin_run(DriverRun(control))
    import threading

    thread = threading.Thread(target=lambda: driver.execute(Motion("skewer", GEN3, ())), daemon=True)
    thread.start()
    try:
        wait_for(lambda: any(g.status == "executing" for g in fake.goals), what="the skill goal")
        goal = fake.goals[-1]
        assert goal.action == "/AcquireFood"
        lost = time.monotonic()
        driver._closed.set()  # the heartbeat stops
        wait_for(lambda: goal.status != "executing", timeout=3, what="the watchdog")
    finally:
        driver.close()
        thread.join(5)
    assert goal.status == "canceled" and goal.reason.startswith("canceled by the watchdog: no heartbeat for 0.4")
    assert sorted(r.action for _, r in requests(fake, CancelRequest, after=lost)) == ["/AcquireFood", TRAJ]
    assert goal.ended_at - fake.heartbeats[-1] < 0.4 + 0.1


@pytest.mark.realtime
def test_without_cancel_the_clients_cancels_are_dropped_and_the_watchdog_still_cancels():
    # `without: [cancel]` is a rosbridge that drops every client cancel; the watchdog calls the
    # action's own cancel service, which works (so preflight's stop check can fail while it does)
    import threading

    fake = start_fake_robot(without=["cancel"], speed=1.0)
    try:
        driver, control = direct(fake, chain=True, cancel_timeout_s=1.5)
        motion = Motion("skewer", GEN3, (("approach", trajectory(offset=0.6)),))
        thread = threading.Thread(target=lambda: driver.run(motion), daemon=True)
        thread.start()
        wait_for(lambda: any(g.status == "executing" and g.accepted_at for g in fake.goals), what="the goal")
        goal = fake.goals[-1]
        control.stop("tablet")  # Stop: its cancels are dropped, and the heartbeat stops
        wait_for(lambda: goal.status != "executing", timeout=5, what="the watchdog")
        thread.join(5)
        driver.close()
    finally:
        fake.stop()
    assert goal.cancel_received_at is not None  # the client's cancel came, and was dropped
    assert goal.status == "canceled" and goal.reason.startswith("canceled by the watchdog: no heartbeat for 0.4")
    assert goal.ended_at - fake.heartbeats[-1] < 0.4 + 0.1
