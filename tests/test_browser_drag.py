"""A drag in Chromium (issue 16.5): the page reports the slider held and let go, and after the
release the plot, the 3D and the address bar all show the drag's last value.

On a software renderer the tab holds its 3D back while the slider is held
(``tests/test_explorer_hold.py`` checks what is sent meanwhile); here the page's own reports
are checked, through a real drag of the wire-tension slider's thumb.
"""

from __future__ import annotations

import time

import pytest
from browser import page_constant
from scalejam_app.server import Explorer
from test_browser import WAIT, box, idle, opened, typed, wait_plot


@pytest.fixture(scope="module")
def explorer():
    ex = Explorer(host="127.0.0.1", port=0)  # the tab finds the software renderer itself
    yield ex
    ex.stop()


def _thumb(page):
    box(page, "wire tension f_t [N]")
    return page.locator("[data-test='wire tension f_t [N]']").locator(
        "xpath=ancestor::div[.//*[@role='slider']][1]").locator("[role=slider]").first


def _centre(thumb) -> tuple[float, float]:
    """Where a person grabs the thumb: its middle [CSS px]."""
    b = thumb.bounding_box()
    assert b is not None
    return b["x"] + b["width"] / 2, b["y"] + b["height"] / 2


def test_a_drag_is_held_then_let_go_and_everything_shows_its_last_value(explorer):
    with opened(explorer) as (page, s, problems):
        idle(s)
        assert s.fast  # SwiftShader: the software path, where the hold applies
        holds: list[bool] = []
        hold = s.display.hold
        s.display.hold = lambda held: (holds.append(held), hold(held))[1]  # type: ignore[method-assign]
        thumb = _thumb(page)
        x, y = _centre(thumb)
        page.mouse.move(x, y)
        page.mouse.down()
        for k in range(10):  # a person's drag: a move every frame or two
            page.mouse.move(x + 5 * (k + 1), y)
            page.wait_for_timeout(30)
        page.mouse.up()
        last = float(thumb.get_attribute("aria-valuenow") or "nan")
        assert last > 10.0  # the thumb moved right of the preset's 10 N
        wait_plot(page, f"jammed ({last:g} N)")
        deadline = time.monotonic() + 90
        while (holds[-1:] != [False] or s.view._nodes["jammed/label"].text
               != f"jammed ({last:g} N)") and time.monotonic() < deadline:
            page.wait_for_timeout(50)
        assert holds and holds[0] is True and holds[-1] is False
        assert s.view._nodes["jammed/label"].text == f"jammed ({last:g} N)"
        page.wait_for_function("(v) => location.search.includes(`f_t=${v}`)", arg=f"{last:g}",
                               timeout=WAIT)
        assert s.state.design.load.f_t == last
        assert not problems


# After the pointer is let go, the page's document changes for ``n`` frames (forever: n < 0).
CHANGING = """(n) => { window.__changes = 0; window.scalejam.released = null;
  window.addEventListener('pointerup', () => { const d = document.createElement('div');
    d.hidden = true; document.body.appendChild(d);
    const f = () => { d.textContent = String(++window.__changes);
      if (n < 0 ? window.__changes < 1000 : window.__changes < n) requestAnimationFrame(f); };
    requestAnimationFrame(f); }, {capture: true, once: true}); }"""



def test_the_release_waits_for_the_page_to_go_quiet(explorer):
    """The plot of a drag's last value arrives a few frames after the pointer is let go; the
    release (and the 3D frames it brings on a software renderer) waits until the page has not
    changed for QUIET_FRAMES frames, and at most MAX_RELEASE_FRAMES."""
    quiet, most = int(page_constant("QUIET_FRAMES")), int(page_constant("MAX_RELEASE_FRAMES"))
    with opened(explorer) as (page, s, problems):
        idle(s)
        thumb = _thumb(page)
        x, y = _centre(thumb)
        for n, sign in ((12, 1), (-1, -1)):
            page.evaluate(CHANGING, n)
            page.mouse.move(x, y)
            page.mouse.down()
            for k in range(4):
                page.mouse.move(x + 5 * sign * (k + 1), y, steps=2)
            page.mouse.up()
            page.wait_for_function("() => !!window.scalejam.released", timeout=WAIT)
            released = page.evaluate("() => window.scalejam.released")
            if n > 0:  # let go once the changes had stopped, and stayed stopped
                assert released["frames"] >= n and released["quiet"] == quiet, released
            else:  # never quiet: let go all the same
                assert released == {"frames": most, "quiet": 0}, released
            x += 20 * sign
        assert not problems


# In the page: when the plot first painted a trace named ``name`` (its afterplot, then a task
# after the next animation frame) and when the address bar first held ``query`` (the view's
# batch sets it, inside a 3D frame), on the page's clock.
ORDER = """([name, query]) => { const r = window.__order = {painted: null, address: null};
  const g = document.querySelector('.js-plotly-plot');
  g.on('plotly_afterplot', () => { if (r.painted !== null) return;
    if (!(g.data || []).some((t) => t.name === name)) return;
    requestAnimationFrame(() => { const ch = new MessageChannel();
      ch.port1.onmessage = () => { if (r.painted === null) r.painted = performance.now(); };
      ch.port2.postMessage(0); }); });
  const replace = history.replaceState.bind(history);
  history.replaceState = (...a) => { replace(...a);
    if (r.address === null && location.search.includes(query)) r.address = performance.now(); };
}"""


def test_a_typed_values_3d_waits_until_its_plot_is_painted(explorer):
    """On a software renderer the view batch (scene, address bar) is applied inside a 3D frame,
    and one sent right behind the plots ran that frame before they were painted. The page
    reports each publish's plots painted and the view follows (app.display): the plot is on
    screen before the address bar (and the 3D) change."""
    with opened(explorer) as (page, s, problems):
        idle(s)
        assert s.fast
        for value in ("12.5", "7.5"):
            page.evaluate(ORDER, [f"jammed ({value} N)", f"f_t={value}"])
            typed(page, "wire tension f_t [N]", value)
            page.wait_for_function("() => window.__order.address !== null", timeout=WAIT)
            order = page.evaluate("() => ({...window.__order, wait: window.scalejam.paintWait})")
            assert order["painted"] is not None and order["painted"] < order["address"], order
            assert page.evaluate("() => window.scalejam.painted") > 0  # the page's report
        deadline = time.monotonic() + 90
        while s.view._nodes["jammed/label"].text != "jammed (7.5 N)":
            assert time.monotonic() < deadline, "the 3D of the last value"
            page.wait_for_timeout(50)
        assert not problems


FRAMES_DRAWN = "() => window.__viserTestpoints.rendererInfo.render.frame"  # three.js's count
SKIPPED = "() => window.scalejam.idleFrames.skipped"


def test_a_held_slider_skips_the_idle_3d_frames_and_draws_asked_ones(explorer):
    """viser's client draws a frame every second with nothing changed; in SwiftShader it held
    the page 100-250 ms, and a drag's last plot waited behind it. While a slider is held (the
    server sends the 3D nothing then) the software path skips such frames: the picture stays,
    a frame viser asks for is drawn, and once let go every frame is drawn again."""
    with opened(explorer) as (page, s, problems):
        idle(s)
        assert s.fast
        canvas = page.locator("canvas").last
        # (the picture alone: a notification sliding over the canvas is no frame of it)
        page.add_style_tag(content="[class*=Notification]{display:none!important}")
        thumb = _thumb(page)
        page.mouse.move(*_centre(thumb))
        page.mouse.down()  # held, not moved
        skipped = page.evaluate(SKIPPED)
        page.wait_for_function("(n) => window.scalejam.idleFrames.skipped >= n",
                               arg=skipped + 1, timeout=WAIT)  # one idle frame skipped
        drawn, picture = page.evaluate(FRAMES_DRAWN), canvas.screenshot(animations="disabled")
        page.wait_for_function("(n) => window.scalejam.idleFrames.skipped >= n",
                               arg=skipped + 2, timeout=WAIT)  # and the next one
        assert page.evaluate(FRAMES_DRAWN) == drawn  # nothing drawn between them
        assert canvas.screenshot(animations="disabled") == picture  # and the picture stayed
        page.evaluate("() => window.__viserMutable.requestRender()")  # a frame asked for
        page.wait_for_function(f"(n) => ({FRAMES_DRAWN})() > n", arg=drawn, timeout=WAIT)
        page.mouse.up()
        page.wait_for_function("() => !!window.scalejam.released", timeout=WAIT)
        after = page.evaluate(SKIPPED)
        now = page.evaluate(FRAMES_DRAWN)
        page.wait_for_function(f"(n) => ({FRAMES_DRAWN})() >= n", arg=now + 2, timeout=WAIT)
        assert page.evaluate(SKIPPED) == after  # let go: the idle frames are drawn again
        assert not problems
