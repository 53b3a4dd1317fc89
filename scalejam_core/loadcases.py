"""The load cases: pure tension (Eq. 9) and pure bending (Eqs. 10-18, 20), run over a protocol.

Pipeline: ``Design`` + ``Protocol`` -> :func:`simulate` / :func:`compare` / :func:`simulate_batch`
-> ``SimulationResult`` / ``Comparison`` / ``BatchMetrics``. These functions check their inputs
and run each design as one row through :mod:`scalejam_core._engine` (the one path to the compiled
kernel); they are pure functions of their inputs, so a batch can be split into chunks and run
anywhere.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Sequence

import numpy as np

from . import _engine as E
from ._layout import M_K_PL
from .options import ForceArm, ModuleDamping, ReturnLimit, ScaleLaw
from .parameters import Design
from .protocols import (
    MAX_SAMPLES,
    Protocol,
    SampledProtocol,
    SinusoidProtocol,
    check_sample_budget,
)
from .results import BatchMetrics, Comparison, Metrics, Ratios, Resolution, SimulationResult
from .spring import Derived

__all__ = ["AUTO_TOLERANCE", "compare", "compare_auto", "pack", "simulate", "simulate_batch",
           "wire_tensions"]


def wire_tensions(design: Design) -> tuple[float, float]:
    """Effective (jammed, unjammed) wire tensions [N], with the pressure coupling of section 7."""
    rows, _ = E.pack_design(design)
    return float(rows.tensions[0, 0]), float(rows.tensions[0, 1])


def pack(design: Design) -> tuple[np.ndarray, Derived]:
    """The kernel's coefficient row for ``design`` and its derived constants."""
    rows, d = E.pack_design(design)
    return rows.coef[0], d


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _check_args(design: object, protocol: object) -> None:
    """A TypeError naming the argument when ``design`` or ``protocol`` is not one."""
    if not isinstance(design, Design):
        raise TypeError(f"design must be a scalejam_core.Design (e.g. get_preset('tension')"
                        f".design); got {type(design).__name__} {design!r:.60}")
    _check_protocol(protocol)


def _check_protocol(protocol: object) -> None:
    if not isinstance(protocol, (SinusoidProtocol, SampledProtocol)):
        raise TypeError("protocol must be a scalejam_core.SinusoidProtocol or SampledProtocol; "
                        f"got {type(protocol).__name__} {protocol!r:.60}")


def _run(design: Design, protocol: Protocol, tensions: Sequence[float] | None = None
         ) -> tuple[list[SimulationResult], np.ndarray]:
    """Runs of ``design`` at ``tensions`` (default: its effective jammed and unjammed ones),
    and their snapped metrics (1, runs, slots)."""
    _check_args(design, protocol)
    rows, _ = E.pack_design(design)
    coef = rows.coef[0]
    E.check_stroke(design, coef, protocol)
    ft = rows.tensions if tensions is None else np.asarray(tensions, dtype=np.float64)[None, :]
    series = E.run_series(rows.coef, ft, protocol)
    sc, spring, module = series.scales, series.spring, series.module
    if not (np.isfinite(sc).all() and np.isfinite(spring).all() and np.isfinite(module).all()):
        raise FloatingPointError("the kernel produced a non-finite force; please report this")
    metrics = series.metrics
    E.snap(metrics, float(np.ptp(protocol.x)))
    locking = bool(rows.self_locking[0])
    bending = design.load.kind == "bending"
    spring_ro, module_ro = _readonly(spring[0]), _readonly(module[0])
    theta_ro = _readonly(series.theta[0]) if bending else None
    out = []
    for j in range(ft.shape[1]):
        force = _readonly(sc[0, j] + spring[0] + module[0])
        out.append(SimulationResult(
            load_case=design.load.kind, t=protocol.t, displacement=protocol.x, force=force,
            force_spring=spring_ro, force_scales=_readonly(sc[0, j]), force_module=module_ro,
            state=_readonly(series.state[0, j]), slip_indicator=_readonly(series.indicator[0, j]),
            slider_offset=_readonly(series.offset[0, j]),
            bending_angle=theta_ro,
            metrics=Metrics.from_row(metrics[0, j], float(ft[0, j]), locking),
        ))
    return out, metrics


def simulate(design: Design, protocol: Protocol, wire_tension: float | None = None
             ) -> SimulationResult:
    """Run ``design`` over ``protocol`` at its jammed wire tension (or ``wire_tension`` [N]).

    ``wire_tension`` is taken as given: the section 7 pressure coupling is not added to it.
    """
    _check_args(design, protocol)
    if wire_tension is None:
        wire_tension = wire_tensions(design)[0]
    elif isinstance(wire_tension, bool) or not isinstance(wire_tension, numbers.Real):
        raise TypeError(f"wire_tension must be a number of newtons in [0, 1000] (or None for "
                        f"the design's own); got {type(wire_tension).__name__} "
                        f"{wire_tension!r:.60}")
    elif not (math.isfinite(wire_tension) and 0.0 <= wire_tension <= 1000.0):
        raise ValueError(f"wire_tension = {wire_tension!r} N is out of range; valid [0, 1000] N")
    return _run(design, protocol, [float(wire_tension)])[0][0]


def compare(design: Design, protocol: Protocol) -> Comparison:
    """The same design at its jammed and at its unjammed wire tension, in one kernel call."""
    return _compare(design, protocol)[0]


def _compare(design: Design, protocol: Protocol) -> tuple[Comparison, np.ndarray]:
    """:func:`compare` and its snapped metrics (1, 2, slots)."""
    (jammed, unjammed), metrics = _run(design, protocol)
    steps = protocol.steps_per_cycle if isinstance(protocol, SinusoidProtocol) else None
    return Comparison(jammed=jammed, unjammed=unjammed,
                      ratios=Ratios.of(jammed.metrics, unjammed.metrics),
                      resolution=Resolution(steps_per_cycle=steps),
                      warnings=(_energy_warnings(design, jammed, unjammed)
                                + _plastic_warnings(protocol, jammed, unjammed))), metrics


def _work_scale(r: SimulationResult) -> float:
    """|peak force| x stroke [J]: the size of the work done over a cycle."""
    return abs(r.metrics.peak_force_N) * float(np.ptp(r.displacement))


# A loop energy below -this x the work scale is a run that generates energy, not round-off
# (the trapezoid sum of F dx is exact to ~1e-15 of the work scale).
_NEGATIVE_ENERGY = 1e-9


def _energy_causes(design: Design) -> list[str]:
    """What in a design's reading can make a run generate energy."""
    opt = design.options
    causes = []
    if opt.scale_law is ScaleLaw.LITERAL:
        causes.append("scale_law=literal (Eqs. 4, 5 and 8 as printed, for demonstration)")
    if opt.module_damping is ModuleDamping.AS_PRINTED and design.module.sigma_B < 0:
        causes.append("module_damping=as-printed (the printed negative sigma_B)")
    if design.load.kind == "bending" and opt.force_arm is ForceArm.R:
        causes.append("force_arm=r (Eq. 18's arm l_s0/theta is not dx_e/dtheta, so f_e dx_e "
                      "is not the work done)")
    if (opt.scale_law is ScaleLaw.SEATED and opt.return_limit is ReturnLimit.BACKLASH
            and design.friction.sigma_s > 0):
        causes.append("the backlash return limit with friction that rises with speed "
                      "(sigma_s > 0): a scale can slide back at a higher force than it rode up "
                      "at (docs/model.md, 'The return limit when kinetic friction exceeds "
                      "static'); return_limit=cone cannot")
    return causes


# A plastic stiffness fitted over fewer loading samples after the break than this is a rough
# figure (a slope through two or three points near the stroke's end), and the result says so.
FEW_PLASTIC_SAMPLES = 10


def _plastic_samples(protocol: Protocol, m: Metrics) -> int:
    """The loading samples the plastic stiffness is fitted on: the break to the turn."""
    return 0 if m.break_index is None else protocol.turn_index - m.break_index + 1


def _plastic_warnings(protocol: Protocol, *runs: SimulationResult,
                      changes: tuple[float, ...] = (), tolerance: float = 0.0
                      ) -> tuple[str, ...]:
    """Warnings for a plastic stiffness that is a rough figure: fitted over few samples, or
    (``changes``: its relative change per run at the last doubling of automatic steps, which
    do not watch it) still changing by more than ``tolerance``."""
    out = []
    for j, (tag, r) in enumerate(zip(("jammed", "unjammed"), runs, strict=True)):
        k = r.metrics.plastic_stiffness_N_per_m
        if k is None:
            continue
        n = _plastic_samples(protocol, r.metrics)
        fit = (f"a least-squares slope over the {n} loading sample{'s' if n != 1 else ''} "
               "between the break and the stroke's end")
        if n < FEW_PLASTIC_SAMPLES:
            out.append(f"the {tag} run's plastic stiffness ({k:,.6g} N/m) is {fit}, fewer than "
                       f"{FEW_PLASTIC_SAMPLES}: treat it as rough (the break sits near the "
                       "stroke's end; more steps per cycle give the fit more samples)")
        elif j < len(changes) and changes[j] > tolerance:
            out.append(f"the {tag} run's plastic stiffness ({k:,.6g} N/m), {fit}, is not part "
                       f"of the automatic steps' test and still changed by {changes[j]:.2%} "
                       "at the last doubling: treat it as rough")
    return tuple(out)


def _energy_warnings(design: Design, *runs: SimulationResult,
                     settled: bool = False) -> tuple[str, ...]:
    causes = _energy_causes(design)
    if causes:
        cause = " and ".join(causes)
    elif settled:
        cause = "none known: the steps have settled, so please report it"
    else:
        cause = "an under-resolved cycle: try more steps"
    out = []
    for tag, r in zip(("jammed", "unjammed"), runs, strict=True):
        e = r.metrics.loop_energy_J
        if e < -_NEGATIVE_ENERGY * _work_scale(r):
            out.append(f"the {tag} run's loop energy is negative ({e * 1e3:.3g} mJ): it "
                       f"generates energy, which no passive device does; cause: {cause}")
    return tuple(out)


AUTO_TOLERANCE = E.AUTO_TOLERANCE  # automatic steps: see _engine.change


def compare_auto(design: Design, protocol: SinusoidProtocol, *,
                 tolerance: float = AUTO_TOLERANCE, max_samples: int = MAX_SAMPLES
                 ) -> Comparison:
    """:func:`compare` with the steps per cycle chosen so that the metrics have settled.

    Starts at ``protocol.steps_per_cycle`` and doubles until the peak force, the break force
    and the loop energy of both runs change by less than ``tolerance`` (relative) between two
    resolutions, or until the next doubling would exceed ``max_samples``. The result is the
    finer of the last two; its ``resolution`` says how many steps were used, whether it
    converged, and how much the metrics still changed. Not converging is a warning, not an
    error: the finest result within the budget is returned.
    """
    _check_args(design, protocol)
    if not isinstance(protocol, SinusoidProtocol):
        raise ValueError("automatic steps need an Eq. (19) protocol; a sampled protocol has "
                         "the samples it was given")
    if not (math.isfinite(tolerance) and 0.0 < tolerance < 1.0):
        raise ValueError(f"tolerance = {tolerance!r} is out of range; valid (0, 1)")
    check_sample_budget(protocol.n_samples, max_samples, cycles=protocol.cycles,
                        steps_per_cycle=protocol.steps_per_cycle)
    prev, metrics = _compare(design, protocol)
    one = np.zeros(1, dtype=np.int64)
    plastic = [metrics[0, :, M_K_PL].copy()]  # each resolution's plastic stiffnesses

    def run_at(rows: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray, float]:
        nonlocal prev
        finer = dataclasses.replace(protocol, steps_per_cycle=steps)
        prev, m = _compare(design, finer)
        plastic.append(m[0, :, M_K_PL].copy())
        return m, rows, float(np.ptp(finer.x))

    used, changes = E.refine(run_at, metrics, one, protocol.steps_per_cycle, protocol.cycles,
                             tolerance=tolerance, max_samples=max_samples)
    steps, change = int(used[0]), float(changes[0])
    converged = change <= tolerance
    warnings = _energy_warnings(design, prev.jammed, prev.unjammed, settled=converged)
    a, b = plastic[-2:] if len(plastic) > 1 else (plastic[0], plastic[0])
    with np.errstate(invalid="ignore", divide="ignore"):
        k_change = np.abs(a - b) / np.maximum(np.abs(a), np.abs(b))
    warnings += _plastic_warnings(
        dataclasses.replace(protocol, steps_per_cycle=steps), prev.jammed, prev.unjammed,
        changes=tuple(float(c) if np.isfinite(c) else 0.0 for c in k_change),
        tolerance=tolerance)
    if not converged:
        shown = "a break appears at one resolution only" if math.isinf(change) else (
            f"they still changed by {change:.2%}")
        warnings += (f"automatic steps did not settle within the budget of {max_samples:,} "
                     f"samples ({steps:,} steps per cycle): {shown} at the last doubling "
                     f"(tolerance {tolerance:.2%})",)
    return dataclasses.replace(
        prev, resolution=Resolution(steps_per_cycle=steps, auto=True, converged=converged,
                                    change=None if math.isinf(change) else change,
                                    tolerance=tolerance),
        warnings=warnings)


def simulate_batch(designs: Sequence[Design], protocol: Protocol, *, parallel: bool = True
                   ) -> BatchMetrics:
    """Metrics of every design, jammed (run 0) and unjammed (run 1), without time series.

    A pure function of its inputs: ``simulate_batch(a + b)`` equals the two chunks stacked.
    The designs are packed one by one here, since they come as Design objects
    (``batch.run_columns`` takes parameter columns instead and never builds one), and run
    through the same engine.
    """
    _check_protocol(protocol)
    if len(designs) == 0:
        raise ValueError("designs is empty; give at least one Design")
    coef = np.empty((len(designs), E.N_COEF))
    tensions = np.empty((len(designs), 2))
    locking = np.empty(len(designs), dtype=bool)
    for i, design in enumerate(designs):
        if not isinstance(design, Design):
            raise ValueError(f"designs[{i}] is a {type(design).__name__}, not a Design")
        rows, _ = E.pack_design(design)
        coef[i], tensions[i], locking[i] = rows.coef[0], rows.tensions[0], rows.self_locking[0]
        E.check_stroke(design, coef[i], protocol)
    metrics = E.run_metrics(coef, tensions, protocol, threads=None if parallel else 1)
    return BatchMetrics.from_array(metrics, tensions, locking)
