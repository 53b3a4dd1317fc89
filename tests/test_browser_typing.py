"""Typing at human speed (issue 16.1), in Chromium: a value is committed on Enter or on leaving
its box, never on a pause; a refusal selects the value in force, so the next key replaces
it; text a number box cannot hold is named in a message and never sent.

Each speed is typed with a pause mid-number longer than any hold the page ever had (the
issue's 700 ms). Run beside CPU load too (``README``: "The explorer under load").
"""

from __future__ import annotations

import time

import pytest
from scalejam_app.server import Explorer
from test_browser import WAIT, box, idle, opened, seen

PAUSE_MS = 1500  # mid-number: twice the old page's commit-on-pause hold


@pytest.fixture(scope="module")
def explorer():
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    yield ex
    ex.stop()


def _until(page, s, check) -> None:
    """Wait (on the page's event loop) until the session's state passes ``check``."""
    deadline = time.monotonic() + 90
    while not check(s.state) and time.monotonic() < deadline:
        page.wait_for_timeout(50)
    idle(s)


def _type(b, text: str, delay: int, *, pause_after: int | None = None, page=None) -> None:
    """Type like a person: ``delay`` ms per key, a pause after ``pause_after`` characters."""
    for i, ch in enumerate(text):
        b.press(ch)
        if pause_after is not None and i + 1 == pause_after:
            page.wait_for_timeout(PAUSE_MS)
        else:
            page.wait_for_timeout(delay)


def _mu_s(s) -> float:
    return s.state.design.friction.mu_s


@pytest.mark.parametrize("delay", [40, 150, 400, 1200])
def test_a_value_typed_at_any_speed_with_a_pause_is_exactly_what_was_typed(explorer, delay):
    """mu_s 0.25 over 0.3 became 0.253; d_s 4 (pause) 5 became 538.2 mm."""
    with opened(explorer) as (page, s, problems):
        page.get_by_text("Friction", exact=True).click()
        b = box(page, "static friction mu_s")
        b.click()
        b.press("Control+a")
        _type(b, "0.3", delay, page=page)
        b.press("Enter")
        _until(page, s, lambda st: st.design.friction.mu_s == 0.3)
        b.press("Control+a")
        _type(b, "0.25", delay, pause_after=3, page=page)  # "0.2", a pause, "5"
        assert _mu_s(s) == 0.3  # nothing was judged while the box had focus
        assert b.input_value() == "0.25"
        b.press("Enter")
        _until(page, s, lambda st: st.design.friction.mu_s == 0.25)
        assert _mu_s(s) == 0.25 and b.input_value() == "0.25"
        # geometry: "4" alone would be refused (r_o must be below d_s/2); it is never judged
        page.get_by_text("Geometry", exact=True).click()
        d = box(page, "mean coil diameter d_s [mm]")
        d.click()
        d.press("Control+a")
        _type(d, "45", delay, pause_after=1, page=page)
        page.keyboard.press("Tab")  # leaving the box commits
        _until(page, s, lambda st: abs(st.design.spring.d_s - 0.045) < 1e-12)
        assert abs(s.state.design.spring.d_s - 0.045) < 1e-12 and d.input_value() == "45"
        assert page.get_by_text("refused").count() == 0
        assert not problems, problems


def test_after_a_refusal_the_next_key_replaces_the_value_in_force(explorer):
    with opened(explorer) as (page, s, problems):
        page.get_by_text("Friction", exact=True).click()
        b = box(page, "static friction mu_s")
        before = _mu_s(s)
        b.click()
        b.press("Control+a")
        _type(b, "0.005", 150, page=page)  # below mu_c: refused on commit
        b.press("Enter")
        seen(page, "must not exceed")
        page.wait_for_function("(el) => el.value !== '0.005' && el.selectionStart === 0 && "
                               "el.selectionEnd === el.value.length", arg=b.element_handle(),
                               timeout=WAIT)
        assert _mu_s(s) == before
        _type(b, "0.4", 150, page=page)  # no select-all: the selection is replaced
        assert b.input_value() == "0.4"
        b.press("Enter")
        _until(page, s, lambda st: st.design.friction.mu_s == 0.4)
        assert _mu_s(s) == 0.4
        assert not problems, problems


@pytest.mark.parametrize("text", ["0.3.1", "abc", "1e3x"])
def test_malformed_text_is_named_and_never_sent(explorer, text):
    """"0.3.1" silently ran as 0.3 (or 0.31); "abc" emptied the box."""
    with opened(explorer) as (page, s, problems):
        page.get_by_text("Friction", exact=True).click()
        b = box(page, "static friction mu_s")
        before, shown = _mu_s(s), b.input_value()
        b.click()
        b.press("Control+a")
        b.type(text, delay=150)
        page.get_by_text(f'Not a number: "{text}"').first.wait_for(timeout=WAIT)
        b.press("Enter")
        page.get_by_text(f'Not a number: "{text}". The value in force').first.wait_for(
            timeout=WAIT)
        assert b.input_value() == shown
        page.keyboard.press("Tab")
        idle(s)
        assert _mu_s(s) == before
        assert not problems, problems
