"""Hostile clients: fuzzed GUI updates, malformed frames, foreign origins, wrong tokens,
oversized uploads, a slow or failing session, load and churn (short versions; the long runs
are benchmarks/soak_app.py)."""

from __future__ import annotations

import http.client
import math
import os
import random
import re
import threading
import time

import msgspec
import numpy as np
import pytest
import viser._messages as vm
import websockets
from harness import widget
from scalejam_app.controls import FOLDERS
from scalejam_app.server import Explorer
from serverproc import served, status, wait_until
from viser_client import ViserTestClient

CI = bool(os.environ.get("CI"))


def _round_trip(c: ViserTestClient, h: str, value: float, timeout: float = 20.0) -> bool:
    c.set_value(c.find("wire tension f_t [N]"), value)
    return c.wait_for(lambda: f'"jammed ({value:g} N)"' in c.plot_json(h), timeout)


def _props(handle) -> tuple:
    # Props a client could try to set. The session itself changes some in answer to values it
    # accepts (a slider widens to a typed value, a button's label names the next pin, the load
    # case enables controls): those are not compared; the callbacks and fixed props are.
    keys = ("step", "hint")
    return (*(repr(getattr(handle, k, None)) for k in keys), len(handle._impl.update_cb),
            type(handle).__name__)


def _all_props(session) -> dict:
    time_slider = widget(session, "time")
    return {h._impl.uuid: _props(h) for h in session.widgets()
            if hasattr(h, "_impl") and h is not time_slider}


def test_fuzzed_gui_updates_change_only_values_and_never_reach_the_model_bad(explorer):
    attacker = ViserTestClient(explorer.port)
    honest = ViserTestClient(explorer.port)
    try:
        attacker.wait_ready()
        h = honest.wait_ready()
        session = explorer.sessions[min(explorer.sessions)]  # the attacker's own session
        # the time slider's max follows the result's sample count (automatic steps), which the
        # server sets; every other prop must stay exactly as built
        before = _all_props(session)
        submitted = []
        real_submit = session.runner.submit
        session.runner.submit = lambda st: (submitted.append(st), real_submit(st))[1]
        rng = random.Random(20261213)
        uuids = list(attacker.gui)
        weird = [math.nan, math.inf, -math.inf, 1e308, -1e308, "10", "", None, [], {}, [1, 2],
                 True, False, 2**63 - 1, -(2**63), -1, 0, 1e-300, "abc" * 100]
        props = ["value", "update_cb", "label", "min", "max", "disabled", "visible", "options",
                 "step", "_impl", "__class__", "hint", "order", "x" * 50]
        n = 10_000
        for i in range(n):
            uuid = rng.choice(uuids) if rng.random() < 0.9 else f"no-such-{i}"
            name = "value" if rng.random() < 0.5 else rng.choice(props)
            value = rng.choice(weird) if rng.random() < 0.6 else rng.uniform(-1e4, 1e4)
            extra = {rng.choice(props): rng.choice(weird)} if rng.random() < 0.2 else {}
            attacker.send(vm.GuiUpdateMessage(uuid, {name: value, **extra}))
        assert _round_trip(honest, h, 6.0, 60)  # honest clients keep being served
        assert session.runner.wait_idle(60)
        after = _all_props(session)
        assert after == before  # nothing but values changed
        for req in submitted:  # every state the model saw is finite and inside the controls
            st = req.scenario
            for names in FOLDERS.values():
                for name in names:
                    v = st.value(name)
                    assert math.isfinite(v) or (name == "r_0" and v == math.inf)
                    hd = widget(session, name)
                    if math.isfinite(v) and hasattr(hd, "min"):  # a slider, widened if typed
                        assert hd.min - 1e-9 <= v <= hd.max + 1e-9, (name, v)
        counts = explorer.guard.counts  # (repeated updates of one control are coalesced first)
        assert counts["refused: not a value"] >= 10 and counts["refused: bad value"] >= 10
        assert not attacker.closed
    finally:
        attacker.close()
        honest.close()


def test_a_disabled_control_cannot_be_changed(explorer):
    c = ViserTestClient(explorer.port)
    try:
        h = c.wait_ready()
        session = next(iter(explorer.sessions.values()))
        assert widget(session, "pressure").disabled  # tension: no module to pressurize
        c.set_value(c.find("chamber pressure p [kPa]"), 50.0)
        assert _round_trip(c, h, 4.0)  # handled in order: the refused update came first
        assert session.state.design.load.pressure == 0.0
        assert explorer.guard.counts["refused: disabled"] >= 1
    finally:
        c.close()


@pytest.mark.parametrize("kind", ["random", "truncated", "unknown-type", "oversized",
                                  "not-a-dict"])
def test_malformed_frames_close_only_the_senders_connection(explorer, kind):
    honest = ViserTestClient(explorer.port)
    bad = ViserTestClient(explorer.port)
    try:
        h = honest.wait_ready()
        bad.wait_ready()
        rng = np.random.default_rng(7)
        good = msgspec.msgpack.encode(vm.GuiUpdateMessage("x", {"value": 1.0})
                                      .as_serializable_dict())
        frame = {
            "random": rng.bytes(4096),
            "truncated": good[: len(good) // 2],
            "unknown-type": msgspec.msgpack.encode({"type": "NoSuchMessage", "a": 1}),
            "oversized": b"\x00" * (51 * 1024 * 1024),  # over viser's 50 MB frame limit
            "not-a-dict": msgspec.msgpack.encode([1, 2, 3]),
        }[kind]
        try:
            bad.send_raw(frame)
            for _ in range(50):  # whatever the server did, it must keep serving the others
                bad.send_raw(rng.bytes(64))
        except websockets.exceptions.ConnectionClosed:
            pass
        assert _round_trip(honest, h, 7.0, 30)
        assert not honest.closed
    finally:
        honest.close()
        bad.close()


def _handshake_status(port: int, headers: dict[str, str], path: str = "/") -> int:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.request("GET", path, headers={"Upgrade": "websocket", "Connection": "Upgrade",
                                           "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==",
                                           "Sec-WebSocket-Version": "13", **headers})
        return conn.getresponse().status
    finally:
        conn.close()


def test_foreign_origins_are_refused_unless_allowed(explorer):
    port = explorer.port
    statuses = [_handshake_status(port, {"Origin": f"http://evil{i}.example:80"})
                for i in range(100)]
    assert statuses == [403] * 100
    own = _handshake_status(port, {"Origin": f"http://127.0.0.1:{port}",
                                   "Host": f"127.0.0.1:{port}"})
    assert own == 101
    ex2 = Explorer(host="127.0.0.1", port=0, fast_render=True,
                   allowed_origins=("http://lab.example:3000",))
    try:
        assert _handshake_status(ex2.port, {"Origin": "http://lab.example:3000"}) == 101
        assert _handshake_status(ex2.port, {"Origin": "http://evil.example"}) == 403
    finally:
        ex2.stop()


def test_tokens_are_required_and_wrong_ones_refused():
    token = Explorer.new_token()
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, token=token)
    try:
        rng = random.Random(3)
        wrong = [token[:-1] + ("A" if token[-1] != "A" else "B")] + [
            "".join(rng.choice("abcdefXYZ0123-_") for _ in range(rng.randint(0, 40)))
            for _ in range(999)]
        accepted = sum(_handshake_status(ex.port, {}, f"/?token={w}") != 403 for w in wrong)
        assert accepted == 0
        assert _handshake_status(ex.port, {}) == 403  # no token at all
        assert _handshake_status(ex.port, {}, f"/?token={token}") == 101
        assert _handshake_status(ex.port, {"Authorization": f"Bearer {token}"}) == 101
        # no cookie scheme: a cookie is sent to every port of the host (issue: item 7)
        assert _handshake_status(ex.port, {"Cookie": f"scalejam_token={token}"}) == 403
        assert _handshake_status(ex.port, {}, f"/t/{token}") == 101  # what the page opens
        assert _handshake_status(ex.port, {}, f"/t/{token}x") == 403
        # the printed URL's path carries the token: the page sets no cookie
        conn = http.client.HTTPConnection("127.0.0.1", ex.port, timeout=10)
        conn.request("GET", f"/t/{token}/")
        r = conn.getresponse()
        assert r.status == 200 and r.getheader("Set-Cookie") is None
        conn.close()
        conn = http.client.HTTPConnection("127.0.0.1", ex.port, timeout=10)
        conn.request("GET", "/healthz")
        assert conn.getresponse().status == 200
        conn.close()
        c = ViserTestClient(ex.port, token=token)
        c.wait_ready()
        c.close()
        assert ex.url.endswith(f"/t/{token}/")
    finally:
        ex.stop()


def test_share_tunnel_only_with_the_flag(explorer):
    assert explorer.server.request_share_url() is None and explorer.share_requests == 1
    c = ViserTestClient(explorer.port)
    try:
        h = c.wait_ready()
        c.send(vm.ShareUrlRequest())
        assert _round_trip(c, h, 4.0)  # handled in order: the share request came first
        assert explorer.share_requests == 1  # dropped before viser saw it
        assert explorer.policy.counts["dropped: ShareUrlRequest"] == 1
    finally:
        c.close()


def test_uploads_over_the_cap_are_refused_before_buffering(explorer):
    c = ViserTestClient(explorer.port)
    try:
        h = c.wait_ready()
        up = c.find("Load parameters (JSON)")
        c.send(vm.FileTransferStartUpload(source_component_uuid=up, transfer_uuid="t1",
                                          filename="big.json", mime_type="application/json",
                                          part_count=3, size_bytes=5 << 20))
        assert _round_trip(c, h, 4.0)
        assert explorer.policy.counts["refused: upload size"] == 1
        gui = next(iter(explorer.sessions.values()))._gui
        assert "t1" not in gui._current_file_upload_states
    finally:
        c.close()


def test_a_slow_or_failing_session_never_blocks_another(explorer):
    """Session a's computation is held until b has had its result: b must not wait for it
    (ordering, not a time threshold; the timing figures are in benchmarks/soak_app.py)."""
    a, b = ViserTestClient(explorer.port), ViserTestClient(explorer.port)
    try:
        a.wait_ready()
        hb = b.wait_ready()
        slow = explorer.sessions[min(explorer.sessions)]
        real_fn = slow.runner._fn
        started, release = threading.Event(), threading.Event()

        def slow_fn(state):
            started.set()
            release.wait(120)
            raise RuntimeError("boom")

        slow.runner._fn = slow_fn
        a.set_value(a.find("wire tension f_t [N]"), 3.0)
        assert started.wait(60)  # a's computation is running, and stays held
        assert _round_trip(b, hb, 8.0, 60)  # b is served meanwhile
        assert not release.is_set()
        slow.runner._fn = real_fn
        release.set()
        assert slow.runner.wait_idle(60) and slow.runner.failed >= 1
    finally:
        a.close()
        b.close()


def connect(port: int, n_clients: int) -> tuple[list[ViserTestClient], list[str]]:
    clients = [ViserTestClient(port) for _ in range(n_clients)]
    return clients, [c.wait_ready() for c in clients]


def drive_load(clients: list[ViserTestClient], plots: list[str], seconds: float,
               hz: float = 5.0) -> tuple[list[float], list[BaseException], dict[int, float]]:
    """Each client changes its own session's wire tension at ``hz`` for ``seconds``."""
    n_clients = len(clients)
    times: list[float] = []
    errors: list[BaseException] = []
    last: dict[int, float] = {}

    def drive(k: int) -> None:
        c, h = clients[k], plots[k]
        slider = c.find("wire tension f_t [N]")
        end = time.monotonic() + seconds
        i = 0
        while time.monotonic() < end:
            v = round(1.0 + k + 0.01 * (i % 90 + 1), 2)
            t0 = time.perf_counter()
            c.set_value(slider, v)
            if not c.wait_for(lambda v=v: f'"jammed ({v:g} N)"' in c.plot_json(h), 60):
                shown = re.findall(r'"jammed \(([^)]*)\)"', c.plot_json(h))
                errors.append(TimeoutError(f"client {k} value {v}: {c.why_closed()}, "
                                           f"{(time.perf_counter() - t0):.1f} s, the plot "
                                           f"shows {shown}; told {c.notifications()[-3:]}"))
                return
            times.append(time.perf_counter() - t0)
            last[k] = v
            i += 1
            time.sleep(max(0.0, 1.0 / hz - (time.perf_counter() - t0)))

    threads = [threading.Thread(target=drive, args=(k,)) for k in range(n_clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return times, errors, last


def test_short_load_and_churn():
    """CI version of benchmarks/soak_app.py: 20 clients at 5 Hz, then connect churn, against
    a server in its own process (as a browser's tabs would be). Correctness only: every round
    trip ends on the model's result for its input and every session ends; the latency and
    memory figures are the soak's (they depend on how busy the machine is)."""
    with served("--max-sessions", "32") as (_proc, port):
        clients, plots = connect(port, 20)
        drive_load(clients, plots, 1.0)  # warm-up: first results, caches, buffers
        times, errors, last = drive_load(clients, plots, 6.0 if CI else 3.0)
        assert not errors, errors[:3]
        assert times and len(last) == len(clients)
        for k, c in enumerate(clients):  # what each client shows is the model for its input
            assert c.wait_for(lambda c=c, k=k: f'"jammed ({last[k]:g} N)"' in c.plot_json(plots[k]))
        for c in clients:
            c.close()
        for _ in range(200 if CI else 50):
            c = ViserTestClient(port)
            assert c.wait_for(lambda c=c: bool(c.gui), 60)
            c.close()
        assert wait_until(lambda: status(port) == "ok sessions=0", 60), status(port)
