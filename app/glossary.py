"""What the explorer's numbers mean, and what the paper says about the same cases.

:func:`glossary_markdown` defines each metric (what it is, how the core measures it, its
unit; MODEL.md section 8, ``scalejam_core.results.Metrics``) and the words the tables use
(jammed, unjammed, break, elastic, plastic). :func:`paper_markdown` shows the paper's reference
values for the preset's load case beside the model's, with the figure and the verdict, from
``scalejam_core.validate`` (the same claims ``scalejam validate`` prints); it is computed
once per preset and server.
"""

from __future__ import annotations

import functools
import threading
from dataclasses import dataclass
from typing import Any

from scalejam_core.validate import claims_for

from .scene import color_key_markdown

__all__ = ["METRIC_HINTS", "TERMS", "PaperNote", "build", "glossary_markdown", "paper_markdown"]

# metrics-table label -> (what it is, how it is measured, unit)
METRIC_HINTS: dict[str, tuple[str, str, str]] = {
    "peak force": ("the largest force the test reaches", "the sample of largest |F| in the "
                   "cycle", "mN"),
    "break force": ("the force at which the scales start to slip (stick to slip)",
                    "the first stick-to-slip transition while loading; none if they never "
                    "slip", "mN"),
    "break displacement": ("how far the test had moved at the break", "displacement at the "
                           "break sample", "mm"),
    "elastic stiffness": ("the slope of the loading branch before the break",
                          "least-squares slope of F against x, loading samples before the "
                          "break", "N/m"),
    "plastic stiffness": ("the slope of the loading branch after the break (scales sliding)",
                          "least-squares slope of F against x, loading samples after the "
                          "break", "N/m"),
    "secant stiffness": ("one slope for the whole loading stroke",
                         "(peak force - start force) / peak displacement", "N/m"),
    "loop energy": ("the energy the cycle dissipates (the area inside the hysteresis loop)",
                    "closed integral of F dx over the protocol; positive = dissipated", "mJ"),
}
TERMS: dict[str, str] = {
    "jammed": "the wire is tensioned (f_t): it presses the scales together, so friction "
              "between them resists the motion",
    "unjammed": "the same spring with the wire slack (f_t_unjammed, usually 0): the scales "
                "carry next to nothing",
    "break": "the instant the scales' friction gives way and they start to slide",
    "elastic / plastic": "before / after the break: stuck scales deform elastically; sliding "
                         "scales dissipate energy by friction (not material plasticity)",
    "ratio": "jammed / unjammed, the paper's measure of what jamming adds",
}


def _cell(text: str) -> str:
    """A markdown table cell: a ``|`` inside it (as in ``|F|``) would end the cell."""
    return text.replace("|", "\\|")


def glossary_markdown() -> str:
    """The definitions, as markdown (the Hysteresis tab shows them under the metrics)."""
    rows = ["| metric | what it is | how it is measured | unit |", "|---|---|---|---|"]
    rows += ["| " + " | ".join(_cell(c) for c in (k, *hint)) + " |"
             for k, hint in METRIC_HINTS.items()]
    terms = "\n".join(f"- **{k}**: {v}." for k, v in TERMS.items())
    return "**What the numbers mean**\n\n" + "\n".join(rows) + "\n\n" + terms


@functools.cache
def paper_markdown(preset: str) -> str:
    """The paper's values for this preset's case beside the model's (the preset's own
    values, not the edited state), with the figure and the verdict."""
    claims = claims_for(preset)
    if not claims:
        return (f"*The paper reports no figures for the {preset} preset's case (it is an "
                "illustrative extension).*")
    rows = ["| paper says | where | paper | model (preset) | verdict |",
            "|---|---|---|---|---|"]
    rows += [f"| {c.claim} | {c.source} | {c.paper} | {c.model} | **{c.verdict}** |"
             for c in claims]
    return (f"**The paper's figures for the {preset} preset** (as `scalejam validate` "
            "judges them)\n\n" + "\n".join(rows))


@dataclass
class PaperNote:
    """The markdown under the metrics that shows the paper's figures for the preset."""

    handle: Any
    key: Any = None  # the 3D's colour key beside it
    preset: str = ""

    def publish(self, preset: str) -> None:
        """Show the figures for ``preset``; the first time they are computed off the
        caller's thread (three preset runs), so the plots never wait for them."""
        if preset == self.preset:
            return
        self.preset = preset

        def fill() -> None:
            text = paper_markdown(preset)
            if self.preset == preset:
                self.handle.content = text

        threading.Thread(target=fill, name="scalejam-paper", daemon=True).start()


def build(gui: Any) -> PaperNote:
    """Under the metrics: the paper's figures, the 3D's colour key and the definitions."""
    note = PaperNote(gui.add_markdown("*The paper's figures: computing...*"),
                     gui.add_markdown(color_key_markdown()))
    gui.add_markdown(glossary_markdown())
    return note
