"""The watchdog's parameters: one table, read by the rclpy node (declared as ROS parameters),
by the logic, by empc's fake robot and by the test that checks the package's files.

No ROS import: this module runs without ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

__all__ = ["WatchdogParams", "describe"]


def _p(default: Any, description: str) -> Any:
    return field(default=default, metadata={"description": description})


@dataclass(frozen=True)
class WatchdogParams:
    """What the watchdog listens to, what it cancels and how hard it tries (times in seconds).

    The defaults are ros2_kortex's names for a Gen3 (``kortex_bringup/launch/gen3.launch.py``,
    ``kortex_description/arms/gen3/7dof/config/ros2_controllers.yaml``) and empc's ``ros2``
    driver's heartbeat (``std_msgs/msg/Header`` on ``/empc/heartbeat`` at 20 Hz).
    """

    heartbeat_topic: str = _p("/empc/heartbeat", "the run's heartbeat (std_msgs/msg/Header), published by empc's "
                                                 "ros2 driver through rosbridge while the run may move")
    heartbeat_timeout_s: float = _p(0.4, "the heartbeat is lost after this long without one [s]")
    check_period_s: float = _p(0.02, "how often the heartbeat and the answers are checked [s]")
    trajectory_action: str = _p("/joint_trajectory_controller/follow_joint_trajectory",
                                "the trajectory controller's FollowJointTrajectory action")
    skill_actions: tuple[str, ...] = _p((), "every other action that moves the arm (a lab's skill servers, "
                                            "e.g. /AcquireFood): cancelled too")
    cancel_timeout_s: float = _p(0.25, "how long to wait for the answer to one cancel request [s]")
    stop_timeout_s: float = _p(0.5, "a goal whose cancel was accepted must end within this long [s]")
    cancel_attempts: int = _p(3, "cancel requests per action before the last resort")
    deactivate_on_failure: bool = _p(True, "the last resort: deactivate the trajectory controller through the "
                                           "controller manager when the cancels fail")
    controller_manager: str = _p("/controller_manager", "the controller manager's node")
    trajectory_controller: str = _p("joint_trajectory_controller", "the trajectory controller's name")
    switch_timeout_s: float = _p(1.0, "how long to wait for the controller manager's answer [s]")
    switch_attempts: int = _p(3, "switch_controller requests before giving up (then: press the e-stop)")
    guard_before_first_heartbeat: bool = _p(True, "cancel goals accepted before any heartbeat was heard, too")

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.endswith("_s"):
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                        or value <= 0:
                    raise ValueError(f"parameter {f.name}: {value!r} is not allowed; a time > 0 [s]")
            elif f.name.endswith("_attempts"):
                if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                    raise ValueError(f"parameter {f.name}: {value!r} is not allowed; a whole number >= 1")
            elif f.name == "skill_actions":
                if isinstance(value, str) or not all(isinstance(a, str) and a.startswith("/") for a in value):
                    raise ValueError(f"parameter skill_actions: {value!r} is not allowed; a list of action "
                                     "names, each starting with /")
                object.__setattr__(self, "skill_actions", tuple(value))
            elif isinstance(f.default, bool):
                if not isinstance(value, bool):
                    raise ValueError(f"parameter {f.name}: {value!r} is not allowed; true or false")
            elif not isinstance(value, str) or not value:
                raise ValueError(f"parameter {f.name}: {value!r} is not allowed; a name")
        for name in ("heartbeat_topic", "trajectory_action", "controller_manager"):
            if not getattr(self, name).startswith("/"):
                raise ValueError(f"parameter {name}: {getattr(self, name)!r} is not allowed; a name starting with /")
        if self.check_period_s > self.heartbeat_timeout_s / 2:
            raise ValueError(f"parameter check_period_s: {self.check_period_s!r} is not allowed; at most half of "
                             f"heartbeat_timeout_s ({self.heartbeat_timeout_s:g} s)")

    @property
    def actions(self) -> tuple[str, ...]:
        """Every action the watchdog cancels: the trajectory controller's first."""
        return (self.trajectory_action, *[a for a in self.skill_actions if a != self.trajectory_action])


def describe() -> dict[str, tuple[Any, str]]:
    """``{name: (default, description)}`` of every parameter, in order."""
    return {f.name: (f.default, f.metadata["description"]) for f in fields(WatchdogParams)}
