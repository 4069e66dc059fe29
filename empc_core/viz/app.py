"""``empc run CONFIG --ui``: the monitor and the tablet around a session run in a worker thread.

Given ``port``, the monitor is served on ``port`` and the tablet on ``port + 1`` (``port`` 0:
each on any free port); otherwise each on the port of its options (by default 8080 and 8081).
``host`` likewise overrides both (default: their options, loopback). When the run's responder
is the tablet, the queries are answered there; otherwise the tablet still carries the
desired-engagement slider.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

from ..session import Session, SessionResult
from .monitor import MonitorObserver, MonitorOptions
from .pacing import RunStopped
from .tablet import TabletOptions, TabletResponder

__all__ = ["UiApp", "run_with_ui"]


class UiApp:
    """Serves ``session`` in the monitor and the tablet and runs it in a worker thread.

    Args:
        host, port: override both views' addresses as in the module docstring (None: each
            view's own options).
        speed: the run speed limit [steps/s] (0: none) of the monitor added when the session
            has none of its own.

    Attributes:
        monitor: the monitor observer (added to the session's observers).
        tablet: the session's responder when it is the tablet, else a tablet of its own.
        result: the session's result once the run has finished.
        error: the exception that ended the run, if one did.
    """

    def __init__(self, session: Session, host: str | None = None, port: int | None = None, speed: float = 0.0):
        self.session = session
        self.host = host
        self.port = port
        self.monitor = next((o for o in session.observers if isinstance(o, MonitorObserver)), None)
        if self.monitor is None:
            self.monitor = MonitorObserver(MonitorOptions(speed=speed))
            session.observers.append(self.monitor)
        self.monitor.bind(session.domain)
        responder = session.responder
        self.tablet = responder if isinstance(responder, TabletResponder) else TabletResponder(TabletOptions())
        self.tablet.bind(session)
        if self.tablet not in session.observers:
            session.observers.append(self.tablet)
        self.result: SessionResult | None = None
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="empc-session", daemon=True)

    @property
    def monitor_url(self) -> str | None:
        return self.monitor.url

    @property
    def tablet_url(self) -> str | None:
        return self.tablet.url

    def start(self) -> "UiApp":
        """Start both servers, then the run."""
        self.monitor.start(self.host, self.port)
        self.tablet.start(self.host, None if self.port is None else (self.port + 1 if self.port else 0))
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

    def close(self) -> None:
        """Stop the run if it is still going and stop both servers (the session's other
        observers are the caller's to close)."""
        self.tablet.close()
        self.monitor.close()
        self._thread.join(timeout=5.0)


def run_with_ui(session: Session, host: str | None = None, port: int | None = None, speed: float = 1.0,
                out: Any = None) -> SessionResult | None:
    """Run ``session`` with both views, print their addresses, and keep serving after the run
    until Ctrl-C; the result, or None when interrupted before the run finished. ``speed`` is
    the initial run speed limit [steps/s] (0: none) unless the run configures a monitor of its
    own; it can be changed on the monitor."""
    out = out or sys.stdout
    app = UiApp(session, host, port, speed).start()
    print(f"monitor: {app.monitor_url}\ntablet:  {app.tablet_url}", file=out, flush=True)
    try:
        while app.running:
            time.sleep(0.2)
        app.join()
        print("run finished; the views stay up until Ctrl-C", file=out, flush=True)
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        return app.result
    finally:
        app.close()
