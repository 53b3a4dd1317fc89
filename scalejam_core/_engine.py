"""The one path from designs to the compiled kernel: pack, check, run, snap, compare resolutions.

Private, and the only importer of :mod:`scalejam_core._kernel`. Designs come as rows: one
Design is one row, and a column of parameter values is one array over the rows, so a single
run (:mod:`scalejam_core.loadcases`), a batch of columns (:mod:`scalejam_core.batch`) and a
robustness band (:mod:`scalejam_core.studies.maps`) go through the same code:

values -> :func:`pack` (coefficient rows, effective wire tensions, self-locking) ->
:func:`check_stroke` / :func:`stroke_bad` -> :func:`run_series` (time series),
:func:`run_metrics` (metrics only, over the cores) or :func:`run_band` (metrics and the
force's percentiles over the rows, a window of samples at a time) -> :func:`snap`
(round-off to 0) -> :func:`change` between two resolutions, and :func:`refine` (automatic steps).

Exactness: :func:`pack` is the same arithmetic in the same order on Python floats (one Design)
and on numpy arrays (columns), whose +, -, *, / are correctly rounded alike; sin and cos are
taken by :mod:`math` on the distinct values (numpy's SIMD versions may differ in the last bit).
So a design's row is bit for bit the same on either path.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from . import _arm_kernel
from . import _kernel as K
from ._layout import (
    M_BREAK_F,
    M_BREAK_NEXT_STEP,
    M_BREAK_STEP,
    M_END_F,
    M_LOOP,
    M_PEAK_F,
    M_START_F,
    N_METRICS,
)
from .options import (
    CoulombBase,
    ForceArm,
    Kinematics,
    ModelOptions,
    ModuleDamping,
    PressureCoupling,
    ReturnLimit,
    ScaleLaw,
    SlipSpeed,
    StribeckVelocityUnit,
)
from .parameters import Design, parameter_index
from .protocols import PROTOCOL_QUANTITIES, Protocol
from .spring import Derived, derive

# The arm of modules' compiled step (scalejam_core.arm packs its rows): compiled code is
# reached through this module only, the arm's too.
compiled_arm = _arm_kernel

_KIN = {Kinematics.PAPER: K.KIN_PAPER, Kinematics.ARC_TIP: K.KIN_ARC_TIP,
        Kinematics.LEVER: K.KIN_LEVER, Kinematics.ARC_TIP_PATH: K.KIN_ARC_PATH}
_ARM = {ForceArm.WORK_CONJUGATE: K.ARM_WORK, ForceArm.R: K.ARM_R, ForceArm.R_E: K.ARM_R_E}
_THETA_MAX = {Kinematics.PAPER: math.pi, Kinematics.ARC_TIP: K.ARC_TIP_THETA_MAX,
              Kinematics.LEVER: math.pi, Kinematics.ARC_TIP_PATH: math.pi}
N_COEF = K.N_COEF  # entries of a coefficient row
_KIN_COLS = np.array([K.C_KIN, K.C_L, K.C_R_E, K.C_THETA0, K.C_THETA_MAX])

# The derived constants (spring.Derived fields) that a coefficient row holds.
DERIVED = ("r_eff", "lever", "k_element", "k_spring", "theta_0")

# A value of one row (a float) or of many (an array over the rows), SI, by parameter name.
Values = Callable[[str], Any]


# --- packing ----------------------------------------------------------------------------------


def math_map(fn: Callable[[float], float], a: Any) -> Any:
    """``fn`` (a scalar :mod:`math` function) of each value, evaluated once per distinct value."""
    if not isinstance(a, np.ndarray):
        return fn(float(a))
    u, inv = np.unique(a, return_inverse=True)
    return np.array([fn(v) for v in u.tolist()], dtype=np.float64)[inv.reshape(-1)]


@dataclass(frozen=True, eq=False)
class Rows:
    """Kernel inputs of n designs."""

    coef: np.ndarray  # (n, N_COEF) coefficient rows
    tensions: np.ndarray  # (n, 2) effective wire tension, jammed and unjammed [N]
    self_locking: np.ndarray  # (n,) tan(alpha) <= mu_s


def _where(cond: Any, a: Any, b: Any) -> Any:
    """``np.where`` for arrays, a plain choice for one value."""
    if isinstance(cond, np.ndarray):
        return np.where(cond, a, b)
    return a if cond else b


def _stack(cols: Mapping[int, Any], n: int, width: int) -> np.ndarray:
    """The (n, width) array of columns 0..width-1, each a float or an array of n (one row of
    floats is converted at once: the same values, an order of magnitude faster)."""
    vals = [cols[i] for i in range(width)]
    if n == 1 and all(isinstance(x, (int, float)) for x in vals):
        return np.array([vals], dtype=np.float64)
    out = np.empty((n, width))
    for i, x in enumerate(vals):
        out[:, i] = x
    return out


def pack(v: Values, d: Mapping[str, Any], opt: ModelOptions, bending: bool, n: int) -> Rows:
    """The coefficient rows, effective wire tensions and self-locking of n designs.

    ``v(name)``: a parameter's SI value, one float or an array of n; ``d``: the
    :data:`DERIVED` constants, likewise.
    """
    c: dict[int, Any] = {}  # column -> a float, or an array of n
    c[K.C_CASE] = K.BENDING if bending else K.TENSION
    c[K.C_LEVER] = d["lever"]
    c[K.C_K_E] = d["k_element"]
    c[K.C_K_SPRING] = d["k_spring"]
    alpha = v("alpha")
    sin_a, cos_a = math_map(math.sin, alpha), math_map(math.cos, alpha)
    c[K.C_SIN_A] = sin_a
    c[K.C_COS_A] = cos_a
    c[K.C_MU_S] = v("mu_s")
    c[K.C_MU_C] = v("mu_c")
    c[K.C_SIGMA_S] = v("sigma_s")
    c[K.C_V0] = v("v_0") * (1e-3 if opt.stribeck_velocity_unit is StribeckVelocityUnit.MM_PER_S
                               else 1.0)
    # Eq. (1): v = 2 r_eff dl_s/dt / (n_c d_s); Eq. (10): v = -r_eff dtheta/dt (sign unused).
    v_scale = d["r_eff"] if bending else 2.0 * d["r_eff"] / (v("n_c") * v("d_s"))
    if opt.slip_speed is SlipSpeed.PER_CONTACT:
        v_scale = v_scale / (2.0 * math.pi / v("phi_sc"))  # scales per turn
    c[K.C_V_SCALE] = v_scale
    # Base Coulomb force per newton of wire tension: f_Cb = 2 r_eff f_t mu_c / d_s = K f_t mu_c
    # (doubled reading), r_eff f_t mu_c / d_s (as printed); bending tau_Cb = r_eff f_t mu_c.
    halve = not bending and opt.coulomb_base is CoulombBase.AS_PRINTED
    c[K.C_CB] = d["lever"] * v("mu_c") * (0.5 if halve else 1.0)
    c[K.C_RETURN] = (K.RETURN_CONE if opt.return_limit is ReturnLimit.CONE
                        else K.RETURN_BACKLASH)
    c[K.C_LAW] = K.LAW_LITERAL if opt.scale_law is ScaleLaw.LITERAL else K.LAW_SEATED
    c[K.C_L] = v("l_s0")
    c[K.C_THETA0] = d["theta_0"]
    c[K.C_KIN] = _KIN[opt.kinematics]
    c[K.C_R_E] = v("r_e")
    c[K.C_ARM] = _ARM[opt.force_arm]
    p_hat = v("pressure") / v("p_max") if bending else 0.0
    c[K.C_K_B] = v("k_B") * (1.0 + v("a_k") * p_hat)  # section 7: k_B(p)
    sigma_b = v("sigma_B") * (1.0 + v("a_s") * p_hat)  # section 7: sigma_B(p)
    c[K.C_SIGMA_B] = (np.abs(sigma_b) if opt.module_damping is ModuleDamping.DISSIPATIVE
                         else sigma_b)
    c[K.C_THETA_MAX] = _THETA_MAX[opt.kinematics]
    # Effective (jammed, unjammed) wire tensions, section 7: f_t,eff = f_t + c_int p_hat; with
    # the jammed-only coupling a slack wire does not hold the scales against the module.
    tensions: dict[int, Any] = {}
    jammed_only = opt.pressure_coupling is PressureCoupling.JAMMED_ONLY
    for j, name in enumerate(("f_t", "f_t_unjammed")):
        f_t = v(name)
        eff = f_t + v("c_int") * p_hat
        tensions[j] = _where(f_t <= 0.0, f_t, eff) if jammed_only else eff
    locking = sin_a - v("mu_s") * cos_a <= 0.0
    return Rows(coef=_stack(c, n, K.N_COEF), tensions=_stack(tensions, n, 2),
                self_locking=(locking.copy() if isinstance(locking, np.ndarray)
                              else np.full(n, bool(locking))))


def design_values(design: Design) -> Values:
    """``v(name)`` of one Design: its parameters' SI values."""
    index = parameter_index()
    return lambda name: getattr(getattr(design, index[name][0]), name)


def pack_design(design: Design) -> tuple[Rows, Derived]:
    """One Design as one row, and its derived constants."""
    d = derive(design)
    rows = pack(design_values(design), {f: getattr(d, f) for f in DERIVED}, design.options,
                design.load.kind == "bending", 1)
    return rows, d


# --- the stroke -------------------------------------------------------------------------------


def _stroke_limits(coef: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    coef = np.ascontiguousarray(coef)
    x_lo, x_hi = np.empty(coef.shape[0]), np.empty(coef.shape[0])
    K.stroke_limits(coef, x_lo, x_hi)
    return x_lo, x_hi


def stroke_bad(coef: np.ndarray, protocol: Protocol) -> np.ndarray:
    """Mask of the bending rows whose stroke takes theta out of the kinematics' domain."""
    x_lo, x_hi = _stroke_limits(coef)
    x = protocol.x
    return ((np.abs(coef[:, K.C_THETA0]) >= coef[:, K.C_THETA_MAX])
            | (x.max() >= x_hi) | (x.min() <= x_lo))


def check_stroke(design: Design, coef: np.ndarray, protocol: Protocol) -> None:
    """Refuse a bending stroke that takes theta out of the kinematics' domain (past pi)."""
    if design.load.kind != "bending":
        return
    length, theta_0, theta_max = coef[K.C_L], coef[K.C_THETA0], coef[K.C_THETA_MAX]
    if abs(theta_0) >= theta_max:
        raise ValueError(
            f"module.r_0 = {design.module.r_0:g} m gives theta_0 = {theta_0:.4g} rad, outside "
            f"the {design.options.kinematics.value} kinematics' range |theta| < {theta_max:.4g} rad"
        )
    lo, hi = _stroke_limits(coef.reshape(1, -1))
    x_lo, x_hi = float(lo[0]), float(hi[0])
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


# --- kinematics -------------------------------------------------------------------------------


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@functools.lru_cache(maxsize=64)
def _kinematics(key: tuple[float, ...], protocol: Protocol) -> tuple[np.ndarray, np.ndarray]:
    """theta [rad] and dx_e/dtheta [m/rad] over ``protocol`` for a geometry ``key``.

    Cached: the bending kinematics depend only on the geometry and the protocol, not on wire
    tension, friction or stiffness, which are what a user changes most.
    """
    c = np.zeros(K.N_COEF)
    c[_KIN_COLS] = key
    theta = np.empty(protocol.n_samples)
    rate = np.empty(protocol.n_samples)
    K.bending_kinematics(c, protocol.x, theta, rate)
    return _readonly(theta), _readonly(rate)


def kinematics_of(coef: np.ndarray, protocol: Protocol) -> tuple[np.ndarray, np.ndarray]:
    """theta and dx_e/dtheta of one coefficient row (empty arrays in tension), read-only."""
    if coef[K.C_CASE] != K.BENDING:
        empty = _readonly(np.zeros(0))
        return empty, empty
    return _kinematics(tuple(float(v) for v in coef[_KIN_COLS]), protocol)


# Rows that share at most this many bending geometries compute each geometry's kinematics once
# (8 MB of tables at 2,000 steps); beyond it each row computes its own.
MAX_SHARED_KINEMATICS = 256


def shared_kinematics(coef: np.ndarray, protocol: Protocol
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kinematics tables for the distinct bending geometries of the rows, and each row's index.

    Index -1 tells the kernel to compute a design's kinematics itself (tension designs, and
    every design when the rows have more distinct geometries than the tables may hold).
    """
    n = coef.shape[0]
    row = np.full(n, -1, dtype=np.int64)
    bend = np.flatnonzero(coef[:, K.C_CASE] == K.BENDING)
    if bend.size == 0:
        return np.zeros((1, 0)), np.zeros((1, 0)), row
    keys = coef[np.ix_(bend, _KIN_COLS)]
    uniq, first, inv = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    if uniq.shape[0] > MAX_SHARED_KINEMATICS:
        return np.zeros((1, 0)), np.zeros((1, 0)), row
    theta = np.empty((uniq.shape[0], protocol.n_samples))
    rate = np.empty_like(theta)
    K.kinematics_table(np.ascontiguousarray(coef[bend[first]]), protocol.x, theta, rate)
    row[bend] = inv.reshape(-1)
    return theta, rate, row


def _row_kinematics(coef: np.ndarray, protocol: Protocol) -> tuple[np.ndarray, np.ndarray]:
    """theta and rate per row, (m, n_samples) ((m, 0) in tension), for :func:`run_series`."""
    m = coef.shape[0]
    if m == 1 or coef[0, K.C_CASE] != K.BENDING:
        pairs = [kinematics_of(c, protocol) for c in coef]
        return np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs])
    table_t, table_r, krow = shared_kinematics(coef, protocol)
    if (krow >= 0).all():
        return table_t[krow], table_r[krow]
    theta, rate = np.empty((m, protocol.n_samples)), np.empty((m, protocol.n_samples))
    for i in range(m):
        K.bending_kinematics(coef[i], protocol.x, theta[i], rate[i])
    return theta, rate


# --- running ----------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Series:
    """Time series of m designs x r runs over a protocol (forces in N)."""

    scales: np.ndarray  # (m, r, n) scale force
    state: np.ndarray  # (m, r, n) int8 state codes
    indicator: np.ndarray  # (m, r, n) Eq. (4) [N]
    offset: np.ndarray  # (m, r, n) slider offset s
    spring: np.ndarray  # (m, n)
    module: np.ndarray  # (m, n)
    theta: np.ndarray  # (m, n) bending angle [rad]; (m, 0) in tension
    metrics: np.ndarray  # (m, r, N_METRICS), not snapped

    @property
    def force(self) -> np.ndarray:
        """(m, r, n) total force: scales + spring + module."""
        return self.scales + self.spring[:, None, :] + self.module[:, None, :]


def run_series(coef: np.ndarray, tensions: np.ndarray, protocol: Protocol) -> Series:
    """Every per-step output and the metrics of the rows, on the calling thread."""
    coef = np.ascontiguousarray(coef, dtype=np.float64)
    tensions = np.ascontiguousarray(tensions, dtype=np.float64)
    (m, r), n = tensions.shape, protocol.n_samples
    theta, rate = _row_kinematics(coef, protocol)
    sc, ind, off = (np.empty((m, r, n)) for _ in range(3))
    st = np.empty((m, r, n), dtype=np.int8)
    spring, module = np.empty((m, n)), np.empty((m, n))
    metrics = np.empty((m, r, N_METRICS))
    K.run_serial(coef, tensions, protocol.x, protocol.xdot, theta, rate, protocol.turn_index,
                 True, sc, st, ind, off, spring, module, metrics)
    return Series(scales=sc, state=st, indicator=ind, offset=off, spring=spring, module=module,
                  theta=theta, metrics=metrics)


# run_band holds at most this many run-samples (a design's jammed and unjammed runs at one
# sample are two) of per-step outputs at once, about 45 bytes each with the force and its
# percentiles: 12 MB, whatever the runs' count and the protocol's length.
BAND_CELLS = 1 << 18


def run_band(coef: np.ndarray, tensions: np.ndarray, protocol: Protocol,
             percentiles: tuple[float, ...], *, cells: int | None = None,
             stopped: Callable[[], bool] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The metrics (m, r, N_METRICS, not snapped) of the rows and, at each protocol sample, the
    ``percentiles`` of their total force over the rows, (r, len(percentiles), n_samples).

    What :func:`run_series` followed by ``np.percentile(force[:, j], percentiles, axis=0)``
    gives, the same figures, without the m time series: the rows advance through the
    protocol together a window of samples at a time (their states carried between windows),
    each window's outputs at most ``cells`` (default :data:`BAND_CELLS`) run-samples.
    ``stopped``: asked before each window; True raises ``InterruptedError`` (the caller's
    work is no longer wanted, e.g. its tab has closed).
    """
    coef = np.ascontiguousarray(coef, dtype=np.float64)
    tensions = np.ascontiguousarray(tensions, dtype=np.float64)
    (m, r), n = tensions.shape, protocol.n_samples
    width = max(1, (BAND_CELLS if cells is None else cells) // max(1, m * r))
    metrics = np.empty((m, r, N_METRICS))
    carry = np.empty((m, r, K.N_CARRY))
    K.start_rows(carry, metrics)
    band = np.empty((r, len(percentiles), n))
    bend = np.flatnonzero(coef[:, K.C_CASE] == K.BENDING)
    # each distinct bending geometry's kinematics, once per window (inv: a row's geometry)
    _keys, first, inv = np.unique(coef[np.ix_(bend, _KIN_COLS)], axis=0, return_index=True,
                                  return_inverse=True)
    geo_rows = np.ascontiguousarray(coef[bend[first]])
    inv = inv.reshape(-1)
    kin_carry = np.repeat(geo_rows[:, K.C_THETA0:K.C_THETA0 + 1], K.N_KIN_CARRY, axis=1)
    for n0 in range(0, n, width):
        if stopped is not None and stopped():
            raise InterruptedError(f"the band was stopped at sample {n0} of {n}")
        w = min(width, n - n0)
        theta = np.zeros((m, w if bend.size else 0))
        rate = np.ones_like(theta)
        if bend.size:
            table_t, table_r = np.empty((first.size, w)), np.empty((first.size, w))
            K.kinematics_window(geo_rows, protocol.x, n0, kin_carry, table_t, table_r)
            theta[bend], rate[bend] = table_t[inv], table_r[inv]
        sc, ind, off = (np.empty((m, r, w)) for _ in range(3))
        st = np.empty((m, r, w), dtype=np.int8)
        spring, module = np.empty((m, w)), np.empty((m, w))
        K.run_window(coef, tensions, protocol.x, protocol.xdot, theta, rate, protocol.turn_index,
                     sc, st, ind, off, spring, module, metrics, carry, n0, n0 + w)
        del ind, off, st
        force = np.add(sc, spring[:, None, :], out=sc)  # Series.force, in place
        force += module[:, None, :]
        for j in range(r):
            band[j, :, n0:n0 + w] = np.percentile(force[:, j, :], percentiles, axis=0)
    K.finish_rows(carry, protocol.x, metrics)
    return metrics, band


def run_metrics(coef: np.ndarray, tensions: np.ndarray, protocol: Protocol, *,
                threads: int | None = None) -> np.ndarray:
    """Kernel metrics (n, 2, N_METRICS) of coefficient rows over ``protocol``.

    ``threads``: None uses numba's thread count; 1 runs on the calling thread alone (no
    threading layer, so several calls may run at once); more sets numba's count for this call.
    """
    coef = np.ascontiguousarray(coef, dtype=np.float64)
    tensions = np.ascontiguousarray(tensions, dtype=np.float64)
    metrics = np.empty((coef.shape[0], tensions.shape[1], N_METRICS))
    theta, rate, row = shared_kinematics(coef, protocol)
    args = (coef, tensions, protocol.x, protocol.xdot, theta, rate, row, protocol.turn_index,
            metrics)
    if threads == 1:
        K.run_rows(*args)
        return metrics
    old = numba.get_num_threads()
    if threads is not None:
        ceiling = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
        numba.set_num_threads(max(1, min(threads, ceiling)))
    try:
        K.run_parallel(*args)
    finally:
        numba.set_num_threads(old)
    return metrics


# --- after the run ----------------------------------------------------------------------------

# A loop energy within this share of |peak force| x stroke of zero is the trapezoid sum's
# round-off (it is exact to ~1e-15 of that scale), reported as exactly 0.
ROUND_OFF_ENERGY = 1e-12


def snap(metrics: np.ndarray, stroke: float) -> None:
    """Metrics (..., N_METRICS) with round-off loop energies and end/start forces set to 0, in
    place (a closed cycle ends at 1e-16 N, which is 0, not a figure to print)."""
    peak = np.abs(metrics[..., M_PEAK_F])
    loop = metrics[..., M_LOOP]
    loop[np.abs(loop) <= ROUND_OFF_ENERGY * peak * stroke] = 0.0
    for slot in (M_END_F, M_START_F):
        v = metrics[..., slot]
        v[np.abs(v) <= ROUND_OFF_ENERGY * peak] = 0.0


# Automatic steps: double the steps per cycle until the peak force, the break force and the
# loop energy of both runs change by less than this fraction between doublings.
AUTO_TOLERANCE = 2e-3
# A loop energy is compared against at least this share of the work scale, so that a loop of
# (near) zero area, an unjammed run's say, converges instead of dividing round-off by round-off.
ENERGY_FLOOR = 1e-3


def _rel(a: np.ndarray, b: np.ndarray, floor: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.maximum(np.maximum(np.abs(a), np.abs(b)), floor)


def change(a: np.ndarray, b: np.ndarray, stroke_b: float) -> np.ndarray:
    """The largest relative change of peak force, break force and loop energy per design, from
    snapped metrics a (coarser, (n, r, N_METRICS)) to b (finer, stroke ``stroke_b``).

    The break is the first slipping sample, and the samples of N steps are among those of 2N,
    so both resolutions can name the same late sample: their break forces then agree while
    both are up to a sample late. So the break's uncertainty also counts, at the finer
    resolution: the loading force's step over the sample before the break, and the slipping
    force's step over the sample after it (near the stroke's end the slip speed, and with it
    |C(v)|, changes fast, and a break a sample late is far from the true one; issue 21.4). The
    step into the break is not counted: it can hold the stick-slip drop, which no refinement
    removes. A break at one resolution only is an infinite change.
    """
    worst = np.zeros(a.shape[0])
    for j in range(a.shape[1]):
        pa, pb = a[:, j, M_PEAK_F], b[:, j, M_PEAK_F]
        f_floor = 1e-12 + 1e-9 * np.abs(pb)
        worst = np.maximum(worst, _rel(pa, pb, f_floor))
        ba, bb = a[:, j, M_BREAK_F], b[:, j, M_BREAK_F]
        both = ~np.isnan(ba) & ~np.isnan(bb)
        worst = np.where(both, np.maximum(worst, _rel(ba, bb, f_floor)), worst)
        step = np.abs(b[:, j, M_BREAK_STEP]) / np.maximum(np.abs(bb), f_floor)
        worst = np.where(both, np.maximum(worst, step), worst)
        after = np.abs(b[:, j, M_BREAK_NEXT_STEP]) / np.maximum(np.abs(bb), f_floor)
        worst = np.where(both & ~np.isnan(after), np.maximum(worst, after), worst)
        worst[np.isnan(ba) != np.isnan(bb)] = math.inf
        e_floor = 1e-18 + ENERGY_FLOOR * (np.abs(pb) * stroke_b)
        worst = np.maximum(worst, _rel(a[:, j, M_LOOP], b[:, j, M_LOOP], e_floor))
    return worst


def refine(run_at: Callable[[np.ndarray, int], tuple[np.ndarray, np.ndarray, float]],
           metrics: np.ndarray, rows: np.ndarray, start: int, cycles: int, *,
           tolerance: float, max_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Automatic steps: double the steps of ``rows`` until each one's :func:`change` is at most
    ``tolerance``, or the next doubling would exceed ``max_samples`` (or the steps' range).

    ``metrics[rows]`` holds the snapped metrics at ``start`` steps and is updated in place;
    ``run_at(rows, steps)`` returns (snapped metrics, the rows it ran, the stroke), and may
    drop rows (a stroke check). Returns the steps each of ``rows`` ended at and its last
    change (inf: never compared, or a break at one resolution only).
    """
    steps = np.full(rows.size, start, dtype=np.int64)
    changes = np.full(rows.size, math.inf)
    active = rows
    n_steps = start
    while (active.size and cycles * 2 * n_steps + 1 <= max_samples
           and 2 * n_steps <= PROTOCOL_QUANTITIES["steps_per_cycle"].hi):
        n_steps *= 2
        cur, kept, stroke = run_at(active, n_steps)
        ch = change(metrics[kept], cur, stroke)
        metrics[kept] = cur
        pos = np.searchsorted(rows, kept)
        steps[pos] = n_steps
        changes[pos] = ch
        active = kept[ch > tolerance]
    return steps, changes


def compiled_functions() -> list[Any]:
    """The kernel's compiled functions (numba dispatchers): what the warm-up compiles and
    checks on disk (:mod:`scalejam_core.warmup`)."""
    from numba.core.registry import CPUDispatcher  # noqa: PLC0415

    return [v for v in vars(K).values() if isinstance(v, CPUDispatcher)]
