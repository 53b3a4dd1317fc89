"""The software-renderer notices on a phone (issue 16.11), in Chromium under SwiftShader:
viser's own "Software WebGL rendering detected" toast never closes and covers the top of the
page (on a 390 px screen, a third of its width and the tabs); the page script hides it at
every size (until the page script arrives, under a second after the page opens, viser shows
it), and the explorer says the same once in a notification of its own that closes. Here:
once the page runs, viser's toast is not drawn, and the explorer's notice is drawn whole
inside the screen (no line of it cut off), at phone and at desktop width. A screenshot of
the notice goes to artifacts/."""

from __future__ import annotations

import pytest
from scalejam_app.server import Explorer
from test_browser import ARTIFACTS, WAIT, opened, seen

# viser's toast (it stays in the page: it never closes) is drawn: a box of some size, shown.
VISER_TOAST = """() => { const n = document.getElementById('webgl-software-rendering');
  if (!n) return null; const r = n.getBoundingClientRect(), st = getComputedStyle(n);
  return r.width > 0 && r.height > 0 && st.display !== 'none' && st.visibility !== 'hidden'; }"""
# The explorer's notice, once its opening animation is over: inside the screen, and no text
# of it clipped (each text's box within the notice, nothing overflowing its box).
WHOLE = """() => {
  const n = [...document.querySelectorAll('.mantine-Notification-root')]
    .find(e => e.textContent.startsWith('Software rendering'));
  if (!n || getComputedStyle(n).opacity !== '1') return false;
  const r = n.getBoundingClientRect();
  if (r.left < 0 || r.top < 0 || r.right > innerWidth || r.bottom > innerHeight) return false;
  for (const t of n.querySelectorAll('.mantine-Notification-title, .mantine-Notification-description')) {
    const b = t.getBoundingClientRect();
    if (t.scrollWidth > t.clientWidth + 1 || t.scrollHeight > t.clientHeight + 1) return false;
    if (b.left < r.left - 1 || b.right > r.right + 1 || b.bottom > r.bottom + 1) return false;
  }
  return true; }"""


@pytest.fixture(scope="module")
def explorer():
    # not fast_render: the tab finds out about the software renderer itself and says so
    ex = Explorer(host="127.0.0.1", port=0)
    yield ex
    ex.stop()


@pytest.mark.parametrize("size", [(390, 844), (1400, 900)])
def test_the_software_renderer_notice_fits_and_vipers_toast_never_shows(explorer, size):
    with opened(explorer, size=size) as (page, s, problems):
        seen(page, "Software rendering")
        page.wait_for_function(WHOLE, timeout=WAIT)
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / f"software-notice-{size[0]}x{size[1]}.png"))
        assert page.evaluate(VISER_TOAST) is False  # there (viser made it), but not drawn
        assert s.fast and not problems, problems
