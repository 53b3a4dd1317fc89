"""Invariants of the simulated cycles: closure, dissipation, linearity, monotonicity,
convergence and mirror symmetry."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import all_finite, with_steps

from scalejam_core import SinusoidProtocol, compare, derive, get_preset, simulate
from scalejam_core.options import READINGS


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


def test_parts_add_up_to_the_force(preset_name):
    p = get_preset(preset_name)
    res = compare(p.design, p.protocol).jammed
    np.testing.assert_allclose(res.force, res.force_spring + res.force_scales + res.force_module,
                               rtol=1e-14, atol=1e-15)


def test_jit_matches_the_interpreted_loop():
    """The compiled kernel and the same source run as Python agree to round-off."""
    from scalejam_core import _kernel as K
    from scalejam_core.loadcases import _kinematics_of, pack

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
