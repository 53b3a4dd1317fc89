"""Dark-theme plots are readable (issue 16.7): every text of a published figure is drawn in the
theme's ink, because plotly.js ignores a template named by string."""

from __future__ import annotations

import json

import pytest
from scalejam_app import plots, theme


def _luminance(hex_color: str) -> float:
    rgb = [int(hex_color[i:i + 2], 16) / 255 for i in (1, 3, 5)]
    lin = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in rgb]
    return 0.2126 * lin[0] + 0.7152 * lin[1] + 0.0722 * lin[2]


def _contrast(a: str, b: str) -> float:
    hi, lo = sorted((_luminance(a), _luminance(b)), reverse=True)
    return (hi + 0.05) / (lo + 0.05)


@pytest.mark.parametrize("dark", [True, False])
def test_every_text_of_a_published_figure_has_the_themes_ink(dark):
    trace = {"type": "heatmap", "z": [[1, 2], [3, 4]], "colorbar": {"title": "peak [mN]"}}
    fig = json.loads(theme.figure_json(plots.figure_dict("hysteresis", [trace], dark=dark),
                                       dark))
    lay, p = fig["layout"], theme.DARK if dark else theme.LIGHT
    inks = [lay["font"]["color"], lay["title"]["font"]["color"], lay["legend"]["font"]["color"],
            fig["data"][0]["colorbar"]["tickfont"]["color"],
            fig["data"][0]["colorbar"]["title"]["font"]["color"]]
    for ax in ("xaxis", "yaxis"):
        inks += [lay[ax]["title"]["font"]["color"], lay[ax]["tickfont"]["color"]]
    assert set(inks) == {p["ink"]}
    assert lay["plot_bgcolor"] == p["plot"]
    assert fig["data"][0]["colorbar"]["title"]["text"] == "peak [mN]"  # content kept
    assert _contrast(p["ink"], p["plot"]) >= 7.0  # WCAG AAA for text
    assert lay["xaxis"]["title"]["text"] == "displacement [mm]"


def test_styling_leaves_the_builders_figure_alone():
    fig = plots.figure_dict("time", [], dark=True)
    before = json.dumps(fig, sort_keys=True)
    theme.styled(fig, True)
    assert json.dumps(fig, sort_keys=True) == before
