"""``empc preflight``: against the fake robot every check passes; each fails with its own message
when the fake robot is started without that part (issue 27)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("roslibpy")
pytest.importorskip("websockets")

from empc_core.rehearse.fake_robot import FakeRobot, FakeRobotOptions  # noqa: E402
from empc_core.drivers.preflight import CHECKS, preflight  # noqa: E402
from empc_core.plugins import load_robot  # noqa: E402
from empc_core.robots.kinova_gen3 import HOME  # noqa: E402

pytestmark = [pytest.mark.realtime]

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "feeding_ros2.yaml"


def config_for(url: str, tmp_path: Path, **options) -> Path:
    data = yaml.safe_load(CONFIG.read_text())
    data["driver"]["options"].update(url=url, rosapi_timeout_s=1, **options)
    path = tmp_path / "feeding_ros2.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def checked(tmp_path, home=HOME, prepare=None, driver=None, **options):
    """The checks against a fake robot of ``options`` (``prepare(fake)`` once it serves; ``driver``:
    the driver's options)."""
    fake = FakeRobot(load_robot("kinova_gen3"), home, FakeRobotOptions(port=0, **options))
    fake.start()
    try:
        if prepare is not None:
            prepare(fake)
        checks, ok = preflight(config_for(fake.url, tmp_path, **(driver or {})))
    finally:
        fake.stop()
    return {c.name: c for c in checks}, ok


def test_every_check_passes_against_the_fake_robot(tmp_path):
    checks, ok = checked(tmp_path)
    assert ok and list(checks) == list(CHECKS)
    assert all(c.status == "ok" for c in checks.values()), [c.line for c in checks.values()]
    assert checks["rosapi"].detail.startswith("ROS 2 humble")
    assert checks["topics"].detail == ("/joint_states (sensor_msgs/msg/JointState), /fault_controller/internal_fault "
                                       "(example_interfaces/msg/Bool)")
    assert checks["watchdog"].detail == "/empc_watchdog subscribes to /empc/heartbeat"
    assert checks["stop"].detail.startswith("Stop → cancel confirmed in ")


@pytest.mark.parametrize("part, failing, message", [
    ("rosapi", "rosapi", "rosapi did not answer /rosapi/get_ros_version within 1 s"),
    # (the driver subscribes before the checks: rosapi lists the topic, and nothing publishes it)
    ("joint_states", "topics", "nothing on the robot publishes topic /joint_states (expected "
                               "sensor_msgs/msg/JointState; rosapi lists no publisher for it"),
    ("fault_topic", "topics", "nothing on the robot publishes topic /fault_controller/internal_fault (expected "
                              "example_interfaces/msg/Bool; rosapi lists no publisher for it"),
    ("trajectory_action", "actions", "action /joint_trajectory_controller/follow_joint_trajectory has no server"),
    ("watchdog", "watchdog", "nothing on the robot subscribes to the heartbeat /empc/heartbeat"),
    ("cancel", "stop", "the robot did not report the goal cancelled within 2 s of Stop"),
])
def test_each_check_fails_with_its_own_message_without_its_part(tmp_path, part, failing, message):
    checks, ok = checked(tmp_path, without=[part])
    assert not ok
    assert checks[failing].status == "FAIL" and message in checks[failing].detail, checks[failing].line
    if part == "joint_states":  # and the freshness check says so too, in its own words
        assert checks["joint states"].status == "FAIL"
        assert checks["joint states"].detail.startswith("no joint state of joint_1, joint_2")
    if part == "fault_topic":  # and says what likely causes it
        assert "starts fault_controller only with use_internal_bus_gripper_comm:=true" in checks[failing].detail
    earlier = CHECKS[:CHECKS.index(failing)]
    assert all(checks[name].status == "ok" for name in earlier)


def test_the_watchdog_check_wants_the_watchdogs_own_node_not_any_subscriber(tmp_path):
    def recorder(fake):  # `ros2 bag record -a` subscribes to every topic, the heartbeat too
        fake.add_internal_subscriber("/empc/heartbeat", "/rosbag2_recorder", "std_msgs/msg/Header")

    checks, ok = checked(tmp_path, prepare=recorder)
    assert ok and checks["watchdog"].detail == ("/empc_watchdog subscribes to /empc/heartbeat; also /rosbag2_recorder "
                                                "(not the watchdog)")
    checks, ok = checked(tmp_path, prepare=recorder, without=["watchdog"])
    assert not ok and checks["watchdog"].status == "FAIL"
    assert checks["watchdog"].detail.startswith(
        "the watchdog /empc_watchdog does not subscribe to the heartbeat /empc/heartbeat; rosapi lists "
        "/rosbag2_recorder, which is not the watchdog: without the watchdog the arm does not stop")
    assert "set the driver's watchdog_node to its node's full name" in checks["watchdog"].detail
    checks, ok = checked(tmp_path, driver={"watchdog_node": "/lab/empc_watchdog"})
    assert not ok and checks["watchdog"].detail.startswith(
        "the watchdog /lab/empc_watchdog does not subscribe to the heartbeat /empc/heartbeat; rosapi lists "
        "/empc_watchdog, which is not the watchdog")


def test_the_stop_check_fails_when_every_client_cancel_is_dropped_though_the_watchdog_works(tmp_path):
    # the watchdog cancels when the heartbeat stops (0.4 s): the check keeps the heartbeat beating
    # until the cancel is confirmed or timed out, so only Stop's own cancel can pass it
    held = {}
    checks, ok = checked(tmp_path, prepare=lambda fake: held.update(fake=fake), without=["cancel"])
    fake = held["fake"]
    assert not ok and checks["stop"].status == "FAIL", checks["stop"].line
    assert checks["stop"].detail.startswith("the robot did not report the goal cancelled within 2 s of Stop")
    hold = fake.goals[-1]
    # Stop's cancel came and was dropped; the goal ran out its 2 s holding the arm, the watchdog silent
    assert hold.cancel_received_at is not None and hold.status == "succeeded", (hold.status, hold.reason)
    assert not [t for t, _ in fake.watchdog.requests if hold.received_at < t < hold.ended_at]


def test_a_wrongly_typed_fault_topic_and_an_arm_away_from_home_fail_their_checks(tmp_path):
    checks, ok = checked(tmp_path, fault_topic_type="std_msgs/msg/Bool")
    assert not ok and checks["topics"].detail == (
        "topic /fault_controller/internal_fault is std_msgs/msg/Bool, not example_interfaces/msg/Bool (set the "
        "driver's option to the robot's type, or fix the robot's configuration)")
    checks, ok = checked(tmp_path, home=np.array(HOME) + [0.2, 0, 0, 0, 0, 0, 0])
    assert not ok and checks["start pose"].status == "FAIL"
    assert checks["start pose"].detail == ("the arm is 0.200 rad from the home pose at most (joint_1; allowed "
                                           "0.05 rad)")
    assert checks["stop"].status == "ok"


def test_without_rosbridge_the_first_check_fails_and_the_rest_are_skipped(tmp_path):
    checks, ok = preflight(config_for("ws://127.0.0.1:9", tmp_path, connect_timeout_s=1))
    assert not ok and checks and checks[0].name == "rosbridge" and checks[0].status == "FAIL"
    assert "cannot reach rosbridge at ws://127.0.0.1:9 within 1 s" in checks[0].detail
    assert [c.status for c in checks[1:]] == ["skip"] * (len(CHECKS) - 1)


@pytest.mark.subprocess
def test_the_command_prints_one_line_per_check_and_exits_non_zero_on_a_failure(tmp_path):
    fake = FakeRobot(load_robot("kinova_gen3"), HOME, FakeRobotOptions(port=0))
    fake.start()
    try:
        config = config_for(fake.url, tmp_path)
        run = subprocess.run([sys.executable, "-m", "empc_core.cli", "preflight", str(config)], cwd=ROOT,
                             capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stdout + run.stderr
        lines = run.stdout.splitlines()
        assert lines[0] == f"preflight of {config}" and lines[-1] == "ready: every check passed"
        assert [line.split()[0] for line in lines[1:-1]] == ["ok"] * len(CHECKS)
        fake.options.without = ["watchdog"]
        fake.remove_internal_subscriber("/empc/heartbeat", "/empc_watchdog")
        run = subprocess.run([sys.executable, "-m", "empc_core.cli", "preflight", str(config)], cwd=ROOT,
                             capture_output=True, text=True, timeout=120)
    finally:
        fake.stop()
    assert run.returncode == 1 and run.stdout.splitlines()[-1] == "not ready: watchdog"
    assert "FAIL  watchdog: nothing on the robot subscribes to the heartbeat /empc/heartbeat" in run.stdout
