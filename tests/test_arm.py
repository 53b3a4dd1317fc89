"""The arm of modules (MODEL.md section 12): its limits, invariants, refusals and pinned values.

Independent references, written out here in plain numpy/scipy and not taken from the kernel:
the single-module bending run (``simulate``), the series Kelvin-Voigt closed form, and a
continuous-time reference of the elastic arm (an ODE integrated by DOP853, below).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import sici

from scalejam_core import SinusoidProtocol, derive, get_preset, simulate
from scalejam_core._special import sine_integral
from scalejam_core.arm import (
    Arm,
    ArmModule,
    ArmRunError,
    compare_patterns,
    default_protocol,
    run_arm,
    run_arm_auto,
)
from scalejam_core.cli import main
from scalejam_core.options import ModelOptions

L = 0.035  # the bending row's l_s0 [m]
K_B, C = 33.8, 0.02  # Table 1: k_B [N/m], |sigma_B| [N m s/rad]


def _bending() -> tuple[float, float]:
    """(k_spring, k_e) of the bending preset [N m/rad]: Eq. (17) and k_t(j_sc, G_sc)."""
    d = derive(get_preset("bending-straight").design)
    return d.k_spring, d.k_t_sc


def _work(r) -> float:
    return abs(r.metrics.peak_force_N) * float(np.ptp(r.displacement))


# --- N = 1 is the single module --------------------------------------------------------------


@pytest.mark.parametrize("preset", ["bending-straight", "bending-bent"])
@pytest.mark.parametrize("f_t", [1.5, 0.0])
def test_one_module_is_the_single_module_bending_run(preset, f_t):
    p = get_preset(preset)
    proto = SinusoidProtocol(amplitude=p.protocol.amplitude, steps_per_cycle=20_000)
    single = simulate(p.design, proto, wire_tension=f_t).metrics
    arm = Arm((ArmModule(f_t=f_t, r_0=p.design.module.r_0, length=p.design.spring.l_s0),))
    got = run_arm(arm, proto).metrics
    assert got.peak_force_N == pytest.approx(single.peak_force_N, rel=1e-4)
    assert got.loop_energy_J == pytest.approx(single.loop_energy_J, rel=1e-4)
    assert (got.break_force_N is None) == (single.break_force_N is None)
    if single.break_force_N is not None:  # capped at the static limit: below 0.1% apart
        assert got.break_force_N == pytest.approx(single.break_force_N, rel=1e-3)


# --- identical unjammed modules: Kelvin-Voigt in series --------------------------------------


@pytest.mark.parametrize("n", [2, 3])
def test_identical_unjammed_modules_are_kelvin_voigt_in_series(n):
    """Straight modules (r_0 = inf), J frozen at theta_0 = 0: J_i = sum_(k>=i) l_k (the tip's
    height above module i's base), each module k = k_spring + k_B l^2 (X'(0) = l) and c, so
    F = (k x + c dx/dt) / D with D = sum J_i^2: loop energy pi c a^2 omega / D, stiffness k/D.
    The amplitude is small so that k_B X X' is linear to 1e-7 (X X' = l^2 q (1 - q^2/2 ...))."""
    k_spring, _ = _bending()
    a, period = 5e-5, 120.0
    proto = SinusoidProtocol(amplitude=a, period=period, steps_per_cycle=20_000)
    arm = Arm.stack(n, jam="none", r_0=math.inf, jacobian="lever")
    r = run_arm(arm, proto)
    big_d = sum((L * (n - i)) ** 2 for i in range(n))
    k = k_spring + K_B * L**2
    omega = 2.0 * math.pi / period
    expected = (k * proto.x + C * proto.xdot) / big_d
    np.testing.assert_allclose(r.force, expected, rtol=0, atol=1e-4 * expected.max())
    assert r.metrics.loop_energy_J == pytest.approx(math.pi * C * a**2 * omega / big_d, rel=1e-5)
    assert r.tip_stiffness_N_per_m == pytest.approx(k / big_d, rel=1e-12)


def test_tip_stiffness_of_a_mixed_arm_is_the_compliances_in_series():
    """1 / sum(J_i^2 / k_i), k_e added for the jammed module before it breaks; a slow, small
    cycle so that damping (c omega / k ~ 1e-6) and slip play no part."""
    k_spring, k_e = _bending()
    proto = SinusoidProtocol(amplitude=1e-4, period=1e5, steps_per_cycle=4000)
    arm = Arm.stack(3, jam=(2,), r_0=math.inf, jacobian="lever")
    r = run_arm(arm, proto)
    j = np.array([3 * L, 2 * L, L])
    k = k_spring + K_B * L**2 + np.array([0.0, k_e, 0.0])
    expected = 1.0 / np.sum(j**2 / k)
    assert r.metrics.break_force_N is None
    assert r.metrics.elastic_stiffness_N_per_m == pytest.approx(expected, rel=1e-4)
    assert r.tip_stiffness_N_per_m == pytest.approx(expected, rel=1e-12)


# --- energy ----------------------------------------------------------------------------------


@pytest.mark.parametrize("tension", [0.3, 1.5])
def test_dissipation_per_module_is_non_negative_and_the_balance_closes(tension):
    """Tip work = sum over modules of friction + damping + the energy left stored (spring,
    module, element); 0.3 N makes every module slip."""
    gaps = []
    for steps in (2000, 20_000):
        arm = Arm.stack(3, jam="all", tension=tension)
        r = run_arm(arm, default_protocol(arm, steps_per_cycle=steps))
        for m in r.modules:
            assert m.damping_energy_J > 0.0
            assert m.friction_energy_J >= -1e-12 * _work(r)
        if tension == 0.3:
            assert all(m.slipped for m in r.modules)
        spent = sum(m.friction_energy_J + m.damping_energy_J + m.stored_energy_J
                    for m in r.modules)
        gaps.append(abs(r.metrics.loop_energy_J - spent) / _work(r))
    assert gaps[0] < 1e-6
    assert gaps[1] < gaps[0] / 10.0  # second order in the step


# --- convergence and drift -------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("jam", ["none", "proximal", "all"])
def test_converges_in_the_step_count(n, jam):
    arm = Arm.stack(n, jam=jam)
    coarse = run_arm(arm, default_protocol(arm, steps_per_cycle=2000)).metrics
    fine = run_arm(arm, default_protocol(arm, steps_per_cycle=20_000)).metrics
    assert coarse.peak_force_N == pytest.approx(fine.peak_force_N, rel=5e-3)
    assert coarse.loop_energy_J == pytest.approx(fine.loop_energy_J, rel=5e-3)
    assert (coarse.break_force_N is None) == (fine.break_force_N is None)


def test_the_configuration_jacobian_drifts_per_cycle_and_the_integrable_ones_do_not():
    """The end-of-cycle force of the default (non-integrable) Jacobian does not vanish with
    the step and grows with each cycle (about 1e-5 of the peak); lever and own-arc leave only
    the O(dt) lag of backward Euler's damping, which shrinks tenfold with ten times the steps."""
    def ends(steps, **kw):
        arm = Arm.stack(3, jam="none", **kw)
        r = run_arm(arm, default_protocol(arm, steps_per_cycle=steps, cycles=2))
        pk = abs(r.metrics.peak_force_N)
        return r.force[steps] / pk, r.force[2 * steps] / pk

    one, two = ends(20_000)
    finer, _ = ends(200_000)
    assert 5e-6 < abs(one) < 2e-5
    assert abs(two) == pytest.approx(2 * abs(one), rel=0.2)
    assert abs(finer) > 0.8 * abs(one)  # not a step-count effect
    for kw in ({"jacobian": "lever"}, {"kinematics": "own-arc"}):
        a, b = ends(20_000, **kw)
        assert abs(a) < 3e-6 and b == pytest.approx(a, rel=1e-2)


# --- pinned values ---------------------------------------------------------------------------


def _chord_jacobian(theta: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """J_i = Y_tip - Y_(i-1): each module's chord, of length l sin(theta/2)/(theta/2), points
    at the heading of its base plus theta/2 from the base axis; J_i sums the rises from i on."""
    heading = np.concatenate(([0.0], np.cumsum(theta)[:-1])) + theta / 2.0
    rise = lengths * np.sinc(theta / (2.0 * np.pi)) * np.cos(heading)
    return np.cumsum(rise[::-1])[::-1]


def _elastic_reference(n: int, jammed: tuple[int, ...], samples: int) -> tuple[float, float]:
    """Peak force and loop energy of the default arm, straight modules (r_0 = 1 m), a = 7.5 mm,
    where no module slips, in continuous time. A stuck jammed module is the spring k_e in
    parallel with Eq. (17)'s, so each module's torque is e_i(theta) + c dtheta_i/dt with
    e_i = k_i q_i + k_B X_i X_i', X_i = l (Si(theta_i) - Si(theta_0)). With tau_i = J_i F and
    sum J_i dtheta_i/dt = dx/dt, F = (dx/dt + sum J_i e_i / c) / sum(J_i^2 / c) and
    dtheta_i/dt = (J_i F - e_i)/c: an ODE, integrated by DOP853 at rtol 1e-12."""
    k_spring, k_e = _bending()
    lengths = np.full(n, L)
    th0 = lengths / 1.0
    k = k_spring + np.array([k_e if i + 1 in jammed else 0.0 for i in range(n)])
    a, period = 7.5e-3, 120.0
    w = 2.0 * np.pi / period

    def elastic(th):
        x_mod = lengths * (sici(th)[0] - sici(th0)[0])
        return k * (th - th0) + K_B * x_mod * lengths * np.sin(th) / th

    def force(t, th):
        j = _chord_jacobian(th, lengths)
        return (a * w * np.sin(w * t) + np.sum(j * elastic(th)) / C) / np.sum(j * j / C), j

    def rhs(t, th):
        f, j = force(t, th)
        return (j * f - elastic(th)) / C

    t = np.linspace(0.0, period, samples)
    sol = solve_ivp(rhs, (0.0, period), th0, t_eval=t, method="DOP853", rtol=1e-12,
                    atol=1e-15)
    f = np.array([force(t[i], sol.y[:, i])[0] for i in range(samples)])
    x = a * (1.0 - np.cos(w * t))
    return float(f.max()), float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)))


# (modules, jammed, peak force [N], loop energy [J]) from _elastic_reference at 20,001 samples
PINNED = (
    (2, (1, 2), 0.1686537051, 3.081968836e-05),
    (3, (1,), 0.05426353849, 1.118931707e-05),
)


@pytest.mark.parametrize(("n", "jammed", "peak", "loop"), PINNED)
def test_pinned_two_and_three_module_arms(n, jammed, peak, loop):
    arm = Arm.stack(n, jam=jammed)
    r = run_arm(arm, SinusoidProtocol(amplitude=7.5e-3, steps_per_cycle=20_000))
    assert not any(m.slipped for m in r.modules)
    assert r.metrics.peak_force_N == pytest.approx(peak, rel=1e-5)
    assert r.metrics.loop_energy_J == pytest.approx(loop, rel=1e-5)


@pytest.mark.parametrize(("n", "jammed", "peak", "loop"), PINNED)
def test_the_pins_are_the_reference(n, jammed, peak, loop):
    """The reference at 2,001 samples (the trapezoid's error is 1e-7 of the loop)."""
    got_peak, got_loop = _elastic_reference(n, jammed, 2001)
    assert got_peak == pytest.approx(peak, rel=3e-6)  # sampled at 2,001 points, not 20,001
    assert got_loop == pytest.approx(loop, rel=1e-5)


# --- patterns --------------------------------------------------------------------------------


def test_patterns_compare_against_none():
    arm = Arm.stack(3, jam="none")
    cmp = compare_patterns(arm, ["proximal", "distal", "all", "1,3"], tension=1.5)
    assert list(cmp.patterns) == ["none", "proximal", "distal", "all", "1+3"]
    assert cmp.patterns["distal"] == (3,) and cmp.patterns["1+3"] == (1, 3)
    assert cmp.ratios["none"].peak_force == 1.0
    peak = {k: r.metrics.peak_force_N for k, r in cmp.results.items()}
    assert peak["none"] < peak["distal"] < peak["proximal"] < peak["1+3"] < peak["all"]
    for name, r in cmp.results.items():
        assert r.jammed == cmp.patterns[name]
        assert cmp.ratios[name].peak_force == pytest.approx(peak[name] / peak["none"])


def test_automatic_steps_settle_every_pattern_at_one_resolution():
    arm = Arm.stack(2, jam="none")
    runs = run_arm_auto([arm, arm.with_pattern("all", 1.5)], default_protocol(arm))
    assert runs[0].resolution.auto and runs[0].resolution.converged
    assert runs[0].resolution.steps_per_cycle == runs[1].resolution.steps_per_cycle == 4000


# --- refusals --------------------------------------------------------------------------------


@pytest.mark.parametrize(("make", "words"), [
    (lambda: Arm.stack(0), "modules = 0"),
    (lambda: Arm.stack(9), "modules = 9"),
    (lambda: Arm(()), "modules: 0 modules"),
    (lambda: ArmModule(f_t=-1.0), "f_t = -1"),
    (lambda: ArmModule(f_t=math.inf), "f_t = inf is not finite"),
    (lambda: ArmModule(length=math.nan), "length = nan is not finite"),
    (lambda: ArmModule(r_0=0.0), "r_0 = 0"),
    (lambda: ArmModule(r_0=-0.1), "r_0 = -0.1"),
    (lambda: ArmModule(r_0=0.02), "|theta_0| < pi/2"),
    (lambda: ArmModule(length=0.0), "length = 0"),
    (lambda: ArmModule(length=1.5), "length = 1.5"),
    (lambda: ArmModule(overrides={"l_s0": 0.02}), "unknown module parameter 'l_s0'"),
    (lambda: Arm((ArmModule(overrides={"mu_s": math.nan}),)), "friction.mu_s = nan"),
    (lambda: Arm.stack(2, options=ModelOptions(scale_law="literal")), "scale_law"),
    (lambda: Arm.stack(2, options=ModelOptions(kinematics="lever")), "kinematics = 'lever'"),
    (lambda: Arm.stack(1, options=ModelOptions(module_damping="as-printed")), "sigma_B = -0.02"),
    (lambda: Arm((ArmModule(overrides={"sigma_B": 0.0}),) * 2), "needs module damping"),
    (lambda: Arm((ArmModule(overrides={"v_0": 1e-5}),) * 2), "rho = a/c = 1.26"),
    (lambda: Arm.stack(2, jacobian="exact"), "jacobian = 'exact'"),
    (lambda: Arm.stack(2, jam="4"), "jam: module 4"),
    (lambda: run_arm(Arm.stack(2), SinusoidProtocol(amplitude=-1e-3)), "amplitude = -1 mm"),
])
def test_refusals_name_the_parameter(make, words):
    with pytest.raises(ValueError, match=r"valid|allowed|known|must|needs|an arm|one of") as e:
        make()
    assert words in str(e.value)


def test_lagged_friction_is_well_posed_below_rho_one_and_undamped_single_module_runs():
    assert run_arm(Arm((ArmModule(overrides={"sigma_B": 0.0}),))).metrics.peak_force_N > 0
    # rho = 0.126 for the bending preset (MODEL.md section 12: 0.13): 1/0.126 = 7.9, so v_0 at
    # a seventh of Table 1's is still accepted and an eighth is not
    Arm((ArmModule(overrides={"v_0": 1e-4 / 7}),) * 2)
    with pytest.raises(ValueError, match="rho"):
        Arm((ArmModule(overrides={"v_0": 1e-4 / 8}),) * 2)


def test_a_run_that_curls_the_arm_stops_with_the_step():
    bent = Arm.stack(3, jam="none", r_0=0.03)  # theta_0 = 1.17 rad each: curled from the start
    with pytest.raises(ArmRunError, match="curled past the load line") as e:
        run_arm(bent, SinusoidProtocol(amplitude=5e-3))
    assert e.value.step == 1 and e.value.module == 0
    with pytest.raises(ArmRunError, match=r"theta_1 reached .* at step (\d+)") as e:
        run_arm(Arm.stack(1), SinusoidProtocol(amplitude=0.03))
    assert 0 < e.value.step < 1000


# --- the command line ------------------------------------------------------------------------


def test_cli_arm_json(capsys):
    assert main(["arm", "--modules", "3", "--jam", "1", "--steps", "2000", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    arm = Arm.stack(3, jam=(1,))
    r = run_arm(arm)
    assert doc["jammed"] == [1] and len(doc["modules"]) == 3
    assert doc["pattern"]["peak_force_N"] == pytest.approx(r.metrics.peak_force_N, rel=1e-12)
    assert doc["modules"][0]["slipped"] is r.modules[0].slipped
    assert doc["ratios"]["peak_force"] > 1.0
    assert doc["end_force_over_peak"] == pytest.approx(r.end_drift, rel=1e-12)
    assert 0.0 < -r.end_drift < 1e-4


def test_cli_arm_set_units_and_csv(tmp_path, capsys):
    out = tmp_path / "arm.csv"
    assert main(["arm", "--modules", "2", "--jam", "all", "--set", "amplitude=5",
                 "--set", "2:k_B=50", "--set", "l_s0=30", "--steps", "400",
                 "--csv", str(out)]) == 0
    text = capsys.readouterr().out
    assert "peak force [mN]" in text and "module 2" in text
    lines = out.read_text().splitlines()
    assert lines[0].startswith("t_s,displacement_m,force_N,theta_1_rad")
    assert len(lines) == 402
    assert float(lines[201].split(",")[1]) == pytest.approx(2 * 5e-3)


def test_cli_arm_patterns_table(capsys):
    assert main(["arm", "--modules", "3", "--patterns", "--steps", "2000"]) == 0
    text = capsys.readouterr().out
    for name in ("none", "proximal", "distal", "all"):
        assert f"\n{name} " in text
    assert "extension" in text


@pytest.mark.parametrize(("argv", "words"), [
    (["arm", "--modules", "9"], "modules = 9"),
    (["arm", "--modules", "2", "--set", "foo=1"], "unknown"),
    (["arm", "--modules", "2", "--set", "3:k_B=1"], "module 3"),
    (["arm", "--modules", "2", "--steps", "100000", "--set", "cycles=50"], "budget"),
    (["arm", "--modules", "2", "--option", "jacobian=exact"], "jacobian"),
])
def test_cli_arm_refusals(argv, words, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("scalejam: error:") and words in err


def test_the_bracketed_search_finds_the_joint_newton_root():
    """The kernel's two solvers of one step agree: 3 jammed modules, one of them breaking in
    the step (its static limit is below its trial torque), the others sticking."""
    from scalejam_core import _arm_kernel as AK
    from scalejam_core import arm as arm_module

    rows = arm_module._rows(Arm.stack(3, jam="all", tension=0.3))
    th = rows[:, AK.A_THETA0] + np.array([0.2, 0.1, 0.05])
    dth_prev = np.array([4e-4, 2e-4, 1e-4])
    j_eq, j_c, wy, we = (np.empty(3) for _ in range(4))
    AK.jacobian(th + dth_prev, rows[:, AK.A_L].copy(), AK.KIN_CHORD, j_eq, wy, we)
    AK.jacobian(th + dth_prev / 2, rows[:, AK.A_L].copy(), AK.KIN_CHORD, j_c, wy, we)
    si0 = np.array([sine_integral(t) for t in rows[:, AK.A_THETA0]])
    k_e = rows[:, AK.A_K_E]
    s, m = np.zeros(3), np.zeros(3)  # every slider seated
    jammed = np.ones(3, dtype=np.bool_)
    trial = k_e * (th - rows[:, AK.A_THETA0])
    l_stat = np.array([0.9 * trial[0], 1.0, 1.0])  # module 1 breaks within the step
    l_kin, l_ret = 0.95 * l_stat, 0.5 * l_stat
    out = {}
    for name in ("joint", "nested"):
        th_new, resid, slopes = np.empty(3), np.empty(3), np.empty(3)
        if name == "joint":
            f, ok = AK._joint_newton(rows, th, dth_prev, j_eq, j_c, si0, 1 / 0.06, s, m, jammed,
                                     l_kin, l_stat, l_ret, 3e-5, th_new, resid, slopes, 0.1)
        else:
            f, ok = AK._nested(rows, th, dth_prev, j_eq, j_c, si0, 1 / 0.06, s, m, jammed,
                               l_kin, l_stat, l_ret, 3e-5, th_new, 0.1, 1e-18)
        assert ok
        out[name] = (f, th_new.copy())
        assert np.sum(j_c * (th_new - th)) == pytest.approx(3e-5, rel=1e-9)
    assert out["joint"][0] == pytest.approx(out["nested"][0], rel=1e-10)
    np.testing.assert_allclose(out["joint"][1], out["nested"][1], rtol=0, atol=1e-13)
    big_q, *_ = AK.element(out["joint"][1][0] - rows[0, AK.A_THETA0], s[0], m[0], k_e[0], True,
                           l_kin[0], l_stat[0], l_ret[0])
    assert big_q == pytest.approx(l_stat[0])  # the breaking step carries the static limit


@pytest.mark.parametrize("seed", range(8))
def test_seeded_random_arms_dissipate_and_balance_their_energy(seed):
    """Random N, tensions, radii and lengths (seeded): each module's friction and damping
    energy is >= 0 and the tip work closes the balance, or the run stops with its step."""
    rng = np.random.default_rng(20261218 + seed)
    n = int(rng.integers(2, 5))
    mods = tuple(ArmModule(f_t=float(rng.choice([0.0, rng.uniform(0.1, 3.0)])),
                           r_0=float(rng.uniform(0.05, 2.0)), length=float(rng.uniform(0.02, 0.05)))
                 for _ in range(n))
    arm = Arm(mods)
    proto = default_protocol(arm, steps_per_cycle=2000)
    proto = SinusoidProtocol(amplitude=proto.amplitude * float(rng.uniform(0.3, 1.2)))
    try:
        r = run_arm(arm, proto)
    except ArmRunError as e:
        assert 0 < e.step <= proto.n_samples - 1
        return
    for m in r.modules:
        assert m.damping_energy_J > 0.0 and m.friction_energy_J >= -1e-12 * _work(r)
    spent = sum(m.friction_energy_J + m.damping_energy_J + m.stored_energy_J for m in r.modules)
    assert r.metrics.loop_energy_J == pytest.approx(spent, abs=1e-6 * _work(r))
