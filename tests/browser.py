"""Headless Debian Chromium driven by Playwright, for the browser tests and the screenshots.

Never ``playwright install``: it downloads a browser, which this project's machines cannot do.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from typing import Any

CHROMIUM = os.environ.get("SCALEJAM_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
ENABLE_HINT = ("browser tests need Debian's Chromium and Playwright: "
               "`apt-get install -y chromium` and `pip install playwright` "
               "(never `playwright install`)")

# Finds a control's text input from its label (viser renders <label for=uuid>).
FIND_INPUT = """(label) => {
  const lab = [...document.querySelectorAll('label')].find(l => l.textContent.trim() === label);
  if (!lab) return false;
  // a slider's id is on its track; a text box has none: then climb from the label itself
  let a = document.getElementById(lab.htmlFor) || lab;
  for (let i = 0; i < 6 && a; i++) {
    a = a.parentElement;
    const inp = a && a.querySelector('input:not([type=hidden])');
    if (inp) { inp.setAttribute('data-test', label); return true; }
  }
  return false;
}"""
# Largest per-frame triangle count seen until it passes ``threshold`` (or ``ms`` pass): three.js
# resets the count per render call, and the last call of a frame draws the axes gizmo.
MAX_TRIANGLES = """([threshold, ms]) => new Promise(res => {
  let m = 0; const t0 = performance.now(); const info = window.__viserTestpoints.rendererInfo;
  function f() { m = Math.max(m, info.render.triangles);
                 if (m > threshold || performance.now() - t0 > ms) res(m);
                 else requestAnimationFrame(f); }
  requestAnimationFrame(f); })"""
# The 3D canvas' drawing buffer over its size on the page is within [lo, hi].
RESOLUTION = """([lo, hi]) => { const c = window.__viserMutable && window.__viserMutable.canvas;
  const r = c && c.clientWidth ? c.width / c.clientWidth : 0; return lo <= r && r <= hi; }"""
PLOTS_READY = """() => { const g = document.querySelector('.js-plotly-plot');
  return !!(g && g.data && g.data.length > 0); }"""


def page_constant(name: str) -> float:
    """A number the page script declares (``const NAME = 4;`` in app/web/explorer.js)."""
    from scalejam_app.page import page_script

    m = re.search(rf"const {name} = ([0-9.]+);", page_script())
    assert m is not None, f"app/web/explorer.js declares no {name}"
    return float(m.group(1))


def unavailable_reason() -> str | None:
    """None when the browser tests can run here, else why not."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed"
    if not (os.path.exists(CHROMIUM) or shutil.which(CHROMIUM)):
        return f"no Chromium at {CHROMIUM}"
    return None


@contextmanager
def chromium_page(viewport: tuple[int, int] = (1400, 900)) -> Iterator[Any]:
    with chromium_pages(1, viewport) as pages:
        yield pages[0]


@contextmanager
def chromium_pages(count: int, viewport: tuple[int, int] = (1400, 900)) -> Iterator[list[Any]]:
    """A page in each of ``count`` browsers of their own (processes, profiles): one app's
    frames never delay another's."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p, ExitStack() as stack:
        pages = []
        for _ in range(count):
            ud = stack.enter_context(tempfile.TemporaryDirectory(prefix="scalejam-chromium-"))
            ctx = p.chromium.launch_persistent_context(
                ud, executable_path=CHROMIUM, args=ARGS, headless=True,
                viewport={"width": viewport[0], "height": viewport[1]})
            stack.callback(ctx.close)
            pages.append(ctx.new_page())
        yield pages
