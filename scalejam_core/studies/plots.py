"""Plots of a study's Dataset: a heat map over two dimensions, or a line over one.

Pure functions ``Dataset -> plotly Figure``. Dimensions not plotted are reduced (mean, min, max
or median over the valid designs, NaN skipped) or pinned with ``at`` (nearest value). A sampled
setting (a coordinate along ``sample``) gives a scatter plot instead.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["REDUCTIONS", "study_figure"]

REDUCTIONS = ("mean", "median", "min", "max")


def _label(ds: Any, name: str) -> str:
    units = ds[name].attrs.get("units", "")
    return f"{name} [{units}]" if units and units != "1" else name


def study_figure(ds: Any, metric: str, x: str, y: str | None = None, *, reduce: str = "mean",
                 at: Mapping[str, float] | None = None) -> Any:
    """A plotly Figure of ``metric`` over ``x`` (and ``y``) of a sweep or sensitivity Dataset."""
    import plotly.graph_objects as go  # noqa: PLC0415

    variables = [v for v in ds.data_vars if ds[v].dims]
    if metric not in ds.data_vars:
        raise ValueError(f"metric = {metric!r} is not in the result; known: "
                         f"{', '.join(variables)}")
    if reduce not in REDUCTIONS:
        raise ValueError(f"reduce = {reduce!r} is not one of: {', '.join(REDUCTIONS)}")
    da = ds[metric]
    if da.dtype == bool:
        da = da.astype(np.float64)
    for name, value in (at or {}).items():
        if name not in da.dims or name == "sample":
            raise ValueError(f"at: {name!r} is not a grid dimension of {metric}; dimensions: "
                             f"{', '.join(d for d in da.dims if d != 'sample')}")
        da = da.sel({name: value}, method="nearest")
    names = [n for n in (x, y) if n is not None]
    if y is not None and x == y:
        raise ValueError(f"x and y are both {x!r}; choose two different dimensions")
    choices = [*(d for d in da.dims if d != "sample"), *(c for c in da.coords if c not in da.dims)]
    for n in names:
        if n not in choices:
            raise ValueError(f"{n!r} is not a dimension or coordinate of {metric}; choose from: "
                             f"{', '.join(choices)}")
    sampled = [n for n in names if n not in da.dims]
    keep = [n for n in names if n in da.dims] + (["sample"] if sampled else [])
    others = [d for d in da.dims if d not in keep]
    how = ""
    if others:
        da = getattr(da, reduce)(dim=others, skipna=True)
        how = f" ({reduce} over {', '.join(others)})"
    title = f"{metric}{how}"
    zlabel = _label(ds, metric)
    if sampled:  # a scatter of the sample points (grid dimensions reduced or pinned)
        flat = da.transpose(*(d for d in keep if d != "sample"), "sample")
        if flat.ndim != 1:
            raise ValueError(f"plot a sampled setting against another sampled setting, or pin "
                             f"the grid dimensions with at: {', '.join(keep[:-1])}")
        xs = da.coords[x].values if x in sampled else None
        if y is None:
            fig = go.Figure(go.Scatter(x=xs, y=flat.values, mode="markers"))
            fig.update_layout(xaxis_title=_label(ds, x), yaxis_title=zlabel)
        else:
            ys = da.coords[y].values
            fig = go.Figure(go.Scatter(x=xs, y=ys, mode="markers", marker={
                "color": flat.values, "colorscale": "Viridis",
                "colorbar": {"title": {"text": zlabel}}}))
            fig.update_layout(xaxis_title=_label(ds, x), yaxis_title=_label(ds, y))
    elif y is None:
        fig = go.Figure(go.Scatter(x=da[x].values, y=da.values, mode="lines+markers"))
        fig.update_layout(xaxis_title=_label(ds, x), yaxis_title=zlabel)
    else:
        z = da.transpose(y, x).values
        fig = go.Figure(go.Heatmap(x=da[x].values, y=da[y].values, z=z, colorscale="Viridis",
                                   colorbar={"title": {"text": zlabel}}))
        fig.update_layout(xaxis_title=_label(ds, x), yaxis_title=_label(ds, y))
    fig.update_layout(title=title, template="plotly_white")
    return fig
