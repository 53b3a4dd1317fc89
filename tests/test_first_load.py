"""A new tab's first result without needless waits (issue 16.4): the tab is asked for its report
before the session's widgets and plotly.js are sent, the report carries the tab's stored pins
(no second round trip), and a server loads its kernels and meshes when it starts. How fast:
benchmarks/bench_app.py --against-bare."""

from __future__ import annotations

import json
import threading
import time

from harness import open_tab, settle, widget
from scalejam_app.page import Hello, RecordingPage, TabPage
from scalejam_app.scene import GeometryCache
from scalejam_app.startup import warm_up

from scalejam_core.paramfile import Pin
from scalejam_core.paramfile import dumps as dump_parameter_file
from scalejam_core.scenario import Scenario


class _Conn:
    def __init__(self, log: list[str]) -> None:
        self.log = log

    def queue_message(self, m: object) -> None:
        self.log.append(getattr(m, "source", type(m).__name__)[:80])


class _Storage:
    """Answers a read once the tab has run the hello call (the stream is ordered)."""

    def __init__(self, log: list[str], report: str) -> None:
        self.log, self.report, self.read = log, report, threading.Event()

    def get_item(self, key: str, timeout: float | None = None) -> str | None:
        self.log.append(f"read {key.split('.')[1]}")
        self.read.set()
        return self.report

    def remove_item(self, key: str) -> None:
        pass


class _Gui:
    def __init__(self, log: list[str]) -> None:
        self._websock_interface = _Conn(log)


class _Client:
    def __init__(self, log: list[str], report: str) -> None:
        self.gui = _Gui(log)
        self.local_storage = _Storage(log, report)


def test_a_tab_is_asked_for_its_report_before_anything_else_is_sent():
    log: list[str] = []
    client = _Client(log, json.dumps({"query": "?f_t=3", "tab": "t9", "pins": None}))
    page = TabPage(client)  # type: ignore[arg-type]
    assert client.local_storage.read.wait(60)  # read from a thread of its own, at once
    page.call("ids", {})  # what the session sends next (widgets, plotly.js, ...)
    hello = page.hello()
    assert hello is not None and hello.query == "?f_t=3" and hello.pins == ""
    assert log[0].startswith("// scalejam explorer")  # the page script,
    assert "scalejam.hello(" in log[1]  # then the question, before the session's messages
    assert log.index("read hello") < log.index(next(m for m in log if "ids(" in m))
    # a second report is a new question, asked then
    n = len(log)
    assert page.hello() is not None and any("scalejam.hello(" in m for m in log[n:])


def test_the_report_carries_the_stored_pins_and_no_second_read_is_made(viser_server):
    pins = dump_parameter_file(Scenario.from_preset("tension"),
                               (Pin("A", Scenario.from_preset("tension").with_values(
                                   {"f_t": 12.0})),)).decode()
    page = RecordingPage(hello_reply=Hello.parse(json.dumps({"tab": "t1", "pins": pins})),
                         storage={"scalejam.pins.t1": "not a parameter file"})
    s = open_tab(viser_server, page, fast=False)
    try:  # the report's pins, not the storage's (which would be refused)
        assert [p.name for p in s.pins] == ["A"]
        assert s.pins[0].scenario.design.load.f_t == 12.0
    finally:
        s.close()
    none = RecordingPage(hello_reply=Hello.parse(json.dumps({"tab": "t1", "pins": None})),
                         storage={"scalejam.pins.t1": pins})
    s = open_tab(viser_server, none, fast=False)
    try:  # "none stored" in the report: the storage is not read again
        assert s.pins == []
    finally:
        s.close()


def test_a_report_without_pins_falls_back_to_reading_the_storage():
    assert Hello.parse(json.dumps({"tab": "t1"})).pins is None
    assert Hello.parse(json.dumps({"tab": "t1", "pins": 3})).pins is None
    assert Hello.parse(json.dumps({"tab": "t1", "pins": "x" * 300_000})).pins is None


def test_the_warm_up_fills_the_servers_mesh_cache_for_both_render_paths():
    cache = GeometryCache()
    warm_up("tension", cache)
    design = Scenario.from_preset("tension").design
    key_fast, key_full = cache.key(design, True), cache.key(design, False)
    assert key_fast in cache._items and key_full in cache._items
    assert cache.get(design, fast=True) is cache._items[key_fast]  # served, not rebuilt


def test_on_the_software_path_a_results_labels_wait_for_the_scenes_pace(viser_server):
    s = open_tab(viser_server, RecordingPage(), fast=True)
    try:
        label = s.view._nodes["jammed/label"]
        assert label.text == "jammed (10 N)"
        s.display._scene_next = time.monotonic() + 600  # a frame was just sent: the next waits
        widget(s, "f_t").value = 13.0
        settle(s)
        assert hysteresis_name(s) == "jammed (13 N)"  # the plots at once,
        assert label.text == "jammed (10 N)"  # the scene at its pace
        s.display._scene_next = 0.0
        s.display._deferred_scene()  # what the pending timer does when it fires
        assert label.text == "jammed (13 N)"  # the last one always arrives
    finally:
        s.close()


def hysteresis_name(s) -> str:
    return s.display.figures["hysteresis"]["data"][0]["name"]


class _LateStorage(_Storage):
    """A tab whose page script runs the question only after ``late`` reads (a protocol
    client runs none): those reads find nothing."""

    def __init__(self, log: list[str], report: str, late: int) -> None:
        super().__init__(log, report)
        self.late = late

    def get_item(self, key: str, timeout: float | None = None) -> str | None:
        super().get_item(key, timeout)
        self.late -= 1
        return None if self.late >= 0 else self.report


def test_a_report_not_yet_written_is_read_again_after_a_pause_not_at_once(monkeypatch):
    """A read that found nothing was repeated at once: ~700 round trips a second for the
    life of a tab whose script never answers."""
    import scalejam_app.page as page_module

    pauses: list[float] = []
    monkeypatch.setattr(page_module.time, "sleep", pauses.append)
    log: list[str] = []
    client = _Client(log, json.dumps({"query": "?f_t=3", "tab": "t9", "pins": None}))
    client.local_storage = _LateStorage(log, client.local_storage.report, late=3)
    hello = TabPage(client).hello()  # type: ignore[arg-type]
    assert hello is not None and hello.query == "?f_t=3"  # late, never lost
    assert log.count("read hello") == 4
    assert pauses == [page_module.HELLO_REREAD] * 3  # one pause after each empty read


def test_a_tabs_scene_starts_empty_and_gets_its_grid_with_the_first_meshes():
    """A tab's first 3D frames draw nothing until its first result: in SwiftShader the grid
    alone made the frame that evaluates plotly.js compile shaders first (page to first plot
    5.5 s against 4.9 s, medians of 8, bench_app's page_to_first_plot)."""
    from contextlib import nullcontext
    from unittest.mock import MagicMock

    from scalejam_app.scene import SceneView

    scene = MagicMock()
    view = SceneView(scene, nullcontext, fast=True)
    assert not scene.add_grid.called and not scene.add_batched_meshes_simple.called
    geometry = GeometryCache()
    design = Scenario.from_preset("tension").design
    view.build(geometry.get(design, fast=True), ("jammed", "unjammed"))
    view.build(geometry.get(design, fast=True), ("jammed", "unjammed"))  # a rebuild
    assert scene.add_grid.call_count == 1
    assert scene.add_batched_meshes_simple.call_count == 4  # two assemblies, built twice


def test_a_tabs_widgets_are_sent_as_one_batch(viser_server):
    """Every widget of a new tab is created inside one ``atomic()`` block, so viser's client
    mounts the panel in one go (page to first plot 1.38x the bare app instead of 1.51x, two
    A/B runs of three, benchmarks/bench_app.py's page_to_first_plot)."""
    depth, outside = [0], []

    class Gui:  # the server's GUI, noting each widget made outside the block
        def __getattr__(self, name):
            real = getattr(viser_server.gui, name)
            if name.startswith("add_") and callable(real):
                def add(*a, **k):
                    if depth[0] == 0:
                        outside.append(name)
                    return real(*a, **k)
                return add
            return real

    from contextlib import contextmanager

    @contextmanager
    def atomic():
        depth[0] += 1
        try:
            with viser_server.atomic():
                yield
        finally:
            depth[0] -= 1

    from scalejam_app.session import Session

    s = Session(Gui(), viser_server.scene, atomic, RecordingPage(), fast_render=True)
    try:
        assert s.wait_ready(60)
        assert len(list(s.widgets())) > 100 and not outside, outside
    finally:
        s.close()


class _Host:
    """What :func:`app.startup.start` needs of a tab: a page whose report is ``reply``."""

    def __init__(self, reply: Hello | None) -> None:
        self.page = RecordingPage(hello_reply=reply)  # type: ignore[arg-type]
        self.calls: list[str] = []
        self.closed = False

    def preview(self) -> None:
        self.calls.append("preview")


def test_a_tab_that_sends_no_report_still_gets_the_preset(monkeypatch):
    """A browser that refuses localStorage answers the report with nothing, at once: the tab
    gets the preset in the default layout (it waited on "computing..." for ever, its results
    panel hidden), not after a timeout; a tab that answers is greeted instead."""
    from scalejam_app import startup

    greeted: list[Hello] = []
    monkeypatch.setattr(startup, "greet", lambda host, hello: greeted.append(hello))
    host = _Host(None)
    startup.start(host)  # type: ignore[arg-type]
    assert host.calls == ["preview"] and not greeted
    host = _Host(Hello(query="?f_t=3"))
    startup.start(host)  # type: ignore[arg-type]
    assert host.calls == [] and greeted[0].query == "?f_t=3"
    host = _Host(None)
    host.closed = True  # the tab left: nothing to show
    startup.start(host)  # type: ignore[arg-type]
    assert host.calls == []


def test_the_report_carries_the_stored_arm_pins_and_the_first_result_is_computed_once(
        viser_server, monkeypatch):
    """The pinned arms came with a read of their own, made while the page mounted its panel:
    the tab's first result waited 1.9 s for it (/tmp/probe/loadtl2.py: ArmView.open took
    1917 ms). And a software renderer's report, switching the tab to the fast path, submitted
    one more computation before the link's."""
    from scalejam_app.arm_model import ArmState, arm_pins_query
    from scalejam_app.page import Hello as H

    reported = arm_pins_query([("A", ArmState(3, frozenset({1}), (2.0,) * 8))])
    stored = arm_pins_query([("A", ArmState(2, frozenset({2}), (1.0,) * 8))])
    assert H.parse(json.dumps({"tab": "t1", "armPins": reported})).arm_pins == reported
    assert H.parse(json.dumps({"tab": "t1", "armPins": None})).arm_pins == ""
    assert H.parse(json.dumps({"tab": "t1"})).arm_pins is None  # then the tab is read
    page = RecordingPage(
        hello_reply=Hello.parse(json.dumps({"tab": "t1", "armPins": reported,
                                            "renderer": {"name": "SwiftShader",
                                                         "software": True}})),
        storage={"scalejam.armpins.t1": stored})
    from scalejam_app.session import Session

    submitted: list[bool] = []
    submit = Session.submit
    monkeypatch.setattr(Session, "submit",
                        lambda self: (submitted.append(self.fast), submit(self))[1])
    s = open_tab(viser_server, page, fast=False)
    try:  # the report's pinned arms, not the storage's
        assert [(n, p.modules) for n, p in s.arm.pins] == [("A", 3)]
        assert submitted == [True]  # one computation: the link's, on the fast path
    finally:
        s.close()
