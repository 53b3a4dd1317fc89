"""The explorer in-process: controls drive the model, results equal the core's, bad input is
refused with a notification while the last good result stays, exports and uploads work."""

from __future__ import annotations

import io
import json
import math
import threading
import time

import numpy as np
import pytest
import trimesh
from harness import hysteresis, open_tab, settle, upload, widget
from scalejam_app import plots
from scalejam_app.controls import label_of
from scalejam_app.page import RecordingPage
from scalejam_app.runner import LatestWins, PublishFailed, failure_note
from scalejam_app.scene import FAST_MESH

from scalejam_core.geometry import build_geometry, pose_from_result
from scalejam_core.paramfile import dumps
from scalejam_core.scenario import Scenario


@pytest.fixture
def session(viser_server):
    page = RecordingPage()
    s = open_tab(viser_server, page)
    s.rec = page
    yield s
    s.close()


def test_controls_update_plots_metrics_and_scene_to_the_core_output(session):
    widget(session, "f_t").value = 4.0
    widget(session, "d_s").value = 42.0
    settle(session)
    st = session.state
    assert st.design.load.f_t == 4.0 and st.design.spring.d_s == pytest.approx(0.042)
    cmp = st.run()
    assert cmp.resolution.auto  # the explorer chooses its steps automatically
    fig = hysteresis(session)
    jam = fig["data"][0]
    assert jam["name"] == "jammed (4 N)"
    idx = plots.pick_indices(cmp.jammed.t.size)
    # sent with 5 significant digits of the curve's largest value
    y, x = cmp.jammed.force[idx] * 1e3, cmp.jammed.displacement[idx] * 1e3
    np.testing.assert_allclose(jam["y"], y, rtol=0, atol=1e-4 * np.abs(y).max())
    np.testing.assert_allclose(jam["x"], x, rtol=0, atol=1e-4 * np.abs(x).max())
    assert f"{cmp.jammed.metrics.peak_force_N * 1e3:.3g} mN" in widget(session, "metrics").content \
        or f"{cmp.jammed.metrics.peak_force_N:.3g} N" in widget(session, "metrics").content
    # the scene shows the poses of the core's geometry at the current instant
    widget(session, "time").value = 700
    c = session.latest
    expected = pose_from_result(c.geometry, c.comparison.jammed, 700)
    np.testing.assert_allclose(session.view.scale_handle.batched_positions,
                               expected.scale_positions, atol=1e-7)
    assert c.geometry.design.spring.d_s == pytest.approx(0.042)


def test_the_scales_colours_follow_a_friction_change_on_the_same_meshes(session):
    """mu_s leaves the meshes as they are (the geometry cache does not key on it), but the
    scales' colour is their utilisation of Eq. 4's static limit, which it sets."""
    session.set_render(fast=False)  # poses sent at once (the software path paces them)
    settle(session)
    before = session.latest
    widget(session, "mu_s").value = 0.3
    settle(session)
    c = session.latest
    assert c.geometry is before.geometry  # the same meshes: only moved
    i = int(c.comparison.jammed.metrics.break_index) // 2  # loading, sticking
    widget(session, "time").value = i
    fresh = build_geometry(session.state.design, FAST_MESH)  # built for this friction
    expected = pose_from_result(fresh, c.comparison.jammed, i).scale_colors
    assert not np.array_equal(
        pose_from_result(c.geometry, c.comparison.jammed, i).scale_colors, expected)
    np.testing.assert_array_equal(session.view.scale_handle.batched_colors, expected)


@pytest.mark.parametrize(("name", "bad"), [("d_s", -5.0), ("r_i", 3.9), ("mu_c", 0.25),
                                           ("f_t", math.nan), ("alpha", math.inf)])
def test_invalid_value_is_refused_and_the_last_good_result_stays(session, name, bad):
    before_state = session.state
    before_fig = widget(session, "plot:hysteresis")._plotly_json_str
    published = session.runner.published
    widget(session, name).value = bad
    settle(session)
    assert session.state == before_state
    assert session.runner.published == published
    assert widget(session, "plot:hysteresis")._plotly_json_str == before_fig
    kind, title, body = session.rec.notes[-1]
    assert kind == "error" and title == f"{label_of(name)}: refused"
    assert name in body and "stays" in body
    good = before_state.value(name)
    assert widget(session, name).value == pytest.approx(good)  # the control shows the good value


def test_a_state_the_model_refuses_keeps_the_last_good_result(session):
    widget(session, "preset").value = "bending-bent"
    settle(session)
    last = session.latest
    widget(session, "amplitude").value = 19.0  # past pi for the bent module
    settle(session)
    assert session.latest is last
    assert session.rec.notes[-1][1] == "Not computed"
    assert "amplitude must be in" in session.rec.notes[-1][2]
    assert "NaN" not in widget(session, "plot:hysteresis")._plotly_json_str


def test_a_result_that_cannot_be_shown_is_said_and_the_next_one_shows(session, monkeypatch):
    """Publishing raised (viser's transport did, in issue 16's load test): the user is told,
    not only the server's log, and the tab goes on with the next change."""
    publish = session._publish_panel
    calls = {"n": 0}

    def once(c, query):
        calls["n"] += 1
        if calls["n"] == 1:
            raise RuntimeError("deque mutated during iteration")
        publish(c, query)

    monkeypatch.setattr(session, "_publish_panel", once)
    widget(session, "f_t").value = 12.0
    settle(session)
    assert session.rec.notes[-1][1] == "Not shown"
    assert "could not be shown: deque mutated during iteration" in session.rec.notes[-1][2]
    assert not session.w.busy.visible  # the busy bar does not spin on for good
    widget(session, "f_t").value = 13.0
    settle(session)
    assert calls["n"] == 2
    assert hysteresis(session)["data"][0]["name"] == "jammed (13 N)"


def test_presets_options_reset_and_antagonistic_plot(session):
    widget(session, "preset").value = "antagonistic"
    settle(session)
    assert widget(session, "plot:antagonistic").visible
    assert session.rec.notes[-1][:2] == ("info", "Preset antagonistic")  # a reset says so
    names = [t["name"] for t in json.loads(
        widget(session, "plot:antagonistic")._plotly_json_str)["data"]]
    assert names == ["neither", "jammed only", "pressurized only", "jammed + pressurized",
                     "linear sum of the gains"]
    widget(session, "opt:return_limit").value = "cone"
    settle(session)
    assert session.state.design.options.return_limit.value == "cone"
    widget(session, "reset").value = True  # a button press
    settle(session)
    assert session.state == Scenario.from_preset("antagonistic")
    assert session.rec.notes[-1][:2] == ("info", "Preset antagonistic")
    assert widget(session, "opt:return_limit").value == "backlash"
    widget(session, "load_case").value = "tension"
    settle(session)
    assert session.state.preset == "tension" and not widget(session, "plot:antagonistic").visible
    assert widget(session, "pressure").disabled


def test_straight_checkbox_and_geometry_rebuild_only_on_geometry_change(session):
    widget(session, "preset").value = "bending-straight"
    settle(session)
    g = session.latest.geometry
    widget(session, "f_t").value = 2.0
    settle(session)
    assert session.latest.geometry is g  # not a geometry parameter: meshes only move
    widget(session, "straight").value = True
    settle(session)
    assert math.isinf(session.state.design.module.r_0) and widget(session, "r_0").disabled
    widget(session, "n_c").value = 4.0
    settle(session)
    assert session.latest.geometry is not g and session.latest.geometry.n_scales == 48


def test_exports(session):
    for key in ("csv", "json", "html", "stl"):
        widget(session, f"export:{key}").value = True
    files = session.rec.files
    assert set(files) == {"scalejam-tension.csv", "scalejam-tension.json",
                          "scalejam-tension-plots.html", "scalejam-tension-scale.stl"}
    csv_text = files["scalejam-tension.csv"].decode()
    assert csv_text.startswith("t_s,displacement_m,jammed_force_N")
    assert len(csv_text.splitlines()) == 1 + session.latest.comparison.jammed.t.size
    assert json.loads(files["scalejam-tension.json"])["schema_version"] == 3
    html = files["scalejam-tension-plots.html"].decode()
    assert "jammed (10 N)" in html
    assert 'src="http' not in html and len(html) > 1_000_000  # plotly.js inlined: offline
    mesh = trimesh.load(io.BytesIO(files["scalejam-tension-scale.stl"]), file_type="stl")
    assert mesh.is_watertight


def test_upload_applies_a_file_and_refuses_bad_ones(session):
    st = Scenario.from_preset("bending-bent").with_values({"f_t": 2.5})
    good = dumps(st)

    def load(name, content):
        upload(session, name, content)

    load("p.json", good)
    settle(session)
    assert session.state == st and widget(session, "f_t").value == 2.5
    assert widget(session, "preset").value == "bending-bent"
    assert session.rec.notes[-1][:2] == ("success", "File loaded")
    load("big.json", b" " * (2 << 20))
    assert "1 MiB" in session.rec.notes[-1][2]
    load("bad.json", good.replace(b'"f_t": 2.5', b'"f_t": -1'))
    assert session.rec.notes[-1][:2] == ("error", "File refused")
    assert "load.f_t" in session.rec.notes[-1][2]
    # a run over the server's sample budget is refused before it is computed (issue 8.2)
    huge = dumps(Scenario.from_preset("tension").with_values({"cycles": 100}).with_steps(20000))
    load("huge.json", huge)
    note = session.rec.notes[-1][2]
    assert "cycles" in note and "steps_per_cycle" in note and "budget of 200,000" in note
    assert session.state == st


def test_animation_advances_and_wraps(session):
    moved = threading.Event()
    d = session.display
    real = d.advance
    d.advance = lambda step: (real(step), moved.set())  # type: ignore[method-assign]
    widget(session, "speed").value = 4.0
    widget(session, "play").value = True  # a click
    assert widget(session, "play").label == "Pause"
    assert moved.wait(30)  # an event, not a sleep: the frame arrives when it arrives
    widget(session, "play").value = True
    assert d.index > 0 and widget(session, "play").label == "Play"
    assert widget(session, "time").value == d.index
    n = session.latest.comparison.jammed.t.size
    d.advance(n)  # a whole cycle comes back to the same instant
    assert 0 <= d.index < n


def test_latest_wins_reports_a_result_it_could_not_publish_and_goes_on():
    shown: list[int] = []
    errors: list[BaseException] = []

    def show(x: int) -> None:
        if x == 1:
            raise ValueError("the connection closed")
        shown.append(x)

    lw = LatestWins(lambda x: x, show, errors.append)
    lw.submit(1)
    assert lw.wait_idle(10)
    lw.submit(2)
    assert lw.wait_idle(10)
    lw.close()
    assert shown == [2] and lw.published == 1 and lw.failed == 1
    assert len(errors) == 1 and isinstance(errors[0], PublishFailed)
    assert isinstance(errors[0].__cause__, ValueError)
    assert failure_note(errors[0])[0] == "Not shown"
    # a failure while a newer request waits is not reported: that request's result comes
    errors.clear()
    shown.clear()

    def show_then_newer(x: int) -> None:
        if x == 1:
            lw.submit(2)
            raise ValueError("the connection closed")
        shown.append(x)

    lw = LatestWins(lambda x: x, show_then_newer, errors.append)
    lw.submit(1)
    assert lw.wait_idle(10)
    lw.close()
    assert shown == [2] and errors == []
    # nor does a report that raises stop the worker
    def report(e: BaseException) -> None:
        raise RuntimeError("the tab has gone")

    shown.clear()
    lw = LatestWins(lambda x: x, show, report)
    lw.submit(1)
    assert lw.wait_idle(10)
    lw.submit(2)
    assert lw.wait_idle(10)
    lw.close()
    assert shown == [2]
    assert failure_note(ValueError("f_t = -1"), "arm ") == (
        "Arm not computed", "f_t = -1. The last good result stays on screen.")


def test_latest_wins_drops_stale_requests_and_never_shows_them_late():
    shown: list[int] = []
    gate, started = threading.Event(), threading.Event()

    def slow(x: int) -> int:
        if x == 0:
            started.set()
            gate.wait(5)
        time.sleep(0.002)
        return x

    lw = LatestWins(slow, shown.append, lambda e: None)
    lw.submit(0)
    assert started.wait(5)
    for i in range(1, 50):
        lw.submit(i)
    gate.set()
    assert lw.wait_idle(10)
    lw.close()
    # 0 was computing while 1..49 arrived: 0 is dropped, 1..48 are never computed, 49 shows
    assert shown == [49]
    assert lw.dropped == 1 and lw.published == 1
