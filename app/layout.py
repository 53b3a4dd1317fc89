"""The panels' layout for the tab's window width (issue 16.6).

On a wide window the controls dock left and the results right, with the 3D between. Below
:data:`NARROW` the two side panels leave the 3D no room (at 800 px it was fully covered), so
the results are stacked below the controls in one column (a third of the width) and the
3D has the rest. (Below about 600 px viser's client switches to its own one-panel mobile
layout, which shows the controls only; that case is not solved here.)
"""

from __future__ import annotations

from typing import Any

__all__ = ["NARROW", "fit"]

NARROW = 1100  # [px] window width below which the panels stack
WIDE_CONTROLS = 340  # [px] the controls' panel on a wide window


def fit(main_panel: Any, results_panel: Any, width: int) -> str:
    """Place the panels for a window ``width`` px wide; which layout ("wide" or "stacked").
    A width of 0 (not reported) keeps the wide layout."""
    if results_panel is None or width <= 0 or width >= NARROW:
        return "wide"
    main_panel.set_width(max(260, min(WIDE_CONTROLS, width // 3)))
    results_panel.dock_below(main_panel)
    return "stacked"
