"""Helpers for a domain's tests: a policy that always asks one query, a record of what each
attempt's ``Domain.execute`` received, a check that a run's records and metrics follow from
what was asked, Stop pressed during a motion the way the tablet presses it (and a run so
stopped beside the same run nobody stopped), and a session run in a thread of its own.

The session passes an answer to ``execute`` only when the query was task-assistive for the
attempt's skill; an engagement-only answer never assists. ``assistance_seen`` lets a domain's
tests check that rule on the domain's own sessions::

    seen = assistance_seen(session, "style_mcq")
    assert all(answer is None for _, _, answer in seen)
"""

from __future__ import annotations

import json

import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .control.policy import Decision, DecisionState, Policy
from .domain import Answer
from .errors import RunStopped
from .models import EngagementState, WorkloadModel
from .events import MOTION, MOTION_STOPPED, STOP

__all__ = ["AskAlways", "EventRecorder", "StopDuringMotion", "SessionThread", "StoppedRun", "assistance_seen",
           "check_records", "decision_state", "simulated_session", "run_stopped"]


class EventRecorder:
    """An observer that keeps every session event (``events``; ``kinds()`` their names);
    ``as_logged``: each as the log would read it back (a JSON copy: plain dicts and lists)."""

    def __init__(self, as_logged: bool = False) -> None:
        self.events: list[dict[str, Any]] = []
        self.as_logged = as_logged

    def on_event(self, event: dict[str, Any]) -> None:
        self.events.append(json.loads(json.dumps(event)) if self.as_logged else event)

    def kinds(self) -> list[str]:
        return [e["event"] for e in self.events]

    def close(self) -> None:
        pass


class StopDuringMotion:
    """An observer that presses Stop during motions, from a thread of its own, as the tablet does
    (``control.stop(source)``): ``after_s`` [s] after each of the first ``presses`` motions
    starts moving (the session's driver streams a joint state after the ``motion`` event; the
    motions done again after a Stop included), and Continue ``hold_s`` [s] after the stopped
    motion is logged (``motion_stopped``), or after the Stop is logged before the next decision
    when the motion had ended first.

    Attributes:
        pressed_at: the wall-clock time of every Stop press (seconds since the epoch).
        stopped: the ``motion_stopped`` events, in order.
    """

    def __init__(self, session: Any, after_s: float = 0.2, presses: int = 1, hold_s: float = 0.05,
                 source: str = "tablet"):
        self.control = session.control
        self.after_s, self.presses, self.hold_s, self.source = after_s, presses, hold_s, source
        self.session = session
        self.pressed_at: list[float] = []
        self.stopped: list[dict[str, Any]] = []
        self._left = presses
        self._moving = threading.Event()
        self._heard: Any = None

    def _on_state(self, names: Any, positions: Any) -> None:
        self._moving.set()

    def on_event(self, event: dict[str, Any]) -> None:
        kind = event.get("event")
        if kind == MOTION.name and self._left > 0:
            self._left -= 1
            driver = self.session.driver
            if self._heard is not driver:  # (the session's driver, as it is when the motions come)
                self._heard = driver
                driver.add_state_listener(self._on_state)
            self._moving.clear()
            threading.Thread(target=self._press, daemon=True).start()
        elif kind == MOTION_STOPPED.name:
            self.stopped.append(event)
            threading.Thread(target=self._continue, daemon=True).start()
        elif kind == STOP.name and event.get("source") == self.source and event.get("before") == "decision":
            threading.Thread(target=self._continue, daemon=True).start()  # the motion ended before the press

    def _press(self) -> None:
        self._moving.wait(10.0)  # (a driver that streams no joint state: pressed 10 s in)
        time.sleep(self.after_s)
        self.pressed_at.append(time.time())
        self.control.stop(self.source)

    def _continue(self) -> None:
        time.sleep(self.hold_s)
        self.control.resume(self.source)

    def close(self) -> None:
        pass


class SessionThread:
    """``session.run(*args, **kwargs)`` in a daemon thread (:meth:`start`), as a run answered on
    a tablet goes: the run ended by closing its control (:class:`~empc_core.errors.RunStopped`,
    e.g. through :meth:`end`) ends quietly.

    Attributes:
        result: the run's ``SessionResult`` once it has ended by itself (None before, or when
            it was ended or raised).
        error: the exception the run raised other than ``RunStopped`` (None when none), for the
            test to report.
        thread: the thread.
    """

    def __init__(self, session: Any, *args: Any, **kwargs: Any):
        self.session = session
        self.result: Any = None
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, args=args, kwargs=kwargs, daemon=True)

    def _run(self, *args: Any, **kwargs: Any) -> None:
        try:
            self.result = self.session.run(*args, **kwargs)
        except RunStopped:
            pass
        except BaseException as exc:  # noqa: BLE001 (kept for the test to report)
            self.error = exc

    def start(self) -> "SessionThread":
        self.thread.start()
        return self

    def join(self, timeout: float | None = None) -> bool:
        """Wait up to ``timeout`` [s] for the run to end; whether it has."""
        self.thread.join(timeout)
        return not self.thread.is_alive()

    def end(self, timeout: float | None = None) -> bool:
        """Close the session's control (a run held or running ends with ``RunStopped``) and wait
        up to ``timeout`` [s] for it to end; whether it has."""
        self.session.control.close()
        return self.join(timeout)


def simulated_session(config: str | Path, timing: str = "instant", steps: int | None = None,
                      **driver: Any) -> Any:
    """The session of the run configuration file ``config`` with ``steps`` steps (default: the
    file's), an :class:`EventRecorder` among its observers and the simulated driver:
    ``timing`` ``"instant"`` or ``"real_time"``, its other options in ``driver`` (e.g.
    ``speed=20.0``, docs/robots.md)."""
    from .config import load_run_config
    from .drivers import SimulatedDriver, SimulatedDriverOptions
    from .runner import build_session

    cfg = load_run_config(config)
    if steps is not None:
        cfg = cfg.model_copy(update={"task": cfg.task.model_copy(update={"steps": steps})})
    session = build_session(cfg, str(config), extra_observers=[EventRecorder()])
    session.driver = SimulatedDriver(SimulatedDriverOptions(timing=timing, **driver))
    return session


@dataclass
class StoppedRun:
    """A run with Stop pressed during its motions beside the same run nobody stopped
    (:func:`run_stopped`).

    Attributes:
        stopped, plain: the two sessions (their domains as the runs left them).
        result, unstopped: their ``SessionResult`` s.
        stopper: the :class:`StopDuringMotion` that pressed (``stopper.stopped``: the
            ``motion_stopped`` events).
        attempts: for every call of ``Domain.execute`` in the stopped run, ``(stopped, before,
            after)``: whether its motion was stopped, and ``snapshot(domain)`` before and after it.
    """

    stopped: Any
    plain: Any
    result: Any
    unstopped: Any
    stopper: StopDuringMotion
    attempts: list[tuple[bool, Any, Any]] = field(default_factory=list)


def run_stopped(make_session: Callable[..., Any], snapshot: Callable[[Any], Any], *, presses: int = 1,
                after_s: float = 0.1, speed: float = 20.0, seed: int | None = None) -> StoppedRun:
    """Run ``make_session("real_time", speed=speed)`` with Stop pressed ``after_s`` [s] into each
    of its first ``presses`` motions (:class:`StopDuringMotion`), recording ``snapshot(domain)``
    (the domain's world, in a form that compares with ``==``) before and after every attempt's
    ``execute``; then ``make_session("instant")``, which nobody stops, with the same ``seed``.
    Asserts that both end with the same steps and metrics (a run stopped and continued ends as
    one not stopped); what a stopped attempt may change is the domain's to check, in
    :attr:`StoppedRun.attempts`."""
    stopped = make_session("real_time", speed=speed)
    stopper = StopDuringMotion(stopped, after_s=after_s, presses=presses)
    stopped.observers.append(stopper)
    domain = stopped.domain
    execute, saved = domain.execute, vars(domain).get("execute")
    attempts: list[tuple[bool, Any, Any]] = []

    def watched(attempt, answer, rng):
        before = snapshot(domain)
        result = execute(attempt, answer, rng)
        attempts.append((result.stopped, before, snapshot(domain)))
        return result

    domain.execute = watched
    try:
        result = stopped.run(seed)
    finally:
        if saved is None:
            del domain.execute
        else:
            domain.execute = saved
    plain = make_session("instant")
    unstopped = plain.run(seed)
    assert result.steps == unstopped.steps, "the stopped run's steps differ from the run nobody stopped"
    assert result.metrics == unstopped.metrics, "the stopped run's metrics differ from the run nobody stopped"
    return StoppedRun(stopped, plain, result, unstopped, stopper, attempts)


class AskAlways(Policy):
    """Asks the query ``name`` before every attempt, whatever the state."""

    def __init__(self, name: str):
        self.query_name = name
        self.name = f"AskAlways({name})"

    def decide(self, state: DecisionState) -> Decision:
        return Decision(state.queries.get(self.query_name), forced=state.forced)


def decision_state(queries: Any, skills: Any, **fields: Any) -> DecisionState:
    """A policy's decision state for its tests: ``queries`` (a ``QuerySet``) and the skill of
    every step (``skills``, T of them), ``fields`` over these defaults: step ``t`` = 1 of
    ``T`` = ``len(skills)``, no retry used (``attempt`` 0), confidence 1.0, no prediction
    (``predicted_confidence`` T − 1 ``None``), ``g_{t_k}`` = 0.1 at ``t_k`` = 0, a step decay
    of ``exp(−0.5)``, a workload kernel of 0.025 per unit load over 10 steps (10, 2) with no
    load yet (``history`` zeros (10, 2)), ``g_des`` = ``τ_w`` = ``τ_c`` = 0.5 and ``τ_r`` = 2."""
    T = len(skills)
    base = dict(t=1, T=T, attempt=0, skills=skills, confidence=1.0, predicted_confidence=[None] * (T - 1),
                queries=queries, engagement=EngagementState(0.1, 0), step_decay=math.exp(-0.5),
                workload=WorkloadModel(np.full((10, 2), 0.025)), history=np.zeros((10, 2)), g_des=0.5, tau_w=0.5,
                tau_c=0.5, tau_r=2)
    return DecisionState(**(base | fields))


def assistance_seen(session: Any, query: str, seed: int = 0) -> list[tuple[str, bool, Any]]:
    """Run ``session`` once with :class:`AskAlways` ``query`` and return, for every attempt,
    ``(skill, answered, answer passed to execute)``; ``answered`` says whether the responder
    gave an answer to that attempt's query. The session's policy and the domain's ``execute``
    are restored afterwards."""
    domain = session.domain
    policy = session.policy
    original = domain.execute
    seen: list[tuple[str, bool, Any]] = []
    replies: list[Any] = []
    responder = session.responder
    ask = responder.ask

    def recording_ask(request):
        reply = ask(request)
        replies.append(reply)
        return reply

    def recording_execute(attempt, answer, rng):
        answered = bool(replies) and isinstance(replies[-1], Answer)
        replies.clear()
        seen.append((attempt.step.skill, answered, answer))
        return original(attempt, answer, rng)

    saved = {(obj, attr): vars(obj).get(attr) for obj, attr in ((domain, "execute"), (responder, "ask"))}
    session.policy = AskAlways(query)
    domain.execute = recording_execute
    responder.ask = recording_ask
    try:
        session.run(seed)
    finally:
        session.policy = policy
        for (obj, attr), value in saved.items():
            if value is None:
                delattr(obj, attr)
            else:
                setattr(obj, attr, value)
    return seen


def check_records(session: Any, result: Any) -> None:
    """Assert that a run's step records and metrics follow from what was asked, replaying
    eq. 1, eq. 3 and the four metrics in plain Python (not through ``empc_core.models`` or
    ``empc_core.experiments``):

    * steps ``1..T``, ``1 ≤ attempts ≤ 1 + τ_r``, a failed step used every retry, at most one
      answered query per attempt;
    * ``g_t`` from the recorded queries, their impacts ``K(q)``, ``g_0`` and the decay;
    * ``w_t`` (clipped to [0, 1]) from the recorded queries and the workload kernel;
    * Skill Success, Engagement Accuracy, Workload Compliance and Satisfaction from the records.
    """
    steps = result.steps
    tau_r = session.task.max_retries
    assert [s.t for s in steps] == list(range(1, len(steps) + 1)), "steps must be 1..T"
    params = session.engagement_params
    a = math.exp(-params.lambda_g * params.seconds_per_step)
    impact = {q.name: q.impact for q in session.queries}
    load = {q.name: (q.q_d, q.q_rd) for q in session.queries}
    kernel = [tuple(map(float, row)) for row in session.workload_model.kernel]
    bias = float(session.workload_model.bias)
    g_tk, t_k = params.g0, 0
    asked: list[tuple[float, float]] = []
    sat, acc, ok_w = [], [], []
    for s in steps:
        assert 1 <= s.attempts <= 1 + tau_r, (s.t, s.attempts)
        assert s.success or s.attempts == 1 + tau_r, f"step {s.t} failed before using its retries"
        assert len(s.queries) <= s.attempts, (s.t, s.queries)
        for q in s.queries:
            d = a ** (s.t - t_k)
            g_tk, t_k = d * g_tk + (1 - d) * impact[q], s.t
        g = g_tk * a ** (s.t - t_k)
        assert abs(s.engagement - g) <= 1e-12, (s.t, s.engagement, g)
        asked.append((sum(load[q][0] for q in s.queries), sum(load[q][1] for q in s.queries)))
        w = bias + sum(wd * asked[-1 - j][0] + wrd * asked[-1 - j][1]
                       for j, (wd, wrd) in enumerate(kernel) if j < len(asked))
        w = min(1.0, max(0.0, w))
        assert abs(s.workload - w) <= 1e-12, (s.t, s.workload, w)
        ok_w.append(w <= s.tau_w)
        acc.append((g - s.g_des) ** 2)
        sat.append(1 - abs(g - s.g_des) if ok_w[-1] and s.success else 0.0)
    n = len(steps)
    m = result.metrics
    assert abs(m.skill_success - sum(s.success for s in steps) / n) <= 1e-12
    assert abs(m.engagement_acc - (1 - math.sqrt(sum(acc) / n))) <= 1e-12
    assert abs(m.workload_compliance - sum(ok_w) / n) <= 1e-12
    assert abs(m.satisfaction - sum(sat) / n) <= 1e-12
