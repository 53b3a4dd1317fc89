"""What the arm mode shows of a run, without viser: the tip hysteresis of the pattern beside
"none" (plotly traces in the plots' style), the tip metrics with their ratios, and the
per-module table. Every number goes through the one formatter; nothing shown is NaN.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from scalejam_core.arm import ArmResult
from scalejam_core.formatting import format_value
from scalejam_core.results import METRIC_ROWS

from .arm_model import ArmComputed
from .plots import PIN_DASHES, RUN_COLORS, figure_dict, pick_indices
from .tables import DIGITS, ratio_text

__all__ = ["EXTENSION_NOTE", "MODULE_HEAD", "NO_PINS", "PIN_HEAD", "TITLE", "arm_figure",
           "arm_metrics_markdown", "arm_modules_markdown", "arm_pins_markdown", "arm_traces",
           "module_rows", "pattern_label", "pin_rows", "tip_rows"]

TITLE = "Arm: tip hysteresis (extension)"
EXTENSION_NOTE = ("*An extension, not in the paper (MODEL.md section 12): N bending modules in "
                  "series from a clamped base, proximal first, the tip pushed sideways. "
                  "Steps and cycles are the Protocol folder's (fixed steps).*")


def _curve(r: ArmResult) -> tuple[list[float], list[float]]:
    idx = pick_indices(r.t.size)
    return ((r.displacement[idx] * 1e3).tolist(), (r.force[idx] * 1e3).tolist())


def pattern_label(c: ArmComputed) -> str:
    """The pattern's name and the jammed modules' numbers."""
    jam = ",".join(map(str, c.result.jammed))
    return f"{c.state.pattern} (jammed {jam})" if jam else "none jammed"


def arm_traces(c: ArmComputed, index: int) -> list[dict[str, Any]]:
    """Tip force [mN] against tip displacement [mm]: the pattern (the jammed colour), "none"
    (the unjammed colour), each pinned arm's pattern in its own dash, and the instant shown."""
    out: list[dict[str, Any]] = []
    runs = ((c.result, pattern_label(c), "jammed"), (c.none, "none jammed", "unjammed"))
    for r, name, side in runs[: 1 if c.result is c.none else 2]:
        x, y = _curve(r)
        out.append({"type": "scatter", "mode": "lines", "x": x, "y": y, "name": name,
                    "line": {"color": RUN_COLORS[side], "width": 2}})
    for k, (pin, p) in enumerate(c.pins):
        x, y = _curve(p.result)
        out.append({"type": "scatter", "mode": "lines", "x": x, "y": y, "opacity": 0.8,
                    "name": f"{pin}: {pattern_label(p)}, {p.state.modules} modules",
                    "line": {"color": RUN_COLORS["jammed"], "width": 1.5,
                             "dash": PIN_DASHES[k % len(PIN_DASHES)]}})
    i = min(max(index, 0), c.result.t.size - 1)
    out.append({"type": "scatter", "mode": "markers", "name": "now", "showlegend": False,
                "x": [float(c.result.displacement[i]) * 1e3],
                "y": [float(c.result.force[i]) * 1e3],
                "marker": {"color": RUN_COLORS["jammed"], "size": 11, "symbol": "circle"}})
    return out


def arm_figure(c: ArmComputed, index: int, *, dark: bool = False) -> dict[str, Any]:
    return figure_dict("hysteresis", arm_traces(c, index), dark=dark, title=TITLE)


def tip_rows(c: ArmComputed) -> list[tuple[str, ...]]:
    """Section 8's metrics on the tip loop: (metric, pattern, none, ratio against none)."""
    rows: list[tuple[str, ...]] = []
    for key, label, unit, scale, ratio_key in METRIC_ROWS:
        if key == "wire_tension_N":
            continue
        vals = []
        for r in (c.result, c.none):
            v = getattr(r.metrics, key)
            vals.append(format_value(v if v is None or isinstance(v, bool) else v * scale,
                                     DIGITS, unit))
        ratio = getattr(c.ratios, ratio_key) if ratio_key else None
        rows.append((label, *vals, "" if ratio is None else ratio_text(ratio)))
    k, k0 = c.result.tip_stiffness_N_per_m, c.none.tip_stiffness_N_per_m
    rows.append(("small-deflection tip stiffness", format_value(k, DIGITS, "N/m"),
                 format_value(k0, DIGITS, "N/m"), ratio_text(k / k0)))
    rows.append(("end force / peak", format_value(c.result.end_drift, ".2g"),
                 format_value(c.none.end_drift, ".2g"), ""))
    return rows


def _markdown(head: tuple[str, ...], rows: list[tuple[str, ...]]) -> str:
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head),
                      *("| " + " | ".join(r) + " |" for r in rows)])


def arm_metrics_markdown(c: ArmComputed) -> str:
    """Section 8's metrics on the tip loop, the pattern beside "none", with their ratios."""
    res = c.protocol
    return (f"**Tip of {c.state.modules} modules** ({res.steps_per_cycle} steps per cycle, "
            f"{res.cycles} cycle{'s' if res.cycles != 1 else ''}; computed in "
            f"{c.seconds * 1e3:.0f} ms)\n\n"
            + _markdown(("tip", pattern_label(c), "none", "ratio"), tip_rows(c)))


def module_rows(c: ArmComputed) -> list[tuple[str, ...]]:
    """Per module (1 = proximal): jammed, tension [N], slipped, friction and damping [mJ],
    peak angle [deg], as shown."""
    rows: list[tuple[str, ...]] = []
    for i, m in enumerate(c.result.modules):
        peak = float(m.angle[int(np.argmax(np.abs(m.angle)))])
        rows.append((str(i + 1), format_value(m.f_t_N > 0.0), format_value(m.f_t_N, ".3g"),
                     format_value(m.slipped), format_value(m.friction_energy_J * 1e3, DIGITS),
                     format_value(m.damping_energy_J * 1e3, DIGITS),
                     format_value(float(np.degrees(peak)), DIGITS)))
    return rows


PIN_HEAD = ("arm", "modules", "pattern", "f_t [N]", "peak [mN]", "× none", "elastic [N/m]",
            "× none", "loop [mJ]", "slipped")
NO_PINS = ("*No pinned arms. \"Pin this arm\" keeps the arm on screen (A to D): its tip "
           "curve overlays the plot and its tip metrics get a row here.*")


def pin_rows(c: ArmComputed) -> list[tuple[str, ...]]:
    """The arm on screen ("now") and each pinned arm: its pattern, tensions and tip metrics,
    each with its ratio against its own "none"."""
    rows: list[tuple[str, ...]] = []
    for name, a in (("now", c), *c.pins):
        m, q = a.result.metrics, a.ratios
        tensions = ",".join(f"{a.state.tensions[k - 1]:g}" for k in sorted(a.state.jam))
        slipped = ",".join(str(i + 1) for i, mm in enumerate(a.result.modules) if mm.slipped)
        rows.append((name, str(a.state.modules), a.state.pattern, tensions or "—",
                     format_value(m.peak_force_N * 1e3, DIGITS), ratio_text(q.peak_force),
                     format_value(m.elastic_stiffness_N_per_m, DIGITS),
                     ratio_text(q.elastic_stiffness), format_value(m.loop_energy_J * 1e3, DIGITS),
                     slipped or "—"))
    return rows


def arm_pins_markdown(c: ArmComputed) -> str:
    """The pinned arms beside the arm on screen (or how to pin one)."""
    if not c.pins:
        return NO_PINS
    return "**Pinned arms** (tip)\n\n" + _markdown(PIN_HEAD, pin_rows(c))


MODULE_HEAD = ("module", "jammed", "f_t [N]", "slipped", "friction [mJ]", "damping [mJ]",
               "peak θ [°]")


def arm_modules_markdown(c: ArmComputed) -> str:
    """The per-module table of the pattern's run."""
    return "**Modules** (1 = proximal)\n\n" + _markdown(MODULE_HEAD, module_rows(c))
