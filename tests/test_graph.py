"""What the ROS graph must hold, from rosapi's answers (empc_core/drivers/graph.py)."""

from empc_core.drivers.graph import ROSBRIDGE_NODE, action_problems, listener_problem, listeners, topic_problems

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
