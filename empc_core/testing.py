"""Helpers for a domain's tests: a policy that always asks one query, and a record of what each
attempt's ``Domain.execute`` received.

The session passes an answer to ``execute`` only when the query was task-assistive for the
attempt's skill; an engagement-only answer never assists. ``assistance_seen`` lets a domain's
tests check that rule on the domain's own sessions::

    seen = assistance_seen(session, "style_mcq")
    assert all(answer is None for _, _, answer in seen)
"""

from __future__ import annotations

from typing import Any

from .control.policy import Decision, DecisionState, Policy
from .domain import Answer

__all__ = ["AskAlways", "assistance_seen"]


class AskAlways(Policy):
    """Asks the query ``name`` before every attempt, whatever the state."""

    def __init__(self, name: str):
        self.query_name = name
        self.name = f"AskAlways({name})"

    def decide(self, state: DecisionState) -> Decision:
        return Decision(state.queries.get(self.query_name), forced=state.forced)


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
