"""Resuming a session that was cut short (a crash, a kill, a power cut) from its own log.

A resumed run keeps every step the log records as finished (its ``step_end``) and, of the
step the cut interrupted, every attempt the log records as done (its ``attempt`` event); it
restores the user's engagement ``g_t`` and workload history ``w_t`` from every answered query
in the log, the desired engagement ``g_des`` in force and the query numbering. It goes on with
the first attempt not done; when that attempt's question had been answered before the cut, the
answer is taken from the log and the motion runs with it: a person is never asked again what
they already answered. Only a question left unanswered at the cut is asked again. An attempt
whose motion was stopped (a ``motion_stopped`` event, no ``attempt`` event) is not done: it is
done again, and when the log was cut while it was held, the arm first goes from where that
event says it stopped to the domain's safe state. An answer that revised the plan left a
``plan_revision`` event: the resumed run follows the plan as revised (the domain's plan for the
seed, then every logged revision in order), and when the cut fell between such an answer and its
revision, the domain hears the logged answer again. The log itself is only appended to. The world's random draws are keyed by (seed, step, attempt), so a
simulated world picks up where it was.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable

from .errors import ConfigError
from .events import (ANSWER, ATTEMPT, DECISION, G_DES_CHANGE, MOTION, MOTION_STOPPED, PLAN_REVISION, SESSION_END,
                     SESSION_START, STEP_END)

__all__ = ["ResumePoint", "AnsweredAttempt"]


@dataclass(frozen=True)
class AnsweredAttempt:
    """The cut attempt whose question was answered before the cut: its decision and answer as
    logged (``value``, ``source``, ``response_time_s``, ``correct``)."""

    attempt: int
    query: str
    forced: bool
    value: Any
    source: str
    response_time_s: float | None
    correct: bool | None


@dataclass(frozen=True)
class ResumePoint:
    """Where a cut-short session goes on from.

    Attributes:
        steps: the finished steps' ``step_end`` events, in order (the plan's first k steps).
        answered: ``(t, query name)`` of every answered query, in order.
        g_des: ``g_des`` in force at the cut.
        user_chose: whether the user had chosen ``g_des`` themselves.
        query_id: the last query number used.
        seed: the session's seed.
        cut_attempts: the ``attempt`` events of the step the cut interrupted (empty when it
            fell between steps).
        cut_answer: the next attempt's logged decision and answer, when its question was
            answered before the cut.
        decisions: ``(t, attempt, confidence, forced, query)`` of every logged decision (the
            session's per-skill retry counts are rebuilt from them).
        cut_stopped: the ``motion_stopped`` event of the next attempt when the log was cut while
            it was held (no motion of that attempt after it), else None.
        revisions: the ``plan_revision`` events, in order: an answer revised the plan from their
            step on, and the resumed run follows the plan as revised (the domain's own plan,
            then each revision).
    """

    steps: tuple[dict[str, Any], ...]
    answered: tuple[tuple[int, str], ...]
    g_des: float
    user_chose: bool
    query_id: int
    seed: int
    policy: str = ""
    domain: str = ""
    events: int = field(default=0, compare=False)
    cut_attempts: tuple[dict[str, Any], ...] = ()
    cut_answer: AnsweredAttempt | None = None
    decisions: tuple[tuple[int, int, float, bool, str | None], ...] = ()
    cut_stopped: dict[str, Any] | None = None
    revisions: tuple[dict[str, Any], ...] = ()

    @property
    def next_step(self) -> int:
        """The first step still to run."""
        return len(self.steps)

    @classmethod
    def from_events(cls, events: Iterable[dict[str, Any]], source: str = "<log>") -> "ResumePoint":
        """From the events of a log, all its segments in order (the first run and every resumed
        one)."""
        events_list = list(events)
        events = iter(events_list)
        steps: list[dict[str, Any]] = []
        answered: list[tuple[int, str]] = []
        g_des = None
        user_chose = False
        query_id = 0
        seed = policy = domain = None
        count = 0
        for event in events:
            count += 1
            kind = event.get("event")
            if kind == SESSION_START.name:
                if seed is None:
                    seed, policy, domain = event.get("seed"), event.get("policy"), event.get("domain")
                    g_des = event.get("g_des")
                elif (event.get("seed"), event.get("policy"), event.get("domain")) != (seed, policy, domain):
                    raise ConfigError(f"{source}: holds runs of different seeds, policies or domains; "
                                      "a log resumes one run")
            elif kind == SESSION_END.name:
                raise ConfigError(f"{source}: the run finished; there is nothing to resume")
            elif kind == STEP_END.name:
                if steps and int(event["t"]) != int(steps[-1]["t"]) + 1:
                    raise ConfigError(f"{source}: step {event['t']} ends after {len(steps)} finished steps; "
                                      "the log is not one run")
                steps.append(event)
            elif kind == ANSWER.name and event.get("answered"):
                answered.append((int(event["t"]), str(event["query"])))
            elif kind == G_DES_CHANGE.name:
                g_des = float(event["g_des"])
                user_chose = user_chose or event.get("source") == "user"
            if "query_id" in event:
                query_id = max(query_id, int(event["query_id"]))
        if seed is None:
            raise ConfigError(f"{source}: no session_start; there is no run to resume")
        cut_attempts, cut_answer = _cut_step(events_list, steps)
        decisions = tuple((int(e["t"]), int(e["attempt"]), float(e.get("confidence", 1.0)), bool(e.get("forced")),
                           e.get("query")) for e in events_list if e.get("event") == DECISION.name)
        revisions = tuple(e for e in events_list if e.get("event") == PLAN_REVISION.name)
        for e in revisions:
            if not isinstance(e.get("steps"), list) or not e["steps"] or not all(
                    isinstance(x, dict) and "t" in x and "skill" in x for x in e["steps"]):
                raise ConfigError(f"{source}: a plan_revision event (step {e.get('t')}) lists no steps "
                                  "({t, skill, target, info} each); the log cannot be resumed")
        return cls(tuple(steps), tuple(answered), float(g_des), user_chose, query_id, int(seed),
                   str(policy), str(domain), count, cut_attempts, cut_answer, decisions,
                   _held_motion(events_list, steps, len(cut_attempts)), revisions)


def _cut_step(events: list[dict[str, Any]], steps: list[dict[str, Any]]):
    """The attempts done of the step after the last finished one, and its next attempt's logged
    answer (when its question was answered)."""
    last = int(steps[-1]["t"]) if steps else None
    after = [e for e in events if e.get("event") in (DECISION.name, ANSWER.name, ATTEMPT.name)
             and (last is None or int(e.get("t", -1)) > last)]
    if not after:
        return (), None
    t = int(after[0]["t"])
    done = tuple(e for e in after if e["event"] == ATTEMPT.name and int(e["t"]) == t)
    r = len(done)
    decisions = [e for e in after if e["event"] == DECISION.name and int(e["t"]) == t and int(e["attempt"]) == r]
    answers = [e for e in after if e["event"] == ANSWER.name and int(e["t"]) == t and int(e["attempt"]) == r
               and e.get("answered")]
    if not decisions or not answers or decisions[-1].get("query") != answers[-1]["query"]:
        return done, None
    d, a = decisions[-1], answers[-1]
    return done, AnsweredAttempt(r, str(a["query"]), bool(d.get("forced")), a.get("value"), str(a.get("source", "")),
                                 a.get("response_time_s"), a.get("correct"))


def _held_motion(events: list[dict[str, Any]], steps: list[dict[str, Any]], done: int) -> dict[str, Any] | None:
    """The ``motion_stopped`` event of attempt ``done`` of the step after the last finished one,
    when no motion of that attempt followed it (the log was cut while the run was held)."""
    last = int(steps[-1]["t"]) if steps else None
    held = None
    for e in events:
        kind = e.get("event")
        if kind not in (MOTION.name, MOTION_STOPPED.name) or (last is not None and int(e.get("t", -1)) <= last):
            continue
        if int(e.get("attempt", -1)) == done:  # (only the cut step has events after the last finished one)
            held = e if kind == MOTION_STOPPED.name else None
    return held
