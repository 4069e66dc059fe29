"""Who may reach the tablet: a per-run token, the Origin check, and how to pair a device.

Every HTTP request and WebSocket to the tablet must carry the run's token (``?t=TOKEN``, a
random 128-bit value made per run); a WebSocket must also come from a page of the tablet's own
origin. Anything else gets 403. The token travels in the address the operator hands over (as a
QR code, or typed in), so only a device that was given it can answer or press Stop.
"""

from __future__ import annotations

import ipaddress
import secrets
import socket
__all__ = ["new_token", "token_ok", "origin_ok", "is_loopback", "exposure_warning", "shown_host",
           "qr_matrix", "qr_text"]


def new_token() -> str:
    """A fresh random token (22 URL-safe characters, 128 bits)."""
    return secrets.token_urlsafe(16)


def token_ok(given: str | None, token: str) -> bool:
    """Whether ``given`` is the token (constant-time comparison)."""
    return given is not None and secrets.compare_digest(given.encode(), token.encode())


def origin_ok(origin: str | None, host_header: str | None) -> bool:
    """A WebSocket's ``Origin`` must be this server as the browser addressed it
    (``http://`` + its ``Host`` header)."""
    if not origin or not host_header:
        return False
    return origin.rstrip("/") in (f"http://{host_header}", f"https://{host_header}")


def is_loopback(host: str) -> bool:
    """Whether binding ``host`` keeps a server on this machine alone."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def exposure_warning(what: str, host: str) -> str | None:
    """The warning to print when ``what`` (``"tablet"``, ``"monitor"``) binds a non-loopback
    ``host``; None on loopback."""
    if is_loopback(host):
        return None
    where = "every network this machine is on" if host in ("0.0.0.0", "::") else f"the network of {host}"
    guard = ("only a device given the address with its token can use it; pair with the QR code and keep the "
             "address private" if what == "tablet" else
             "the monitor has no token: anybody who can reach it can pause the run; prefer the default loopback")
    return f"warning: the {what} is served on {host}: any device on {where} can reach it; {guard}"


def shown_host(host: str) -> str:
    """The host to put in an address a device can open: ``host`` itself, or, for a wildcard
    bind, this machine's name (nothing is looked up)."""
    if host in ("0.0.0.0", "::", ""):
        return socket.gethostname()
    return f"[{host}]" if ":" in host else host


def qr_matrix(text: str) -> list[list[int]]:
    """The QR code of ``text`` as rows of 0 (light) / 1 (dark), with its quiet zone."""
    import segno

    return [list(row) for row in segno.make(text, error="m").matrix_iter(scale=1, border=4)]


def qr_text(text: str) -> str:
    """The QR code of ``text`` in block characters for a terminal (two rows per line)."""
    rows = qr_matrix(text)
    if len(rows) % 2:
        rows.append([0] * len(rows[0]))
    chars = {(0, 0): "█", (1, 1): " ", (1, 0): "▄", (0, 1): "▀"}  # light modules print as blocks
    lines = []
    for top, bottom in zip(rows[::2], rows[1::2]):
        lines.append("".join(chars[(a, b)] for a, b in zip(top, bottom)))
    return "\n".join(lines)
