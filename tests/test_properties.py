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
from scalejam_core.options import Kinematics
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
    load = LoadCase(kind=kind, f_t=draw(in_range(Q["f_t"])),
                    f_t_unjammed=draw(in_range(Q["f_t_unjammed"])),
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
