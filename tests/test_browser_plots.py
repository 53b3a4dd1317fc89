"""The explorer's plots as plotly.js lays them out (issue 16.6 and 16.11), in Chromium: the
legend never overlaps the x axis' title or tick labels, at the widths the panels give a plot
(a phone's 390 px down to the stacked column's narrowest) and in both themes, with one and
with several rows of legend entries. Drawn with the plotly.js the explorer sends (plotly.py's),
from the figures it publishes (:func:`app.theme.figure_json`); screenshots go to artifacts/."""

from __future__ import annotations

import json
import os

import plotly.offline
import pytest
from browser import ENABLE_HINT, chromium_page, unavailable_reason
from scalejam_app import plots, theme
from scalejam_app.studies_panel import map_figure
from test_browser import ARTIFACTS

from scalejam_core.scenario import Scenario
from scalejam_core.studies import design_map

reason = unavailable_reason()
if reason is not None:
    if os.environ.get("CI"):
        pytest.fail(f"browser tests cannot run in CI: {reason}", pytrace=False)
    pytest.skip(f"{reason}; {ENABLE_HINT}", allow_module_level=True)

# The boxes plotly.js drew, in page pixels: [top, bottom, left, right] or null; and the rows
# of the legend's entries.
BOXES = """() => {
  const p = document.getElementById('p');
  const box = (e) => { if (!e) return null; const r = e.getBoundingClientRect();
                       return [r.top, r.bottom, r.left, r.right]; };
  const ticks = [...p.querySelectorAll('.xtick text')].map(box)
    .filter(b => b && b[1] > b[0]);
  const rows = new Set([...p.querySelectorAll('.legend .traces')]
    .map(e => Math.round(e.getBoundingClientRect().top)));
  return {legend: box(p.querySelector('.legend .bg')), title: box(p.querySelector('.xtitle')),
          ticks: ticks, figure: box(p.querySelector('.main-svg')), rows: rows.size}; }"""
# The panels' plots: the hysteresis' and the map's aspect (height over width), app/panels.py
ASPECT = {"hysteresis": 0.85, "map": 0.9}
WIDTHS = (410, 320, 260)  # [px] wide results panel, the stacked column, its narrowest


def _overlap(a, b) -> bool:
    return a[0] < b[1] - 0.5 and b[0] < a[1] - 0.5 and a[2] < b[3] - 0.5 and b[2] < a[3] - 0.5


@pytest.fixture(scope="module")
def figures():
    sc = Scenario.from_preset("tension")
    cmp = sc.run()
    pins = tuple((name, sc.with_values({"f_t": f}).run()) for name, f in (("A", 5.0),
                                                                          ("B", 15.0)))
    out = {}
    for dark in (False, True):
        last = cmp.jammed.t.size - 1
        out[("hysteresis", dark)] = plots.figure_dict(
            "hysteresis", plots.hysteresis_traces(cmp, last, dark=dark), dark=dark)
        out[("hysteresis with pins", dark)] = plots.figure_dict(
            "hysteresis", plots.hysteresis_traces(cmp, last, pins=pins, dark=dark), dark=dark)
    m = design_map(sc.with_steps(200), "alpha", "f_t", n=5)
    out[("map", False)] = map_figure(m, "ratio_peak_force")
    return out


@pytest.fixture(scope="module")
def page():
    with chromium_page((1000, 1000)) as pg:
        pg.set_content(f"<html><body style='margin:0'><script>{plotly.offline.get_plotlyjs()}"
                       "</script><div id='p'></div></body></html>")
        yield pg


@pytest.mark.parametrize("width", WIDTHS)
def test_the_legend_is_below_the_x_axis_title_at_every_panel_width(figures, page, width):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    rows = set()
    for (name, dark), fig in figures.items():
        kind = "map" if name == "map" else "hysteresis"
        height = round(width * ASPECT[kind])
        published = json.loads(theme.figure_json(fig, dark))
        page.evaluate("""([f, w, h]) => { const p = document.getElementById('p');
            p.style.width = w + 'px'; p.style.height = h + 'px'; Plotly.purge(p);
            return Plotly.newPlot(p, f.data, f.layout); }""", [published, width, height])
        b = page.evaluate(BOXES)
        page.screenshot(path=str(ARTIFACTS / f"plot-{name.replace(' ', '-')}-"
                                 f"{'dark' if dark else 'light'}-{width}.png"),
                        clip={"x": 0, "y": 0, "width": width, "height": height})
        where = f"{name}, {'dark' if dark else 'light'}, {width} px: {b}"
        assert b["title"] and b["ticks"], where
        assert b["title"][0] >= max(t[1] for t in b["ticks"]) - 0.5, where
        assert b["title"][1] <= b["figure"][1] + 0.5, where
        if kind == "map":  # one legend entry (the current design): plotly draws no legend
            continue
        assert b["legend"], where
        assert not _overlap(b["legend"], b["title"]), where
        assert not any(_overlap(b["legend"], t) for t in b["ticks"]), where
        assert b["legend"][0] >= b["title"][1] - 0.5, where  # below it, not beside it
        assert b["legend"][1] <= b["figure"][1] + 0.5, where  # and inside the figure
        rows.add(b["rows"])
    if width <= 320:
        assert max(rows) >= 2, rows  # the case that overlapped: a legend of several rows
