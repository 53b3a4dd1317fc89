"""A tab's link on a busy machine (issue 16.2), in-process: its report is read however late,
it still applies, and the address bar is not rewritten before it was read."""

from __future__ import annotations

import json
import threading
from dataclasses import dataclass, field
from urllib.parse import parse_qsl

import pytest
from harness import widget
from scalejam_app.arm_model import arm_pins_query, parse_arm_pins, parse_arm_query
from scalejam_app.links import MAX_LINK_CHARS, parse_shared, shared_query
from scalejam_app.page import Hello, RecordingPage, TabPage
from scalejam_app.session import Session

from scalejam_core.paramfile import Pin
from scalejam_core.scenario import Scenario


@pytest.fixture
def server(viser_server):
    return viser_server  # tests/conftest.py's: 127.0.0.1, port 0, stopped after the test


@dataclass
class LatePage(RecordingPage):
    """A tab that answers only when the test says so (a tab on a loaded machine)."""

    answer: threading.Event = field(default_factory=threading.Event)

    def hello(self) -> Hello:
        self.answer.wait()
        return self.hello_reply


def test_a_late_report_still_applies_and_the_address_waits_for_it(server):
    page = LatePage(hello_reply=Hello(query="?preset=bending-bent&f_t=3", tab="t1"))
    s = Session(server.gui, server.scene, server.atomic, page, preset="tension")
    try:
        assert s.wait_ready(60)  # the preset, meanwhile
        assert s.state.preset == "tension" and s.latest is not None
        assert not [c for c in page.calls if c[0] == "setQuery"]  # the link is not destroyed
        page.answer.set()  # far later than any deadline the server had (15 s, then 60 s)
        for _ in range(1200):
            if s.latest is not None and s.latest.state.preset == "bending-bent":
                break
            threading.Event().wait(0.05)
        assert s.runner.wait_idle(60)
        assert s.state.preset == "bending-bent" and s.state.design.load.f_t == 3.0
        queries = [c[1][0] for c in page.calls if c[0] == "setQuery"]
        assert queries and all("f_t=3" in q for q in queries)
    finally:
        page.answer.set()
        s.close()


def test_an_edit_made_while_the_link_was_awaited_can_be_undone_to(server):
    page = LatePage(hello_reply=Hello(query="?f_t=3"))
    s = Session(server.gui, server.scene, server.atomic, page, preset="tension")
    try:
        assert s.wait_ready(60)
        widget(s, "f_t").value = 12.0
        assert s.runner.wait_idle(60) and s.state.design.load.f_t == 12.0
        page.answer.set()
        for _ in range(600):
            if s.state.design.load.f_t == 3.0:
                break
            threading.Event().wait(0.05)
        assert s.state.design.load.f_t == 3.0
        s.undo()
        assert s.state.design.load.f_t == 12.0
    finally:
        page.answer.set()
        s.close()


class _Storage:
    """viser's LocalStorageHandle as a busy tab answers it: timeouts, then the report."""

    def __init__(self, timeouts: int, text: str | None, gone: bool = False) -> None:
        self.timeouts, self.text, self.gone = timeouts, text, gone
        self.removed: list[str] = []

    def get_item(self, key: str, timeout: float | None = None) -> str | None:
        if self.timeouts > 0:
            self.timeouts -= 1
            raise TimeoutError("no answer yet")
        if self.gone:
            raise RuntimeError("the client disconnected")
        return self.text

    def remove_item(self, key: str) -> None:
        self.removed.append(key)


class _Client:
    def __init__(self, storage: _Storage) -> None:
        self.local_storage = storage


def _tab(storage: _Storage) -> TabPage:
    page = TabPage.__new__(TabPage)  # no page script: the storage is what is tested
    page.client = _Client(storage)  # type: ignore[assignment]
    page._run = lambda source: None  # type: ignore[method-assign]
    return page


def test_a_tab_page_keeps_asking_until_the_tab_answers():
    report = json.dumps({"query": "?f_t=3", "tab": "x", "origin": "http://127.0.0.1:1"})
    storage = _Storage(timeouts=5, text=report)  # 5 polls: 25 s on the real clock
    hello = _tab(storage).hello()
    assert hello is not None and hello.query == "?f_t=3" and hello.tab == "x"
    assert storage.removed  # the report does not stay in the browser


def test_a_tab_that_leaves_gives_no_report_not_the_defaults():
    assert _tab(_Storage(timeouts=2, text=None, gone=True)).hello() is None


def test_the_page_gets_ids_never_labels(server):
    page = RecordingPage()
    s = Session(server.gui, server.scene, server.atomic, page, preset="tension")
    try:
        ids = s.ids()
        assert ("ids", (ids,)) in page.calls
        uuid = widget(s, "mu_s")._impl.uuid
        assert ids["boxes"][uuid] == "number"
        assert ids["boxes"][widget(s, "pin_name")._impl.uuid] == "text"
        assert ids["undo"] == widget(s, "undo")._impl.uuid
        assert ids["mapCell"] == widget(s, "map_go")._impl.uuid
        assert not any(" " in k for k in ids["boxes"])  # ids, not label text
    finally:
        s.close()


def test_a_refused_commit_asks_the_page_to_select_the_value_in_force(server):
    page = RecordingPage()
    s = Session(server.gui, server.scene, server.atomic, page, preset="tension")
    try:
        assert s.wait_ready(60)
        before = s.state.design.friction.mu_s
        widget(s, "mu_s").value = 0.001  # below mu_c: refused
        assert s.runner.wait_idle(60) and s.state.design.friction.mu_s == before
        uuid = widget(s, "mu_s")._impl.uuid
        assert ("refused", (uuid, str(widget(s, "mu_s").value))) in page.calls
        assert float(widget(s, "mu_s").value) == before
    finally:
        s.close()


class _Camera:
    position = (0.01, -0.1, 0.05)
    look_at = (0.0, 0.0, 0.012)


class _Viewer:
    camera = _Camera()


def _copied(page: RecordingPage) -> str:
    return [c[1][0] for c in page.calls if c[0] == "copy"][-1]


def test_a_copied_link_carries_the_pins_and_the_camera(server):
    """Issue 16.3: pin A, change f_t, pin B, copy: a fresh tab had no pins."""
    page = RecordingPage(hello_reply=Hello(origin="http://127.0.0.1:9"))
    s = Session(server.gui, server.scene, server.atomic, page, preset="tension")
    try:
        assert s.wait_ready(60)
        s.pin()
        widget(s, "f_t").value = 20.0
        assert s.runner.wait_idle(60)
        s.pin()
        s.copy_link(_Viewer())
        link = _copied(page)
        assert link.startswith("http://127.0.0.1:9/?") and len(link) <= MAX_LINK_CHARS
    finally:
        s.close()
    query = link.split("?", 1)[1]
    again = RecordingPage(hello_reply=Hello(query="?" + query))
    t = Session(server.gui, server.scene, server.atomic, again, preset="tension")
    try:
        assert t.wait_ready(60)
        assert [p.name for p in t.pins] == ["A", "B"]
        assert [p.scenario.design.load.f_t for p in t.pins] == [10.0, 20.0]
        assert t.state.design.load.f_t == 20.0
        assert again.cameras[0] == ((0.01, -0.1, 0.05), (0.0, 0.0, 0.012))
        assert not [n for n in again.notes if "refused" in n[1]]
    finally:
        t.close()


def test_a_links_pin_over_the_run_budget_is_refused_by_name(server):
    """Issue 18.1 through 16.3: a link's pins are checked like its scenario (a victim's link
    with a pin of 40 cycles x 5,000 steps, one sample over), the rest of the link stands."""
    heavy = Scenario.from_preset("tension").with_text({"cycles": "40", "steps": "5000"})
    query = shared_query(Scenario.from_preset("tension").with_text({"f_t": "7"}),
                         (Pin("A", heavy),))
    page = RecordingPage(hello_reply=Hello(query="?" + query))
    s = Session(server.gui, server.scene, server.atomic, page, preset="tension")
    try:
        assert s.wait_ready(60)
        assert s.pins == [] and s.state.design.load.f_t == 7.0
        refused = [body for _, title, body in page.notes if title == "Some of the link was refused"]
        assert refused and "pin A" in refused[0] and "200,001" in refused[0], page.notes
    finally:
        s.close()


def test_four_pins_of_eight_changes_fit_in_a_link_and_read_back():
    from scalejam_core.paramfile import Pin
    from scalejam_core.scenario import Scenario

    base = Scenario.from_preset("tension")
    changed = base.with_values({n: base.value(n) * 1.01 for n in ("f_t", "mu_s", "mu_c", "w",
                                                                   "h", "d_s", "E_s", "G_s")})
    pins = tuple(Pin(f"{'x' * 39}{i}", changed) for i in range(4))
    assert len(shared_query(changed, pins)) < MAX_LINK_CHARS
    shared = parse_shared(shared_query(changed, pins, ((1.0, 2.0, 3.0), (0.0, 0.0, 0.0))))
    assert [p.scenario for p in shared.pins] == [changed] * 4
    assert shared.camera == ((1.0, 2.0, 3.0), (0.0, 0.0, 0.0)) and not shared.errors
    bad = parse_shared("f_t=3&camera=1,2,nan,0,0,0&pin.=f_t%3D2")
    assert bad.query == "f_t=3" and bad.camera is None and len(bad.errors) == 2
    assert any("camera" in e for e in bad.errors)


def test_copy_link_refuses_a_link_over_the_limit(server, monkeypatch):
    import scalejam_app.links as links_module

    monkeypatch.setattr(links_module, "MAX_LINK_CHARS", 60)
    page = RecordingPage()
    s = Session(server.gui, server.scene, server.atomic, page, preset="tension")
    try:
        assert s.wait_ready(60)
        s.pin()
        s.copy_link(_Viewer())
        assert "pin." not in _copied(page) and "camera" not in _copied(page)
        assert any(n[1] == "Link too long" for n in page.notes)
    finally:
        s.close()


def test_a_value_with_more_decimals_than_the_slider_shows_in_full(server):
    """Issue 16.11: after a map click the box showed 26.3 while the URL held 26.25."""
    page = RecordingPage()
    s = Session(server.gui, server.scene, server.atomic, page, preset="tension")
    try:
        assert s.wait_ready(60)
        h = widget(s, "alpha")
        s.apply_state(s.state.with_values({"alpha": 26.25}))
        assert s.runner.wait_idle(60)
        assert h.value == 26.25 and h.precision >= 2
        assert "alpha=26.25" in s.state.to_query()
    finally:
        s.close()


def _as_viser_rewrites(query: str) -> str:
    """The address bar after viser's client loads the page: its parameters joined unescaped
    (client/src/SearchParamsUtils.ts), which is what the tab then reports."""
    return "&".join(f"{k}={v}" for k, v in parse_qsl(query, keep_blank_values=True))


def test_a_links_pins_survive_viser_unescaping_the_address_bar():
    """A walk opened ``?pin.A=preset%3Dtension%26f_t%3D20``: viser's client rewrote it to
    ``?pin.A=preset=tension&f_t=20``, so the tab ran at 20 N and pin A was the preset's 10 N.
    Pins and pinned arms are escaped once more, and read back whether or not that happened."""
    base = Scenario.from_preset("bending-bent")
    pins = (Pin("A", base.with_values({"f_t": 3.0})),
            Pin("my&pin=50% +x", base.with_values({"f_t": 0.7})))
    arm, _ = parse_arm_query("arm=3&jam=2&f_t2=2.5")
    assert arm is not None
    query = shared_query(base.with_values({"f_t": 1.2}), pins, arm="arm=3&jam=1",
                         arm_pins=arm_pins_query([("A", arm)]))
    for q in (query, _as_viser_rewrites(query)):
        got = parse_shared(q)
        assert parse_arm_pins(got.arm, ("A", "B")) == ([("A", arm)], [])
        assert Scenario.from_query(got.query)[0].design.load.f_t == 1.2
        assert [(p.name, p.scenario.design.load.f_t) for p in got.pins] == [
            ("A", 3.0), ("my&pin=50% +x", 0.7)]
        assert not got.errors
    # the old, once-escaped form is what viser's rewrite destroyed
    old = "pin.A=preset%3Dtension%26f_t%3D20"
    assert parse_shared(_as_viser_rewrites(old)).pins[0].scenario.design.load.f_t == 10.0
