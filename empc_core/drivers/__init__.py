"""Robot drivers: who carries out a domain's motions (a simulated arm, a ROS 2 robot).

A registered kind of its own (``empc_register_drivers``), picked by the run config's
``driver: {name, options}``; without one a run uses the ``simulated`` driver, which is today's
simulation. ``ros2`` (:mod:`.ros2`, the optional extra ``ros``) drives a robot through
rosbridge; the fake robot to rehearse on (``empc fake-robot``) is not a driver and lives in
:mod:`empc_core.rehearse`. The contract: :mod:`.base`; what a driver is given: :mod:`.motion`.
"""

from .base import Driver, DriverError, DriverRun, MotionListener, StateListener
from .motion import MOTION_STATUSES, Motion, MotionOutcome, MotionStatus
from .simulated import SimulatedDriver, SimulatedDriverOptions

__all__ = ["Driver", "DriverError", "DriverRun", "StateListener", "MotionListener", "MOTION_STATUSES", "Motion",
           "MotionOutcome", "MotionStatus", "SimulatedDriver", "SimulatedDriverOptions"]
