"""What the ROS graph must hold for a run, checked from rosapi's answers (pure functions).

rosapi (rosbridge_suite 2.1, ``rosapi/scripts/rosapi_node``) answers, among others:

* ``/rosapi/topics`` (``rosapi_msgs/srv/Topics``): ``topics``, ``types`` (hidden topics left out);
* ``/rosapi/subscribers`` (``rosapi_msgs/srv/Subscribers``, ``topic``): ``subscribers``, node names;
* ``/rosapi/publishers`` (``rosapi_msgs/srv/Publishers``, ``topic``): ``publishers``, node names;
* ``/rosapi/action_servers`` (``rosapi_msgs/srv/GetActionServers``): ``action_servers``, names
  only (an action's type cannot be read through rosapi 2.1: its ``_action/`` topics are hidden);
* ``/rosapi/get_ros_version`` (``rosapi_msgs/srv/GetROSVersion``): ``version`` (2), ``distro``.
  rosbridge's own version cannot be read through rosapi.

``/rosapi/topics`` lists every topic anyone publishes *or subscribes to* (``proxy.py``
``get_topics_and_types``: the graph's names and types), and rosbridge subscribes with the type a
client gives even to a topic nothing publishes (``internal/subscribers.py``): once the driver (or
any client) subscribes, a topic the robot does not publish is listed all the same. So a topic the
driver subscribes to must also have a publisher other than rosbridge (:func:`publisher_problem`).

Each function returns the problems it finds, one sentence each naming the topic or action and
the expected and actual type (an empty list: fine).
"""

from __future__ import annotations

from typing import Iterable, Mapping, Sequence

from empc_watchdog.node import NODE_NAME

__all__ = ["ROSBRIDGE_NODE", "WATCHDOG_NODE", "FAULT_HINT", "ROSAPI", "topic_problems", "action_problems",
           "publisher_problem", "listeners", "listener_problem"]

#: The node rosbridge's own subscriptions and publishers belong to (a client's, not a robot-side
#: node): ``rosbridge_websocket_launch.xml``'s node name.
ROSBRIDGE_NODE = "/rosbridge_websocket"

#: The shipped watchdog's node (``ros2/empc_watchdog``, ``NODE_NAME``) as rosapi lists it.
WATCHDOG_NODE = "/" + NODE_NAME

#: What likely leaves the fault topic without a publisher (ros2_kortex's
#: ``kortex_bringup/launch/kortex_control.launch.py``).
FAULT_HINT = ("the fault controller is likely not running: ros2_kortex's kortex_control.launch.py starts "
              "fault_controller only with use_internal_bus_gripper_comm:=true (and never with "
              "use_fake_hardware:=true); start it so, or set fault_topic to the topic the robot's fault controller "
              "publishes")

#: rosapi's services the driver calls: name → type.
ROSAPI = {"topics": ("/rosapi/topics", "rosapi_msgs/srv/Topics"),
          "subscribers": ("/rosapi/subscribers", "rosapi_msgs/srv/Subscribers"),
          "publishers": ("/rosapi/publishers", "rosapi_msgs/srv/Publishers"),
          "action_servers": ("/rosapi/action_servers", "rosapi_msgs/srv/GetActionServers"),
          "ros_version": ("/rosapi/get_ros_version", "rosapi_msgs/srv/GetROSVersion")}


def topic_problems(expected: Mapping[str, str], topics: Sequence[str], types: Sequence[str]) -> list[str]:
    """Each topic of ``expected`` (name → type) missing from the graph (``topics`` with their
    ``types``, as ``/rosapi/topics`` answers) or of another type."""
    graph = dict(zip(topics, types))
    problems = []
    for topic, kind in expected.items():
        actual = graph.get(topic)
        if actual is None:
            problems.append(f"topic {topic} is missing (expected {kind}); nothing publishes or subscribes to it")
        elif actual != kind:
            problems.append(f"topic {topic} is {actual}, not {kind} (set the driver's option to the robot's type, "
                            "or fix the robot's configuration)")
    return problems


def action_problems(expected: Iterable[str], servers: Sequence[str]) -> list[str]:
    """Each action of ``expected`` that no server offers (``servers``: ``/rosapi/action_servers``)."""
    offered = set(servers)
    return [f"action {a} has no server (rosapi lists {', '.join(sorted(offered)) or 'none'})"
            for a in expected if a not in offered]


def publisher_problem(topic: str, kind: str, publishers: Sequence[str], hint: str = "") -> str:
    """Why nothing on the robot publishes ``topic`` (of type ``kind``), which the driver
    subscribes to (``publishers``: ``/rosapi/publishers``' node names; rosbridge's own, a client's
    advertisement, does not count); ``hint``: what likely causes it. ``""`` when a node does."""
    if [p for p in publishers if p != ROSBRIDGE_NODE]:
        return ""
    found = ", ".join(publishers) + " (a client's, through rosbridge)" if publishers else "no publisher"
    return (f"nothing on the robot publishes topic {topic} (expected {kind}; rosapi lists {found} for it, and lists "
            f"a topic a client subscribes to whether or not anything publishes it): "
            + (hint or "start the node that publishes it, or set the driver's option to the robot's topic"))


def listeners(subscribers: Sequence[str]) -> list[str]:
    """The robot-side nodes among a topic's ``subscribers`` (rosbridge's own left out)."""
    return [s for s in subscribers if s != ROSBRIDGE_NODE]


def listener_problem(topic: str, subscribers: Sequence[str], node: str = WATCHDOG_NODE) -> str:
    """Why the watchdog ``node`` does not listen to the heartbeat ``topic`` (``""`` when it does):
    another subscriber (``ros2 bag record -a``'s ``/rosbag2_recorder``, Foxglove's bridge) does not
    stop the arm."""
    if node in subscribers:
        return ""
    others = listeners(subscribers)
    why = ("without the watchdog the arm does not stop when empc dies or the link drops (start it, docs/robots.md; "
           "set the driver's watchdog_node to its node's full name if it runs under another; or require_watchdog: "
           "false to rehearse without one)")
    if not others:
        return f"nothing on the robot subscribes to the heartbeat {topic} (expected the watchdog {node}): {why}"
    return (f"the watchdog {node} does not subscribe to the heartbeat {topic}; rosapi lists {', '.join(others)}, "
            f"which {'is' if len(others) == 1 else 'are'} not the watchdog: {why}")
