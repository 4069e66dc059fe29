"""Starting a viser server for one view: loopback by default, no share link, its own client.

viser serves its client bundle from the installed package (no CDN). A busy port makes viser
move on to the next free one silently, and port 0 lets the OS choose; :func:`server_url`
always reports the port actually bound.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import UiUnavailableError

if TYPE_CHECKING:
    import viser

__all__ = ["UiUnavailableError", "require_viser", "start_server", "server_url"]


def require_viser():
    """The ``viser`` module; :class:`UiUnavailableError` with the install line when missing."""
    try:
        import viser
    except ImportError as exc:
        raise UiUnavailableError(
            f"the browser views need viser, the optional 'ui' extra ({exc}); "
            "install it with: pip install 'empc[ui]'"
        ) from None
    return viser


def start_server(host: str, port: int, label: str) -> "viser.ViserServer":
    """A running viser server on ``host:port`` (``port`` 0: any free port) titled ``label``."""
    viser = require_viser()
    server = viser.ViserServer(host=host, port=port, label=label, verbose=False)
    server.gui.configure_theme(show_share_button=False, control_width="large")
    return server


def server_url(server: "viser.ViserServer") -> str:
    """``http://host:port/`` of ``server``, with the port it actually bound."""
    host = server.get_host()
    shown = f"[{host}]" if ":" in host else host
    return f"http://{shown}:{server.get_port()}/"
