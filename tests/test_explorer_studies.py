"""The explorer's design map, robustness band and fit (issues 12 and 13), in-process."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest
from harness import open_tab, settle, upload, widget
from scalejam_app.controls import label_of
from scalejam_app.page import RecordingPage

from scalejam_core import simulate
from scalejam_core.scenario import Scenario, setting_names
from scalejam_core.studies import design_map
from scalejam_core.studies.dataset import metric_names


@pytest.fixture
def tab(viser_server):
    page = RecordingPage()
    s = open_tab(viser_server, page)
    yield s, page
    s.close()


def _settle(s):
    settle(s, 60)


def _upload(s, name, content):
    upload(s, name, content, measurement=True)


def _measured_csv(scenario: Scenario, mu_s: float, mu_c: float, seed: int = 3) -> bytes:
    """A bench cycle the model makes with other friction, 1% noise: what a user uploads."""
    truth = scenario.with_values({"mu_s": mu_s, "mu_c": mu_c})
    r = simulate(truth.design, truth.with_steps(1000).protocol)
    rng = np.random.default_rng(seed)
    f = r.force + rng.normal(0.0, 0.01 * np.abs(r.force).max(), r.force.size)
    rows = ["t_s,displacement_mm,force_N,wire_tension_N"]
    rows += [f"{t!r},{x * 1e3!r},{v!r},10" for t, x, v in zip(
        r.t.tolist(), r.displacement.tolist(), f.tolist(), strict=True)]
    return "\n".join(rows).encode()


def test_the_design_map_is_the_cores_around_the_current_design(tab):
    s, _ = tab
    across, up = widget(s, "map_x"), widget(s, "map_y")
    # 16.11: the axis menus are the controls' labels (words, symbol, unit), never raw keys
    assert across.value == label_of("alpha") == "flank slope alpha [deg]"
    assert up.value == label_of("f_t") == "wire tension f_t [N]"
    assert len(set(across.options)) == len(setting_names())
    assert set(across.options) == set(up.options) == {label_of(n) for n in setting_names()}
    assert not set(across.options) & set(setting_names())
    across.value, up.value = label_of("alpha"), label_of("f_t")
    menu = widget(s, "map_metric")  # 16.11: the menu is in words, as the map's title is
    assert "jammed: peak force" in menu.options and "jammed_peak_force_N" not in menu.options
    assert len(menu.options) == len(set(menu.options)) == len(metric_names())
    assert not set(menu.options) & set(metric_names())
    menu.value = "jammed / unjammed peak force"
    widget(s, "map_on").value = True
    _settle(s)
    c = s.latest
    assert c.map_spec is not None and c.map_spec.metric == "ratio_peak_force"
    assert c.map is not None and c.map.values["ratio_peak_force"].shape == (25, 25)
    ref = design_map(s.state, "alpha", "f_t")
    np.testing.assert_array_equal(c.map.values["ratio_peak_force"],
                                  ref.values["ratio_peak_force"])
    fig = json.loads(widget(s, "plot:map")._plotly_json_str)
    assert fig["layout"]["title"]["text"] == "Design map: jammed / unjammed peak force"
    # the colour bar says what the colours are (it read "1", the ratio's CF unit)
    assert fig["data"][0]["colorbar"]["title"]["text"] == "jammed / unjammed peak force"
    assert fig["layout"]["xaxis"]["title"]["text"] == "flank slope alpha [deg]"
    assert fig["data"][1]["x"] == [pytest.approx(50.0)]  # the current design is marked
    # a click on a cell (the page script fills the box) sets the sliders there
    i, j = 3, 17
    x, y = c.map.x_values[j], c.map.y_values[i]
    widget(s, "map_go").value = f"{x}, {y}"
    _settle(s)
    assert s.state.value("alpha") == pytest.approx(x) and s.state.value("f_t") == \
        pytest.approx(y)
    assert s.latest.map.current == (pytest.approx(x), pytest.approx(y))  # recomputed around it
    widget(s, "map_go").value = "a, b"
    assert "not two numbers" in s.page.notes[-1][2]
    across.value = label_of("mu_s")  # another axis, picked by its label: mapped by its key
    _settle(s)
    assert s.latest.map_spec.x == "mu_s" and s.latest.map.x == "mu_s"


def test_the_robustness_band_is_drawn_and_tabulated(tab):
    s, _ = tab
    widget(s, "robust_band").value = 30
    widget(s, "robust_on").value = True
    _settle(s)
    r = s.latest.robust
    assert r is not None and r.bounds["mu_s"] == (pytest.approx(0.021), pytest.approx(0.039))
    names = [t["name"] for t in json.loads(widget(s, "plot:hysteresis")._plotly_json_str)
             ["data"]]
    assert "jammed: 5-95% over the friction band" in names
    assert "256 Sobol samples" in widget(s, "robust").content
    assert "peak force" in widget(s, "robust").content
    assert "| jammed / unjammed peak force |" in widget(s, "robust").content  # was "[1]"


def test_a_measurement_overlays_and_a_fit_sets_the_sliders_with_their_errors(tab):
    s, page = tab
    raw = _measured_csv(s.state, 0.045, 0.015)
    _upload(s, "bench.csv", raw)
    _settle(s)
    assert page.notes[-1][:2] == ("success", "Measurement loaded")
    names = [t["name"] for t in json.loads(widget(s, "plot:hysteresis")._plotly_json_str)
             ["data"]]
    assert any(n.startswith("measured:") for n in names)
    assert not widget(s, "fit").disabled
    done = threading.Event()
    real = s.apply_fit
    s.apply_fit = lambda res: (real(res), done.set())  # type: ignore[method-assign]
    widget(s, "fit").value = True
    assert done.wait(120)
    _settle(s)
    res = s.studies.fit_result
    assert res is not None and res.converged
    assert s.state.design.friction.mu_s == pytest.approx(0.045, rel=0.05)
    assert s.state.design.friction.mu_c == pytest.approx(0.015, rel=0.10)
    assert widget(s, "mu_s").label.startswith("static friction mu_s ±")
    assert "± std. error" in widget(s, "fit_table").content
    assert widget(s, "plot:residuals").visible
    widget(s, "undo").value = True  # the fit is one step of the history
    _settle(s)
    assert s.state.design.friction.mu_s == 0.03
    # the review carries the fit
    widget(s, "redo").value = True
    _settle(s)
    s.export("review")
    text = page.files["scalejam-tension-review.html"].decode()
    assert "Fit to the measurement" in text and "Fit residuals" in text


def test_bad_measurements_are_refused_with_the_readers_message(tab):
    s, page = tab
    _upload(s, "bad.csv", b"displacement_mm,force_N\n1,2\n")
    assert page.notes[-1][1] == "Measurement refused" and "rows" in page.notes[-1][2]
    _upload(s, "big.csv", b"#" * (2 << 20))
    assert "the explorer takes up to" in page.notes[-1][2]
    assert s.studies.measurement is None and widget(s, "fit").disabled


def test_a_fit_can_be_cancelled(tab):
    s, page = tab
    _upload(s, "bench.csv", _measured_csv(s.state, 0.05, 0.02))
    _settle(s)
    for name in ("alpha", "E_sc", "G_sc"):
        widget(s, f"free:{name}").value = True
    done = threading.Event()
    real = s.apply_fit
    s.apply_fit = lambda res: (real(res), done.set())  # type: ignore[method-assign]
    s.studies.cancel_fit()  # set before the first evaluation: stops at once, keeps the start
    s.studies.start_fit()
    s.studies.cancel_fit()
    assert done.wait(120)
    assert s.studies.fit_result.stopped
    assert page.notes[-1][1] == "Fit stopped"
