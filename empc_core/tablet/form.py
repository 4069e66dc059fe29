"""One form item on the participant's tablet: a question of a study's protocol (calibration,
questionnaires, "ready?"), outside any run of the robot.

A form item shares the tablet's question numbers, so an answer can never land on the wrong
question, and is checked before it is accepted. Its ``spec`` (JSON) tells the page what to
draw: ``kind`` (``rating``, ``yes_no``, ``level``, ``scale21``, ``choice``, ``text`` or
``ready``), ``prompt``, ``note``, ``anchors``, ``options``, ``step``, ``start``, ``title`` and
``progress`` ("2 of 5"). A ``demo`` question (a :class:`~empc_core.domain.QueryRequest` of the
domain) may be shown above it as an example, inert.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable

from .question import Question

__all__ = ["FormQuestion"]


@dataclass
class FormQuestion:
    """An open form item.

    Attributes:
        number: the tablet's question number.
        spec: what the page shows (JSON).
        check: ``check(value)`` → why the value cannot answer it, or None.
        demo: an example query shown with it (never answerable), or None.
        value: the accepted answer.
        answered_at: ``time.time()`` of the accepted answer.
    """

    number: int
    spec: dict[str, Any]
    check: Callable[[Any], str | None]
    demo: Question | None = None
    asked_at: float = field(default_factory=time.monotonic)
    value: Any = None
    outcome: str = ""
    answered_by: int | None = None
    answered_at: float | None = None
    response_time_s: float | None = None
    closed: threading.Event = field(default_factory=threading.Event)

    def view(self, token: str, lock_ms: int) -> dict[str, Any]:
        demo = None
        if self.demo is not None:
            d = self.demo.view(token, 0)
            demo = {key: d[key] for key in ("form", "prompt", "options", "image", "size", "points", "angle")}
        return {"number": self.number, **self.spec, "demo": demo, "lock_ms": lock_ms}
