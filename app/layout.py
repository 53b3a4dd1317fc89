"""The panels' layout for the tab's window width (issue 16.6), re-fitted as the window resizes.

On a wide window the controls dock left and the results right, with the 3D between. Below
:data:`NARROW` the two side panels leave the 3D no room (at 800 px it was fully covered), so
the results are stacked below the controls in one column (a third of the width) and the 3D
has the rest. Below viser's own breakpoint (36em, 576 px) its client shows one bottom sheet
instead: the controls, then each panel as a section that starts collapsed; the results
section is opened (``expand``) and the page script puts it first, so the plot and the metrics
are there without scrolling past every control; the 3D shows above the sheet, its middle
moved there by the page script (all of it once a tap on the sheet's handle folds the sheet
away).

The tab reports its width twice: once in its first report (:mod:`app.startup`), and then on
every resize (the page script sends it, coalesced to one per animation frame, to a hidden
number, :attr:`Layout.reported`). A resize report always wins over the first report, which
may have been read after it.
"""

from __future__ import annotations

import threading
from typing import Any

__all__ = ["NARROW", "Layout"]

NARROW = 1100  # [px] window width below which the panels stack
WIDE_CONTROLS = 340  # [px] the controls' panel on a wide window
WIDE_RESULTS = 430  # [px] the results' panel on a wide window
MIN_CONTROLS = 260  # [px] the stacked column's narrowest
MAX_WIDTH = 100_000  # [px] a reported width beyond this is not a window's


class Layout:
    """Where the controls' and the results' panels are, for the window's latest width."""

    def __init__(self, gui: Any, results_panel: Any) -> None:
        self._gui = gui if hasattr(gui, "main_panel") else None  # a GUI API without panels
        self._results = results_panel if self._gui is not None else None
        self._lock = threading.Lock()
        self._resized = False  # a resize report came: the first report is stale
        self.placed: tuple[str, int] = ("wide", WIDE_CONTROLS)  # as app.panels placed them
        self.width_id = ""
        if self._results is None:
            return
        self._results.expand()  # the mobile sheet's results section starts open
        # Hidden until the tab's first report has placed it: re-docking a shown panel remounts
        # its plots, and a plot remounted mid-draw threw plotly's auto-margin error.
        self._results.visible = False
        # the hidden number the page reports its width to (app.security.gui lets it take values)
        self.reported = gui.add_number("window width", 0.0, min=0.0, max=MAX_WIDTH,
                                       visible=False)
        self.reported.on_update(lambda _: self.resized(self.reported.value))
        self.width_id = str(self.reported._impl.uuid)

    def first(self, width: int) -> str:
        """Fit to the tab's first report (unless a resize has been reported since), and show
        the results."""
        with self._lock:
            placed = self.placed[0] if self._resized else self._fit(width)
            self._show()
            return placed

    def resized(self, width: Any) -> str:
        """Fit to a width the page reported on a resize."""
        with self._lock:
            self._resized = True
            placed = self._fit(width)
            self._show()
            return placed

    def show(self) -> None:
        """Show the results where they are (a slow tab's preview, before its first report)."""
        with self._lock:
            self._show()

    def _show(self) -> None:
        if self._results is not None and not self._results.visible:
            self._results.visible = True

    def _fit(self, width: Any) -> str:
        if (self._results is None or isinstance(width, bool)
                or not isinstance(width, int | float) or not 0 < width <= MAX_WIDTH):
            return self.placed[0]  # not reported, or not a width: the layout stays
        w = int(width)
        want = (("wide", WIDE_CONTROLS) if w >= NARROW
                else ("stacked", max(MIN_CONTROLS, min(WIDE_CONTROLS, w // 3))))
        if want == self.placed:
            return want[0]
        main = self._gui.main_panel  # type: ignore[union-attr]
        main.set_width(want[1])
        if want[0] != self.placed[0]:  # moving the results remounts their plots: only here
            if want[0] == "stacked":
                self._results.dock_below(main)
            else:
                self._results.dock_right()
                self._results.set_width(WIDE_RESULTS)
        if want[0] == "stacked":  # one column: both panels say its width (the results' own
            self._results.set_width(want[1])  # 430 px won over the controls' now and then)
        self.placed = want
        return want[0]
