"""The array path (scalejam_core.batch) equals one design at a time, and refuses what Design does."""

from __future__ import annotations

import dataclasses
import io
import json
import math
from contextlib import redirect_stdout

import numpy as np
import pytest

from scalejam_core import _engine, batch
from scalejam_core import loadcases as lc
from scalejam_core.options import ModelOptions
from scalejam_core.results import flat_metrics
from scalejam_core.scenario import Scenario, quantity

PRESETS = ("tension", "bending-straight", "bending-bent", "antagonistic")
# Relative spread of the random columns around the preset's value.
SPREAD = 0.4
# Parameters whose random columns multiply the preset value by (1 +- SPREAD).
SCALED = ("E_s", "G_s", "w", "h", "d_s", "n_c", "l_s0", "E_sc", "G_sc", "r_o", "r_i", "phi_sc",
          "alpha", "mu_s", "mu_c", "v_0", "sigma_s", "k_B", "sigma_B", "r_e", "p_max", "a_k",
          "a_s", "c_int", "f_t", "f_t_unjammed", "pressure", "amplitude", "period")


def _random_options(rng: np.random.Generator) -> dict[str, str]:
    return {name: str(rng.choice([m.value for m in enum]))
            for name, enum in ModelOptions.names().items()}


def _columns(base: Scenario, names, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    cols = {}
    for name in names:
        v = base.si(name)
        if name == "r_0":
            cols[name] = np.where(rng.random(n) < 0.2, math.inf,
                                  rng.uniform(0.02, 2.0, n))
        elif name in ("f_t_unjammed", "c_int", "a_k", "a_s", "pressure") and v == 0.0:
            q = quantity(name)
            hi = {"pressure": 50e3}.get(name, 2.0)
            cols[name] = np.where(rng.random(n) < 0.3, 0.0, rng.uniform(q.lo, hi, n))
        else:
            cols[name] = v * rng.uniform(1.0 - SPREAD, 1.0 + SPREAD, n)
    return cols


def _check_against_single(base: Scenario, cols, res: batch.ColumnResult, steps, n_check):
    flat = res.flat()
    ok = np.flatnonzero(res.valid)
    assert ok.size >= n_check, f"only {ok.size} valid designs"
    for i in ok[:n_check]:
        s = batch.design_scenario(base, cols, int(i)).with_steps(steps)
        cmp = s.run()
        ref = flat_metrics(cmp)
        assert res.steps_per_cycle[i] == cmp.resolution.steps_per_cycle
        for key, want in ref.items():
            got = flat[key][i]
            if want is None:
                assert np.isnan(got), (key, i, got)
            elif isinstance(want, bool):
                assert bool(got) is want, (key, i)
            else:
                assert got == pytest.approx(want, rel=1e-12, abs=0.0), (key, i, got, want)


@pytest.mark.parametrize("preset", PRESETS)
def test_packed_rows_are_the_rows_pack_builds(preset):
    rng = np.random.default_rng(PRESETS.index(preset))
    for trial in range(6):
        base = Scenario.from_preset(preset).with_options(**_random_options(rng))
        names = [k for k in (*SCALED, "r_0") if not (k == "pressure" and preset == "tension")]
        n = 60
        cols = _columns(base, names, n, rng)
        packed = batch.pack_columns(base, cols)
        ok = np.flatnonzero(packed.reason == 0)
        assert ok.size > 5, (trial, np.bincount(packed.reason))
        for i in ok:
            s = batch.design_scenario(base, cols, int(i))
            row, _ = lc.pack(s.design)
            np.testing.assert_array_equal(packed.coef[i], row)
            assert tuple(packed.tensions[i]) == lc.wire_tensions(s.design)
            a, mu_s = s.design.scales.alpha, s.design.friction.mu_s
            assert packed.self_locking[i] == (math.sin(a) - mu_s * math.cos(a) <= 0.0)
        for i in np.flatnonzero(packed.reason)[:10]:  # each masked design is refused by Design
            with pytest.raises(ValueError):
                s = batch.design_scenario(base, cols, int(i))
                _engine.check_stroke(s.design, lc.pack(s.design)[0], s.protocol)


@pytest.mark.parametrize("preset", PRESETS)
def test_metrics_equal_compare_at_fixed_steps(preset):
    rng = np.random.default_rng(100 + PRESETS.index(preset))
    base = Scenario.from_preset(preset).with_options(**_random_options(rng))
    names = ["f_t", "alpha", "mu_s", "mu_c", "d_s", "r_o", "n_c", "l_s0", "amplitude", "v_0"]
    if preset != "tension":
        names += ["r_0", "k_B", "sigma_B", "r_e"]
    cols = _columns(base, names, 40, rng)
    # a few designs repeat the base geometry, so the shared kinematics table is used too
    res = batch.run_columns(base, cols, steps=120, invalid="mask")
    _check_against_single(base, cols, res, 120, 12)


@pytest.mark.parametrize("preset", ["tension", "bending-bent"])
def test_metrics_equal_compare_auto(preset):
    rng = np.random.default_rng(7)
    base = Scenario.from_preset(preset)
    cols = _columns(base, ["f_t", "alpha", "mu_s", "sigma_s"], 16, rng)
    start = dataclasses.replace(base.with_steps(40), auto_steps=True)  # auto, from 40 steps
    res = batch.run_columns(start, cols, invalid="mask", max_samples=20_000)
    assert res.converged is not None
    # the start is coarse, so designs settle at different steps: the refinement is per design
    assert len(set(res.steps_per_cycle[res.valid].tolist())) >= 2
    flat = res.flat()
    for i in np.flatnonzero(res.valid)[:8]:
        s = batch.design_scenario(start, cols, int(i))
        cmp = lc.compare_auto(s.design, s.protocol, max_samples=20_000)
        assert res.steps_per_cycle[i] == cmp.resolution.steps_per_cycle
        assert res.converged[i] == cmp.resolution.converged
        for key, want in flat_metrics(cmp).items():
            if want is None:
                assert np.isnan(flat[key][i])
            elif not isinstance(want, bool):
                assert flat[key][i] == pytest.approx(want, rel=1e-12, abs=0.0), key


def test_auto_steps_differ_per_design_and_stop_at_the_budget():
    base = dataclasses.replace(Scenario.from_preset("tension").with_steps(16), auto_steps=True)
    cols = {"f_t": np.array([0.0, 10.0, 10.0]), "alpha": np.radians([50.0, 50.0, 20.0])}
    res = batch.run_columns(base, cols, max_samples=600)
    # f_t = 0: the bare spring is linear and settles at once; the jammed ones need more steps
    assert res.steps_per_cycle[0] == 32
    assert res.steps_per_cycle.max() > 32
    assert (res.steps_per_cycle <= 512).all()
    for i in range(3):
        cmp = lc.compare_auto(*_pair(base, cols, i), max_samples=600)
        assert res.converged[i] == cmp.resolution.converged
        assert res.steps_per_cycle[i] == cmp.resolution.steps_per_cycle


def _pair(base, cols, i):
    s = batch.design_scenario(base, cols, i)
    return s.design, s.protocol


def test_agrees_with_the_simulate_command():
    """The numbers `scalejam simulate --set ... --json` prints, for designs given in SI."""
    from scalejam_core.cli import main

    base = Scenario.from_preset("bending-bent").with_options(return_limit="cone")
    display = {"f_t": [0.7, 2.5, 4.0], "alpha": [35.0, 50.0, 72.5], "d_s": [36.0, 40.0, 44.0],
               "mu_c": [0.004, 0.01, 0.02]}
    cols = {k: np.array(v) * quantity(k).scale for k, v in display.items()}
    res = batch.run_columns(base, cols, steps=500)
    flat = res.flat()
    for i in range(3):
        argv = ["simulate", "bending-bent", "--option", "return_limit=cone", "--steps", "500",
                "--json"]
        for k, v in display.items():
            argv += ["--set", f"{k}={v[i]!r}"]
        buf = io.StringIO()
        with redirect_stdout(buf):
            assert main(argv) == 0
        doc = json.loads(buf.getvalue())
        for tag in ("jammed", "unjammed"):
            for key, want in doc[tag].items():
                got = flat[f"{tag}_{key}"][i]
                if want is None:
                    assert np.isnan(got)
                elif isinstance(want, bool):
                    assert bool(got) is want
                else:
                    assert got == pytest.approx(want, rel=1e-9, abs=0.0), (tag, key)
        for key, want in doc["ratios"].items():
            got = flat[f"ratio_{key}"][i]
            assert np.isnan(got) if want is None else got == pytest.approx(want, rel=1e-9)


def test_flat_names_are_the_simulate_json_names():
    p = Scenario.from_preset("tension").with_steps(50)
    res = batch.run_columns(p, {"f_t": np.array([5.0])})
    assert set(res.flat()) == set(flat_metrics(p.run()))


def test_batch_metrics_view_equals_simulate_batch():
    base = Scenario.from_preset("bending-straight").with_steps(100)
    f_t = np.linspace(0.0, 3.0, 9)
    res = batch.run_columns(base, {"f_t": f_t}, snap=False)
    designs = [base.design.replace(f_t=float(f)) for f in f_t]
    ref = lc.simulate_batch(designs, base.protocol)
    got = res.batch_metrics()
    for name in ("peak_force_N", "loop_energy_J", "wire_tension_N", "end_force_N"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name))
    np.testing.assert_array_equal(got.break_force_N.mask, ref.break_force_N.mask)


@pytest.mark.parametrize(("cols", "match"), [
    ({"mu_c": [0.01, 0.02, 0.05]}, r"design 2: friction.mu_c = 0.05 must not exceed"),
    ({"r_i": [0.5e-3, 3e-3]}, r"design 1: scales.r_i = 0.003 m must be smaller"),
    ({"r_o": [2e-3, 20e-3]}, r"design 1: scales.r_o = 0.02 m must be smaller than the coil"),
    ({"d_s": [0.04, -1.0]}, r"design 1: spring.d_s = -1 m .* is out of range"),
    ({"f_t": [1.0, math.nan]}, r"design 1: load.f_t = nan is not finite"),
    ({"cycles": [1.0, 1.5]}, r"design 1: protocol.cycles = 1.5 must be a whole number"),
    ({"pressure": [0.0, 1e3]}, r"design 1: load.pressure = 1000 Pa applies only to the bending"),
    ({"nope": [1.0]}, r"unknown parameter 'nope'"),
    ({"f_t": [[1.0]]}, r"column f_t must be 1-D"),
    ({"f_t": [1.0], "alpha": [0.5, 0.6]}, r"column alpha has 2 values but column f_t has 1"),
    ({"f_t": ["a"]}, r"column f_t must hold real numbers"),
    ({"f_t": [True]}, r"column f_t must hold real numbers"),
    ({}, r"columns is empty"),
])
def test_invalid_designs_raise_naming_the_design(cols, match):
    base = Scenario.from_preset("tension").with_steps(50)
    with pytest.raises(ValueError, match=match):
        batch.run_columns(base, {k: np.array(v) for k, v in cols.items()})


def test_bending_relations_and_stroke_are_checked():
    base = Scenario.from_preset("bending-bent").with_steps(50)
    with pytest.raises(ValueError, match=r"design 1: module.r_0 = 0.01 m bends the spring past"):
        batch.run_columns(base, {"r_0": np.array([0.03, 0.01])})
    with pytest.raises(ValueError, match=r"design 2: protocol displacement .* takes the bending"):
        batch.run_columns(base, {"amplitude": np.array([0.005, 0.01, 0.03])})
    with pytest.raises(ValueError, match=r"design 0: load.pressure = 200000 Pa exceeds"):
        batch.run_columns(base, {"pressure": np.array([2e5])})


def test_masked_designs_are_nan_with_their_reason():
    base = Scenario.from_preset("bending-bent").with_steps(50)
    cols = {"mu_c": np.array([0.01, 0.05, 0.01, 0.01]),
            "amplitude": np.array([0.005, 0.005, 0.03, 0.005]),
            "r_0": np.array([0.03, 0.03, 0.03, 0.005])}
    res = batch.run_columns(base, cols, invalid="mask")
    reasons = [batch.INVALID_REASONS[r] for r in res.reason]
    assert reasons == ["valid", "mu_c > mu_s", "stroke outside the kinematics' domain",
                       "theta_0 = l_s0/r_0 >= pi"]
    flat = res.flat()
    assert np.isfinite(flat["jammed_peak_force_N"][0])
    assert np.isnan(flat["jammed_peak_force_N"][1:]).all()
    assert (res.steps_per_cycle == [50, 0, 0, 0]).all()


def test_many_geometries_fall_back_to_per_design_kinematics():
    base = Scenario.from_preset("bending-straight").with_steps(30)
    n = _engine.MAX_SHARED_KINEMATICS + 5
    cols = {"l_s0": np.linspace(0.030, 0.040, n)}
    packed = batch.pack_columns(base, cols)
    _, _, row = batch.shared_kinematics(packed.coef, base.protocol)
    assert (row == -1).all()
    res = batch.run_columns(base, cols)
    for i in (0, n - 1):
        s = batch.design_scenario(base, cols, i)
        want = lc.compare(s.design, s.protocol).jammed.metrics.peak_force_N
        assert res.flat()["jammed_peak_force_N"][i] == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("threads", [1, 2, None])
def test_thread_counts_give_the_same_numbers(threads):
    base = Scenario.from_preset("bending-bent").with_steps(60)
    cols = {"f_t": np.linspace(0.0, 4.0, 11), "mu_s": np.linspace(0.02, 0.06, 11)}
    ref = batch.run_columns(base, cols, threads=None).metrics
    got = batch.run_columns(base, cols, threads=threads).metrics
    np.testing.assert_array_equal(np.isnan(ref), np.isnan(got))
    np.testing.assert_array_equal(np.nan_to_num(ref), np.nan_to_num(got))


def test_protocol_columns_group_designs():
    base = Scenario.from_preset("tension").with_steps(40)
    cols = {"amplitude": np.array([0.005, 0.01, 0.005]), "period": np.array([60.0, 120.0, 60.0]),
            "cycles": np.array([1.0, 2.0, 1.0])}
    res = batch.run_columns(base, cols)
    for i in range(3):
        s = batch.design_scenario(base, cols, i)
        assert s.protocol == dataclasses.replace(
            base.protocol, amplitude=cols["amplitude"][i], period=cols["period"][i],
            cycles=int(cols["cycles"][i]))
        want = lc.compare(s.design, s.protocol).jammed.metrics.loop_energy_J
        assert res.flat()["jammed_loop_energy_J"][i] == pytest.approx(want, rel=1e-12)


def test_round_off_snapping_is_the_single_runs():
    """The engine's vectorised snap is the one-run rule row by row, at and around its thresholds."""
    from scalejam_core import _kernel as K

    rng = np.random.default_rng(9)
    proto = Scenario.from_preset("tension").with_steps(50).protocol
    stroke = float(np.ptp(proto.x))
    m = rng.normal(size=(500, 2, K.N_METRICS))
    scale = np.abs(m[:, :, K.M_PEAK_F])
    for slot, limit in ((K.M_LOOP, 1e-12 * scale * stroke), (K.M_END_F, 1e-12 * scale),
                        (K.M_START_F, 1e-12 * scale)):
        pick = rng.integers(0, 4, size=scale.shape)
        m[:, :, slot] = np.choose(pick, [m[:, :, slot], limit, -limit,
                                         np.nextafter(limit, np.inf)])
    want = m.copy()
    for row in want.reshape(-1, K.N_METRICS):  # the rule for one run, a row at a time
        if abs(row[K.M_LOOP]) <= 1e-12 * abs(row[K.M_PEAK_F]) * stroke:
            row[K.M_LOOP] = 0.0
        for slot in (K.M_END_F, K.M_START_F):
            if abs(row[slot]) <= 1e-12 * abs(row[K.M_PEAK_F]):
                row[slot] = 0.0
    got = m.copy()
    _engine.snap(got, stroke)
    np.testing.assert_array_equal(got, want)
    assert (got != m).any()  # the thresholds were hit
