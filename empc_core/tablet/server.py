"""The tablet's web server: Starlette on uvicorn in a thread of its own, pushing over WebSocket.

Routes (every one needs the run's token, ``?t=TOKEN``; anything else is 403):

* ``GET /`` — the page (plain HTML, CSS and JavaScript shipped in the package: no build
  step, no CDN);
* ``GET /static/{file}`` — its CSS and JavaScript;
* ``GET /image/{number}/{image|context}.png`` — a question's pictures;
* ``WS /ws`` — the page's connection: the server pushes the whole view (JSON) whenever it
  changes, the page sends answers (each with a key of its own: a copy the page sends again
  after a reconnection lands once, :meth:`TabletResponder.submit`), Stop, Continue and the
  desired engagement. The WebSocket must also come from the tablet's own origin.

The server never blocks the session: the session thread only marks the view as changed, and
each connection's sender sends the latest view (bursts of changes are sent once).

Liveness, both ways: the page sends a ``ping`` every ``heartbeat_s`` and the server answers
``pong`` at once, in its event loop. A connection that has sent nothing for
``link_timeout_s`` is *lost* (the link died without closing, e.g. the Wi-Fi went away): it no
longer counts as a stop device, the tablet's safety watchdog holds the run
(:mod:`empc_core.safety`), and the socket is closed; the page, which hears nothing for as long,
says so and reconnects. WebSocket pings at the protocol level (``link_timeout_s``) close a
dead transport too.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import socket
import threading
from importlib import resources
from typing import TYPE_CHECKING, Any, Callable

from ..errors import ConfigError, UiUnavailableError
from .access import origin_ok, token_ok

if TYPE_CHECKING:
    from .responder import TabletResponder

__all__ = ["TabletServer", "UiUnavailableError", "require_web"]

log = logging.getLogger(__name__)

_STATIC = {"tablet.css": "text/css", "tablet.js": "text/javascript", "prefs.js": "text/javascript",
           "scan.js": "text/javascript"}
_HEADERS = {
    "Cache-Control": "no-store",
    "Referrer-Policy": "no-referrer",
    "X-Frame-Options": "DENY",
    "X-Content-Type-Options": "nosniff",
    "Content-Security-Policy": "default-src 'self'; img-src 'self'; connect-src 'self'; frame-ancestors 'none'",
}

_PING = '{"type":"ping"}'
_PONG = '{"type":"pong"}'


def require_web():
    """Starlette and uvicorn (the optional ``ui`` extra), or :class:`UiUnavailableError`."""
    try:
        import starlette  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError as exc:
        raise UiUnavailableError(
            f"the participant's tablet needs starlette and uvicorn, the optional 'ui' extra ({exc}); "
            "install it with: pip install 'empc[ui]'") from None


def _asset(name: str) -> str:
    return resources.files("empc_core.tablet").joinpath("static", name).read_text(encoding="utf-8")


class _Guard:
    """ASGI middleware: the token on every request, the Origin on every WebSocket."""

    def __init__(self, app: Any, token: str):
        self.app, self.token = app, token

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        from urllib.parse import parse_qs

        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        given = (query.get("t") or [None])[0]
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        allowed = token_ok(given, self.token)
        if allowed and scope["type"] == "websocket":
            allowed = origin_ok(headers.get("origin"), headers.get("host"))
        elif allowed and headers.get("origin") and headers.get("origin") != "null":
            allowed = origin_ok(headers.get("origin"), headers.get("host"))
        if allowed:
            return await self.app(scope, receive, send)
        if scope["type"] == "websocket":
            await receive()  # websocket.connect
            await send({"type": "websocket.close", "code": 1008})  # before accept: HTTP 403
            return
        body = b"403: this address needs the tablet's token; use the address printed when the run started"
        await send({"type": "http.response.start", "status": 403,
                    "headers": [(b"content-type", b"text/plain; charset=utf-8"),
                                (b"content-length", str(len(body)).encode()), (b"cache-control", b"no-store")]})
        await send({"type": "http.response.body", "body": body})


_LAST_VIEW_GRACE_S = 0.15
"""[s] between the last view sent and the close: time for a page to read it."""


class TabletServer:
    """Serves ``tablet`` on ``host:port`` (``port`` 0: any free port) until :meth:`stop`.

    Attributes:
        port: the port actually bound.
        connections: open WebSocket connections.
    """

    def __init__(self, tablet: "TabletResponder", host: str, port: int):
        require_web()
        import uvicorn

        self.tablet = tablet
        self.host = host
        self.connections = 0
        self._live: set[int] = set()
        self._next_id = 0
        self._wakers: dict[int, asyncio.Event] = {}
        self._serial = 0  # views asked for so far (loop thread), and the last each connection sent
        self._sent: dict[int, int] = {}
        self._sockets: dict[int, Any] = {}  # each open connection's WebSocket (loop thread)
        self._loop: asyncio.AbstractEventLoop | None = None
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError as exc:
            sock.close()
            raise ConfigError(f"tablet: cannot listen on {host}:{port}: {exc.strerror}; "
                              "choose another port (0: any free port)") from None
        sock.listen(64)
        self._sock = sock
        self.port = sock.getsockname()[1]
        timeout = tablet.options.link_timeout_s
        config = uvicorn.Config(self._app(), log_level="warning", ws="websockets-sansio" if _has_sansio() else "auto",
                                lifespan="off", access_log=False, timeout_graceful_shutdown=1.0,
                                ws_ping_interval=max(0.5, timeout / 2),
                                ws_ping_timeout=timeout)
        self._server = uvicorn.Server(config)  # it installs no signal handlers off the main thread
        self._thread = threading.Thread(target=self._serve, name="empc-tablet", daemon=True)
        self._ready = threading.Event()
        self._thread.start()
        self._ready.wait(10.0)

    def _serve(self) -> None:
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        self._loop = loop
        self._ready.set()
        try:
            loop.run_until_complete(self._server.serve(sockets=[self._sock]))
        finally:
            loop.close()

    def notify(self) -> None:
        """The view changed: every connection sends the latest view (callable from any thread)."""
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        try:
            loop.call_soon_threadsafe(self._wake_all)
        except RuntimeError:  # the loop closed meanwhile
            pass

    def _wake_all(self) -> None:
        self._serial += 1
        for waker in self._wakers.values():
            waker.set()

    async def _flushed(self) -> None:
        """Every open connection sends the view as it is now, then is closed with a closing
        handshake (1001, going away): the page reads that last view before its link ends. A
        server's shutdown alone would close the sockets under messages the page had not read
        yet, and a reset connection loses them."""
        self._wake_all()
        target = self._serial
        while any(self._sent.get(conn, -1) < target for conn in list(self._wakers)):
            await asyncio.sleep(0.005)
        # a moment for the pages to read it: the socket closes soon after the close frame, and a
        # reset connection drops what the other side had received but not yet read
        await asyncio.sleep(_LAST_VIEW_GRACE_S)
        await asyncio.gather(*(websocket.close(code=1001, reason="the tablet stopped serving")
                               for websocket in list(self._sockets.values())), return_exceptions=True)
        while self._wakers:  # (each connection's handler ends once the page has answered the close)
            await asyncio.sleep(0.005)

    def stop(self, flush_s: float = 0.5) -> None:
        """Send every open connection the latest view and close it (for at most ``flush_s`` [s]:
        the last screen, "That's everything", must reach the person's page before its link
        closes), then stop serving. Idempotent."""
        loop = self._loop
        if flush_s > 0 and self._wakers and loop is not None and not loop.is_closed() and not self._server.should_exit:
            future = asyncio.run_coroutine_threadsafe(self._flushed(), loop)
            try:
                future.result(timeout=flush_s)
            except Exception:  # (a link that takes nothing more: closed below all the same)
                future.cancel()
        self._server.should_exit = True
        self.notify()
        self._thread.join(timeout=5.0)
        try:
            self._sock.close()
        except OSError:
            pass

    # -- the app ---------------------------------------------------------------------------

    def _app(self):
        from starlette.applications import Starlette
        from starlette.responses import HTMLResponse, Response
        from starlette.routing import Route, WebSocketRoute
        from starlette.websockets import WebSocket, WebSocketDisconnect

        tablet = self.tablet

        async def page(request):
            # the token was checked (URL-safe characters only): the page's links carry it
            return HTMLResponse(_asset("tablet.html").replace("{{TOKEN}}", tablet.token), headers=_HEADERS)

        async def static(request):
            name = request.path_params["name"]
            if name not in _STATIC:
                return Response("not found", status_code=404, headers=_HEADERS)
            return Response(_asset(name), media_type=_STATIC[name], headers=_HEADERS)

        async def image(request):
            try:
                number = int(request.path_params["number"])
            except ValueError:
                return Response("not found", status_code=404)
            which = request.path_params["which"]
            data = tablet.picture(number, which) if which in ("image", "context") else None
            if data is None:
                return Response("not found", status_code=404, headers=_HEADERS)
            return Response(data, media_type="image/png", headers={**_HEADERS, "Cache-Control": "private, max-age=3600"})

        options = tablet.options

        async def ws(websocket: WebSocket):
            await websocket.accept()
            self._next_id += 1
            conn = self._next_id
            waker = asyncio.Event()
            self._wakers[conn] = waker
            self._sockets[conn] = websocket
            loop = asyncio.get_running_loop()
            heard = [loop.time()]
            self._live.add(conn)
            self.connections = len(self._live)
            tablet.connections_changed(self.connections)
            await websocket.send_text(json.dumps({"type": "hello", "connection": conn, "instance": tablet.instance,
                                                  "heartbeat_s": options.heartbeat_s,
                                                  "link_timeout_s": options.link_timeout_s}))
            waker.set()

            async def sender():
                while True:
                    await waker.wait()
                    waker.clear()
                    serial = self._serial
                    try:
                        await websocket.send_text(json.dumps({"type": "view", **tablet.view()}))
                    except Exception:  # (closed meanwhile: the receiving loop below ends the connection)
                        return
                    self._sent[conn] = serial

            async def watch():
                # a link that stopped carrying anything (no heartbeat) is lost, not just quiet
                while True:
                    await asyncio.sleep(0.05)
                    silent = loop.time() - heard[0]
                    if silent > options.link_timeout_s:
                        log.warning("tablet: connection %d lost: nothing heard for %.1f s", conn, silent)
                        self._drop(conn, lost=True, silent_s=silent)
                        with contextlib.suppress(Exception):
                            await asyncio.wait_for(websocket.close(code=4000, reason="link lost"), 1.0)
                        receiving.cancel()
                        return

            task = asyncio.create_task(sender())
            receiving = asyncio.current_task()
            watcher = asyncio.create_task(watch())
            try:
                while True:
                    text = await websocket.receive_text()
                    heard[0] = loop.time()
                    if text == _PING:
                        await websocket.send_text(_PONG)
                        continue
                    reply = await asyncio.to_thread(self._handle, conn, text)
                    if reply is not None:
                        await websocket.send_text(json.dumps(reply))
            except (WebSocketDisconnect, asyncio.CancelledError):
                pass
            except Exception:  # a broken page must not take the server down
                log.exception("tablet: connection %d failed", conn)
            finally:
                task.cancel()
                watcher.cancel()
                self._wakers.pop(conn, None)
                self._sent.pop(conn, None)
                self._sockets.pop(conn, None)
                self._drop(conn)

        routes = [Route("/", page), Route("/static/{name}", static),
                  Route("/image/{number}/{which}.png", image), WebSocketRoute("/ws", ws)]
        return _Guard(Starlette(routes=routes), tablet.token)

    def _drop(self, conn: int, lost: bool = False, silent_s: float = 0.0) -> None:
        """Connection ``conn`` no longer counts as a stop device (closed, or ``lost`` after
        ``silent_s`` seconds with nothing heard)."""
        if conn not in self._live:
            return
        self._live.discard(conn)
        self.connections = len(self._live)
        self.tablet.connections_changed(self.connections, lost=lost, silent_s=silent_s)

    def _handle(self, conn: int, text: str) -> dict[str, Any] | None:
        """One message from a page; the reply to send back, if any."""
        try:
            message = json.loads(text)
            kind = message["type"]
        except (ValueError, KeyError, TypeError):
            return {"type": "error", "message": "not a tablet message"}
        handlers: dict[str, Callable[[], dict[str, Any] | None]] = {
            "answer": lambda: {"type": "ack", "number": message.get("number"),
                               "result": self.tablet.submit(conn, message.get("number"), message.get("value"),
                                                          message.get("key"))},
            "stop": lambda: {"type": "ack", "for": "stop", "result": self.tablet.press_stop("tablet")},
            "continue": lambda: {"type": "ack", "for": "continue", "result": self.tablet.press_continue("tablet")},
            "g_des": lambda: {"type": "ack", "for": "g_des", "result": self.tablet.choose_g_des(message.get("value"))},
            "more_time": lambda: {"type": "ack", "for": "more_time", "number": message.get("number"),
                                  "result": self.tablet.more_time(message.get("number"))},
            "ping": lambda: {"type": "pong"},
        }
        handler = handlers.get(kind)
        return handler() if handler else {"type": "error", "message": f"unknown message type {kind!r}"}


def _has_sansio() -> bool:
    try:
        import uvicorn.protocols.websockets.websockets_sansio_impl  # noqa: F401
    except ImportError:
        return False
    return True
