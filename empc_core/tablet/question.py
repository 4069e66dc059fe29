"""One question on the participant's tablet, from the moment it is asked until it closes."""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from ..domain import Answer, QueryRequest
from ..pictures import aids
from ..pictures.images import as_rgb, png_bytes, summarize
from ..pictures.marks import blank_canvas

__all__ = ["Question", "summarize", "as_rgb", "png_bytes", "check_value"]


def check_value(request: QueryRequest, value: Any) -> str | None:
    """Why ``value`` cannot answer ``request`` (None when it can): the page's answer is checked
    before it reaches the session."""
    kind = request.query.form
    if kind == "choice":
        if request.options and value not in request.options:
            return f"not one of the options {request.options}"
        return None
    if kind == "yes_no":
        return None if isinstance(value, bool) else "a yes/no answer is true or false"
    if not isinstance(value, dict) or not isinstance(value.get("points"), list):
        return 'a drawing answer is {"points": [[x, y], ...]}'
    points = value["points"]
    wanted = (request.fields or {}).get("points")
    if not points or (wanted and len(points) != int(wanted)):
        return f"needs {wanted or 'at least 1'} point(s), got {len(points)}"
    for p in points:
        if not (isinstance(p, list) and len(p) == 2 and all(isinstance(c, (int, float)) and math.isfinite(c) for c in p)):
            return "each point is [x, y] in image pixels"
    angle = value.get("angle")
    if (request.fields or {}).get("angle"):
        if not isinstance(angle, (int, float)) or not math.isfinite(angle):
            return "this drawing needs an angle [rad]"
    elif angle is not None:
        return "this drawing takes no angle"
    return None


@dataclass
class Question:
    """A question on the tablet.

    Attributes:
        number: 1, 2, … per tablet; the page sends it back with the answer, and an answer
            naming any other number is refused as stale.
        asked_at: ``time.monotonic()`` when it was opened [s].
        deadline: ``time.monotonic()`` when it lapses, or None when it waits (or while its
            time limit is paused).
        left_s: the time that was left when the run was stopped, while its limit is paused
            (:meth:`pause`), else None [s].
        labelled: shown as engagement-only ("just for you").
        outcome: ``""`` while open, then ``"answered"``, ``"lapsed"`` or ``"cancelled"``.
        answered_by: the connection whose answer counted.
        more_time: how often the person asked for more time (each adds the time limit again).
        again: the answers the domain could not use (its request's ``check``), in order:
            ``{"reason": ..., "value": ...}``; the page shows the last reason and asks again.
    """

    number: int
    request: QueryRequest
    asked_at: float
    deadline: float | None = None
    left_s: float | None = None
    labelled: bool = False
    answer: Answer | None = None
    outcome: str = ""
    answered_by: int | None = None
    more_time: int = 0
    again: list[dict[str, Any]] = field(default_factory=list)
    closed: threading.Event = field(default_factory=threading.Event)
    _png: dict[str, bytes] = field(default_factory=dict)

    def pause(self, now: float) -> None:
        """The run stopped at ``now`` (``time.monotonic()``): the time limit stops counting."""
        if self.deadline is not None:
            self.left_s, self.deadline = max(0.0, self.deadline - now), None

    def resume(self, now: float) -> None:
        """The run goes on at ``now``: the limit counts again from the time that was left."""
        if self.left_s is not None:
            self.deadline, self.left_s = now + self.left_s, None

    def extend(self, seconds: float) -> bool:
        """The person asked for more time: ``seconds`` more [s] (also while paused); False when
        the question has no time limit."""
        if self.deadline is not None:
            self.deadline += seconds
        elif self.left_s is not None:
            self.left_s += seconds
        else:
            return False
        self.more_time += 1
        return True

    @property
    def timed(self) -> bool:
        """Whether the question can lapse (it has a deadline, or one paused while stopped)."""
        return self.deadline is not None or self.left_s is not None

    @property
    def task_assistive(self) -> bool:
        return self.request.query.is_task_assistive(self.request.step.skill)

    @cached_property
    def image(self) -> np.ndarray | None:
        """The picture shown (and drawn on): the request's, or a blank surface for a drawing
        (made once per question: every push of the view reads its size)."""
        image = as_rgb(self.request.image)
        if image is None and self.request.query.form == "points":
            image = blank_canvas()
        return image

    def png(self, which: str) -> bytes | None:
        """The PNG of ``"image"`` or ``"context"`` (encoded once), None when there is none."""
        if which not in self._png:
            image = self.image if which == "image" else as_rgb(self.request.context_image)
            if image is None:
                return None
            self._png[which] = png_bytes(image)
        return self._png[which]

    def view(self, token: str, lock_ms: int) -> dict[str, Any]:
        """What the page needs to show this question (JSON)."""
        request = self.request
        fields = request.fields or {}
        image = self.image
        angle = fields.get("angle")
        if angle:
            low, high = -math.pi, math.pi
            if isinstance(angle, dict):
                low, high = float(angle.get("min", low)), float(angle.get("max", high))
            angle = {"min": low, "max": high, "directions": aids.directions(fields, low, high),
                     "prompt": str(fields.get("angle_prompt") or aids.ANGLE_PROMPT)}
        drawing = request.query.form == "points" and image is not None
        spots, spots_from = aids.candidates(fields, (image.shape[1], image.shape[0])) if drawing else (None, None)
        remaining = self.left_s if self.deadline is None else max(0.0, self.deadline - time.monotonic())
        return {
            "number": self.number,
            "form": request.query.form,
            "prompt": request.prompt,
            "subject": request.subject,
            "options": list(request.options or []),
            "image": None if image is None else f"image/{self.number}/image.png?t={token}",
            "size": None if image is None else [int(image.shape[1]), int(image.shape[0])],
            "context_image": None if request.context_image is None else f"image/{self.number}/context.png?t={token}",
            "points": None if fields.get("points") is None else int(fields["points"]),
            "angle": angle or None,
            "just_for_you": self.labelled,
            "remaining_s": None if remaining is None else round(remaining, 2),
            "paused": self.left_s is not None,
            "more_time": self.more_time,
            "again": self.again[-1]["reason"] if self.again else None,
            "candidates": spots,
            "candidates_from": spots_from,
            "lock_ms": lock_ms,
        }
