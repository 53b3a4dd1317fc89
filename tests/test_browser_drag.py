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
from test_browser import WAIT, box, idle, opened, wait_plot


@pytest.fixture(scope="module")
def explorer():
    ex = Explorer(host="127.0.0.1", port=0)  # the tab finds the software renderer itself
    yield ex
    ex.stop()


def _thumb(page):
    box(page, "wire tension f_t [N]")
    return page.locator("[data-test='wire tension f_t [N]']").locator(
        "xpath=ancestor::div[.//*[@role='slider']][1]").locator("[role=slider]").first


def test_a_drag_is_held_then_let_go_and_everything_shows_its_last_value(explorer):
    with opened(explorer) as (page, s, problems):
        idle(s)
        assert s.fast  # SwiftShader: the software path, where the hold applies
        holds: list[bool] = []
        hold = s.display.hold
        s.display.hold = lambda held: (holds.append(held), hold(held))[1]  # type: ignore[method-assign]
        thumb = _thumb(page)
        b = thumb.bounding_box()
        assert b is not None
        x, y = b["x"] + b["width"] / 2, b["y"] + b["height"] / 2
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
        b = thumb.bounding_box()
        assert b is not None
        x, y = b["x"] + b["width"] / 2, b["y"] + b["height"] / 2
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
