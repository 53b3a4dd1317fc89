"""The works the model cites, in one place.

Docstrings, presets and reports cite these by name (``references.PAPER``) instead of by a file
name. The paper's text that the project works from is a conversion of the PDF without its author
line or venue, so those two fields are left empty rather than guessed; ``cite()`` says so.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ABRAMOWITZ_STEGUN", "LUGRE", "PAPER", "ROARK", "WAHL", "Reference"]


@dataclass(frozen=True)
class Reference:
    title: str
    authors: str | None  # None: not known from the text the project has
    venue: str | None
    year: int | None = None

    def cite(self) -> str:
        """Authors, *title*, venue, year; what is not known is said, not invented."""
        who = self.authors or "authors not given in the project's copy"
        where = self.venue or "venue not given in the project's copy"
        year = f", {self.year}" if self.year else ""
        return f"{who}, \u201c{self.title}\u201d, {where}{year}"

    def __str__(self) -> str:
        return self.cite()


PAPER = Reference(
    title="Stiffness Control of Soft Robotic Manipulator for Minimally Invasive Surgery (MIS) "
          "Using Scale Jamming",
    authors=None, venue=None)
"""The paper the model implements (Table 1, Eqs. 1-20, Figs. 4-7, sections 3-5)."""

LUGRE = Reference(
    title="A new model for control of systems with friction",
    authors="C. Canudas de Wit, H. Olsson, K. J. \u00c5str\u00f6m, P. Lischinsky",
    venue="IEEE Transactions on Automatic Control 40(3), 419-425", year=1995)
"""The LuGre friction model; Eq. (6)/(15) is its steady-state (Stribeck) curve."""

ROARK = Reference(
    title="Roark's Formulas for Stress and Strain, 7th ed.",
    authors="W. C. Young, R. G. Budynas", venue="McGraw-Hill", year=2002)
"""Table 10.7 (torsion of a solid rectangle), Table 13.4 (rectangular-wire helical springs)."""

WAHL = Reference(title="Mechanical Springs, 2nd ed.", authors="A. M. Wahl",
                 venue="McGraw-Hill", year=1963)
"""The rectangular-wire helical spring rate the spring cross-check compares with."""

ABRAMOWITZ_STEGUN = Reference(
    title="Handbook of Mathematical Functions",
    authors="M. Abramowitz, I. A. Stegun (eds.)",
    venue="National Bureau of Standards, Applied Mathematics Series 55", year=1964)
"""5.2.14: the series of the sine integral used by the paper's kinematics."""
