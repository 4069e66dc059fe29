"""The simulated arm: today's simulation, and a motion Stop can catch while a person watches.

Without a ``driver:`` section a run uses this driver with its defaults. With ``timing: auto``
(the default) a motion is instant when nobody follows the run live (the paper's study, sweeps,
headless runs: the outputs are those of a run without any driver) and takes its planned time,
times ``speed``, when a monitor or a tablet follows it (``empc run --ui``, a tablet
responder). Playing in real time, the driver advances the arm every ``tick_s`` (≤ 20 ms),
reports the joint positions to its state listeners (the monitor draws them) and wakes at once
on Stop: the motion ends ``stopped`` where the arm is, within one tick at the latest.
"""

from __future__ import annotations

import threading
import time
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from .base import Driver, DriverRun, played_at_once
from .motion import Motion, MotionOutcome

__all__ = ["SimulatedDriverOptions", "SimulatedDriver"]


class SimulatedDriverOptions(BaseModel):
    """Options of the ``simulated`` driver."""

    model_config = ConfigDict(extra="forbid")

    timing: Literal["auto", "real_time", "instant"] = Field(
        "auto", description="auto: real time when a monitor or tablet follows the run live, else instant")
    speed: float = Field(1.0, gt=0, le=100, description="playback speed in real time (2: twice as fast)")
    tick_s: float = Field(0.01, gt=0, le=0.02, description="control tick [s]: the arm advances and Stop is "
                                                           "checked at least this often")


class SimulatedDriver(Driver):
    """Plays each motion's joint trajectory, instantly or in real time (see the module)."""

    name = "simulated"

    def __init__(self, options: SimulatedDriverOptions | None = None):
        super().__init__()
        self.options = options or SimulatedDriverOptions()
        self._real_time = self.options.timing == "real_time"
        self._cancel = threading.Event()

    @property
    def real_time(self) -> bool:
        """Whether motions take their time in the run in progress."""
        return self._real_time

    @property
    def interruptible(self) -> bool:
        return self._real_time

    @property
    def playback_speed(self) -> float:
        return float(self.options.speed)

    def begin_run(self, run: DriverRun) -> None:
        super().begin_run(run)
        timing = self.options.timing
        self._real_time = timing == "real_time" or (timing == "auto" and run.live)

    def on_stop(self, source: str) -> None:
        self._cancel.set()

    def execute(self, motion: Motion) -> MotionOutcome:
        duration = motion.duration
        if not self._real_time or duration <= 0.0:
            return played_at_once(motion)
        self._cancel.clear()  # a Stop from here on is caught: the control is read after this
        control, speed, tick = self.control, self.options.speed, self.options.tick_s
        names = motion.joint_names
        start = time.monotonic()
        while True:
            elapsed = min(duration, (time.monotonic() - start) * speed)
            phase, q = motion.at(elapsed)
            if self._cancel.is_set() or (control is not None and (control.stopped or control.closed)):
                return MotionOutcome("stopped", self.stop_reason(), elapsed, tuple(q), phase, time.time())
            self.publish_state(names, q)
            if elapsed >= duration:
                return MotionOutcome("done", "", duration, tuple(q), phase, time.time())
            self._cancel.wait(min(tick, (duration - elapsed) / speed))
