"""The driver contract: who carries out a domain's motions, and how Stop reaches them.

A driver moves a robot (or a simulated one) along the motions a domain plans. It is a
registered kind of its own (``empc_register_drivers``), chosen by the run config's ``driver:``
section, separate from the domain (which plans, perceives and asks) and from the robot models
(kinematic chains). Threads:

* the session thread calls :meth:`Driver.begin_run` at the start of every run,
  :meth:`Driver.run` (through ``Domain.move``) for every motion, and :meth:`Driver.end_run`
  when the run ends, however it ends;
* :meth:`Driver.on_stop` and :meth:`Driver.on_continue` are called from the thread that
  pressed (the tablet's server, the monitor's, a watchdog, the driver's own link), possibly
  while :meth:`Driver.execute` runs: they must be idempotent and quick (never wait for the
  robot) and make a running ``execute`` return promptly with a ``stopped`` outcome;
* joint-state listeners (:meth:`Driver.add_state_listener`) are called from the driver's
  thread, ``listener(joint_names, positions)``; motion listeners
  (:meth:`Driver.add_motion_listener`) from the session thread, ``listener(motion)``, as a
  motion is handed to :meth:`Driver.execute` (the monitor draws the planned arm beside the
  measured one from them).

A driver that finds the robot unfit to go on (a fault, an e-stop, a lost link, a timeout)
holds the run with :meth:`Driver.hold`, i.e. ``control.stop("robot", reason)``: the run then
waits for a person's deliberate Continue and never goes on by itself.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from ..errors import EmpcError
from .motion import Motion, MotionOutcome

if TYPE_CHECKING:
    from ..run_control import RunControl

__all__ = ["Driver", "DriverRun", "DriverError", "StateListener", "MotionListener", "InstantDriver", "played_at_once"]

log = logging.getLogger(__name__)

StateListener = Callable[[Sequence[str], np.ndarray], None]
"""``listener(joint_names, positions)``: the arm's joint positions (n,) [rad] as the driver
last heard or commanded them."""

MotionListener = Callable[[Motion], None]
"""``listener(motion)``: the :class:`Motion` the driver is about to carry out (its plan)."""


class DriverError(EmpcError):
    """A driver could not start (no connection to the robot, a missing library); the message
    says what to check."""


@dataclass(frozen=True)
class DriverRun:
    """What a driver is told at the start of a run.

    Attributes:
        control: the session's Stop / Continue (:class:`~empc_core.run_control.RunControl`).
        live: whether a person follows the run as it happens (a monitor or a tablet): a
            simulated arm then moves in real time, so that Stop can catch it mid-motion.
    """

    control: "RunControl"
    live: bool = False


class Driver(ABC):
    """Carries out a domain's motions; see the module docstring for the threads.

    Attributes:
        name: how logs and errors name the driver.
        stops: motions that ended ``stopped`` so far (the session checks it after every attempt).
        last_outcome: the outcome of the last motion, or None.
    """

    name = "driver"
    needs_robot = False
    """Whether the session hands the driver the arm's model (:meth:`use_robot`) before a run."""
    ended_by = ""
    """Why the run ends before its last step, in words (Ctrl-C or SIGTERM at the terminal, the
    run closed from outside, an exception), set by the session: ``"the run did not reach its
    end"`` from just after :meth:`begin_run` while the run is in progress, ``""`` once it went to
    its end, else why it ended, before :meth:`end_run`. A driver that moves the arm at the end
    of a run (the ros2 driver's ``return_home``) moves only when it is ``""``: after an
    interruption nothing moves by itself. (The session has also stopped the run by then, with
    source ``"operator"`` or ``"error"``, so :meth:`on_stop` stopped a motion in progress.)"""

    playback_speed = 1.0
    """Seconds of a motion's plan played per second of the run (a real arm: 1; the simulated
    arm: its ``speed``); the monitor plays the planned arm at this pace."""

    def __init__(self) -> None:
        self.stops = 0
        self.last_outcome: MotionOutcome | None = None
        self._run: DriverRun | None = None
        self._state_listeners: list[StateListener] = []
        self._motion_listeners: list[MotionListener] = []
        self._last_names: tuple[str, ...] = ()

    # -- the session's calls ---------------------------------------------------------------

    @property
    def interruptible(self) -> bool:
        """Whether a motion can end ``stopped`` (False for a simulation that moves instantly)."""
        return True

    @property
    def control(self) -> "RunControl | None":
        """The control of the run in progress (None between runs)."""
        run = self._run
        return run.control if run is not None else None

    def use_robot(self, chain: Any, safe_pose: Any = None) -> None:
        """The domain's arm (a :class:`~empc_core.robots.KinematicChain`) and its safe pose (n,)
        [rad] (session thread, before :meth:`begin_run`; only when :attr:`needs_robot`)."""

    def begin_run(self, run: DriverRun) -> None:
        """A run starts (session thread). Connect here, or raise :class:`DriverError` saying why not."""
        self._run = run

    def end_run(self) -> None:
        """The run ended, however it ended (session thread): nothing may move until the next."""
        self._run = None

    def run(self, motion: Motion) -> MotionOutcome:
        """Carry out ``motion`` (:meth:`execute`) and keep count (session thread); a motion
        asked for while the run is stopped does not start."""
        control = self.control
        if control is not None and control.stopped:  # not started: the arm is where the last motion left it
            outcome = MotionOutcome("stopped", self.stop_reason(), 0.0, self.positions(motion.joint_names), "",
                                    time.time())
        else:
            for listener in list(getattr(self, "_motion_listeners", ())):
                try:
                    listener(motion)
                except Exception:  # a view's failure must not stop the arm
                    log.exception("driver %s: a motion listener failed", self.name)
            outcome = self.execute(motion)
            if not isinstance(outcome, MotionOutcome):
                raise TypeError(f"driver {self.name!r}: execute returned {type(outcome).__name__}; it must return "
                                "a MotionOutcome")
        if not outcome.joint_names and outcome.positions is not None:
            outcome = dataclasses.replace(outcome, joint_names=motion.joint_names)
        if outcome.stopped:
            self.stops += 1
        self.last_outcome, self._last_names = outcome, motion.joint_names
        return outcome

    def positions(self, joint_names: Sequence[str]) -> tuple[float, ...] | None:
        """Where the driver's last motion of ``joint_names`` left the arm [rad], in their order;
        None before the first. (Where the last motion ended, not a live reading: an arm moved
        by hand since is caught by the driver's own check of where a motion starts.)"""
        outcome = self.last_outcome
        if outcome is None or outcome.positions is None or tuple(joint_names) != self._last_names:
            return None
        return outcome.positions

    def live_positions(self, joint_names: Sequence[str]) -> tuple[float, ...] | None:
        """Where the arm is now [rad], read from the robot when the driver can (by default:
        :meth:`positions`); the session plans the way to the safe state from it."""
        return self.positions(joint_names)

    @abstractmethod
    def execute(self, motion: Motion) -> MotionOutcome:
        """Move along ``motion`` and return how it ended; return promptly with a ``stopped``
        outcome once :meth:`on_stop` was called."""

    def on_stop(self, source: str) -> None:
        """Stop was pressed (any thread): cancel the motion in progress. Idempotent and quick."""

    def on_continue(self, source: str) -> None:
        """Continue was pressed after a Stop (any thread)."""

    def close(self) -> None:
        """Release the robot and the connection; idempotent."""

    # -- helpers for drivers ---------------------------------------------------------------

    def hold(self, reason: str) -> bool:
        """Hold the run (``control.stop("robot", reason)``) and say so in the terminal; False
        when it was already held or no run is in progress."""
        control = self.control
        log.warning("driver %s: %s", self.name, reason)
        return control.stop("robot", reason) if control is not None else False

    def stop_reason(self) -> str:
        """Why the run is held, in words, for a stopped outcome."""
        control = self.control
        if control is None or control.stopped_by is None:
            return "stopped"
        return f"stopped by the {control.stopped_by}" + (f": {control.reason}" if control.reason else "")

    def take_measured(self) -> tuple[tuple[str, ...], list[tuple[float, tuple[float, ...]]]]:
        """The arm's measured joint states since the last call, at a bounded rate: the robot's
        joint names and ``(wall-clock time [s since the epoch], positions (n,) [rad])`` samples
        (session thread; the session logs them as ``arm_measured``). A driver that measures
        nothing (the simulated arm) returns ``((), [])``, and nothing is logged."""
        return (), []

    def add_state_listener(self, listener: StateListener) -> None:
        """Call ``listener(joint_names, positions)`` with every joint state the driver has."""
        self._state_listeners.append(listener)

    def add_motion_listener(self, listener: MotionListener) -> None:
        """Call ``listener(motion)`` with every motion as it starts (the session thread, right
        before :meth:`execute`; not for a motion asked for while the run is stopped)."""
        if not hasattr(self, "_motion_listeners"):  # (a driver whose __init__ skipped the base's)
            self._motion_listeners = []
        self._motion_listeners.append(listener)

    def publish_state(self, joint_names: Sequence[str], positions: np.ndarray) -> None:
        """Tell the state listeners (drivers call this as joint states come)."""
        for listener in list(self._state_listeners):
            try:
                listener(joint_names, positions)
            except Exception:  # a view's failure must not stop the arm's driver
                log.exception("driver %s: a joint-state listener failed", self.name)


def played_at_once(motion: Motion) -> MotionOutcome:
    """The outcome of ``motion`` played to its end in no time: ``done``, ``played_s`` its
    duration [s], the positions [rad] and phase of its last knot (none for a motion without segments)."""
    if not motion.segments:
        return MotionOutcome("done", ended_at=time.time())
    duration = motion.duration
    phase, q = motion.at(duration)
    return MotionOutcome("done", "", duration, tuple(q), phase, time.time())


class InstantDriver(Driver):
    """Plays every motion to its end at once (:func:`played_at_once`): the driver of a domain
    that no session has handed one, e.g. a domain's own tests calling ``execute``."""

    name = "instant"

    @property
    def interruptible(self) -> bool:
        return False

    def execute(self, motion: Motion) -> MotionOutcome:
        return played_at_once(motion)
