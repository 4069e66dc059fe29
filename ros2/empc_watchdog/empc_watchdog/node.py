"""The rclpy node ``empc_watchdog``: the thin layer between ROS 2 and :class:`~empc_watchdog.logic.Watchdog`.

It subscribes to the heartbeat (``std_msgs/msg/Header``, best effort, so that it matches
rosbridge's publisher whatever its reliability) and to each action's ``_action/status``
(``action_msgs/msg/GoalStatusArray``), calls :meth:`Watchdog.tick` every ``check_period_s`` on
the steady clock, and sends what it returns: ``action_msgs/srv/CancelGoal`` on
``<action>/_action/cancel_goal`` (an empty request: every goal) and
``controller_manager_msgs/srv/SwitchController`` on ``<controller_manager>/switch_controller``.
Everything it decides is the logic's; it needs no action type (cancels and statuses are the
same for every action). The logic's notes go to the node's log.

ROS is imported inside :func:`main`, so the package's plain-Python parts (and this module)
import without ROS.
"""

from __future__ import annotations

import sys
from typing import Any

from .logic import CancelRequest, SwitchRequest, Watchdog
from .params import WatchdogParams, describe

__all__ = ["NODE_NAME", "main", "read_parameters"]

#: The node's name: rosapi lists ``/empc_watchdog`` among the heartbeat's subscribers.
NODE_NAME = "empc_watchdog"


def read_parameters(node: Any) -> WatchdogParams:
    """Declare every parameter of :func:`~empc_watchdog.params.describe` on ``node`` and read them."""
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.exceptions import ParameterUninitializedException
    from rclpy.parameter import Parameter

    values = {}
    for name, (default, description) in describe().items():
        descriptor = ParameterDescriptor(description=description, read_only=True)
        if isinstance(default, tuple):  # (an empty list has no type: declared as a string array)
            node.declare_parameter(name, Parameter.Type.STRING_ARRAY, descriptor)
            try:
                values[name] = tuple(node.get_parameter(name).value or ())
            except ParameterUninitializedException:
                values[name] = ()
        else:
            values[name] = node.declare_parameter(name, default, descriptor).value
    return WatchdogParams(**values)


def _node(rclpy: Any) -> Any:
    from action_msgs.msg import GoalStatusArray
    from action_msgs.srv import CancelGoal
    from builtin_interfaces.msg import Duration
    from controller_manager_msgs.srv import SwitchController
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_action_status_default
    from std_msgs.msg import Header

    class WatchdogNode(Node):
        def __init__(self) -> None:
            super().__init__(NODE_NAME)
            self.params = read_parameters(self)
            self.logic = Watchdog(self.params)
            self.steady = Clock(clock_type=ClockType.STEADY_TIME)
            p = self.params
            self.create_subscription(Header, p.heartbeat_topic, lambda _m: self.logic.on_heartbeat(self.now()),
                                     QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
            self.cancel_clients = {}
            for action in p.actions:
                self.create_subscription(GoalStatusArray, f"{action}/_action/status",
                                         lambda msg, a=action: self.on_status(a, msg),
                                         qos_profile_action_status_default)
                self.cancel_clients[action] = self.create_client(CancelGoal, f"{action}/_action/cancel_goal")
            self.switch_client = self.create_client(SwitchController, f"{p.controller_manager}/switch_controller")
            self.create_timer(p.check_period_s, self.tick, clock=self.steady)
            self.get_logger().info(f"watching {p.heartbeat_topic} (lost after {p.heartbeat_timeout_s:g} s); "
                                   f"cancels {', '.join(p.actions)}; last resort: "
                                   + (f"deactivate {p.trajectory_controller}" if p.deactivate_on_failure else "none"))

        def now(self) -> float:
            return self.steady.now().nanoseconds * 1e-9

        def on_status(self, action: str, msg: Any) -> None:
            self.logic.on_status(action, {bytes(s.goal_info.goal_id.uuid): s.status for s in msg.status_list},
                                 self.now())

        def tick(self) -> None:
            for request in self.logic.tick(self.now()):
                self.send(request)
            self.log_notes()

        def send(self, request: CancelRequest | SwitchRequest) -> None:
            if isinstance(request, CancelRequest):
                client, message = self.cancel_clients[request.action], CancelGoal.Request()  # zero id and stamp
            else:
                client, message = self.switch_client, SwitchController.Request()
                message.deactivate_controllers = list(request.deactivate)
                message.strictness = request.strictness
                seconds = int(request.timeout_s)
                message.timeout = Duration(sec=seconds, nanosec=int((request.timeout_s - seconds) * 1e9))
            if not client.service_is_ready():
                self.logic.on_request_failed(request.id, f"no service {request.service}", self.now())
                return
            future = client.call_async(message)
            future.add_done_callback(lambda f: self.answered(request, f))

        def answered(self, request: CancelRequest | SwitchRequest, future: Any) -> None:
            now = self.now()
            try:
                response = future.result()
            except Exception as exc:  # the call failed without an answer
                self.logic.on_request_failed(request.id, f"{request.service}: {exc}", now)
            else:
                if isinstance(request, CancelRequest):
                    self.logic.on_cancel_answer(request.id, response.return_code,
                                                [bytes(g.goal_id.uuid) for g in response.goals_canceling], now)
                else:  # (message: Jazzy and later; Humble's answer has none)
                    self.logic.on_switch_answer(request.id, response.ok, getattr(response, "message", ""), now)
            self.log_notes()

        def log_notes(self) -> None:
            logger = self.get_logger()
            for note in self.logic.drain_notes():
                {"info": logger.info, "warning": logger.warning, "error": logger.error}[note.level](note.text)

    return WatchdogNode()


def main(args: list[str] | None = None) -> int:
    """``ros2 run empc_watchdog empc_watchdog`` (the console script): run the node until shut down."""
    try:
        import rclpy
        from rclpy.executors import ExternalShutdownException
    except ImportError:
        print("empc_watchdog needs ROS 2 (rclpy): build it in a colcon workspace and source it "
              "(empc's docs/robots.md)", file=sys.stderr)
        return 2
    rclpy.init(args=args)
    node = None
    try:
        node = _node(rclpy)
        rclpy.spin(node)
    except ValueError as exc:  # a parameter that is not allowed (WatchdogParams says which)
        print(f"empc_watchdog: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
