"""The tab's widgets: the panel's folders and the result tabs, as typed handles.

Panels only build; :class:`~app.session.Session` connects the callbacks and publishes into the
handles. The controls of the model (settings, options, presets) are :mod:`app.controls`'s, the
studies' widgets :mod:`app.studies_panel`'s.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields
from typing import Any

from scalejam_core.paramfile import MAX_PIN_NAME, MAX_PINS

from . import glossary, plots
from .glossary import PaperNote
from .layout import WIDE_CONTROLS, WIDE_RESULTS
from .scene import color_key_markdown
from .tables import NO_PINS

__all__ = ["EXPORTS", "PIN_NAMES", "Results", "Widgets", "build_panel", "build_results",
           "edit_folder", "results_tabs", "show_pins"]

PIN_NAMES = ("A", "B", "C", "D")
PAINT_TOKENS = 2**31 - 1  # the "plots painted" numbers run 1..this, then start again

EXPORTS = (("csv", "Download curves (CSV)"),
           ("json", "Download parameters and pins (JSON)"),
           ("html", "Download plots (HTML, offline)"),
           ("review", "Download review (one HTML file)"),
           ("stl", "Download one scale (STL, mm)"))


class _Handles:
    def all(self) -> Iterator[Any]:
        """Every handle, those in dicts included."""
        for f in fields(self):  # type: ignore[arg-type]  # subclasses are dataclasses
            v = getattr(self, f.name)
            yield from (v.values() if isinstance(v, dict) else (v,))


@dataclass
class Widgets(_Handles):
    """The panel's own folders: edit, pins, share, view and export."""

    busy: Any
    undo: Any
    redo: Any
    pin: Any
    pin_pick: Any
    pin_name: Any
    unpin: Any
    pin_3d: Any
    link: Any
    copy: Any
    play: Any
    speed: Any
    time: Any
    dark: Any
    quality: Any
    key: Any
    exports: dict[str, Any]  # key of EXPORTS -> its button
    upload: Any
    held: Any  # hidden: the page reports a slider held (1) or let go (0), see app.display
    painted: Any  # hidden: a publish's number (k > 0); the page answers -k once it painted it


@dataclass
class Results(_Handles):
    """The result tabs: plots and tables."""

    hysteresis: Any
    metrics: Any
    time: Any
    compare: Any
    ant_note: Any
    antagonistic: Any
    paper: PaperNote  # the paper's figures for the preset (not a handle: not in all())
    panel: Any = None  # the right-hand panel (None without panels): stacked on a narrow tab

    def all(self) -> Iterator[Any]:
        yield from (self.hysteresis, self.metrics, self.time, self.compare, self.ant_note,
                    self.antagonistic)

    def plot(self, kind: str) -> Any:
        """The plot of a :data:`app.plots.TITLES` kind."""
        return {"hysteresis": self.hysteresis, "time": self.time,
                "antagonistic": self.antagonistic}[kind]


def edit_folder(g: Any) -> tuple[Any, Any, Any]:
    """The main panel docked left, its busy bar, and the Edit folder's undo and redo."""
    try:
        g.main_panel.dock_left()
        g.main_panel.set_width(WIDE_CONTROLS)
    except AttributeError:  # a GUI API without panels (tests' stand-ins)
        pass
    busy = g.add_progress_bar(100.0, animated=True, visible=True)
    with g.add_folder("Edit", expand_by_default=True):
        undo = g.add_button("Undo", disabled=True,
                            hint="Back one change (Ctrl+Z outside a text box).")
        redo = g.add_button("Redo", disabled=True, hint="Forward one change (Ctrl+Shift+Z).")
    return busy, undo, redo


def build_panel(g: Any, busy: Any, undo: Any, redo: Any, *, samples: int, fast: bool
                ) -> Widgets:
    """The folders after the model's controls and the studies (the pins to the exports)."""
    with g.add_folder("Compare (pins)", expand_by_default=False):
        pin = g.add_button("Pin as A", hint="Keep the current design as a pin: its curves "
                           "overlay the plots and its metrics get a column.")
        pin_pick = g.add_dropdown("pin", ("(none)",), initial_value="(none)",
                                  hint="The pin to rename, unpin or show in 3D.")
        pin_name = g.add_text("pin name", initial_value="", hint="Rename the pin (at most "
                              f"{MAX_PIN_NAME} characters; Enter to apply).")
        unpin = g.add_button("Unpin", disabled=True)
        pin_3d = g.add_checkbox("show the pin in 3D (behind)", initial_value=False)
    with g.add_folder("Share", expand_by_default=False):
        link = g.add_text("link to this state", initial_value="", disabled=True,
                          hint="The page's address carries the scenario: open it in another "
                               "tab or send it. It never holds the token.")
        copy = g.add_button("Copy link")
    with g.add_folder("View", expand_by_default=False):
        play = g.add_button("Play")
        speed = g.add_slider("playback speed [x]", min=0.25, max=4.0, step=0.25,
                             initial_value=1.0)
        time = g.add_slider("time step", min=0, max=samples - 1, step=1, initial_value=0,
                            hint="The instant the 3D shows.")
        dark = g.add_checkbox("dark theme", initial_value=False,
                              hint="Dark panel, plots and scene.")
        quality = g.add_checkbox(
            "high-quality rendering", initial_value=not fast,
            hint="Environment map and shadows. Off by default in a software renderer (no GPU), "
                 "where they make every frame about ten times slower.")
        key = g.add_markdown(color_key_markdown())
        held = g.add_number("slider held", 0, min=0, max=1, step=1, visible=False)
        painted = g.add_number("plots painted", 0, min=-PAINT_TOKENS, max=PAINT_TOKENS, step=1,
                               visible=False)
    with g.add_folder("Export", expand_by_default=False):
        exports = {k: g.add_button(label) for k, label in EXPORTS}
        upload = g.add_upload_button(
            "Load parameters (JSON)", hint="A file saved by 'Download parameters' or "
            "`scalejam simulate --save-params`; its pins come with it.")
    return Widgets(busy, undo, redo, pin, pin_pick, pin_name, unpin, pin_3d, link, copy, play,
                   speed, time, dark, quality, key, exports, upload, held, painted)


def results_tabs(g: Any) -> Any:
    """The right-hand panel's tab group (placed before it has content: moving it later remounts
    the plots), or a tab group in the main panel for a GUI API without panels."""
    panel = g.add_panel() if hasattr(g, "add_panel") else None
    if panel is None:
        return g.add_tab_group()
    panel.dock_right()
    panel.set_width(WIDE_RESULTS)
    return panel


def build_results(g: Any, tabs: Any) -> Results:
    """The model's result tabs (the studies add theirs after these)."""
    with tabs.add_tab("Hysteresis"):
        hysteresis = g.add_plotly(plots.empty_figure("hysteresis"), aspect=0.85)
        metrics = g.add_markdown("*computing...*")
        paper = glossary.build(g)  # the paper's figures, the colour key, the definitions
    with tabs.add_tab("Force vs time"):
        time = g.add_plotly(plots.empty_figure("time"), aspect=0.75)
    with tabs.add_tab("Compare"):
        compare = g.add_markdown(NO_PINS)
    with tabs.add_tab("Antagonistic"):
        ant_note = g.add_markdown("")
        antagonistic = g.add_plotly(plots.empty_figure("antagonistic"), aspect=0.85,
                                    visible=False)
    return Results(hysteresis, metrics, time, compare, ant_note, antagonistic, paper,
                   tabs if hasattr(tabs, "dock_right") else None)


def show_pins(w: Widgets, names: tuple[str, ...], select: str | None = None) -> None:
    """The pin widgets for the pins ``names``, ``select`` (or the one picked) picked."""
    w.pin_pick.options = names or ("(none)",)
    pick = select if select in names else (w.pin_pick.value if w.pin_pick.value in names
                                           else (names[0] if names else "(none)"))
    w.pin_pick.value = pick
    w.pin_name.value = pick if names else ""
    w.unpin.disabled = not names
    w.pin.disabled = len(names) >= MAX_PINS
    free = [n for n in PIN_NAMES if n not in names]
    w.pin.label = f"Pin as {free[0]}" if free else "Pin (four already)"
