"""The question pictures in the session log, for an export to show them (``empc run --pictures``).

The session logs a question's picture by its size only (``query``'s ``image_size``): the pixels
live in the domain's :class:`~empc_core.domain.QueryRequest`, which the session hands every
observer with the question (the ``query`` event's ``request``, :class:`~empc_core.events.Event`).
:class:`PictureLog` takes it from there and, right after the log has written the question (its
``query`` event, with the ``query_id``), appends its pictures to the same log as ``picture`` events: ``t``, ``attempt``, ``query``, ``query_id``, ``which``
(``image``: the picture drawn on; ``context``: the wider one beside it), ``format`` (``png``),
``size`` [W, H] [px] and ``data`` (base64). Readers of the log that do not know ``picture``
events skip them (replay, resume).
"""

from __future__ import annotations

import base64
import warnings
from typing import Any

from ..events import PICTURE, QUERY

__all__ = ["PictureLog", "picture_events"]


def picture_events(request: Any, query_event: dict[str, Any]) -> list[dict[str, Any]]:
    """The ``picture`` events of ``request`` (a :class:`~empc_core.domain.QueryRequest`) asked
    as ``query_event`` (its logged ``query`` event); none when it shows no picture."""
    from ..tablet.question import as_rgb, png_bytes

    out = []
    for which, image in (("image", request.image), ("context", request.context_image)):
        rgb = as_rgb(image)
        if rgb is None or rgb.ndim != 3 or rgb.shape[0] == 0 or rgb.shape[1] == 0:
            continue
        out.append(PICTURE.make(t=query_event.get("t"), attempt=query_event.get("attempt"),
                                query=query_event.get("query"), query_id=query_event.get("query_id"), which=which,
                                format="png", size=[int(rgb.shape[1]), int(rgb.shape[0])],
                                data=base64.b64encode(png_bytes(rgb)).decode("ascii")))
    return out


class PictureLog:
    """An observer that appends each question's pictures to ``log`` (a
    :class:`~empc_core.observers.JsonlLog`) right after its ``query`` line.

    The pictures come from the request the ``query`` event carries (``event.request``); a
    ``query`` event without one (read back from a log) has none to add. List this observer
    after the log."""

    def __init__(self, log: Any):
        self._log = log

    def attach(self, domain: Any) -> None:
        """Deprecated, and does nothing: the session hands the request over with its ``query``
        event, so nothing wraps the domain any more."""
        warnings.warn("PictureLog.attach is deprecated and does nothing: the pictures come with the query event "
                      "(event.request)", DeprecationWarning, stacklevel=2)

    def on_event(self, event: dict[str, Any]) -> None:
        request = getattr(event, "request", None)  # (an Event of the session's; a plain dict has none)
        if not QUERY.is_(event) or request is None:
            return
        for picture in picture_events(request, event):
            self._log.on_event(picture)

    def close(self) -> None:
        pass
