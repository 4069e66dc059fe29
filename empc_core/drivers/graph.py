"""What the ROS graph must hold for a run, checked from rosapi's answers (pure functions).

rosapi (rosbridge_suite 2.1, ``rosapi/scripts/rosapi_node``) answers, among others:

* ``/rosapi/topics`` (``rosapi_msgs/srv/Topics``): ``topics``, ``types`` (hidden topics left out);
* ``/rosapi/subscribers`` (``rosapi_msgs/srv/Subscribers``, ``topic``): ``subscribers``, node names;
* ``/rosapi/action_servers`` (``rosapi_msgs/srv/GetActionServers``): ``action_servers``, names
  only (an action's type cannot be read through rosapi 2.1: its ``_action/`` topics are hidden);
* ``/rosapi/get_ros_version`` (``rosapi_msgs/srv/GetROSVersion``): ``version`` (2), ``distro``.
  rosbridge's own version cannot be read through rosapi.

Each function returns the problems it finds, one sentence each naming the topic or action and
the expected and actual type (an empty list: fine).
"""

from __future__ import annotations

from typing import Iterable, Mapping, Sequence

__all__ = ["ROSBRIDGE_NODE", "ROSAPI", "topic_problems", "action_problems", "listeners", "listener_problem"]

#: The node rosbridge's own subscriptions belong to (a client's subscription, not a robot-side node).
ROSBRIDGE_NODE = "/rosbridge_websocket"

#: rosapi's services the driver calls: name → type.
ROSAPI = {"topics": ("/rosapi/topics", "rosapi_msgs/srv/Topics"),
          "subscribers": ("/rosapi/subscribers", "rosapi_msgs/srv/Subscribers"),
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


def listeners(subscribers: Sequence[str]) -> list[str]:
    """The robot-side nodes among a topic's ``subscribers`` (rosbridge's own left out)."""
    return [s for s in subscribers if s != ROSBRIDGE_NODE]


def listener_problem(topic: str, subscribers: Sequence[str]) -> str:
    """Why nobody on the robot listens to the heartbeat ``topic`` (``""`` when someone does)."""
    if listeners(subscribers):
        return ""
    return (f"nothing on the robot subscribes to the heartbeat {topic}: without the watchdog the arm does not stop "
            "when empc dies or the link drops (start it, docs/robots.md; or set require_watchdog: false to "
            "rehearse without one)")
