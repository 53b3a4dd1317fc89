"""The panels' layout follows the tab's width (issue 16.6), in-process: a narrow window stacks
the results under the controls, a resize re-fits (both ways), a resize report wins over a
first report read after it, and what is not a width changes nothing."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from scalejam_app.layout import NARROW, WIDE_CONTROLS, WIDE_RESULTS, Layout


class Placed:
    """A panel handle that records the placement commands it is given."""

    def __init__(self, log: list, name: str) -> None:
        self.log, self.name = log, name
        self._visible = True

    @property
    def visible(self) -> bool:
        return self._visible

    @visible.setter
    def visible(self, v: bool) -> None:
        self._visible = v
        self.log.append((self.name, "visible", v))

    def set_width(self, w: float) -> None:
        self.log.append((self.name, "width", w))

    def dock_below(self, anchor: Placed) -> None:
        self.log.append((self.name, "below", anchor.name))

    def dock_right(self) -> None:
        self.log.append((self.name, "right"))

    def expand(self) -> None:
        self.log.append((self.name, "expand"))


class Gui:
    def __init__(self) -> None:
        self.log: list = []
        self.main_panel = Placed(self.log, "controls")
        self.number: SimpleNamespace | None = None

    def add_number(self, label: str, value: float, **kw: object) -> SimpleNamespace:
        self.number = SimpleNamespace(label=label, value=value, kw=kw, callbacks=[],
                                      _impl=SimpleNamespace(uuid="width-id"))
        self.number.on_update = self.number.callbacks.append
        return self.number

    def report(self, width: float) -> None:  # what viser does with the page's report
        assert self.number is not None
        self.number.value = width
        for cb in self.number.callbacks:
            cb(None)


@pytest.fixture
def gui():
    g = Gui()
    g.layout = Layout(g, Placed(g.log, "results"))
    return g


def test_the_page_reports_to_a_hidden_number_and_the_results_open_on_a_phone(gui):
    assert gui.layout.width_id == "width-id"
    assert gui.number.kw["visible"] is False and gui.number.kw["max"] >= 10_000
    # viser's phone sheet opens the results; they are hidden until the tab's report places them
    assert gui.log == [("results", "expand"), ("results", "visible", False)]


@pytest.mark.parametrize("report", ["first", "resized", "preview", "no width"])
def test_the_results_are_hidden_until_the_tab_has_placed_them(gui, report):
    results = gui.layout._results
    assert results.visible is False  # not drawn where a re-dock would remount its plots
    {"first": lambda: gui.layout.first(800), "resized": lambda: gui.report(800),
     "preview": gui.layout.show, "no width": lambda: gui.layout.first(0)}[report]()
    assert results.visible is True
    if report in ("first", "resized"):  # placed, then shown
        assert gui.log.index(("results", "below", "controls")) < gui.log.index(
            ("results", "visible", True))


def test_a_narrow_first_report_stacks_the_results_under_the_controls(gui):
    gui.log.clear()
    assert gui.layout.first(800) == "stacked"
    assert gui.log == [("controls", "width", 266), ("results", "below", "controls"),
                       ("results", "width", 266),  # both panels of the column say its width
                       ("results", "visible", True)]  # placed, then shown
    gui.log.clear()
    assert gui.layout.first(1400) == "wide" and gui.layout.first(0) == "wide"
    assert gui.log == [("controls", "width", WIDE_CONTROLS), ("results", "right"),
                       ("results", "width", WIDE_RESULTS)]


def test_a_resize_re_fits_both_ways_and_the_same_layout_sends_nothing(gui):
    gui.layout.show()  # shown already (the first report): the placement is what is checked
    gui.log.clear()
    gui.report(1400)
    assert gui.log == []  # already wide
    gui.report(800)
    assert gui.layout.placed == ("stacked", 266)
    gui.report(NARROW - 1)
    assert gui.layout.placed == ("stacked", WIDE_CONTROLS)
    gui.log.clear()
    gui.report(NARROW - 2)  # the same column: nothing moves
    assert gui.log == []
    gui.report(390)  # a phone: viser shows its sheet; the dock is kept for a wider window
    assert gui.log == [("controls", "width", 260),  # stays stacked: not re-docked (remount)
                       ("results", "width", 260)]
    gui.log.clear()
    gui.report(1400)
    assert gui.log == [("controls", "width", WIDE_CONTROLS), ("results", "right"),
                       ("results", "width", WIDE_RESULTS)]


def test_a_resize_wins_over_a_first_report_read_after_it(gui):
    gui.report(800)  # the tab was resized after it wrote its first report at 1400
    assert gui.layout.first(1400) == "stacked"
    assert gui.layout.placed == ("stacked", 266)


@pytest.mark.parametrize("bad", [0, -5, float("nan"), float("inf"), 1e9, True, "800", None])
def test_what_is_not_a_width_changes_nothing(gui, bad):
    gui.layout.show()
    gui.log.clear()
    assert gui.layout.resized(bad) == "wide"
    assert gui.log == []


def test_a_gui_without_panels_has_no_layout():
    g = SimpleNamespace()
    layout = Layout(g, None)
    assert layout.width_id == "" and layout.first(800) == "wide"


def test_the_explorer_takes_the_pages_width_report_and_nothing_else_hidden(explorer):
    """Through the explorer's websocket and its GUI guard: the hidden width number takes a
    reported width (clamped like any number), other hidden controls stay refused."""
    from scalejam_app.security.gui import GuiGuard
    from viser_client import ViserTestClient

    c = ViserTestClient(explorer.port)
    try:
        c.wait_ready()
        session = next(iter(explorer.sessions.values()))
        c.set_value(session.layout.width_id, 800.0)
        assert c.wait_for(lambda: session.layout.placed[0] == "stacked", 60)
        c.set_value(session.layout.width_id, 1400.0)
        assert c.wait_for(lambda: session.layout.placed[0] == "wide", 60)
        hidden = session.layout.reported
        assert explorer.guard.sanitize(hidden, {"value": 1e12}) == {"value": 100_000.0}
        assert GuiGuard().sanitize(hidden, {"value": 800.0}) is None  # not a report: refused
    finally:
        c.close()
