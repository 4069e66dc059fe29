"""The question pictures in the session log, for an export to show them (``empc run --pictures``).

The session logs a question's picture by its size only (``query``'s ``image_size``): the pixels
live in the domain's :class:`~empc_core.domain.QueryRequest`, which reaches the responder and no
observer. :class:`PictureLog` takes each request as the domain makes it and, once the session
has logged the question (its ``query`` event, with the ``query_id``), appends its pictures to
the same log as ``picture`` events: ``t``, ``attempt``, ``query``, ``query_id``, ``which``
(``image``: the picture drawn on; ``context``: the wider one beside it), ``format`` (``png``),
``size`` [W, H] [px] and ``data`` (base64). Readers of the log that do not know ``picture``
events skip them (replay, resume).

It also logs the camera frame each decision used, when the attempt's observation names one (a
``camera_frame`` attribute holding an :class:`empc_core.perception.Frame`, as the embodied
feeding domain's does with ``perception:``): a ``camera_frame`` event right after the attempt's
``decision``, with ``t``, ``attempt``, the frame's ``stamp`` [s since the epoch], ``digest`` (the
same SHA-256 as the attempt's ``info["frame"]``), ``source``, ``frame_id`` (the optical frame),
``size`` [W, H] [px], ``format`` (``jpeg``), ``data`` (base64) and, when the observation names
it (``camera_box``), ``box``: the question's crop on the frame, ``[u0, v0, u1, v1]`` [px], and
``k`` (the 3×3 intrinsics, row-major) and ``pose`` (the optical frame in the base frame, 4×4
row-major [m]). A frame (the same digest and stamp) two attempts used is logged once. When the
observation offers a ``sight`` (:class:`empc_core.perception.Sight`), a ``sight`` event follows
for every decision: ``t``, ``attempt``, ``digest`` (the frame's), ``mask`` (the item's mask on
the frame, a one-bit PNG, base64), ``passes_px`` (the estimator's passes, (K, P, 2) [frame px],
rounded to 0.01 px), ``origin`` and ``scale`` (crop px ↦ frame px) and ``crop_px``: what the
replayed monitor draws on the frame.
"""

from __future__ import annotations

import base64
from typing import Any

import numpy as np

__all__ = ["PictureLog", "picture_events", "camera_frame_event", "sight_event"]

#: JPEG quality of the logged camera frames (a 640×480 frame of the fake camera is about 40 kB)
FRAME_JPEG_QUALITY = 90


def picture_events(request: Any, query_event: dict[str, Any]) -> list[dict[str, Any]]:
    """The ``picture`` events of ``request`` (a :class:`~empc_core.domain.QueryRequest`) asked
    as ``query_event`` (its logged ``query`` event); none when it shows no picture."""
    from ..tablet.question import as_rgb, png_bytes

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


def camera_frame_event(frame: Any, t: Any, attempt: Any, box: Any = None, digest: str | None = None) -> dict[str, Any]:
    """The ``camera_frame`` event of ``frame`` (an :class:`empc_core.perception.Frame`) used by
    attempt ``attempt`` of step ``t`` (module docstring); ``box`` ``(u0, v0, u1, v1)`` [px]."""
    import io

    from PIL import Image

    from ..tablet.question import as_rgb

    rgb = as_rgb(frame.colour)
    buffer = io.BytesIO()
    Image.fromarray(rgb, "RGB").save(buffer, format="JPEG", quality=FRAME_JPEG_QUALITY)
    event = {"event": "camera_frame", "t": t, "attempt": attempt, "stamp": float(frame.stamp),
             "digest": digest or frame.digest(), "source": str(frame.source),
             "frame_id": str(getattr(frame.info, "frame_id", "") or "camera"),
             "size": [int(rgb.shape[1]), int(rgb.shape[0])], "format": "jpeg",
             "data": base64.b64encode(buffer.getvalue()).decode("ascii")}
    if box is not None:
        event["box"] = [round(float(v), 2) for v in box]
    k, pose = getattr(frame.info, "k", None), getattr(frame, "pose", None)
    if k is not None and pose is not None:
        event["k"] = [float(x) for x in np.asarray(k, dtype=float).ravel()]
        event["pose"] = [float(x) for x in np.asarray(pose, dtype=float).ravel()]
    return event


def sight_event(sight: Any, t: Any, attempt: Any, digest: str) -> dict[str, Any]:
    """The ``sight`` event of ``sight`` (an :class:`empc_core.perception.Sight`) for attempt
    ``attempt`` of step ``t`` (module docstring)."""
    import io

    from PIL import Image

    event: dict[str, Any] = {"event": "sight", "t": t, "attempt": attempt, "digest": digest,
                             "origin": [round(float(v), 4) for v in sight.origin], "scale": float(sight.scale),
                             "crop_px": int(sight.crop_px)}
    if sight.mask is not None:
        buffer = io.BytesIO()
        Image.fromarray(np.asarray(sight.mask, dtype=bool)).save(buffer, format="PNG")
        event["mask"] = base64.b64encode(buffer.getvalue()).decode("ascii")
    if sight.passes_px is not None:
        event["passes_px"] = np.round(np.asarray(sight.passes_px, dtype=float), 2).tolist()
    return event


class PictureLog:
    """An observer that appends each question's pictures to ``log`` (a
    :class:`~empc_core.observers.JsonlLog`) right after its ``query`` line.

    :meth:`attach` wraps the domain's ``interaction_request`` (on the domain object only) so that the
    request the session is about to log is seen, and its ``prepare_attempt`` so that the camera
    frame an attempt looks at is seen; list this observer after the log."""

    def __init__(self, log: Any):
        self._log = log
        self._pending: Any = None
        self._frames: dict[tuple[Any, Any], tuple[Any, Any]] = {}  # (t, attempt) -> (frame, box)
        self._logged: set[tuple[str, float]] = set()  # (digest, stamp) of the frames logged this session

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
        prepare = getattr(domain, "prepare_attempt", None)
        if prepare is None:  # (an object with questions and no attempts of its own: no camera frames)
            return

        def attempt_seen(step: Any, index: Any, rng: Any) -> Any:
            attempt = prepare(step, index, rng)
            frame = getattr(attempt.observation, "camera_frame", None)
            if frame is not None:
                self._frames[(getattr(step, "index", None), index)] = (
                    frame, getattr(attempt.observation, "camera_box", None),
                    getattr(attempt.observation, "sight", None))
            return attempt

        attempt_seen.__doc__ = prepare.__doc__
        domain.prepare_attempt = attempt_seen

    def on_event(self, event: dict[str, Any]) -> None:
        kind = event.get("event")
        if kind == "session_start":
            self._logged.clear()
        elif kind == "decision":
            seen = self._frames.pop((event.get("t"), event.get("attempt")), None)
            self._frames.clear()  # (an attempt prepared and never decided on is not logged)
            digest = seen[0].digest() if seen is not None else None
            if digest is not None and (digest, seen[0].stamp) not in self._logged:
                self._logged.add((digest, seen[0].stamp))
                self._log.on_event(camera_frame_event(seen[0], event.get("t"), event.get("attempt"), seen[1], digest))
            if seen is not None and seen[2] is not None:
                self._log.on_event(sight_event(seen[2], event.get("t"), event.get("attempt"), digest))
            return
        if kind != "query" or self._pending is None:
            return
        request, self._pending = self._pending, None
        made = (getattr(request.query, "name", None), getattr(request.step, "index", None), request.attempt)
        if made != (event.get("query"), event.get("t"), event.get("attempt")):
            return  # not the request this question was made from (a domain that asks twice)
        for picture in picture_events(request, event):
            self._log.on_event(picture)

    def close(self) -> None:
        pass
