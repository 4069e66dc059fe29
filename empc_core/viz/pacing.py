"""Run control from the views: pause, resume, a run-speed limit, and stopping a run.

The session itself never sleeps for a UI; the monitor observer calls :meth:`Pacer.before_decision`
and :meth:`Pacer.after_step` from its ``on_event``, so a paused or slowed run waits there, in
the session thread, while every view stays live. Once the views close, those calls (and a
tablet question) raise :class:`RunStopped`, which ends the run without inventing answers.
"""

from __future__ import annotations

import threading
import time

from ..errors import RunStopped

__all__ = ["RunStopped", "Pacer"]


class Pacer:
    """Holds the session at decisions while paused, and spaces steps at most ``speed`` per second.

    Args:
        speed: the speed limit [steps/s]; ``0`` for none.
    """

    def __init__(self, speed: float = 0.0):
        if speed < 0:
            raise ValueError(f"speed must be ≥ 0 steps/s, got {speed}")
        self._cond = threading.Condition()
        self._speed = float(speed)
        self._paused = False
        self._stopped = False
        self._last_step: float | None = None
        self._waiting = 0

    @property
    def waiting(self) -> int:
        """Session threads held in :meth:`before_decision` now."""
        return self._waiting

    @property
    def paused(self) -> bool:
        return self._paused

    @property
    def speed(self) -> float:
        """The speed limit [steps/s]; 0 for none."""
        return self._speed

    def pause(self) -> None:
        with self._cond:
            self._paused = True

    def resume(self) -> None:
        with self._cond:
            self._paused = False
            self._cond.notify_all()

    def set_speed(self, speed: float) -> None:
        """Change the limit [steps/s] (0: none); a step already waiting uses the new one."""
        if speed < 0:
            raise ValueError(f"speed must be ≥ 0 steps/s, got {speed}")
        with self._cond:
            self._speed = float(speed)
            self._cond.notify_all()

    def stop(self) -> None:
        """End the run: a waiting or later call raises :class:`RunStopped`."""
        with self._cond:
            self._stopped = True
            self._cond.notify_all()

    def before_decision(self) -> None:
        """Block while paused."""
        with self._cond:
            self._waiting += 1
            try:
                self._cond.wait_for(lambda: self._stopped or not self._paused)
            finally:
                self._waiting -= 1
            self._check()

    def after_step(self) -> None:
        """Block until ``1 / speed`` seconds have passed since the previous step ended (and
        while paused)."""
        with self._cond:
            while True:
                self._check()
                now = time.monotonic()
                due = None if self._speed <= 0 or self._last_step is None else self._last_step + 1.0 / self._speed
                if not self._paused and (due is None or now >= due):
                    break
                self._cond.wait(None if self._paused else due - now)
            self._last_step = time.monotonic()

    def _check(self) -> None:
        if self._stopped:
            raise RunStopped("the views were closed during the run")
