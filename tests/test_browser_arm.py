"""The arm mode in Chromium (issue 22): a link with the arm's keys opens it on the Arm tab,
which shows the tip hysteresis of the pattern beside "none" and the per-module table, and
ticking a module (as a person clicks) reruns it and rewrites the address."""

from __future__ import annotations

import time

import pytest
from scalejam_app.server import Explorer
from test_browser import ARTIFACTS, WAIT, box, opened

ARM_PLOT = ("(n) => [...document.querySelectorAll('.js-plotly-plot')].some(p => p.data && "
            "p.data.some(t => t.name === n))")


@pytest.fixture(scope="module")
def explorer():
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    yield ex
    ex.stop()


def _until(page, check) -> None:
    """Wait (on the page's event loop) until ``check()`` holds."""
    deadline = time.monotonic() + 120
    while not check() and time.monotonic() < deadline:
        page.wait_for_timeout(50)
    assert check()


def test_a_link_opens_the_arm_and_its_tab_shows_the_plot_and_the_tables(explorer):
    with opened(explorer, "?preset=bending-straight&arm=3&jam=1") as (page, s, problems):
        _until(page, lambda: s.arm.latest is not None)
        assert s.arm.on and s.arm.state.jam == frozenset({1})
        # the link brings the Arm tab to the front by itself (it opened on Hysteresis before)
        page.wait_for_function("() => [...document.querySelectorAll('[role=tab]')].some("
                               "t => t.textContent.trim() === 'Arm' && "
                               "t.getAttribute('aria-selected') === 'true')", timeout=WAIT)
        page.wait_for_function(ARM_PLOT, arg="proximal (jammed 1)", timeout=WAIT)
        page.wait_for_function(ARM_PLOT, arg="none jammed", timeout=WAIT)
        page.get_by_text("small-deflection tip stiffness").first.wait_for(timeout=WAIT)
        page.get_by_text("friction [mJ]").first.wait_for(timeout=WAIT)
        assert "arm=3&jam=1" in page.evaluate("() => location.search")
        page.get_by_text("Arm of modules", exact=True).click()
        page.get_by_text("jam module 3", exact=True).click()  # a person ticks module 3
        page.wait_for_function(ARM_PLOT, arg="1+3 (jammed 1,3)", timeout=WAIT)
        page.wait_for_function("() => location.search.includes('jam=1%2C3') || "
                               "location.search.includes('jam=1,3')", timeout=WAIT)
        assert s.arm.state.jam == frozenset({1, 3})
        b = box(page, "module 3: wire tension f_t [N]")  # typed as a person types, 200 ms a key
        b.click()
        b.press("Control+a")
        for ch in "2.5":
            b.press(ch)
            page.wait_for_timeout(200)
        b.press("Enter")
        page.wait_for_function("() => location.search.includes('f_t3=2.5')", timeout=WAIT)
        _until(page, lambda: s.arm.latest.computed.state.tensions[2] == 2.5)
        page.wait_for_function("() => [...document.querySelectorAll('td')].some("
                               "td => td.textContent.trim() === '2.5')", timeout=WAIT)
        s.w.time.value = 1000  # the turn of the stroke, where the arm leans farthest
        _until(page, lambda: s.arm.wait_idle(60) and s.arm.scene.placement(2)[0][0] > 0.01)
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "arm-mode.png"))
        assert not problems, problems
