"""Issue 16.11: a fitted value shows only the digits its standard error supports (the error
to two significant digits, the value and its interval to the same decimal place), in the
explorer's fit table and in ``scalejam fit``'s table, through the one formatter."""

from __future__ import annotations

import pytest
from scalejam_app.tables import fit_markdown

from scalejam_core.cli.fit import fit_table
from scalejam_core.fit import FitResult, IntervalMethod, Loss
from scalejam_core.fit.result import ParameterEstimate
from scalejam_core.formatting import format_value
from scalejam_core.scenario import Scenario


@pytest.mark.parametrize(("value", "error", "shown", "error_shown"), [
    (1.23456, 0.01234, "1.235", "0.012"),  # the error's last digit is the 3rd decimal
    (12.3456, 0.96, "12.35", "0.96"),
    (0.5, 0.0996, "0.50", "0.10"),  # the error rounds up a decade first: 0.10, not 0.100
    (56789.0, 1234.0, "56800", "1200"),  # an error above 10: the value to the hundreds
    (-0.0001, 0.012, "0.000", "0.012"),  # rounds to zero, never "-0.000"
    (2.0e11, 3.14e9, "2.000e+11", "3.1e+09"),  # large: the same digits in e-notation
    (3.3e-9, 1.234e-10, "3.30e-09", "1.2e-10"),  # tiny
])
def test_a_value_is_rounded_to_its_standard_errors_last_digit(value, error, shown, error_shown):
    assert format_value(value, error=error) == shown
    assert format_value(error, error=error) == error_shown
    assert format_value(value, ".4g", "N", error=error) == f"{shown} N"


@pytest.mark.parametrize("error", [None, 0.0, float("nan"), float("inf"), -1.0])
def test_without_a_usable_error_the_spec_decides(error):
    assert format_value(1.23456789, ".5g", error=error) == "1.2346"


def _result(value: float, stderr: float | None, ci: tuple[float, float] | None) -> FitResult:
    sc = Scenario.from_preset("tension")
    p = ParameterEstimate(name="mu_s", value=value, stderr=stderr, ci95=ci, ci95_jacobian=ci,
                          unit="", start=0.03, bounds=(0.0, 1.0), at_bound=False)
    return FitResult(parameters=(p,), correlation=((1.0,),), curves=(), rmse_N=1e-3, r2=0.99,
                     n_points=100, converged=True, stopped=False, message="", warnings=(),
                     scenario=sc, start_scenario=sc, n_evaluations=10, cost=0.0, sigma_N=1e-3,
                     loss=Loss.LINEAR, f_scale_N=1.0, interval=IntervalMethod.JACOBIAN,
                     starts=(), bounds=())


def test_the_explorers_fit_table_shows_the_digits_the_error_supports():
    def cells(res: FitResult) -> list[str]:
        row = next(r for r in fit_markdown(res).splitlines() if r.startswith("| static"))
        return [c.strip() for c in row.strip("|").split("|")][1:4]

    assert cells(_result(0.0361234567, 0.000412345, (0.0353118, 0.0369351))) == [
        "0.03612", "0.00041", "0.03531 to 0.03694"]
    # no error: the value keeps the table's own spec
    assert cells(_result(0.0361234567, None, None)) == ["0.036123", "—", "—"]


def test_the_clis_fit_table_uses_the_same_rule():
    text = fit_table(_result(0.0361234567, 0.000412345, (0.0353118, 0.0369351)))
    row = next(r for r in text.splitlines() if r.startswith("mu_s"))
    assert row.split()[1:5] == ["0.03612", "±", "0.00041", "[0.03531,"]
    assert "0.03694]" in row
