"""One number formatter for every table: the explorer's markdown, the review's HTML, the CLI.

A missing value (None) shows as a dash, a flag as a word, a number in ``spec`` with its unit.
The explorer and the review write "—" and yes/no; the CLI's plain-text tables write "-" and
true/false (:data:`PLAIN`). A number with a standard error (``error=``) shows only the digits
that error supports: the error to :data:`ERROR_DIGITS` significant digits, the number rounded
to the same decimal place (``1.23456 ± 0.01234`` is ``1.235 ± 0.012``).
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["ERROR_DIGITS", "PLAIN", "format_value"]

PLAIN: dict[str, Any] = {"missing": "-", "flags": ("true", "false")}
ERROR_DIGITS = 2  # significant digits of a standard error
_FIXED = (1e-6, 1e6)  # plain decimals while the error's last digit and the number lie inside


def _at_error(v: float, error: float) -> str:
    """``v`` rounded to the decimal place of ``error``'s last significant digit."""
    se = float(f"{error:.{ERROR_DIGITS - 1}e}")  # rounded first: 0.0996 is 0.10, not 0.100
    place = math.floor(math.log10(se)) - (ERROR_DIGITS - 1)  # the last digit is 10**place
    rounded = round(v / 10.0**place) * 10.0**place + 0.0  # (+ 0.0: never "-0")
    if 10.0**place >= _FIXED[0] and max(abs(rounded), se) < _FIXED[1]:
        return f"{rounded:.{max(0, -place)}f}"
    if rounded == 0:
        return "0"
    return f"{rounded:.{max(0, math.floor(math.log10(abs(rounded))) - place)}e}"


def format_value(v: float | bool | None, spec: str = ".4g", unit: str = "", *,
                 missing: str = "—", flags: tuple[str, str] = ("yes", "no"),
                 error: float | None = None) -> str:
    """``v`` in ``spec`` followed by ``unit``; ``missing`` for None, ``flags`` for a bool.
    With a finite, positive standard ``error``, ``v`` is rounded to that error's last
    significant digit instead of ``spec`` (``format_value(se, error=se)`` shows the error)."""
    if v is None:
        return missing
    if isinstance(v, bool):
        return flags[0] if v else flags[1]
    if error is not None and math.isfinite(error) and error > 0 and math.isfinite(v):
        return f"{_at_error(v, error)} {unit}".rstrip()
    if v == 0:  # never "-0"
        return f"0 {unit}".rstrip()
    return f"{format(v, spec)} {unit}".rstrip()
