"""What the person sees the robot doing, in plain words, from session events.

A domain may override any phrase with an optional ``status_words`` attribute: a mapping from a
phase (``"starting"``, ``"thinking"``, ``"waiting"``, ``"answered"``, ``"retrying"``, ``"done"``) or a skill
name (what the robot is doing during that skill's motion) to a phrase, where ``{target}``
stands for the step's item in plain words. For example the feeding domain says
``{"skewer": "Picking up the {target}"}``.
"""

from __future__ import annotations

import re
from typing import Any, Mapping
from ..events import ATTEMPT, DECISION, MOTION, SESSION_END, SESSION_START

__all__ = ["DEFAULT_WORDS", "plain_name", "engagement_words", "ENGAGEMENT_LEVELS", "StatusWords", "to_the_person"]

DEFAULT_WORDS: dict[str, str] = {
    "starting": "Getting ready",
    "thinking": "Thinking about the next step",
    "waiting": "Waiting for your answer",
    "answered": "Thank you for your answer",
    "moving": "Working on the {target}",
    "retrying": "That did not work. Trying the {target} again",
    "done": "All done. Thank you!",
}

# The desired-engagement control: (g_des, words) from "not at all" to "as much as possible".
ENGAGEMENT_LEVELS: tuple[tuple[float, str], ...] = (
    (0.0, "Not at all"),
    (0.25, "A little"),
    (0.5, "Some"),
    (0.75, "A lot"),
    (1.0, "As much as I can"),
)


def plain_name(name: str) -> str:
    """``"mashed_potato_2"`` → ``"mashed potato"``: an identifier as a person would say it."""
    text = re.sub(r"[_\-]+", " ", str(name)).strip()
    text = re.sub(r"\s+\d+$", "", text)
    return text or "item"


_PERSON = re.compile(r"\b([Tt])he (?:person|user|participant)('s)?(?=\W|$)")


def to_the_person(text: str) -> str:
    """Words written about the person (a plan revision's reason, as the log and the operator
    read it) said to them: ``"the person chose the turkey next"`` → ``"you chose the turkey
    next"``, ``"the person's choice"`` → ``"your choice"``. Reasons are written in the past
    tense ("chose", "asked for"), which reads the same in both persons."""
    def say(match: re.Match) -> str:
        word = "your" if match.group(2) else "you"
        return word.capitalize() if match.group(1) == "T" else word

    return _PERSON.sub(say, str(text))


def engagement_words(g_des: float) -> str:
    """The words of the level nearest ``g_des`` ∈ [0, 1]."""
    return min(ENGAGEMENT_LEVELS, key=lambda level: abs(level[0] - g_des))[1]


class StatusWords:
    """The phrases of one domain: the defaults, overridden by its ``status_words``."""

    def __init__(self, overrides: Mapping[str, str] | None = None):
        self.words = {**DEFAULT_WORDS, **{str(k): str(v) for k, v in (overrides or {}).items()}}

    def say(self, phase: str, target: str = "", skill: str = "") -> str:
        template = self.words.get(skill) if phase == "moving" and skill in self.words else None
        template = template or self.words.get(phase, phase)
        try:
            return template.format(target=plain_name(target) if target else "item")
        except (KeyError, IndexError, ValueError):
            return template

    def for_event(self, event: Mapping[str, Any], retries_left: bool = True) -> tuple[str, str] | None:
        """``(phase, text)`` the event puts on screen, or None when it changes nothing."""
        kind = event.get("event")
        if kind == SESSION_START.name:
            return "starting", self.say("starting")
        if kind == DECISION.name:
            return "thinking", self.say("thinking", str(event.get("target", "")))
        if kind == MOTION.name:
            return "moving", self.say("moving", str(event.get("target", "")), str(event.get("skill", "")))
        if kind == ATTEMPT.name and not event.get("success") and retries_left:
            return "retrying", self.say("retrying", str(event.get("target", "")))
        if kind == SESSION_END.name:
            return "done", self.say("done")
        return None
