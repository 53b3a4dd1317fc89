"""What the numbers mean and what the paper says (issues 16.8 and 16.9)."""

from __future__ import annotations

import threading

import viser
from scalejam_app import glossary
from scalejam_app.page import RecordingPage
from scalejam_app.session import Session

from scalejam_core.results import metric_rows
from scalejam_core.scenario import Scenario
from scalejam_core.validate import claims_for


def test_every_metric_on_screen_has_a_hint_with_its_unit():
    cmp = Scenario.from_preset("tension").run()
    shown = {r.label: r.unit for r in metric_rows(cmp)
             if r.key in ("peak_force_N", "break_force_N", "break_displacement_m",
                          "elastic_stiffness_N_per_m", "plastic_stiffness_N_per_m",
                          "secant_stiffness_N_per_m", "loop_energy_J")}
    assert set(shown) == set(glossary.METRIC_HINTS)
    for label, unit in shown.items():
        assert glossary.METRIC_HINTS[label][2] == unit
    text = glossary.glossary_markdown()
    table = [line for line in text.splitlines() if line.startswith("| ")]
    assert len(table) == 1 + len(glossary.METRIC_HINTS)
    for line in table:  # four cells a row: a "|" inside a cell (|F|) is escaped
        assert len(line.replace("\\|", "").split("|")) == 6, line
    assert "largest \\|F\\| in the cycle" in text
    for term in ("jammed", "unjammed", "break", "elastic / plastic"):
        assert f"**{term}**" in text


def test_the_paper_figures_are_the_validate_claims_with_their_figure():
    claims = claims_for("bending-bent")
    text = glossary.paper_markdown("bending-bent")
    assert claims and all(c.source in text and c.paper in text for c in claims)
    assert "Fig." in text


def test_the_explorer_shows_the_paper_figures_under_the_metrics():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    s = Session(server.gui, server.scene, server.atomic, RecordingPage(),
                preset="bending-bent")
    try:
        assert s.wait_ready(60)
        want = glossary.paper_markdown("bending-bent")  # cached: the same text the tab shows
        for _ in range(600):
            if s.results.paper.handle.content == want:
                break
            threading.Event().wait(0.05)
        assert s.results.paper.handle.content == want
        assert "sticking" in s.results.paper.key.content
    finally:
        s.close()
        server.stop()
