"""The panel's buttons and boxes wired to the tab: one callback per widget, as viser's
examples attach them, through a small Protocol of what the tab offers (as
:class:`app.controls.Handler` does for the parameter controls)."""

from __future__ import annotations

from typing import Any, Protocol

from .display import Display
from .panels import Widgets

__all__ = ["PanelHost", "wire"]


class PanelHost(Protocol):
    """What the panel's widgets ask of the tab."""

    def undo(self, client: Any = None) -> None: ...

    def redo(self, client: Any = None) -> None: ...

    def pin(self, client: Any = None) -> None: ...

    def unpin(self, name: str, client: Any = None) -> None: ...

    def rename_pin(self, old: str, new: str, client: Any = None) -> None: ...

    def show_pins(self) -> None: ...

    def copy_link(self, client: Any) -> None: ...

    def set_theme(self, *, dark: bool) -> None: ...

    def set_render(self, *, fast: bool) -> None: ...

    def export(self, key: str, client: Any = None) -> None: ...

    def load_file(self, f: Any, client: Any = None) -> None: ...

    def submit(self) -> None: ...


def wire(w: Widgets, d: Display, tab: PanelHost) -> None:
    """Attach each of the panel's widgets to what it does."""
    w.undo.on_click(lambda e: tab.undo(e.client))
    w.redo.on_click(lambda e: tab.redo(e.client))
    w.pin.on_click(lambda e: tab.pin(e.client))
    w.unpin.on_click(lambda e: tab.unpin(w.pin_pick.value, e.client))
    w.pin_name.on_update(lambda e: tab.rename_pin(w.pin_pick.value, e.target.value, e.client))
    w.pin_pick.on_update(lambda e: tab.show_pins())
    w.pin_3d.on_update(lambda e: d.show())
    w.copy.on_click(lambda e: tab.copy_link(e.client))
    w.play.on_click(lambda _: d.toggle_play())
    w.speed.on_update(lambda e: d.set_speed(float(e.target.value)))
    w.time.on_update(lambda e: d.scrub(e.target.value))
    w.dark.on_update(lambda e: tab.set_theme(dark=bool(e.target.value)))
    w.quality.on_update(lambda e: tab.set_render(fast=not e.target.value))

    @w.held.on_update
    def _(e: Any) -> None:  # the page reports a slider held or let go (app.display)
        if d.hold(bool(e.target.value)):
            tab.submit()  # let go with the view held back: the latest result's view

    w.painted.on_update(lambda e: d.painted(e.target.value))  # plots painted (app.display)
    for key, button in w.exports.items():
        button.on_click(lambda e, k=key: tab.export(k, e.client))
    w.upload.on_upload(lambda e: tab.load_file(e.target.value, e.client))
