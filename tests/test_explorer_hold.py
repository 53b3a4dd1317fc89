"""A held slider on a software renderer (issue 16.5): the plots follow the drag, the 3D and the
address bar wait for the release, and the release brings the latest result's view.

viser's client applies a batch that touches the scene, or runs a page script, only inside a 3D
frame; in SwiftShader a frame blocks the page for 50-200 ms and every later batch (the next
plot) queues behind it. The page reports a slider held and let go to a hidden number
(``app/web/explorer.js``); the tab is driven here through that number, as the page drives it.
"""

from __future__ import annotations

import time

import pytest
from harness import hysteresis, open_tab, presenting, settle, widget
from scalejam_app.page import RecordingPage


def _label(s) -> str:
    return s.view._nodes["jammed/label"].text


def _queries(page: RecordingPage) -> list[str]:
    return [a[0] for f, a in page.calls if f == "setQuery"]


def _until(check, what: str) -> None:
    """The scene on the software path is paced by a timer: wait for it (an upper bound on a
    poll, never a speed claim)."""
    deadline = time.monotonic() + 60
    while not check():
        assert time.monotonic() < deadline, what
        time.sleep(0.02)


def _names(s) -> list[str]:
    return [t["name"] for t in hysteresis(s)["data"]]


@pytest.fixture
def soft(viser_server):
    page = RecordingPage()
    s = open_tab(viser_server, page, fast=True)
    settle(s)
    _until(lambda: _label(s) == "jammed (10 N)", "first scene")
    yield s, page
    s.close()


def test_while_held_the_plots_follow_and_the_3d_and_address_wait(soft):
    s, page = soft
    queries = len(_queries(page))
    widget(s, "held").value = 1
    for v in (11.0, 12.0, 13.0):
        widget(s, "f_t").value = v
        settle(s)
        assert f"jammed ({v:g} N)" in _names(s)  # the plot shows each value of the drag
    assert _label(s) == "jammed (10 N)"  # the 3D was not sent one pose of it
    assert len(_queries(page)) == queries  # nor the address bar one query
    published = s.runner.published
    widget(s, "held").value = 0
    settle(s)
    _until(lambda: _label(s) == "jammed (13 N)", "the 3D after the release")
    assert _queries(page)[-1].endswith("f_t=13")
    assert s.runner.published == published + 1  # the latest state once more, once


def test_a_release_with_nothing_held_back_computes_nothing(soft):
    s, _ = soft
    widget(s, "held").value = 1
    published = s.runner.published
    widget(s, "held").value = 0
    settle(s)
    assert s.runner.published == published


def test_the_instant_moved_while_held_is_posed_on_release(soft):
    s, _ = soft
    widget(s, "held").value = 1
    positions = s.view.scale_handle.batched_positions.copy()
    widget(s, "time").value = s.display.samples() // 4  # the scrubber, during a hold
    assert (s.view.scale_handle.batched_positions == positions).all()
    widget(s, "held").value = 0
    settle(s)
    _until(lambda: bool((s.view.scale_handle.batched_positions != positions).any()),
           "the instant's poses after the release")


def test_a_gpu_tab_is_not_held(viser_server):
    """With a GPU the 3D follows the drag live: the hold is the software path's only."""
    s = open_tab(viser_server, fast=False)
    try:
        settle(s)
        widget(s, "held").value = 1
        widget(s, "f_t").value = 12.0
        settle(s)
        assert _label(s) == "jammed (12 N)"
    finally:
        s.close()


@pytest.mark.parametrize("report", ["held", "painted"])
def test_the_page_finds_its_reports_by_their_ids_and_they_are_no_boxes(soft, report):
    s, _ = soft
    ids = s.ids()
    handle = widget(s, report)
    assert ids[report] == handle._impl.uuid
    assert handle._impl.uuid not in ids["boxes"]  # never treated as a box the user types in
    assert handle.visible is False
    assert handle.min < 0 < handle.max if report == "painted" else True  # answers are -k


def test_the_arm_mode_is_held_too(soft):
    """Arm mode's 3D and address wait as the module pair's do, and follow on release."""
    s, page = soft
    s.arm.set_mode(True)
    assert s.arm.wait_idle(120)
    queries = len(_queries(page))
    widget(s, "held").value = 1
    s.arm.change(lambda a: a.with_tension(1, 2.5))
    assert s.arm.wait_idle(60)
    assert len(_queries(page)) == queries
    widget(s, "held").value = 0
    settle(s)
    assert s.arm.wait_idle(60)
    assert "f_t1=2.5" in _queries(page)[-1]


# --- a new result's view waits for its plots painted (the page's report, app.display) --------
def _number(s) -> int:
    """The number of the tab's last publish (the page answers its negative once painted)."""
    return int(widget(s, "painted").value)


def _reporting(soft) -> tuple:
    """The soft tab once its page has reported a publish painted (the wait is then on), and
    that publish's number."""
    s, page = soft
    first = _number(s)
    assert first > 0  # the software path numbers each publish
    assert not s.display.reporting
    widget(s, "painted").value = -first
    assert s.display.reporting
    return s, page, first


def test_a_page_that_never_reports_gets_each_view_with_its_plots(soft):
    """A protocol client (no page script) never answers: its 3D follows every result."""
    s, _ = soft
    widget(s, "f_t").value = 12.0
    settle(s)
    _until(lambda: _label(s) == "jammed (12 N)", "the 3D without a report")


def test_after_a_report_the_view_waits_for_its_publishs_plots_painted(soft):
    s, page, before = _reporting(soft)
    queries = len(_queries(page))
    widget(s, "f_t").value = 12.0
    settle(s)
    assert "jammed (12 N)" in _names(s)  # the plots at once
    after = _number(s)
    assert after > before  # numbered after them
    assert _label(s) == "jammed (10 N)"  # the 3D waits for the page's report
    assert len(_queries(page)) == queries  # and the address bar with it
    widget(s, "painted").value = -before  # an older publish's report sends nothing
    assert _label(s) == "jammed (10 N)"
    widget(s, "painted").value = -after
    _until(lambda: _label(s) == "jammed (12 N)", "the 3D after the report")
    assert _queries(page)[-1].endswith("f_t=12")


def test_a_newer_publish_replaces_a_view_still_waiting(soft):
    s, page, _ = _reporting(soft)
    queries = len(_queries(page))
    widget(s, "f_t").value = 12.0
    settle(s)
    older = _number(s)
    widget(s, "f_t").value = 14.0
    settle(s)
    newer = _number(s)
    assert newer > older
    widget(s, "painted").value = -older  # late: the plots it is about are no longer shown
    assert _label(s) == "jammed (10 N)"
    assert len(_queries(page)) == queries  # no view at all (the 3D's pacing aside)
    widget(s, "painted").value = -newer
    _until(lambda: _label(s) == "jammed (14 N)", "the latest view")
    assert _queries(page)[-1].endswith("f_t=14") and len(_queries(page)) == queries + 1


def test_a_report_during_a_hold_waits_for_the_release(soft):
    s, _, _ = _reporting(soft)
    widget(s, "f_t").value = 12.0
    settle(s)
    number = _number(s)
    widget(s, "held").value = 1  # pressed before the page reported
    widget(s, "painted").value = -number
    assert _label(s) == "jammed (10 N)"  # held: still no 3D
    widget(s, "held").value = 0  # the release submits the state again: a new number
    settle(s)
    assert _number(s) > number
    assert _label(s) == "jammed (10 N)"
    widget(s, "painted").value = -_number(s)
    _until(lambda: _label(s) == "jammed (12 N)", "the 3D after the release's report")


def test_a_gpu_tab_numbers_nothing(viser_server):
    s = open_tab(viser_server, fast=False)
    try:
        settle(s)
        widget(s, "f_t").value = 12.0
        settle(s)
        assert _number(s) == 0
        assert _label(s) == "jammed (12 N)"
    finally:
        s.close()


def test_a_waiting_view_carries_the_address_the_tab_has_when_it_is_sent(soft):
    """The arm mode's keys changed while a view waited: the address bar got the query of the
    view's publish, without them (the link box had them)."""
    s, page, _ = _reporting(soft)
    s.arm.set_mode(True)
    assert s.arm.wait_idle(120)
    widget(s, "f_t").value = 12.0
    settle(s)
    s.arm.change(lambda a: a.with_tension(1, 2.5))  # while the module pair's view waits
    assert s.arm.wait_idle(60)
    assert "f_t1=2.5" in _queries(page)[-1]
    widget(s, "painted").value = -_number(s)
    assert "f_t=12" in _queries(page)[-1] and "f_t1=2.5" in _queries(page)[-1]


def test_in_presenter_mode_a_watchers_report_is_taken_not_locked():
    """Every viewer's page reports a publish's plots painted to the shared session: a watcher's
    report refused by the presenter's lock was answered with "Controls locked" and the number
    again, for ever."""
    with presenting() as (ex, _, b):
        s = ex.shared_session
        assert s is not None and s.fast
        settle(s)
        b.set_value(s.w.painted._impl.uuid, -_number(s))  # b watches, and reports
        assert b.wait_for(lambda: s.display.reporting, 30)
        assert not any(m.get("type") == "NotificationShowMessage"
                       and m["props"]["title"] == "Controls locked" for _, m in b.received)
