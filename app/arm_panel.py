"""The arm mode's widgets as typed handles: the "Arm of modules" folder and the "Arm" results
tab. Panels only build; :class:`~app.arm_view.ArmView` connects the callbacks and publishes
into the handles (as :mod:`app.panels` does for one module)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from scalejam_core.arm import MAX_MODULES, PATTERN_NAMES
from scalejam_core.scenario import quantity

from . import plots
from .arm_model import ArmState
from .arm_tables import EXTENSION_NOTE, NO_PINS
from .controls import label_of

__all__ = ["CUSTOM_PATTERN", "ArmControls", "ArmTab", "build_arm_controls", "build_arm_tab"]

CUSTOM_PATTERN = "(as ticked)"  # the pattern dropdown when the boxes are no named pattern


@dataclass
class ArmControls:
    """The "Arm of modules" folder's widgets (module k's are ``jam[k - 1]``, ``tension[k - 1]``)."""

    mode: Any
    modules: Any
    pattern: Any
    jam: list[Any]
    tension: list[Any]
    pin: Any
    unpin: Any

    def all(self) -> Iterator[Any]:
        yield from (self.mode, self.modules, self.pattern, *self.jam, *self.tension, self.pin,
                    self.unpin)


@dataclass
class ArmTab:
    """The "Arm" results tab."""

    note: Any
    plot: Any
    metrics: Any
    modules: Any
    pins: Any
    tab_id: str = ""  # the tab's container id (the page script brings it to the front by it)

    def all(self) -> Iterator[Any]:
        yield from (self.note, self.plot, self.metrics, self.modules, self.pins)


def build_arm_controls(g: Any, s: ArmState) -> ArmControls:
    """The folder, showing ``s`` (only its modules' boxes and tensions visible)."""
    q = quantity("f_t")  # each module's tension: the single module's limits and unit
    lo, hi = tuple(q.ui)
    with g.add_folder("Arm of modules", expand_by_default=False):
        g.add_markdown(EXTENSION_NOTE)
        mode = g.add_checkbox("arm mode", initial_value=False,
                              hint="Show an arm of modules in series instead of one module.")
        modules = g.add_slider("modules in series", min=1, max=MAX_MODULES, step=1,
                               initial_value=s.modules, hint="1 = proximal (at the base).")
        pattern = g.add_dropdown("pattern", (*PATTERN_NAMES, CUSTOM_PATTERN),
                                 initial_value=s.pattern if s.pattern in PATTERN_NAMES
                                 else CUSTOM_PATTERN, hint="Jam none, the proximal module, "
                                 "the distal one or all of them (or tick them below).")
        jam, tension = [], []
        for k in range(1, MAX_MODULES + 1):
            jam.append(g.add_checkbox(f"jam module {k}", initial_value=k in s.jam,
                                      visible=k <= s.modules))
            tension.append(g.add_slider(
                f"module {k}: {label_of('f_t')}", min=lo, max=hi, step=q.step,
                initial_value=s.tensions[k - 1], visible=k <= s.modules,
                hint=f"Module {k}'s wire tension when jammed (0 N when not). Valid "
                     f"{q.range_text(display=True)}."))
        pin = g.add_button("Pin this arm as A", hint="Keep the arm on screen: its tip "
                           "curve overlays the Arm plot and its tip metrics get a row.")
        unpin = g.add_button("Unpin the arms", disabled=True)
    return ArmControls(mode, modules, pattern, jam, tension, pin, unpin)


def build_arm_tab(g: Any, tabs: Any) -> ArmTab:
    """The "Arm" tab, after the model's and the studies' tabs."""
    with tabs.add_tab("Arm") as tab:
        note = g.add_markdown("*Tick 'arm mode' under 'Arm of modules' to run an arm of "
                              "modules in series.*")
        plot = g.add_plotly(plots.empty_figure("hysteresis"), aspect=0.85, visible=False)
        metrics = g.add_markdown("")
        modules = g.add_markdown("")
        pins = g.add_markdown(NO_PINS)
    return ArmTab(note, plot, metrics, modules, pins, str(getattr(tab, "_id", "")))
