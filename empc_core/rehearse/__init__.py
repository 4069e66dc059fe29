"""Rehearsing a robot run without a robot: the fake robot and its command (``empc fake-robot``).

Not among the drivers a lab deploys (:mod:`empc_core.drivers`): :mod:`.fake_robot` serves the
rosbridge protocol on loopback like ros2_kortex behind rosbridge 2.1, :mod:`.fake_watchdog` runs
the robot-side watchdog's own logic inside it, and :mod:`.rehearsal` is ``empc fake-robot``. It
is a rehearsal tool, not ROS.
"""

__all__: list[str] = []
