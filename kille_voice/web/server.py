"""The live view: a small HTTP server on 127.0.0.1 serving the page and the event stream.

Routes: ``/`` the page, ``/app.js`` and ``/app.css`` its code, ``/favicon.svg`` its icon, ``/state`` a JSON snapshot,
``/frame.jpg`` the newest annotated frame, ``/events`` the Server-Sent Events stream (one
JSON event per message, ``id`` = sequence number, resumable with ``Last-Event-ID`` or ``?after=N``), and
``POST /say`` with ``{"text": "..."}`` to speak to the agent as if typing.

Security: the socket is bound to the loopback address only, and every request whose Host
header is not a loopback name with our port, or whose Origin (when sent) is not this very
page, gets 403. The Host check defeats DNS rebinding (a web page whose name resolves to
127.0.0.1 still sends its own name as Host); the Origin check stops other sites' pages
from posting to /say or reading the stream. The stdlib server is enough for a page with one
or two readers; ``ThreadingHTTPServer`` gives each stream its own thread.

Abuse (issue 16): a request with two Host headers is refused (400) rather than judged by
the first; a JSON body nested deeper than ``MAX_JSON_DEPTH`` gets 400 before it is parsed
(a 4 KB ``[[[...]]]`` used to raise RecursionError on the agent's terminal and answer
nothing); a connection that sends nothing for ``READ_TIMEOUT_S`` is closed, and at most
``MAX_CONNECTIONS`` are served at once (503 beyond), since each holds a thread; a client
that drops its connection is one line at debug level, never a traceback. Text holding
control, bidi or zero-width characters gets 400 with one sentence and never reaches the
agent (``LiveHub.submit`` asks the names module, which knows those characters).
"""

from __future__ import annotations

import json
import logging
import socket
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlsplit

from kille_voice.web.hub import LiveHub
from kille_voice.web.page import APP_CSS, APP_JS, FAVICON_SVG, PAGE_HTML

LOOPBACK_HOST = "127.0.0.1"
LOCAL_NAMES = ("127.0.0.1", "localhost", "[::1]")
MAX_BODY = 4096
# {"text": "..."} is depth 1; nothing the page sends is deeper than 2.
MAX_JSON_DEPTH = 4
# A browser sends its request at once; a socket silent this long is idle or hostile.
READ_TIMEOUT_S = 15.0
# Each connection holds a thread: the page needs a handful (stream, state, frames); the
# prober's 200 concurrent streams held, and 256 keeps that with threads bounded.
MAX_CONNECTIONS = 256

log = logging.getLogger(__name__)

SECURITY_HEADERS = {
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Referrer-Policy": "no-referrer",
    "Content-Security-Policy": ("default-src 'self'; img-src 'self'; connect-src 'self'; "
                                "frame-ancestors 'none'; base-uri 'none'; form-action 'none'"),
    "Cache-Control": "no-store",
}


def is_local_host(value: str | None, port: int) -> bool:
    """True for a Host header naming the loopback interface and our port."""
    if not value:
        return False
    return value.lower() in {f"{name}:{port}" for name in LOCAL_NAMES}


def json_depth_exceeds(body: bytes, most: int) -> bool:
    """True when ``body`` nests arrays/objects deeper than ``most`` (strings are skipped).

    Counted by hand before json.loads, whose recursion is what a deep body attacks.
    """
    depth, in_string, escaped = 0, False, False
    for byte in body:
        if in_string:
            if escaped:
                escaped = False
            elif byte == 0x5C:          # backslash
                escaped = True
            elif byte == 0x22:          # closing quote
                in_string = False
        elif byte == 0x22:
            in_string = True
        elif byte in (0x5B, 0x7B):      # [ {
            depth += 1
            if depth > most:
                return True
        elif byte in (0x5D, 0x7D):      # ] }
            depth -= 1
    return False


class _BoundedServer(ThreadingHTTPServer):
    """ThreadingHTTPServer with a cap on live connections and quiet dropped clients."""

    daemon_threads = True

    def __init__(self, *args, max_connections: int = MAX_CONNECTIONS, **kwargs):
        self.max_connections = max_connections
        self._active = 0
        self._active_lock = threading.Lock()
        super().__init__(*args, **kwargs)

    def process_request(self, request, client_address) -> None:
        with self._active_lock:
            refuse = self._active >= self.max_connections
            if not refuse:
                self._active += 1
        if refuse:
            try:
                request.sendall(b"HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\n"
                                b"Connection: close\r\n\r\n")
            except OSError:
                pass
            self.shutdown_request(request)
            return
        try:
            super().process_request(request, client_address)
        except BaseException:
            self._release()
            raise

    def process_request_thread(self, request, client_address) -> None:
        try:
            super().process_request_thread(request, client_address)
        finally:
            self._release()

    def _release(self) -> None:
        with self._active_lock:
            self._active -= 1

    @property
    def active_connections(self) -> int:
        with self._active_lock:
            return self._active

    def handle_error(self, request, client_address) -> None:
        # The stdlib prints a full traceback here; a reader that went away is routine.
        import sys
        kind = sys.exc_info()[0]
        log.debug("live view: connection from %s ended (%s)", client_address[0],
                  kind.__name__ if kind else "unknown")


def is_local_origin(value: str | None, port: int) -> bool:
    """True when no Origin is sent (same-origin GETs, curl) or it is this page's origin."""
    if value is None:
        return True
    parts = urlsplit(value.lower())
    return parts.scheme == "http" and is_local_host(parts.netloc, port) and not parts.path


class LiveViewServer:
    """The web view on ``http://127.0.0.1:PORT/`` (port 0: any free one); a context manager."""

    def __init__(self, hub: LiveHub, port: int = 0, host: str = LOOPBACK_HOST,
                 heartbeat_s: float = 10.0, read_timeout_s: float = READ_TIMEOUT_S,
                 max_connections: int = MAX_CONNECTIONS):
        if host != LOOPBACK_HOST:
            # Only the loopback interface: the page shows the camera and can drive the agent.
            raise ValueError("the live view binds to 127.0.0.1 only")
        if not 0 <= port <= 65535:
            raise ValueError("port must be between 0 and 65535")
        if not read_timeout_s > 0 or max_connections < 1:
            raise ValueError("read_timeout_s must be positive and max_connections at least 1")
        self.read_timeout_s = float(read_timeout_s)
        self.max_connections = int(max_connections)
        self.hub = hub
        self.host = host
        self.requested_port = port
        self.heartbeat_s = heartbeat_s
        self._httpd: ThreadingHTTPServer | None = None
        self._thread: threading.Thread | None = None
        self._port = 0

    @property
    def port(self) -> int:
        if not self._port:
            raise RuntimeError("the live view is not running")
        return self._port

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    def __enter__(self) -> "LiveViewServer":
        # StreamRequestHandler.timeout becomes the socket's timeout: a silent client is
        # dropped after read_timeout_s instead of holding its thread for ever.
        handler = type("LiveViewHandler", (_Handler,), {"view": self,
                                                         "timeout": self.read_timeout_s})
        self._httpd = _BoundedServer((self.host, self.requested_port), handler,
                                     max_connections=self.max_connections)
        self._port = int(self._httpd.server_address[1])
        self._thread = threading.Thread(target=self._httpd.serve_forever, args=(0.1,),
                                        name="kille-live-view", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        httpd, self._httpd = self._httpd, None
        if httpd is None:
            return
        self.hub.close()            # ends the open event streams
        httpd.shutdown()
        httpd.server_close()
        if self._thread is not None:
            self._thread.join(timeout=5)


class _Handler(BaseHTTPRequestHandler):
    view: LiveViewServer
    server_version = "kille-voice"
    sys_version = ""
    protocol_version = "HTTP/1.1"

    def log_message(self, format, *args) -> None:   # noqa: A002 - stdlib signature
        pass                                         # the terminal belongs to the dialogue

    # -- gatekeeping ---------------------------------------------------------------------

    def _allowed(self) -> bool:
        port = self.view.port
        hosts = self.headers.get_all("Host") or []
        origins = self.headers.get_all("Origin") or []
        if len(hosts) > 1 or len(origins) > 1:
            # Two Host headers: which one a proxy or the browser meant is unknowable.
            self.close_connection = True
            self._send(HTTPStatus.BAD_REQUEST, b"Bad request: one Host header, please.\n",
                       "text/plain; charset=utf-8")
            return False
        if is_local_host(self.headers.get("Host"), port) and \
                is_local_origin(self.headers.get("Origin"), port):
            return True
        self._send(HTTPStatus.FORBIDDEN, b"Forbidden: the live view answers local pages only.\n",
                   "text/plain; charset=utf-8")
        return False

    def _send(self, status: HTTPStatus, body: bytes, content_type: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        for key, value in SECURITY_HEADERS.items():
            self.send_header(key, value)
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, value, status: HTTPStatus = HTTPStatus.OK) -> None:
        self._send(status, json.dumps(value).encode(), "application/json")

    # -- routes ------------------------------------------------------------------------

    def do_HEAD(self) -> None:
        self.do_GET()

    def do_GET(self) -> None:
        if not self._allowed():
            return
        path = urlsplit(self.path).path
        if path == "/":
            self._send(HTTPStatus.OK, PAGE_HTML.encode(), "text/html; charset=utf-8")
        elif path == "/app.js":
            self._send(HTTPStatus.OK, APP_JS.encode(), "text/javascript; charset=utf-8")
        elif path == "/app.css":
            self._send(HTTPStatus.OK, APP_CSS.encode(), "text/css; charset=utf-8")
        elif path in ("/favicon.svg", "/favicon.ico"):     # browsers ask for the .ico anyway
            self._send(HTTPStatus.OK, FAVICON_SVG.encode(), "image/svg+xml")
        elif path == "/state":
            self._json(self.view.hub.snapshot())
        elif path == "/frame.jpg":
            _seq, jpeg = self.view.hub.frame
            if jpeg is None:
                self._send(HTTPStatus.NOT_FOUND, b"No frame yet.\n", "text/plain; charset=utf-8")
            else:
                self._send(HTTPStatus.OK, jpeg, "image/jpeg")
        elif path == "/events":
            self._stream()
        else:
            self._send(HTTPStatus.NOT_FOUND, b"Not found.\n", "text/plain; charset=utf-8")

    def do_POST(self) -> None:
        if not self._allowed():
            return
        if urlsplit(self.path).path != "/say":
            self._send(HTTPStatus.NOT_FOUND, b"Not found.\n", "text/plain; charset=utf-8")
            return
        # JSON only: a cross-site HTML form cannot send this content type without a preflight.
        if self.headers.get("Content-Type", "").split(";")[0].strip() != "application/json":
            self._json({"error": "send JSON: {\"text\": \"...\"}"}, HTTPStatus.UNSUPPORTED_MEDIA_TYPE)
            return
        try:
            length = int(self.headers.get("Content-Length", "0"))
        except ValueError:
            length = -1
        if not 0 < length <= MAX_BODY:
            self._json({"error": f"the body must be 1 to {MAX_BODY} bytes"},
                       HTTPStatus.REQUEST_ENTITY_TOO_LARGE if length > MAX_BODY
                       else HTTPStatus.BAD_REQUEST)
            return
        try:
            raw = self.rfile.read(length)
        except (socket.timeout, OSError):
            self.close_connection = True
            return                      # the client went quiet or away mid-body
        if json_depth_exceeds(raw, MAX_JSON_DEPTH):
            self._json({"error": f"the JSON is nested more than {MAX_JSON_DEPTH} deep; "
                                 'send {"text": "..."}'}, HTTPStatus.BAD_REQUEST)
            return
        try:
            body = json.loads(raw.decode("utf-8"))
            text = body["text"] if isinstance(body, dict) else None
            self.view.hub.submit(text)
        except (ValueError, KeyError, UnicodeDecodeError) as exc:
            message = str(exc) if isinstance(exc, ValueError) and "text" in str(exc) \
                else 'send JSON: {"text": "..."}'
            self._json({"error": message}, HTTPStatus.BAD_REQUEST)
            return
        self._json({"ok": True}, HTTPStatus.ACCEPTED)

    def _stream(self) -> None:
        # A reconnecting EventSource sends Last-Event-ID; a first connection may say where
        # its /state snapshot ended with ?after=N.
        query = parse_qs(urlsplit(self.path).query)
        try:
            last_id = int(self.headers.get("Last-Event-ID") or query.get("after", ["0"])[0])
        except ValueError:
            last_id = 0
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", "text/event-stream; charset=utf-8")
        self.send_header("Connection", "close")
        for key, value in SECURITY_HEADERS.items():
            self.send_header(key, value)
        self.end_headers()
        self.close_connection = True
        try:
            self.wfile.write(b"retry: 1000\n\n")
            self.wfile.flush()
            for item in self.view.hub.follow(last_id, heartbeat_s=self.view.heartbeat_s):
                if item is None:
                    self.wfile.write(b": keep-alive\n\n")
                else:
                    event_id, text = item
                    self.wfile.write(f"id: {event_id}\ndata: {text}\n\n".encode())
                self.wfile.flush()
        except (BrokenPipeError, ConnectionResetError, OSError):
            pass                       # the reader went away
