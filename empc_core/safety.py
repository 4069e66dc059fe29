"""The safety watchdog: nothing moves while nobody can press Stop.

A run that relies on the participant's Stop (the tablet is its responder, or the run config
says ``safety: {require_stop_device: true}``) is watched by a :class:`StopWatchdog`. It stops
the run (:meth:`~empc_core.run_control.RunControl.stop` with source ``"watchdog"`` and the
reason in words, logged as a ``stop`` event) whenever

* the run starts and the person has not pressed Start yet (a study's "I'm ready. Start"
  screen just before the run counts as Start);
* no stop device is connected (the page was closed, the tablet went to sleep);
* a stop device's link is lost: its heartbeats stopped arriving for ``link_timeout_s`` (the
  Wi-Fi went away without closing the connection; :class:`~empc_core.tablet.TabletOptions`).

When a tablet connects again after its link dropped (a reload, a screen unlocked, a second of
Wi-Fi lost), the hold stays but is restated as :data:`RECONNECTED_REASON`: the person finds
their open question again and may answer it; the robot moves again only at their own "Go on"
(a Continue), never at the reconnection itself.

Leaving a watchdog hold needs a deliberate Continue (Start, Go on), never a timer; a Continue is
refused while no stop device is connected, from the tablet and from the operator's monitor
alike (:meth:`~empc_core.run_control.RunControl.add_guard`). Every hold is said at once on the
operator's terminal (standard error) and shown by the monitor and the tablet.

The stop devices are the tablet's live connections, counted by the tablet's server
(:mod:`empc_core.tablet.server`); the watchdog itself holds no thread and no timer.
"""

from __future__ import annotations

import sys
import threading
from typing import TYPE_CHECKING, Callable

from pydantic import BaseModel, ConfigDict, Field

if TYPE_CHECKING:
    from .run_control import RunControl

__all__ = ["SafetyConfig", "StopWatchdog", "START_REASON", "NO_DEVICE_REASON", "LINK_LOST_REASON",
           "RECONNECTED_REASON", "LINK_REASONS"]

START_REASON = "waiting for the person to press Start on the tablet"
NO_DEVICE_REASON = "no tablet is connected, so nobody could press Stop"
LINK_LOST_REASON = "the tablet's connection was lost, so its Stop could not reach the robot"
RECONNECTED_REASON = ("the tablet's connection dropped and came back; the robot waits until the person "
                      "presses Go on")
#: The holds of a link that dropped (before and after the tablet came back).
LINK_REASONS = (NO_DEVICE_REASON, LINK_LOST_REASON, RECONNECTED_REASON)


class SafetyConfig(BaseModel):
    """The run config's ``safety`` section."""

    model_config = ConfigDict(extra="forbid")

    require_stop_device: bool | None = Field(
        None, description="hold the run while no tablet can press Stop, and until the person presses Start "
                          "(default: when the tablet is the responder)")


def _say_on_stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


class StopWatchdog:
    """Holds a run (its :class:`~empc_core.run_control.RunControl`) while nobody can press Stop.

    Args:
        say: how the operator is told, one line of words per event (default: standard error).

    Attributes:
        devices: stop devices connected now.
        holds: how many times the watchdog held the run.
    """

    source = "watchdog"

    def __init__(self, say: Callable[[str], None] | None = None):
        self._say = say or _say_on_stderr
        self._lock = threading.Lock()
        self._control: "RunControl | None" = None
        self._guarded: set[int] = set()
        self.devices = 0
        self.holds = 0
        self._start_granted = False
        self._awaiting_start = False

    # -- what the watchdog watches --------------------------------------------------------

    def watch(self, control: "RunControl") -> None:
        """Watch ``control`` (a run's), from now on instead of the previous one."""
        with self._lock:
            self._control = control
            fresh = id(control) not in self._guarded
            self._guarded.add(id(control))
        if fresh:
            control.add_guard(self._guard)
            control.add_listener(self._heard)

    def _heard(self, kind: str, source: str) -> None:
        if kind == "continue":
            self._awaiting_start = False

    def unwatch(self) -> None:
        """Watch no run (a study between its runs)."""
        with self._lock:
            self._control = None

    @property
    def watching(self) -> bool:
        """Whether a run is watched now."""
        return self._control is not None

    def _guard(self, source: str) -> str | None:
        if self._control is not None and self.devices <= 0:
            return f"{NO_DEVICE_REASON}: open the tablet first"
        return None

    def grant_start(self) -> None:
        """The person pressed Start just before the run (a study's ready screen): the next
        :meth:`run_starting` does not hold for Start."""
        with self._lock:
            self._start_granted = True

    # -- events ----------------------------------------------------------------------------

    def run_starting(self, where: str = "") -> None:
        """A run is about to start: hold it until the person presses Start (or, with no
        device connected, until one connects and Start is pressed)."""
        with self._lock:
            granted, self._start_granted = self._start_granted, False
            self._awaiting_start = not granted
        if self.devices <= 0:
            self._hold(NO_DEVICE_REASON, where)
        elif not granted:
            self._hold(START_REASON, where, quiet=True)

    def devices_changed(self, count: int, lost: bool = False, where: str = "") -> None:
        """The number of stop devices connected is now ``count``; ``lost``: one of them
        stopped answering (its link died without closing)."""
        before, self.devices = self.devices, max(0, int(count))
        if lost:
            self._hold(LINK_LOST_REASON, where)
        elif self.devices == 0 and before > 0:
            self._hold(NO_DEVICE_REASON, where)
        elif self.devices > before:
            control = self._control
            if control is not None and self._awaiting_start and control.restate(self.source, START_REASON):
                self._say(f"safety: a tablet connected; the robot waits: {START_REASON}")
            elif control is not None and control.stopped_by == self.source:
                if control.reason in LINK_REASONS:
                    control.restate(self.source, RECONNECTED_REASON)
                self._say(f"safety: a tablet connected ({self.devices} now); the robot stays held until the person "
                          "presses Go on (Continue) on it")

    def _hold(self, reason: str, where: str = "", quiet: bool = False) -> None:
        control = self._control
        if control is None:
            return
        held = control.stop(self.source, reason)
        if held:
            self.holds += 1
        elif control.stopped_by == self.source and control.reason == RECONNECTED_REASON:
            control.restate(self.source, reason)  # came back, then dropped again: say so
        if held and quiet:
            self._say(f"safety: the robot waits: {reason}{where}")
        elif held or control.stopped:
            already = "" if held else f" (it was already stopped by the {control.stopped_by})"
            self._say(f"safety: the robot is held{already}: {reason}{where}. It moves again only after "
                      "Continue on a connected tablet.")
