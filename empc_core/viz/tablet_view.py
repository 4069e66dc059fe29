"""One browser's tablet: its own controls and drawing, refreshed from the responder.

Each connected browser gets a view of its own (viser's per-client GUI and scene), so marks
drawn on one tablet never appear on another, and a reload builds a fresh view of the pending
question. The view reads the question from :class:`~.tablet.TabletResponder` every time it
refreshes, so refreshes may arrive in any order and from any thread.
"""

from __future__ import annotations

import math
import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from .marks import draw_marks, ray_to_pixel

if TYPE_CHECKING:
    import viser

    from .tablet import PendingQuery, TabletResponder

__all__ = ["TabletView", "summarize"]

_RENDER_HEIGHT = 1.0  # scene units; the image is this tall, centred on the origin
_FILL = 0.9  # fraction of the view the image fills along its tighter dimension
_QUESTION_ORDER = 1.0  # the question's place in the panel: below the notice, above the slider


def summarize(value: Any) -> str:
    """A short human-readable form of an answer value."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, dict) and "points" in value:
        n = len(value["points"])
        text = f"{n} point{'s' if n != 1 else ''}"
        if value.get("angle") is not None:
            text += f", angle {math.degrees(value['angle']):.0f}°"
        return text
    return str(value)


class TabletView:
    """The controls and the drawing of one connected browser."""

    def __init__(self, tablet: "TabletResponder", client: "viser.ClientHandle"):
        self.tablet = tablet
        self.client = client
        self.points: list[list[float]] = []
        self.angle: float | None = None
        self._lock = threading.RLock()
        self._box: Any = None
        self._image: Any = None
        self._hint: Any = None
        self._submit: Any = None
        self._framed: tuple[float, float, float] | None = None
        self._shown: "PendingQuery | None" = None
        self._told = False
        self._panel = ""
        gui = client.gui
        gui.main_panel.dock_right()
        gui.main_panel.set_width(420)
        self._notice = gui.add_markdown("", order=0.5, visible=False)
        with gui.add_folder("Engagement", order=10.0):
            self._g_des = gui.add_slider("Desired engagement", 0.0, 1.0, 0.01, 0.5, disabled=True,
                                         hint="0: leave me alone; 1: keep me fully involved")
            self._g_des_note = gui.add_markdown("")

        @self._g_des.on_update
        def _(event) -> None:
            if event.client is not None:
                tablet.request_g_des(float(self._g_des.value))

        @client.camera.on_update
        def _(camera) -> None:
            with self._lock:
                if self._framed is not None and abs(camera.aspect - self._framed[2]) > 0.01:
                    self._frame_camera(self._framed[0], self._framed[1])

    # -- desired engagement ----------------------------------------------------------------

    def show_g_des(self, note: str | None = None) -> None:
        """Show the session's ``g_des`` (and ``note``, when given)."""
        with self._lock:
            if self.tablet.bound and self.tablet.g_des is not None:
                self._g_des.disabled = False
                self._g_des.value = round(float(self.tablet.g_des), 2)
            else:
                self._g_des.disabled = True
                self._g_des_note.content = "Not connected to a session."
                return
            if note is not None:
                self._g_des_note.content = note

    # -- the question ----------------------------------------------------------------------

    def refresh(self) -> None:
        """Show what the responder holds now: the open question or none, and how the question
        shown here ended."""
        with self._lock:
            shown, latest = self._shown, self.tablet.last
            if shown is not None and shown.outcome and not self._told:
                self._told = True
                self._tell(shown)
            if latest is not None and not latest.outcome and latest is not shown:
                self._ask(latest)
            elif self._panel != "idle" and (shown is None or shown.outcome):
                self._idle()

    def _clear(self) -> None:
        if self._box is not None:
            self._box.remove()
            self._box = None
        self._hint = self._submit = None

    def _idle(self) -> None:
        self._clear()
        self._drop_image()
        self._panel = "idle"
        self._box = self.client.gui.add_folder("Question", order=_QUESTION_ORDER)
        with self._box:
            self.client.gui.add_markdown("No question right now.")

    def _ask(self, pending: "PendingQuery") -> None:
        gui = self.client.gui
        request = pending.request
        kind = request.query.answer_kind
        self._clear()
        self._shown, self._told, self._panel = pending, False, "open"
        self.points, self.angle = [], None
        self._show_image(pending, clickable=kind == "points")
        self._box = gui.add_folder("Question", order=_QUESTION_ORDER)
        with self._box:
            gui.add_markdown(f"**{request.prompt}**")
            if kind == "choice":
                for option in request.options or []:
                    self._answer_button(option, option)
            elif kind == "yes_no":
                self._answer_button("Yes", True)
                self._answer_button("No", False)
            else:
                self._drawing_controls(pending)

    def _answer_button(self, label: str, value: Any) -> None:
        button = self.client.gui.add_button(label)
        serial = self._shown.serial

        @button.on_click
        def _(_event) -> None:
            self._send(serial, value)

    def _drawing_controls(self, pending: "PendingQuery") -> None:
        gui = self.client.gui
        fields = pending.request.fields or {}
        self._hint = gui.add_markdown(self._hint_text(fields))
        spec = fields.get("angle")
        if spec:
            low, high = (-math.pi, math.pi)
            if isinstance(spec, dict):
                low, high = float(spec.get("min", low)), float(spec.get("max", high))
            self.angle = min(max(0.0, low), high)
            slider = gui.add_slider("Angle [deg]", round(math.degrees(low)), round(math.degrees(high)), 1,
                                    round(math.degrees(self.angle)))

            @slider.on_update
            def _(_event) -> None:
                with self._lock:
                    self.angle = math.radians(float(slider.value))
                    self._redraw(pending)

        clear = gui.add_button("Clear", icon="eraser", color="gray")
        self._submit = gui.add_button("Submit", icon="send", disabled=True)
        serial = pending.serial

        @clear.on_click
        def _(_event) -> None:
            with self._lock:
                if self._shown is pending and not pending.outcome:
                    self.points = []
                    self._redraw(pending)

        @self._submit.on_click
        def _(_event) -> None:
            with self._lock:
                value: dict[str, Any] = {"points": [list(p) for p in self.points]}
                if self.angle is not None:
                    value["angle"] = self.angle
            self._send(serial, value)

    def _hint_text(self, fields: dict[str, Any]) -> str:
        wanted = fields.get("points")
        placed = len(self.points)
        if wanted:
            text = f"Click the picture: {placed} of {wanted} point{'s' if wanted != 1 else ''} placed"
        else:
            text = f"Click the picture to place points: {placed} placed"
        return text + ("; set the angle below." if fields.get("angle") else ".")

    def _ready(self, fields: dict[str, Any]) -> bool:
        wanted = fields.get("points")
        return bool(self.points) and (not wanted or len(self.points) == int(wanted))

    def _redraw(self, pending: "PendingQuery") -> None:
        fields = pending.request.fields or {}
        if self._image is not None and pending.image is not None:
            self._image.image = draw_marks(pending.image, self.points, self.angle)
        if self._hint is not None:
            self._hint.content = self._hint_text(fields)
        if self._submit is not None:
            self._submit.disabled = not self._ready(fields)

    def _click(self, pending: "PendingQuery", origin, direction) -> None:
        with self._lock:
            if self._shown is not pending or pending.outcome or pending.image is None:
                return
            pixel = ray_to_pixel(origin, direction, pending.image.shape[:2], self._render_size(pending.image))
            if pixel is None:
                return
            wanted = (pending.request.fields or {}).get("points")
            if wanted and len(self.points) >= int(wanted):
                self.points[-1] = list(pixel)
            else:
                self.points.append(list(pixel))
            self._redraw(pending)

    def _send(self, serial: int, value: Any) -> None:
        outcome = self.tablet.submit(self.client.client_id, serial, value)
        if outcome == "answered":
            self.client.add_notification("Already answered", "Another tablet answered this question first.",
                                         auto_close_seconds=5.0, color="yellow")
        elif outcome == "closed":
            self.client.add_notification("Question closed", "This question is no longer open.",
                                         auto_close_seconds=5.0, color="yellow")
        self.refresh()

    def _tell(self, pending: "PendingQuery") -> None:
        """Say how ``pending`` ended, in the notice above the question; it stays there while
        the next question is answered."""
        prompt = pending.request.prompt
        if pending.outcome == "answered" and pending.answered_by == self.client.client_id:
            text = f"✓ **Answer received** for “{prompt}”: {summarize(pending.answer.value)}. Thank you!"
        elif pending.outcome == "answered":
            text = f"Another tablet answered “{prompt}”."
        elif pending.outcome == "lapsed":
            text = f"“{prompt}” lapsed: the robot went on without an answer."
        else:
            text = "The session ended."
        self._notice.content = text
        self._notice.visible = True

    # -- the picture -----------------------------------------------------------------------

    @staticmethod
    def _render_size(image: np.ndarray) -> tuple[float, float]:
        height, width = image.shape[:2]
        return _RENDER_HEIGHT * width / height, _RENDER_HEIGHT

    def _drop_image(self) -> None:
        if self._image is not None:
            self._image.remove()
            self._image = None
        self._framed = None

    def _show_image(self, pending: "PendingQuery", clickable: bool) -> None:
        self._drop_image()
        if pending.image is None:
            return
        render_width, render_height = self._render_size(pending.image)
        self._image = self.client.scene.add_image("/question/image", pending.image, render_width, render_height,
                                                  format="jpeg", jpeg_quality=90, cast_shadow=False,
                                                  receive_shadow=False)
        if clickable:
            @self._image.on_click
            def _(event) -> None:
                self._click(pending, event.ray_origin, event.ray_direction)

        self._frame_camera(render_width, render_height)

    def _frame_camera(self, render_width: float, render_height: float) -> None:
        """Look at the image face-on from ``−z``, image top up, the image filling the view;
        framed again when the view's shape changes (a docked panel, a rotated tablet)."""
        camera = self.client.camera
        tan_half = math.tan(camera.fov / 2.0)
        aspect = camera.aspect if camera.image_height else 1.0
        distance = max(render_height / (2.0 * tan_half), render_width / (2.0 * tan_half * aspect)) / _FILL
        self._framed = (render_width, render_height, aspect)
        camera.position = (0.0, 0.0, -distance)
        camera.look_at = (0.0, 0.0, 0.0)
        camera.up_direction = (0.0, -1.0, 0.0)
