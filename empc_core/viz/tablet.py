"""The user's tablet: a responder whose questions are answered in a browser.

:meth:`TabletResponder.ask` shows the query on every connected tablet (its prompt, its image
when the request has one, and multiple-choice buttons, or a drawing surface for ``points``
queries) and blocks the session thread until an answer arrives. Every browser that connects,
or reloads, sees the pending query; the first answer counts and the other tablets are told it
was answered. With ``on_timeout: proceed`` an *engagement-only* question lapses after
``timeout_s`` seconds (``ask`` returns ``NoAnswer`` and the lapse is logged; the session records
``answered: false``); a task-assistive query always waits.

The tablet also carries the "Desired engagement" slider once bound to a session
(:meth:`TabletResponder.bind`): a change takes effect at the session's next decision.

Drawing queries read ``QueryRequest.fields``: ``points`` (int, how many points to draw; any
number ≥ 1 when absent) and ``angle`` (true, or ``{"min": rad, "max": rad}``: an angle slider,
default range ±π). The answer is ``{"points": [[x, y], ...]}`` in image pixels (see
:mod:`.marks`) plus ``"angle"`` [rad] when asked; choices answer the option, yes/no a bool.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..domain import Answer, NoAnswer, QueryRequest
from .marks import blank_canvas
from .pacing import RunStopped
from .server import server_url, start_server

if TYPE_CHECKING:
    import viser

    from ..session import Session
    from .tablet_view import TabletView

__all__ = ["TabletOptions", "PendingQuery", "TabletResponder"]

log = logging.getLogger(__name__)


class TabletOptions(BaseModel):
    """Where the tablet is served and what happens when nobody answers."""

    model_config = ConfigDict(extra="forbid")

    host: str = Field("127.0.0.1", description="address to bind; 0.0.0.0 serves every interface")
    port: int = Field(8081, ge=0, le=65535, description="port (0: any free port; a busy one moves to the next)")
    on_timeout: Literal["wait", "proceed"] = Field(
        "wait", description="proceed: an engagement-only question lapses after timeout_s (task-assistive ones wait)")
    timeout_s: float = Field(60.0, gt=0, description="how long an engagement-only question waits with proceed [s]")


@dataclass
class PendingQuery:
    """One question on the tablet, from ``ask`` until it is answered, lapses or is cancelled.

    Attributes:
        serial: 1, 2, … per responder; a view's answer names the serial it answers.
        asked_at: ``time.monotonic()`` when it was shown [s].
        image: what the tablet shows (the request's image; a blank canvas for a points query
            without one; None otherwise), (H, W, 3) uint8.
        outcome: ``""`` while open, then ``"answered"``, ``"lapsed"`` or ``"cancelled"``.
        answered_by: the viser client id whose answer counted.
    """

    serial: int
    request: QueryRequest
    asked_at: float
    image: np.ndarray | None
    answer: Answer | None = None
    outcome: str = ""
    answered_by: int | None = None
    closed: threading.Event = field(default_factory=threading.Event)

    @property
    def task_assistive(self) -> bool:
        return self.request.query.is_task_assistive(self.request.step.skill)


def _image_for(request: QueryRequest) -> np.ndarray | None:
    if request.image is not None:
        image = np.asarray(request.image)
        if image.ndim == 2:
            image = np.repeat(image[:, :, None], 3, axis=2)
        return np.ascontiguousarray(image[:, :, :3], dtype=np.uint8)
    return blank_canvas() if request.query.answer_kind == "points" else None


class TabletResponder:
    """Responder answered on the tablet view (``source = "tablet"``).

    Attributes:
        pending: the open question, or None.
        last: the most recent question, open or not.
        timeouts: questions that lapsed.
    """

    source = "tablet"

    def __init__(self, options: TabletOptions | None = None):
        self.options = options or TabletOptions()
        self.server: "viser.ViserServer | None" = None
        self.pending: PendingQuery | None = None
        self.last: PendingQuery | None = None
        self.timeouts = 0
        self.g_des: float | None = None
        self._session: "Session | None" = None
        self._lock = threading.RLock()
        self._serial = 0
        self._outcomes: dict[int, str] = {}
        self._views: dict[int, "TabletView"] = {}
        self._closed = False

    # -- serving ---------------------------------------------------------------------------

    @property
    def url(self) -> str | None:
        """The tablet's address once started."""
        return None if self.server is None else server_url(self.server)

    @property
    def bound(self) -> bool:
        """Whether the desired-engagement slider reaches a session."""
        return self._session is not None

    def start(self, host: str | None = None, port: int | None = None) -> str:
        """Serve the tablet (``host``/``port`` override the options); the address. Idempotent."""
        with self._lock:
            if self.server is None:
                server = start_server(host or self.options.host, self.options.port if port is None else port,
                                      "empc tablet")
                server.on_client_connect(self._connect)
                server.on_client_disconnect(self._disconnect)
                self.server = server
            return server_url(self.server)

    def bind(self, session: "Session") -> None:
        """Let the tablet's slider change ``session``'s ``g_des`` (from its next decision)."""
        with self._lock:
            self._session = session
            self.g_des = session.user.g_des
            views = list(self._views.values())
        for view in views:
            view.show_g_des()

    def reset(self, seed: int) -> None:
        """At the start of a run: serve the tablet if nobody started it, and say where."""
        if self.server is None and not self._closed:
            print(f"tablet: {self.start()}", flush=True)

    def close(self) -> None:
        """Cancel the open question (``ask`` raises :class:`~.pacing.RunStopped`) and stop the
        server. Idempotent."""
        with self._lock:
            self._closed = True
            pending = self.pending
            if pending is not None and not pending.outcome:
                pending.outcome = "cancelled"
                pending.closed.set()
            server, self.server = self.server, None
            self._views.clear()
        if server is not None:
            server.stop()

    def _connect(self, client: "viser.ClientHandle") -> None:
        from .tablet_view import TabletView

        view = TabletView(self, client)
        with self._lock:
            if self._closed:
                return
            self._views[client.client_id] = view
        view.show_g_des()
        view.refresh()

    def _disconnect(self, client: "viser.ClientHandle") -> None:
        with self._lock:
            self._views.pop(client.client_id, None)

    def _each_view(self, method: str, *args: Any) -> None:
        with self._lock:
            views = list(self._views.values())
        for view in views:
            try:
                getattr(view, method)(*args)
            except Exception:  # one broken browser tab must not stop the others
                log.exception("tablet: updating a view failed")

    # -- answering -------------------------------------------------------------------------

    def ask(self, request: QueryRequest) -> Answer | NoAnswer | None:
        """Show ``request`` and wait for the first answer (see the module docstring)."""
        if self.server is None:
            self.reset(0)
        with self._lock:
            if self._closed:
                raise RunStopped("the tablet was closed during the run")
            self._serial += 1
            pending = PendingQuery(self._serial, request, time.monotonic(), _image_for(request))
            self.pending = self.last = pending
        self._each_view("refresh")
        timeout = None
        if self.options.on_timeout == "proceed" and not pending.task_assistive:
            timeout = self.options.timeout_s
        pending.closed.wait(timeout)
        with self._lock:
            if not pending.outcome:
                pending.outcome = self._outcomes[pending.serial] = "lapsed"
                pending.closed.set()
                self.timeouts += 1
                log.warning("tablet: question %r at step %d, attempt %d lapsed after %.1f s without an answer",
                            request.query.name, request.step.index, request.attempt, self.options.timeout_s)
            if self.pending is pending:
                self.pending = None
        if pending.outcome != "answered":
            self._each_view("refresh")
        if pending.outcome == "cancelled":
            raise RunStopped("the tablet was closed during the run")
        if pending.outcome == "lapsed":
            return NoAnswer(f"timeout: no answer within {self.options.timeout_s:g} s (on_timeout: proceed)")
        return pending.answer

    def submit(self, client_id: int, serial: int, value: Any) -> str:
        """An answer from client ``client_id`` to question ``serial``: ``"accepted"`` for the
        first one, ``"answered"`` when another came first, ``"closed"`` when it lapsed or was
        cancelled."""
        with self._lock:
            pending = self.last
            if pending is None or pending.serial != serial or pending.outcome:
                return "answered" if self._outcomes.get(serial) == "answered" else "closed"
            request = pending.request
            kind = request.query.answer_kind
            correct = None if request.truth is None or kind == "points" else value == request.truth
            pending.answer = Answer(request.query.name, value, self.source,
                                    response_time_s=time.monotonic() - pending.asked_at, correct=correct)
            pending.answered_by = client_id
            pending.outcome = self._outcomes[serial] = "answered"
            pending.closed.set()
        self._each_view("refresh")
        return "accepted"

    # -- desired engagement ----------------------------------------------------------------

    def request_g_des(self, value: float) -> None:
        """The user moved the slider: ``g_des = value`` from the session's next decision."""
        with self._lock:
            session = self._session
            if session is None:
                return
            session.request_g_des(value)
            self.g_des = float(value)
        self._each_view("show_g_des", f"g_des {value:.2f} requested: it applies at the next decision")

    def on_event(self, event: dict[str, Any]) -> None:
        """Follow the session's ``g_des`` (the tablet is also an observer once bound)."""
        kind = event.get("event")
        if kind == "session_start" or kind == "g_des_change":
            with self._lock:
                self.g_des = float(event["g_des"])
            note = None if kind == "session_start" else f"g_des is {event['g_des']:.2f} since step {event['t']}"
            self._each_view("show_g_des", note)
