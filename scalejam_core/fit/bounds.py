"""Where each free parameter is searched, and the scaled coordinates the optimiser works in."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ..scenario import Scenario, quantity

__all__ = ["FitBound", "at_bound", "fit_bounds"]

_AT_BOUND = 1e-6  # an estimate this close to a bound (share of the box) is at it

# A box is "absurdly wide" past these: then the UI range (or the start x/÷ 100) is searched.
_WIDE_DECADES = 1e4  # hi/lo of a positive range
_WIDE_SPAN = 1e3  # span of a range through zero, over the start's magnitude
_FALLBACK_FACTOR = 100.0  # start/100 .. start*100 when a wide range has no UI range
_LOG_RATIO = 100.0  # a positive box wider than this is searched in log coordinates


@dataclass(frozen=True)
class FitBound:
    """Where one free parameter is searched, in display units, and why there.

    Coordinates: ``log`` boxes use z = 1 + ln(v/lo); linear ones z = 1 + (v - lo)/typ with
    typ the start's magnitude, so that z is of order one and never near zero (the relative
    finite-difference step stays meaningful).
    """

    name: str
    lo: float
    hi: float
    log: bool
    typ: float
    reason: str  # "metadata", "UI range (metadata range too wide)", "start x/÷ 100", "given"

    def to_z(self, v: float) -> float:
        return 1.0 + (math.log(v / self.lo) if self.log else (v - self.lo) / self.typ)

    def to_value(self, z: float) -> float:
        v = self.lo * math.exp(z - 1.0) if self.log else self.lo + (z - 1.0) * self.typ
        return min(max(v, self.lo), self.hi)

    def dv_dz(self, v: float) -> float:
        return v if self.log else self.typ


def _wide(lo: float, hi: float, start: float) -> bool:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return True
    if lo > 0.0:
        return hi / lo > _WIDE_DECADES
    return start != 0.0 and (hi - lo) > _WIDE_SPAN * abs(start)


def fit_bounds(scenario: Scenario, free: Sequence[str],
               bounds: Mapping[str, tuple[float, float]] | None = None) -> tuple[FitBound, ...]:
    """The search box of each free parameter [display units].

    The metadata range (``quantity(name).lo/hi``); where it is infinite or absurdly wide (a
    positive range over four decades, or a range through zero over 1,000 times the start), the
    parameter's UI range instead, or start/100 .. start x 100 when it has none; always widened
    to hold the start. ``bounds`` (display units) overrides, within the metadata range.
    """
    out = []
    given = dict(bounds or {})
    for name in given:
        if name not in free:
            raise ValueError(f"bounds: {name!r} is not a free parameter ({', '.join(free)})")
    for name in free:
        q = quantity(name)
        start = scenario.value(name)
        lo, hi = q.lo / q.scale, q.hi / q.scale
        if q.lo_open:
            lo = math.nextafter(lo, math.inf) if lo != 0.0 else min(1e-9 * hi, 1e-9)
        if q.hi_open:
            hi = math.nextafter(hi, -math.inf)
        meta = (lo, hi)
        reason = "metadata"
        if name in given:
            glo, ghi = (float(v) for v in given[name])
            if not (math.isfinite(glo) and math.isfinite(ghi) and meta[0] <= glo < ghi
                    <= meta[1]):
                raise ValueError(f"bounds: {name} = [{glo:g}, {ghi:g}] must be an increasing "
                                 f"pair within {q.range_text(display=True)}")
            if not glo <= start <= ghi:
                raise ValueError(f"bounds: {name} = [{glo:g}, {ghi:g}] does not hold the start "
                                 f"value {start:g} {q.display_unit}".rstrip())
            lo, hi, reason = glo, ghi, "given"
        elif _wide(lo, hi, start):
            if q.ui:
                lo, hi = max(lo, q.ui[0]), min(hi, q.ui[1])
                reason = "UI range (metadata range too wide)"
            elif start > 0.0:
                lo = max(lo, start / _FALLBACK_FACTOR)
                hi = min(hi, start * _FALLBACK_FACTOR)
                reason = "start x/÷ 100 (metadata range too wide, no UI range)"
            lo, hi = min(lo, start), max(hi, start)
        log = lo > 0.0 and hi / lo > _LOG_RATIO
        typ = abs(start) if start != 0.0 else (hi - lo) / 100.0
        out.append(FitBound(name, lo, hi, log, max(typ, (hi - lo) * 1e-6), reason))
    return tuple(out)



def at_bound(box: Sequence[FitBound], values: Mapping[str, float], warn: list[str]
             ) -> list[bool]:
    """Which estimates sit at a bound of their box; each one that does gets a warning."""
    out = []
    for b in box:
        v, width = values[b.name], b.hi - b.lo
        edge = v - b.lo <= _AT_BOUND * width or b.hi - v <= _AT_BOUND * width
        out.append(edge)
        if edge:
            side = "lower" if v - b.lo <= _AT_BOUND * width else "upper"
            bound = b.lo if side == "lower" else b.hi
            warn.append(f"{b.name} = {v:g} is at its {side} bound ({bound:g}, "
                        f"{b.reason}): its interval is not reliable; widen the bounds or fix "
                        "it")
    return out
