"""Hardening part 3 (issue 18): every computation a tab asks for priced against one budget,
uploads under the presenter lock, the pin cache bounded, user strings escaped, embedded JSON
safe, shared-mode scripts not replayed, fits capped, studies and fits counted per client. Each
test fails on the code before it."""

from __future__ import annotations

import asyncio
import json
import re
import socket
import threading
from collections import Counter
from types import SimpleNamespace

import msgspec
import numpy as np
import pytest
import viser
import viser._messages as vm
from harness import hysteresis, open_tab, presenting, send_upload, settle, upload, widget
from scalejam_app import compute as compute_module
from scalejam_app.compute import MapSpec, Request, RobustSpec, Stopped, compute
from scalejam_app.page import Hello, RecordingPage, SharedPage
from scalejam_app.report import Review, build_review
from scalejam_app.security import StudySlots, TabWork
from scalejam_app.security.gate import ConnectionGate
from scalejam_app.server import Explorer
from scalejam_app.tables import plain
from serverproc import wait_until
from viser_client import ViserTestClient

from scalejam_core import simulate
from scalejam_core.paramfile import Pin, dumps
from scalejam_core.scenario import Scenario

HOSTILE = ('<img src=x onerror=alert(1)>', '<a href="//evil.test">x</a>', "<script>1</script>",
           "[link](//evil.test)")


def _notes(page: RecordingPage, title: str) -> list[str]:
    return [body for _, t, body in page.notes if t == title]


# --- 18.1: one per-tab budget of samples x designs ------------------------------------------
def test_a_band_over_the_tabs_budget_is_refused_with_the_reason(viser_server):
    page = RecordingPage()
    s = open_tab(viser_server, page, budget=1_000_000)
    try:
        widget(s, "robust_on").value = True  # 256 designs at the run's 8,000 steps: 2 million
        settle(s)
        assert s.latest is not None and s.latest.robust is None  # the run itself stands
        why = _notes(page, "Study not computed")[-1]
        assert "samples x designs" in why and "band 2,048,256" in why and "1,000,000" in why
    finally:
        s.close()


def test_a_link_with_long_cycles_cannot_set_a_victim_up_for_the_band(viser_server):
    page = RecordingPage(hello_reply=Hello(query="preset=tension&cycles=39&steps=5000"))
    s = open_tab(viser_server, page)
    try:
        assert s.state.protocol.n_samples == 195_001  # one run is within the per-run budget
        widget(s, "robust_on").value = True  # but 256 of them are not
        settle(s)
        assert s.latest.robust is None
        assert "budget per tab is 4,000,000" in _notes(page, "Study not computed")[-1]
    finally:
        s.close()


def test_work_for_a_closed_tab_stops():
    with pytest.raises(Stopped):
        compute(Request(Scenario.from_preset("tension").with_steps(200),
                        robust=RobustSpec(0.2)), stopped=lambda: True)


# --- 18.3: the pin cache holds only what current pins need ----------------------------------
def test_the_pin_cache_keeps_only_the_current_pins():
    base = Scenario.from_preset("tension").with_steps(200)
    cache: dict = {}
    for i in range(5):  # pin, change a value, unpin
        pin = Pin("A", base.with_values({"f_t": 2.0 + i}))
        compute(Request(base, (pin,)), pin_cache=cache)
        assert list(cache) == [pin.scenario.digest()]
        compute(Request(base), pin_cache=cache)
        assert cache == {}


# --- 18.2 and 18.4: uploads obey the presenter lock; user strings are escaped --------------
def _hostile_file() -> bytes:
    s = Scenario.from_preset("tension")
    return dumps(s, tuple(Pin(n, s.with_values({"f_t": 2.0 + i})) for i, n in enumerate(HOSTILE)))


def test_pin_names_are_escaped_in_tables_and_plot_legends(viser_server):
    page = RecordingPage()
    s = open_tab(viser_server, page)
    try:
        upload(s, "pins.json", _hostile_file())
        settle(s)
        assert [p.name for p in s.pins] == list(HOSTILE)
        table = widget(s, "compare").content
        names = [t["name"] for t in hysteresis(s)["data"]]
        for text in (table, *names):
            assert "<img" not in text and "<a " not in text and "<script" not in text
            assert "](//evil" not in text  # no markdown link either
        assert plain(HOSTILE[0]) in table and any(plain(HOSTILE[1]) in n for n in names)
    finally:
        s.close()


def test_a_measurement_file_name_is_escaped(viser_server):
    page = RecordingPage()
    s = open_tab(viser_server, page)
    try:
        upload(s, "<img src=x onerror=alert(1)>.csv", _measured_csv(s.state, 1), measurement=True)
        note = widget(s, "measure_note").content
        assert "curve(s)" in note and "<img" not in note
    finally:
        s.close()


def test_a_viewer_who_does_not_present_cannot_upload_a_parameter_file():
    with presenting() as (ex, _, b):
        send_upload(b, _hostile_file())  # b watches: refused, told so
        assert b.wait_for(lambda: any(m.get("type") == "NotificationShowMessage"
                                      and m["props"]["title"] == "Controls locked"
                                      for _, m in b.received), 30)
        assert ex.shared_session is not None and ex.shared_session.pins == []


# --- 18.5: embedded JSON escapes every < ----------------------------------------------------
def test_a_pin_named_like_a_comment_does_not_break_the_review():
    s = Scenario.from_preset("tension").with_steps(200)
    cmp = s.run()
    text = build_review(Review(s, cmp, ((Pin("<!--<script>", s), cmp),)))
    assert "<!--<script>" not in text
    blocks = re.findall(r"<script[^>]*>(.*?)</script>", text, flags=re.S)
    assert blocks and all("<!--" not in b for b in blocks)
    assert "--params scalejam-tension.json" in text  # 18.9: the CLI line reproduces the pins


# --- 18.6: presenter-mode scripts are replaced, not accumulated -----------------------------
def test_shared_mode_keeps_only_the_latest_query_and_title_for_new_viewers(viser_server):
    page = SharedPage(viser_server)
    buffer = viser_server.gui._websock_interface._broadcast_buffer
    before = len(buffer.message_from_id)
    for i in range(50):
        page.call("setQuery", f"preset=tension&f_t={i + 1}")
        page.call("setTitle", f"scalejam: {i}")
    kept = [m for m in list(buffer.message_from_id.values())[before:]
            if type(m).__name__ == "RunJavascriptMessage"]
    assert len(kept) == 2 and "f_t=50" in kept[0].source + kept[1].source


# --- 18.8: fits are capped for the explorer -------------------------------------------------
def _measured_csv(scenario: Scenario, curves: int) -> bytes:
    r = simulate(scenario.design, scenario.with_steps(200).protocol)
    idx = np.linspace(0, r.t.size - 1, 12).astype(int)
    rows = ["curve,displacement_m,force_N"]
    for c in range(curves):
        rows += [f"c{c},{r.displacement[i]:.6g},{r.force[i]:.6g}" for i in idx]
    return ("\n".join(rows) + "\n").encode()


def test_a_fit_over_the_explorers_caps_is_refused(viser_server):
    page = RecordingPage()
    s = open_tab(viser_server, page)
    try:
        upload(s, "many.csv", _measured_csv(s.state, 17), measurement=True)
        assert not widget(s, "fit").disabled
        s.studies.start_fit()
        why = _notes(page, "Fit refused")[-1]
        assert "17 curves" in why and "at most 16" in why and not s.studies.fitting
    finally:
        s.close()


def test_the_review_json_still_parses():
    s = Scenario.from_preset("tension").with_steps(200)
    text = build_review(Review(s, s.run(), ()))
    m = re.search(r'<script type="application/json"[^>]*>(.*?)</script>', text, flags=re.S)
    assert m is not None and json.loads(m.group(1))["scenario"] == s.to_dict()


# --- 18.7: a tab's studies hold one of the server's study slots -----------------------------
class _Slots:
    """A stand-in for the server's semaphore that records how it is held."""

    def __init__(self) -> None:
        self.entered = self.held = 0

    def __enter__(self) -> None:
        self.entered += 1
        self.held += 1

    def __exit__(self, *exc: object) -> None:
        self.held -= 1


def test_studies_hold_a_slot_while_they_run_and_runs_need_none():
    slots = _Slots()
    base = Scenario.from_preset("tension").with_steps(200)
    compute(Request(base), study_slots=slots)
    assert slots.entered == 0  # a plain run takes no slot
    c = compute(Request(base, map_spec=MapSpec("alpha", "f_t", "ratio_peak_force", n=3),
                        robust=RobustSpec(0.1)), study_slots=slots)
    assert c.map is not None and c.robust is not None
    assert slots.entered == 1 and slots.held == 0  # held for the studies, then given back


# --- 18.9: with a token, clients without it never take a session's place --------------------
def _upgrade(port: int, path: str) -> tuple[socket.socket, int]:
    """A websocket upgrade request on a socket left open: the socket and the reply's status."""
    s = socket.create_connection(("127.0.0.1", port), timeout=30)
    s.sendall(f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
              "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
              f"Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: viser-v{viser.__version__}"
              "\r\n\r\n".encode())
    head = b""
    while b"\r\n" not in head:
        chunk = s.recv(4096)
        if not chunk:
            break
        head += chunk
    return s, int(head.split(b" ", 2)[1])


def test_a_tokenless_flood_does_not_lock_a_token_holder_out():
    # catches a connection counted against --max-sessions before its token is checked (and a
    # full server that answers a tokenless client 503, telling it how busy it is, not 403)
    token = Explorer.new_token()
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, token=token, max_sessions=1)
    held: list[socket.socket] = []
    holder = None
    try:
        for _ in range(24):  # more than the default cap of 16, held open
            held.append(socket.create_connection(("127.0.0.1", ex.port), timeout=30))  # silent
            s, code = _upgrade(ex.port, "/")
            held.append(s)
            assert code == 403
        assert ex.policy.counts["refused: token"] == 24 and ex.policy.live_connections() == 0
        holder = ViserTestClient(ex.port, token=token)
        holder.wait_ready()
        s, code = _upgrade(ex.port, "/t/wrong-token")
        held.append(s)
        assert code == 403  # still refused for its token, not for the full server
        s, code = _upgrade(ex.port, f"/t/{token}")
        held.append(s)
        assert code == 503  # the one session is the token holder's
    finally:
        for s in held:
            s.close()
        if holder is not None:
            holder.close()
        ex.stop()


# --- 18.7 and 18.8: studies and fits count against their client's share ---------------------
def _update(uuid: str) -> bytes:
    return msgspec.msgpack.encode(vm.GuiUpdateMessage(uuid, {"value": 1.0})
                                  .as_serializable_dict())


def test_a_client_with_a_study_in_flight_has_one_callback_at_a_time():
    # catches work that is not counted in the gate: four controls would all be dispatched
    loop = asyncio.new_event_loop()
    policy = SimpleNamespace(counts=Counter(), allowed_messages=frozenset({"GuiUpdateMessage"}),
                             max_in_flight=4, stall_seconds=10.0)
    g = ConnectionGate(policy)
    dispatched: list[str] = []

    def handle(m: vm.GuiUpdateMessage) -> None:  # each update's pool callback stays in flight
        dispatched.append(m.uuid)
        g.submitted(("gui", m.uuid))

    try:
        g.start(handle, vm.Message, loop)
        g.registered = True
        g.begin_work()  # from the tab's runner thread: posted to the loop
        loop.run_until_complete(asyncio.sleep(0))
        for k in range(4):
            g.admit(_update(f"u{k}"))
        loop.run_until_complete(asyncio.sleep(0))
        assert dispatched == ["u0"] and set(g.pending) == {("gui", f"u{k}") for k in (1, 2, 3)}
        assert g.max_working_seen == 1
        g.end_work()  # the study is done: the updates held back go on, none lost
        loop.run_until_complete(asyncio.sleep(0))
        assert dispatched == ["u0", "u1", "u2", "u3"] and not g.pending
    finally:
        loop.close()


def _hold_all(slots: threading.BoundedSemaphore) -> int:
    held = 0
    while slots.acquire(blocking=False):
        held += 1
    return held


def _attacker_session(explorer: Explorer):
    return explorer.sessions[min(explorer.sessions)]  # the pair's attacker connected first


def test_studies_count_against_their_client_and_coalesce(explorer, pair, monkeypatch):
    attacker, honest, h = pair
    calls: list[float] = []
    real = compute_module.design_map

    def counted(state, *args, **kwargs):
        calls.append(state.design.load.f_t)
        return real(state, *args, **kwargs)

    monkeypatch.setattr(compute_module, "design_map", counted)
    s = _attacker_session(explorer)
    work = s.study_slots
    assert isinstance(work, TabWork) and work.gate is not None
    held = _hold_all(explorer.study_slots)  # every study waits for a slot
    try:
        attacker.set_value(attacker.find("show the design map"), True)
        assert wait_until(lambda: work.gate.working == 1 and explorer.study_slots.waiting == 1)
        for k in range(5):  # the honest tab's runs need no slot
            assert _round_trip_ft(honest, h, 2.0 + k)
        f_t = attacker.find("wire tension f_t [N]")
        values = [round(3.0 + 0.01 * i, 2) for i in range(30)]
        for v in values:
            attacker.set_value(f_t, v)
        assert wait_until(lambda: s.state.design.load.f_t == pytest.approx(values[-1]))
        assert calls == []
    finally:
        for _ in range(held):
            explorer.study_slots.release()
    assert wait_until(lambda: s.latest is not None and s.latest.map is not None
                      and s.latest.map.current[1] == pytest.approx(values[-1]))
    assert len(calls) == 2 and calls[1] == pytest.approx(values[-1])  # the waiting one, the last
    assert wait_until(lambda: work.gate.working == 0)
    assert work.gate.max_working_seen <= 1


def test_a_fit_counts_against_its_client(explorer, pair):
    attacker, honest, h = pair
    s = _attacker_session(explorer)
    send_upload(attacker, _measured_csv(s.state, 1), name="m.csv",
                button="Upload measurement (CSV)")
    fit = attacker.find("Fit")
    assert attacker.wait_for(lambda: attacker.gui[fit]["props"].get("disabled") is False, 60)
    held = _hold_all(explorer.study_slots)
    try:
        attacker.set_value(fit, True)
        assert wait_until(lambda: s.studies.fitting and s.study_slots.gate.working == 1)
        assert _round_trip_ft(honest, h, 4.0)
    finally:
        for _ in range(held):
            explorer.study_slots.release()
    assert attacker.wait_for(lambda: any(m.get("type") == "NotificationShowMessage"
                                         and m["props"]["title"] == "Fit done"
                                         for _, m in attacker.received), 120)
    assert wait_until(lambda: s.study_slots.gate.working == 0)


def test_a_tabs_studies_and_fit_never_hold_two_cores():
    slots = StudySlots(4)
    work = TabWork(slots)
    a_in, a_go, b_in = threading.Event(), threading.Event(), threading.Event()

    def hold(entered: threading.Event, go: threading.Event | None) -> None:
        with work:
            entered.set()
            if go is not None:
                go.wait(60)

    a = threading.Thread(target=hold, args=(a_in, a_go))
    b = threading.Thread(target=hold, args=(b_in, None))
    a.start()
    try:
        assert a_in.wait(60)
        b.start()
        assert wait_until(lambda: work.core.waiting == 1)  # the second waits for the tab's core
        assert not b_in.is_set() and slots._free == 3  # and takes no server slot meanwhile
    finally:
        a_go.set()
    assert b_in.wait(60)
    a.join(60)
    b.join(60)
    assert slots._free == 4


@pytest.mark.parametrize("same_tab", [False, True])
def test_a_long_fit_lets_a_waiting_study_go_first(same_tab):
    # catches a fit that keeps its core while a study waits (or slots that let it barge back)
    slots = StudySlots(1)
    fit = TabWork(slots)
    study = fit if same_tab else TabWork(slots)  # its own tab's map, or another tab's
    order: list[str] = []
    fit_in, paused = threading.Event(), threading.Event()

    def fitting() -> None:
        with fit:
            fit_in.set()
            paused.wait(60)
            fit.pause()  # between two evaluations
            order.append("fit resumed")

    def studying() -> None:
        with study:
            order.append("study ran")

    a = threading.Thread(target=fitting)
    b = threading.Thread(target=studying)
    a.start()
    assert fit_in.wait(60)
    b.start()
    waits = fit.core if same_tab else slots  # the study waits for the tab's core, or a slot
    assert wait_until(lambda: waits.waiting == 1)
    paused.set()
    a.join(60)
    b.join(60)
    assert order == ["study ran", "fit resumed"] and slots._free == 1


def _round_trip_ft(c: ViserTestClient, h: str, value: float) -> bool:
    c.set_value(c.find("wire tension f_t [N]"), value)
    return c.wait_for(lambda: f'"jammed ({value:g} N)"' in c.plot_json(h), 60)
