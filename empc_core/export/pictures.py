"""The question pictures in the session log, for an export to show them (``empc run --pictures``).

The session logs a question's picture by its size only (``query``'s ``image_size``): the pixels
live in the domain's :class:`~empc_core.domain.QueryRequest`, which reaches the responder and no
observer. :class:`PictureLog` takes each request as the domain makes it and, once the session
has logged the question (its ``query`` event, with the ``query_id``), appends its pictures to
the same log as ``picture`` events: ``t``, ``attempt``, ``query``, ``query_id``, ``which``
(``image``: the picture drawn on; ``context``: the wider one beside it), ``format`` (``png``),
``size`` [W, H] [px] and ``data`` (base64). Readers of the log that do not know ``picture``
events skip them (replay, resume).
"""

from __future__ import annotations

import base64
from typing import Any

__all__ = ["PictureLog", "picture_events"]


def picture_events(request: Any, query_event: dict[str, Any]) -> list[dict[str, Any]]:
    """The ``picture`` events of ``request`` (a :class:`~empc_core.domain.QueryRequest`) asked
    as ``query_event`` (its logged ``query`` event); none when it shows no picture."""
    from ..pictures.images import as_rgb, png_bytes

    out = []
    for which, image in (("image", request.image), ("context", request.context_image)):
        rgb = as_rgb(image)
        if rgb is None or rgb.ndim != 3 or rgb.shape[0] == 0 or rgb.shape[1] == 0:
            continue
        out.append({"event": "picture", "t": query_event.get("t"), "attempt": query_event.get("attempt"),
                    "query": query_event.get("query"), "query_id": query_event.get("query_id"), "which": which,
                    "format": "png", "size": [int(rgb.shape[1]), int(rgb.shape[0])],
                    "data": base64.b64encode(png_bytes(rgb)).decode("ascii")})
    return out


class PictureLog:
    """An observer that appends each question's pictures to ``log`` (a
    :class:`~empc_core.observers.JsonlLog`) right after its ``query`` line.

    :meth:`attach` wraps the domain's ``interaction_request`` (on the domain object only) so that the
    request the session is about to log is seen; list this observer after the log."""

    def __init__(self, log: Any):
        self._log = log
        self._pending: Any = None

    def attach(self, domain: Any) -> None:
        # the session asks interaction_request (content by the type's name), the older
        # query_request when a domain has no such method
        which = "interaction_request" if hasattr(domain, "interaction_request") else "query_request"
        make = getattr(domain, which)

        def request_seen(query: Any, attempt: Any) -> Any:
            request = make(query, attempt)
            self._pending = request
            return request

        request_seen.__doc__ = make.__doc__
        setattr(domain, which, request_seen)

    def on_event(self, event: dict[str, Any]) -> None:
        if event.get("event") != "query" or self._pending is None:
            return
        request, self._pending = self._pending, None
        made = (getattr(request.query, "name", None), getattr(request.step, "index", None), request.attempt)
        if made != (event.get("query"), event.get("t"), event.get("attempt")):
            return  # not the request this question was made from (a domain that asks twice)
        for picture in picture_events(request, event):
            self._log.on_event(picture)

    def close(self) -> None:
        pass
