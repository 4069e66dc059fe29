"""What the ROS graph must hold, from rosapi's answers (empc_core/drivers/graph.py)."""

from empc_core.drivers.graph import (FAULT_HINT, ROSBRIDGE_NODE, WATCHDOG_NODE, action_problems, listener_problem,
                                    listeners, publisher_problem, topic_problems)

EXPECTED = {"/joint_states": "sensor_msgs/msg/JointState",
            "/fault_controller/internal_fault": "example_interfaces/msg/Bool"}


def test_topics_missing_or_of_another_type_are_named_with_both_types():
    assert topic_problems(EXPECTED, ["/joint_states", "/fault_controller/internal_fault", "/rosout"],
                          ["sensor_msgs/msg/JointState", "example_interfaces/msg/Bool", "rcl_interfaces/msg/Log"]) == []
    assert topic_problems(EXPECTED, ["/fault_controller/internal_fault"], ["std_msgs/msg/Bool"]) == [
        "topic /joint_states is missing (expected sensor_msgs/msg/JointState); nothing publishes or subscribes to it",
        "topic /fault_controller/internal_fault is std_msgs/msg/Bool, not example_interfaces/msg/Bool (set the "
        "driver's option to the robot's type, or fix the robot's configuration)"]


def test_action_servers_and_the_heartbeats_listener():
    trajectory = "/joint_trajectory_controller/follow_joint_trajectory"
    assert action_problems([trajectory], [trajectory, "/AcquireFood"]) == []
    assert action_problems([trajectory, "/AcquireFood"], ["/AcquireFood"]) == [
        f"action {trajectory} has no server (rosapi lists /AcquireFood)"]
    assert action_problems([trajectory], []) == [f"action {trajectory} has no server (rosapi lists none)"]
    # rosbridge's own subscription (a client's) is no watchdog
    assert listeners([ROSBRIDGE_NODE, "/empc_watchdog"]) == ["/empc_watchdog"]
    assert listener_problem("/empc/heartbeat", ["/empc_watchdog"]) == ""
    assert listener_problem("/empc/heartbeat", [ROSBRIDGE_NODE]).startswith(
        "nothing on the robot subscribes to the heartbeat /empc/heartbeat")


def test_a_topic_the_driver_subscribes_to_needs_a_publisher_other_than_rosbridge():
    # rosapi lists a topic a client subscribes to (rosbridge subscribes with the client's type):
    # only a node of the robot's publishing it says the robot sends it
    fault = "/fault_controller/internal_fault"
    assert publisher_problem(fault, "example_interfaces/msg/Bool", ["/fault_controller"]) == ""
    assert publisher_problem("/joint_states", "sensor_msgs/msg/JointState", []) == (
        "nothing on the robot publishes topic /joint_states (expected sensor_msgs/msg/JointState; rosapi lists no "
        "publisher for it, and lists a topic a client subscribes to whether or not anything publishes it): start the "
        "node that publishes it, or set the driver's option to the robot's topic")
    problem = publisher_problem(fault, "example_interfaces/msg/Bool", [ROSBRIDGE_NODE], FAULT_HINT)
    assert problem.startswith(f"nothing on the robot publishes topic {fault} (expected example_interfaces/msg/Bool; "
                              "rosapi lists /rosbridge_websocket (a client's, through rosbridge) for it")
    assert problem.endswith("the fault controller is likely not running: ros2_kortex's kortex_control.launch.py "
                            "starts fault_controller only with use_internal_bus_gripper_comm:=true (and never with "
                            "use_fake_hardware:=true); start it so, or set fault_topic to the topic the robot's fault "
                            "controller publishes")


def test_only_the_watchdogs_own_node_listening_to_the_heartbeat_is_a_watchdog():
    assert WATCHDOG_NODE == "/empc_watchdog"  # ros2/empc_watchdog's NODE_NAME, as rosapi lists it
    assert listener_problem("/empc/heartbeat", ["/empc_watchdog", "/rosbag2_recorder", ROSBRIDGE_NODE]) == ""
    # `ros2 bag record -a` and Foxglove's bridge subscribe to every topic: neither stops the arm
    assert listener_problem("/empc/heartbeat", ["/foxglove_bridge", "/rosbag2_recorder", ROSBRIDGE_NODE]) == (
        "the watchdog /empc_watchdog does not subscribe to the heartbeat /empc/heartbeat; rosapi lists "
        "/foxglove_bridge, /rosbag2_recorder, which are not the watchdog: without the watchdog the arm does not stop "
        "when empc dies or the link drops (start it, docs/robots.md; set the driver's watchdog_node to its node's "
        "full name if it runs under another; or require_watchdog: false to rehearse without one)")
    assert listener_problem("/empc/heartbeat", ["/empc_watchdog"], "/lab/empc_watchdog").startswith(
        "the watchdog /lab/empc_watchdog does not subscribe to the heartbeat /empc/heartbeat; rosapi lists "
        "/empc_watchdog, which is not the watchdog")
    assert listener_problem("/empc/heartbeat", []) == (
        "nothing on the robot subscribes to the heartbeat /empc/heartbeat (expected the watchdog /empc_watchdog): "
        "without the watchdog the arm does not stop when empc dies or the link drops (start it, docs/robots.md; set "
        "the driver's watchdog_node to its node's full name if it runs under another; or require_watchdog: false to "
        "rehearse without one)")
