"""The fit's standard errors and 95% intervals against references computed here, independently.

1. A model that is exactly affine in its parameter: the unjammed bent module (f_t = 0), where
   the force is F(k_B) = h + k_B g at every sample (checked below to 1e-12). Fitting k_B is then
   ordinary least squares with a closed form: k_hat = g.(y - h)/g.g, s^2 = SSR/(n - 1),
   se = s/|g| and the interval k_hat ± t(0.975, n - 1) se. Thirteen samples (12 degrees of
   freedom), so that a wrong degrees-of-freedom count shows: s^2 over n + 2 instead of n - 1
   makes se 12% narrower.
2. Calibration over 400 seeded noise realisations of known sigma: the mean reported se^2 must
   match sigma^2/g.g (its sampling error is 2%), the spread of the estimates must match it too,
   and the 95% intervals must hold the truth 92-98% of the time (nominal 380 of 400, binomial
   sd 4.4). A covariance 1.21 x too large, or 0.8 x too small, fails the first check by ten of
   its standard errors; the seeds are fixed, so the verdict is deterministic.
3. A nonlinear two-parameter fit (tension, mu_s and mu_c, 2,001 samples): the standard errors
   against s^2 (J^T J)^-1 with J by central differences computed in the test, in --set units.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from scalejam_core import Measurement, SampledProtocol, Scenario, fit, simulate

TRUTH_K_B = 40.0  # [N/m]; the preset's is 33.8
N_SAMPLES = 13
SEEDS = range(400)


def protocol(scenario: Scenario, n: int) -> SampledProtocol:
    p = scenario.protocol
    t = np.linspace(0.0, p.period, n)
    return SampledProtocol(t, p.amplitude * (1.0 - np.cos(2.0 * np.pi * t / p.period)))


@pytest.fixture(scope="module")
def affine():
    """(start scenario, protocol, h, g, sigma): F(k_B) = h + k_B g on the unjammed bent module."""
    sc = Scenario.from_preset("bending-bent")
    proto = protocol(sc, N_SAMPLES)

    def force(k: float) -> np.ndarray:
        return simulate(sc.with_values(k_B=k).design, proto, wire_tension=0.0).force

    h = force(0.0)
    g = force(1.0) - h
    for k in (TRUTH_K_B, 500.0):  # affine to rounding: the closed form is exact here
        np.testing.assert_allclose(force(k), h + k * g, rtol=0, atol=1e-12)
    sigma = 0.01 * float(np.max(np.abs(h + TRUTH_K_B * g)))
    return sc, proto, h, g, sigma


def affine_fit(affine, seed: int):
    sc, proto, h, g, sigma = affine
    rng = np.random.default_rng(seed)
    y = h + TRUTH_K_B * g + rng.normal(0.0, sigma, g.size)
    data = Measurement.from_arrays(proto.x, y, t_s=proto.t, wire_tension_N=0.0)
    return fit(data, sc, ["k_B"], starts=1).parameter("k_B"), y


def test_affine_fit_matches_ordinary_least_squares_in_closed_form(affine):
    _, _, h, g, _ = affine
    dof = N_SAMPLES - 1
    tq = float(stats.t.ppf(0.975, dof))
    for seed in range(5):
        est, y = affine_fit(affine, seed)
        k_hat = float(g @ (y - h) / (g @ g))
        s2 = float(np.sum((y - h - k_hat * g) ** 2)) / dof
        se = float(np.sqrt(s2 / (g @ g)))
        assert est.value == pytest.approx(k_hat, rel=1e-8)
        assert est.stderr == pytest.approx(se, rel=1e-6)
        assert est.ci95 is not None
        assert est.ci95[0] == pytest.approx(k_hat - tq * se, rel=1e-6)
        assert est.ci95[1] == pytest.approx(k_hat + tq * se, rel=1e-6)


def test_intervals_are_calibrated_over_seeded_noise(affine):
    _, _, _, g, sigma = affine
    true_var = sigma ** 2 / float(g @ g)  # the estimator's variance, exactly
    se2, est, covered = [], [], 0
    for seed in SEEDS:
        p, _ = affine_fit(affine, 1000 + seed)
        assert p.stderr is not None and p.ci95 is not None
        se2.append(p.stderr ** 2)
        est.append(p.value)
        covered += p.ci95[0] <= TRUTH_K_B <= p.ci95[1]
    n = len(SEEDS)
    # E[se^2] = sigma^2/g.g; the mean of 400 has a relative sd of sqrt(2/(12 x 400)) = 2%
    assert np.mean(se2) / true_var == pytest.approx(1.0, abs=0.06), np.mean(se2) / true_var
    # the estimates spread as the reported variance says (relative sd of a variance: 7%)
    assert np.var(est, ddof=1) / true_var == pytest.approx(1.0, abs=0.25)
    assert abs(np.mean(est) - TRUTH_K_B) < 4.0 * np.sqrt(true_var / n)  # unbiased
    assert 0.92 * n <= covered <= 0.98 * n, f"{covered} of {n} intervals hold the truth"


def test_nonlinear_stderr_matches_a_finite_difference_jacobian():
    start = Scenario.from_preset("tension")
    truth = start.with_values(mu_s=0.036, mu_c=0.02)
    proto = protocol(start, 2001)
    rng = np.random.default_rng(7)
    clean = simulate(truth.design, proto, wire_tension=10.0).force
    y = clean + rng.normal(0.0, 0.01 * np.max(np.abs(clean)), clean.size)
    data = Measurement.from_arrays(proto.x, y, t_s=proto.t, wire_tension_N=10.0)
    result = fit(data, start, ["mu_s", "mu_c"])
    assert result.converged and not result.warnings, result.warnings
    names = result.names
    values = result.values()

    def model(v: dict[str, float]) -> np.ndarray:
        return simulate(start.with_values(v).design, proto, wire_tension=10.0).force

    r = model(values) - y
    n, p = r.size, len(names)
    s2 = float(r @ r) / (n - p)
    jac = np.empty((n, p))
    for k, name in enumerate(names):
        h = 5e-3 * values[name]  # about ten samples' force increment: past the break's kinks
        up, down = dict(values), dict(values)
        up[name] += h
        down[name] -= h
        jac[:, k] = (model(up) - model(down)) / (2.0 * h)
    se = np.sqrt(np.diag(s2 * np.linalg.inv(jac.T @ jac)))
    assert result.sigma_N == pytest.approx(np.sqrt(s2), rel=1e-9)
    for k, name in enumerate(names):
        est = result.parameter(name)
        assert est.stderr == pytest.approx(se[k], rel=0.04), (name, est.stderr, se[k])
