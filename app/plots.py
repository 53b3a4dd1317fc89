"""The explorer's plot builders: :mod:`scalejam_core.figures`, the public module, re-exported
here so the app's modules keep their imports; and a kind's first, empty plot."""

import functools

import plotly.graph_objects as go

from scalejam_core.figures import (
    MAX_POINTS,
    PIN_DASHES,
    RUN_COLORS,
    TITLES,
    Antagonism,
    Pinned,
    antagonistic_figure,
    antagonistic_traces,
    figure_dict,
    figure_json,
    force_time_figure,
    force_time_traces,
    hysteresis_figure,
    hysteresis_traces,
    make_figure,
    pick_indices,
    plots_html,
)

__all__ = ["MAX_POINTS", "PIN_DASHES", "RUN_COLORS", "TITLES", "Antagonism", "Pinned",
           "antagonistic_figure", "antagonistic_traces", "empty_figure", "figure_dict",
           "figure_json", "force_time_figure", "force_time_traces", "hysteresis_figure",
           "hysteresis_traces", "make_figure", "pick_indices", "plots_html"]


@functools.cache
def empty_figure(kind: str) -> go.Figure:
    """A kind's first, empty plot (what ``add_plotly`` takes), built once per process: plotly.py
    validates a figure in 10-30 ms, and a tab has six. Shared by every tab, so never changed:
    the explorer sends each new figure as JSON (:meth:`app.display.Display._plot`)."""
    return make_figure(kind, [])
