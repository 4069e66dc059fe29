"""The participant's tablet: a touch-first web page on the person's own device.

Served by Starlette on uvicorn (the optional ``ui`` extra) with WebSocket push; plain HTML, CSS
and JavaScript shipped in the package (``static/``), no build step and no CDN.

* :mod:`.responder` — :class:`TabletResponder`, the responder (and observer) behind the page.
* :mod:`.question` — one question: its number, pictures, the check of an answer.
* :mod:`.words` — what the robot is doing, in plain words; the engagement levels.
* :mod:`.aids` — numbered candidate spots and named directions: a drawing without precise pointing.
* :mod:`.switches` — the Stop key and switch scanning's options.
* :mod:`.access` — the per-run token, the Origin check, the exposure warning, the QR code.
* :mod:`.server` — the web server and its routes.
"""

from .responder import TabletOptions, TabletResponder

__all__ = ["TabletOptions", "TabletResponder"]
