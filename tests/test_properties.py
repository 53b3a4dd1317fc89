"""Property-based tests (hypothesis, derandomized; 2,000 examples each in CI)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from conftest import all_finite
from hypothesis import assume, given
from hypothesis import strategies as st

from scalejam_core import (
    Design,
    FrictionParams,
    LoadCase,
    ModelOptions,
    ModuleParams,
    SampledProtocol,
    ScaleParams,
    SinusoidProtocol,
    SpringParams,
    compare,
    get_preset,
)
from scalejam_core import _kernel as K
from scalejam_core.options import Kinematics, ModuleDamping, ScaleLaw
from scalejam_core.parameters import iter_quantities


def in_range(q, lo=None, hi=None):
    lo = q.lo if lo is None else lo
    hi = q.hi if hi is None else hi
    return st.floats(min_value=lo, max_value=hi, exclude_min=q.lo_open and lo == q.lo,
                     allow_nan=False, allow_infinity=False)


Q = {name: q for _, name, q in iter_quantities()}
options_st = st.builds(ModelOptions, **{
    name: st.sampled_from(list(enum)) for name, enum in ModelOptions.names().items()})


@st.composite
def designs(draw):
    kind = draw(st.sampled_from(["tension", "bending"]))
    d_s = draw(in_range(Q["d_s"]))
    spring = SpringParams(
        E_s=draw(in_range(Q["E_s"])), G_s=draw(in_range(Q["G_s"])), w=draw(in_range(Q["w"])),
        h=draw(in_range(Q["h"])), d_s=d_s, n_c=draw(in_range(Q["n_c"])),
        l_s0=draw(in_range(Q["l_s0"])))
    r_o = draw(in_range(Q["r_o"], hi=min(Q["r_o"].hi, 0.499 * d_s)))
    scales = ScaleParams(
        E_sc=draw(in_range(Q["E_sc"])), G_sc=draw(in_range(Q["G_sc"])), r_o=r_o,
        r_i=r_o * draw(st.floats(0.0, 0.999)), phi_sc=draw(in_range(Q["phi_sc"])),
        alpha=draw(in_range(Q["alpha"])))
    mu_s = draw(in_range(Q["mu_s"]))
    friction = FrictionParams(mu_s=mu_s, mu_c=mu_s * draw(st.floats(0.0, 1.0)),
                              v_0=draw(in_range(Q["v_0"])), sigma_s=draw(in_range(Q["sigma_s"])))
    options = draw(options_st)
    theta_max = K.ARC_TIP_THETA_MAX if options.kinematics is Kinematics.ARC_TIP else math.pi
    theta_0 = draw(st.floats(0.0, 0.95 * theta_max))
    p_max = draw(in_range(Q["p_max"]))
    module = ModuleParams(
        k_B=draw(in_range(Q["k_B"])), sigma_B=draw(in_range(Q["sigma_B"])),
        r_0=math.inf if theta_0 == 0.0 else spring.l_s0 / theta_0, r_e=draw(in_range(Q["r_e"])),
        p_max=p_max, a_k=draw(in_range(Q["a_k"])), a_s=draw(in_range(Q["a_s"])),
        c_int=draw(in_range(Q["c_int"])))
    # Subnormal tensions included: K f_t underflowing to 0 where a face locks at speed once made
    # 0 x inf = NaN (test_a_vanishing_wire_tension_on_a_locking_face).
    tension = st.one_of(st.just(0.0), st.just(5e-324), st.floats(0.0, Q["f_t"].hi))
    load = LoadCase(kind=kind, f_t=draw(tension), f_t_unjammed=draw(tension),
                    pressure=0.0 if kind == "tension" else p_max * draw(st.floats(0.0, 1.0)))
    return Design(spring, scales, friction, module, load, options)


def stroke_limits(design: Design) -> tuple[float, float]:
    """The amplitude range (lo, hi) [m] that keeps the bending angle inside the kinematics."""
    if design.load.kind == "tension":
        return -0.5, 0.5
    from scalejam_core.loadcases import pack

    c, _ = pack(design)
    kin, length, r_e = int(c[K.C_KIN]), c[K.C_L], c[K.C_R_E]
    x0 = K.tip_path(c[K.C_THETA0], kin, length, r_e)
    reach = K.tip_path(c[K.C_THETA_MAX], kin, length, r_e)
    return max(-0.5, (-reach - x0) / 2), min(0.5, (reach - x0) / 2)


def check_finite(cmp) -> None:
    for r in (cmp.jammed, cmp.unjammed):
        assert all_finite(r.force, r.force_spring, r.force_scales, r.force_module,
                          r.slip_indicator, r.bending_angle)
        for k, v in dataclasses.asdict(r.metrics).items():
            assert v is None or isinstance(v, bool) or math.isfinite(v), k
    for v in dataclasses.asdict(cmp.ratios).values():
        assert v is None or math.isfinite(v)


@given(design=designs(), frac=st.floats(-0.95, 0.95), steps=st.integers(8, 120),
       cycles=st.integers(1, 2))
def test_random_valid_designs_give_finite_outputs(design, frac, steps, cycles):
    lo, hi = stroke_limits(design)
    amplitude = frac * (hi if frac > 0 else -lo)
    proto = SinusoidProtocol(amplitude=amplitude, period=120.0, cycles=cycles,
                             steps_per_cycle=steps)
    check_finite(compare(design, proto))


def _trapezoid(y, x) -> float:
    y, x = np.asarray(y), np.asarray(x)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def _flank_ratio(c: float, alpha: float) -> float:
    """Eq. (7), f_j/f_t = (cos a + C sin a)/(sin a - C cos a); inf when self-locking."""
    den = math.sin(alpha) - c * math.cos(alpha)
    return math.inf if den <= 0 else (math.cos(alpha) + c * math.sin(alpha)) / den


def check_bounds(design: Design, cmp) -> None:
    """The seated element stays inside its elastic and friction envelopes; energy balances.

    The scale and spring forces reach the tip through the same arm, f = (generalized force) x
    arm_inv, so the envelope |Q| <= k_e |q| is |f_sc| <= (k_e/k_spring) |f_spring|, and the total
    (spring + scales) within (k_spring + k_e)|q| is |f_sc + f_spring| <= (1 + k_e/k_spring)
    |f_spring|: no arm needs computing. It holds wherever the element pushes the flank it sits on
    (Q s >= 0); the element pulls against its flank (Q s < 0) only where the return limit is
    below zero, which needs cot(alpha) < 2 mu_c (backlash) or C > cot(alpha) (cone).
    """
    from scalejam_core import derive

    d = derive(design)
    ratio = d.k_element / d.k_spring
    fr, alpha = design.friction, design.scales.alpha
    bending = design.load.kind == "bending"
    arm_r = design.options.force_arm.value == "r"
    stroke = float(np.ptp(cmp.jammed.displacement))
    for run in (cmp.jammed, cmp.unjammed):
        f_sc, f_sp, s = run.force_scales, run.force_spring, run.slider_offset
        q = (run.bending_angle - d.theta_0) if bending else run.displacement
        floor = 1e-9 * ratio * float(np.abs(f_sp).max()) + 1e-300
        if run.metrics.wire_tension_N <= 0.0:
            np.testing.assert_array_equal(f_sc, 0.0)  # unjammed: nothing, and s follows q
            np.testing.assert_allclose(s, q, rtol=0, atol=1e-12 * (np.abs(q).max() + 1e-300))
            continue
        arm_sign = np.sign(run.bending_angle) if (bending and arm_r) else 1.0
        pushes = np.sign(f_sc) * arm_sign * np.sign(s) >= 0
        assert np.all(np.abs(f_sc[pushes]) <= ratio * np.abs(f_sp[pushes]) * (1 + 1e-9) + floor)
        total = f_sc + f_sp
        assert np.all(np.abs(total[pushes]) <= (1 + ratio) * np.abs(f_sp[pushes]) * (1 + 1e-9)
                      + floor)
        if not pushes.all():
            backlash = design.options.return_limit.value == "backlash"
            cot = math.cos(alpha) / math.sin(alpha)
            assert (cot < 2 * fr.mu_c) if backlash else True, "pulls on its flank"
        if fr.sigma_s <= 0.0 and math.isfinite(_flank_ratio(fr.mu_s, alpha)):
            # C(v) <= mu_s: never above the static limit U_s = K f_t f_j(mu_s)/f_t, i.e.
            # |Q| k_spring |q| <= U_s |f_spring| (the arm cancels again)
            u_s = d.lever * run.metrics.wire_tension_N * _flank_ratio(fr.mu_s, alpha)
            lhs = np.abs(f_sc) * d.k_spring * np.abs(q)
            assert np.all(lhs[pushes] <= u_s * np.abs(f_sp[pushes]) * (1 + 1e-9)
                          + floor * d.k_spring * (np.abs(q).max() + 1e-300))
        # energy: the reported loop is the closed integral of F dx of the reported force ...
        work = float(np.abs(run.force).max()) * stroke + 1e-300
        loop = _trapezoid(run.force, run.displacement)
        assert abs(run.metrics.loop_energy_J - loop) <= 1e-9 * work
        # ... of which the module's viscosity dissipates, never generates, and the scales, over
        # whole cycles, dissipate too, up to the trapezoid rule's error at the element's kinks,
        # O(1/N^2) of the work scale (seen: below 40/N^2). Not for force_arm=r, Eq. (18) as
        # printed: its arm l/theta changes sign with theta, so a bend below theta = 0 turns the
        # tip force against the motion and the cycle generates energy (a property of that
        # reading, not of the friction law).
        if not arm_r:
            assert _trapezoid(run.force_module, run.displacement) >= -1e-12 * work
            n = len(run.displacement) - 1
            assert _trapezoid(f_sc, run.displacement) >= -(50.0 / n**2 + 1e-9) * work


@given(design=designs(), frac=st.floats(-0.95, 0.95), steps=st.integers(16, 400),
       cycles=st.integers(1, 2), period=st.sampled_from([120.0, 1.2, 0.05]),
       sigma_s=st.one_of(st.none(), st.floats(0.0, 100.0)))
def test_random_designs_stay_in_their_envelopes(design, frac, steps, cycles, period, sigma_s):
    """Seated law, dissipative module: force bounds and energy balance, for sigma_s up to 100."""
    opts = dataclasses.replace(design.options, scale_law=ScaleLaw.SEATED,
                               module_damping=ModuleDamping.DISSIPATIVE)
    design = dataclasses.replace(design, options=opts)
    if sigma_s is not None:
        design = design.replace(sigma_s=sigma_s)
    lo, hi = stroke_limits(design)
    amplitude = frac * (hi if frac > 0 else -lo)
    assume(abs(amplitude) > 1e-9)
    proto = SinusoidProtocol(amplitude=amplitude, period=period, cycles=cycles,
                             steps_per_cycle=steps)
    cmp = compare(design, proto)
    check_finite(cmp)
    check_bounds(design, cmp)


@given(x=st.lists(st.floats(-0.02, 0.02), min_size=2, max_size=60),
       dt=st.floats(1e-3, 10.0))
def test_random_sampled_histories_give_finite_outputs(x, dt):
    p = get_preset("tension")
    proto = SampledProtocol(times=np.arange(len(x)) * dt, displacements=np.array(x))
    check_finite(compare(p.design, proto))


GROUPS = {"spring": SpringParams, "scales": ScaleParams, "friction": FrictionParams,
          "module": ModuleParams, "load": LoadCase}
FIELDS = [(g, n, q) for g, n, q in iter_quantities()]


@st.composite
def invalid_values(draw):
    group, name, q = draw(st.sampled_from(FIELDS))
    kinds = ["nan", "-inf", "string", "above", "below"]
    if not q.allow_inf:
        kinds.append("inf")
    kind = draw(st.sampled_from(kinds))
    span = max(abs(q.lo), abs(q.hi) if math.isfinite(q.hi) else 1.0, 1.0)
    if kind == "nan":
        value = math.nan
    elif kind == "inf":
        value = math.inf
    elif kind == "-inf":
        value = -math.inf
    elif kind == "string":
        value = draw(st.sampled_from(["abc", "", "1e3x", None]))
    elif kind == "above":
        assume(math.isfinite(q.hi))
        value = q.hi + draw(st.floats(1e-9, 10.0)) * span
    else:
        value = q.lo - draw(st.floats(1e-9, 10.0)) * span
        if q.lo_open:
            value = draw(st.sampled_from([q.lo, value]))
    return group, name, value


@given(bad=invalid_values(), preset=st.sampled_from(["tension", "bending-bent"]))
def test_random_invalid_values_raise_naming_the_field(bad, preset):
    group, name, value = bad
    base = getattr(get_preset(preset).design, group)
    try:
        dataclasses.replace(base, **{name: value})
    except ValueError as e:
        assert f"{group}.{name}" in str(e)
    else:
        raise AssertionError(f"{group}.{name} = {value!r} was accepted")


@given(frac=st.floats(1.0, 10.0))
def test_inner_radius_not_below_outer_is_refused(frac):
    base = get_preset("tension").design.scales
    try:
        dataclasses.replace(base, r_i=min(base.r_o * frac, 0.0499))
    except ValueError as e:
        assert "scales.r_i" in str(e)
    else:
        raise AssertionError("r_i >= r_o accepted")


@given(excess=st.floats(1e-6, 1.0))
def test_coulomb_above_static_is_refused(excess):
    base = get_preset("tension").design.friction
    try:
        dataclasses.replace(base, mu_c=base.mu_s + excess)
    except ValueError as e:
        assert "friction.mu_c" in str(e)
    else:
        raise AssertionError("mu_c > mu_s accepted")


def test_subnormal_stroke_gives_no_infinite_stiffness():
    # found by hypothesis: a 2e-311 m stroke made the secant stiffness overflow to inf
    p = get_preset("tension")
    cmp = compare(p.design, SinusoidProtocol(amplitude=2.225073858507e-311, steps_per_cycle=8))
    check_finite(cmp)


def test_a_vanishing_wire_tension_on_a_locking_face():
    # found by test_random_designs_stay_in_their_envelopes: with f_t = 5e-324 N, K f_t
    # underflowed to 0 and a face locked at speed (f_j(C) = inf) gave 0 x inf = NaN
    p = get_preset("tension")
    d = p.design.replace(f_t=5e-324, mu_s=1.1, mu_c=0.5, sigma_s=100.0)  # tan 50 deg = 1.19
    check_finite(compare(d, dataclasses.replace(p.protocol, period=0.05)))
