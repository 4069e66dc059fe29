"""Stop and Continue: holding a run from outside the session thread.

Whoever holds the session's :class:`RunControl` (the participant's tablet, the operator's
monitor, a robot driver) may :meth:`~RunControl.stop` the run at any moment, from any thread.
Listeners hear of it at once, in the caller's thread, so a monitor can freeze its arm playback
and a robot driver can cancel the motion in progress (:meth:`empc_core.domain.Domain.on_stop`).
The session itself holds at its next *checkpoint* — before every decision and before every
motion (:meth:`~empc_core.domain.Domain.execute`) — and waits there until somebody
deliberately calls :meth:`~RunControl.resume`. Every press is logged by the session, in its
own thread and in order, at the checkpoint that follows it: a ``stop`` and a ``continue`` event
with who pressed (``source``), the wall-clock time of the press (``at``, seconds since the
epoch), why when the stopper said so (``reason``, e.g. a watchdog's "the tablet's link was
lost") and where the run was held (``before``), so a Stop pressed and withdrawn while a
question was open is logged too. Whoever watches the run may also :meth:`~RunControl.note`
an event of its own for the session to log in the same way and order (the tablet notes each
``link_drop``: a connection that dropped, and for how long).

Sources used by the framework: ``"tablet"`` (the participant), ``"monitor"`` (the operator),
``"watchdog"`` (nobody could press Stop: no tablet connected, or its link was lost; see
:mod:`empc_core.safety`), ``"robot"`` (a driver's fault or e-stop) and ``"operator"`` (Ctrl-C or
SIGTERM at the operator's terminal) and ``"error"`` (the run ended on an exception): the session
stops the run itself when it ends before its last step, so that a motion in progress is stopped
where it is and everyone watching hears it (:meth:`Session.run <empc_core.session.Session.run>`).

A run nobody stops pays one attribute read per checkpoint.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, Callable

from .errors import RunStopped
from .events import CONTINUE, STOP

__all__ = ["RunControl", "StopListener", "ResumeGuard", "RUN_ENDED"]

log = logging.getLogger(__name__)

StopListener = Callable[[str, str], None]
"""``listener(kind, source)`` with ``kind`` ``"stop"`` or ``"continue"`` and ``source`` who
pressed it (``"tablet"``, ``"monitor"``, ...)."""

RUN_ENDED = "the run has ended; nothing moves until a new run starts"
"""What the views say of a final stop (:meth:`RunControl.stop` with ``final``), and why its
Continue is refused."""

ResumeGuard = Callable[[str], "str | None"]
"""``guard(source)``: why a Continue from ``source`` must be refused now (words), or None to
allow it; e.g. the safety watchdog refuses while no stop device is connected."""


class RunControl:
    """The Stop / Continue state of one session (thread-safe).

    Attributes:
        stopped_by: who stopped the run while it is stopped, else None.
        reason: why, in words, while it is stopped (``""`` when the stopper gave none).
        refused: why the last Continue was refused by a guard (``""`` when it was not).
    """

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self.stopped_by: str | None = None
        self.reason = ""
        self._stopped_at = 0.0
        self._presses: list[dict[str, Any]] = []
        self._closed = False
        self._listeners: list[StopListener] = []
        self._guards: list[ResumeGuard] = []
        self.refused = ""
        self._final = False  # the stop holds a run that has ended (stop(final=True)): no Continue
        self._after_final: tuple[str, str] | None = None  # the last stop asked for while it held

    @property
    def stopped(self) -> bool:
        return self.stopped_by is not None

    @property
    def closed(self) -> bool:
        """Whether the run was ended from outside (:meth:`close`)."""
        return self._closed

    @property
    def final(self) -> bool:
        """Whether the hold is a final stop (:meth:`stop` with ``final``): the run has ended and
        no Continue takes it back."""
        return self._final

    def add_listener(self, listener: StopListener) -> None:
        """Call ``listener(kind, source)`` at every stop and continue, from the caller's thread."""
        with self._cond:
            self._listeners.append(listener)

    @property
    def guarded(self) -> bool:
        """Whether a guard (a safety watchdog) watches the run's Continue."""
        return bool(self._guards)

    def add_guard(self, guard: ResumeGuard) -> None:
        """Consult ``guard`` at every Continue (see :data:`ResumeGuard`)."""
        with self._cond:
            self._guards.append(guard)

    def stop(self, source: str, reason: str = "", final: bool = False) -> bool:
        """Hold the run before its next decision or motion; False when it was already stopped.
        ``reason`` (words) is logged with the stop and shown to the person and the operator.

        ``final``: the run is ending early (the session's own stop at Ctrl-C, SIGTERM or an
        error): the hold refuses every Continue ("the run has ended") until :meth:`release`;
        a stop asked for meanwhile is kept and holds the next run on this control."""
        with self._cond:
            if self.stopped_by is not None or self._closed:
                if self._final and not self._closed:
                    self._after_final = (source, reason)
                return False
            self.stopped_by, self.reason, self._stopped_at = source, reason, time.monotonic()
            self._final = final
            self._presses.append(STOP.make(source=source, at=round(time.time(), 3),
                                           **({"reason": reason} if reason else {})))
            listeners = list(self._listeners)
        self._tell(listeners, "stop", source)
        return True

    def restate(self, source: str, reason: str) -> bool:
        """Say anew why the run is held, while ``source`` holds it (e.g. the watchdog's "no
        tablet" becomes "waiting for Start" once one connects); False otherwise."""
        with self._cond:
            if self.stopped_by != source:
                return False
            self.reason = reason
            listeners = list(self._listeners)
        self._tell(listeners, "stop", source)
        return True

    def note(self, event: dict[str, Any]) -> None:
        """Have the session log ``event`` (a dict with its ``"event"`` name) at its next
        checkpoint, in order with the presses, with ``t``, ``attempt`` and ``before`` added."""
        with self._cond:
            self._presses.append(dict(event))

    def resume(self, source: str) -> bool:
        """Let a stopped run go on; False when it was not stopped or a guard refused (then
        :attr:`refused` says why, in words)."""
        with self._cond:
            if self.stopped_by is None:
                self.refused = ""
                return False
            if self._final:
                self.refused = f"{RUN_ENDED} (check where the arm is first)"
                return False
            for guard in self._guards:
                why = guard(source)
                if why:
                    self.refused = why
                    return False
            self.refused = ""
            self.stopped_by, self.reason = None, ""
            self._presses.append(CONTINUE.make(source=source, at=round(time.time(), 3),
                                               held_s=round(time.monotonic() - self._stopped_at, 3)))
            self._cond.notify_all()
            listeners = list(self._listeners)
        self._tell(listeners, "continue", source)
        return True

    def release(self, source: str) -> bool:
        """A new run starts on this control after the final stop by ``source`` (the session's
        own, :meth:`stop` with ``final``) held the one that ended early: the presses of that run
        not logged yet are dropped, and the new run starts unheld, or held by the last stop
        asked for while the final one held (a fault, an e-stop, a Stop: its ``stop`` is logged
        at the new run's first checkpoint). No listener is told of the release itself. False
        when the control is not held by a final stop of ``source``."""
        with self._cond:
            if self.stopped_by != source or not self._final:
                return False
            after, self._after_final, self._final = self._after_final, None, False
            self._presses = []
            self.stopped_by, self.reason = None, ""
            if after is not None:
                self.stopped_by, self.reason, self._stopped_at = after[0], after[1], time.monotonic()
                self._presses.append(STOP.make(source=after[0], at=round(time.time(), 3),
                                               **({"reason": after[1]} if after[1] else {})))
            self._cond.notify_all()
        return True

    def close(self) -> None:
        """End the run: a checkpoint waiting now, or reached later, raises :class:`RunStopped`."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def checkpoint(self, before: str, t: int, attempt: int,
                   emit: Callable[[dict[str, Any]], None] | None = None, hold: bool = True) -> None:
        """Called by the session before a decision (``before="decision"``) or a motion
        (``"motion"``) of attempt ``attempt`` of step ``t``: logs the presses since the last
        checkpoint through ``emit`` and, while the run is stopped (and ``hold``), waits for
        Continue. The session's last call, before ``session_end``, only logs. A run closed
        meanwhile raises :class:`RunStopped` once what was pressed is logged."""
        if not self._presses and self.stopped_by is None and not self._closed:
            return
        while True:
            with self._cond:
                closed = self._closed
                presses, self._presses = self._presses, []
                held = hold and self.stopped_by is not None
            if emit is not None:
                for press in presses:
                    emit({**press, "t": t, "attempt": attempt, "before": before})
            if closed:
                raise RunStopped("the run was closed")
            if not held:
                return
            with self._cond:
                self._cond.wait_for(lambda: self._closed or self.stopped_by is None)

    def log_pending(self, before: str, t: int, attempt: int, emit: Callable[[dict[str, Any]], None]) -> None:
        """Log the presses and notes not logged yet, neither holding nor raising: the
        session's last call when the run was ended from outside (:meth:`close`) while it was
        not at a checkpoint (e.g. waiting for an answer)."""
        with self._cond:
            presses, self._presses = self._presses, []
        for press in presses:
            emit({**press, "t": t, "attempt": attempt, "before": before})

    @staticmethod
    def _tell(listeners: list[StopListener], kind: str, source: str) -> None:
        """Tell every listener, in order (the arm's first). One listener's failure must not keep
        the others from hearing: an exception is logged; a Ctrl-C or SIGTERM that arrives while
        one listens (a second one at an early end, say) is raised once all have heard."""
        interrupted: BaseException | None = None
        for listener in listeners:
            try:
                listener(kind, source)
            except Exception:
                log.exception("run control: a %s listener failed", kind)
            except BaseException as exc:  # (KeyboardInterrupt, SystemExit, an operator's signal)
                if interrupted is None:
                    interrupted = exc
        if interrupted is not None:
            raise interrupted
