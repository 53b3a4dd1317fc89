"""The explorer's arm mode (issue 22), in-process: what it publishes is the core's arm run
(checked against ``compare_patterns`` and ``run_arm``, computed here independently), its
refusals keep the last good state, its 3D follows the run's angles, and a link opens it."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from urllib.parse import parse_qsl, urlsplit

import numpy as np
import pytest
from harness import open_tab, settle, widget
from hypothesis import given
from hypothesis import strategies as st
from scalejam_app import arm_model
from scalejam_app.arm_model import ArmState, parse_arm_query
from scalejam_app.arm_scene import arm_bounds
from scalejam_app.links import parse_shared
from scalejam_app.nesting import unnest
from scalejam_app.page import Hello, RecordingPage
from scalejam_app.plots import pick_indices
from scalejam_app.scene import SPRING_COLORS, frame_camera

from scalejam_core.arm import MAX_MODULES, Arm, ArmRunError, compare_patterns, run_arm
from scalejam_core.geometry.pose import STATE_COLORS
from scalejam_core.results import ScaleState


@pytest.fixture
def server(viser_server):
    return viser_server  # tests/conftest.py's: 127.0.0.1, port 0, stopped after the test


def _open(server, query: str = "", **kw):
    page = RecordingPage(hello_reply=Hello(query=query, tab="t1"))
    s = open_tab(server, page, preset="bending-straight", **kw)
    assert s.arm.wait_idle(120)
    return s, page


def _arm_on(s) -> None:
    s.arm.controls.mode.value = True  # viser runs the callbacks as for a client's update
    assert s.arm.wait_idle(120)


def _figure(s) -> dict:
    return json.loads(s.arm.tab.plot._plotly_json_str)


def _wait_for(cond: Callable[[], bool], s) -> None:
    """The runners idle, then ``cond`` holds (the arm's runs are the tab's own thread)."""
    settle(s)
    assert s.arm.wait_idle(120)
    assert cond()


def _protocol(s, arm: Arm):
    p = s.state.protocol
    return arm_model.default_protocol(arm, steps_per_cycle=p.steps_per_cycle, cycles=p.cycles)


def test_arm_mode_shows_the_cores_pattern_beside_none(server):
    s, page = _open(server)
    try:
        assert s.arm.latest is None and not s.arm.tab.plot.visible  # off until asked for
        assert not [c for c in page.calls if c[0] == "showTab"]
        _arm_on(s)
        assert [c for c in page.calls if c[0] == "showTab"] == [("showTab", (s.arm.tab.tab_id,))]
        arm = Arm.stack(3)
        cmp = compare_patterns(arm, ["proximal"], tension=1.5, protocol=_protocol(s, arm))
        prox, none = cmp.results["proximal"], cmp.results["none"]
        fig = _figure(s)
        lines = [t for t in fig["data"] if t["mode"] == "lines"]
        assert [t["name"] for t in lines] == ["proximal (jammed 1)", "none jammed"]
        idx = pick_indices(prox.t.size)
        for trace, run in zip(lines, (prox, none), strict=True):
            np.testing.assert_allclose(trace["x"], run.displacement[idx] * 1e3, rtol=1e-12)
            np.testing.assert_allclose(trace["y"], run.force[idx] * 1e3, rtol=1e-12)
        assert fig["layout"]["title"]["text"].startswith("Arm: tip hysteresis")
        table = s.arm.tab.metrics.content
        ratio = cmp.ratios["proximal"]
        assert f"| peak force | {prox.metrics.peak_force_N * 1e3:.3g} mN | " \
               f"{none.metrics.peak_force_N * 1e3:.3g} mN | {ratio.peak_force:.3g}× |" in table
        assert f"{prox.tip_stiffness_N_per_m:.3g} N/m" in table
        assert "nan" not in table.lower() and "nan" not in s.arm.tab.plot._plotly_json_str
        rows = [r for r in s.arm.tab.modules.content.splitlines() if r.startswith("| ") and
                r[2].isdigit()]
        assert len(rows) == 3
        for i, (row, m) in enumerate(zip(rows, prox.modules, strict=True)):
            cells = [c.strip() for c in row.strip("|").split("|")]
            assert cells[:4] == [str(i + 1), "yes" if i == 0 else "no",
                                 "1.5" if i == 0 else "0", "yes" if m.slipped else "no"]
            # shown to three significant digits, as every table (app.tables.DIGITS)
            assert cells[4] == f"{m.friction_energy_J * 1e3:.3g}"
            assert cells[5] == f"{m.damping_energy_J * 1e3:.3g}"
        assert prox.modules[0].slipped and not prox.modules[1].slipped  # what the rows say
        assert not s.view.visible and s.arm.scene.visible  # the arm replaces the module in 3D
    finally:
        s.close()


def test_each_control_changes_the_arm_and_the_run_follows(server):
    s, _ = _open(server)
    try:
        _arm_on(s)
        c = s.arm.controls
        c.jam[2].value = True  # module 3 too
        c.tension[2].value = 2.5
        c.modules.value = 4
        _wait_for(lambda: s.arm.latest.computed.state.modules == 4, s)
        assert s.arm.state == ArmState(4, frozenset({1, 3}), (1.5, 1.5, 2.5, *(1.5,) * 5))
        assert c.jam[3].visible and not c.jam[4].visible
        assert c.pattern.value == "(as ticked)"
        arm = Arm.stack(4, jam=[1, 3])
        arm = dataclasses.replace(arm, modules=tuple(
            dataclasses.replace(m, f_t=2.5) if i == 2 else m for i, m in enumerate(arm.modules)))
        direct = run_arm(arm, _protocol(s, arm))
        shown = s.arm.latest.computed.result
        np.testing.assert_array_equal(shown.force, direct.force)
        assert [m.f_t_N for m in shown.modules] == [1.5, 0.0, 2.5, 0.0]
        c.pattern.value = "distal"
        _wait_for(lambda: s.arm.latest.computed.state.jam == {4}, s)
        assert [h.value for h in c.jam[:4]] == [False, False, False, True]
        assert "distal (jammed 4)" in s.arm.tab.plot._plotly_json_str
        c.modules.value = 2  # the jammed module 4 goes with it
        _wait_for(lambda: s.arm.latest.computed.state.modules == 2, s)
        assert s.arm.state.jam == frozenset() and c.pattern.value == "none"
        lines = [t for t in _figure(s)["data"] if t["mode"] == "lines"]
        assert [t["name"] for t in lines] == ["none jammed"]  # none beside itself: one curve
    finally:
        s.close()


def test_refusals_name_the_reason_and_keep_the_last_good_state(server):
    s, page = _open(server)
    try:
        _arm_on(s)
        good, shown = s.arm.state, s.arm.latest
        c = s.arm.controls
        c.tension[0].value = 29.0  # rho = a/c >= 1: section 12 refuses the lagged step
        assert page.notes[-1][1] == "Refused"
        assert "module 1: rho" in page.notes[-1][2] and "Nothing was changed" in page.notes[-1][2]
        c.modules.value = MAX_MODULES + 1
        assert "modules = 9; an arm has 1 to 8" in page.notes[-1][2]
        assert s.arm.state == good and c.tension[0].value == 1.5 and c.modules.value == 3
        assert s.arm.wait_idle(60) and s.arm.latest is shown  # nothing recomputed
        assert "nan" not in s.arm.tab.metrics.content.lower()
    finally:
        s.close()


def test_the_tabs_budget_prices_modules_and_both_runs(server):
    p = 2001  # samples of one cycle at the preset's 2000 steps
    s, page = _open(server, budget=3 * 2 * p)  # three modules, the pattern and none: just
    try:
        _arm_on(s)
        assert s.arm.latest is not None
        s.arm.controls.modules.value = 4
        assert page.notes[-1][1] == "Refused"
        assert f"{4 * 2 * p:,} samples x modules x 2 runs" in page.notes[-1][2]
        assert f"budget per tab is {3 * 2 * p:,}" in page.notes[-1][2]
        assert s.arm.state.modules == 3 and s.arm.latest.computed.state.modules == 3
    finally:
        s.close()


def test_an_arm_that_curls_says_which_module_and_step(server, monkeypatch):
    s, page = _open(server)
    try:
        _arm_on(s)
        shown = s.arm.latest
        wide = arm_model.default_protocol

        def stroke_60mm(arm, **kw):  # the core's protocol, at a stroke that curls the arm
            return dataclasses.replace(wide(arm, **kw), amplitude=0.06)

        monkeypatch.setattr(arm_model, "default_protocol", stroke_60mm)
        with pytest.raises(ArmRunError) as expected:
            run_arm(Arm.stack(3, jam=[1, 2]), stroke_60mm(Arm.stack(3)))
        s.arm.controls.jam[1].value = True
        _wait_for(lambda: page.notes[-1][1] == "Arm not computed", s)
        body = page.notes[-1][2]
        assert str(expected.value) in body and f"module {expected.value.module + 1}" in body
        assert f"at step {expected.value.step}" in body
        assert "last good result stays" in body and s.arm.latest is shown
    finally:
        s.close()


def test_the_3d_poses_each_module_at_the_instant_shown(server):
    s, _ = _open(server)
    try:
        _arm_on(s)
        r = s.arm.latest.computed.result
        for k in (0, 700, r.t.size - 1):
            s.w.time.value = k  # the View folder's time step, as a scrub sends it
            assert s.arm.wait_idle(60)
            turn = 0.0
            for i, m in enumerate(r.modules):
                pos, wxyz = s.arm.scene.placement(i)
                assert 2.0 * math.atan2(wxyz[2], wxyz[0]) == pytest.approx(turn, abs=1e-6)
                turn += float(m.angle[k])
            if k:  # the tip's sideways stroke: the arm leans toward +x as the run pushes
                assert pos[0] > 0.0
            state = int(r.modules[0].state[k])
            colors = s.arm.scene.scale_colors(0)
            if state in STATE_COLORS:
                assert (colors == STATE_COLORS[ScaleState(state)]).all()
            assert (s.arm.scene.scale_colors(1) == STATE_COLORS[ScaleState.FREE]).all()
        assert s.arm.scene.spring_color(0) == SPRING_COLORS["jammed"]
        assert s.arm.scene.spring_color(1) == SPRING_COLORS["unjammed"]
        s.w.dark.value = True  # the View folder's theme restyles the Arm plot too
        assert s.arm.wait_idle(60)
        assert _figure(s)["layout"]["paper_bgcolor"] == "#1a1b1e"
    finally:
        s.close()


def test_a_link_opens_the_arm_and_the_address_follows_its_edits(server):
    s, page = _open(server, "?preset=bending-straight&arm=4&jam=2,4&f_t2=3")
    try:
        assert s.arm.on and s.arm.latest is not None
        assert s.arm.state == ArmState(4, frozenset({2, 4}), (1.5, 3.0, *(1.5,) * 6))
        assert s.arm.controls.mode.value and s.arm.controls.tension[1].value == 3.0
        assert s.arm.tab.tab_id and ("showTab", (s.arm.tab.tab_id,)) in page.calls  # its tab
        queries = [a[0] for f, a in page.calls if f == "setQuery"]
        assert queries and all("arm=4&jam=2,4&f_t2=3" in q for q in queries)
        assert not [n for n in page.notes if n[0] == "warning"]  # nothing refused
        geoms = s.arm.latest.geoms  # the camera frames the arm, not the hidden module pair
        assert page.cameras[-1] == frame_camera(arm_bounds(geoms), 1.6, 1.0)
        s.arm.controls.jam[0].value = True
        settle(s)
        assert s.arm.wait_idle(60)
        last = [a[0] for f, a in page.calls if f == "setQuery"][-1]
        assert last.endswith("arm=4&jam=1,2,4&f_t2=3") and last.startswith("preset=")
        assert s.w.link.value.endswith(last)
        s.copy_link(None)  # "Copy link" carries the arm too
        copied = [a[0] for f, a in page.calls if f == "copy"][-1]
        assert parse_qsl(urlsplit(copied).query) == parse_qsl(last)
        s.arm.controls.mode.value = False  # off: the address is the single module's again
        assert [a for f, a in page.calls if f == "showTab"][-1] == ("",)  # no tab asked for
        last = [a[0] for f, a in page.calls if f == "setQuery"][-1]
        assert "arm=" not in last and s.view.visible and not s.arm.scene.visible
        pair = s.display.framed(s.latest)  # and the camera the module pair again
        assert page.cameras[-1] == frame_camera(pair, 1.6, 1.0)
        s.arm.controls.mode.value = True  # on again, the same arm: the camera frames it again
        assert s.arm.wait_idle(60)
        assert page.cameras[-1] == frame_camera(arm_bounds(geoms), 1.6, 1.0)
    finally:
        s.close()


@pytest.mark.parametrize(("query", "why"), [
    ("?arm=9", "modules = 9; an arm has 1 to 8"),
    ("?arm=3&f_t2=abc", "f_t2 = 'abc' is not a number"),
    ("?arm=3&f_t1=-2", "f_t1 = -2"),
    ("?arm=2&jam=3", "jam: module 3 is not a module number of this arm"),
    ("?jam=1", "without arm=N"),
])
def test_a_bad_arm_link_is_refused_by_name(server, query, why):
    s, page = _open(server, query)
    try:
        warned = [n for n in page.notes if n[1] == "Some of the link was refused"]
        assert warned and why in warned[0][2]
        assert "nan" not in s.arm.tab.metrics.content.lower()
        if query != "?jam=1":  # arm=N opens the arm, the defaults standing for the rest
            assert s.arm.on and s.arm.latest is not None
    finally:
        s.close()


def test_parse_shared_keeps_the_arm_apart_from_the_scenario():
    link = parse_shared("preset=bending-straight&f_t=3&arm=2&jam=none&f_t2=4")
    assert link.query == "preset=bending-straight&f_t=3"
    assert link.arm == "arm=2&jam=none&f_t2=4"
    state, errors = parse_arm_query(link.arm)
    assert errors == [] and state == ArmState(2, frozenset(), (1.5, 4.0, *(1.5,) * 6))
    # a slack module may hold any valid tension; a jammed one is refused by section 12 (rho)
    state, errors = parse_arm_query("arm=3&f_t1=29&jam=2")
    assert errors == [] and state.jam == {2} and state.tensions[0] == 29.0
    state, errors = parse_arm_query("arm=3&f_t2=29&jam=2")
    assert len(errors) == 1 and "module 2: rho" in errors[0] and state.tensions[1] == 1.5


@given(n=st.integers(1, MAX_MODULES), jam=st.sets(st.integers(1, MAX_MODULES)),
       tensions=st.lists(st.sampled_from([0.0, 0.5, 1.5, 2.25, 3.0]), min_size=MAX_MODULES,
                         max_size=MAX_MODULES))
def test_an_arm_state_round_trips_through_its_query(n, jam, tensions):
    state = ArmState(n, frozenset(k for k in jam if k <= n), tuple(tensions))
    back, errors = parse_arm_query(state.to_query())
    assert errors == []
    assert (back.modules, back.jam, back.tensions[:n]) == (n, state.jam, state.tensions[:n])


def test_the_arm_runs_at_the_protocol_folders_steps(server):
    s, _ = _open(server)
    try:
        _arm_on(s)
        widget(s, "auto_steps").value = False
        widget(s, "steps").value = 1000.0
        _wait_for(lambda: s.arm.latest.computed.protocol.steps_per_cycle == 1000, s)
        assert s.arm.latest.computed.result.t.size == 1001
        assert "(1000 steps per cycle, 1 cycle;" in s.arm.tab.metrics.content
    finally:
        s.close()


def _review(s, page) -> str:
    s.export("review")
    (name,) = [n for n in page.files if n.endswith("-review.html")]
    return page.files.pop(name).decode()


def _data(text: str) -> dict:
    start = text.index('id="scalejam-data">') + len('id="scalejam-data">')
    return json.loads(text[start:text.index("</script>", start)])


def test_the_review_in_arm_mode_carries_the_arm_and_the_line_that_reruns_it(server, capsys):
    s, page = _open(server, "?preset=bending-straight&arm=3&jam=1,3&f_t3=2.5")
    try:
        s.arm.set_mode(False)
        assert "id='arm'" not in _review(s, page) and "arm" not in _data(_review(s, page))
        s.arm.set_mode(True)
        s.arm.pin()  # A: this arm
        assert s.arm.wait_idle(60)
        text = _review(s, page)
        assert "<h3>Pinned arms</h3>" in text and "<td>A</td><td>3</td><td>1+3</td>" in text
        shown = s.arm.latest.computed
        assert "<h2 id='arm'>An arm of 3 modules (extension)</h2>" in text
        peak = shown.result.metrics.peak_force_N * 1e3
        assert f"<td>peak force</td><td>{peak:.3g} mN</td>" in text
        assert "<td>3</td><td>yes</td><td>2.5</td>" in text  # module 3's row
        command = "scalejam arm --modules 3 --jam 1,3 --steps 2000 --set 1:f_t=1.5 " \
                  "--set 3:f_t=2.5"
        assert f"<td>{command}</td>" in text and "Plotly.newPlot('plot-arm'" in text
        assert "arm=3&amp;jam=1,3&amp;f_t3=2.5" in text  # the explorer link, escaped
        doc = _data(text)["arm"]
        assert doc["command"] == command and doc["pattern"]["peak_force_N"] == \
            shown.result.metrics.peak_force_N
        from scalejam_core.cli import main

        capsys.readouterr()
        assert main([*command.split()[1:], "--json"]) == 0  # the line reruns the same arm
        cli = json.loads(capsys.readouterr().out)
        assert cli["pattern"]["peak_force_N"] == shown.result.metrics.peak_force_N
        assert cli["none"]["loop_energy_J"] == shown.none.metrics.loop_energy_J
        assert [m["f_t_N"] for m in cli["modules"]] == [1.5, 0.0, 2.5]
    finally:
        s.close()


def _rows(markdown: str) -> dict[str, list[str]]:
    """A markdown table's rows by their first cell."""
    out = {}
    for line in markdown.splitlines()[4:]:  # after the title, a blank, the head and "---"
        cells = [c.strip() for c in line.strip("|").split("|")]
        out[cells[0]] = cells[1:]
    return out


def test_pinned_arms_compare_their_tip_metrics_with_the_arm_on_screen(server):
    s, page = _open(server)
    try:
        _arm_on(s)
        c = s.arm.controls
        assert "No pinned arms" in s.arm.tab.pins.content and c.unpin.disabled
        c.pin.value = True  # a click (viser runs a button's callbacks on any assignment)
        assert c.pin.label == "Pin this arm as B" and not c.unpin.disabled
        c.pattern.value = "distal"
        c.pin.value = True  # B: distal
        c.pattern.value = "all"
        c.tension[1].value = 2.0
        _wait_for(lambda: len(s.arm.latest.computed.pins) == 2
                  and s.arm.latest.computed.state.pattern == "all", s)
        arm = Arm.stack(3)
        cmp = compare_patterns(arm, ["proximal", "distal"], tension=1.5,
                               protocol=_protocol(s, arm))
        rows = _rows(s.arm.tab.pins.content)
        assert list(rows) == ["now", "A", "B"]
        for pin, name in (("A", "proximal"), ("B", "distal")):
            r, ratio = cmp.results[name], cmp.ratios[name]
            assert rows[pin][:5] == ["3", name, "1.5", f"{r.metrics.peak_force_N * 1e3:.3g}",
                                     f"{ratio.peak_force:.3g}×"]
        assert rows["now"][:3] == ["3", "all", "1.5,2,1.5"]
        lines = {t["name"]: t for t in _figure(s)["data"] if t["mode"] == "lines"}
        a = lines["A: proximal (jammed 1), 3 modules"]
        assert a["line"]["dash"] == "dash" and lines["B: distal (jammed 3), 3 modules"][
            "line"]["dash"] == "dot"
        prox = cmp.results["proximal"]
        np.testing.assert_allclose(a["y"], prox.force[pick_indices(prox.t.size)] * 1e3,
                                   rtol=1e-12)
        for _ in range(2):
            c.pin.value = True  # C, D
        assert c.pin.disabled and c.pin.label == "Four pinned"
        s.arm.pin()
        assert page.notes[-1][1] == "Four arms pinned already"
        c.unpin.value = True
        _wait_for(lambda: not s.arm.latest.computed.pins, s)
        assert "No pinned arms" in s.arm.tab.pins.content and c.pin.label == "Pin this arm as A"
    finally:
        s.close()


def test_pinned_arms_count_against_the_tabs_budget(server):
    p = 2001
    s, page = _open(server, budget=2 * 3 * 2 * p)  # the arm and one pin of three modules
    try:
        _arm_on(s)
        s.arm.pin()
        assert s.arm.pins and s.arm.pins[0][0] == "A"
        s.arm.pin()
        assert page.notes[-1][1] == "Not pinned"
        assert f"{3 * 3 * 2 * p:,} samples x modules x 2 runs" in page.notes[-1][2]
        assert "2 pinned arm(s)" in page.notes[-1][2] and len(s.arm.pins) == 1
        s.arm.controls.modules.value = 4  # with the pin: over the budget
        assert page.notes[-1][1] == "Refused" and "fewer pins" in page.notes[-1][2]
        assert s.arm.state.modules == 3
    finally:
        s.close()


def _copied(page) -> str:
    return [a[0] for f, a in page.calls if f == "copy"][-1]


def test_copy_link_carries_the_pinned_arms_and_a_link_or_a_reload_restores_them(server):
    s, page = _open(server, "?preset=bending-straight&arm=3&jam=1")
    try:
        s.arm.pin()  # A: proximal
        s.arm.controls.pattern.value = "distal"
        s.arm.controls.tension[2].value = 2.5
        s.arm.pin()  # B: distal at 2.5 N
        assert s.arm.wait_idle(60)
        pinned = list(s.arm.pins)
        assert [n for n, _ in pinned] == ["A", "B"] and pinned[1][1].tensions[2] == 2.5
        s.copy_link(None)
        query = urlsplit(_copied(page)).query
        items = dict(unnest(k, v) for k, v in parse_qsl(query))
        assert items["armpin.A"] == "arm=3&jam=1" and items["armpin.B"] == "arm=3&jam=3&f_t3=2.5"
        assert "pins arm A, arm B" in page.notes[-1][2]
        stored = dict(page.storage)
    finally:
        s.close()
    s2, page2 = _open(server, "?" + query)  # a fresh tab opens the link: the same pins
    try:
        assert s2.arm.pins == pinned and not [n for n in page2.notes if n[0] == "warning"]
        assert [n for n, _ in s2.arm.latest.computed.pins] == ["A", "B"]
        assert "| B | 3 | distal |" in s2.arm.tab.pins.content
        s2.arm.pin()  # the next free name
        assert [n for n, _ in s2.arm.pins] == ["A", "B", "C"]
    finally:
        s2.close()
    page3 = RecordingPage(hello_reply=Hello(query="?preset=bending-straight&arm=3", tab="t1"))
    page3.storage.update(stored)  # a reload of the first tab: its stored pins come back
    s3 = open_tab(server, page3, preset="bending-straight")
    try:
        assert s3.arm.wait_idle(120) and s3.arm.pins == pinned
        s3.arm.unpin()
        assert parse_qsl(page3.storage["scalejam.armpins.t1"]) == []
    finally:
        s3.close()


def test_bad_arm_pins_in_a_link_are_refused_by_name(server):
    bad = "?preset=bending-straight&arm=3&armpin.A=arm%3D9&armpin.Z=arm%3D2" \
          "&armpin.B=garbage&armpin.C=arm%3D2%26jam%3D1"
    s, page = _open(server, bad)
    try:
        (warned,) = [n[2] for n in page.notes if n[1] == "Some of the link was refused"]
        assert "arm pin A refused: arm: modules = 9; an arm has 1 to 8" in warned
        assert "arm pin 'Z' refused: an arm pin is one of A, B, C, D" in warned
        assert "arm pin B refused: 'garbage' is not an arm's query" in warned
        assert [(n, p.modules, p.pattern) for n, p in s.arm.pins] == [("C", 2, "proximal")]
        assert s.arm.on and [n for n, _ in s.arm.latest.computed.pins] == ["C"]
    finally:
        s.close()


def test_a_copied_link_too_long_for_its_arm_pins_carries_the_arm_alone():
    from scalejam_app.arm_model import arm_pins_query
    from scalejam_app.links import MAX_LINK_CHARS, copy_link
    from scalejam_app.share import copy_shared_link

    from scalejam_core.scenario import Scenario

    state = Scenario.from_preset("bending-straight")
    pins = (("A", ArmState(2)), ("B", ArmState(4, frozenset({1, 4}))))
    origin = "http://127.0.0.1:9"
    link, whole = copy_link(origin, state, (), None, "arm=3&jam=1", arm_pins_query(pins))
    items = dict(unnest(k, v) for k, v in parse_qsl(urlsplit(link).query))
    assert whole and items["armpin.B"] == "arm=4&jam=1,4"
    long_origin = origin + "/" + "x" * (MAX_LINK_CHARS - len(link) + 10)
    link, whole = copy_link(long_origin, state, (), None, "arm=3&jam=1", arm_pins_query(pins))
    assert not whole and "armpin" not in link and "arm=3&jam=1" in link
    page = RecordingPage()
    copy_shared_link(page, long_origin, state, (), None, "arm=3&jam=1", pins)
    assert page.notes[0][1] == "Link too long" and "(without pins)" in page.notes[-1][2]


def test_undo_and_redo_walk_the_arms_edits_and_the_scenarios_in_order(server):
    s, page = _open(server, "?preset=bending-straight&arm=3&jam=1")
    try:
        assert not s.history.can_undo  # the link's arm is the start, not a step
        c = s.arm.controls
        c.jam[2].value = True  # 1: module 3 jammed too
        c.tension[0].value = 2.0  # 2: module 1 at 2 N
        widget(s, "auto_steps").value = False  # 3: the scenario's
        c.mode.value = False  # 4: arm mode off
        _wait_for(lambda: not s.w.undo.disabled, s)
        start = ArmState(3, frozenset({1}))
        states = [start, start.with_jam(3, True), start.with_jam(3, True).with_tension(1, 2.0)]
        s.undo()  # 4: the arm is on again, as it was
        assert s.arm.on and s.arm.state == states[2] and c.mode.value
        s.undo()  # 3: the scenario's step; the arm stays
        settle(s)
        assert s.state.auto_steps and s.arm.state == states[2]
        s.undo()  # 2
        assert s.arm.state == states[1] and c.tension[0].value == 1.5 and s.state.auto_steps
        s.undo()  # 1: the link's arm
        _wait_for(lambda: s.arm.latest.computed.state == states[0], s)
        assert [h.value for h in c.jam[:3]] == [True, False, False] and s.w.undo.disabled
        assert [a[0] for f, a in page.calls if f == "setQuery"][-1].endswith("arm=3&jam=1")
        s.undo()  # nothing before the start
        assert s.arm.state == states[0]
        s.redo()
        s.redo()
        _wait_for(lambda: s.arm.latest.computed.state == states[2], s)
        assert c.jam[2].value and c.tension[0].value == 2.0 and not s.w.redo.disabled
        s.redo()  # 3 again: the scenario's
        settle(s)
        assert not s.state.auto_steps and s.arm.on
        s.redo()  # 4: off again
        assert not s.arm.on and not c.mode.value and s.view.visible and s.w.redo.disabled
        c.mode.value = True
        c.pattern.value = "all"  # a new edit forks: no redo
        assert s.arm.state.jam == {1, 2, 3} and s.w.redo.disabled and not s.w.undo.disabled
    finally:
        s.close()
