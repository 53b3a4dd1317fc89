"""The page's theme applied to a figure, just before it is published.

The plot builders (:mod:`app.plots`) name a plotly *template* ("plotly_dark"), which only
plotly.py resolves: plotly.js, which draws the explorer's plots, ignores a template given by
name and draws every text in its default dark grey (#444) -- unreadable on the dark theme's
#25262b. :func:`styled` writes the colours out explicitly (title, axis titles, ticks, grid,
legend, colour bars), so a figure reads the same in plotly.js as in plotly.py.
"""

from __future__ import annotations

import copy
import json
from typing import Any

__all__ = ["DARK", "LIGHT", "Palette", "figure_json", "styled"]

Palette = dict[str, str]
# ink on paper: 13.6:1 (dark) and 18.9:1 (light) contrast; grid lines are faint but visible
DARK: Palette = {"paper": "#1a1b1e", "plot": "#25262b", "ink": "#e9ecef", "grid": "#3d3f45",
                 "line": "#868e96"}
LIGHT: Palette = {"paper": "#ffffff", "plot": "#ffffff", "ink": "#212529", "grid": "#e9ecef",
                  "line": "#868e96"}


def _axis(axis: dict[str, Any], p: Palette) -> None:
    axis.setdefault("title", {})
    if isinstance(axis["title"], str):
        axis["title"] = {"text": axis["title"]}
    axis["title"].setdefault("font", {})["color"] = p["ink"]
    axis.setdefault("tickfont", {})["color"] = p["ink"]
    axis["color"] = p["ink"]
    axis["gridcolor"] = p["grid"]
    axis["linecolor"] = p["line"]
    axis["zerolinecolor"] = p["line"]


def styled(fig: dict[str, Any], dark: bool) -> dict[str, Any]:
    """A copy of ``fig`` (a plotly figure dict) with every text and line in the theme's
    colours; traces' own colours are kept."""
    p = DARK if dark else LIGHT
    out = {**fig, "layout": copy.deepcopy(fig.get("layout", {}))}
    lay = out["layout"]
    # the template's name stays (plotly.py, e.g. the HTML export, resolves it); plotly.js
    # does not, so every colour is also written out
    lay["paper_bgcolor"], lay["plot_bgcolor"] = p["paper"], p["plot"]
    lay.setdefault("font", {})["color"] = p["ink"]
    title = lay.setdefault("title", {})
    if isinstance(title, str):
        lay["title"] = title = {"text": title}
    title.setdefault("font", {})["color"] = p["ink"]
    lay.setdefault("legend", {}).setdefault("font", {})["color"] = p["ink"]
    lay["legend"]["bgcolor"] = "rgba(0,0,0,0)"
    for key in [k for k in lay if k.startswith(("xaxis", "yaxis"))] or ["xaxis", "yaxis"]:
        _axis(lay.setdefault(key, {}), p)
    data = []
    for trace in out.get("data", []):
        if isinstance(trace, dict) and (trace.get("type") == "heatmap" or "colorbar" in trace):
            bar = dict(trace.get("colorbar", {}))
            bar_title = bar.get("title", {})
            bar_title = {"text": bar_title} if isinstance(bar_title, str) else dict(bar_title)
            bar["title"] = {**bar_title, "font": {"color": p["ink"]}}
            bar["tickfont"] = {"color": p["ink"]}
            data.append({**trace, "colorbar": bar})
        else:
            data.append(trace)
    out["data"] = data
    return out


def figure_json(fig: dict[str, Any], dark: bool) -> str:
    """The styled figure as compact plotly JSON (never NaN)."""
    return json.dumps(styled(fig, dark), separators=(",", ":"), allow_nan=False)
