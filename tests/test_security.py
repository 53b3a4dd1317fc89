"""Hardening, part 2: what a hostile page, link, file or client could still do, over loopback.

One test (or more) per item of the issue, each against the real server on 127.0.0.1 port 0,
with an honest client that must keep being served. Correctness and ordering only: a check
that a message was dropped sends a later message on the same connection and waits for its
effect (viser handles a connection's messages in order). Memory and latency figures are in
benchmarks/soak_security.py.
"""

from __future__ import annotations

import base64
import http.client
import json
import os
import socket
import subprocess
import sys
import threading

import msgspec
import pytest
import viser
import viser._messages as vm
import websockets
from harness import send_upload
from scalejam_app import limits
from scalejam_app.security import gate
from scalejam_app.server import Explorer
from serverproc import read_url, status, wait_until
from viser_client import ViserTestClient
from websockets.protocol import State

from scalejam_core.paramfile import dumps
from scalejam_core.scenario import Scenario


def _ft(c: ViserTestClient) -> str:
    """The wire-tension slider (its label ends with ``f_t [N]``)."""
    return next(u for u, e in c.gui.items() if str(e["props"].get("label", "")).endswith("f_t [N]"))


def _round_trip(c: ViserTestClient, h: str, value: float, timeout: float = 60.0) -> bool:
    c.set_value(_ft(c), value)
    return c.wait_for(lambda: f'"jammed ({value:g} N)"' in c.plot_json(h), timeout)


def _get(port: int, path: str, headers: dict[str, str] | None = None
         ) -> tuple[int, dict[str, str], bytes]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        conn.request("GET", path, headers=headers or {})
        r = conn.getresponse()
        return r.status, {k.lower(): v for k, v in r.getheaders()}, r.read()
    finally:
        conn.close()


def _raw_request(port: int, request: bytes) -> bytes:
    """Send raw bytes (what http.client would refuse to send) and read the response."""
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall(request)
        out = b""
        while b"\r\n\r\n" not in out:
            chunk = s.recv(65536)
            if not chunk:
                break
            out += chunk
        return out


def _ws_status(port: int, path: str = "/", headers: dict[str, str] | None = None) -> int:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        conn.request("GET", path, headers={
            "Upgrade": "websocket", "Connection": "Upgrade",
            "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==", "Sec-WebSocket-Version": "13",
            "Sec-WebSocket-Protocol": f"viser-v{viser.__version__}", **(headers or {})})
        return conn.getresponse().status
    finally:
        conn.close()


# --- 1. script injection through a link --------------------------------------------------------
def test_every_page_response_carries_the_content_policy(explorer):
    st, h, body = _get(explorer.port, "/")
    assert st == 200 and b"<script data-p=" in body
    csp = {d.split()[0]: d.split()[1:] for d in h["content-security-policy"].split("; ")}
    port = explorer.port
    assert csp["connect-src"] == ["'self'", f"ws://127.0.0.1:{port}", f"wss://127.0.0.1:{port}",
                                  "data:", "blob:"]
    assert csp["frame-ancestors"] == ["'none'"] and csp["default-src"] == ["'none'"]
    assert "'unsafe-inline'" not in csp["script-src"]
    assert sum(s.startswith("'sha256-") for s in csp["script-src"]) == 2
    assert h["x-frame-options"] == "DENY" and h["x-content-type-options"] == "nosniff"
    assert h["referrer-policy"] == "no-referrer"
    for path in ("/index.html", "/nope.js", "/healthz", "/?websocket=ws://x"):  # every response
        assert "frame-ancestors 'none'" in _get(port, path)[1]["content-security-policy"]


@pytest.mark.parametrize("query", ["websocket=ws://127.0.0.1:1", "playbackPath=http://evil/r",
                                   "%77ebsocket=ws://127.0.0.1:1",
                                   "websocket=ws://a&websocket=ws://b"])
def test_a_link_that_names_another_server_is_stripped(explorer, query):
    st, h, _ = _get(explorer.port, f"/?preset=bending-bent&f_t=3&{query}&reading=x")
    assert st == 303
    assert h["location"] == "/?preset=bending-bent&f_t=3&reading=x"  # the scenario stays
    st, h, _ = _get(explorer.port, f"/?{query}")
    assert (st, h["location"]) == (303, "/")
    assert _get(explorer.port, "/?preset=bending-bent&f_t=3")[0] == 200  # others are served


# --- 2. the sample budget --------------------------------------------------------------------
def test_the_sample_budget_reaches_every_session(monkeypatch):
    """``serve --max-samples`` -> ``Explorer(max_samples=)`` -> ``Session(max_samples=)``."""
    from scalejam_app import server

    made: list[dict] = []

    class Recording(server.Session):
        def __init__(self, *a, max_samples=None, **kw):
            made.append({"max_samples": max_samples})
            super().__init__(*a, **kw)

    monkeypatch.setattr(server, "Session", Recording)
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, max_samples=12_345)
    try:
        c = ViserTestClient(ex.port)
        c.wait_ready()
        c.close()
    finally:
        ex.stop()
    assert made == [{"max_samples": 12_345}]
    assert Explorer.__init__.__kwdefaults__["max_samples"] == server.DEFAULT_MAX_SAMPLES


def base_params() -> dict:
    """The tension preset's parameter file, as a dict."""
    return json.loads(dumps(Scenario.from_preset("tension")))


def _params(cycles: int, steps: int, pad: int = 0) -> bytes:
    doc = base_params()
    doc["protocol"]["cycles"], doc["protocol"]["steps_per_cycle"] = cycles, steps
    return (json.dumps(doc, indent=1) + " " * pad).encode()


def _session_takes_max_samples() -> bool:
    import inspect

    from scalejam_app.session import Session

    return "max_samples" in inspect.signature(Session).parameters


@pytest.mark.xfail(not _session_takes_max_samples(), strict=True,
                   reason="Session(max_samples=) is the integrator's (issue item 2)")
def test_an_upload_over_the_sample_budget_is_refused():
    """A small file that asks for more samples than the budget is refused with a message
    naming cycles, steps and the budget; the last good result stays."""
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, max_samples=50_000)
    c = ViserTestClient(ex.port)
    try:
        h = c.wait_ready()
        before = c.plot_json(h)
        send_upload(c, _params(cycles=10, steps=10_000))  # 100,001 samples
        assert c.wait_for(lambda: any(m.get("type") == "NotificationShowMessage"
                                      and "50000" in json.dumps(m).replace(",", "")
                                      for _, m in c.received), 60)
        note = next(json.dumps(m) for _, m in c.received if m.get("type") == "NotificationShowMessage")
        assert "cycles" in note and "steps" in note
        assert _round_trip(c, h, 4.0)
        assert before != c.plot_json(h)  # (the round trip moved it; the upload did not)
        session = next(iter(ex.sessions.values()))
        assert session.state.protocol.n_samples <= 50_000
    finally:
        c.close()
        ex.stop()


# --- 3. uploads: bytes counted as they arrive --------------------------------------------------
def test_an_upload_larger_than_declared_drops_the_connection(explorer, pair):
    attacker, honest, h = pair
    send_upload(attacker, b"x" * 100, declared=100, parts=[b"{" * 100, b"}" * 300_000])
    assert attacker.wait_for(lambda: False, 60) is False and attacker.closed
    assert attacker.ws.close_code == 1009
    assert explorer.policy.counts["refused: upload over its size"] == 1
    assert _round_trip(honest, h, 5.0)
    assert wait_until(lambda: len(explorer.sessions) == 1)
    for gui in [explorer.server.gui] + [s._gui for s in explorer.sessions.values()]:
        assert not gui._current_file_upload_states  # nothing of it is kept


def test_one_upload_at_a_time_per_session(explorer, pair):
    attacker, honest, h = pair
    up = attacker.find("Load parameters (JSON)")
    for i in range(50):  # 50 uploads declared at once, none finished
        attacker.send(vm.FileTransferStartUpload(
            source_component_uuid=up, transfer_uuid=f"t{i}", filename="p.json",
            mime_type="application/json", part_count=2, size_bytes=1000))
    assert _round_trip(attacker, attacker.plots()[0], 6.0)  # handled after the 50 starts
    session = explorer.sessions[min(explorer.sessions)]
    assert list(session._gui._current_file_upload_states) == ["t0"]
    assert explorer.policy.counts["refused: upload in flight"] == 49
    assert _round_trip(honest, h, 5.0)


def test_the_largest_honest_upload_still_goes_through(explorer):
    """A 1 MiB parameter file (two 512 KiB parts: the largest honest frames) is applied."""
    c = ViserTestClient(explorer.port)
    try:
        h = c.wait_ready()
        doc = base_params()
        doc["parameters"]["f_t"] = 4.5  # [N] (files hold --set units): shows in the plot
        data = json.dumps(doc).encode()
        data = data + b" " * (limits.MAX_UPLOAD_BYTES - len(data))
        frame = msgspec.msgpack.encode(vm.FileTransferPart(
            source_component_uuid="x" * 36, transfer_uuid="y" * 36, part_index=0,
            content=data[:gate.UPLOAD_PART_BYTES]).as_serializable_dict())
        assert len(frame) < gate.MAX_FRAME_BYTES  # measured: the frame the client sends
        send_upload(c, data)
        assert c.wait_for(lambda: '"jammed (4.5 N)"' in c.plot_json(h), 60)
        assert not c.closed
    finally:
        c.close()


# --- 4. client messages other than value updates are dropped --------------------------------------
def test_a_form_dirty_message_is_never_rebroadcast_or_kept(explorer, pair):
    attacker, honest, h = pair
    ha = attacker.plots()[0]
    big = "x" * 100_000
    attacker.send(vm.GuiFormDirtyMessage(uuid=big))
    for kind in (vm.GuiFormSubmitMessage(uuid="f"), vm.CommandTriggerMessage(uuid="c"),
                 vm.GuiButtonHoldMessage(uuid="b", frequency=10.0)):
        attacker.send(kind)
    assert _round_trip(attacker, ha, 6.0)  # all of them were handled before this
    late = ViserTestClient(explorer.port)  # a tab opened later replays what the server kept
    try:
        assert late.wait_for(lambda: any(m.get("type") == "ReplayDoneMessage"
                                         for _, m in late.received), 60)
        late.wait_ready()
        assert _round_trip(honest, h, 5.0)
        for c in (late, honest):
            types = {m.get("type") for _, m in c.received}
            assert not types & {"GuiFormDirtyMessage", "GuiFormSubmitMessage"}
        counts = explorer.policy.counts
        assert counts["dropped: GuiFormDirtyMessage"] == 1
        assert counts["dropped: GuiFormSubmitMessage"] == 1
    finally:
        late.close()


# --- 5. frames over the size limit close the connection ----------------------------------------
def test_a_frame_over_max_size_closes_only_that_connection(explorer, pair):
    attacker, honest, h = pair
    # a well-formed message (a huge text value): viser's 50 MB limit would have decoded it
    frame = msgspec.msgpack.encode(vm.GuiUpdateMessage(
        _ft(attacker), {"value": "9" * (gate.MAX_FRAME_BYTES + 1)}
    ).as_serializable_dict())
    try:
        attacker.send_raw(frame)
    except websockets.exceptions.ConnectionClosed:
        pass
    assert attacker.wait_for(lambda: False, 60) is False and attacker.closed
    assert attacker.ws.close_code == 1009  # message too big, refused from its header
    assert _round_trip(honest, h, 5.0)
    assert explorer.policy.counts["closed: frame over max_size"] == 1


def test_deeply_nested_frames_close_the_connection(explorer, pair):
    attacker, honest, h = pair
    attacker.send_raw(b"\x82\xa4type\xb0GuiUpdateMessage\xa1x" + b"\x91" * 400_000 + b"\xc0")
    assert attacker.wait_for(lambda: False, 60) is False and attacker.closed
    assert attacker.ws.close_code == 1007
    assert _round_trip(honest, h, 5.0)


# --- 6. one session cannot starve the others ------------------------------------------------
def test_a_click_flood_holds_one_pool_slot_while_others_are_served(explorer, pair, monkeypatch):
    """Every export the attacker starts is held until the end: the flood must neither queue
    in viser's shared pool nor keep the honest tab's slider from being served."""
    attacker, honest, h = pair
    release, started = threading.Event(), threading.Event()
    exports: list[str] = []

    def held_download(name, data, *args, **kwargs):
        exports.append(name)
        started.set()
        release.wait(120)

    clients = explorer.server.get_clients()
    monkeypatch.setattr(clients[min(clients)], "send_file_download", held_download)
    button = attacker.find("Download plots (HTML, offline)")
    try:
        for _ in range(2000):
            attacker.set_value(button, True)
        assert started.wait(60)
        for k in range(5):  # the honest tab is served while the attacker's export is held
            assert _round_trip(honest, h, 2.0 + k)
        assert len(exports) == 1
    finally:
        release.set()
    assert wait_until(lambda: explorer.policy.counts["coalesced"] >= 1000)
    gates = [g for g in _gates(explorer)]
    assert max(g.max_in_flight_seen for g in gates) <= gate.MAX_IN_FLIGHT
    ha = attacker.plots()[0]
    assert _round_trip(attacker, ha, 6.0)  # the flood is over: the attacker's tab works
    assert len(exports) <= 2  # the one held, and at most the last click held back


def test_a_flood_of_values_coalesces_and_the_last_one_wins(explorer, pair):
    attacker, honest, h = pair
    ha = attacker.plots()[0]
    slider = _ft(attacker)
    values = [round(1.0 + 0.001 * i, 3) for i in range(3000)]
    for v in values:
        attacker.set_value(slider, v)
    assert _round_trip(honest, h, 5.0)
    last = values[-1]
    assert attacker.wait_for(lambda: f'"jammed ({last:g} N)"' in attacker.plot_json(ha), 60)
    session = explorer.sessions[min(explorer.sessions)]
    assert session.state.design.load.f_t == pytest.approx(last)
    assert max(g.max_in_flight_seen for g in _gates(explorer)) <= gate.MAX_IN_FLIGHT


def _gates(explorer: Explorer) -> list[gate.ConnectionGate]:
    return [c._scalejam_gate for c in list(explorer.policy._connections)]


# --- 7. the token is not a cookie --------------------------------------------------------------
def test_the_token_is_in_the_path_and_never_in_a_cookie():
    token = Explorer.new_token()
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, token=token)
    try:
        assert ex.url == f"http://127.0.0.1:{ex.port}/t/{token}/"
        st, h, _ = _get(ex.port, f"/t/{token}/")
        assert st == 200 and "set-cookie" not in h
        st, h, _ = _get(ex.port, f"/?token={token}&preset=bending-bent")  # old links still work
        assert (st, h["location"]) == (303, f"/t/{token}/?preset=bending-bent")
        assert "set-cookie" not in h
        assert _get(ex.port, f"/t/{token}")[1]["location"] == f"/t/{token}/"
        # a cookie (which a neighbouring port's service could also read, or set) is no token
        assert _get(ex.port, "/", {"Cookie": f"scalejam_token={token}"})[0] == 403
        assert _ws_status(ex.port, "/", {"Cookie": f"scalejam_token={token}"}) == 403
        assert _ws_status(ex.port, f"/t/{token}") == 101  # the page's websocket
        assert _get(ex.port, "/t/wrong/")[0] == 403
        assert status(ex.port, token) == "ok sessions=0"
        assert _get(ex.port, "/status")[0] == 403
    finally:
        ex.stop()


# --- 8. tokens: files, the environment, bad values ------------------------------------------------
def _cli(*args: str, env: dict[str, str] | None = None, timeout: float = 60
         ) -> subprocess.CompletedProcess:
    e = {k: v for k, v in os.environ.items() if k != "SCALEJAM_TOKEN"}
    return subprocess.run([sys.executable, "-m", "scalejam_app.cli", "serve", "--port", "0",
                           "--fast-render", *args], capture_output=True, text=True,
                          env={**e, **(env or {})}, timeout=timeout, check=False)


@pytest.mark.parametrize(("args", "env", "needle"), [
    (["--token", ""], None, "scalejam: error: --token: the token is empty"),
    ([], {"SCALEJAM_TOKEN": ""}, "scalejam: error: SCALEJAM_TOKEN is set but empty"),
    (["--token", "caf\u00e9-token"], None, "scalejam: error: --token: the token may hold only"),
    ([], {"SCALEJAM_TOKEN": "a b"}, "scalejam: error: SCALEJAM_TOKEN: the token may hold"),
    (["--token-file", "/nonexistent/tok"], None, "scalejam: error: --token-file /nonexistent/tok"),
    (["--token", "abc", "--token-file", "/etc/hostname"], None, "not both"),
    (["--max-sessions", "0"], None, "scalejam: error: --max-sessions 0: must be at least 1"),
    (["--max-samples", "1"], None, "scalejam: error: --max-samples 1: must be at least 2"),
    (["--allow-host", "http://evil:80"], None, "scalejam: error: --allow-host"),
])
def test_bad_tokens_and_limits_are_one_line_errors(args, env, needle):
    r = _cli(*args, env=env)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_token_file_is_read_and_a_command_line_token_warned_about(tmp_path):
    f = tmp_path / "token"
    f.write_text("from-a-file_123\n")
    f.chmod(0o600)
    proc = subprocess.Popen([sys.executable, "-m", "scalejam_app.cli", "serve", "--port", "0",
                             "--fast-render", "--token-file", str(f)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = read_url(proc)
        assert url.endswith("/t/from-a-file_123/")
        port = int(url.split("/")[2].rsplit(":", 1)[1])
        assert _get(port, "/")[0] == 403 and _get(port, "/t/from-a-file_123/")[0] == 200
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=30)
    assert "WARNING" not in err
    proc = subprocess.Popen([sys.executable, "-m", "scalejam_app.cli", "serve", "--port", "0",
                             "--fast-render", "--token", "on-the-command-line"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        read_url(proc)
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=30)
    assert "WARNING: --token on the command line is visible" in err


@pytest.mark.parametrize("raw_path", [b"/t/caf\xc3\xa9/", b"/t/\xff\xfe/", b"/?token=\xff",
                                      b"/t/%ff%00/"])
def test_a_non_ascii_token_at_the_handshake_is_403_not_500(raw_path):
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, token="right-token")
    try:
        for upgrade in (b"", b"Upgrade: websocket\r\nConnection: Upgrade\r\n"
                             b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                             b"Sec-WebSocket-Version: 13\r\n"):
            out = _raw_request(ex.port, b"GET " + raw_path + b" HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                               + upgrade + b"\r\n")
            assert out.startswith(b"HTTP/1.1 403"), out[:80]
        out = _raw_request(ex.port, b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                           b"Authorization: Bearer \xff\xfe\r\n\r\n")
        assert out.startswith(b"HTTP/1.1 403"), out[:80]
    finally:
        ex.stop()


# --- 9. DNS rebinding: the Host must be one the server serves ---------------------------------
def test_a_host_the_server_does_not_serve_is_refused(explorer):
    port = explorer.port
    for host in ("evil.test", f"evil.test:{port}", "127.0.0.1.evil.test", "localhost.evil",
                 "", "[::1", "a b"):
        assert _get(port, "/", {"Host": host})[0] in (403, 400), host
        assert _ws_status(port, "/", {"Host": host, "Origin": f"http://{host}"}) in (403, 400)
    assert _get(port, "/", {"Host": f"localhost:{port}"})[0] == 200
    assert _get(port, "/", {"Host": f"127.0.0.1:{port}"})[0] == 200
    assert _ws_status(port, "/", {"Host": f"127.0.0.1:{port}",
                                  "Origin": f"http://127.0.0.1:{port}"}) == 101
    assert explorer.policy.counts["refused: host"] >= 14


def test_allow_host_names_and_ip_literals_on_a_wildcard_bind():
    ex = Explorer(host="0.0.0.0", port=0, fast_render=True, allowed_hosts=("lab.example",))
    try:
        for host in ("lab.example", "LAB.example:8080", "10.1.2.3:80", "[::1]:1", "localhost"):
            assert _get(ex.port, "/", {"Host": host})[0] == 200, host
        assert _get(ex.port, "/", {"Host": "evil.test"})[0] == 403
    finally:
        ex.stop()


# --- 10. sessions and connections are limited; idle readers are closed ----------------------------
def test_the_tab_over_the_session_limit_gets_a_clear_page():
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, max_sessions=2)
    a = b = c = None
    try:
        a, b = ViserTestClient(ex.port), ViserTestClient(ex.port)
        a.wait_ready()
        b.wait_ready()
        st, h, body = _get(ex.port, "/")
        assert st == 503 and h["content-type"].startswith("text/html")
        assert b"The explorer is full" in body and b"2 sessions" in body
        assert b"<script" not in body
        assert _ws_status(ex.port) == 503
        a.close()
        assert wait_until(lambda: ex.policy.live_connections() == 1)
        c = ViserTestClient(ex.port)  # a place came free
        c.wait_ready()
        assert _get(ex.port, "/")[0] == 503
    finally:
        for x in (a, b, c):
            if x is not None:
                x.close()
        ex.stop()


@pytest.mark.parametrize("how", ["no pong", "output backs up"])
def test_a_client_that_stops_reading_is_closed(how):
    """A client that never reads: with keepalive it misses its pong; without, once output to
    it backs up (its socket buffer made small here, as on a slow network) the watchdog closes
    it. Either way its session ends and the honest client is still served."""
    pings = {"ping_interval": 1.0, "ping_timeout": 1.0} if how == "no pong" else {
        "ping_interval": None}
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, stall_seconds=1.0, **pings)
    honest = ViserTestClient(ex.port)
    s = socket.socket()
    try:
        h = honest.wait_ready()
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # a tiny window, never read
        s.connect(("127.0.0.1", ex.port))
        key = base64.b64encode(os.urandom(16)).decode()
        s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{ex.port}\r\nUpgrade: websocket\r\n"
                   f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                   f"Sec-WebSocket-Version: 13\r\n"
                   f"Sec-WebSocket-Protocol: viser-v{viser.__version__}\r\n\r\n").encode())
        camera = msgspec.msgpack.encode(vm.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, -0.17, 0.07), fov=1.0, near=0.01,
            far=100.0, image_height=720, image_width=1280, look_at=(0.0, 0.0, 0.02),
            up_direction=(0.0, 0.0, 1.0)).as_serializable_dict())
        mask = os.urandom(4)
        payload = bytes(b ^ mask[i % 4] for i, b in enumerate(camera))
        s.sendall(bytes([0x82, 0x80 | 126]) + len(camera).to_bytes(2, "big") + mask + payload)
        assert wait_until(lambda: len(ex.sessions) == 2, 60)  # its session was made...
        if how == "output backs up":
            live = ex.server._websock_server._live_connections  # viser's, by client id
            stuck = [c for c in list(live.values()) if c.remote_address[1] == s.getsockname()[1]]
            assert len(stuck) == 1
            stuck[0].transport.get_extra_info("socket").setsockopt(
                socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
            clients = ex.server.get_clients()
            mine = clients[max(clients)]  # (the honest client connected first)
            for _ in range(20):  # output to it until it backs up (the kernel takes some first)
                for _ in range(10):  # (incompressible: viser zstd-compresses what it sends)
                    mine.gui.add_markdown(base64.b64encode(os.urandom(75_000)).decode())
                if wait_until(lambda: stuck[0].paused or stuck[0].state is State.CLOSED, 2):
                    break
        assert wait_until(lambda: len(ex.sessions) == 1, 120)  # ... and ended with it
        assert ex.policy.counts["closed: stopped reading"] == 1
        assert _round_trip(honest, h, 5.0)
    finally:
        s.close()
        honest.close()
        ex.stop()


# --- 11. /healthz tells nothing -------------------------------------------------------------
def test_healthz_tells_no_session_count(explorer, pair):
    st, _, body = _get(explorer.port, "/healthz")
    assert (st, body) == (200, b"ok\n")
    assert status(explorer.port) == "ok sessions=2"  # no token: the page is open anyway
