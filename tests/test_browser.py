"""The explorer in a real browser: Debian's Chromium (SwiftShader WebGL) driven by Playwright.

Each test is what a user does: type into boxes, drag, switch readings and presets, pin,
undo, share a link, download, open the review from disk. On a machine without Chromium these
skip with a message saying how to enable them; in CI (``CI`` set) they fail instead, because
.ci/run installs Chromium.
"""

from __future__ import annotations

import json
import os
import re
import time
from contextlib import contextmanager
from pathlib import Path

import pytest
from browser import (
    ENABLE_HINT,
    FIND_INPUT,
    MAX_TRIANGLES,
    PLOTS_READY,
    RESOLUTION,
    chromium_page,
    unavailable_reason,
)
from scalejam_app.links import shared_query
from scalejam_app.server import Explorer

from scalejam_core.paramfile import Pin
from scalejam_core.scenario import Scenario

ARTIFACTS = Path(os.environ.get("SCALEJAM_ARTIFACTS", Path(__file__).resolve().parents[1]
                                / "artifacts"))
# Console messages SwiftShader and three.js print that are not errors of this app.
BENIGN = ("GL Driver Message", "THREE.Clock", "GPU stall")
HYST = "() => document.querySelector('.js-plotly-plot')"
WAIT = 120_000  # [ms] generous: the machine may be busy; nothing here is a speed claim

reason = unavailable_reason()
if reason is not None:
    if os.environ.get("CI"):
        pytest.fail(f"browser tests cannot run in CI: {reason}", pytrace=False)
    pytest.skip(f"{reason}; {ENABLE_HINT}", allow_module_level=True)


@pytest.fixture(scope="module")
def explorer():
    # not fast_render: the tab must find out about the software renderer on its own
    ex = Explorer(host="127.0.0.1", port=0)
    yield ex
    ex.stop()


def _session(ex: Explorer):
    s = ex.sessions[max(ex.sessions)]
    assert s.wait_ready(60)
    return s


# Every text added to the page, kept from its first frame (``window.scalejamSeen``): a
# notification that closed itself before the test looked (a busy machine) is still seen.
SEEN = """(() => { const seen = window.scalejamSeen = [];
  new MutationObserver((ms) => { for (const m of ms) for (const n of m.addedNodes)
    if (n.textContent && seen.length < 2000) seen.push(n.textContent); })
  .observe(document, {childList: true, subtree: true}); })();"""


# How many inputs the page holds the moment its first plot has its data (before any frame):
# ``window.scalejamFirstInputs``.
FIRST_INPUTS = """(() => { window.scalejamFirstInputs = null;
  new MutationObserver((_, obs) => { const g = document.querySelector('.js-plotly-plot');
    if (g && g.data && g.data.length) { obs.disconnect();
      window.scalejamFirstInputs = document.querySelectorAll('input').length; } })
  .observe(document, {childList: true, subtree: true}); })();"""


def seen(page, text: str) -> None:
    """Wait until ``text`` has been on the page (it may have gone since)."""
    page.wait_for_function("(t) => window.scalejamSeen.some((s) => s.includes(t))", arg=text,
                           timeout=WAIT)


@contextmanager
def opened(ex: Explorer, query: str = "", size=(1600, 1000)):
    """A fresh browser on the explorer; yields (page, session, console problems)."""
    problems: list[str] = []
    with chromium_page(size) as page:
        page.add_init_script(SEEN)
        page.add_init_script(FIRST_INPUTS)
        page.on("console", lambda m: problems.append(f"{m.type}: {m.text}")
                if m.type == "error" and not any(b in m.text for b in BENIGN) else None)
        page.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
        before = set(ex.sessions)
        page.goto(f"http://127.0.0.1:{ex.port}/{query}")
        page.wait_for_function(PLOTS_READY, timeout=WAIT)
        deadline = time.monotonic() + 60
        while not set(ex.sessions) - before and time.monotonic() < deadline:
            page.wait_for_timeout(50)
        s = _session(ex)
        page.wait_for_function("() => window.scalejam !== undefined", timeout=WAIT)
        yield page, s, problems


def box(page, label: str):
    page.wait_for_function(f"(l) => ({FIND_INPUT})(l)", arg=label, timeout=WAIT)
    return page.locator(f"[data-test='{label}']")


def typed(page, label: str, text: str, *, enter: bool = True):
    b = box(page, label)
    b.click()
    b.press("Control+a")
    b.type(text, delay=60)
    if enter:
        b.press("Enter")
    return b


def plot_names(page) -> list[str]:
    return page.evaluate(f"() => ({HYST})().data.map(t => t.name)")


def wait_plot(page, needle: str) -> None:
    page.wait_for_function(f"(n) => ({HYST})().data.some(t => t.name.includes(n))",
                           arg=needle, timeout=WAIT)


def idle(s) -> None:
    assert s.runner.wait_idle(60)


def test_typing_commits_exactly_what_was_typed(explorer):
    """Issue 10.1: "0.3" became 0.303; "0.12" became 0.123; "0" was refused mid-typing;
    "1e3" became 13; "abc" left an empty box."""
    with opened(explorer) as (page, s, problems):
        page.get_by_text("Friction", exact=True).click()
        b = typed(page, "static friction mu_s", "0.3")
        deadline = time.monotonic() + 60
        while s.state.design.friction.mu_s != 0.3 and time.monotonic() < deadline:
            page.wait_for_timeout(50)
        idle(s)
        assert s.state.design.friction.mu_s == 0.3 and b.input_value() == "0.3"
        # a pause commits nothing (issue 16.1); leaving the box does. The first keystroke
        # "0" (below mu_c) is never judged alone
        b = typed(page, "static friction mu_s", "0.02", enter=False)
        page.wait_for_timeout(1500)
        idle(s)
        assert s.state.design.friction.mu_s == 0.3 and b.input_value() == "0.02"
        page.keyboard.press("Tab")
        deadline = time.monotonic() + 60
        while s.state.design.friction.mu_s != 0.02 and time.monotonic() < deadline:
            page.wait_for_timeout(50)
        idle(s)
        assert s.state.design.friction.mu_s == 0.02 and b.input_value() == "0.02"
        assert page.get_by_text("refused").count() == 0
        # scientific notation: 1e3 is 1000, shown, committed, and the slider reaches it
        b = typed(page, "wire tension f_t [N]", "1e3")
        wait_plot(page, "jammed (1000 N)")
        assert b.input_value() == "1000" and s.controls.handles["f_t"].max >= 1000
        seen(page, "unusual value")
        # letters leave the box showing the value in force, not an empty box
        page.get_by_text("Protocol", exact=True).click()
        b = typed(page, "cycle time t_f [s]", "abc", enter=False)
        page.keyboard.press("Tab")
        page.wait_for_function("(l) => document.querySelector(`[data-test='${l}']`).value "
                               "=== '120'", arg="cycle time t_f [s]", timeout=WAIT)
        # a refused committed value says why and shows the last good one
        typed(page, "static friction mu_s", "0.005")
        seen(page, "must not exceed")
        page.wait_for_function("(l) => document.querySelector(`[data-test='${l}']`).value "
                               "=== '0.02'", arg="static friction mu_s", timeout=WAIT)
        assert s.state.design.friction.mu_s == 0.02
        assert not problems, problems


def test_the_collapsed_folders_controls_mount_after_the_first_plot(explorer):
    """Issue 16.4: every folder's controls were mounted before the first plot, collapsed or
    not (140 inputs, 0.8 s of the page's main thread in SwiftShader). Now only the open
    folders' are; the rest come once the page reports its plot, and work as before."""
    with opened(explorer) as (page, s, problems):
        page.wait_for_function("() => window.scalejamFirstInputs !== null", timeout=WAIT)
        first = page.evaluate("window.scalejamFirstInputs")
        assert 0 < first <= 40, first  # Case and Actuation: 22 in viser 1.1.1
        page.wait_for_function("() => document.querySelectorAll('input').length > 100",
                               timeout=WAIT)
        page.get_by_text("Friction", exact=True).click()
        typed(page, "static friction mu_s", "0.05")
        page.wait_for_function("(l) => document.querySelector(`[data-test='${l}']`).value "
                               "=== '0.05'", arg="static friction mu_s", timeout=WAIT)
        idle(s)
        assert s.state.design.friction.mu_s == 0.05
        # a lazy folder's label column is as wide as an open folder's at the same depth
        # (viser narrows it per folder, the hidden unlabelled one too: 5.975 against 6.6125 em)
        widths = page.evaluate(LABEL_WIDTHS, ["static friction mu_s", "wire tension f_t [N]"])
        assert widths[0] == widths[1] and widths[0] > 0, widths
        assert not problems, problems


# The label column's width in px of each control named (label text -> LabeledInput's box).
LABEL_WIDTHS = """(names) => names.map((n) => { const lab = [...document.querySelectorAll(
  'label[for]')].find((l) => l.textContent.trim() === n);
  return lab ? lab.parentElement.parentElement.getBoundingClientRect().width : -1; })"""


def test_a_software_renderer_switches_the_tab_to_the_fast_path(explorer):
    """Issue 10.2: under SwiftShader the default renderer took 20-28 s per typed value."""
    with opened(explorer) as (page, s, problems):
        assert s.fast  # the tab reported SwiftShader; no --fast-render was given
        seen(page, "Software rendering")  # the toast closes itself after 6 s
        assert s.w.quality.value is False
        tri = page.evaluate(MAX_TRIANGLES, [1000, 30_000])
        assert 1000 < tri < 60_000  # the coarse meshes are drawn
        # ... at 0.6 of the pixel ratio (app/web/explorer.js SOFTWARE_RESOLUTION)
        page.wait_for_function(RESOLUTION, arg=[0.55, 0.65], timeout=WAIT)
        typed(page, "wire tension f_t [N]", "12")
        wait_plot(page, "jammed (12 N)")  # how fast: benchmarks/bench_app.py
        s.w.quality.value = True  # "High-quality rendering": the full resolution again
        page.wait_for_function(RESOLUTION, arg=[0.95, 1.05], timeout=WAIT)
        assert not problems, problems


def test_switching_the_reading_keeps_the_users_values(explorer):
    """Issue 10.3: f_t = 15, then reading -> physics-corrected, and f_t was back at 10."""
    with opened(explorer) as (page, s, problems):
        typed(page, "wire tension f_t [N]", "15")
        wait_plot(page, "jammed (15 N)")
        box(page, "reading of the equations").click()
        page.get_by_role("option", name="physics-corrected").click()
        page.wait_for_function("() => document.title.includes('physics-corrected')",
                               timeout=WAIT)
        idle(s)
        assert s.state.reading == "physics-corrected" and s.state.design.load.f_t == 15.0
        assert box(page, "wire tension f_t [N]").input_value() == "15"
        assert page.get_by_text("softer than as published").count() >= 1
        assert not problems, problems


@pytest.mark.parametrize("size", [(1600, 1000), (1280, 800)])
def test_the_plot_and_metrics_are_beside_the_3d(explorer, size):
    """Issue 10.4: the plots sat at the bottom of a 2,000-3,000 px sidebar."""
    with opened(explorer, size=size) as (page, s, problems):
        w, h = size
        plot = page.locator(".js-plotly-plot").first.bounding_box()
        table = page.get_by_text("peak force", exact=True).first.bounding_box()
        canvas = page.locator("canvas").first.bounding_box()
        assert plot and table and canvas
        for b in (plot, table):
            assert 0 <= b["x"] and b["x"] + b["width"] <= w and 0 <= b["y"]
            assert b["y"] + b["height"] <= h  # in view without scrolling
            # beside the 3D, not on top of it
            assert b["x"] >= canvas["x"] + canvas["width"] - 1 or \
                b["x"] + b["width"] <= canvas["x"] + 1
        assert canvas["width"] >= 0.3 * w
        page.screenshot(path=str(ARTIFACTS / f"browser-layout-{w}x{h}.png"))
        # a wider pair of springs is re-framed, not pushed under a panel
        before = tuple(s.page.client.camera.position)
        page.get_by_text("Geometry", exact=True).click()
        typed(page, "mean coil diameter d_s [mm]", "55")
        idle(s)
        deadline = time.monotonic() + 60
        while tuple(s.page.client.camera.position) == before and time.monotonic() < deadline:
            page.wait_for_timeout(50)
        assert tuple(s.page.client.camera.position) != before
        assert not problems, problems


def test_pressure_shows_its_coefficients_and_says_when_it_does_nothing(explorer):
    """Issue 10.5: pressure did nothing in 3 of the 4 presets and a_k, a_s, c_int were hidden."""
    with opened(explorer, "?preset=bending-bent") as (page, _, problems):
        page.get_by_text("Pressure has no effect here").first.wait_for(timeout=WAIT)
        page.get_by_text("Pressure extension (illustrative)", exact=True).click()
        for label in ("stiffness gain a_k", "viscosity gain a_s", "added normal force c_int [N]",
                      "pressure scale p_max [kPa]"):
            assert box(page, label).input_value() == "0" or label.startswith("pressure")
        assert not problems, problems


def test_labels_read_as_words_and_hints_give_the_source(explorer):
    """Issue 10.6: bare symbols; "N" (steps) under "f_t [N]"; no hints."""
    with opened(explorer) as (page, _, problems):
        labels = page.evaluate("() => [...document.querySelectorAll('label')].map(l => "
                               "l.textContent.trim())")
        assert "wire tension f_t [N]" in labels and "f_t [N]" not in labels
        page.get_by_text("Protocol", exact=True).click()
        page.get_by_text("steps per cycle", exact=True).first.wait_for(timeout=WAIT)
        box(page, "wire tension f_t [N]").hover()  # viser's hint wraps the input
        page.get_by_text(re.compile("Source: Table 1")).first.wait_for(timeout=WAIT)
        assert not problems, problems


def test_the_picture_explains_itself(explorer):
    """Issue 10.7: no key, colours differing between 3D and plots, a white break marker,
    a tab titled "Viser", dark mode hidden and leaving the plots white."""
    with opened(explorer) as (page, _, problems):
        assert page.title() == "scalejam: tension (as-published)"
        data = page.evaluate(f"() => ({HYST})().data.map(t => [t.name, t.line && "
                             "t.line.color, t.marker && t.marker.color])")
        jam = next(d for d in data if d[0].startswith("jammed"))
        brk = next(d for d in data if d[0].startswith("break"))
        assert jam[1] == "#1f5fbf" and brk[2] not in ("white", "#ffffff", "#fff")
        page.get_by_text("View", exact=True).click()
        page.get_by_text("Key.").first.wait_for(timeout=WAIT)
        page.get_by_text("dark theme", exact=True).click()
        page.wait_for_function(f"() => ({HYST})()._fullLayout.plot_bgcolor === '#25262b'",
                               timeout=WAIT)
        page.wait_for_function("() => document.documentElement.getAttribute("
                               "'data-mantine-color-scheme') === 'dark'", timeout=WAIT)
        page.screenshot(path=str(ARTIFACTS / "browser-dark.png"))
        assert not problems, problems


def test_keyboard_reaches_every_folder_and_controls_are_labelled(explorer):
    """Issue 10.8: Tab never reached the folders; empty aria-labels; 3.3:1 labels; 8.9 px."""
    with opened(explorer) as (page, _, problems):
        page.wait_for_function("() => document.querySelectorAll('[data-scalejam-folder]')"
                               ".length >= 8", timeout=WAIT)
        page.locator("body").click(position={"x": 5, "y": 400})
        reached = set()
        for _ in range(120):
            page.keyboard.press("Tab")
            t = page.evaluate("() => document.activeElement && document.activeElement"
                              ".dataset.scalejamFolder ? document.activeElement.textContent"
                              ".trim() : null")
            if t:
                reached.add(t)
            if "Geometry" in reached:
                break
        assert "Geometry" in reached, reached
        page.keyboard.press("Enter")  # opens the focused folder
        page.wait_for_function(f"(l) => ({FIND_INPUT})(l)", arg="mean coil diameter d_s [mm]",
                               timeout=WAIT)
        empty = page.evaluate("() => [...document.querySelectorAll('[role=slider]')]"
                              ".filter(t => !t.getAttribute('aria-label')).length")
        assert empty == 0
        ratio, px = page.evaluate("""() => {
          const lab = [...document.querySelectorAll('label')].find(l =>
              l.textContent.trim() === 'wire tension f_t [N]').closest('p, div');
          const rgb = (s) => s.match(/[\\d.]+/g).slice(0, 3).map(Number);
          const lum = (c) => { const a = c.map(v => { v /= 255;
              return v <= 0.03928 ? v / 12.92 : ((v + 0.055) / 1.055) ** 2.4; });
              return 0.2126 * a[0] + 0.7152 * a[1] + 0.0722 * a[2]; };
          let bg = lab, bc = 'rgba(0, 0, 0, 0)';
          while (bg && (bc = getComputedStyle(bg).backgroundColor).includes('rgba(0, 0, 0, 0)'))
              bg = bg.parentElement;
          const L1 = lum(rgb(getComputedStyle(lab).color)), L2 = lum(rgb(bc || 'rgb(255,255,255)'));
          const mark = document.querySelector('.mantine-Slider-markLabel');
          return [(Math.max(L1, L2) + 0.05) / (Math.min(L1, L2) + 0.05),
                  parseFloat(getComputedStyle(mark).fontSize)];
        }""")
        assert ratio >= 4.5 and px >= 11
        assert not problems, problems


def test_feedback_is_one_click_and_honest(explorer, tmp_path):
    """Issue 10.9: two-step downloads; "File uploaded successfully" before a refusal; 500 N
    accepted without comment."""
    with opened(explorer) as (page, _, problems):
        page.get_by_text("Export", exact=True).click()
        with page.expect_download(timeout=WAIT) as dl:
            page.get_by_text("Download curves (CSV)").click()
        assert dl.value.suggested_filename == "scalejam-tension.csv"
        csv_path = tmp_path / "c.csv"
        dl.value.save_as(csv_path)
        head, first = csv_path.read_text().splitlines()[:2]
        assert "jammed_state" in head and "stick" in first  # states as words
        bad = tmp_path / "bad.json"
        bad.write_text('{"schema_version": 2, "preset": "nope"}')
        with page.expect_file_chooser(timeout=WAIT) as chooser:
            page.get_by_text("Load parameters (JSON)").click()
        chooser.value.set_files(str(bad))
        seen(page, "File refused")
        assert page.get_by_text("File uploaded successfully.").count() == 0
        typed(page, "wire tension f_t [N]", "500")
        seen(page, "unusual value")
        assert not problems, problems


def test_a_link_opens_its_scenario_and_the_address_follows(explorer):
    """Issue 11.3: links carry the scenario; a reload restores the tab's state."""
    q = "?preset=bending-bent&f_t=3&alpha=30&reading=physics-corrected"
    with opened(explorer, q) as (page, s, problems):
        wait_plot(page, "jammed (3 N)")
        assert s.state.reading == "physics-corrected" and s.state.design.load.f_t == 3.0
        assert box(page, "wire tension f_t [N]").input_value() == "3"
        assert box(page, "reading of the equations").input_value() == "physics-corrected"
        typed(page, "wire tension f_t [N]", "7")
        page.wait_for_function("() => location.search.includes('f_t=7')", timeout=WAIT)
        assert "token" not in page.url
        page.reload()
        page.wait_for_function(PLOTS_READY, timeout=WAIT)
        wait_plot(page, "jammed (7 N)")
        assert not problems, problems


def test_a_copied_links_pins_arrive_whole_in_a_fresh_browser(explorer):
    """A walk: pin A at 3 N, B at 1.2 N, Copy link, open it: both pins were the preset's 1.5 N
    (viser's client unescapes the address once on load; app/nesting.py)."""
    base = Scenario.from_preset("bending-bent")
    pins = (Pin("A", base.with_values({"f_t": 3.0})), Pin("B & co", base.with_values({"f_t": 1.2})))
    query = shared_query(base.with_values({"f_t": 0.5}), pins)
    with opened(explorer, "?" + query) as (page, s, problems):
        wait_plot(page, "jammed (0.5 N)")
        assert [(p.name, p.scenario.design.load.f_t) for p in s.pins] == [("A", 3.0),
                                                                          ("B & co", 1.2)]
        assert s.state.design.load.f_t == 0.5
        assert not problems, problems


def test_pin_a_then_change_shows_two_sets_of_curves_and_a_ratio(explorer):
    """Issue 11.2 and 11.5: pin A, change f_t, see both curves and a current/A column;
    undo then redo gives the same plot data."""
    with opened(explorer) as (page, _, problems):
        original = page.evaluate(f"() => JSON.stringify(({HYST})().data.map(t => t.y))")
        page.get_by_text("Compare (pins)", exact=True).click()
        page.get_by_text("Pin as A").click()
        page.get_by_text("Pin as B").first.wait_for(timeout=WAIT)
        typed(page, "wire tension f_t [N]", "5")
        wait_plot(page, "jammed (5 N)")
        names = plot_names(page)
        assert "A: jammed (10 N)" in names and "jammed (5 N)" in names
        page.get_by_role("tab", name="Compare").click()
        page.get_by_text("current/A").first.wait_for(timeout=WAIT)
        page.get_by_role("tab", name="Hysteresis").click()
        page.wait_for_function(PLOTS_READY, timeout=WAIT)
        five = page.evaluate(f"() => JSON.stringify(({HYST})().data.map(t => t.y))")
        # leave the box (a click on the 3D does not take the focus; in a box, Ctrl+Z is the
        # box's own undo), then the explorer's undo
        page.evaluate("() => document.activeElement && document.activeElement.blur()")
        page.keyboard.press("Control+z")  # undo the f_t change
        wait_plot(page, "jammed (10 N)")
        page.wait_for_function(f"() => !({HYST})().data.some(t => t.name === 'jammed (5 N)')",
                               timeout=WAIT)
        undone = page.evaluate(f"() => JSON.stringify(({HYST})().data.map(t => t.y))")
        page.keyboard.press("Control+Shift+z")
        wait_plot(page, "jammed (5 N)")
        redone = page.evaluate(f"() => JSON.stringify(({HYST})().data.map(t => t.y))")
        assert redone == five
        assert json.loads(undone)[:2] == json.loads(original)[:2]  # the current curves
        page.screenshot(path=str(ARTIFACTS / "browser-pins.png"))
        assert not problems, problems


def test_the_review_opens_from_disk_offline(tmp_path, capsys):
    """Issue 11.5: file:// with the network off; the 3D renders; the plots hold the data
    `scalejam simulate --json` prints for the same scenario; no console errors."""
    from scalejam_app.cli import main as app_main

    from scalejam_core.cli import main as core_main

    out = tmp_path / "review.html"
    assert app_main(["report", "bending-bent", "--set", "f_t=3", "--out", str(out)]) == 0
    assert core_main(["simulate", "bending-bent", "--set", "f_t=3", "--json"]) == 0
    printed = capsys.readouterr().out
    ref = json.loads(printed[printed.index("{"):])
    problems: list[str] = []
    with chromium_page((1400, 1000)) as page:
        page.context.set_offline(True)
        page.on("console", lambda m: problems.append(f"{m.type}: {m.text}")
                if m.type == "error" and not any(b in m.text for b in BENIGN) else None)
        page.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
        page.goto(out.as_uri())
        page.wait_for_function("() => document.querySelectorAll('.js-plotly-plot').length >= 2",
                               timeout=WAIT)
        scene = page.frames[1]
        scene.wait_for_function("() => !!window.__viserTestpoints", timeout=WAIT)
        assert scene.evaluate(MAX_TRIANGLES, [1000, 60_000]) > 1000
        brk = page.evaluate("() => document.querySelector('.js-plotly-plot').data"
                            ".find(t => t.name.startsWith('break')).y[0]")
        assert brk == pytest.approx(ref["jammed"]["break_force_N"] * 1e3, rel=1e-4)
        jam = page.evaluate("() => document.querySelector('.js-plotly-plot').data[0]")
        assert jam["name"] == "jammed (3 N)"
        assert max(jam["y"]) <= ref["jammed"]["peak_force_N"] * 1e3 * (1 + 1e-4)
        page.screenshot(path=str(ARTIFACTS / "browser-review.png"))
    assert not problems, problems
    assert re.search(r"\d", printed)


def test_a_click_on_the_design_map_sets_the_sliders_there(explorer):
    """Issue 13: a map around the current design; a click on a cell sets the sliders."""
    with opened(explorer) as (page, s, problems):
        page.get_by_text("Design map and robustness", exact=True).click()
        page.get_by_text("show the design map", exact=True).click()
        page.get_by_role("tab", name="Design map").click()
        gd = "[...document.querySelectorAll('.js-plotly-plot')].find(g => g.layout && " \
             "g.layout.title && String(g.layout.title.text).startsWith('Design map'))"
        page.wait_for_function(f"() => {{ const g = {gd}; return g && g.data.length === 2 && "
                               "g.dataset.scalejamMap === '1'; }", timeout=WAIT)
        m = s.latest.map
        i, j = 4, 19  # a cell away from the current design
        x, y = float(m.x_values[j]), float(m.y_values[i])
        px, py = page.evaluate(f"""([x, y]) => {{ const g = {gd}; const L = g._fullLayout;
            const r = g.getBoundingClientRect();
            return [r.left + L._size.l + L.xaxis.d2p(x), r.top + L._size.t + L.yaxis.d2p(y)]; }}""",
                               [x, y])
        page.mouse.click(px, py)
        deadline = time.monotonic() + 60
        while abs(s.state.value("alpha") - x) > 1e-6 and time.monotonic() < deadline:
            page.wait_for_timeout(50)
        idle(s)
        assert s.state.value("alpha") == pytest.approx(x)
        assert s.state.value("f_t") == pytest.approx(y)
        wait_plot(page, f"jammed ({s.state.design.load.f_t:g} N)")
        # the address holds the cell as its hover reads it (73.33, not 73.33333333333334)
        page.wait_for_function("(a) => new URLSearchParams(location.search).get('alpha') === a",
                               arg=f"{x:.4g}", timeout=WAIT)
        page.screenshot(path=str(ARTIFACTS / "browser-design-map.png"))
        assert not problems, problems


def test_a_measurement_is_overlaid_and_fitted(explorer, tmp_path):
    """Issue 12: upload a measured cycle, see its points, fit mu_s and mu_c, and the sliders
    take the fitted values with their errors."""
    from test_explorer_studies import _measured_csv

    from scalejam_core.scenario import Scenario

    path = tmp_path / "bench.csv"
    path.write_bytes(_measured_csv(Scenario.from_preset("tension"), 0.045, 0.015))
    with opened(explorer) as (page, s, problems):
        page.get_by_text("Fit to a measurement", exact=True).click()
        with page.expect_file_chooser(timeout=WAIT) as chooser:
            page.get_by_text("Upload measurement (CSV)").click()
        chooser.value.set_files(str(path))
        wait_plot(page, "measured:")
        page.get_by_role("button", name="Fit", exact=True).click()
        seen(page, "Fit done")
        idle(s)
        assert s.state.design.friction.mu_s == pytest.approx(0.045, rel=0.05)
        page.wait_for_function("() => [...document.querySelectorAll('label')].some(l => "
                               "l.textContent.startsWith('static friction mu_s ±'))",
                               timeout=WAIT)
        page.get_by_role("tab", name="Fit").click()
        page.get_by_text("± std. error").first.wait_for(timeout=WAIT)
        page.screenshot(path=str(ARTIFACTS / "browser-fit.png"))
        assert not problems, problems


# Whether a box's row is greyed out and a click at the box's middle misses it (``want``).
LOCKED = """([label, want]) => { const b = document.querySelector(`[data-test='${label}']`);
  if (!b) return false; const r = b.getBoundingClientRect();
  const hit = document.elementFromPoint(r.x + r.width / 2, r.y + r.height / 2);
  const locked = !!b.closest('[data-scalejam-locked]') && hit !== b;
  return locked === want; }"""


def test_presenter_mode_shows_who_presents_and_locks_the_others_out():
    """Issue 10.10: --shared had no presenter indicator and no way to lock the controls."""
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, shared=True)
    try:
        with chromium_page() as a:
            b = a.context.new_page()  # a second tab: a viewer of its own
            for page in (a, b):
                page.add_init_script(SEEN)
                page.goto(f"http://127.0.0.1:{ex.port}/")
                page.wait_for_function(PLOTS_READY, timeout=WAIT)
                page.get_by_text("Open:").first.wait_for(timeout=WAIT)
            a.get_by_text("Present (lock the controls to this tab)").click()
            a.get_by_text("You present").first.wait_for(timeout=WAIT)
            b.get_by_text(re.compile(r"Tab \d+ presents")).first.wait_for(timeout=WAIT)
            # the viewer's controls look and act disabled (its Undo looked enabled): a click
            # on the box lands on something else, and the presenter's are untouched
            f_t = box(b, "wire tension f_t [N]")
            box(a, "wire tension f_t [N]")
            b.wait_for_function(LOCKED, arg=["wire tension f_t [N]", True], timeout=WAIT)
            assert b.evaluate(LOCKED, ["wire tension f_t [N]", True])
            assert a.evaluate(LOCKED, ["wire tension f_t [N]", False])
            assert b.locator("[data-scalejam-locked][aria-disabled=true]").count() >= 10
            # typed all the same (the keyboard reaches it): the server refuses it and says so
            f_t.focus()
            f_t.press("Control+a")
            f_t.type("9", delay=60)
            f_t.press("Enter")
            seen(b, "Controls locked")
            assert ex.shared_session.state.design.load.f_t == 10.0
            b.wait_for_function("(l) => document.querySelector(`[data-test='${l}']`).value "
                                "=== '10'", arg="wire tension f_t [N]", timeout=WAIT)
            typed(a, "wire tension f_t [N]", "8")
            wait_plot(b, "jammed (8 N)")  # the presenter's change reaches the viewer
            b.screenshot(path=str(ARTIFACTS / "browser-presenter-viewer.png"))
            a.get_by_text("Stop presenting").click()
            b.get_by_text("Open:").first.wait_for(timeout=WAIT)
            b.wait_for_function(LOCKED, arg=["wire tension f_t [N]", False], timeout=WAIT)
            assert b.locator("[data-scalejam-locked][aria-disabled=true]").count() == 0
    finally:
        ex.stop()
