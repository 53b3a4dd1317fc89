"""Invariants of the simulated cycles: closure, dissipation, linearity, monotonicity,
convergence and mirror symmetry."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import all_finite, with_steps

from scalejam_core import SampledProtocol, SinusoidProtocol, compare, derive, get_preset, simulate
from scalejam_core.options import READINGS, ForceArm, Kinematics


@pytest.mark.parametrize("reading", READINGS)
def test_every_cycle_of_every_preset_closes(preset_name, reading):
    p = get_preset(preset_name, reading)
    proto = dataclasses.replace(p.protocol, cycles=3)
    cmp = compare(p.design, proto)
    for res in (cmp.jammed, cmp.unjammed):
        ends = res.force[:: proto.steps_per_cycle]  # the start and the end of each cycle
        assert ends.size == 4
        np.testing.assert_allclose(ends, res.force[0], rtol=0, atol=1e-6)
        assert all_finite(res.force, res.force_scales, res.slip_indicator, res.bending_angle)


@pytest.mark.parametrize("reading", READINGS)
def test_loop_energy_is_not_negative(preset_name, reading):
    p = get_preset(preset_name, reading)
    cmp = compare(p.design, p.protocol)
    for res in (cmp.jammed, cmp.unjammed):
        m = res.metrics
        # round-off bound: the trapezoid sum of F dx is exact to ~1e-15 of peak force x stroke
        floor = -1e-12 * abs(m.peak_force_N * m.peak_displacement_m)
        assert m.loop_energy_J >= floor
    assert cmp.jammed.metrics.loop_energy_J > 0.0


def test_unjammed_tension_is_exactly_the_linear_spring():
    p = get_preset("tension")
    res = compare(p.design, p.protocol).unjammed
    k_s = derive(p.design).k_s
    np.testing.assert_array_equal(res.force_scales, 0.0)
    np.testing.assert_array_equal(res.slider_offset, res.displacement)  # s follows q (MODEL.md s.5)
    np.testing.assert_allclose(res.force, k_s * res.displacement, rtol=1e-15, atol=0)
    assert res.metrics.break_force_N is None
    assert res.metrics.elastic_stiffness_N_per_m == pytest.approx(k_s, rel=1e-12)


@pytest.mark.parametrize("name", ["tension", "bending-straight", "bending-bent"])
def test_jammed_peak_force_grows_with_wire_tension(name):
    p = get_preset(name)
    proto = with_steps(p.protocol, 500)
    runs = [simulate(p.design, proto, wire_tension=f).metrics
            for f in np.linspace(0.0, 3.0 * p.design.load.f_t, 13)]
    peaks = np.array([m.peak_force_N for m in runs])
    broke = np.array([m.break_force_N is not None for m in runs])
    # Never decreasing; strictly increasing while the scales still break before the peak (once
    # they stay stuck the whole cycle, the elastic chain caps the force).
    assert np.all(np.diff(peaks) >= -1e-12 * peaks[1:]), peaks
    assert np.all(np.diff(peaks)[broke[1:]] > 0.0), peaks
    assert broke[1:4].all()  # the Table 1 tension and below do break


@pytest.mark.parametrize("reading", READINGS)
def test_peak_and_loop_energy_converge_with_steps(preset_name, reading):
    p = get_preset(preset_name, reading)
    coarse = compare(p.design, with_steps(p.protocol, 2000))
    fine = compare(p.design, with_steps(p.protocol, 20000))
    for c, f in ((coarse.jammed, fine.jammed), (coarse.unjammed, fine.unjammed)):
        assert c.metrics.peak_force_N == pytest.approx(f.metrics.peak_force_N, rel=0.005)
        assert c.metrics.loop_energy_J == pytest.approx(f.metrics.loop_energy_J, rel=0.005,
                                                        abs=1e-12)


def _straight(design):
    return design.replace(r_0=math.inf)


@pytest.mark.parametrize("case", ["tension", "bending-straight"])
def test_mirror_symmetry(case):
    p = get_preset(case)
    design = p.design if case == "tension" else _straight(p.design)
    pos = compare(design, p.protocol)
    neg = compare(design, dataclasses.replace(p.protocol, amplitude=-p.protocol.amplitude))
    for a, b in ((pos.jammed, neg.jammed), (pos.unjammed, neg.unjammed)):
        scale = np.abs(a.force).max()
        np.testing.assert_allclose(b.force, -a.force, rtol=0, atol=1e-12 * scale)
        assert b.metrics.loop_energy_J == pytest.approx(a.metrics.loop_energy_J, rel=1e-9)
        assert b.metrics.peak_force_N == pytest.approx(-a.metrics.peak_force_N, rel=1e-12)


def _tip_rate(theta: np.ndarray, kin: Kinematics, length: float, r_e: float) -> np.ndarray:
    """dx_e/dtheta of each kinematics, differentiated by hand (theta away from 0)."""
    if kin is Kinematics.PAPER:
        return length * np.sin(theta) / theta  # Eq. (10): r sin theta, r = l/theta
    if kin is Kinematics.ARC_TIP:  # d/dtheta of l (1 - cos theta)/theta
        return length * (theta * np.sin(theta) - (1 - np.cos(theta))) / theta**2
    if kin is Kinematics.LEVER:
        return np.full_like(theta, r_e)
    # path length: |d/dtheta (l/theta)(1 - cos theta, sin theta)|
    px = (theta * np.sin(theta) - (1 - np.cos(theta))) / theta**2
    py = (theta * np.cos(theta) - np.sin(theta)) / theta**2
    return length * np.hypot(px, py)


@pytest.mark.parametrize("arm", list(ForceArm))
@pytest.mark.parametrize("kin", list(Kinematics))
def test_each_part_of_the_bending_force_from_its_own_equation(kin, arm):
    """Spring (Eq. 17), module (Eq. 20) and scales (Eq. 16 over the arm of Eq. 18), each against
    the equation written out here from the angle, the protocol and the slider offset."""
    p = get_preset("bending-bent")
    proto = dataclasses.replace(p.protocol, amplitude=2e-3)  # inside every kinematics' domain
    opts = dataclasses.replace(p.design.options, kinematics=kin, force_arm=arm)
    design = dataclasses.replace(p.design, options=opts)
    res = compare(design, proto).jammed
    d = derive(design)
    length, r_e = design.spring.l_s0, design.module.r_e
    theta, x = res.bending_angle, np.asarray(proto.x)
    rate = _tip_rate(theta, kin, length, r_e)
    arm_inv = {ForceArm.WORK_CONJUGATE: 1 / rate, ForceArm.R: theta / length,
               ForceArm.R_E: np.full_like(theta, 1 / r_e)}[arm]
    theta_dot = np.asarray(proto.xdot) / rate
    q = theta - d.theta_0
    scale = np.abs(res.force).max()
    tol = dict(rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(res.force_spring, d.k_spring * q * arm_inv, **tol)
    sigma_b = abs(design.module.sigma_B)
    np.testing.assert_allclose(res.force_module, design.module.k_B * x + sigma_b * theta_dot
                               * arm_inv, **tol)
    # the element's force is its elastic rate times (q - s), s the slider's offset
    np.testing.assert_allclose(res.force_scales, d.k_element * (q - res.slider_offset) * arm_inv,
                               **tol)
    np.testing.assert_allclose(res.force, res.force_spring + res.force_scales + res.force_module,
                               rtol=1e-14, atol=1e-15)


def test_tension_parts_from_their_own_equations():
    p = get_preset("tension")
    res = compare(p.design, p.protocol).jammed
    d = derive(p.design)
    x = np.asarray(p.protocol.x)
    np.testing.assert_allclose(res.force_spring, d.k_s * x, rtol=1e-14, atol=0)  # Eq. (9)
    np.testing.assert_array_equal(res.force_module, 0.0)
    np.testing.assert_allclose(res.force_scales, d.k_sc * (x - res.slider_offset), rtol=0,
                               atol=1e-12)


def _sampled(x: np.ndarray, period: float) -> SampledProtocol:
    return SampledProtocol(times=np.linspace(0.0, period, x.size), displacements=x)


@pytest.mark.parametrize("reading", READINGS)
def test_secant_stiffness_is_the_chord_to_the_peak(preset_name, reading):
    """(peak force - start force) / (peak displacement - start displacement), read off the curve,
    also for a history that starts away from zero."""
    p = get_preset(preset_name, reading)
    protocols = [p.protocol]
    x = np.asarray(p.protocol.x)
    protocols.append(_sampled(0.3 * x.max() + 0.7 * x[:1501], p.protocol.period))
    for proto in protocols:
        cmp = compare(p.design, proto)
        for run in (cmp.jammed, cmp.unjammed):
            f, xs = run.force, run.displacement
            i = int(np.argmax(np.abs(f)))
            want = (f[i] - f[0]) / (xs[i] - xs[0])
            assert run.metrics.secant_stiffness_N_per_m == pytest.approx(want, rel=1e-12)
            assert run.metrics.peak_force_N == f[i]
            assert run.metrics.start_force_N == f[0]


def test_jit_matches_the_interpreted_loop():
    """The compiled kernel and the same source run as Python agree to round-off."""
    from scalejam_core import _kernel as K
    from scalejam_core._engine import kinematics_of as _kinematics_of
    from scalejam_core.loadcases import pack

    for name in ("tension", "bending-bent"):
        p = get_preset(name)
        proto = SinusoidProtocol(amplitude=p.protocol.amplitude, steps_per_cycle=64)
        coef, _ = pack(p.design)
        theta, rate = _kinematics_of(coef, proto)
        outs = []
        for fn in (K.run_design, K.run_design.py_func):
            n = proto.n_samples
            bufs = [np.empty((2, n)), np.empty((2, n), dtype=np.int8), np.empty((2, n)),
                    np.empty((2, n)), np.empty(n), np.empty(n), np.empty((2, K.N_METRICS))]
            fn(coef, np.array([p.design.load.f_t, 0.0]), proto.x, proto.xdot, theta, rate,
               proto.turn_index, True, *bufs)
            outs.append(bufs)
        for a, b in zip(*outs, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
