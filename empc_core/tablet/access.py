"""Who may reach the tablet: a per-run token, the Origin check, and how to pair a device.

Every HTTP request and WebSocket to the tablet must carry the run's token (``?t=TOKEN``, a
random 128-bit value made per run); a WebSocket must also come from a page of the tablet's own
origin. Anything else gets 403. The token travels in the address the operator hands over (as a
QR code, or typed in), so only a device that was given it can answer or press Stop.
"""

from __future__ import annotations

import ipaddress
import os
import re
import secrets
import socket
from pathlib import Path

from ..errors import ConfigError

__all__ = ["new_token", "load_or_make_token", "token_ok", "origin_ok", "is_loopback", "exposure_warning", "shown_host",
           "qr_matrix", "qr_text"]


def new_token() -> str:
    """A fresh random token (22 URL-safe characters, 128 bits)."""
    return secrets.token_urlsafe(16)


_TOKEN = re.compile(r"[A-Za-z0-9_-]{16,128}")


def load_or_make_token(path: str | Path) -> str:
    """The token kept in ``path``, or a new one written there (owner-only, ``0600``) when the
    file is missing, so a page opened before a restart of the server still gets in.

    Raises :class:`~empc_core.errors.ConfigError` naming the file when it cannot be read or
    holds no token, or when others than its owner may read it."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        pass
    except OSError as exc:
        raise ConfigError(f"{path}: cannot make the tablet's token file: {exc.strerror}") from None
    else:
        token = new_token()
        with os.fdopen(fd, "w", encoding="ascii") as f:
            f.write(token + "\n")
            f.flush()
            os.fsync(f.fileno())
        return token
    try:
        mode = path.stat().st_mode
        text = path.read_text(encoding="ascii").strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read the tablet's token file: {exc}") from None
    if mode & 0o077:
        raise ConfigError(f"{path}: the tablet's token file may be read by others (mode {mode & 0o777:o}); "
                          f"it must be owner-only: chmod 600 {path}")
    if not _TOKEN.fullmatch(text):
        raise ConfigError(f"{path}: not a tablet token (16 to 128 URL-safe characters); delete the file to make "
                          "a new one (open pages then need the new address)")
    return text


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
