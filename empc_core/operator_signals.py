"""The operator's signals to a running command: Ctrl-C (SIGINT) and SIGTERM end a run with the
arm held, whatever the process inherited.

A process started as a background job of a script (``empc run --ui … &`` in a shell without job
control) inherits SIGINT *ignored*, and Python then keeps ignoring it: the operator's Ctrl-C, or
a ``kill -INT``, would be dropped without a word while the robot goes on. :func:`operator_signals`
makes both signals raise :class:`OperatorSignal` (a :class:`KeyboardInterrupt`) in the main
thread for as long as the run lasts, so they take the same path as Ctrl-C in a terminal: the arm
is held first, the stop is logged with the signal's words, and the views close. The handlers
that were there before are put back afterwards.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator

__all__ = ["OperatorSignal", "operator_signals", "REASONS"]

#: the words logged with the operator's stop, per signal
REASONS = {signal.SIGINT: "Ctrl-C in the terminal", signal.SIGTERM: "SIGTERM: the system asked the run to end"}


class OperatorSignal(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived; ``signum`` says which, ``reason`` in words (:data:`REASONS`),
    ``exit_code`` is the shell's ``128 + signum`` (130 for Ctrl-C, 143 for SIGTERM)."""

    def __init__(self, signum: int):
        super().__init__(REASONS.get(signum, f"signal {signum}"))
        self.signum = int(signum)
        self.reason = REASONS.get(signum, f"signal {signum}")
        self.exit_code = 128 + self.signum


def _raise(signum: int, frame: object) -> None:
    raise OperatorSignal(signum)


@contextlib.contextmanager
def operator_signals() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise :class:`OperatorSignal` in the main thread
    (even when SIGINT was inherited ignored). Off the main thread, where Python allows no
    handler, the block runs with the process's handlers as they are."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = {s: signal.getsignal(s) for s in REASONS}
    for s in REASONS:
        signal.signal(s, _raise)
    try:
        yield
    finally:
        for s, handler in before.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)
