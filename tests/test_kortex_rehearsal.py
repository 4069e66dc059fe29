"""The ros2 driver against the fake robot like ros2_kortex behind rosbridge 2.1 (issue 27), on
loopback: wrapped joint readings, the fault controller's example_interfaces/msg/Bool, a
controller that reports success while faulted, no reply to a rejected goal, an early cancel
dropped, rosapi's view of the graph."""

from __future__ import annotations

import math
import signal
import threading
import time

import numpy as np
import pytest

pytest.importorskip("roslibpy")
pytest.importorskip("websockets")

from empc_core.drivers import DriverError, DriverRun, Motion  # noqa: E402
from empc_core.drivers.joints import unwrap_near, wrap_to_pi  # noqa: E402
from empc_core.drivers.ros2 import Ros2Driver, Ros2DriverOptions, goal_id  # noqa: E402
from empc_core.operator_signals import OperatorSignal  # noqa: E402
from empc_core.plugins import load_robot  # noqa: E402
from empc_core.robots import plan_joint_motion  # noqa: E402
from empc_core.run_control import RunControl  # noqa: E402
from empc_core.runner import build_session  # noqa: E402
from empc_core.robots.kinova_gen3 import HOME  # noqa: E402
from robot_harness import GEN3, TRAJECTORY, events, feeding, feeding_config, finish, run_in_thread, simulated, start_fake_robot, wait_for  # noqa: E402
from robot_harness import direct as harness_direct  # noqa: E402

pytestmark = [pytest.mark.realtime]

CONTINUOUS = np.array([True, False, True, False, True, False, True])
PAST_PI = np.array(HOME) + [0, 0, 0.01, 0, 0, 0, 0]  # joint_3 at 3.15, reported as -3.1332


def kortex(home=PAST_PI, **options):
    return start_fake_robot(home, **{"watchdog_s": 1.0, **options})


@pytest.fixture
def fake():
    robot = kortex()
    yield robot
    robot.stop()


def direct(fake, **options):
    return harness_direct(fake, chain=True, **options)


def trajectory_goals(fake):
    return [g for g in fake.goals if g.action == TRAJECTORY and g.positions.size]


def test_the_fake_robot_reports_joints_wrapped_like_kortex(fake):
    assert fake.positions[2] == pytest.approx(3.15)
    assert fake.reading()[2] == pytest.approx(3.15 - 2 * math.pi)  # -3.1332: ros2_kortex's read()
    assert fake.options.fault_topic_type == "example_interfaces/msg/Bool" and fake.options.state_hz == 1000.0


def test_a_whole_feeding_run_with_wrapped_readings_never_turns_a_joint_more_than_pi(fake):
    session = feeding(fake, steps=3)
    result = session.run()
    session.driver.close()
    goals = trajectory_goals(fake)
    assert goals and all(g.status == "succeeded" for g in goals), [(g.status, g.reason) for g in goals]
    assert any(g.start[2] < 0 for g in goals)  # joint_3 read past the wrap, on the other branch
    for g in goals:
        path = np.vstack([g.start, g.positions])
        assert np.max(np.abs(np.diff(path, axis=0))) <= math.pi
        assert np.max(np.abs(g.positions - g.start)) <= math.pi
    assert result.steps == simulated(3).steps
    # and the run ended with the arm back at its safe pose (the same branch as HOME once unwrapped)
    assert np.max(np.abs(unwrap_near(fake.reading(), HOME, CONTINUOUS) - HOME)) < 1e-6


def test_the_way_home_after_a_hold_takes_the_short_way(fake):
    fake.options.speed = 2.0
    session = feeding(fake)

    def press():
        wait_for(lambda: any(g.status == "executing" and g.accepted_at for g in fake.goals), what="a goal")
        time.sleep(0.2)
        session.control.stop("tablet")
        wait_for(lambda: "motion_stopped" in [e["event"] for e in events(session)], what="the stopped motion")
        fake.options.speed = 20.0
        session.control.resume("tablet")

    threading.Thread(target=press, daemon=True).start()
    result = session.run()
    session.driver.close()
    cancelled = next(g for g in fake.goals if g.status == "canceled")
    home = next(g for g in fake.goals if g.received_at > cancelled.ended_at)
    assert home.status == "succeeded"
    turn = np.max(np.abs(home.positions[:, 2] - home.start[2]))
    assert turn < 1.0, f"joint_3 turned {turn:.3f} rad on the way home"
    assert result.steps == simulated().steps


def test_a_fault_on_the_real_type_holds_the_run_within_200_ms_while_the_controller_reports_success(fake):
    fake.options.speed = 1.0
    session = feeding(fake)
    thread, out = run_in_thread(session)
    wait_for(lambda: any(g.status == "executing" and g.accepted_at for g in fake.goals), what="a goal")
    goal = next(g for g in fake.goals if g.status == "executing")
    faulted = time.monotonic()
    fake.inject_fault()
    wait_for(lambda: session.control.stopped_by == "robot", timeout=2, what="the hold")
    held = time.monotonic() - faulted
    assert held < 0.2, f"held {held * 1e3:.0f} ms after the fault"
    assert "internal fault (/fault_controller/internal_fault)" in session.control.reason
    assert goal.status != "aborted"  # kortex's controller does not abort on a fault (the driver cancelled it)
    fake.clear_fault()
    fake.options.speed = 20.0
    wait_for(lambda: not session.driver._fault, timeout=2, what="the cleared fault")
    wait_for(lambda: "motion_stopped" in [e["event"] for e in events(session)], what="the stopped motion")
    session.control.resume("monitor")
    result = finish(session, thread, out)
    assert result.steps == simulated().steps


def test_a_goal_the_arm_did_not_carry_out_is_not_a_success(fake):
    driver, control = direct(fake, fault_topic=None)  # a driver deaf to the fault: only the arm's position tells
    wait_for(lambda: driver._state is not None, what="a joint state")
    fake.inject_fault()  # kortex sends no commands; the controller still reports success
    here = unwrap_near(fake.reading(), HOME, CONTINUOUS)
    target = here + [0.3, 0, 0, 0, 0, 0, 0]
    outcome = driver.run(Motion("skewer", GEN3, (("approach", plan_joint_motion(load_robot("kinova_gen3"), here,
                                                                                   target, dt=0.02)),)))
    driver.close()
    assert fake.goals[-1].status == "succeeded"
    assert outcome.stopped and control.stopped_by == "robot"
    assert control.reason.startswith("the robot reports the skewer approach motion succeeded, yet the arm is 0.300 "
                                     "rad from where it ends (joint_1; at most 0.05 rad): it did not make the motion")
    # the controller went on commanding the motion's end; a goal to where the arm is made its command the arm's own
    # position, so clearing the fault (ros2_kortex sends the command at once) moves nothing
    anchor = fake.goals[-1]
    assert anchor.status == "succeeded" and anchor.positions.shape == (1, 7)
    np.testing.assert_allclose(anchor.positions[0], fake.reading(), atol=1e-9)
    assert "The controller now holds the arm where it is, so clearing a fault does not move it." in control.reason
    before = fake.positions.copy()
    fake.clear_fault()
    assert fake.jumps == []
    np.testing.assert_array_equal(fake.positions, before)


def _short_motion(fake, dq):
    here = unwrap_near(fake.reading(), HOME, CONTINUOUS)
    return Motion("skewer", GEN3, (("approach", plan_joint_motion(load_robot("kinova_gen3"), here, here + dq,
                                                                  dt=0.02)),))


def test_clearing_a_fault_moves_the_arm_to_a_goal_the_controller_reported_succeeded_like_kortex():
    # (the fake as ros2_kortex is: the trajectory controller holds a succeeded goal's last point as its command,
    # and the hardware sends it to the actuators once the fault is reset; a driver that checks nothing after the
    # goal, here one without joint states, leaves that command in place; at HOME no joint reads wrapped)
    fake = kortex(home=HOME)
    try:
        _jump_after_an_unchecked_goal(fake)
    finally:
        fake.stop()


def _jump_after_an_unchecked_goal(fake):
    driver, control = direct(fake, fault_topic=None, joint_states_topic=None)
    fake.inject_fault()
    before = fake.positions.copy()
    outcome = driver.run(_short_motion(fake, [0.3, 0, 0, 0, 0, 0, 0]))
    driver.close()
    assert outcome.done and fake.goals[-1].status == "succeeded"
    np.testing.assert_array_equal(fake.positions, before)  # the fault stopped it
    fake.clear_fault()
    assert len(fake.jumps) == 1
    _, was, now = fake.jumps[0]
    np.testing.assert_allclose(now - was, [0.3, 0, 0, 0, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(fake.positions, before + [0.3, 0, 0, 0, 0, 0, 0], atol=1e-9)
    assert any("the arm moved 0.300 rad at once" in line for _, line in fake.log)


def test_a_cancel_leaves_the_controller_holding_the_arm_where_it_stopped(fake):
    driver, control = direct(fake, fault_topic=None)
    wait_for(lambda: driver._state is not None, what="a joint state")
    fake.options.speed = 1.0
    motion = _short_motion(fake, [0.3, 0, 0, 0, 0, 0, 0])
    thread = threading.Thread(target=lambda: driver.run(motion), daemon=True)
    thread.start()
    wait_for(lambda: any(g.status == "executing" and g.accepted_at for g in trajectory_goals(fake)), what="a goal")
    fake.inject_fault()
    control.stop("tablet", "Stop")
    thread.join(10)
    driver.close()
    assert trajectory_goals(fake)[-1].status == "canceled"
    before = fake.positions.copy()
    fake.clear_fault()
    assert fake.jumps == []
    np.testing.assert_array_equal(fake.positions, before)


def test_a_stop_whose_cancel_the_robot_drops_still_leaves_the_arm_held_where_it_is():
    # Stop pressed during a goal a fault has stopped; every cancel of the client is lost, so the goal runs out
    # and the controller reports it succeeded with the arm short of its end: the driver holds it where it is
    robot = kortex(without=["cancel"], watchdog_s=0.0)
    try:
        robot.options.speed = 1.0
        driver, control = direct(robot, fault_topic=None, cancel_timeout_s=3.0, require_watchdog=False)
        wait_for(lambda: driver._state is not None, what="a joint state")
        motion = _short_motion(robot, [0.1, 0, 0, 0, 0, 0, 0])
        out = {}
        thread = threading.Thread(target=lambda: out.update(outcome=driver.run(motion)), daemon=True)
        thread.start()
        wait_for(lambda: any(g.status == "executing" and g.accepted_at for g in trajectory_goals(robot)),
                 what="a goal")
        robot.inject_fault()
        control.stop("tablet", "Stop")
        thread.join(10)
        driver.close()
        goals = trajectory_goals(robot)
        assert out["outcome"].stopped and goals[-2].status == "succeeded" and goals[-2].positions.shape[0] > 1
        assert goals[-1].status == "succeeded" and goals[-1].positions.shape == (1, 7)  # the goal that holds it
        before = robot.positions.copy()
        robot.clear_fault()
        assert robot.jumps == []
        np.testing.assert_array_equal(robot.positions, before)
    finally:
        robot.stop()


def test_a_wrongly_typed_or_missing_topic_refuses_the_start_naming_it():
    for options, message in [
        ({"fault_topic_type": "std_msgs/msg/Bool"},
         "topic /fault_controller/internal_fault is std_msgs/msg/Bool, not example_interfaces/msg/Bool"),
        ({"without": ["joint_states"]}, "topic /joint_states is missing (expected sensor_msgs/msg/JointState)"),
        ({"without": ["trajectory_action"]}, f"action {TRAJECTORY} has no server"),
        ({"without": ["watchdog"]}, "nothing on the robot subscribes to the heartbeat /empc/heartbeat"),
        ({"without": ["rosapi"]}, "rosapi did not answer /rosapi/get_ros_version within 1 s"),
    ]:
        robot = kortex(**options)
        try:
            driver = Ros2Driver(Ros2DriverOptions(url=robot.url, connect_timeout_s=5, rosapi_timeout_s=1))
            with pytest.raises(DriverError) as caught:
                driver.begin_run(DriverRun(RunControl()))
            driver.close()
            assert message in str(caught.value), (options, str(caught.value))
        finally:
            robot.stop()
    robot = kortex(without=["watchdog"])  # allowed on purpose
    try:
        driver = Ros2Driver(Ros2DriverOptions(url=robot.url, connect_timeout_s=5, require_watchdog=False))
        driver.begin_run(DriverRun(RunControl()))
        assert driver.connected and "no watchdog checked" in driver.link_state()
        driver.close()
    finally:
        robot.stop()


def test_only_the_watchdogs_own_node_on_the_heartbeat_lets_the_run_start():
    # rosapi lists every node subscribing: `ros2 bag record -a` is no watchdog
    fake = kortex(without=["watchdog"])
    try:
        fake.add_internal_subscriber("/empc/heartbeat", "/rosbag2_recorder", "std_msgs/msg/Header")
        driver = Ros2Driver(Ros2DriverOptions(url=fake.url, connect_timeout_s=5, rosapi_timeout_s=1))
        with pytest.raises(DriverError) as caught:
            driver.begin_run(DriverRun(RunControl()))
        driver.close()
    finally:
        fake.stop()
    assert ("the watchdog /empc_watchdog does not subscribe to the heartbeat /empc/heartbeat; rosapi lists "
            "/rosbag2_recorder, which is not the watchdog") in str(caught.value)
    assert "set the driver's watchdog_node to its node's full name" in str(caught.value)
    fake = kortex()  # the watchdog runs as /empc_watchdog; the lab said it runs under another name
    try:
        driver = Ros2Driver(Ros2DriverOptions(url=fake.url, connect_timeout_s=5, watchdog_node="/lab/empc_watchdog"))
        with pytest.raises(DriverError, match="the watchdog /lab/empc_watchdog does not subscribe to the heartbeat "
                                              "/empc/heartbeat; rosapi lists /empc_watchdog, which is not"):
            driver.begin_run(DriverRun(RunControl()))
        driver.close()
        fake.add_internal_subscriber("/empc/heartbeat", "/lab/empc_watchdog", "std_msgs/msg/Header")
        driver = Ros2Driver(Ros2DriverOptions(url=fake.url, connect_timeout_s=5, watchdog_node="/lab/empc_watchdog"))
        driver.begin_run(DriverRun(RunControl()))
        assert driver.watchdogs == ["/lab/empc_watchdog"]
        assert "watchdog heard (/lab/empc_watchdog subscribes to /empc/heartbeat)" in driver.link_state()
        driver.close()
    finally:
        fake.stop()
    with pytest.raises(ValueError, match="watchdog_node must be a node's full name"):
        Ros2DriverOptions(watchdog_node="empc_watchdog")


def test_a_rejected_goal_that_gets_no_reply_ends_held_naming_the_action_server(fake):
    driver, control = direct(fake, goal_timeout_factor=1.0, goal_timeout_margin_s=0.3, cancel_timeout_s=0.3)
    wait_for(lambda: driver._state is not None, what="a joint state")
    here = unwrap_near(fake.reading(), HOME, CONTINUOUS)
    chain = load_robot("kinova_gen3")
    bad = here.copy()
    bad[1] = 2.3  # joint_2 past its limit (2.24 rad): the trajectory controller would take it; the driver does not
    trajectory = type(plan_joint_motion(chain, here, here, dt=0.02))(np.array([0.0, 1.0]), np.vstack([here, bad]),
                                                                     np.zeros((2, 7)))
    sent = len(fake.goals)
    outcome = driver.run(Motion("skewer", GEN3, (("approach", trajectory),)))
    assert outcome.stopped and len(fake.goals) == sent
    assert control.reason.startswith("the skewer approach motion would take joint_2 to 2.300 rad at point 1, "
                                     "outside its limits [-2.240, 2.240] rad, so it was not sent")
    control.resume("monitor")
    # the controller refuses a goal while it is not running, and rosbridge 2.1 says nothing of it
    fake.watchdog.controller_active = False
    near = here + [0.1, 0, 0, 0, 0, 0, 0]
    outcome = driver.run(Motion("skewer", GEN3, (("approach", plan_joint_motion(chain, here, near, dt=0.02)),)))
    driver.close()
    assert fake.goals[-1].status == "rejected" and not fake.goals[-1].answered
    assert fake.goals[-1].reason == "Can't accept new action goals. Controller is not running."
    assert outcome.stopped and not outcome.done
    assert control.reason.startswith(f"the action server {TRAJECTORY} did not answer the skewer approach goal within")


def test_an_early_cancel_dropped_by_rosbridge_is_sent_again_and_the_motion_ends_held():
    fake = kortex(accept_delay_s=0.3, speed=1.0)
    try:
        driver, control = direct(fake)
        wait_for(lambda: driver._state is not None, what="a joint state")
        here = unwrap_near(fake.reading(), HOME, CONTINUOUS)
        motion = Motion("skewer", GEN3, (("approach", plan_joint_motion(load_robot("kinova_gen3"), here,
                                                                         here + [0.3, 0, 0, 0, 0, 0, 0], dt=0.02)),))

        def press():
            wait_for(lambda: len(fake.goals) == 1, what="the goal")
            control.stop("tablet")  # before the goal handle exists (0.3 s)

        threading.Thread(target=press, daemon=True).start()
        outcome = driver.run(motion)
        driver.close()
    finally:
        fake.stop()
    goal = fake.goals[0]
    assert goal.cancels_dropped >= 1  # the first cancel came before the handle and was lost
    assert goal.status == "canceled"  # a repeated one took
    assert outcome.stopped and control.stopped_by == "tablet"


def test_a_rosbridge_status_error_on_our_subscription_holds_the_run():
    fake = kortex(fault_topic_type="std_msgs/msg/Bool", status_messages=True)
    try:
        driver, control = direct(fake, check_graph=False)
        wait_for(lambda: control.stopped, timeout=5, what="the hold")
        driver.close()
    finally:
        fake.stop()
    assert control.reason.startswith("rosbridge reports an error on /fault_controller/internal_fault: subscribe: "
                                     "Tried to register topic /fault_controller/internal_fault with type "
                                     "example_interfaces/msg/Bool but it is already established with type "
                                     "std_msgs/msg/Bool")


def test_subscriptions_are_throttled_and_goal_ids_unique_across_processes(fake):
    driver, control = direct(fake)
    wait_for(lambda: driver._state is not None, what="a joint state")
    wait_for(lambda: fake.subscription("/fault_controller/internal_fault"), what="the fault subscription")
    joint_states = fake.subscription("/joint_states")
    faults = fake.subscription("/fault_controller/internal_fault")
    assert [(s["type"], s["throttle_rate"], s["queue_length"]) for s in joint_states] == [
        ("sensor_msgs/msg/JointState", 50, 1)]
    assert [(s["type"], s["throttle_rate"]) for s in faults] == [("example_interfaces/msg/Bool", 50)]
    heard = []
    driver.add_state_listener(lambda names, q: heard.append(time.monotonic()))
    time.sleep(1.0)
    driver.close()
    assert 5 <= len(heard) <= 25  # about 20 Hz of the robot's 1000
    a, b = goal_id(TRAJECTORY), goal_id(TRAJECTORY)
    assert a != b and a.startswith(f"send_action_goal:{TRAJECTORY}:") and len(a.rsplit(":", 1)[1]) == 32


def test_rosapi_lists_what_the_robot_offers_and_who_listens(fake):
    fake.add_internal_subscriber("/camera/color/image_raw", "/ada_perception", "sensor_msgs/msg/Image")
    topics = fake.graph_topics()
    assert topics["/joint_states"] == "sensor_msgs/msg/JointState"
    assert topics["/fault_controller/internal_fault"] == "example_interfaces/msg/Bool"
    assert topics["/empc/heartbeat"] == "std_msgs/msg/Header" and topics["/camera/color/image_raw"] == \
        "sensor_msgs/msg/Image"
    assert fake.subscribers("/empc/heartbeat") == ["/empc_watchdog"]
    assert fake.action_servers() == [TRAJECTORY]
    assert fake._rosapi("/rosapi/get_ros_version", {}) == (True, {"version": 2, "distro": "humble"})
    assert fake._rosapi("/rosapi/topic_type", {"topic": "/nothing"}) == (True, {"type": ""})
    driver, _ = direct(fake)
    wait_for(lambda: "/rosbridge_websocket" in fake.subscribers("/joint_states"), what="the bridge's subscription")
    assert driver.rosapi("subscribers", {"topic": "/empc/heartbeat"}) == {"subscribers": ["/empc_watchdog"]}
    driver.close()
    fake.remove_internal_subscriber("/empc/heartbeat", "/empc_watchdog")
    assert fake.subscribers("/empc/heartbeat") == []
    assert wrap_to_pi(fake.positions).tolist() == fake.reading().tolist()


def test_rosapi_lists_a_topic_only_a_client_subscribes_to_and_who_publishes_each_topic():
    # rosbridge subscribes with the client's type to a topic nothing publishes
    # (internal/subscribers.py) and rosapi's get_topics_and_types then lists it: here the fault
    # controller is not running (ros2_kortex starts it only with use_internal_bus_gripper_comm)
    fake = kortex(without=["fault_topic"])
    try:
        fault = "/fault_controller/internal_fault"
        assert fault not in fake.graph_topics()
        driver, _ = direct(fake, check_graph=False)
        wait_for(lambda: fault in fake.graph_topics(), what="the bridge's subscription in the graph")
        assert fake.graph_topics()[fault] == "example_interfaces/msg/Bool"  # the type the client gave
        assert driver.rosapi("topics")["types"][driver.rosapi("topics")["topics"].index(fault)] == \
            "example_interfaces/msg/Bool"
        assert fake.subscribers(fault) == ["/rosbridge_websocket"]
        assert driver.rosapi("publishers", {"topic": fault}) == {"publishers": []}  # nothing publishes it
        assert fake.publishers("/joint_states") == ["/joint_state_broadcaster"]
        wait_for(lambda: fake.publishers("/empc/heartbeat"), what="the heartbeat's advertisement")
        assert fake.publishers("/empc/heartbeat") == ["/rosbridge_websocket"]  # advertised by a client
        assert {"/joint_state_broadcaster", "/empc_watchdog"} <= set(fake.publishers("/rosout"))
        driver.close()
        wait_for(lambda: fault not in fake.graph_topics(), what="the subscription to go with its client")
    finally:
        fake.stop()
    fake = kortex()
    try:
        assert fake._rosapi("/rosapi/publishers", {"topic": "/fault_controller/internal_fault"}) == \
            (True, {"publishers": ["/fault_controller"]})  # picknik_reset_fault_controller's ~/internal_fault
    finally:
        fake.stop()


def test_a_topic_nothing_on_the_robot_publishes_refuses_the_start_though_a_client_subscribes_to_it():
    fake = kortex(without=["fault_topic"])
    try:  # another client (the monitor, an earlier run still connected) subscribes to the fault topic
        other, _ = direct(fake, check_graph=False)
        wait_for(lambda: "/fault_controller/internal_fault" in fake.graph_topics(), what="its subscription")
        driver = Ros2Driver(Ros2DriverOptions(url=fake.url, connect_timeout_s=5, rosapi_timeout_s=1))
        with pytest.raises(DriverError) as caught:
            driver.begin_run(DriverRun(RunControl()))
        driver.close()
        other.close()
    finally:
        fake.stop()
    message = str(caught.value)
    assert ("nothing on the robot publishes topic /fault_controller/internal_fault (expected "
            "example_interfaces/msg/Bool; rosapi lists no publisher for it") in message
    assert "ros2_kortex's kortex_control.launch.py starts fault_controller only with use_internal_bus_gripper_comm" \
        in message


def test_after_a_reconnection_a_topic_only_the_driver_subscribes_to_holds_the_run(fake):
    # after a reconnection the driver's own subscriptions are in the graph: the fault topic is
    # listed even when the fault controller did not come back
    driver, control = direct(fake)
    wait_for(lambda: driver._state is not None, what="a joint state")
    fake.options.without = ["fault_topic"]  # the robot comes back without its fault controller
    fake.drop("close", down_s=0.5)
    wait_for(lambda: control.stopped_by == "robot", what="the hold")
    wait_for(lambda: driver.connected, timeout=20, what="the reconnection")
    wait_for(lambda: driver._graph_problem.startswith("after the reconnection, "), timeout=10, what="the check")
    assert "/fault_controller/internal_fault" in driver._graph_problem  # (missing, or as below: roslibpy's race)
    wait_for(lambda: "/fault_controller/internal_fault" in fake.graph_topics(), what="the driver's resubscription")
    driver._recheck_graph()  # (what a reconnection runs, once roslibpy has subscribed again)
    assert "nothing on the robot publishes topic /fault_controller/internal_fault" in driver._graph_problem
    driver.close()


def test_a_run_under_the_driver_logs_the_measured_arm_and_its_export_only_goes_forward(fake, tmp_path):
    from empc_core.export import export_log
    from empc_core.observers import JsonlLog, JsonlLogOptions

    log = tmp_path / "run.jsonl"
    cfg = feeding_config(2, {"name": "ros2", "options": {"url": fake.url, "connect_timeout_s": 5}})
    session = build_session(cfg, "<test>", extra_observers=[JsonlLog(JsonlLogOptions(path=log))])
    session.run()
    session.driver.close()
    import json

    logged = [json.loads(line) for line in log.read_text().splitlines()]
    measured = [e for e in logged if e["event"] == "arm_measured"]
    assert measured and all(e["joint_names"] == list(GEN3) for e in measured)
    samples = [s for e in measured for s in e["samples"]]
    gaps = np.diff([s[0] for s in samples])
    assert np.all(gaps > 0) and np.min(gaps) >= 0.09  # at most 10 per second (log_state_hz)
    # unwrapped: joint_3 near the plan's 3.14, never the reading's -3.13
    assert all(abs(s[1][2] - 3.14) < 1.0 for s in samples)
    export_log(log, tmp_path / "run.mcap")
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent / "export"))
    from export_helpers import read_mcap  # (tests/export's reader)

    messages = read_mcap(tmp_path / "run.mcap")
    assert sum(m["topic"] == "/arm/measured" for m in messages) == len(samples)
    for topic in {m["topic"] for m in messages}:
        times = [m["log_time"] for m in messages if m["topic"] == topic]
        assert times == sorted(times), topic


def test_after_a_reconnection_the_graph_is_checked_again_and_no_motion_starts_without_the_watchdog(fake):
    driver, control = direct(fake)
    wait_for(lambda: driver._state is not None, what="a joint state")
    fake.remove_internal_subscriber("/empc/heartbeat", "/empc_watchdog")  # the robot comes back without it
    fake.drop("close", down_s=0.5)
    wait_for(lambda: control.stopped_by == "robot", what="the hold")
    wait_for(lambda: driver.connected, timeout=20, what="the reconnection")
    wait_for(lambda: driver._graph_problem.startswith("after the reconnection, "), timeout=10, what="the check")
    assert "nothing on the robot subscribes to the heartbeat /empc/heartbeat" in driver._graph_problem
    control.resume("monitor")
    here = unwrap_near(fake.reading(), HOME, CONTINUOUS)
    goals = len(fake.goals)
    outcome = driver.run(Motion("skewer", GEN3, (("approach", plan_joint_motion(load_robot("kinova_gen3"), here,
                                                                                   here + [0.1, 0, 0, 0, 0, 0, 0],
                                                                                   dt=0.02)),)))
    assert outcome.stopped and len(fake.goals) == goals  # nothing sent
    assert control.reason.startswith("after the reconnection, the robot at ")
    fake.add_internal_subscriber("/empc/heartbeat", "/empc_watchdog")
    driver._recheck_graph()  # (what a reconnection runs; here by hand, the link stayed up)
    assert driver._graph_problem == ""
    driver.close()


@pytest.mark.parametrize("interruption, reason", [
    (KeyboardInterrupt(), "Ctrl-C in the terminal"),
    (OperatorSignal(signal.SIGTERM), "SIGTERM: the system asked the run to end"),
    (RuntimeError("a plugin's bug"), "an error: RuntimeError: a plugin's bug")],
    ids=["Ctrl-C", "SIGTERM", "a plugin's bug"])
def test_a_run_that_ends_by_an_interruption_leaves_the_arm_where_it_is(fake, interruption, reason, caplog):
    # Ctrl-C in the terminal (or SIGTERM, empc_core.operator_signals) or an exception ending the
    # run between two motions: the arm stays where it is, never driven home by itself (until
    # this was fixed, return_home drove it home after a Ctrl-C)
    fake.options.speed = 20.0
    session = feeding(fake, steps=3)
    real = session.domain.prepare_attempt
    calls, raised = [], []

    def prepare(step, r, world):
        calls.append(step.index)
        if len(calls) == 2:  # after the first step's motions, before the second step's
            raised.append(time.monotonic())
            raise interruption
        return real(step, r, world)

    session.domain.prepare_attempt = prepare
    with pytest.raises(type(interruption)):
        session.run()
    time.sleep(0.3)
    session.driver.close()
    assert trajectory_goals(fake), "the first step moved the arm"
    after = [g for g in fake.goals if g.received_at > raised[0]]
    assert after == [], f"the arm was sent a goal after the run was interrupted: {after}"
    assert f"the run ended early ({reason}); the arm stays where it is" in caplog.text


def interrupt_the_next_goal(fake, driver, interruption) -> list[float]:
    """Make the driver's wait for its next goal raise ``interruption`` once the goal plays on the
    robot: where Ctrl-C or SIGTERM (or an exception) comes out during a motion of a run in the
    terminal's thread (``empc run`` without ``--ui``). Returns the list the moment goes in."""
    real_await, raised = driver._await, []

    def interrupted(goal, *args, **kwargs):
        driver._await = real_await  # (once)
        wait_for(lambda: any(g.id == goal.id and g.status == "executing" and g.accepted_at for g in fake.goals),
                 what="the goal playing on the robot")
        raised.append(time.monotonic())
        raise interruption

    driver._await = interrupted
    return raised


@pytest.mark.parametrize("interruption, source, reason", [
    (KeyboardInterrupt(), "operator", "Ctrl-C in the terminal"),
    (OperatorSignal(signal.SIGTERM), "operator", "SIGTERM: the system asked the run to end"),
    (RuntimeError("a plugin's bug"), "error", "an error: RuntimeError: a plugin's bug")],
    ids=["Ctrl-C", "SIGTERM", "a plugin's bug"])
def test_an_interruption_in_the_middle_of_a_motion_cancels_it_before_the_run_ends(fake, interruption, source,
                                                                                    reason, caplog):
    # until this was fixed nothing cancelled the goal: it played on to its end, toward the
    # person's mouth in feeding, unless the robot's watchdog missed the heartbeat first (the
    # driver's heartbeat goes on until the driver is closed, as here)
    fake.options.speed = 1.0  # (the goal is still playing when the interruption comes)
    session = feeding(fake, steps=2)
    raised = interrupt_the_next_goal(fake, session.driver, interruption)
    with pytest.raises(type(interruption)):
        session.run()
    ended = time.monotonic()
    time.sleep(0.3)
    session.driver.close()
    cut = [g for g in fake.goals if g.received_at < raised[0] and g.cancel_received_at is not None]
    assert len(cut) == 1, "the goal playing when the run was interrupted was cancelled"
    assert cut[0].status == "canceled" and raised[0] < cut[0].cancel_received_at < cut[0].ended_at < ended
    assert [g for g in fake.goals if g.received_at > raised[0]] == [], "nothing was sent after the interruption"
    stops = [e for e in events(session) if e["event"] == "stop"]
    assert [(e["source"], e["reason"]) for e in stops] == [(source, reason)]
    assert f"the run ended early ({reason}); the arm stays where it is" in caplog.text


def test_an_interruption_on_the_way_home_cancels_the_way_home(fake, caplog):
    # the run went to its end and the arm goes back to its safe pose; Ctrl-C on the way stops it
    # where it is (until this was fixed the way home played on)
    session = feeding(fake, steps=2)
    driver = session.driver
    real_home = driver._return_home

    def going_home():
        fake.options.speed = 1.0  # the way home in real time, caught in the middle
        interrupt_the_next_goal(fake, driver, KeyboardInterrupt())
        real_home()

    driver._return_home = going_home
    with pytest.raises(KeyboardInterrupt):
        session.run()
    ended = time.monotonic()
    driver.close()
    home = fake.goals[-1]
    assert home.received_at < ended and home.cancel_received_at is not None
    assert home.status == "canceled" and home.ended_at < ended
    assert "the way to the safe pose was interrupted during a motion; it was cancelled" in caplog.text
    assert "the run ended early" not in caplog.text  # it had gone to its end


def test_ctrl_c_while_a_stop_awaits_the_robots_confirmation_cancels_again_at_the_end(caplog):
    # Stop was pressed, the robot does not confirm the cancel (here: it ignores cancels), and the
    # operator presses Ctrl-C while the driver waits: the run's end cancels the goal again, waits
    # again and says the robot did not confirm (before, the goal was forgotten: nothing more was
    # sent and nothing said)
    # (the watchdog would cancel once the held run's heartbeat stops: not within this test's second)
    robot = kortex(without=["cancel"], speed=1.0, watchdog_s=30.0)
    try:
        session = feeding(robot, steps=2, cancel_timeout_s=0.5)
        driver = session.driver
        real_confirm, cancels = driver._confirm_cancel, []

        def interrupted(goal):
            cancels.append(goal.cancels)
            driver._confirm_cancel = real_confirm  # (once: the run's end waits for real)
            raise KeyboardInterrupt

        driver._confirm_cancel = interrupted

        def press():
            wait_for(lambda: any(g.status == "executing" and g.accepted_at for g in robot.goals), what="a goal")
            session.control.stop("tablet")

        threading.Thread(target=press, daemon=True).start()
        with pytest.raises(KeyboardInterrupt):
            session.run()
        goal = next(g for g in robot.goals if g.accepted_at)
        driver.close()
    finally:
        robot.stop()
    assert cancels == [1]  # Ctrl-C came while the first cancel awaited its confirmation
    assert "the run ended during a motion; its cancel was sent " in caplog.text
    assert "the robot did not confirm it within 0.5 s: check the arm, it may still be moving" in caplog.text
    assert goal.status != "canceled"  # (this robot ignores cancels: the warning is what tells the operator)
