"""The explorer's tables as markdown: metrics, compare (pins), robustness and fit.

Every number goes through the one formatter (:func:`scalejam_core.formatting.format_value`,
which the review and the CLI use too), and every user-supplied string (a pin name, a file or
curve name) through :func:`plain` before it reaches markdown, which viser renders as HTML.
"""

from __future__ import annotations

import html
import math
import re

from scalejam_core import Design
from scalejam_core.fit import FitResult
from scalejam_core.formatting import format_value
from scalejam_core.results import metric_rows
from scalejam_core.studies import Robustness
from scalejam_core.studies.dataset import metric_attrs

from .compute import ROBUST_N, Computed, spring_softening
from .controls import label_of

__all__ = ["DIGITS", "NO_PINS", "compare_markdown", "fit_markdown", "metric_unit",
           "metrics_markdown", "plain", "ratio_text", "reading_note", "robust_markdown"]

NO_PINS = ("*No pins yet. \"Pin as A\" keeps the current design; change something and its "
           "curves, metrics and ratio to A show here.*")
_SCALE = {"N": ("mN", 1e3), "m": ("mm", 1e3), "J": ("mJ", 1e3)}
_MARKDOWN = re.compile(r"([\\`*_{}\[\]()#+\-.!|~])")  # <, > and & are left to html.escape


def plain(text: str) -> str:
    """``text`` as literal characters in markdown that renders HTML: no tag, entity, link or
    emphasis survives (``<`` becomes ``&lt;``, ``[`` becomes ``\\[``, a newline a space)."""
    one_line = " ".join(str(text).split())
    return html.escape(_MARKDOWN.sub(r"\\\1", one_line), quote=False)


DIGITS = ".3g"  # the significant digits of every table's numbers (metrics, compare, the arm's)


def _num(v: float | bool | None, unit: str, spec: str = DIGITS) -> str:
    return format_value(v, spec, unit)


def _force(v: float | None) -> str:
    if v is None:
        return "—"
    return _num(v * 1e3, "mN") if abs(v) < 1.0 else _num(v, "N")


def ratio_text(v: float | None) -> str:
    """A ratio as every table shows it: three significant digits and ×; "—" for none."""
    return "—" if v is None else f"{v:.3g}×"


def metric_unit(metric: str) -> tuple[str, float]:
    """The display unit of a study metric and the factor from its SI unit ("" for a ratio,
    whose CF unit is "1")."""
    unit = metric_attrs(metric).get("units", "")
    if unit == "1":
        return "", 1.0
    for si, (shown, factor) in _SCALE.items():
        if unit == si:
            return shown, factor
    return unit, 1.0


_SHOWN = ("peak_force_N", "break_force_N", "break_displacement_m", "elastic_stiffness_N_per_m",
          "plastic_stiffness_N_per_m", "secant_stiffness_N_per_m", "loop_energy_J")


def metrics_markdown(c: Computed) -> str:
    """The metrics table: jammed, unjammed and their ratio, with why a value is missing."""
    cmp = c.comparison
    j = cmp.jammed.metrics
    rows = ["| | jammed | unjammed | ratio |", "|---|---|---|---|"]
    for r in metric_rows(cmp):
        if r.key not in _SHOWN:
            continue
        if r.key.endswith("_N"):
            jv = _force(None if r.jammed is None else r.jammed / r.scale)
            uv = _force(None if r.unjammed is None else r.unjammed / r.scale)
        else:
            jv, uv = _num(r.jammed, r.unit), _num(r.unjammed, r.unit)
        rows.append(f"| {r.label} | {jv} | {uv} | {ratio_text(r.ratio) if r.ratio_key else ''} |")
    notes = []
    if j.self_locking:
        notes.append("**Self-locking faces** (tan alpha <= mu_s): the scales never slip, so "
                     "there is no break and no plastic branch.")
    elif j.break_force_N is None:
        notes.append("No break in the jammed run: the scales stay stuck over the whole stroke "
                     "(the plateau is above the peak force).")
    if cmp.unjammed.metrics.wire_tension_N <= 0.0:
        notes.append("— : the unjammed run has no wire tension, so its scales carry nothing and "
                     "never break; its plastic ratio is over its whole loading branch.")
    res = cmp.resolution
    steps = f"{res.steps_per_cycle:,} steps per cycle"
    if res.auto:
        steps += (" (chosen automatically: metrics settled)" if res.converged
                  else " (automatic steps did **not** settle; see the warning)")
    notes.append(steps + ".")
    notes += [f"**Warning:** {w}" for w in cmp.warnings]
    return "\n".join(rows) + "\n\n" + "\n\n".join(notes)


_COMPARE_ROWS = (
    ("jammed", "peak_force_N", "jammed peak force"),
    ("jammed", "break_force_N", "jammed break force"),
    ("jammed", "elastic_stiffness_N_per_m", "jammed elastic stiffness"),
    ("jammed", "plastic_stiffness_N_per_m", "jammed plastic stiffness"),
    ("jammed", "loop_energy_J", "jammed loop energy"),
    ("unjammed", "peak_force_N", "unjammed peak force"),
    ("unjammed", "elastic_stiffness_N_per_m", "unjammed stiffness"),
    ("ratio", "peak_force", "peak force ratio"),
    ("ratio", "elastic_stiffness", "elastic stiffness ratio"),
)


def compare_markdown(c: Computed) -> str:
    """Current against each pin: one column per pin, and current / A (pin names escaped)."""
    if not c.pins:
        return NO_PINS
    runs = [("current", c.comparison), *((plain(n), cmp) for n, cmp in c.named_pins)]
    head = "| | " + " | ".join(n for n, _ in runs) + f" | current/{runs[1][0]} |"
    rows = [head, "|---" * (len(runs) + 2) + "|"]
    for side, key, label in _COMPARE_ROWS:
        vals = []
        for _, cmp in runs:
            if side == "ratio":
                vals.append(getattr(cmp.ratios, key))
            else:
                vals.append(getattr(getattr(cmp, side).metrics, key))
        if side == "ratio":
            cells = [ratio_text(v) for v in vals]
        elif key.endswith("_N"):
            cells = [_force(v) for v in vals]
        elif key == "loop_energy_J":
            cells = [_num(None if v is None else v * 1e3, "mJ") for v in vals]
        else:
            cells = [_num(v, "N/m") for v in vals]
        a, cur = vals[1], vals[0]
        rel = "—" if a in (None, 0) or cur is None else f"{cur / a:.3g}×"
        rows.append(f"| {label} | " + " | ".join(cells) + f" | {rel} |")
    return "\n".join(rows)


def robust_markdown(r: Robustness) -> str:
    """The spread of the band's metrics: nominal, 5%, 95% and the relative spread."""
    rows = ["| metric | nominal | 5% | 95% | spread |", "|---|---|---|---|---|"]
    for key in ("jammed_peak_force_N", "jammed_break_force_N", "jammed_elastic_stiffness_N_per_m",
                "jammed_loop_energy_J", "ratio_peak_force", "ratio_elastic_stiffness"):
        sp = r.spread.get(key)
        if not sp or not sp.get("count"):
            continue
        unit, factor = metric_unit(key)
        nom = sp["nominal"]
        cells = [f"{v * factor:.4g}" for v in (nom, sp["p5"], sp["p95"])]
        rel = (sp["p95"] - sp["p5"]) / abs(nom) if nom else math.nan
        rows.append(f"| {metric_attrs(key).get('long_name', key)}{f' [{unit}]' if unit else ''} | "
                    + " | ".join(cells) + f" | {rel:.1%} |")
    bounds = ", ".join(f"{k} {lo:.4g} to {hi:.4g}" for k, (lo, hi) in r.bounds.items())
    bad = int((~r.valid).sum())
    note = f" ({bad} samples left out: mu_c above mu_s)" if bad else ""
    return (f"{ROBUST_N} Sobol samples over {bounds}{note}; the band on the hysteresis plot "
            "is their 5-95% range.\n\n" + "\n".join(rows))


def fit_markdown(res: FitResult) -> str:
    """The fitted values with their errors and intervals, the goodness of fit and warnings."""
    rows = ["| parameter | value | ± std. error | 95% interval | unit |", "|---|---|---|---|---|"]
    for p in res.parameters:
        se = p.stderr  # each number to the digits its standard error supports
        ci = ("—" if p.ci95 is None else
              f"{format_value(p.ci95[0], '.4g', error=se)} to "
              f"{format_value(p.ci95[1], '.4g', error=se)}")
        rows.append(f"| {label_of(p.name)} | {format_value(p.value, '.5g', error=se)} | "
                    f"{format_value(se, error=se)} | {ci} | {p.unit or '-'} |")
    curves = [f"{plain(c.name)}: RMSE {c.rmse_N * 1e3:.3g} mN"
              + (f", R² {c.r2:.4f}" if c.r2 is not None else "") for c in res.curves]
    head = (f"**Fit** of {', '.join(res.names)} to {res.n_points:,} points: RMSE "
            f"{res.rmse_N * 1e3:.3g} mN" + (f", R² {res.r2:.4f}" if res.r2 is not None else "")
            + (", converged." if res.converged else ", **not converged**."))
    warn = "".join(f"\n\n**Warning:** {plain(w)}" for w in res.warnings)
    return head + "\n\n" + "\n".join(rows) + "\n\n" + "; ".join(curves) + "." + warn



def reading_note(design: Design) -> str:
    """How much softer the physics-corrected reading makes the bare spring."""
    return (f"*Physics-corrected section constants make the bare spring "
            f"{spring_softening(design):.3g}× softer than as published ({design.load.kind}), "
            "so jammed/unjammed ratios are far larger there.*")
