"""The load cases: pure tension (Eq. 9) and pure bending (Eqs. 10-18, 20), run over a protocol.

Pipeline: ``Design`` + ``Protocol`` -> :func:`simulate` / :func:`compare` / :func:`simulate_batch`
-> ``SimulationResult`` / ``Comparison`` / ``BatchMetrics``. These functions check their inputs
and pack each design into one row of coefficients for the compiled kernel (``_kernel``); they are
pure functions of their inputs, so a batch can be split into chunks and run anywhere.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence

import numpy as np

from . import _kernel as K
from .options import (
    CoulombBase,
    ForceArm,
    Kinematics,
    ModuleDamping,
    PressureCoupling,
    ReturnLimit,
    ScaleLaw,
    SlipSpeed,
    StribeckVelocityUnit,
)
from .parameters import Design
from .protocols import (
    MAX_SAMPLES,
    PROTOCOL_QUANTITIES,
    Protocol,
    SinusoidProtocol,
    check_sample_budget,
)
from .results import BatchMetrics, Comparison, Metrics, Ratios, Resolution, SimulationResult
from .spring import Derived, derive

__all__ = ["AUTO_TOLERANCE", "compare", "compare_auto", "pack", "simulate", "simulate_batch",
           "wire_tensions"]

_KIN = {Kinematics.PAPER: K.KIN_PAPER, Kinematics.ARC_TIP: K.KIN_ARC_TIP,
        Kinematics.LEVER: K.KIN_LEVER, Kinematics.ARC_TIP_PATH: K.KIN_ARC_PATH}
_ARM = {ForceArm.WORK_CONJUGATE: K.ARM_WORK, ForceArm.R: K.ARM_R, ForceArm.R_E: K.ARM_R_E}
_THETA_MAX = {Kinematics.PAPER: math.pi, Kinematics.ARC_TIP: K.ARC_TIP_THETA_MAX,
              Kinematics.LEVER: math.pi, Kinematics.ARC_TIP_PATH: math.pi}


def wire_tensions(design: Design) -> tuple[float, float]:
    """Effective (jammed, unjammed) wire tensions [N], with the pressure coupling of section 7."""
    ld, mod = design.load, design.module
    p_hat = ld.pressure / mod.p_max if design.load.kind == "bending" else 0.0
    out = []
    for f_t in (ld.f_t, ld.f_t_unjammed):
        if design.options.pressure_coupling is PressureCoupling.JAMMED_ONLY and f_t <= 0.0:
            out.append(f_t)  # a slack wire does not hold the scales against the module
        else:
            out.append(f_t + mod.c_int * p_hat)  # section 7: f_t,eff = f_t + c_int p_hat
    return out[0], out[1]


def pack(design: Design) -> tuple[np.ndarray, Derived]:
    """The kernel's coefficient row for ``design`` and its derived constants."""
    d = derive(design)
    opt, sp, sc = design.options, design.spring, design.scales
    fr, mod = design.friction, design.module
    c = np.zeros(K.N_COEF)
    bending = design.load.kind == "bending"
    c[K.C_CASE] = K.BENDING if bending else K.TENSION
    c[K.C_LEVER] = d.lever
    c[K.C_K_E] = d.k_element
    c[K.C_K_SPRING] = d.k_spring
    c[K.C_SIN_A] = math.sin(sc.alpha)
    c[K.C_COS_A] = math.cos(sc.alpha)
    c[K.C_MU_S], c[K.C_MU_C], c[K.C_SIGMA_S] = fr.mu_s, fr.mu_c, fr.sigma_s
    c[K.C_V0] = fr.v_0 * (1e-3 if opt.stribeck_velocity_unit is StribeckVelocityUnit.MM_PER_S
                          else 1.0)
    # Eq. (1): v = 2 r_eff dl_s/dt / (n_c d_s); Eq. (10): v = -r_eff dtheta/dt (sign unused).
    v_scale = d.r_eff if bending else 2.0 * d.r_eff / (sp.n_c * sp.d_s)
    if opt.slip_speed is SlipSpeed.PER_CONTACT:
        v_scale /= 2.0 * math.pi / sc.phi_sc  # scales per turn
    c[K.C_V_SCALE] = v_scale
    # Base Coulomb force per newton of wire tension: f_Cb = 2 r_eff f_t mu_c / d_s = K f_t mu_c
    # (doubled reading), r_eff f_t mu_c / d_s (as printed); bending tau_Cb = r_eff f_t mu_c.
    halve = not bending and opt.coulomb_base is CoulombBase.AS_PRINTED
    c[K.C_CB] = d.lever * fr.mu_c * (0.5 if halve else 1.0)
    c[K.C_RETURN] = K.RETURN_CONE if opt.return_limit is ReturnLimit.CONE else K.RETURN_BACKLASH
    c[K.C_LAW] = K.LAW_LITERAL if opt.scale_law is ScaleLaw.LITERAL else K.LAW_SEATED
    c[K.C_L] = sp.l_s0
    c[K.C_THETA0] = d.theta_0
    c[K.C_KIN] = _KIN[opt.kinematics]
    c[K.C_R_E] = mod.r_e
    c[K.C_ARM] = _ARM[opt.force_arm]
    p_hat = design.load.pressure / mod.p_max if bending else 0.0
    c[K.C_K_B] = mod.k_B * (1.0 + mod.a_k * p_hat)  # section 7: k_B(p)
    sigma_b = mod.sigma_B * (1.0 + mod.a_s * p_hat)  # section 7: sigma_B(p)
    c[K.C_SIGMA_B] = abs(sigma_b) if opt.module_damping is ModuleDamping.DISSIPATIVE else sigma_b
    c[K.C_THETA_MAX] = _THETA_MAX[opt.kinematics]
    return c, d


def _check_stroke(design: Design, coef: np.ndarray, protocol: Protocol) -> None:
    """Refuse a bending stroke that takes theta out of the kinematics' domain (past pi)."""
    if design.load.kind != "bending":
        return
    kin = int(coef[K.C_KIN])
    length, r_e, theta_0 = coef[K.C_L], coef[K.C_R_E], coef[K.C_THETA0]
    theta_max = coef[K.C_THETA_MAX]
    if abs(theta_0) >= theta_max:
        raise ValueError(
            f"module.r_0 = {design.module.r_0:g} m gives theta_0 = {theta_0:.4g} rad, outside "
            f"the {design.options.kinematics.value} kinematics' range |theta| < {theta_max:.4g} rad"
        )
    x0 = K.tip_path(theta_0, kin, length, r_e)
    reach = K.tip_path(theta_max, kin, length, r_e)  # X is odd and increasing on the domain
    x_lo, x_hi = -reach - x0, reach - x0
    x = protocol.x
    if x.max() >= x_hi or x.min() <= x_lo:
        bad = float(x.max()) if x.max() >= x_hi else float(x.min())
        raise ValueError(
            f"protocol displacement {bad * 1e3:.4g} mm takes the bending angle past "
            f"{theta_max:.4g} rad ({design.options.kinematics.value} kinematics, "
            f"l_s0 = {length * 1e3:g} mm, theta_0 = {theta_0:.4g} rad); the displacement must "
            f"stay within ({x_lo * 1e3:.4g}, {x_hi * 1e3:.4g}) mm, so amplitude must be in "
            f"({x_lo * 1e3 / 2:.4g}, {x_hi * 1e3 / 2:.4g}) mm for Eq. (19)"
        )


def _kin_key(c: np.ndarray) -> tuple[float, ...]:
    return tuple(float(c[i]) for i in (K.C_KIN, K.C_L, K.C_R_E, K.C_THETA0, K.C_THETA_MAX))


@functools.lru_cache(maxsize=64)
def _kinematics(key: tuple[float, ...], protocol: Protocol) -> tuple[np.ndarray, np.ndarray]:
    """theta [rad] and dx_e/dtheta [m/rad] over ``protocol`` for a geometry ``key``.

    Cached: the bending kinematics depend only on the geometry and the protocol, not on wire
    tension, friction or stiffness, which are what a user changes most.
    """
    c = np.zeros(K.N_COEF)
    c[K.C_KIN], c[K.C_L], c[K.C_R_E], c[K.C_THETA0], c[K.C_THETA_MAX] = key
    theta = np.empty(protocol.n_samples)
    rate = np.empty(protocol.n_samples)
    K.bending_kinematics(c, protocol.x, theta, rate)
    return _readonly(theta), _readonly(rate)


def _kinematics_of(coef: np.ndarray, protocol: Protocol) -> tuple[np.ndarray, np.ndarray]:
    if coef[K.C_CASE] != K.BENDING:
        empty = _readonly(np.zeros(0))
        return empty, empty
    return _kinematics(_kin_key(coef), protocol)


# A batch whose bending designs share at most this many geometries computes each geometry's
# kinematics once (8 MB of tables at 2,000 steps); beyond it each design computes its own.
_MAX_SHARED_KINEMATICS = 256


def _shared_kinematics(coef: np.ndarray, protocol: Protocol
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kinematics tables for the distinct bending geometries of a batch, and each row's index.

    Index -1 tells the kernel to compute a design's kinematics itself (tension designs, and
    every design when the batch has more distinct geometries than the tables may hold). Moved
    to the array path (:func:`scalejam_core.batch.shared_kinematics`, vectorised); imported
    there lazily because ``batch`` builds on this module.
    """
    from .batch import shared_kinematics  # noqa: PLC0415  (batch builds on this module)

    return shared_kinematics(coef, protocol)


# A loop energy within this share of |peak force| x stroke of zero is the trapezoid sum's
# round-off (it is exact to ~1e-15 of that scale), reported as exactly 0.
_ROUND_OFF_ENERGY = 1e-12


def _snap_round_off(metrics: np.ndarray, protocol: Protocol) -> None:
    """Metrics rows (runs x slots) with round-off loop energies and end/start forces set to 0,
    in place (a closed cycle ends at 1e-16 N, which is 0, not a figure to print)."""
    stroke = float(np.ptp(protocol.x))
    for row in metrics:
        if abs(row[K.M_LOOP]) <= _ROUND_OFF_ENERGY * abs(row[K.M_PEAK_F]) * stroke:
            row[K.M_LOOP] = 0.0
        for slot in (K.M_END_F, K.M_START_F):
            if abs(row[slot]) <= _ROUND_OFF_ENERGY * abs(row[K.M_PEAK_F]):
                row[slot] = 0.0


def _self_locking(design: Design) -> bool:
    a = design.scales.alpha
    return math.sin(a) - design.friction.mu_s * math.cos(a) <= 0.0  # tan(alpha) <= mu_s


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _run(design: Design, protocol: Protocol, tensions: Sequence[float]) -> list[SimulationResult]:
    coef, _ = pack(design)
    _check_stroke(design, coef, protocol)
    n, r = protocol.n_samples, len(tensions)
    ft = np.asarray(tensions, dtype=np.float64).reshape(1, r)
    sc = np.empty((1, r, n))
    st = np.empty((1, r, n), dtype=np.int8)
    ind = np.empty((1, r, n))
    offset = np.empty((1, r, n))
    spring = np.empty((1, n))
    module = np.empty((1, n))
    metrics = np.empty((1, r, K.N_METRICS))
    theta, rate = _kinematics_of(coef, protocol)
    K.run_serial(coef.reshape(1, -1), ft, protocol.x, protocol.xdot, theta.reshape(1, -1),
                 rate.reshape(1, -1), protocol.turn_index, True, sc, st, ind, offset, spring,
                 module, metrics)
    if not (np.isfinite(sc).all() and np.isfinite(spring).all() and np.isfinite(module).all()):
        raise FloatingPointError("the kernel produced a non-finite force; please report this")
    _snap_round_off(metrics[0], protocol)
    locking = _self_locking(design)
    bending = design.load.kind == "bending"
    spring_ro, module_ro = _readonly(spring[0]), _readonly(module[0])
    theta_ro = theta if bending else None
    out = []
    for j in range(r):
        force = _readonly(sc[0, j] + spring[0] + module[0])
        out.append(SimulationResult(
            load_case=design.load.kind, t=protocol.t, displacement=protocol.x, force=force,
            force_spring=spring_ro, force_scales=_readonly(sc[0, j]), force_module=module_ro,
            state=_readonly(st[0, j]), slip_indicator=_readonly(ind[0, j]),
            slider_offset=_readonly(offset[0, j]),
            bending_angle=theta_ro,
            metrics=Metrics.from_row(metrics[0, j], tensions[j], locking),
        ))
    return out


def simulate(design: Design, protocol: Protocol, wire_tension: float | None = None
             ) -> SimulationResult:
    """Run ``design`` over ``protocol`` at its jammed wire tension (or ``wire_tension`` [N]).

    ``wire_tension`` is taken as given: the section 7 pressure coupling is not added to it.
    """
    if wire_tension is None:
        wire_tension = wire_tensions(design)[0]
    elif not (math.isfinite(wire_tension) and 0.0 <= wire_tension <= 1000.0):
        raise ValueError(f"wire_tension = {wire_tension!r} N is out of range; valid [0, 1000] N")
    return _run(design, protocol, [float(wire_tension)])[0]


def compare(design: Design, protocol: Protocol) -> Comparison:
    """The same design at its jammed and at its unjammed wire tension, in one kernel call."""
    jammed, unjammed = _run(design, protocol, list(wire_tensions(design)))
    steps = protocol.steps_per_cycle if isinstance(protocol, SinusoidProtocol) else None
    return Comparison(jammed=jammed, unjammed=unjammed,
                      ratios=Ratios.of(jammed.metrics, unjammed.metrics),
                      resolution=Resolution(steps_per_cycle=steps),
                      warnings=_energy_warnings(design, jammed, unjammed))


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


# Automatic steps (``--steps auto``): double the steps per cycle until the peak force, the break
# force and the loop energy of both runs change by less than this fraction between doublings.
AUTO_TOLERANCE = 2e-3
# A loop energy is compared against at least this share of the work scale, so that a loop of
# (near) zero area, an unjammed run's say, converges instead of dividing round-off by round-off.
_ENERGY_FLOOR = 1e-3


def _rel(a: float, b: float, floor: float) -> float:
    return abs(a - b) / max(abs(a), abs(b), floor)


def _change(a: Comparison, b: Comparison) -> float:
    """The largest relative change of peak force, break force and loop energy from a to b.

    The break is the first slipping sample, and the samples of N steps are among those of 2N,
    so both resolutions can name the same late sample: their break forces then agree while
    both are up to a sample late. So the break's uncertainty also counts: the loading force's
    step over the sample before the break, at the finer resolution (the kernel's break step;
    the step into the break can hold the stick-slip drop, which no refinement removes).
    """
    worst = 0.0
    for ra, rb in ((a.jammed, b.jammed), (a.unjammed, b.unjammed)):
        ma, mb = ra.metrics, rb.metrics
        f_floor = 1e-12 + 1e-9 * abs(mb.peak_force_N)
        worst = max(worst, _rel(ma.peak_force_N, mb.peak_force_N, f_floor))
        if (ma.break_force_N is None) != (mb.break_force_N is None):
            return math.inf  # one resolution sees a break, the other none
        if ma.break_force_N is not None and mb.break_force_N is not None:
            worst = max(worst, _rel(ma.break_force_N, mb.break_force_N, f_floor))
            if mb.break_step_N is not None:
                worst = max(worst, abs(mb.break_step_N) / max(abs(mb.break_force_N), f_floor))
        e_floor = 1e-18 + _ENERGY_FLOOR * _work_scale(rb)
        worst = max(worst, _rel(ma.loop_energy_J, mb.loop_energy_J, e_floor))
    return worst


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
    if not isinstance(protocol, SinusoidProtocol):
        raise ValueError("automatic steps need an Eq. (19) protocol; a sampled protocol has "
                         "the samples it was given")
    if not (math.isfinite(tolerance) and 0.0 < tolerance < 1.0):
        raise ValueError(f"tolerance = {tolerance!r} is out of range; valid (0, 1)")
    check_sample_budget(protocol.n_samples, max_samples, cycles=protocol.cycles,
                        steps_per_cycle=protocol.steps_per_cycle)
    prev = compare(design, protocol)
    steps = protocol.steps_per_cycle
    change = math.inf
    while (protocol.cycles * 2 * steps + 1 <= max_samples
           and 2 * steps <= PROTOCOL_QUANTITIES["steps_per_cycle"].hi):
        steps *= 2
        cur = compare(design, dataclasses.replace(protocol, steps_per_cycle=steps))
        change = _change(prev, cur)
        prev = cur
        if change <= tolerance:
            break
    converged = change <= tolerance
    warnings = _energy_warnings(design, prev.jammed, prev.unjammed, settled=converged)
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
    A thin wrapper over the array path (:mod:`scalejam_core.batch`): the designs are packed one
    by one here, since they come as Design objects; ``batch.run_columns`` takes parameter
    columns instead and never builds one.
    """
    from .batch import run_packed  # noqa: PLC0415  (batch builds on this module)

    if len(designs) == 0:
        raise ValueError("designs is empty; give at least one Design")
    coef = np.empty((len(designs), K.N_COEF))
    tensions = np.empty((len(designs), 2))
    locking = np.empty(len(designs), dtype=bool)
    for i, design in enumerate(designs):
        if not isinstance(design, Design):
            raise ValueError(f"designs[{i}] is a {type(design).__name__}, not a Design")
        coef[i], _ = pack(design)
        _check_stroke(design, coef[i], protocol)
        tensions[i] = wire_tensions(design)
        locking[i] = _self_locking(design)
    metrics = run_packed(coef, tensions, protocol, threads=None if parallel else 1)
    return BatchMetrics.from_array(metrics, tensions, locking)
