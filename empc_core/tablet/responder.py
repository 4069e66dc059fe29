"""The participant's tablet: a responder whose questions are answered on the person's own device.

:meth:`TabletResponder.ask` puts the question on every connected page and blocks the session
thread until the first valid answer arrives. Each question has a number; an answer that names
any other number (a question that lapsed, was answered on another tablet, or was replaced) is
refused as *stale* and the page says so, so a tap can never land on the wrong question. With
``on_timeout: proceed`` an engagement-only question lapses after ``timeout_s`` seconds (the
page shows a countdown; ``ask`` returns :class:`~empc_core.domain.NoAnswer`); a task-assistive
question always waits.

Bound to a session (:meth:`TabletResponder.bind`, done by :func:`empc_core.runner.build_session`
and by ``--ui``), the tablet also observes the session: it shows what the robot is doing in
plain words (:mod:`.words`), carries the Stop button (the session's
:class:`~empc_core.run_control.RunControl`), and the desired-engagement control ("How
involved do you want to be?"), whose choice applies from the next decision.

A *drop* is the time from the moment no page could press Stop (the last connection closed, or
one fell silent: then from the last message heard) until a page connects again. Each is kept in
:attr:`TabletResponder.drops`, shown by the operator's monitor and logged (a ``link_drop``
event, noted on the session's control). While the safety watchdog holds the run for a drop the
tablet came back from (:data:`~empc_core.safety.RECONNECTED_REASON`), the open question is
shown again and may be answered; the robot moves again at the person's "Go on".
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from typing import TYPE_CHECKING, Any, Callable, Literal

from pydantic import BaseModel, ConfigDict, Field

from ..domain import Answer, NoAnswer, QueryRequest
from ..capabilities import ResponderBase
from ..errors import RunStopped
from ..operator_signals import REASONS
from ..events import ATTEMPT, DECISION, G_DES_CHANGE, LINK_DROP, PLAN_REVISION, SESSION_END, SESSION_START, STOP
from ..safety import LINK_LOST_REASON, RECONNECTED_REASON, START_REASON, StopWatchdog
from .access import exposure_warning, load_or_make_token, new_token, shown_host
from .form import FormQuestion
from .question import Question, check_value, summarize
from .switches import STOP_KEY, ScanOptions
from .words import ENGAGEMENT_LEVELS, StatusWords, engagement_words, plain_name, to_the_person

if TYPE_CHECKING:
    from ..run_control import RunControl
    from ..session import Session
    from .server import TabletServer

__all__ = ["TabletOptions", "TabletResponder"]

log = logging.getLogger(__name__)


class TabletOptions(BaseModel):
    """Where the tablet is served, what happens when nobody answers, and how questions show."""

    model_config = ConfigDict(extra="forbid")

    host: str = Field("127.0.0.1", description="address to bind; another device needs the LAN address (or 0.0.0.0)")
    port: int = Field(8081, ge=0, le=65535, description="port (0: any free port)")
    on_timeout: Literal["wait", "proceed"] = Field(
        "wait", description="proceed: an engagement-only question lapses after timeout_s (task-assistive ones wait)")
    timeout_s: float = Field(60.0, gt=0, description="how long an engagement-only question waits with proceed [s]")
    lock_ms: int = Field(1000, ge=0, le=5000,
                         description="a new question's answers stay locked this long after it appears and the finger "
                                     "has lifted [ms]")
    heartbeat_s: float = Field(0.5, ge=0.1, le=5.0,
                               description="how often the page and the server tell each other they are there [s]")
    link_timeout_s: float = Field(1.5, ge=0.5, le=30.0,
                                  description="a link with no heartbeat for this long is lost: the page says so and "
                                              "the safety watchdog holds the robot [s]")
    token_file: str | None = Field(
        None, description="keep the tablet's token in this file (owner-only; made when missing) so an open page "
                          "reconnects after a restart")
    label_engagement_only: bool = Field(
        False, description="mark engagement-only questions: 'this one is just for you; it does not change what "
                           "the robot does'")
    more_time: int = Field(10, ge=10, le=1000,
                           description="how often the person may press 'More time' on a question that can lapse; "
                                       "each press adds timeout_s (at least ten: WCAG 2.2.1)")
    warn_s: float = Field(20.0, ge=20.0, le=600.0,
                          description="the countdown warns this long before a question lapses [s] (at least 20)")
    scan: ScanOptions = Field(default_factory=ScanOptions,
                              description="switch scanning: off, one_switch (auto-scan) or two_switch (step scan)")
    text_size: Literal[100, 150, 200] = Field(
        100, description="the page's text size [%] until the person chooses another on their device")
    high_contrast: bool = Field(False, description="high contrast until the person chooses otherwise on their device")
    read_aloud: bool = Field(False, description="read each new question aloud (the browser's speech synthesis) "
                                                "until the person chooses otherwise on their device")


def _domain_check(request: QueryRequest, value: Any) -> str | None:
    """Why the domain cannot use ``value`` (its request's ``check``, said to the person), or None;
    a check that fails is logged and the answer taken (the domain's ``execute`` still judges it)."""
    check = request.check
    if check is None:
        return None
    try:
        reason = check(value)
    except Exception:
        log.exception("tablet: the domain's check of an answer to %r failed; the answer is taken", request.query.name)
        return None
    return str(reason) if reason else None


class TabletResponder(ResponderBase):
    """Responder answered on the participant's tablet (``source = "tablet"``).

    Attributes:
        token: this run's access token (in :attr:`url`).
        current: the open question, or None.
        last: the most recent question, open or not.
        timeouts: questions that lapsed.
        connections: pages connected now.
    """

    source = "tablet"
    live = True  # a person follows the run as it happens: a simulated arm moves in real time

    def __init__(self, options: TabletOptions | None = None):
        self.options = options or TabletOptions()
        if self.options.link_timeout_s <= self.options.heartbeat_s:
            raise ValueError(f"tablet: link_timeout_s ({self.options.link_timeout_s} s) must be longer than "
                             f"heartbeat_s ({self.options.heartbeat_s} s)")
        self.token = load_or_make_token(self.options.token_file) if self.options.token_file else new_token()
        self.watchdog = StopWatchdog()
        self.lost_links = 0
        self.drops: list[dict[str, Any]] = []  # the link_drop events, in order
        self._drop: dict[str, Any] | None = None  # the drop going on now
        self.instance = new_token()[:8]  # tells a reconnecting page that this is another server
        self._hold_for_start = False
        self.server: "TabletServer | None" = None
        self.current: Question | None = None
        self.last: Question | None = None
        self.timeouts = 0
        self.connections = 0
        self.g_des: float | None = None
        self.g_des_requested: float | None = None
        self._session: "Session | None" = None
        self._control: "RunControl | None" = None
        self._words = StatusWords()
        self._status = ("starting", "Waiting for the robot to start")
        self._step = (0, 0)
        self._plan: list[str] = []  # the targets of the plan the run follows (revised as it is)
        self._revised = ""  # why the plan was last revised, until the next step
        self._said = ""  # the robot's last explanation, until the next step
        self._retries_left = True
        self._finished = False
        self._lock = threading.RLock()
        self._number = 0
        self._closed = False
        self._listeners: list[Callable[[], None]] = []
        self._bound_host: str | None = None
        self.form: FormQuestion | None = None
        self._ended: str | None = None
        self._controls: set[int] = set()
        self._taken: dict[tuple[Any, str], str] = {}  # (number, key) of each answer taken → its result

    # -- serving ---------------------------------------------------------------------------

    @property
    def url(self) -> str | None:
        """The address to open on the tablet (with the token) once started."""
        if self.server is None:
            return None
        return f"http://{shown_host(self._bound_host or self.options.host)}:{self.server.port}/?t={self.token}"

    @property
    def local_url(self) -> str | None:
        """The same address through loopback (for this machine's own browser or tests)."""
        return None if self.server is None else f"http://127.0.0.1:{self.server.port}/?t={self.token}"

    @property
    def bound(self) -> bool:
        """Whether the tablet reaches a session (Stop and the engagement control work)."""
        return self._session is not None

    def start(self, host: str | None = None, port: int | None = None) -> str:
        """Serve the tablet (``host``/``port`` override the options); its address. Idempotent."""
        from .server import TabletServer

        with self._lock:
            if self.server is None:
                self._bound_host = host or self.options.host
                self.server = TabletServer(self, self._bound_host, self.options.port if port is None else port)
            return self.url

    @property
    def warning(self) -> str | None:
        """The exposure warning for the bound address, if it is not loopback."""
        return exposure_warning("tablet", self._bound_host or self.options.host)

    def add_listener(self, listener: Callable[[], None]) -> None:
        """Call ``listener()`` whenever what the tablet shows changes (any thread)."""
        self._listeners.append(listener)

    def bind(self, session: "Session") -> None:
        """Follow ``session``: its events, its Stop / Continue, its ``g_des``; and, when the
        run relies on this tablet's Stop (``session.require_stop_device``, by default when the
        tablet is its responder), hold it while nobody can press Stop (:mod:`empc_core.safety`).
        Idempotent."""
        with self._lock:
            if self._session is session:
                return
            self._session = session
            self.g_des = session.user.g_des
            self._words = StatusWords(getattr(session.domain, "status_words", None))
            self._finished = False
        self.use_control(session.control)
        required = getattr(session, "require_stop_device", None)
        if required is None:
            required = session.responder is self
        if required:
            self.watchdog.devices = self.connections
            self.watchdog.watch(session.control)
        else:
            self.watchdog.unwatch()
        if self not in session.observers:
            session.observers.append(self)
        self._changed()

    def unbind(self) -> None:
        """Stop following the bound session (a study moves on to its next part)."""
        with self._lock:
            self._session = None
            self._finished = False
            self._status = ("starting", "Please wait")
        self.watchdog.unwatch()
        self._changed()

    def use_control(self, control: "RunControl") -> None:
        """Let the Stop bar and Continue act on ``control`` (a session's, or a study's between
        its runs)."""
        with self._lock:
            self._control = control
            known = id(control) in self._controls
            self._controls.add(id(control))
        if not known:
            control.add_listener(lambda kind, source, _control=control: self._control_changed(_control, kind))
        self._changed()

    def _control_changed(self, control: "RunControl", kind: str) -> None:
        """Stop or Continue on ``control``: an open question's time limit pauses while the run
        is stopped and goes on with the time that was left."""
        with self._lock:
            question = self.current if control is self._control else None
            if question is not None and not question.outcome:
                if kind == STOP.name:
                    question.pause(time.monotonic())
                else:
                    question.resume(time.monotonic())
        self._changed()

    def reset(self, seed: int) -> None:
        """At the start of a run: serve the tablet if nobody started it, and say where."""
        if self.server is None and not self._closed:
            url = self.start()
            print(f"tablet: {url}", flush=True)
            if self.warning:
                print(self.warning, flush=True)
        with self._lock:
            self._finished = False

    def close(self) -> None:
        """Cancel the open question (``ask`` raises :class:`RunStopped`) and stop serving."""
        with self._lock:
            self._closed = True
            for question in (self.current, self.form):
                if question is not None and not question.outcome:
                    question.outcome = "cancelled"
                    question.closed.set()
            server, self.server = self.server, None
        if server is not None:
            server.stop()

    def connections_changed(self, count: int, lost: bool = False, silent_s: float = 0.0) -> None:
        """The server's live connections are now ``count``; ``lost``: one of them stopped
        sending heartbeats (its link died without closing) ``silent_s`` seconds ago. A drop
        begins (none connected, or one lost) or ends (one connected again: it is logged)."""
        now, wall = time.monotonic(), time.time()
        ended = None
        with self._lock:
            before, self.connections = self.connections, count
            if lost:
                self.lost_links += 1
            if (lost or (count == 0 and before > 0)) and self._drop is None:
                question = self.current if self.current is not None and not self.current.outcome else self.form
                self._drop = {"began": now - silent_s, "at": round(wall - silent_s, 3),
                              "how": "lost" if lost else "closed",
                              "question": question.number if question is not None and not question.outcome else None}
            elif count > before and self._drop is not None:
                drop, self._drop = self._drop, None
                ended = LINK_DROP.make(at=drop["at"], duration_s=round(now - drop["began"], 3), how=drop["how"],
                                       question=drop["question"])
                self.drops.append(ended)
            control = self._control
            where = f" (step {self._step[0]} of {self._step[1]})" if self._session is not None and self._step[1] else ""
        if ended is not None:
            log.warning("tablet: the connection dropped for %.1f s (%s)", ended["duration_s"], ended["how"])
            if control is not None and self._session is not None:
                control.note(ended)
        self.watchdog.devices_changed(count, lost=lost, where=where)
        self._changed()

    def _held_for_link(self) -> bool:
        """Whether the watchdog holds the run for a drop the tablet came back from (the
        person may answer; their "Go on" lets the robot move again)."""
        control = self._control
        return (control is not None and control.stopped_by == StopWatchdog.source
                and control.reason == RECONNECTED_REASON)

    def _changed(self) -> None:
        server = self.server
        if server is not None:
            server.notify()
        for listener in list(self._listeners):
            try:
                listener()
            except Exception:
                log.exception("tablet: a listener failed")

    # -- answering -------------------------------------------------------------------------

    def ask(self, request: QueryRequest) -> Answer | NoAnswer | None:
        """Show ``request`` and wait for its first valid answer (see the module docstring)."""
        if self.server is None:
            self.reset(0)
        if not request.query.asks:  # an explanation: said on the screen, nothing to answer
            with self._lock:
                if self._closed:
                    raise RunStopped("the tablet was closed during the run")
                self._said = request.prompt
            self._changed()
            return Answer(request.query.name, None, self.source, response_time_s=0.0, details={"said": True})
        with self._lock:
            if self._closed:
                raise RunStopped("the tablet was closed during the run")
            self._number += 1
            question = Question(self._number, request, time.monotonic())
            # "just for you": only a question whose answer changes nothing (a plan or a parameter
            # question assists no skill, and its answer still decides something)
            question.labelled = self.options.label_engagement_only and request.query.engagement_only
            if self.options.on_timeout == "proceed" and not question.task_assistive:
                question.deadline = question.asked_at + self.options.timeout_s
            if question.deadline is not None and self._control is not None and self._control.stopped:
                question.pause(question.asked_at)  # asked while stopped: its time starts at Continue
            self.current = self.last = question
            self._status = ("waiting", self._words.say("waiting", request.step.target))
        self._changed()
        timed = question.timed  # also when paused already (asked while stopped, or stopped at once)
        # a timed question looks at its clock at least every 0.25 s: Stop pauses it, Continue
        # gives it a new deadline (the time that was left), from another thread
        while not question.closed.wait(None if not timed else 0.25 if question.deadline is None else
                                       min(0.25, max(0.0, question.deadline - time.monotonic()))):
            with self._lock:
                if question.outcome or question.deadline is None or time.monotonic() < question.deadline:
                    continue
                question.outcome = "lapsed"
                question.closed.set()
                self.timeouts += 1
                log.warning("tablet: question %d (%r, step %d, attempt %d) lapsed after %.1f s without an answer",
                            question.number, request.query.name, request.step.index, request.attempt,
                            self.options.timeout_s * (1 + question.more_time))
        with self._lock:
            if self.current is question:
                self.current = None
            if question.outcome == "answered":  # no longer "Waiting for your answer"
                self._status = ("answered", self._words.say("answered"))
        self._changed()
        details = {"tablet_question": question.number,
                   **({"asked_again": list(question.again)} if question.again else {}),
                   **({"labelled_engagement_only": True} if question.labelled else {}),
                   **({"more_time": question.more_time} if question.more_time else {})}
        if question.outcome == "cancelled":
            raise RunStopped("the tablet was closed during the run")
        if question.outcome == "lapsed":
            waited = self.options.timeout_s * (1 + question.more_time)
            return NoAnswer(f"timeout: no answer within {waited:g} s (on_timeout: proceed)", details)
        question.answer.details = details
        return question.answer

    def submit(self, connection: int, number: Any, value: Any, key: Any = None) -> str:
        """An answer from page ``connection`` to question ``number``: ``"accepted"`` for the
        first valid one; ``"stale"`` when that question is no longer open (answered elsewhere,
        lapsed, replaced); ``"stopped"`` while the run is stopped (but for a drop the tablet came
        back from: the person answers, then presses Go on); ``"invalid: why"``; ``"again: why"``
        for a well-formed answer the domain cannot use (its request's ``check``): the question
        stays open, shows why and waits for another answer.

        ``key``: the page's own name for this answer (a string). A page that lost its link just
        after sending an answer sends it again, with the same key, when its question is still
        open; an answer whose key was taken already (``"accepted"`` or ``"again: why"``) changes
        nothing and gets the same result again, however often and on whichever connection it
        arrives: it lands once."""
        key = key if isinstance(key, str) and 0 < len(key) <= 100 else None
        with self._lock:
            if key is not None and (number, key) in self._taken:
                log.info("tablet: question %s: an answer sent again (key %s) was taken already", number, key)
                return self._taken[number, key]
        result = self._submit(connection, number, value)
        if key is None:
            return result
        with self._lock:
            if result == "accepted" or result.startswith("again: "):
                self._taken[number, key] = result
                while len(self._taken) > 100:  # (only the last few can come again)
                    del self._taken[next(iter(self._taken))]
            # (a copy that arrived at the same time on another connection: "stale" to it, the first's result)
            return self._taken.get((number, key), result)

    def _submit(self, connection: int, number: Any, value: Any) -> str:
        """:meth:`submit` without its key."""
        with self._lock:
            form = self.form
            if form is not None and form.number == number and not form.outcome:
                if self._control is not None and self._control.stopped and not self._held_for_link():
                    return "stopped"
                problem = form.check(value)
                if problem:
                    return f"invalid: {problem}"
                form.value, form.outcome, form.answered_by = value, "answered", connection
                form.answered_at = time.time()
                form.response_time_s = round(time.monotonic() - form.asked_at, 4)
                form.closed.set()
            else:
                form = None
        if form is not None:
            self._changed()
            return "accepted"
        with self._lock:
            question = self.current
            if question is None or question.number != number or question.outcome:
                return "stale"
            if self._control is not None and self._control.stopped and not self._held_for_link():
                return "stopped"
            problem = check_value(question.request, value)
            if problem:
                return f"invalid: {problem}"
            request = question.request
            again = _domain_check(request, value)
            if again:  # well formed, but the domain cannot use it: the question stays open and says why
                question.again.append({"reason": again, "value": value})
                log.info("tablet: question %d asked again: %s", question.number, again)
            else:
                kind = request.query.form
                correct = None if request.truth is None or kind == "points" else value == request.truth
                question.answer = Answer(request.query.name, value, self.source,
                                         response_time_s=round(time.monotonic() - question.asked_at, 4),
                                         correct=correct)
                question.answered_by = connection
                question.outcome = "answered"
                question.closed.set()
        self._changed()
        return f"again: {again}" if again else "accepted"

    def more_time(self, number: Any) -> str:
        """The person pressed "More time" on question ``number``: its limit is extended by
        ``timeout_s`` (``"added"``), at most ``more_time`` times (then ``"no more"``); ``"no
        limit"`` for a question that cannot lapse, ``"stale"`` for one no longer open."""
        with self._lock:
            question = self.current
            if question is None or question.number != number or question.outcome:
                return "stale"
            if not question.timed:
                return "no limit"
            if question.more_time >= self.options.more_time:
                return "no more"
            question.extend(self.options.timeout_s)
            log.info("tablet: question %d: more time asked (%d of %d)", number, question.more_time,
                     self.options.more_time)
        self._changed()
        return "added"

    def picture(self, number: int, which: str) -> bytes | None:
        """The PNG of question ``number``'s ``"image"`` or ``"context"`` (the current or the last)."""
        with self._lock:
            question = next((q for q in (self.current, self.last) if q is not None and q.number == number), None)
            form = self.form
            if question is None and form is not None and form.number == number and form.demo is not None:
                question = form.demo
        return None if question is None else question.png(which)

    # -- forms (a study's protocol) --------------------------------------------------------

    def ask_form(self, spec: dict[str, Any], check: Callable[[Any], str | None],
                 demo: QueryRequest | None = None) -> FormQuestion:
        """Show form item ``spec`` (see :mod:`.form`) and wait for its first answer that
        ``check`` accepts; the closed item (its ``value``, times). Raises :class:`RunStopped`
        when the tablet is closed meanwhile. Answers are refused while stopped."""
        if self.server is None:
            self.reset(0)
        with self._lock:
            if self._closed:
                raise RunStopped("the tablet was closed")
            self._number += 1
            form = FormQuestion(self._number, dict(spec), check)
            if demo is not None:
                form.demo = Question(self._number, demo, time.monotonic())
            self.form = form
            self._ended = None
        self._changed()
        form.closed.wait()
        with self._lock:
            if self.form is form:
                self.form = None
        if form.outcome == "answered" and spec.get("kind") == "ready":
            self.watchdog.grant_start()  # the person's "I'm ready. Start" starts the run that follows
        self._changed()
        if form.outcome == "cancelled":
            raise RunStopped("the tablet was closed")
        return form

    def say(self, text: str, ended: bool = False) -> None:
        """Show ``text`` as the tablet's status between a study's parts (``ended``: the end
        screen, Stop no longer offered)."""
        with self._lock:
            self._status = ("done" if ended else "starting", text)
            self._ended = text if ended else None
        self._changed()

    # -- Stop, Continue, desired engagement ------------------------------------------------

    def press_stop(self, source: str = "tablet") -> str:
        control = self._control
        if control is None:
            return "no session"
        return "stopped" if control.stop(source) else "already stopped"

    def press_continue(self, source: str = "tablet") -> str:
        control = self._control
        if control is None:
            return "no session"
        if control.resume(source):
            return "continued"
        return f"refused: {control.refused}" if control.refused else "not stopped"

    def choose_g_des(self, value: Any) -> str:
        """The person chose how involved they want to be: ``g_des = value`` from the next
        decision (one of the levels of :data:`~.words.ENGAGEMENT_LEVELS`, or any number in [0, 1])."""
        try:
            g_des = float(value)
        except (TypeError, ValueError):
            return "invalid: a number in [0, 1]"
        if not 0.0 <= g_des <= 1.0:
            return "invalid: a number in [0, 1]"
        with self._lock:
            session = self._session
            if session is None:
                return "no session"
            session.request_g_des(g_des)
            self.g_des_requested = g_des
        self._changed()
        return "accepted"

    def on_event(self, event: dict[str, Any]) -> None:
        """Follow the session (the tablet observes it once bound)."""
        kind = event.get("event")
        with self._lock:
            if kind == SESSION_START.name:
                self.g_des, self.g_des_requested, self._finished = float(event["g_des"]), None, False
                self._step = (0, int(event.get("T", 0)))
                self._plan, self._revised, self._said = [str(x) for x in event.get("targets") or []], "", ""
                if self._session is not None:
                    self._hold_for_start = True
            elif kind == PLAN_REVISION.name:
                self._plan = [str(x) for x in event.get("targets") or self._plan]
                self._revised = str(event.get("reason", ""))
            elif kind == G_DES_CHANGE.name:
                self.g_des = float(event["g_des"])
                if event.get("source") == "user":
                    self.g_des_requested = None
            elif kind == DECISION.name:
                if int(event["t"]) != self._step[0]:
                    self._revised = self._said = ""
                self._step = (int(event["t"]), self._step[1])
                self._retries_left = True
            elif kind == SESSION_END.name:
                self._finished = True
            if kind == ATTEMPT.name and self._session is not None:
                self._retries_left = int(event.get("attempt", 0)) < self._session.task.max_retries
            said = self._words.for_event(event, self._retries_left)
            if said is not None:
                self._status = said
        if kind == SESSION_START.name and getattr(self, "_hold_for_start", False):
            self._hold_for_start = False
            self.watchdog.run_starting()  # nothing moves before the person pressed Start
        if said is not None or kind in (SESSION_START.name, G_DES_CHANGE.name, PLAN_REVISION.name):
            self._changed()

    # -- the view --------------------------------------------------------------------------

    def view(self) -> dict[str, Any]:
        """Everything a page shows (JSON), pushed whenever it changes."""
        with self._lock:
            control = self._control
            stopped_by = control.stopped_by if control is not None else None
            question = self.current
            form = self.form
            last = self.last
            finished = self._finished or self._ended is not None
            # held for a drop the tablet came back from: the open question stays on screen
            back = self._held_for_link()
            held = stopped_by and not back
            if form is not None:
                phase = "stopped" if held else "form"
            else:
                phase = ("done" if finished else "question" if question and back else "stopped" if stopped_by
                         else "question" if question else "status")
            last_view = None
            if last is not None and last.outcome:
                last_view = {"number": last.number, "outcome": last.outcome, "by": last.answered_by,
                             "summary": summarize(last.answer.value) if last.answer is not None else "",
                             "subject": last.request.subject}
            g_des = self.g_des
            reason = control.reason if control is not None and stopped_by else ""
            start = stopped_by == StopWatchdog.source and reason == START_REASON
            drop = self.drops[-1] if back and self.drops else None
            answered = (drop is not None and drop["question"] is not None and last is not None
                        and last.number == drop["question"] and last.outcome == "answered")
            return {
                "instance": self.instance,
                "phase": phase,
                "status": {"kind": "stopped" if stopped_by else self._status[0],
                           "text": self._held_status(start, back) if stopped_by else self._status[1]},
                "stopped_by": stopped_by,
                "stop_reason": reason,
                "stop_title": "Ready when you are" if start else self._back_title(answered) if back else "Stopped",
                "stop_text": (self._back_text(drop, answered) if back else self._stop_text(stopped_by, reason))
                if stopped_by else "",
                "continue_label": "Start" if start else "Go on" if back else "Continue",
                "can_continue": not (control is not None and stopped_by and control.final),  # (the run has ended)
                "start": start,
                "back": None if drop is None else {
                    "duration_s": drop["duration_s"], "question": drop["question"],
                    "line": f"The connection dropped for {drop['duration_s']:.1f}\u00a0s; the robot waited."},
                "watchdog": self.watchdog.watching,
                "link": {"heartbeat_s": self.options.heartbeat_s, "timeout_s": self.options.link_timeout_s},
                "lock_ms": self.options.lock_ms,
                "access": self._access_view(),
                "question": None if question is None else question.view(self.token, self.options.lock_ms),
                "form": None if form is None else form.view(self.token, self.options.lock_ms),
                "last": last_view,
                "step": {"t": self._step[0], "T": self._step[1]},
                "plan": self._plan_view(),
                "said": self._said,
                "engagement": {
                    "enabled": self._session is not None and not finished and form is None,
                    "value": g_des,
                    "words": None if g_des is None else engagement_words(g_des),
                    "requested": self.g_des_requested,
                    "levels": [{"value": v, "words": w} for v, w in ENGAGEMENT_LEVELS],
                },
                "can_stop": control is not None and not (finished and form is None),
                "connections": self.connections,
            }

    def _plan_view(self) -> dict[str, Any]:
        """What comes next, as the run follows the plan: ``now`` and ``next`` (the items in plain
        words, None where there is none) and ``revised`` (why the plan changed, this step, said
        to the person: "you chose the turkey next")."""
        t, plan = self._step[0], self._plan
        now = plan[t - 1] if 1 <= t <= len(plan) else None
        after = plan[t] if 0 <= t < len(plan) else None
        return {"now": plain_name(now) if now else None, "next": plain_name(after) if after else None,
                "revised": to_the_person(self._revised)}

    def _access_view(self) -> dict[str, Any]:
        """How the page is worked (JSON): the Stop key, switch scanning, the time given, and the
        display the page starts with until the person chooses their own."""
        o = self.options
        return {"stop_key": STOP_KEY, "scan": o.scan.view(),
                "more_time": {"presses": o.more_time, "add_s": o.timeout_s}, "warn_s": o.warn_s,
                "display": {"text_size": o.text_size, "high_contrast": o.high_contrast, "read_aloud": o.read_aloud}}

    @staticmethod
    def _held_status(start: bool, back: bool) -> str:
        """The status line while the run is held."""
        return "Not started yet" if start else "The robot is waiting for you" if back else "Stopped"

    @staticmethod
    def _back_title(answered: bool) -> str:
        return "Thank you. Your answer is in" if answered else "The connection dropped"

    @staticmethod
    def _back_text(drop: dict[str, Any] | None, answered: bool) -> str:
        """What the person reads, and what to press, after the tablet came back from a drop."""
        how_long = f" for {drop['duration_s']:.1f}\u00a0s" if drop is not None else ""
        if answered:
            return (f"The connection dropped{how_long}, so the robot waited. It moves again when you press "
                    "Go on.")
        return (f"This tablet lost its connection{how_long}, so the robot waited. Nothing moved. "
                "Press Go on when you are ready for it to carry on.")

    @staticmethod
    def _stop_text(source: str, reason: str = "") -> str:
        if source == StopWatchdog.source:
            if reason == START_REASON:
                return ("Nothing will move until you press Start. Once it has started, the Stop button at the "
                        "bottom of the screen stops the robot at any time.")
            if reason == LINK_LOST_REASON:
                return ("The robot was held because this tablet lost its connection. "
                        "It will not move until you press Continue.")
            return "The robot was held because no tablet was connected. It will not move until you press Continue."
        if source == "robot":
            return f"The robot stopped itself{': ' + reason if reason else ''}. Ask the experimenter before you press Continue."
        if source == "operator":  # Ctrl-C at the experimenter's computer, or SIGTERM from its system
            if reason == REASONS[signal.SIGTERM]:  # (nobody may have pressed anything)
                return ("The computer running the robot ended the run. The robot stays where it is and will not "
                        "move by itself. Please tell the experimenter.")
            return "The experimenter ended the run. The robot stays where it is and will not move by itself."
        if source == "error":  # the run ended on an exception (empc_core.session)
            return ("The run stopped because of an error. The robot stays where it is and will not move by itself. "
                    "Please tell the experimenter.")
        who = "you" if source == "tablet" else "the experimenter" if source == "monitor" else source
        return f"Stopped by {who}. The robot will not move until you press Continue."
