"""The question pictures in the session log, for an export to show them (``empc run --pictures``).

The session logs a question's picture by its size only (``query``'s ``image_size``): the pixels
live in the domain's :class:`~empc_core.domain.QueryRequest`, which the session hands every
observer with the question (the ``query`` event's ``request``, :class:`~empc_core.events.Event`).
:class:`PictureLog` takes it from there and, right after the log has written the question (its
``query`` event, with the ``query_id``), appends its pictures to the same log as ``picture``
events: ``t``, ``attempt``, ``query``, ``query_id``, ``which`` (``image``: the picture drawn on;
``context``: the wider one beside it), ``format`` (``png``), ``size`` [W, H] [px] and ``data``
(base64). Readers of the log that do not know ``picture`` events skip them (replay, resume).

It also logs the camera frame each decision used, when the attempt's observation (which the
session hands every observer with the ``decision`` event, its ``observation``) names one (a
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
replayed monitor draws on the frame. The events are declared in :mod:`empc_core.events`
(``PICTURE``, ``CAMERA_FRAME``, ``SIGHT``).
"""

from __future__ import annotations

import base64
import io
from typing import Any

import numpy as np

from ..events import CAMERA_FRAME, DECISION, PICTURE, QUERY, SESSION_START, SIGHT, Event

__all__ = ["PictureLog", "picture_events", "camera_frame_event", "sight_event"]

#: JPEG quality of the logged camera frames (a 640×480 frame of the fake camera is about 40 kB)
FRAME_JPEG_QUALITY = 90


def picture_events(request: Any, query_event: dict[str, Any]) -> list[dict[str, Any]]:
    """The ``picture`` events of ``request`` (a :class:`~empc_core.domain.QueryRequest`) asked
    as ``query_event`` (its logged ``query`` event); none when it shows no picture."""
    from ..pictures.images import as_rgb, png_bytes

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


def camera_frame_event(frame: Any, t: Any, attempt: Any, box: Any = None, digest: str | None = None) -> Event:
    """The ``camera_frame`` event of ``frame`` (an :class:`empc_core.perception.Frame`) used by
    attempt ``attempt`` of step ``t`` (module docstring); ``box`` ``(u0, v0, u1, v1)`` [px]."""
    from PIL import Image

    from ..pictures.images import as_rgb

    rgb = as_rgb(frame.colour)
    buffer = io.BytesIO()
    Image.fromarray(rgb, "RGB").save(buffer, format="JPEG", quality=FRAME_JPEG_QUALITY)
    fields: dict[str, Any] = {
        "t": t, "attempt": attempt, "stamp": float(frame.stamp), "digest": digest or frame.digest(),
        "source": str(frame.source), "frame_id": str(getattr(frame.info, "frame_id", "") or "camera"),
        "size": [int(rgb.shape[1]), int(rgb.shape[0])], "format": "jpeg",
        "data": base64.b64encode(buffer.getvalue()).decode("ascii")}
    if box is not None:
        fields["box"] = [round(float(v), 2) for v in box]
    k, pose = getattr(frame.info, "k", None), getattr(frame, "pose", None)
    if k is not None and pose is not None:
        fields["k"] = [float(x) for x in np.asarray(k, dtype=float).ravel()]
        fields["pose"] = [float(x) for x in np.asarray(pose, dtype=float).ravel()]
    return CAMERA_FRAME.make(fields)


def sight_event(sight: Any, t: Any, attempt: Any, digest: str) -> Event:
    """The ``sight`` event of ``sight`` (an :class:`empc_core.perception.Sight`) for attempt
    ``attempt`` of step ``t`` (module docstring)."""
    from PIL import Image

    fields: dict[str, Any] = {"t": t, "attempt": attempt, "digest": digest,
                              "origin": [round(float(v), 4) for v in sight.origin], "scale": float(sight.scale),
                              "crop_px": int(sight.crop_px)}
    if sight.mask is not None:
        buffer = io.BytesIO()
        Image.fromarray(np.asarray(sight.mask, dtype=bool)).save(buffer, format="PNG")
        fields["mask"] = base64.b64encode(buffer.getvalue()).decode("ascii")
    if sight.passes_px is not None:
        fields["passes_px"] = np.round(np.asarray(sight.passes_px, dtype=float), 2).tolist()
    return SIGHT.make(fields)


class PictureLog:
    """An observer that appends each question's pictures to ``log`` (a
    :class:`~empc_core.observers.JsonlLog`) right after its ``query`` line, and each decision's
    camera frame and sight right after its ``decision`` line.

    The pictures come from the request the ``query`` event carries (``event.request``), the
    camera frame and sight from the observation the ``decision`` event carries
    (``event.observation``); an event without them (read back from a log) has none to add.
    List this observer after the log."""

    def __init__(self, log: Any):
        self._log = log
        self._logged: set[tuple[str, float]] = set()  # (digest, stamp) of the frames logged this session

    def on_event(self, event: dict[str, Any]) -> None:
        if SESSION_START.is_(event):
            self._logged.clear()
        elif DECISION.is_(event):
            self._camera(event)
        elif QUERY.is_(event):
            request = getattr(event, "request", None)  # (an Event of the session's; a plain dict has none)
            if request is not None:
                for picture in picture_events(request, event):
                    self._log.on_event(picture)

    def _camera(self, decision: dict[str, Any]) -> None:
        """The ``camera_frame`` (once per frame) and ``sight`` of the attempt ``decision`` was made for."""
        observation = getattr(decision, "observation", None)
        frame = getattr(observation, "camera_frame", None)
        if frame is None:
            return
        t, attempt = decision.get("t"), decision.get("attempt")
        digest = frame.digest()
        if (digest, frame.stamp) not in self._logged:
            self._logged.add((digest, frame.stamp))
            self._log.on_event(camera_frame_event(frame, t, attempt, getattr(observation, "camera_box", None), digest))
        sight = getattr(observation, "sight", None)
        if sight is not None:
            self._log.on_event(sight_event(sight, t, attempt, digest))

    def close(self) -> None:
        pass
