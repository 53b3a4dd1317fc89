"""Small screens (issue 16.6), in Chromium: below 1100 px the results stack under the controls,
on a phone (390 px) the results come first in viser's bottom sheet, and a resized tab re-fits,
so that the 3D, the hysteresis plot and the metrics can each be seen: each is checked by what
the browser draws on top at points spread over it (not covered), and screenshots go to
artifacts/ for a person to look at."""

from __future__ import annotations

import pytest
from scalejam_app.layout import MIN_CONTROLS, WIDE_CONTROLS
from scalejam_app.server import Explorer
from test_browser import ARTIFACTS, WAIT, opened

# The share of sample points over an element at which the element (or a child of it) is what
# the browser shows on top: 1 when nothing covers it. The plot and the metrics are scrolled
# into view first (their panel scrolls) and sampled over the part their scrolling panel shows,
# which must be at least 150 px (or all of it) each way; the 3D is the canvas drawn on.
SEEN = """(what) => {
  let e;
  if (what === '3d') {
    e = [...document.querySelectorAll('canvas')].sort((a, b) =>
      b.width * b.height - a.width * a.height)[0];
  } else if (what === 'plot') {
    e = document.querySelector('.js-plotly-plot');
  } else {
    e = [...document.querySelectorAll('table')].find(t => t.textContent.includes('peak force'));
  }
  if (!e) return 0;
  if (what !== '3d') e.scrollIntoView({block: 'nearest'});
  const r = e.getBoundingClientRect();
  let [left, top, right, bottom] = [r.left, r.top, r.right, r.bottom];
  for (let a = e.parentElement; a; a = a.parentElement) {  // what the scrolling panels show
    if (getComputedStyle(a).overflowY === 'visible') continue;
    const c = a.getBoundingClientRect();
    [left, top, right, bottom] = [Math.max(left, c.left), Math.max(top, c.top),
                                  Math.min(right, c.right), Math.min(bottom, c.bottom)];
  }
  [left, top] = [Math.max(left, 0), Math.max(top, 0)];
  [right, bottom] = [Math.min(right, innerWidth), Math.min(bottom, innerHeight)];
  if (right - left < Math.min(r.width, 150) || bottom - top < Math.min(r.height, 150)) return 0;
  let hit = 0, n = 0;
  for (let i = 1; i < 10; i++) for (let j = 1; j < 10; j++) {
    const at = document.elementFromPoint(left + (right - left) * i / 10,
                                         top + (bottom - top) * j / 10);
    n++;
    if (at && (at === e || e.contains(at))) hit++;
  }
  return hit / n;
}"""
# Every row of the metrics can be scrolled to and is then on top (not covered).
ROWS_SEEN = """() => {
  const t = [...document.querySelectorAll('table')].find(t => t.textContent.includes('peak force'));
  const rows = t ? [...t.querySelectorAll('tr')] : [];
  let seen = 0;
  for (const row of rows) {
    row.scrollIntoView({block: 'nearest'});
    const r = row.getBoundingClientRect();
    const at = document.elementFromPoint(r.left + Math.min(r.width / 2, 60), r.top + r.height / 2);
    if (at && row.contains(at)) seen++;
  }
  return rows.length >= 5 ? seen / rows.length : 0;
}"""
# The 3D may keep a smaller share on a phone (the sheet covers its lower part; a tap on the
# sheet's handle folds it away); what the panels show of the plot and the metrics is seen.
NEED = {"3d": 0.45, "plot": 0.95, "metrics": 0.95}
PHONE_3D = 0.3
DOCKED_RIGHT = "() => !!document.querySelector('[data-dock-region=right]')"
# The screen box [CSS px] (left, top, right, bottom) of each assembly's spring and base, from
# their meshes' bounding boxes, and the top of the phone layout's sheet (its fixed frame).
PARTS = ("jammed/spring", "jammed/base", "unjammed/spring", "unjammed/base")
ASSEMBLIES = """(parts) => { const m = window.__viserMutable; const cam = m.camera;
  const r = m.canvas.getBoundingClientRect(); const out = {};
  for (const part of parts) { const box = [Infinity, Infinity, -Infinity, -Infinity];
    m.nodeRefFromName['/' + part].traverse((o) => { if (!o.isMesh) return;
      if (!o.geometry.boundingBox) o.geometry.computeBoundingBox();
      const b = o.geometry.boundingBox;
      for (const x of [b.min.x, b.max.x]) for (const y of [b.min.y, b.max.y])
        for (const z of [b.min.z, b.max.z]) {
          const v = cam.position.clone().set(x, y, z).applyMatrix4(o.matrixWorld).project(cam);
          const sx = r.left + (v.x + 1) / 2 * r.width, sy = r.top + (1 - v.y) / 2 * r.height;
          box[0] = Math.min(box[0], sx); box[1] = Math.min(box[1], sy);
          box[2] = Math.max(box[2], sx); box[3] = Math.max(box[3], sy); } });
    out[part] = box; }
  let a = document.querySelector('[data-scalejam-sheet]');
  while (a && getComputedStyle(a).position !== 'fixed') a = a.parentElement;
  out.sheet = a ? a.getBoundingClientRect().top : null; out.width = r.width; return out; }"""
REMOUNT = "_redrawFromAutoMarginCount"


@pytest.fixture(scope="module")
def explorer():
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    yield ex
    ex.stop()


def _each_seen(page, name: str, need3d: float = NEED["3d"]) -> dict[str, float]:
    need = {**NEED, "3d": need3d}
    for what, share in need.items():  # waits for the layout (and the plot) to settle
        page.wait_for_function(f"(w) => ({SEEN})(w) >= {share}", arg=what, timeout=WAIT)
    seen = {what: page.evaluate(SEEN, what) for what in need}
    seen["metric rows"] = page.evaluate(ROWS_SEEN)
    assert seen["metric rows"] == 1.0, seen
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"explorer-{name}.png"))
    return seen


def _benign(problems: list[str]) -> list[str]:
    # A resize that moves the results panel remounts its plots; plotly's auto-margin timer may
    # then fire once on the unmounted copy (the plot itself redraws). Anything else fails.
    return [p for p in problems if REMOUNT not in p]


@pytest.mark.parametrize("size", [(1024, 768), (800, 600)])
def test_below_1100_px_the_3d_the_plot_and_the_metrics_can_each_be_seen(explorer, size):
    with opened(explorer, size=size) as (page, _, problems):
        seen = _each_seen(page, f"{size[0]}x{size[1]}")
        assert all(seen[w] >= NEED[w] for w in NEED), seen
        assert not page.evaluate(DOCKED_RIGHT)  # stacked: no right-hand panel over the 3D
        # one column, as wide as the layout says (the results' own 430 px won now and then)
        column = max(MIN_CONTROLS, min(WIDE_CONTROLS, size[0] // 3))
        widths = page.evaluate("() => [...document.querySelectorAll('[data-dock-group]')]"
                               ".map(g => g.getBoundingClientRect().width)")
        assert widths and all(w <= column + 2 for w in widths), (column, widths)
        # the results are shown once placed: no plot is remounted mid-draw (2 of 6 loads at
        # 1024 px threw plotly's auto-margin error when the panel moved after its first draw)
        assert not problems, problems


def test_on_a_phone_the_results_come_first_and_the_3d_shows_above_them(explorer):
    with opened(explorer, size=(390, 844)) as (page, _, problems):
        seen = _each_seen(page, "390x844", PHONE_3D)
        assert all(seen[w] >= s for w, s in {**NEED, "3d": PHONE_3D}.items()), seen
        # the plot is the sheet's first content: above the first control (the Undo button)
        top = page.evaluate("""() => {
          const sheet = document.querySelector('[data-scalejam-sheet]');
          const undo = [...sheet.querySelectorAll('button')].find(b => b.textContent === 'Undo');
          return [document.querySelector('.js-plotly-plot').getBoundingClientRect().top,
                  undo.getBoundingClientRect().top]; }""")
        assert top[0] < top[1], top
        # both assemblies stand above the sheet, whole: its middle is the 3D's (the unjammed
        # one was behind the sheet, framed for the whole canvas)
        page.wait_for_function(f"(p) => {{ const a = ({ASSEMBLIES})(p); "
                               "return a['unjammed/base'][3] < a.sheet; }", arg=PARTS,
                               timeout=WAIT)
        at = page.evaluate(ASSEMBLIES, PARTS)
        for part in PARTS:
            left, top, right, bottom = at[part]
            assert 0 < left < right < at["width"] and 0 < top < bottom < at["sheet"], (part, at)
        # a tap on the sheet's handle (its title) folds the sheet away: the whole 3D shows
        title = page.get_by_text("scalejam", exact=True).first
        title.scroll_into_view_if_needed()
        title.click()
        page.wait_for_function(f"() => ({SEEN})('3d') >= 0.9", timeout=WAIT)
        page.screenshot(path=str(ARTIFACTS / "explorer-390x844-sheet-folded.png"))
        assert not problems, problems


def test_a_resized_tab_re_fits_its_panels(explorer):
    with opened(explorer, size=(1400, 900)) as (page, s, problems):
        page.wait_for_function(DOCKED_RIGHT, timeout=WAIT)  # wide: the results on the right
        page.set_viewport_size({"width": 800, "height": 600})
        page.wait_for_function(f"() => !({DOCKED_RIGHT})()", timeout=WAIT)
        seen = _each_seen(page, "resized-1400-to-800")
        assert all(seen[w] >= NEED[w] for w in NEED), seen
        assert s.layout.placed[0] == "stacked"
        page.set_viewport_size({"width": 1400, "height": 900})  # and back
        page.wait_for_function(DOCKED_RIGHT, timeout=WAIT)
        seen = _each_seen(page, "resized-back-to-1400")
        assert s.layout.placed[0] == "wide"
        assert not _benign(problems), problems
