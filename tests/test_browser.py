"""The explorer in a real browser: Debian's Chromium (SwiftShader WebGL) driven by Playwright.

On a machine without Chromium these skip with a message saying how to enable them; in CI
(``CI`` set) they fail instead, because .ci/run installs Chromium.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from browser import (
    ENABLE_HINT,
    FIND_INPUT,
    MAX_TRIANGLES,
    PLOTS_READY,
    chromium_page,
    unavailable_reason,
)

from app.server import Explorer

ARTIFACTS = Path(os.environ.get("SCALEJAM_ARTIFACTS", Path(__file__).resolve().parents[1]
                                / "artifacts"))
# Console messages SwiftShader and three.js print that are not errors of this app.
BENIGN = ("GL Driver Message", "THREE.Clock", "GPU stall")

reason = unavailable_reason()
if reason is not None:
    if os.environ.get("CI"):
        pytest.fail(f"browser tests cannot run in CI: {reason}", pytrace=False)
    pytest.skip(f"{reason}; {ENABLE_HINT}", allow_module_level=True)


@pytest.fixture(scope="module")
def explorer():
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    yield ex
    ex.stop()


def test_page_renders_controls_scene_and_follows_typed_input(explorer):
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    problems: list[str] = []
    with chromium_page() as page:
        page.on("console", lambda m: problems.append(f"{m.type}: {m.text}")
                if m.type == "error" and not any(b in m.text for b in BENIGN) else None)
        page.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
        t0 = time.perf_counter()
        page.goto(explorer.url)
        page.wait_for_function(PLOTS_READY, timeout=90_000)
        load_s = time.perf_counter() - t0
        # the controls render
        for label in ("f_t [N]", "d_s [mm]", "a [mm]"):
            assert page.evaluate(FIND_INPUT, label), label
        assert page.get_by_text("Reset to preset").count() == 1
        # the 3D canvas draws the two assemblies' triangles (not just the axes gizmo)
        assert page.evaluate(MAX_TRIANGLES, [50_000, 60_000]) > 50_000
        # typing a wire tension changes the hysteresis plot's data in the page
        before = page.evaluate("() => document.querySelector('.js-plotly-plot').data[0].y")
        box = page.locator("[data-test='f_t [N]']")
        box.fill("5")
        box.press("Enter")
        page.wait_for_function(
            "() => document.querySelector('.js-plotly-plot').data[0].name.includes('(5 N)')",
            timeout=30_000)
        after = page.evaluate("() => document.querySelector('.js-plotly-plot').data[0].y")
        assert after != before
        page.screenshot(path=str(ARTIFACTS / "browser-explorer.png"))
    assert not problems, problems
    assert load_s < 90


def test_a_token_protected_explorer_works_from_its_printed_url():
    token = Explorer.new_token()
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True, token=token)
    try:
        with chromium_page() as page:
            page.goto(ex.url)  # carries ?token=...; the page keeps it in a cookie
            page.wait_for_function(PLOTS_READY, timeout=90_000)
        with chromium_page() as page:
            r = page.goto(f"http://127.0.0.1:{ex.port}/")
            assert r is not None and r.status == 403
    finally:
        ex.stop()
