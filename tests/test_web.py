"""The live view's server: loopback only, Host/Origin checks, the event stream, POST /say."""

from __future__ import annotations

import http.client
import json
import socket

import pytest

from kille_voice.messages import Event, Stage, SystemTurn, DialogueAct
from kille_voice.web.hub import LiveHub
from kille_voice.web.server import LiveViewServer, is_local_host, is_local_origin


@pytest.fixture
def view():
    hub = LiveHub()
    with LiveViewServer(hub, heartbeat_s=0.2) as server:
        yield server


def _request(view, method="GET", path="/", headers=None, body=None):
    conn = http.client.HTTPConnection("127.0.0.1", view.port, timeout=5)
    conn.putrequest(method, path, skip_host=True)
    if headers is None:
        headers = {"Host": f"127.0.0.1:{view.port}"}
    for key, value in headers.items():
        conn.putheader(key, value)
    if body is not None:
        conn.putheader("Content-Length", str(len(body)))
    conn.endheaders(body)
    response = conn.getresponse()
    data = response.read()
    conn.close()
    return response.status, dict(response.getheaders()), data


def test_binds_to_loopback_only(view):
    assert view._httpd.server_address[0] == "127.0.0.1"
    with pytest.raises(ValueError):
        LiveViewServer(LiveHub(), host="0.0.0.0")
    # Not reachable on another address of this machine.
    try:
        others = {info[4][0] for info in
                  socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)}
    except socket.gaierror:          # a host without a resolvable name has only loopback
        others = set()
    for address in others - {"127.0.0.1"}:
        if address.startswith("127."):
            continue
        with pytest.raises(OSError):
            socket.create_connection((address, view.port), timeout=1).close()


def test_page_and_assets_are_served_with_a_strict_policy(view):
    status, headers, body = _request(view)
    assert status == 200 and b"kille-voice" in body
    assert "default-src 'self'" in headers["Content-Security-Policy"]
    assert headers["X-Frame-Options"] == "DENY"
    for path, kind in (("/app.js", "javascript"), ("/app.css", "css"), ("/state", "json")):
        status, headers, _ = _request(view, path=path)
        assert status == 200 and kind in headers["Content-Type"]


@pytest.mark.parametrize("host", ["evil.example", "evil.example:{port}", "127.0.0.1",
                                  "192.168.1.5:{port}", "localhost.evil.example:{port}",
                                  "127.0.0.1:1"])
def test_a_request_with_a_foreign_host_is_refused(view, host):
    status, _, body = _request(view, headers={"Host": host.format(port=view.port)})
    assert status == 403 and b"local" in body


def test_a_request_without_host_is_refused(view):
    status, _, _ = _request(view, headers={})
    assert status == 403


@pytest.mark.parametrize("origin", ["http://evil.example", "null", "https://127.0.0.1:{port}",
                                    "http://127.0.0.1:1", "http://localhost:{port}/x"])
def test_a_request_from_a_foreign_origin_is_refused(view, origin):
    headers = {"Host": f"127.0.0.1:{view.port}", "Origin": origin.format(port=view.port),
               "Content-Type": "application/json"}
    for method, path, body in (("GET", "/state", None), ("POST", "/say", b'{"text": "forget book"}'),
                               ("GET", "/events", None)):
        status, _, _ = _request(view, method, path, headers, body)
        assert status == 403
    assert view.hub.inbox.empty()


def test_local_names_and_origins_are_accepted(view):
    port = view.port
    for host in (f"localhost:{port}", f"127.0.0.1:{port}", f"[::1]:{port}", f"LOCALHOST:{port}"):
        assert _request(view, headers={"Host": host})[0] == 200
    assert is_local_origin(f"http://localhost:{port}", port)
    assert not is_local_host(None, port)


def test_post_say_drives_the_agent_and_bad_bodies_are_refused(view):
    port = view.port
    base = {"Host": f"127.0.0.1:{port}", "Origin": f"http://127.0.0.1:{port}"}
    ok = _request(view, "POST", "/say", {**base, "Content-Type": "application/json"},
                  json.dumps({"text": "  what   is this "}).encode())
    assert ok[0] == 202
    assert view.hub.inbox.get_nowait() == "what is this"
    cases = [({"Content-Type": "text/plain"}, b'{"text": "x"}', 415),
             ({"Content-Type": "application/json"}, b"not json", 400),
             ({"Content-Type": "application/json"}, b'{"words": "x"}', 400),
             ({"Content-Type": "application/json"}, b'{"text": 7}', 400),
             ({"Content-Type": "application/json"}, b'["text"]', 400),
             ({"Content-Type": "application/json"}, b'{"text": "' + b"a" * 5000 + b'"}', 413),
             ({"Content-Type": "application/json"}, b'{"text": "' + b"a" * 600 + b'"}', 400)]
    for extra, body, expected in cases:
        status, _, _ = _request(view, "POST", "/say", {**base, **extra}, body)
        assert status == expected, (body[:30], status)
    assert view.hub.inbox.empty()


def _read_events(view, count, headers=None, path="/events"):
    conn = http.client.HTTPConnection("127.0.0.1", view.port, timeout=5)
    conn.request("GET", path, headers={"Host": f"127.0.0.1:{view.port}", **(headers or {})})
    response = conn.getresponse()
    assert response.status == 200
    assert response.getheader("Content-Type").startswith("text/event-stream")
    events = []
    while len(events) < count:
        line = response.fp.readline().decode()
        if line.startswith("data: "):
            events.append(json.loads(line[6:]))
    conn.close()
    return events


def test_the_stream_carries_each_event_as_json_and_resumes(view):
    hub = view.hub
    turn = SystemTurn(DialogueAct.LEARNED, "Okay, I learned book.")
    hub.publish(Event(Stage.ASR, "utterance", {"text": "this is a book", "engine": "sphinx"}))
    hub.publish(Event(Stage.DIALOGUE, "reply", turn.to_dict()))
    first = _read_events(view, 2)
    assert [e["type"] for e in first] == ["utterance", "reply"]
    assert SystemTurn.from_dict(first[1]["payload"]) == turn
    assert Event.from_dict(first[0]).payload["text"] == "this is a book"
    hub.notice("The camera is lost; I keep trying.")
    resumed = _read_events(view, 1, {"Last-Event-ID": str(first[1]["id"])})
    assert resumed[0]["type"] == "notice" and resumed[0]["id"] == first[1]["id"] + 1
    after = _read_events(view, 1, path=f"/events?after={first[0]['id']}")
    assert after[0]["type"] == "reply"
    snapshot = json.loads(_request(view, path="/state")[2])
    assert [e["who"] for e in snapshot["transcript"]] == ["tutor", "kille", "notice"]
    assert snapshot["last_id"] == resumed[0]["id"]


def test_frame_route_serves_the_latest_jpeg(view):
    assert _request(view, path="/frame.jpg")[0] == 404
    view.hub.set_frame(b"\xff\xd8fake-jpeg")
    status, headers, body = _request(view, path="/frame.jpg?seq=1")
    assert status == 200 and headers["Content-Type"] == "image/jpeg" and body.startswith(b"\xff\xd8")


def test_closing_the_server_ends_open_streams():
    hub = LiveHub()
    server = LiveViewServer(hub, heartbeat_s=0.1).__enter__()
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=5)
    conn.request("GET", "/events", headers={"Host": f"127.0.0.1:{server.port}"})
    response = conn.getresponse()
    server.close()
    assert hub.closed
    response.read()          # returns (stream closed) instead of hanging until the timeout
    conn.close()


# -- abuse (issue 16) ---------------------------------------------------------------------

def test_a_deeply_nested_body_gets_400_without_a_traceback(view, capfd):
    port = view.port
    headers = {"Host": f"127.0.0.1:{port}", "Origin": f"http://127.0.0.1:{port}",
               "Content-Type": "application/json"}
    for body in (b"[" * 2048 + b"]" * 2048, b'{"text": ' + b"[" * 4000 + b"}"):
        status, _, data = _request(view, "POST", "/say", headers, body)
        assert status == 400 and b"nested" in data
    # Brackets inside a string are text, not depth.
    status, _, _ = _request(view, "POST", "/say", headers, b'{"text": "[[[[[[ book"}')
    assert status == 202
    assert "Traceback" not in capfd.readouterr().err


def test_json_depth_is_counted_outside_strings():
    from kille_voice.web.server import json_depth_exceeds
    assert not json_depth_exceeds(b'{"text": "[[[[[[[[\\"[[["}', 1)
    assert json_depth_exceeds(b'{"a": [{"b": [1]}]}', 3)
    assert not json_depth_exceeds(b'{"a": [{"b": [1]}]}', 4)


def test_two_host_headers_are_refused(view):
    conn = socket.create_connection(("127.0.0.1", view.port), timeout=5)
    conn.sendall(f"GET /state HTTP/1.1\r\nHost: 127.0.0.1:{view.port}\r\n"
                 f"Host: evil.example\r\n\r\n".encode())
    reply = conn.recv(4096)
    conn.close()
    assert reply.startswith(b"HTTP/1.1 400")


def test_a_client_that_drops_its_connection_is_one_debug_line(view, capfd, caplog):
    import logging
    import struct
    import time
    caplog.set_level(logging.DEBUG, logger="kille_voice.web.server")
    for _ in range(5):
        conn = socket.create_connection(("127.0.0.1", view.port), timeout=5)
        conn.sendall(f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{view.port}\r\n".encode())
        # SO_LINGER 0: close with a reset, as a killed browser tab does.
        conn.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        conn.close()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and len(
            [r for r in caplog.records if "ended" in r.getMessage()]) < 5:
        time.sleep(0.05)
    dropped = [r for r in caplog.records if "ended" in r.getMessage()]
    assert len(dropped) == 5 and all(r.levelno == logging.DEBUG for r in dropped)
    assert "Traceback" not in capfd.readouterr().err
    assert _request(view, "GET", "/state")[0] == 200      # and the server still answers


def test_idle_connections_time_out_and_connections_are_capped():
    import time
    hub = LiveHub()
    with LiveViewServer(hub, read_timeout_s=0.5, max_connections=2) as server:
        idle = [socket.create_connection(("127.0.0.1", server.port), timeout=5)
                for _ in range(2)]
        time.sleep(0.2)                                   # both are being served
        extra = socket.create_connection(("127.0.0.1", server.port), timeout=5)
        assert extra.recv(4096).startswith(b"HTTP/1.1 503")
        extra.close()
        t0 = time.monotonic()
        for conn in idle:
            assert conn.recv(4096) == b""                 # closed by the server
            conn.close()
        assert time.monotonic() - t0 < 4
        deadline = time.monotonic() + 5
        while server._httpd.active_connections and time.monotonic() < deadline:
            time.sleep(0.02)
        assert server._httpd.active_connections == 0
        assert _request(server, "GET", "/state")[0] == 200  # room again once they timed out


def test_server_settings_are_validated():
    with pytest.raises(ValueError):
        LiveViewServer(LiveHub(), read_timeout_s=0)
    with pytest.raises(ValueError):
        LiveViewServer(LiveHub(), max_connections=0)


@pytest.mark.parametrize("text", ["what is \x1b[31mthis", "this is a bo\x07ok", "forget\x7f book",
                                  "what is \x9bthis", "this is a \u202ekoob", "this is a bo\u200bok",
                                  "\ufeffwhat is this", "this is a book\u2066"])
def test_say_with_control_bidi_or_zero_width_characters_is_refused(view, text):
    port = view.port
    headers = {"Host": f"127.0.0.1:{port}", "Origin": f"http://127.0.0.1:{port}",
               "Content-Type": "application/json"}
    before = view.hub.snapshot()
    status, _, data = _request(view, "POST", "/say", headers, json.dumps({"text": text}).encode())
    assert status == 400
    assert json.loads(data) == {"error": "text cannot contain control, invisible or "
                                         "direction-changing characters"}
    assert view.hub.inbox.empty()
    assert view.hub.snapshot() == before


def test_say_with_accented_and_other_scripts_still_passes(view):
    port = view.port
    headers = {"Host": f"127.0.0.1:{port}", "Origin": f"http://127.0.0.1:{port}",
               "Content-Type": "application/json"}
    for text in ("this is a café", "this is a Ölkanne", "this is a чашка", "this is a\tbook"):
        status, _, _ = _request(view, "POST", "/say", headers,
                                json.dumps({"text": text}, ensure_ascii=False).encode())
        assert status == 202, text
        assert view.hub.inbox.get_nowait() == " ".join(text.split())
