"""The explorer as a user meets it (issues 10 and 11), in-process: typed values, readings that
keep edits, labels and hints, pins, undo/redo, links, the software-renderer path."""

from __future__ import annotations

import json
import math

import pytest
from harness import hysteresis, open_tab, settle, widget
from scalejam_app.controls import FOLDERS, hint_of, label_of
from scalejam_app.page import Hello, RecordingPage
from scalejam_app.scene import FAST_MESH, GeometryCache

from scalejam_core.scenario import Scenario


def _open(server, hello=None, preset="tension"):
    page = RecordingPage(hello_reply=hello or Hello())
    return open_tab(server, page, preset=preset, fast=False), page


@pytest.fixture
def server(viser_server):
    return viser_server


@pytest.fixture
def tab(server):
    s, page = _open(server)
    yield s, page
    s.close()


def test_changing_the_reading_keeps_every_value_the_user_touched(tab):
    s, _ = tab
    widget(s, "f_t").value = 15.0
    widget(s, "opt:return_limit").value = "cone"
    settle(s)
    widget(s, "reading").value = "physics-corrected"
    settle(s)
    assert s.state.reading == "physics-corrected"
    assert s.state.design.load.f_t == 15.0  # issue 10.3: it was back to 10
    assert s.state.design.options.return_limit.value == "cone"
    # what the user left alone follows the new reading
    assert s.state.design.options.wire_torsion.value == "saint-venant"
    assert widget(s, "f_t").value == 15.0
    assert "softer" in widget(s, "reading_note").content


def test_changing_the_preset_resets_and_says_so(tab):
    s, page = tab
    widget(s, "f_t").value = 15.0
    settle(s)
    widget(s, "preset").value = "bending-bent"
    settle(s)
    assert s.state == Scenario.from_preset("bending-bent")
    kind, title, body = page.notes[-1]
    assert (kind, title) == ("info", "Preset bending-bent") and "Undo" in body


def test_a_typed_value_beyond_the_slider_widens_it_and_says_it_is_unusual(tab):
    s, page = tab
    assert widget(s, "f_t").max == 30.0
    widget(s, "f_t").value = 500.0  # issue 10.9: accepted without comment before
    settle(s)
    assert s.state.design.load.f_t == 500.0
    assert widget(s, "f_t").max == 500.0  # the slider reaches it, nothing clamped
    kind, title, body = page.notes[-1]
    assert kind == "warning" and "unusual" in title and "0 to 30 N" in body


def test_a_refused_cross_parameter_value_names_why_and_restores(tab):
    s, page = tab
    before = s.state
    widget(s, "mu_s").value = 0.005  # below mu_c = 0.01
    settle(s)
    assert s.state == before
    kind, _, body = page.notes[-1]
    assert kind == "error" and "mu_c" in body and "must not exceed" in body
    assert widget(s, "mu_s").value == pytest.approx(0.03)


def test_text_boxes_take_scientific_notation_and_refuse_words(tab):
    s, page = tab
    widget(s, "v_0").value = "2e-4"
    settle(s)
    assert s.state.design.friction.v_0 == pytest.approx(2e-4)
    widget(s, "v_0").value = "abc"
    settle(s)
    assert s.state.design.friction.v_0 == pytest.approx(2e-4)
    assert "is not a number" in page.notes[-1][2]
    assert widget(s, "v_0").value == "0.0002"  # the value in force is shown again


def test_labels_are_words_symbol_and_unit_and_hints_give_the_source(tab):
    s, _ = tab
    assert label_of("f_t") == "wire tension f_t [N]"
    for names in FOLDERS.values():
        for name in names:
            h = widget(s, name)
            assert h.label == label_of(name)
            assert "Source:" in h.hint and "Valid" in h.hint
    assert "Table 1" in hint_of("mu_s")
    assert "illustrative extension" in hint_of("c_int")
    assert widget(s, "steps").label == "steps per cycle"  # not "N" under "f_t [N]"
    for name in ("preset", "reading", "opt:return_limit", "opt:kinematics"):
        assert widget(s, name).hint
    assert "arc-tip-path" in widget(s, "opt:kinematics").hint


def test_display_values_are_rounded_to_their_step(tab):
    s, _ = tab
    assert widget(s, "phi_sc").value == 30.0  # issue 10.9: "30.0000000"
    widget(s, "preset").value = "bending-straight"
    settle(s)
    widget(s, "straight").value = True
    settle(s)
    assert math.isinf(s.state.design.module.r_0)
    assert widget(s, "r_0").visible is False  # no "2000" for r_0 = inf


def test_pressure_explains_itself_where_it_has_no_effect(tab):
    s, _ = tab
    assert widget(s, "pressure").disabled
    assert "bending case only" in widget(s, "pressure_note").content
    widget(s, "preset").value = "bending-bent"
    settle(s)
    assert not widget(s, "pressure").disabled
    assert "no effect" in widget(s, "pressure_note").content
    widget(s, "preset").value = "antagonistic"
    settle(s)
    assert "illustrative extension" in widget(s, "pressure_note").content
    assert not widget(s, "c_int").disabled


def test_undo_then_redo_returns_the_same_plot_data(tab):
    s, _ = tab
    first = hysteresis(s)["data"]
    widget(s, "f_t").value = 5.0
    settle(s)
    five = hysteresis(s)["data"]
    assert five != first
    assert not widget(s, "undo").disabled and widget(s, "redo").disabled
    widget(s, "undo").value = True
    settle(s)
    assert hysteresis(s)["data"] == first and widget(s, "f_t").value == 10.0
    widget(s, "redo").value = True
    settle(s)
    assert hysteresis(s)["data"] == five and s.state.design.load.f_t == 5.0


def test_pin_a_then_change_shows_two_sets_of_curves_and_a_ratio_column(tab):
    s, page = tab
    widget(s, "pin").value = True
    settle(s)
    assert [p.name for p in s.pins] == ["A"] and widget(s, "pin").label == "Pin as B"
    widget(s, "f_t").value = 5.0
    settle(s)
    names = [t["name"] for t in hysteresis(s)["data"]]
    assert "jammed (5 N)" in names and "A: jammed (10 N)" in names
    table = widget(s, "compare").content
    assert "| current | A | current/A |" in table
    a = s.pins[0].scenario.run().jammed.metrics.peak_force_N
    cur = s.latest.comparison.jammed.metrics.peak_force_N
    assert f"{cur / a:.3g}×" in table
    widget(s, "pin_name").value = "baseline"
    settle(s)
    assert [p.name for p in s.pins] == ["baseline"]
    assert "baseline: jammed (10 N)" in [t["name"] for t in hysteresis(s)["data"]]
    widget(s, "export:json").value = True
    saved = json.loads(page.files["scalejam-tension.json"])
    assert saved["pins"][0]["name"] == "baseline"
    widget(s, "unpin").value = True
    settle(s)
    assert s.pins == [] and "No pins yet" in widget(s, "compare").content


def test_a_link_restores_its_scenario_and_refuses_bad_items_clearly(server):
    query = ("?preset=bending-bent&f_t=3&alpha=30&reading=physics-corrected&mu_s=abc"
             "&websocket=ws://127.0.0.1:1/t/x&fixedDpr=1")  # viser's own keys are not items
    s, page = _open(server, Hello(query=query, origin="http://127.0.0.1:8080", tab="t1"))
    try:
        assert s.state.preset == "bending-bent" and s.state.reading == "physics-corrected"
        assert s.state.design.load.f_t == 3.0
        assert s.state.value("alpha") == pytest.approx(30.0)
        assert s.state.design.friction.mu_s == 0.03  # refused: the preset's value stands
        kind, _, body = page.notes[0]
        assert kind == "warning" and "mu_s = 'abc' is not a number" in body
        assert "websocket" not in body and "fixedDpr" not in body
        # the address bar and the title follow the state; the link never holds a token
        _, args = [c for c in page.calls if c[0] == "setQuery"][-1]
        assert Scenario.from_query(args[0])[0] == s.state
        assert widget(s, "link").value.startswith("http://127.0.0.1:8080/?preset=bending-bent")
        assert "token" not in widget(s, "link").value
        assert ("setTitle", ("scalejam: bending-bent (physics-corrected)",)) in page.calls
    finally:
        s.close()


def test_pins_survive_a_reload_of_the_same_tab(server):
    s, page = _open(server, Hello(tab="tab-7"))
    try:
        widget(s, "pin").value = True
        settle(s)
        stored = dict(page.storage)
    finally:
        s.close()
    again = RecordingPage(hello_reply=Hello(tab="tab-7"), storage=stored)
    s2 = open_tab(server, again, fast=False)
    try:
        assert [p.name for p in s2.pins] == ["A"]
    finally:
        s2.close()


def test_a_software_renderer_switches_that_tab_to_the_fast_path(server):
    s, page = _open(server, Hello(renderer="Google SwiftShader", software=True))
    try:
        assert s.fast and widget(s, "quality").value is False
        assert page.notes[0][1] == "Software rendering" and "SwiftShader" in page.notes[0][2]
        coarse = s.latest.geometry
        assert coarse.scale.faces.shape[0] < 0.5 * GeometryCache().get(
            s.state.design, fast=False).scale.faces.shape[0]
        # the cheaper shading, and the page told to draw the 3D coarser (app/web/explorer.js)
        assert s.display.view.scale_handle.material == "toon3"
        assert page.calls.count(("render", (True,))) == 1
        widget(s, "quality").value = True
        settle(s)
        assert not s.fast and s.latest.geometry is not coarse
        assert s.display.view.scale_handle.material == "standard"
        assert ("render", (False,)) in page.calls
    finally:
        s.close()
    assert FAST_MESH.angular_per_tooth < 8


def test_the_camera_is_reframed_when_the_geometry_changes(tab):
    s, page = tab
    n = len(page.cameras)
    widget(s, "d_s").value = 55.0  # issue 10.4: the unjammed spring slid out of view
    settle(s)
    assert len(page.cameras) == n + 1
    (_, y, _), _ = page.cameras[-1]
    (_, y0, _), _ = page.cameras[0]
    assert y < y0 < 0  # further back for the wider pair


def test_one_colour_per_run_and_a_visible_break_marker(tab):
    s, _ = tab
    data = hysteresis(s)["data"]
    jam = next(t for t in data if t["name"].startswith("jammed"))
    brk = next(t for t in data if t["name"].startswith("break"))
    assert jam["line"]["color"] == "#1f5fbf"
    assert brk["marker"]["color"] not in ("white", "#ffffff")
    widget(s, "dark").value = True
    settle(s)
    fig = hysteresis(s)
    assert fig["layout"]["template"] == "plotly_dark"
    assert next(t for t in fig["data"] if t["name"].startswith("break"))["marker"]["color"] \
        != "#111111"


def test_busy_indicator_goes_once_the_result_is_shown(tab):
    s, _ = tab
    assert widget(s, "busy").visible is False
    widget(s, "f_t").value = 4.0
    settle(s)
    assert widget(s, "busy").visible is False


def test_exports_are_one_at_a_time(tab):
    s, page = tab
    assert s.export_lock.acquire()
    try:
        s.export("csv")
    finally:
        s.export_lock.release()
    assert page.notes[-1][1] == "Export already running" and not page.files
    s.export("csv")
    assert "scalejam-tension.csv" in page.files


def test_metrics_say_why_a_value_is_missing(server):
    s, _ = _open(server)
    try:
        widget(s, "alpha").value = 1.5  # tan(1.5 deg) < mu_s = 0.03: self-locking
        settle(s)
        text = widget(s, "metrics").content
        assert "Self-locking" in text and "steps per cycle" in text
        assert "the unjammed run has no wire tension" in text
    finally:
        s.close()
