"""Resuming a session that was cut short (a crash, a kill, a power cut) from its own log.

The unit of resumption is the task step: a resumed run keeps every step the log records as
finished (its ``step_end``), restores the user's engagement ``g_t`` and workload history
``w_t`` from every answered query in the log (the ones of the unfinished step too: the person
did answer them), the desired engagement ``g_des`` in force, and the query numbering, and runs
again from the first unfinished step. Nothing already finished is redone, and the log itself is
only appended to. The world's random draws are keyed by (seed, step, attempt), so a simulated
world picks up where it was.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable

from .errors import ConfigError

__all__ = ["ResumePoint"]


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

    @property
    def next_step(self) -> int:
        """The first step still to run."""
        return len(self.steps)

    @classmethod
    def from_events(cls, events: Iterable[dict[str, Any]], source: str = "<log>") -> "ResumePoint":
        """From the events of a log, all its segments in order (the first run and every resumed
        one)."""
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
            if kind == "session_start":
                if seed is None:
                    seed, policy, domain = event.get("seed"), event.get("policy"), event.get("domain")
                    g_des = event.get("g_des")
                elif (event.get("seed"), event.get("policy"), event.get("domain")) != (seed, policy, domain):
                    raise ConfigError(f"{source}: holds runs of different seeds, policies or domains; "
                                      "a log resumes one run")
            elif kind == "session_end":
                raise ConfigError(f"{source}: the run finished; there is nothing to resume")
            elif kind == "step_end":
                if steps and int(event["t"]) != int(steps[-1]["t"]) + 1:
                    raise ConfigError(f"{source}: step {event['t']} ends after {len(steps)} finished steps; "
                                      "the log is not one run")
                steps.append(event)
            elif kind == "answer" and event.get("answered"):
                answered.append((int(event["t"]), str(event["query"])))
            elif kind == "g_des_change":
                g_des = float(event["g_des"])
                user_chose = user_chose or event.get("source") == "user"
            if "query_id" in event:
                query_id = max(query_id, int(event["query_id"]))
        if seed is None:
            raise ConfigError(f"{source}: no session_start; there is no run to resume")
        return cls(tuple(steps), tuple(answered), float(g_des), user_chose, query_id, int(seed),
                   str(policy), str(domain), count)
