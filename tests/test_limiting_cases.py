"""Limiting cases with closed-form answers, and the kinematics against independent formulas."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.special
from conftest import all_finite, with_steps

from scalejam_core import ModelOptions, ScaleState, compare, derive, get_preset, simulate
from scalejam_core import _kernel as K
from scalejam_core.options import ForceArm, Kinematics, ReturnLimit, ScaleLaw


def jenkins(q: np.ndarray, k: float, limit: float, rate: np.ndarray | None = None) -> np.ndarray:
    """Closed-form elastic-perfectly-plastic (Coulomb slider + spring) force history.

    With ``rate``, the slider moves only in the direction of the motion (Eq. 4 signed by
    sgn(dq/dt), as the literal law reads it): a sample with no motion sticks.
    """
    out = np.empty_like(q)
    s = 0.0
    for i, qi in enumerate(q):
        f = k * (qi - s)
        up = rate is None or rate[i] > 0.0
        down = rate is None or rate[i] < 0.0
        if f > limit and up:
            s = qi - limit / k
            f = limit
        elif f < -limit and down:
            s = qi + limit / k
            f = -limit
        out[i] = f
    return out


def trapezoid(y, x) -> float:
    """The trapezoid rule (NumPy 1.26 has no numpy.trapezoid)."""
    y, x = np.asarray(y), np.asarray(x)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


@pytest.mark.parametrize("law", list(ScaleLaw))
@pytest.mark.parametrize("ret", list(ReturnLimit))
def test_flat_face_is_plain_coulomb_friction(ret, law):
    """alpha = 90 deg, mu_s = mu_c (no Stribeck drop): a spring-slider with limit K f_t mu.

    Under both laws. The literal law's extra stick test |f_e| <= f_s - 2 f_Cb never holds here
    (f_s - 2 f_Cb = K f_t mu - 2 K f_t mu < 0), and it slips only in the direction of motion.
    """
    p = get_preset("tension")
    mu = 0.02
    design = p.design.replace(alpha=math.pi / 2, mu_s=mu, mu_c=mu, sigma_s=0.0)
    design = dataclasses.replace(design, options=ModelOptions(return_limit=ret, scale_law=law))
    # a stroke that reverses past zero, so the slider must slide both ways
    proto = dataclasses.replace(p.protocol, amplitude=-0.01, cycles=2)
    res = compare(design, proto).jammed
    d = derive(design)
    limit = d.lever * design.load.f_t * mu
    rate = np.asarray(proto.xdot) if law is ScaleLaw.LITERAL else None
    expected = jenkins(np.asarray(proto.x), d.k_element, limit, rate)
    np.testing.assert_allclose(res.force_scales, expected, rtol=1e-9, atol=1e-12 * limit)
    assert res.slipping.any()


def test_self_locking_face_never_slips():
    p = get_preset("tension")
    design = p.design.replace(alpha=math.radians(1.0))  # tan(1 deg) = 0.0175 <= mu_s = 0.03
    res = compare(design, p.protocol).jammed
    d = derive(design)
    assert res.metrics.self_locking is True
    assert np.all(res.state == ScaleState.STICK)
    assert res.metrics.break_force_N is None
    assert (res.slip_indicator < 0).all()
    np.testing.assert_allclose(res.force, (d.k_s + d.k_sc) * res.displacement, rtol=1e-12)


def test_straight_module_limit_has_no_nan():
    p = get_preset("bending-straight")
    straight = p.design.replace(r_0=math.inf)
    nearly = p.design.replace(r_0=1e6)
    for opt in ForceArm:
        for kin in Kinematics:
            options = dataclasses.replace(straight.options, force_arm=opt, kinematics=kin)
            a = compare(dataclasses.replace(straight, options=options), p.protocol)
            b = compare(dataclasses.replace(nearly, options=options), p.protocol)
            assert all_finite(a.jammed.force, a.jammed.bending_angle, a.unjammed.force)
            assert a.jammed.bending_angle[0] == 0.0
            np.testing.assert_allclose(a.jammed.force, b.jammed.force, rtol=1e-4, atol=1e-7)


def test_sine_integral_matches_scipy():
    t = np.linspace(-math.pi, math.pi, 2001)
    ours = np.array([K.sine_integral(v) for v in t])
    np.testing.assert_allclose(ours, scipy.special.sici(t)[0], rtol=0, atol=2e-15)  # a few ulp


def test_paper_kinematics_integrate_eq10():
    """theta(x_e) solves dtheta/dx_e = 1/(r sin theta), r = l_s0/theta (Eq. 10)."""
    p = get_preset("bending-bent")
    res = compare(p.design, with_steps(p.protocol, 4000)).jammed
    theta, x = res.bending_angle, res.displacement
    length = p.design.spring.l_s0
    # exact: l (Si(theta) - Si(theta_0)) = x
    si = scipy.special.sici(theta)[0]
    np.testing.assert_allclose(length * (si - si[0]), x, rtol=0, atol=1e-15)
    # and its slope is 1 / (r sin theta) (centred differences on the loading branch)
    n = p.protocol.steps_per_cycle // 2
    dth = np.gradient(theta[: n], x[: n])[5:-5]
    r = length / theta[5 : n - 5]
    np.testing.assert_allclose(dth, 1.0 / (r * np.sin(theta[5 : n - 5])), rtol=1e-4)


def test_work_conjugate_arm_balances_work():
    """With the default arm, the work of f_e over x_e equals the torque's work over theta."""
    p = get_preset("bending-bent")
    design = p.design.replace(sigma_B=0.0)
    res = compare(design, with_steps(p.protocol, 8000)).jammed
    d = derive(design)
    tau_spring = d.k_spring * (res.bending_angle - d.theta_0)
    w_force = trapezoid(res.force_spring[:4001], res.displacement[:4001])
    w_torque = trapezoid(tau_spring[:4001], res.bending_angle[:4001])
    assert w_force == pytest.approx(w_torque, rel=1e-6)


def test_arc_tip_and_lever_kinematics():
    p = get_preset("bending-bent")
    length, theta_0 = p.design.spring.l_s0, p.design.spring.l_s0 / p.design.module.r_0
    arc = dataclasses.replace(p.design.options, kinematics=Kinematics.ARC_TIP)
    small = dataclasses.replace(p.protocol, amplitude=3e-3)  # the arc's tip offset peaks at 7.2 mm
    with pytest.raises(ValueError, match="amplitude must be in"):
        compare(dataclasses.replace(p.design, options=arc), p.protocol)
    res = compare(dataclasses.replace(p.design, options=arc), small).jammed
    y = length * (1 - np.cos(res.bending_angle)) / res.bending_angle
    y0 = length * (1 - math.cos(theta_0)) / theta_0
    np.testing.assert_allclose(y - y0, res.displacement, atol=1e-15)
    lever = dataclasses.replace(p.design.options, kinematics=Kinematics.LEVER)
    res = compare(dataclasses.replace(p.design, options=lever), p.protocol).jammed
    np.testing.assert_allclose(res.bending_angle, theta_0 + res.displacement / 0.05, atol=1e-15)


def test_literal_law_leaves_a_residual_force():
    """Eqs. (4), (5), (8) as printed, without the seat: about +1 N left at the end (MODEL.md s.5)."""
    p = get_preset("tension")
    lit = dataclasses.replace(p.design, options=ModelOptions(scale_law=ScaleLaw.LITERAL))
    end = compare(lit, p.protocol).jammed.metrics.end_force_N
    d = derive(p.design)
    # the cone return limit at rest, K f_t (cos a - mu_s sin a)/(sin a + mu_s cos a); the last
    # slipping step moves at a small but non-zero speed, hence the 1e-4
    a, mu = p.design.scales.alpha, p.design.friction.mu_s
    expected = d.lever * 10.0 * (math.cos(a) - mu * math.sin(a)) / (math.sin(a) + mu * math.cos(a))
    assert end == pytest.approx(expected, rel=1e-4)
    assert 0.8 < end < 1.2
    assert compare(p.design, p.protocol).jammed.metrics.end_force_N == pytest.approx(0, abs=1e-9)


def test_cone_return_is_wider_than_backlash():
    p = get_preset("tension")
    cone = dataclasses.replace(p.design, options=ModelOptions(return_limit=ReturnLimit.CONE))
    e_cone = compare(cone, p.protocol).jammed.metrics.loop_energy_J
    e_back = compare(p.design, p.protocol).jammed.metrics.loop_energy_J
    assert e_cone > e_back > 0


def test_every_option_value_runs_finite():
    for name, enum in ModelOptions.names().items():
        for member in enum:
            for preset in ("tension", "bending-straight"):
                p = get_preset(preset)
                opts = dataclasses.replace(p.design.options, **{name: member})
                cmp = compare(dataclasses.replace(p.design, options=opts),
                              with_steps(p.protocol, 400))
                for r in (cmp.jammed, cmp.unjammed):
                    assert all_finite(r.force, r.slip_indicator, r.bending_angle), (name, member)


def test_stribeck_curve_has_its_gaussian_shape():
    """Eq. (6): at v = v_0 the drop from mu_s to mu_c has fallen to e^-1, at 2 v_0 to e^-4."""
    from scalejam_core.friction import stribeck as _stribeck

    mu_s, mu_c, v_0 = 0.05, 0.01, 2e-4
    drop = mu_s - mu_c
    assert _stribeck(0.0, mu_s, mu_c, v_0, 0.0) == mu_s
    assert _stribeck(v_0, mu_s, mu_c, v_0, 0.0) == pytest.approx(mu_c + drop / math.e, rel=1e-15)
    assert _stribeck(2 * v_0, mu_s, mu_c, v_0, 0.0) == pytest.approx(mu_c + drop * math.exp(-4),
                                                                      rel=1e-15)
    assert _stribeck(50 * v_0, mu_s, mu_c, v_0, 0.0) == pytest.approx(mu_c, rel=1e-15)
    # the viscous term adds sigma_s |v|, and a magnitude below zero is floored at 0
    assert _stribeck(v_0, mu_s, mu_c, v_0, 30.0) == pytest.approx(
        mu_c + drop / math.e + 30.0 * v_0, rel=1e-15)
    assert _stribeck(1.0, mu_s, mu_c, v_0, -1.0) == 0.0


@pytest.mark.parametrize("speed_over_v0", [0.0, 1.0, 2.0])
def test_plateau_at_constant_slip_speed_follows_the_stribeck_curve(speed_over_v0):
    """A tension stroke at constant rate: past the break the scales carry K f_t f_j(C(v))/f_t with
    v = 2 r_eff (dl/dt)/(n_c d_s) (Eq. 1), so at v = v_0 the friction coefficient is
    mu_c + (mu_s - mu_c)/e."""
    from scalejam_core import SampledProtocol

    p = get_preset("tension")
    design = p.design.replace(sigma_s=0.0)
    d = derive(design)
    fr, a, f_t = design.friction, design.scales.alpha, design.load.f_t
    v_scale = 2 * d.r_eff / (design.spring.n_c * design.spring.d_s)
    rate = speed_over_v0 * fr.v_0 / v_scale if speed_over_v0 else 1e-4
    t = np.linspace(0.0, 0.015 / rate, 3001)
    res = simulate(design, SampledProtocol(times=t, displacements=rate * t))
    c = fr.mu_c + (fr.mu_s - fr.mu_c) * math.exp(-speed_over_v0**2) if speed_over_v0 else None
    if c is None:  # a slow stroke: essentially the static coefficient
        c = fr.mu_c + (fr.mu_s - fr.mu_c) * math.exp(-((v_scale * rate / fr.v_0) ** 2))
    plateau = d.lever * f_t * (math.cos(a) + c * math.sin(a)) / (math.sin(a) - c * math.cos(a))
    after = res.slipping
    assert after[-1] and after.sum() > 1000
    np.testing.assert_allclose(res.force_scales[after], plateau, rtol=1e-12)


def _arc_path_speed(theta: float, length: float) -> float:
    """|dP/dtheta| of the tip P = (l/theta)(1 - cos theta, sin theta) of a constant-curvature arc."""
    px = length * (theta * math.sin(theta) - (1 - math.cos(theta))) / theta**2
    py = length * (theta * math.cos(theta) - math.sin(theta)) / theta**2
    return math.hypot(px, py)


def test_arc_tip_path_kinematics_measure_the_tip_path():
    """kinematics=arc-tip-path: x_e is the length of the path the arc's tip travels, so
    x_e(theta) = int_theta_0^theta |dP/dtheta| dtheta (quadrature of the plain derivative)."""
    import scipy.integrate

    p = get_preset("bending-bent")
    length = p.design.spring.l_s0
    opts = dataclasses.replace(p.design.options, kinematics=Kinematics.ARC_TIP_PATH)
    res = compare(dataclasses.replace(p.design, options=opts), p.protocol).jammed
    theta = res.bending_angle
    for n in range(0, theta.size, 97):
        path = scipy.integrate.quad(_arc_path_speed, theta[0], theta[n], args=(length,),
                                    epsabs=0, epsrel=1e-13)[0]
        assert path == pytest.approx(res.displacement[n], rel=1e-10, abs=1e-15)
    # a small bend moves the tip along the arc's chord direction at half the arc speed: l/2
    assert _arc_path_speed(1e-3, length) == pytest.approx(length / 2, rel=1e-6)
    # the work-conjugate arm is the path speed: the spring force is k (theta - theta_0)/|P'|
    d = derive(p.design)
    speed = np.array([_arc_path_speed(t, length) for t in theta])
    np.testing.assert_allclose(res.force_spring, d.k_spring * (theta - theta[0]) / speed,
                               rtol=1e-9, atol=1e-15)


def test_arc_tip_and_arc_tip_path_differ_as_documented():
    """docs/model.md: straight bending, jammed, peaks 1.400 N (arc-tip) and 1.181 N (path)."""
    p = get_preset("bending-straight")
    peaks = {}
    for kin in (Kinematics.ARC_TIP, Kinematics.ARC_TIP_PATH):
        opts = dataclasses.replace(p.design.options, kinematics=kin)
        peaks[kin] = compare(dataclasses.replace(p.design, options=opts),
                             p.protocol).jammed.metrics.peak_force_N
    assert peaks[Kinematics.ARC_TIP] == pytest.approx(1.400, abs=5e-4)
    assert peaks[Kinematics.ARC_TIP_PATH] == pytest.approx(1.181, abs=5e-4)
