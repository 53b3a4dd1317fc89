"""A wrong model must not get confident intervals (issue 21.2).

The misspecified case: a cycle made with ``return_limit=cone`` (plus 1% noise), fitted with the
default (backlash) reading. Its residuals run in long stretches: lag-1 autocorrelation 0.68
with mu_c free, 0.87 with mu_s and alpha free (a correct fit: -0.01, see the last test). The
fit must say so in words and show no interval, in the result, in the table and in --json.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from test_fit import cycles, measure, single_tension_fit, write_csv

from scalejam_core import Scenario, fit
from scalejam_core.cli import main
from scalejam_core.fit import IntervalMethod
from scalejam_core.fit.goodness import LAG1_LIMIT, implied_noise, lag1, systematic


@pytest.fixture(scope="module")
def cone_data():
    start = Scenario.from_preset("tension")
    return measure(start.with_options(return_limit="cone"), {10.0: cycles(start)}, seed=0), start


@pytest.mark.parametrize("free", [["mu_c"], ["mu_s", "alpha"]])
def test_a_misspecified_model_warns_and_shows_no_interval(cone_data, free):
    data, start = cone_data
    result = fit(data, start, free)
    curve = result.curves[0]
    assert result.r2 is not None and result.r2 > 0.99  # R^2 alone would not tell
    assert curve.lag1 is not None and curve.lag1 > LAG1_LIMIT and curve.systematic
    assert curve.rmse_N > 1.5 * curve.noise_N  # the misfit inflates the RMSE, not the noise
    assert any("the residuals are systematic, not noise" in w and "lag-1 autocorrelation"
               in w for w in result.warnings), result.warnings
    assert result.interval is IntervalMethod.NONE
    for p in result.parameters:
        assert p.ci95 is None and p.stderr is None
        assert p.ci95_jacobian is not None  # kept, but not shown


def test_the_cli_prints_no_jacobian_interval_for_the_misspecified_fit(capsys, tmp_path,
                                                                        cone_data):
    data, _ = cone_data
    path = write_csv(tmp_path / "cone.csv", data)
    assert main(["fit", str(path), "tension", "--free", "mu_c", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "95% interval (none)" in out and "(jacobian)" not in out
    row = next(line for line in out.splitlines() if line.startswith("mu_c "))
    assert "[" not in row and "±" not in row, row
    assert "systematic" in out and "warning: curve 'f_t = 10 N': the residuals" in out
    assert main(["fit", str(path), "tension", "--free", "mu_c", "--quiet", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["interval"] == "none" and doc["parameters"]["mu_c"]["ci95"] is None
    assert doc["curves"][0]["systematic"] is True and doc["curves"][0]["lag1"] > LAG1_LIMIT


def test_a_correct_fit_does_not_warn_and_keeps_jacobian_intervals():
    result, _, _ = single_tension_fit(["mu_s", "mu_c"], {"mu_s": 0.036, "mu_c": 0.02})
    curve = result.curves[0]
    assert curve.lag1 is not None and abs(curve.lag1) < 4.0 / math.sqrt(curve.n_points)
    assert not curve.systematic and curve.noise_N == pytest.approx(curve.rmse_N, rel=0.05)
    assert result.warnings == () and result.interval is IntervalMethod.JACOBIAN
    assert all(p.ci95 == p.ci95_jacobian for p in result.parameters)


def test_correlated_parameters_get_profile_intervals():
    """mu_s and alpha from one curve (|r| > 0.95): profile intervals, said so, holding the truth."""
    result, _, _ = single_tension_fit(["mu_s", "alpha"], {"mu_s": 0.036, "alpha": 52.0})
    assert result.interval is IntervalMethod.PROFILE
    assert any("the intervals shown are profile-likelihood ones" in w and "|r| = 0.95" in w
               for w in result.warnings), result.warnings
    assert not result.curves[0].systematic
    for p in result.parameters:
        assert p.ci95 is not None and p.ci95 != p.ci95_jacobian
        assert p.ci95[0] <= p.value <= p.ci95[1]


def test_goodness_figures_on_known_series():
    rng = np.random.default_rng(0)
    white = rng.normal(0.0, 2.0, 4000)
    assert abs(lag1(white)) < 4.0 / math.sqrt(white.size)
    assert implied_noise(white) == pytest.approx(2.0, rel=0.05)
    ar = np.empty(4000)  # AR(1) with coefficient 0.9: lag-1 autocorrelation 0.9
    ar[0] = 0.0
    for i in range(1, ar.size):
        ar[i] = 0.9 * ar[i - 1] + white[i]
    assert lag1(ar) == pytest.approx(0.9, abs=0.03) and systematic(lag1(ar), ar.size)
    assert lag1(np.zeros(50)) is None and not systematic(None, 50)
    # a strong correlation over few points is not significant: 0.6 x sqrt(20) < 4
    assert not systematic(0.6, 20) and systematic(0.6, 100)


def test_fit_help_prints_single_percent_signs(capsys):
    """argparse %-formats option help but not a RawDescription description (issue 16.11)."""
    with pytest.raises(SystemExit):
        main(["fit", "--help"])
    out = capsys.readouterr().out
    assert "%%" not in out
    assert "standard error, 95% interval" in " ".join(out.split())
