"""Small screens (issue 16.6), in Chromium: below 1100 px the results stack under the controls
so that the 3D, the hysteresis and the metrics can each be seen. Screenshots go to
artifacts/ for a person to look at."""

from __future__ import annotations

import pytest
from scalejam_app.server import Explorer
from test_browser import ARTIFACTS, opened

# The widest span of the window no panel covers [px], and whether the hysteresis plot and
# the metrics table lie inside the window once their panel is scrolled to them.
UNCOVERED = """() => {
  const w = innerWidth, cover = new Array(w).fill(false);
  for (const e of document.querySelectorAll('[data-dock-region]')) {
    const r = e.getBoundingClientRect();
    if (r.height < innerHeight / 2) continue;
    for (let x = Math.max(0, Math.floor(r.left)); x < Math.min(w, Math.ceil(r.right)); x++)
      cover[x] = true;
  }
  let best = 0, run = 0;
  for (const c of cover) { run = c ? 0 : run + 1; best = Math.max(best, run); }
  return best;
}"""
INSIDE = """(sel) => { const e = document.querySelector(sel); if (!e) return false;
  e.scrollIntoView({block: 'nearest'}); const r = e.getBoundingClientRect();
  return r.width > 100 && r.left >= 0 && r.right <= innerWidth + 1 && r.top >= 0 &&
         r.top < innerHeight; }"""


REMOUNT = "_redrawFromAutoMarginCount"


@pytest.fixture(scope="module")
def explorer():
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    yield ex
    ex.stop()


@pytest.mark.parametrize("size", [(1024, 768), (800, 600)])
def test_below_1100_px_the_3d_the_plot_and_the_metrics_can_each_be_seen(explorer, size):
    with opened(explorer, size=size) as (page, _, problems):
        page.wait_for_function(f"() => ({UNCOVERED})() >= 0.45 * innerWidth", timeout=120_000)
        assert page.evaluate(INSIDE, ".js-plotly-plot")
        assert page.evaluate(INSIDE, "table")  # the metrics table
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / f"explorer-{size[0]}x{size[1]}.png"))
        # Moving the results panel remounts its plots; plotly's auto-margin timer may then
        # fire once on the unmounted copy (the plot itself redraws). Anything else fails.
        assert not [p for p in problems if REMOUNT not in p], problems
