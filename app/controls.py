"""The explorer's controls, generated from the parameters' own metadata.

Every control's label is words, symbol and unit ("jammed wire tension f_t [N]"); its hint says
what it means, where the value comes from (a Table 1 row, an equation, or "illustrative
extension") and its valid and usual ranges. Values the user types are committed as typed (the
page script holds keystrokes while the box has focus, until Enter or blur): the session
checks the committed value, widens a slider for a valid value beyond its ends (and says so),
or refuses it with the reason and shows the last good value again. Nothing here runs the model.
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Protocol

from scalejam_core.options import (
    OPTION_HELP,
    READING_HELP,
    READINGS,
    VALUE_HELP,
    ModelOptions,
)
from scalejam_core.parameters import Quantity
from scalejam_core.presets import PRESET_NAMES, get_preset
from scalejam_core.scenario import Scenario, parse_number, quantity

__all__ = ["FOLDERS", "Controls", "Handler", "hint_of", "label_of"]

# name -> (folder, kind): "slider" over the metadata's usual range, "text" for a number typed
# freely (values spanning decades, or without a usual range), in the unit --set uses.
FOLDERS: dict[str, tuple[str, ...]] = {
    "Actuation": ("f_t", "f_t_unjammed", "pressure"),
    "Pressure extension (illustrative)": ("p_max", "a_k", "a_s", "c_int"),
    "Geometry": ("d_s", "n_c", "w", "h", "l_s0", "r_o", "r_i", "alpha", "phi_sc", "r_0"),
    "Friction": ("mu_s", "mu_c", "v_0", "sigma_s"),
    "STIFF-FLOP module": ("k_B", "sigma_B", "r_e"),
    "Materials": ("E_s", "G_s", "E_sc", "G_sc"),
    "Protocol": ("amplitude", "period", "cycles"),
}
EXPANDED = ("Case", "Actuation")  # the folders worth opening on arrival
_TEXT = ("v_0", "sigma_s")  # span decades, take 1e-4 notation
LOAD_CASES = ("tension", "bending")
DEFAULT_PRESET_OF_CASE = {"tension": "tension", "bending": "bending-straight"}
STEPS_SLIDER = (200.0, 64000.0)  # [steps per cycle] the fixed-steps slider's range


def label_of(name: str) -> str:
    """Words, symbol and unit: "wire tension f_t [N]" (the hint has the full description)."""
    q = quantity(name)
    unit = f" [{q.display_unit}]" if q.display_unit else ""
    return f"{q.short} {q.symbol}{unit}"


def _usual(q: Quantity) -> str:
    return f"; usual {q.ui[0]:g} to {q.ui[1]:g} {q.display_unit}".rstrip() if q.ui else ""


def hint_of(name: str) -> str:
    q = quantity(name)
    return (f"{q.description[0].upper()}{q.description[1:]}. Source: {q.source}. "
            f"Valid {q.range_text(display=True)}{_usual(q)}.")


def _decimals(step: float) -> int:
    if step <= 0 or step >= 1:
        return 0
    return max(0, -math.floor(math.log10(step) + 1e-9))


def shown(name: str, v: float) -> float:
    """A value as a control shows it: rounded to its step (30.0000000 -> 30)."""
    q = quantity(name)
    if not math.isfinite(v):
        return v
    if q.step > 0 and name not in _TEXT:
        return round(v, _decimals(q.step) + 2)
    return float(f"{v:.9g}")


def _cover(handle: Any, v: float) -> None:
    """Let a slider's box show every decimal of ``v`` (a map cell at 26.25 showed 26.3 while
    the link held 26.25): viser limits the digits a box shows and takes to its precision."""
    digits = len(f"{v:.6f}".rstrip("0").partition(".")[2])
    if getattr(handle, "precision", digits) < digits:
        handle.precision = digits


def text_of(v: float) -> str:
    return f"{v:.6g}"


class Handler(Protocol):
    """What the session does when a control changes (``client`` is who changed it)."""

    def on_setting(self, name: str, value: float, client: Any) -> None: ...
    def on_setting_text(self, name: str, text: str, client: Any) -> None: ...
    def on_option(self, name: str, value: str, client: Any) -> None: ...
    def on_preset(self, name: str, client: Any) -> None: ...
    def on_load_case(self, case: str, client: Any) -> None: ...
    def on_reading(self, reading: str, client: Any) -> None: ...
    def on_straight(self, straight: bool, client: Any) -> None: ...
    def on_auto_steps(self, auto: bool, client: Any) -> None: ...
    def on_steps(self, steps: float, client: Any) -> None: ...
    def on_reset(self, client: Any) -> None: ...


@dataclass
class _Numeric:
    name: str
    handle: Any
    kind: str  # "slider" | "text"


class Controls:
    """Builds the parameter panel on a viser GUI API and keeps it in step with a Scenario."""

    def __init__(self, gui: Any, handler: Handler, scenario: Scenario) -> None:
        self._gui = gui
        self._handler = handler
        self._local = threading.local()
        self.numeric: dict[str, _Numeric] = {}
        self.handles: dict[str, Any] = {}
        self._build(scenario)

    # --- programmatic writes never count as the user's ----------------------------------------
    @contextmanager
    def quiet(self) -> Iterator[None]:
        """Write to controls without their callbacks acting (viser runs them synchronously)."""
        self._local.quiet = getattr(self._local, "quiet", 0) + 1
        try:
            yield
        finally:
            self._local.quiet -= 1

    @property
    def writing(self) -> bool:
        return getattr(self._local, "quiet", 0) > 0

    def _guarded(self, fn: Callable[..., None]) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            if not self.writing:
                fn(event.target.value, event.client)
        return cb

    # --- building ----------------------------------------------------------------------------
    def _build(self, s: Scenario) -> None:
        g, h, hd = self._gui, self.handles, self._handler
        with g.add_folder("Case", expand_by_default=True):
            h["preset"] = g.add_dropdown(
                "preset", PRESET_NAMES, initial_value=s.preset,
                hint="A starting point, each from its source: " + "; ".join(
                    f"{n}: {get_preset(n).description}" for n in PRESET_NAMES)
                + " Choosing a preset resets every parameter.")
            h["load_case"] = g.add_dropdown(
                "load case", LOAD_CASES, initial_value=s.design.load.kind,
                hint="Pure tension of the scaled spring (Eq. 9), or pure bending of the "
                     "STIFF-FLOP module inside it (Eqs. 10-20).")
            h["reading"] = g.add_dropdown(
                "reading of the equations", READINGS, initial_value=s.reading,
                hint=" ".join(f"{r}: {t}." for r, t in READING_HELP.items())
                + " Switching keeps every value you changed.")
            h["reading_note"] = g.add_markdown("")
            h["reset"] = g.add_button("Reset to preset",
                                      hint="Every parameter and option back to the preset.")
        h["preset"].on_update(self._guarded(hd.on_preset))
        h["load_case"].on_update(self._guarded(hd.on_load_case))
        h["reading"].on_update(self._guarded(hd.on_reading))
        h["reset"].on_click(lambda e: hd.on_reset(e.client))
        for folder, names in FOLDERS.items():
            nested = folder == "Pressure extension (illustrative)"
            if nested:
                continue
            with g.add_folder(folder, expand_by_default=folder in EXPANDED):
                if folder == "Actuation":
                    for name in names:
                        self._numeric(name, s)
                    h["pressure_note"] = g.add_markdown("")
                    with g.add_folder("Pressure extension (illustrative)",
                                      expand_by_default=False):
                        g.add_markdown("*Not in the paper: MODEL.md section 7. The split "
                                       "between a_k and c_int is arbitrary until measured.*")
                        for name in FOLDERS["Pressure extension (illustrative)"]:
                            self._numeric(name, s)
                    continue
                for name in names:
                    if name == "r_0":
                        h["straight"] = g.add_checkbox(
                            "straight module (r_0 = inf)",
                            initial_value=math.isinf(s.design.module.r_0),
                            hint="An initially straight module: theta_0 = 0 (Table 1 gives "
                                 "r_0 = 1000 mm for 'initially straight').")
                        h["straight"].on_update(self._guarded(hd.on_straight))
                    self._numeric(name, s)
                if folder == "Protocol":
                    h["auto_steps"] = g.add_checkbox(
                        "automatic steps", initial_value=s.auto_steps,
                        hint="Double the time steps per cycle from 2000 until the peak, break "
                             "and loop energy settle to 0.2% (within the server's sample "
                             "budget).")
                    h["auto_steps"].on_update(self._guarded(hd.on_auto_steps))
                    q = quantity("steps_per_cycle")
                    h["steps"] = g.add_slider(
                        "steps per cycle", min=STEPS_SLIDER[0], max=STEPS_SLIDER[1], step=100,
                        initial_value=float(min(max(s.protocol.steps_per_cycle,
                                                    STEPS_SLIDER[0]), STEPS_SLIDER[1])),
                        hint=f"Time steps per cycle when not automatic. Source: {q.source}.")
                    h["steps"].on_update(self._guarded(hd.on_steps))
                    h["steps_note"] = g.add_markdown("")
        with g.add_folder("Model options", expand_by_default=False):
            g.add_markdown("*One choice per ambiguous equation; the first value is MODEL.md's "
                           "default. The reading sets the first four.*")
            for name, enum in ModelOptions.names().items():
                cur = getattr(s.design.options, name).value
                values = tuple(m.value for m in enum)
                hint = (f"{OPTION_HELP[name][0].upper()}{OPTION_HELP[name][1:]}. "
                        + " ".join(f"{m.value}: {VALUE_HELP[m]}." for m in enum))
                h[f"opt:{name}"] = g.add_dropdown(name.replace("_", " "), values,
                                                  initial_value=cur, hint=hint)
                h[f"opt:{name}"].on_update(self._guarded(functools.partial(hd.on_option,
                                                                           name)))

    def _numeric(self, name: str, s: Scenario) -> None:
        q = quantity(name)
        v = s.value(name)
        label, hint = label_of(name), hint_of(name)
        if q.ui and name not in _TEXT:
            lo, hi = q.ui
            init = shown(name, min(max(v if math.isfinite(v) else hi, lo), hi))
            lo, hi = min(lo, init), max(hi, init)
            handle = self._gui.add_slider(label, min=lo, max=hi, step=q.step or (hi - lo) / 100,
                                          initial_value=init, hint=hint)
            kind = "slider"
            handle.on_update(self._guarded(functools.partial(self._handler.on_setting, name)))
        else:
            handle = self._gui.add_text(label, initial_value=text_of(v), hint=hint)
            kind = "text"
            handle.on_update(self._guarded(functools.partial(self._handler.on_setting_text,
                                                             name)))
        self.numeric[name] = _Numeric(name, handle, kind)
        self.handles[name] = handle

    # --- showing a scenario ------------------------------------------------------------------
    def slider_uuids(self) -> list[str]:
        """Sliders whose typed values the session (not the transport) range-checks."""
        return [n.handle._impl.uuid for n in self.numeric.values() if n.kind == "slider"]

    def widen(self, name: str, value: float) -> bool:
        """Stretch a slider so that it can show ``value``; True if it had to."""
        n = self.numeric[name]
        if n.kind != "slider" or not math.isfinite(value):
            return False
        h = n.handle
        q = quantity(name)
        places = _decimals(q.step) + 2 if q.step > 0 else 6
        unit = 10.0 ** -places
        changed = False
        with self.quiet():  # rounded outward, so the range holds the value exactly
            if value < h.min:
                h.min, changed = math.floor(value / unit) * unit, True
            if value > h.max:
                h.max, changed = math.ceil(value / unit) * unit, True
        return changed

    def show(self, s: Scenario) -> None:
        """Every control shows ``s`` (writes only what differs; no callback acts)."""
        h = self.handles
        with self.quiet():
            for name, n in self.numeric.items():
                v = s.value(name)
                if n.kind == "slider":
                    if not math.isfinite(v):
                        continue  # r_0 of a straight module: the checkbox says it
                    v = shown(name, v)
                    self.widen(name, v)
                    _cover(n.handle, v)
                    if n.handle.value != v:
                        n.handle.value = v
                else:
                    text = text_of(v)
                    try:
                        same = parse_number(name, n.handle.value) == float(text)
                    except ValueError:
                        same = False
                    if not same:
                        n.handle.value = text
            for key, value in (("preset", s.preset), ("reading", s.reading),
                               ("load_case", s.design.load.kind)):
                if h[key].value != value:
                    h[key].value = value
            if h["straight"].value != math.isinf(s.design.module.r_0):
                h["straight"].value = math.isinf(s.design.module.r_0)
            if h["auto_steps"].value != s.auto_steps:
                h["auto_steps"].value = s.auto_steps
            steps = float(s.protocol.steps_per_cycle)
            if not s.auto_steps and h["steps"].value != steps:
                self.widen_steps(steps)
                h["steps"].value = steps
            for name in ModelOptions.names():
                v = getattr(s.design.options, name).value
                if h[f"opt:{name}"].value != v:
                    h[f"opt:{name}"].value = v
        self.enable(s)

    def widen_steps(self, steps: float) -> None:
        h = self.handles["steps"]
        with self.quiet():
            h.min, h.max = min(h.min, steps), max(h.max, steps)

    def restore(self, name: str, s: Scenario) -> None:
        """Show the value in force again (after a refused edit)."""
        n = self.numeric[name]
        v = s.value(name)
        with self.quiet():
            if n.kind == "slider" and math.isfinite(v):
                n.handle.value = shown(name, v)
            elif n.kind == "text":
                n.handle.value = text_of(v)

    def box(self, name: str) -> tuple[str, str]:
        """(the control's id, the text its box shows now): the page selects it after a
        refusal, so that the next key replaces it."""
        h = self.numeric[name].handle
        return h._impl.uuid, str(h.value)

    def enable(self, s: Scenario) -> None:
        """Enable, disable and explain what the load case and the module's shape allow."""
        h = self.handles
        tension = s.design.load.kind == "tension"
        straight = math.isinf(s.design.module.r_0)
        mod = s.design.module
        with self.quiet():
            for name in ("k_B", "sigma_B", "r_e", "p_max", "a_k", "a_s", "c_int", "pressure"):
                if h[name].disabled != tension:
                    h[name].disabled = tension
            h["straight"].disabled = tension
            h["r_0"].disabled = tension or straight
            h["r_0"].visible = not straight
            h["steps"].disabled = s.auto_steps
        inert = mod.a_k == 0 and mod.a_s == 0 and mod.c_int == 0
        if tension:
            note = ("*Chamber pressure applies to the bending case only: the tension test has "
                    "no pressurized module.*")
        elif inert:
            note = ("*Pressure has no effect here: a_k = a_s = c_int = 0 (the paper's model). "
                    "Raise them under 'Pressure extension (illustrative)', or pick the "
                    "antagonistic preset.*")
        else:
            note = ("*Chamber pressure is an illustrative extension, not in the paper "
                    f"(a_k = {mod.a_k:g}, a_s = {mod.a_s:g}, c_int = {mod.c_int:g} N at "
                    f"p_max = {mod.p_max / 1e3:g} kPa).*")
        if h["pressure_note"].content != note:
            h["pressure_note"].content = note

    def set_label(self, name: str, text: str) -> None:
        h = self.numeric[name].handle
        if h.label != text:
            with self.quiet():
                h.label = text

    def set_note(self, key: str, text: str) -> None:
        if self.handles[key].content != text:
            self.handles[key].content = text
