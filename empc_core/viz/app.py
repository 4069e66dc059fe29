"""``empc run CONFIG --ui``: the monitor and the participant's tablet around a session run in a
worker thread.

Given ``port``, the monitor is served on ``port`` and the tablet on ``port + 1`` (``port`` 0:
each on any free port); otherwise each on the port of its options (by default 8080 and 8081).
``host`` is the tablet's address (default: its options, loopback); the monitor binds
``monitor_host`` (default: its options, loopback), so putting the tablet on the local network
never exposes the operator's controls. When the run's responder is the tablet, the queries are
answered there; otherwise the tablet still carries Stop and the engagement control.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any, Callable

from ..errors import RunStopped
from ..session import Session, SessionResult
from ..tablet import TabletOptions, TabletResponder
from ..tablet.access import exposure_warning, qr_text
from .monitor import MonitorObserver, MonitorOptions

__all__ = ["UiApp", "run_with_ui"]


class UiApp:
    """Serves ``session`` in the monitor and the tablet and runs it in a worker thread.

    Args:
        host: the tablet's address (None: its options').
        port: the monitor's port, the tablet on the next (None: each view's options').
        speed: the run speed limit [steps/s] (0: none) of the monitor added when the session
            has none of its own.
        monitor_host: the monitor's address (None: its options', loopback by default).
        token_file: where a tablet of its own keeps its token (None: a new token per run).

    Attributes:
        monitor: the monitor observer (added to the session's observers).
        tablet: the session's responder when it is the tablet, else a tablet of its own.
        result: the session's result once the run has finished.
        error: the exception that ended the run, if one did.
    """

    def __init__(self, session: Session, host: str | None = None, port: int | None = None, speed: float = 0.0,
                 monitor_host: str | None = None, token_file: str | None = None):
        self.session = session
        self.host = host
        self.port = port
        self.monitor_host = monitor_host
        self.monitor = next((o for o in session.observers if isinstance(o, MonitorObserver)), None)
        if self.monitor is None:
            self.monitor = MonitorObserver(MonitorOptions(speed=speed))
            session.observers.append(self.monitor)
        responder = session.responder
        self.tablet = responder if isinstance(responder, TabletResponder) else TabletResponder(
            TabletOptions(token_file=None if token_file is None else str(token_file)))
        self.tablet.bind(session)
        self.monitor.bind(session.domain, control=session.control, tablet=self.tablet,
                          driver=getattr(session, "driver", None))
        if self.monitor.robot_loader is None:
            from ..plugins import load_robot  # the app is the top floor: it may ask the registry

            self.monitor.robot_loader = load_robot
        self.result: SessionResult | None = None
        self.error: BaseException | None = None
        self._served = False
        self._thread = threading.Thread(target=self._run, name="empc-session", daemon=True)

    @property
    def monitor_url(self) -> str | None:
        return self.monitor.url

    @property
    def tablet_url(self) -> str | None:
        """The tablet's address with its token, as a device on its network opens it."""
        return self.tablet.url

    @property
    def tablet_local_url(self) -> str | None:
        """The tablet's address through loopback (this machine's browser, tests)."""
        return self.tablet.local_url

    def warnings(self) -> list[str]:
        """What to tell the operator about the addresses bound."""
        found = [self.tablet.warning, exposure_warning("monitor", self.monitor.bound_host or "127.0.0.1")]
        return [w for w in found if w]

    def serve(self) -> "UiApp":
        """Start both servers (once), not yet the run: their addresses are known from here on."""
        if not self._served:
            self.tablet.start(self.host, None if self.port is None else (self.port + 1 if self.port else 0))
            self.monitor.start(self.monitor_host, self.port)
            self._served = True
        return self

    def start(self) -> "UiApp":
        """Start both servers (unless :meth:`serve` did), then the run."""
        self.serve()
        self._thread.start()
        return self

    def _run(self) -> None:
        try:
            self.result = self.session.run()
        except RunStopped:
            pass
        except BaseException as exc:  # re-raised by join(); the views stay up
            self.error = exc

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def join(self, timeout: float | None = None) -> SessionResult | None:
        """Wait for the run (at most ``timeout`` [s]); its result, or None while it runs.
        Re-raises what ended the run."""
        self._thread.join(timeout)
        if self.error is not None:
            raise self.error
        return self.result

    def interrupt(self, reason: str = "Ctrl-C in the terminal") -> None:
        """The operator ended the run from the terminal: the arm is held first (a ``stop``
        by the ``"operator"``, heard at once by the domain and the driver), then the run and
        both servers are closed; the session logs the stop before it ends. Within about a
        second whatever the browsers are doing."""
        self.session.control.stop("operator", reason)
        self.session.control.close()
        self._thread.join(timeout=0.5)  # (the session logs the stop at its checkpoint)
        self.close(wait_s=0.5)

    def close(self, wait_s: float = 5.0) -> None:
        """Stop the run if it is still going and stop both servers (the session's other
        observers are the caller's to close); the run's thread is waited for ``wait_s``."""
        self.session.control.close()
        self.tablet.close()
        self.monitor.close()
        self._thread.join(timeout=wait_s)


def run_with_ui(session: Session, host: str | None = None, port: int | None = None, speed: float = 1.0,
                out: Any = None, monitor_host: str | None = None, qr: bool = True,
                token_file: Any = None,
                on_finished: Callable[[SessionResult], None] | None = None,
                on_signal: Callable[[BaseException], None] | None = None) -> SessionResult | None:
    """Run ``session`` with both views, print their addresses (the tablet's also as a QR code)
    and any exposure warning before the run starts, and keep serving after the run until
    Ctrl-C; the result, or None when interrupted before the run finished. ``on_finished(result)``
    is called as soon as the run ends, before the wait for Ctrl-C (``empc run --ui`` prints the
    metrics there). ``on_signal(exc)`` is told of the Ctrl-C (``KeyboardInterrupt``, or an
    :class:`~empc_core.operator_signals.OperatorSignal` for SIGTERM) that ended the wait. ``speed``
    is the initial run speed limit [steps/s] (0: none) unless the run configures a monitor of
    its own."""
    out = out or sys.stdout
    app = UiApp(session, host, port, speed, monitor_host=monitor_host, token_file=token_file).serve()
    print(f"monitor: {app.monitor_url}\ntablet:  {app.tablet_url}", file=out, flush=True)
    for warning in app.warnings():
        print(warning, file=sys.stderr, flush=True)
    if qr:
        print("scan with the tablet to open it:\n" + qr_text(app.tablet_url), file=out, flush=True)
    app.start()  # the run's own output (the step table) starts only now, below the addresses
    try:
        while app.running:
            time.sleep(0.2)
        result = app.join()
        if on_finished is not None and result is not None:
            on_finished(result)
        print("run finished; the views stay up until Ctrl-C", file=out, flush=True)
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt as exc:  # Ctrl-C, or an OperatorSignal (SIGTERM; empc_core.operator_signals)
        app.interrupt(getattr(exc, "reason", "Ctrl-C in the terminal"))
        if on_signal is not None:
            on_signal(exc)
        return app.result
    finally:
        app.close(wait_s=0.5)
