"""Automatic steps near the stroke's end (issue 21.4): the tolerance holds for the break force too.

The case of the issue: ``scalejam simulate tension --set sigma_s=100 --set period=0.05
--set alpha=30`` breaks a few samples before the turn, where the slip speed falls to zero and
|C(v)| = mu_c + ... + sigma_s |v| falls with it: the slipping force drops 1.4% over the sample
after the break at 8,000 steps. The break sample of 4,000 and 8,000 steps was the same, so the
break force "agreed" (5.1428 N) while a 100,000-step run gives 5.2072 N. The settling test now
counts the force step over the sample after the break as the break's uncertainty.
"""

from __future__ import annotations

import numpy as np
import pytest

from scalejam_core import _engine, compare_auto
from scalejam_core._layout import M_BREAK_INDEX, M_BREAK_NEXT_STEP
from scalejam_core.batch import run_columns
from scalejam_core.loadcases import AUTO_TOLERANCE, FEW_PLASTIC_SAMPLES, pack
from scalejam_core.scenario import Scenario

# 4x the steps the settled run uses (64,000): the reference the tolerance is checked against.
REFERENCE_STEPS = 256_000


@pytest.fixture(scope="module")
def case() -> Scenario:
    return Scenario.from_preset("tension").with_values(
        {"sigma_s": 100.0, "period": 0.05, "alpha": 30.0})


def test_the_settled_break_force_is_within_the_tolerance_of_a_fine_run(case):
    got = case.with_steps("auto").run()
    ref = case.with_steps(REFERENCE_STEPS).run(max_samples=REFERENCE_STEPS + 1)
    assert got.resolution.converged
    for tag in ("jammed", "unjammed"):
        a, b = getattr(got, tag).metrics, getattr(ref, tag).metrics
        assert a.peak_force_N == pytest.approx(b.peak_force_N, rel=AUTO_TOLERANCE)
        assert a.loop_energy_J == pytest.approx(b.loop_energy_J, rel=AUTO_TOLERANCE)
        assert (a.break_force_N is None) == (b.break_force_N is None)
        if a.break_force_N is not None:
            assert a.break_force_N == pytest.approx(b.break_force_N, rel=AUTO_TOLERANCE)
    # what the issue saw: 8,000 steps "settled" 1.2% below the fine run
    old = case.with_steps(8000).run().jammed.metrics.break_force_N
    assert abs(old - ref.jammed.metrics.break_force_N) > 5 * AUTO_TOLERANCE * old


def test_the_array_path_settles_where_the_single_run_does(case):
    res = run_columns(case, {"sigma_s": np.array([100.0, 100.0])}, steps="auto")
    one = case.with_steps("auto").run()
    assert (res.steps_per_cycle == one.resolution.steps_per_cycle).all()
    assert res.converged is not None and res.converged.all()
    assert res.flat()["jammed_break_force_N"][0] == one.jammed.metrics.break_force_N


def test_the_kernel_records_the_force_step_after_the_break(case):
    protocol = case.with_steps(8000).protocol
    coef, _ = pack(case.design)
    s = _engine.run_series(coef[None, :], np.array([[case.design.load.f_t, 0.0]]), protocol)
    b = int(s.metrics[0, 0, M_BREAK_INDEX])
    force = s.force[0, 0]
    assert s.metrics[0, 0, M_BREAK_NEXT_STEP] == force[b + 1] - force[b]
    assert abs(force[b + 1] - force[b]) > 0.01 * abs(force[b])  # the fast drop of the issue
    assert np.isnan(s.metrics[0, 1, M_BREAK_NEXT_STEP])  # the unjammed run never breaks


def test_a_plastic_stiffness_over_few_samples_is_flagged(case):
    cmp = case.with_steps(250).run()  # the break is 3 samples before the turn
    m = cmp.jammed.metrics
    n = case.with_steps(250).protocol.turn_index - m.break_index + 1
    assert n == 3 < FEW_PLASTIC_SAMPLES
    warned = [w for w in cmp.warnings if "plastic stiffness" in w]
    assert len(warned) == 1
    assert "jammed run's" in warned[0] and "3 loading samples" in warned[0]
    assert f"{m.plastic_stiffness_N_per_m:,.6g} N/m" in warned[0]
    # with enough samples after the break there is no such warning
    assert not [w for w in case.with_steps(8000).run().warnings if "plastic" in w]


def test_automatic_steps_say_when_the_plastic_stiffness_still_moves(case):
    """The settling test does not watch the plastic stiffness: a change it still shows is said."""
    start = case.with_steps(2000)
    cmp = compare_auto(start.design, start.protocol, max_samples=4001)  # one doubling
    k_2000 = start.run().jammed.metrics.plastic_stiffness_N_per_m
    k_4000 = cmp.jammed.metrics.plastic_stiffness_N_per_m
    change = abs(k_2000 - k_4000) / max(abs(k_2000), abs(k_4000))
    assert change > AUTO_TOLERANCE
    warned = [w for w in cmp.warnings if "plastic stiffness" in w]
    assert len(warned) == 1 and f"still changed by {change:.2%}" in warned[0], cmp.warnings
