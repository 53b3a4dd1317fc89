"""Figures of a result: model results -> plotly figures. Pure functions, no viewer state.

In a notebook, :func:`hysteresis_figure`, :func:`force_time_figure` and
:func:`antagonistic_figure` give the explorer's figures of a ``Comparison`` as ``go.Figure``
(``fig.show()``, ``fig.write_html(...)``)::

    from scalejam_core import Scenario
    from scalejam_core.figures import hysteresis_figure

    cmp = Scenario.from_preset("bending-bent").with_values({"f_t": 3.0}).run()
    hysteresis_figure(cmp).show()

Underneath, ``*_traces`` turn results into plotly trace dicts; ``figure_dict`` wraps them in a
figure and ``figure_json`` serialises it directly: building and validating a ``go.Figure`` per
slider change costs tens of milliseconds, the JSON about one (the explorer's hot path).
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from typing import Any

import numpy as np
import plotly.graph_objects as go

from .results import Comparison, SimulationResult

__all__ = ["MAX_POINTS", "PIN_DASHES", "RUN_COLORS", "TITLES", "Antagonism", "Pinned",
           "antagonistic_figure", "antagonistic_traces", "figure_dict", "figure_json",
           "force_time_figure", "force_time_traces", "hysteresis_figure", "hysteresis_traces",
           "make_figure", "pick_indices", "plots_html"]

MAX_POINTS = 300  # per curve on screen: enough to draw a loop, small enough to send at 20 Hz
SIGNIFICANT = 5  # digits sent per number: far below what a plot can show, a third of repr()
# One colour per run, everywhere: plots, the 3D (the springs are tinted with these) and tables.
RUN_COLORS = {"jammed": "#1f5fbf", "unjammed": "#6b6b6b"}
JAMMED, UNJAMMED = RUN_COLORS["jammed"], RUN_COLORS["unjammed"]
PIN_DASHES = ("dash", "dot", "dashdot", "longdash")  # pins A-D: the run's colour, own dash
LAYOUT: dict[str, Any] = {
    "margin": {"l": 55, "r": 10, "t": 36, "b": 42},
    # Below the x axis' title at every size: a legend placed in the plot area's units (y < 0)
    # ran into the title as soon as it wrapped to a second row or the plot was small; placed
    # at the figure's bottom edge, the x axis (automargin, :func:`figure_dict`) makes room
    # for its ticks and title above it.
    "legend": {"orientation": "h", "xref": "container", "yref": "container", "x": 0.0,
               "y": 0.0, "yanchor": "bottom", "font": {"size": 10}, "tracegroupgap": 0},
    "font": {"size": 11},
    "uirevision": "keep",  # keep the user's zoom across updates
}


def _ink(dark: bool) -> str:
    """The marker colour that stands out on the plot's background."""
    return "#f8f9fa" if dark else "#111111"


def _stride(n: int) -> int:
    return max(1, -(-n // MAX_POINTS))


def _short(a: np.ndarray) -> list[float]:
    """Values rounded to SIGNIFICANT digits relative to the array's largest magnitude."""
    scale = float(np.max(np.abs(a))) if a.size else 0.0
    if scale == 0.0 or not np.isfinite(scale):
        return a.tolist()
    decimals = max(0, SIGNIFICANT - 1 - int(np.floor(np.log10(scale))))
    return np.round(a, decimals).tolist()


@functools.lru_cache(maxsize=16)
def pick_indices(n_total: int) -> np.ndarray:
    """The samples a curve of ``n_total`` samples is drawn with (always the last one)."""
    return np.unique(np.concatenate([np.arange(0, n_total, _stride(n_total)), [n_total - 1]]))


def _pick(a: np.ndarray, n_total: int) -> list[float]:
    return _short(a[pick_indices(n_total)])


def _line(x, y, name, color, dash=None, width=2, opacity=1.0, group=None) -> dict[str, Any]:
    d: dict[str, Any] = {"type": "scatter", "mode": "lines", "x": x, "y": y, "name": name,
                         "line": {"color": color, "width": width, **({"dash": dash} if dash
                                                                      else {})}}
    if opacity != 1.0:
        d["opacity"] = opacity
    if group is not None:
        d["legendgroup"] = group
    return d


def _marker(x, y, name, color, symbol, size=10, show=True, edge="black") -> dict[str, Any]:
    return {"type": "scatter", "mode": "markers", "x": x, "y": y, "name": name,
            "showlegend": show, "marker": {"color": color, "symbol": symbol, "size": size,
                                            "line": {"width": 2, "color": edge}}}


def _break(r: SimulationResult) -> tuple[list[float], list[float]]:
    m = r.metrics
    if m.break_force_N is None or m.break_displacement_m is None:
        return [], []
    return [m.break_displacement_m * 1e3], [m.break_force_N * 1e3]


Pinned = tuple[str, Comparison]  # (the pin's name, its runs)


def _runs(cmp: Comparison) -> tuple[tuple[SimulationResult, str], ...]:
    return ((cmp.jammed, "jammed"), (cmp.unjammed, "unjammed"))


def hysteresis_traces(cmp: Comparison, index: int, *, pins: tuple[Pinned, ...] = (),
                      dark: bool = False) -> list[dict[str, Any]]:
    """Force [mN] against displacement [mm]: jammed and unjammed, breaks, the current instant,
    and each pin's curves in the run's colour with the pin's own dash."""
    out = []
    for r, name in _runs(cmp):
        n = r.t.size
        out.append(_line(_pick(r.displacement * 1e3, n), _pick(r.force * 1e3, n),
                         f"{name} ({r.wire_tension_N:g} N)", RUN_COLORS[name], group=name))
    for k, (pin, pc) in enumerate(pins):
        for r, name in _runs(pc):
            n = r.t.size
            out.append(_line(_pick(r.displacement * 1e3, n), _pick(r.force * 1e3, n),
                             f"{pin}: {name} ({r.wire_tension_N:g} N)", RUN_COLORS[name],
                             PIN_DASHES[k % len(PIN_DASHES)], width=1.5, opacity=0.8,
                             group=f"pin {pin}"))
    ink = _ink(dark)
    bx, by = _break(cmp.jammed)
    out.append(_marker(bx, by, "break (first slip)", ink, "x-thin-open", 13, edge=ink))
    ux, uy = _break(cmp.unjammed)
    out.append(_marker(ux, uy, "break (unjammed)", ink, "x-thin-open", 13, show=False,
                       edge=ink))
    for r, name in _runs(cmp):
        out.append(_marker([float(r.displacement[index]) * 1e3], [float(r.force[index]) * 1e3],
                           "now", RUN_COLORS[name], "circle", 11, show=False, edge=ink))
    return out


def force_time_traces(cmp: Comparison, index: int, *, dark: bool = False
                      ) -> list[dict[str, Any]]:
    """Force [mN] against time [s], jammed and unjammed, with the current instant."""
    out = []
    for r, name in _runs(cmp):
        n = r.t.size
        out.append(_line(_pick(r.t, n), _pick(r.force * 1e3, n), name, RUN_COLORS[name]))
    for r, name in _runs(cmp):
        out.append(_marker([float(r.t[index])], [float(r.force[index]) * 1e3], "now",
                           RUN_COLORS[name], "circle", 10, show=False, edge=_ink(dark)))
    return out


@dataclass(frozen=True, eq=False)
class Antagonism:
    """The four runs of the antagonistic comparison (section 7 extension, illustrative)."""

    neither: SimulationResult  # unjammed, unpressurized
    jammed_only: SimulationResult  # jammed, unpressurized
    pressurized_only: SimulationResult  # unjammed, pressurized
    both: SimulationResult  # jammed and pressurized


def antagonistic_traces(a: Antagonism) -> list[dict[str, Any]]:
    """Jammed only, pressurized only, both, and the linear sum of the two gains [mN]."""
    n = a.both.t.size
    x = _pick(a.both.displacement * 1e3, n)
    f0 = a.neither.force
    linear = f0 + (a.jammed_only.force - f0) + (a.pressurized_only.force - f0)
    return [
        _line(x, _pick(a.neither.force * 1e3, n), "neither", "#7f7f7f", "dot"),
        _line(x, _pick(a.jammed_only.force * 1e3, n), "jammed only", JAMMED),
        _line(x, _pick(a.pressurized_only.force * 1e3, n), "pressurized only", UNJAMMED),
        _line(x, _pick(a.both.force * 1e3, n), "jammed + pressurized", "#2ca02c"),
        _line(x, _pick(linear * 1e3, n), "linear sum of the gains", "#9467bd", "dash"),
    ]


TITLES = {
    "hysteresis": ("Force-displacement hysteresis", "displacement [mm]", "force [mN]"),
    "time": ("Force against time", "time [s]", "force [mN]"),
    "antagonistic": ("Antagonistic comparison (illustrative extension)", "displacement [mm]",
                     "force [mN]"),
}


def _theme(dark: bool) -> dict[str, Any]:
    if not dark:
        return {"template": "plotly_white"}
    return {"template": "plotly_dark", "paper_bgcolor": "#1a1b1e", "plot_bgcolor": "#25262b"}


def figure_dict(kind: str, traces: list[dict[str, Any]], *, dark: bool = False,
                title: str | None = None) -> dict[str, Any]:
    """A plotly figure as a plain dict (what plotly.js takes)."""
    default_title, xt, yt = TITLES[kind]
    layout = {**LAYOUT, **_theme(dark),
              "title": {"text": title or default_title, "font": {"size": 13}},
              "xaxis": {"title": {"text": xt}, "automargin": True},
              "yaxis": {"title": {"text": yt}}}
    return {"data": traces, "layout": layout}


def figure_json(kind: str, traces: list[dict[str, Any]], *, dark: bool = False) -> str:
    """The figure as plotly JSON, without plotly.py's validation (the explorer's hot path)."""
    return json.dumps(figure_dict(kind, traces, dark=dark), separators=(",", ":"),
                      allow_nan=False)


def make_figure(kind: str, traces: list[dict[str, Any]], *, dark: bool = False) -> go.Figure:
    """A validated ``go.Figure`` (for exports and for a first, empty plot)."""
    return go.Figure(figure_dict(kind, traces, dark=dark))


def plots_html(figures: dict[str, dict[str, Any]]) -> str:
    """A standalone HTML page of the figures, with plotly.js inlined: it works offline."""
    parts = []
    for i, fig in enumerate(figures.values()):
        parts.append(go.Figure(fig).to_html(full_html=False, include_plotlyjs=(i == 0)))
    body = "\n".join(f'<div style="max-width:900px">{p}</div>' for p in parts)
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>scalejam plots</title>"
            f"</head><body>{body}</body></html>")


def hysteresis_figure(cmp: Comparison, *, index: int | None = None,
                      pins: tuple[Pinned, ...] = (), dark: bool = False) -> go.Figure:
    """The hysteresis of ``cmp`` (``Scenario.run()``, ``compare``) as the explorer draws it;
    the "now" markers at sample ``index`` (default: the last), ``pins`` as (name, Comparison)."""
    i = cmp.jammed.t.size - 1 if index is None else index
    return make_figure("hysteresis", hysteresis_traces(cmp, i, pins=pins, dark=dark), dark=dark)


def force_time_figure(cmp: Comparison, *, index: int | None = None,
                      dark: bool = False) -> go.Figure:
    """Force against time of ``cmp``, jammed and unjammed (markers at ``index``, default last)."""
    i = cmp.jammed.t.size - 1 if index is None else index
    return make_figure("time", force_time_traces(cmp, i, dark=dark), dark=dark)


def antagonistic_figure(a: Antagonism, *, dark: bool = False) -> go.Figure:
    """The antagonistic comparison of four runs (see :class:`Antagonism`)."""
    return make_figure("antagonistic", antagonistic_traces(a), dark=dark)
