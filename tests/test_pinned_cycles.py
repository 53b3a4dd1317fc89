"""Pinned cycle values for every preset under both readings, each beside its derivation.

Each figure in ``PINNED`` was computed by ``closed_forms.py`` (the cycle written out from
MODEL.md with NumPy/SciPy, no call into the model's code path) and rounded to 6 significant
digits. Three checks stand on it:

1. the closed form reproduces the pinned figure (so the pin is the derivation's, not a paste);
2. the model reproduces the pinned figure, and its whole force history equals the closed form's;
3. hand calculations (below, per quantity) give the same figures to the accuracy stated, so a
   reader can check the closed form itself: elastic branch (k_s + k_sc)x; the static limit
   K f_t f_j(mu_s)/f_t at the break; the Eq. (16) plateau at the break's slip speed; the peak
   at the turn, where the slip speed is zero; the Jenkins loop 2 f_Cb (stroke - U_s/k_e); and
   the module's viscous loss |sigma_B| integral of (dtheta/dt)^2 dt.

Table 1 (tension): w 1.2 mm, h 0.2 mm, d_s 38.2 mm, n_c 3, G_s 23.8 GPa, G_sc 1.33 GPa,
r_o 2.35 mm, r_i 0.8 mm, alpha 50 deg, mu_s 0.03, mu_c 0.01, v_0 1e-4 m/s, sigma_s -2e-3 s/m,
f_t 10 N, a = 10 mm, t_f = 120 s, 2,000 steps. As published:
  r_eff = 0.8 + (2.35^2 + 0.8^2)/4 = 2.340625 mm; K = 2 r_eff/d_s = 0.1225458
  j_s = w h (w^2 + h^2)/3 = 0.1184 mm^4 -> k_s = 4 G_s j_s/(n_c pi d_s^3) = 21.45495 N/m
  j_sc = pi (r_o^4 - r_i^4)/4 = 23.63078 mm^4 -> k_sc = 239.2982 N/m
  g(mu_s) = (cos 50 + 0.03 sin 50)/(sin 50 - 0.03 cos 50) = 0.665769/0.746761 = 0.891538
  U_s = K f_t g(mu_s) = 1.092548 N; x_b = U_s/k_sc = 4.5656 mm
Bending (Table 1, bending rows): n_c 5, l_s0 35 mm, G_sc and E_sc x 0.15, f_t 1.5 N, k_B 33.8
N/m, |sigma_B| 0.02, r_0 1000 mm (a = 7.5 mm) or 30 mm (a = 5 mm):
  k_t(j_s,G_s) = 2 G_s j_s/(n_c pi d_s) = 9.39237e-3, k_b(I_s,E_s) = 1.61855e-4,
  Eq. 17 = k_t + 2 k_b = 9.71608e-3 N m/rad; k_e = k_t(j_sc, 0.15 G_sc) = 1.571371e-2 N m/rad;
  K = r_eff; U_s = r_eff f_t g(mu_s) = 3.13011e-3 N m; q_b = U_s/k_e = 0.199196 rad.
"""

from __future__ import annotations

import math

import closed_forms as cf
import numpy as np
import pytest
import scipy.integrate

from scalejam_core import compare, get_preset
from scalejam_core.options import READINGS

KEYS = ("peak", "break_f", "break_x", "k_el", "k_pl", "k_sec", "loop")
FIELD = {"peak": "peak_force_N", "break_f": "break_force_N", "break_x": "break_displacement_m",
         "k_el": "elastic_stiffness_N_per_m", "k_pl": "plastic_stiffness_N_per_m",
         "k_sec": "secant_stiffness_N_per_m", "loop": "loop_energy_J"}

# (preset, reading, run): peak [N], break force [N] and displacement [m], elastic, plastic and
# secant stiffness [N/m], loop energy [J]. From closed_forms.py, 6 significant digits.
PINNED = {
    ("tension", "as-published", "jammed"): (
        1.52165, 1.18960, 4.58879e-3, 260.753, 21.5737, 76.0823, 3.78432e-4),
    ("tension", "as-published", "unjammed"): (
        0.429099, None, None, 21.4549, None, 21.4549, 0.0),
    ("bending-straight", "as-published", "jammed"): (
        0.724971, 0.387626, 6.95855e-3, 55.6311, 42.0792, 48.3372, 1.71455e-4),
    ("bending-straight", "as-published", "unjammed"): (
        0.632170, None, None, 42.1296, None, 42.1498, 1.54910e-4),
    ("bending-bent", "as-published", "jammed"): (
        0.651809, 0.387434, 5.25122e-3, 72.9788, 56.2924, 65.2004, 1.45114e-4),
    ("bending-bent", "as-published", "unjammed"): (
        0.511771, None, None, 51.1591, None, 51.1924, 1.31032e-4),
    ("antagonistic", "as-published", "jammed"): (
        2.30299, 2.23745, 9.66602e-3, 230.548, 197.124, 230.319, 2.64112e-4),
    ("antagonistic", "as-published", "unjammed"): (
        2.03279, None, None, 203.408, None, 203.297, 2.62063e-4),
    ("tension", "physics-corrected", "jammed"): (
        0.804887, 0.795141, 1.67659e-3, 479.115, 0.541266, 40.2443, 3.26891e-4),
    ("tension", "physics-corrected", "unjammed"): (
        0.0103796, None, None, 0.518982, None, 0.518982, 0.0),
    ("bending-straight", "physics-corrected", "jammed"): (
        0.575795, 0.155990, 2.54016e-3, 61.3710, 33.7525, 38.3940, 1.73389e-4),
    ("bending-straight", "physics-corrected", "unjammed"): (
        0.508311, None, None, 33.8946, None, 33.8941, 1.54910e-4),
    ("bending-bent", "physics-corrected", "jammed"): (
        0.441831, 0.157965, 1.97284e-3, 79.7477, 35.5630, 44.2184, 1.47725e-4),
    ("bending-bent", "physics-corrected", "unjammed"): (
        0.340011, None, None, 34.1163, None, 34.0346, 1.31032e-4),
    ("antagonistic", "physics-corrected", "jammed"): (
        2.05741, 0.880841, 3.74134e-3, 234.652, 188.448, 205.766, 2.87648e-4),
    ("antagonistic", "physics-corrected", "unjammed"): (
        1.86092, None, None, 186.365, None, 186.115, 2.62063e-4),
}
REL = 1e-5  # the pins carry 6 significant digits
# A loop of zero area is round-off either way: |F| x stroke x 1e-12 is far below any pin.
LOOP_ABS = 1e-15

CASES = sorted({(name, reading) for name, reading, _ in PINNED})


def _close(got, want, what):
    if want is None:
        assert got is None, f"{what}: expected none, got {got}"
        return
    assert got is not None, f"{what}: expected {want}, got none"
    assert got == pytest.approx(want, rel=REL, abs=LOOP_ABS if what.endswith("loop") else 0)


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name, reading in CASES:
        p = get_preset(name, reading)
        out[name, reading] = (p, compare(p.design, p.protocol))
    return out


@pytest.mark.parametrize(("name", "reading"), CASES)
def test_the_closed_form_gives_the_pinned_figures(name, reading):
    p = get_preset(name, reading)
    for run, jammed in (("jammed", True), ("unjammed", False)):
        got = cf.metrics(cf.one_cycle(p.design, p.protocol, jammed), p.protocol.x)
        for key, want in zip(KEYS, PINNED[name, reading, run], strict=True):
            _close(got[key], want, f"closed form {name} {reading} {run} {key}")


@pytest.mark.parametrize(("name", "reading"), CASES)
def test_the_model_gives_the_pinned_figures(runs, name, reading):
    _, cmp = runs[name, reading]
    for run in ("jammed", "unjammed"):
        m = getattr(cmp, run).metrics
        for key, want in zip(KEYS, PINNED[name, reading, run], strict=True):
            _close(getattr(m, FIELD[key]), want, f"model {name} {reading} {run} {key}")


@pytest.mark.parametrize(("name", "reading"), CASES)
def test_the_whole_cycle_equals_the_closed_form(runs, name, reading):
    """Every sample of the force, and each of its parts, against the closed form."""
    p, cmp = runs[name, reading]
    for run, jammed in ((cmp.jammed, True), (cmp.unjammed, False)):
        ref = cf.one_cycle(p.design, p.protocol, jammed)
        scale = np.abs(ref.force).max()
        tol = dict(rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(run.force, ref.force, **tol)
        np.testing.assert_allclose(run.force_spring, ref.spring, **tol)
        np.testing.assert_allclose(run.force_module, ref.module, **tol)
        np.testing.assert_allclose(run.force_scales, ref.scale * ref.arm_inv, **tol)
        if ref.break_index is not None:
            # the first sample that slips is the closed form's break, not one before or after
            assert run.metrics.break_displacement_m == run.displacement[ref.break_index]
            assert not run.slipping[: ref.break_index].any()
            assert run.slipping[ref.break_index]


# --- hand calculations ----------------------------------------------------------------------

def _g(c, alpha):
    return (math.cos(alpha) + c * math.sin(alpha)) / (math.sin(alpha) - c * math.cos(alpha))


@pytest.mark.parametrize("reading", READINGS)
def test_tension_by_hand(runs, reading):
    p, cmp = runs["tension", reading]
    m, mu = cmp.jammed.metrics, cmp.unjammed.metrics
    c = cf.constants(p.design)
    fr, a, f_t = p.design.friction, p.design.scales.alpha, 10.0
    stroke = 2 * p.protocol.amplitude
    x = np.asarray(p.protocol.x)
    u_s = c.K * f_t * _g(fr.mu_s, a)  # static limit
    if reading == "as-published":
        assert (c.k_spring, c.k_e, c.K) == pytest.approx((21.45495, 239.2982, 0.1225458), rel=1e-6)
        assert u_s == pytest.approx(1.092548, rel=1e-6)
    # elastic branch: spring and stuck chain in parallel, exactly linear
    assert m.elastic_stiffness_N_per_m == pytest.approx(c.k_spring + c.k_e, rel=1e-9)
    assert mu.elastic_stiffness_N_per_m == pytest.approx(c.k_spring, rel=1e-12)
    # break: the first sample past x_b = U_s/k_sc, on the kinetic plateau at its slip speed
    b = int(np.flatnonzero(c.k_e * x > u_s)[0])
    assert m.break_displacement_m == x[b] and x[b - 1] <= u_s / c.k_e < x[b]
    v_b = c.v_scale * p.protocol.xdot[b]
    plateau = c.K * f_t * _g(cf.stribeck(v_b, fr.mu_s, fr.mu_c, fr.v_0, fr.sigma_s), a)
    assert m.break_force_N == pytest.approx(c.k_spring * x[b] + plateau, rel=1e-12)
    assert plateau < u_s  # the Stribeck drop: kinetic below static
    # peak at the turn, where the slip speed is zero: spring plus the static limit (the last
    # step moves at 1.6e-6 m/s, which lowers C by 3e-7 of itself)
    assert m.peak_force_N == pytest.approx(c.k_spring * stroke + u_s, rel=1e-6)
    assert m.peak_displacement_m == pytest.approx(stroke, rel=1e-12)
    assert m.secant_stiffness_N_per_m == pytest.approx((c.k_spring * stroke + u_s) / stroke,
                                                       rel=1e-6)
    # loop: a Jenkins element whose return limit is 2 f_Cb below its ride-up limit dissipates
    # 2 f_Cb over the slider's travel, stroke - U_s/k_e (Stribeck terms: below 0.1%)
    f_cb = c.K * f_t * fr.mu_c
    assert m.loop_energy_J == pytest.approx(2 * f_cb * (stroke - u_s / c.k_e), rel=1e-3)
    assert mu.loop_energy_J == pytest.approx(0.0, abs=1e-15)  # the bare spring is conservative


@pytest.mark.parametrize("reading", READINGS)
@pytest.mark.parametrize("name", ["bending-straight", "bending-bent"])
def test_bending_by_hand(runs, name, reading):
    p, cmp = runs[name, reading]
    m, mu = cmp.jammed.metrics, cmp.unjammed.metrics
    c = cf.constants(p.design)
    fr, a, f_t, length = p.design.friction, p.design.scales.alpha, 1.5, 0.035
    if reading == "as-published":
        assert (c.k_spring, c.k_e) == pytest.approx((9.716084e-3, 1.571371e-2), rel=1e-6)
    stroke = 2 * p.protocol.amplitude
    theta_top = cf.paper_angle([stroke], length, c.theta_0)[0]
    rate_top = length * math.sin(theta_top) / theta_top  # dx_e/dtheta = r sin theta
    u_s = c.K * f_t * _g(fr.mu_s, a)
    # at the turn (no speed, so no viscous and no Stribeck term): the torques over the arm
    turn = p.protocol.steps_per_cycle // 2
    at_turn = (c.k_spring * (theta_top - c.theta_0) + u_s) / rate_top + 33.8 * stroke
    assert cmp.jammed.force[turn] == pytest.approx(at_turn, rel=1e-6)
    unjammed_turn = c.k_spring * (theta_top - c.theta_0) / rate_top + 33.8 * stroke
    assert cmp.unjammed.force[turn] == pytest.approx(unjammed_turn, rel=1e-12)
    # the peak comes a few samples earlier, lifted by the viscous term |sigma_B| qdot / arm,
    # which is at most |sigma_B| (2 pi a / t_f) / rate^2 on the branch (rate = dx_e/dtheta >=
    # its value at the turn)
    viscous_max = 0.02 * (2 * math.pi * p.protocol.amplitude / p.protocol.period) / rate_top**2
    for run, ref in ((m, at_turn), (mu, unjammed_turn)):
        assert ref <= run.peak_force_N <= ref + viscous_max
        assert 0.99 * stroke < run.peak_displacement_m <= stroke
    # break: where the stuck chain's torque k_e (theta - theta_0) first exceeds U_s
    theta_b = cf.paper_angle([m.break_displacement_m], length, c.theta_0)[0]
    assert c.k_e * (theta_b - c.theta_0) > u_s
    # unjammed loop: only the module's viscosity dissipates, |sigma_B| int (dtheta/dt)^2 dt
    amp, t_f = p.protocol.amplitude, p.protocol.period

    def theta_dot_sq(t):
        xe = amp * (1 - math.cos(2 * math.pi * t / t_f))
        th = cf.paper_angle([xe], length, c.theta_0)[0]
        return (amp * 2 * math.pi / t_f * math.sin(2 * math.pi * t / t_f)
                / (length * math.sin(th) / th)) ** 2

    viscous = 0.02 * scipy.integrate.quad(theta_dot_sq, 0, t_f, limit=200, epsabs=0,
                                          epsrel=1e-10)[0]
    assert mu.loop_energy_J == pytest.approx(viscous, rel=1e-5)  # trapezoid error ~1/N^2
    # jammed loop = the same viscous loss + the scales' Jenkins loop 2 tau_Cb (q_top - U_s/k_e)
    tau_cb = c.K * f_t * fr.mu_c
    jenkins = 2 * tau_cb * (theta_top - c.theta_0 - u_s / c.k_e)
    assert m.loop_energy_J - mu.loop_energy_J == pytest.approx(jenkins, rel=0.02)


def test_antagonistic_by_hand(runs):
    # MODEL.md section 7 at p = p_max: k_B (1 + a_k) = 33.8 x 5.5, |sigma_B| (1 + a_s) = 0.04,
    # f_t,eff = 1.5 + 1.394 N jammed; jammed-only coupling leaves the unjammed wire at 0 N.
    p, cmp = runs["antagonistic", "as-published"]
    assert cmp.jammed.metrics.wire_tension_N == pytest.approx(1.5 + 1.394, rel=1e-12)
    assert cmp.unjammed.metrics.wire_tension_N == 0.0
    bent = cf.one_cycle(get_preset("bending-bent").design, p.protocol, jammed=False)
    # the unjammed pressurized module: 5.5 k_B on the displacement, twice the viscous term
    ref = bent.spring + 5.5 * 33.8 * np.asarray(p.protocol.x) + 2 * (bent.module - 33.8 * np.asarray(p.protocol.x))
    np.testing.assert_allclose(cmp.unjammed.force, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("option", [
    {"coulomb_base": "as-printed"}, {"slip_speed": "per-contact"}, {"return_limit": "cone"}])
@pytest.mark.parametrize("name", ["tension", "bending-bent"])
def test_friction_options_follow_their_closed_form(name, option):
    """The friction readings change the closed form where MODEL.md says: f_Cb halved in tension
    (as printed: r_eff f_t mu_c / d_s; bending has no such reading), the slip speed per contact
    (/ 12 scales per turn), the cone return limit K f_t f_j(-|C|)/f_t; each against the whole
    closed-form cycle."""
    import dataclasses

    from scalejam_core import ModelOptions

    p = get_preset(name)
    design = dataclasses.replace(p.design, options=ModelOptions.parse(p.design.options, **option))
    base = compare(p.design, p.protocol).jammed
    res = compare(design, p.protocol).jammed
    ref = cf.one_cycle(design, p.protocol)
    scale = np.abs(ref.force).max()
    np.testing.assert_allclose(res.force, ref.force, rtol=0, atol=1e-12 * scale)
    changed = not (option == {"coulomb_base": "as-printed"} and name != "tension")
    assert (np.abs(res.force - base.force).max() > 1e-6 * scale) == changed


@pytest.mark.parametrize("name", ["tension", "bending-bent"])
def test_stribeck_velocity_in_mm_per_s_is_a_unit(name):
    """v_0 = 0.1 read in mm/s is v_0 = 1e-4 m/s: the same cycle, bit for bit or nearly."""
    import dataclasses

    from scalejam_core import ModelOptions

    p = get_preset(name)
    mm = dataclasses.replace(p.design.replace(v_0=0.1), options=ModelOptions.parse(
        p.design.options, stribeck_velocity_unit="mm/s"))
    a = compare(p.design, p.protocol).jammed.force
    b = compare(mm, p.protocol).jammed.force
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-15)
    slow = compare(p.design.replace(v_0=0.1), p.protocol).jammed.force  # 0.1 m/s: no drop
    assert np.abs(slow - a).max() > 1e-6 * np.abs(a).max()
