"""The explorer's plot builders: :mod:`scalejam_core.figures`, the public module, re-exported
here so the app's modules keep their imports."""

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
           "antagonistic_figure", "antagonistic_traces", "figure_dict", "figure_json",
           "force_time_figure", "force_time_traces", "hysteresis_figure", "hysteresis_traces",
           "make_figure", "pick_indices", "plots_html"]
