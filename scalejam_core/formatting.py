"""One number formatter for every table: the explorer's markdown, the review's HTML, the CLI.

A missing value (None) shows as a dash, a flag as a word, a number in ``spec`` with its unit.
The explorer and the review write "—" and yes/no; the CLI's plain-text tables write "-" and
true/false (:data:`PLAIN`).
"""

from __future__ import annotations

from typing import Any

__all__ = ["PLAIN", "format_value"]

PLAIN: dict[str, Any] = {"missing": "-", "flags": ("true", "false")}


def format_value(v: float | bool | None, spec: str = ".4g", unit: str = "", *,
                 missing: str = "—", flags: tuple[str, str] = ("yes", "no")) -> str:
    """``v`` in ``spec`` followed by ``unit``; ``missing`` for None, ``flags`` for a bool."""
    if v is None:
        return missing
    if isinstance(v, bool):
        return flags[0] if v else flags[1]
    if v == 0:  # never "-0"
        return f"0 {unit}".rstrip()
    return f"{format(v, spec)} {unit}".rstrip()
