"""Sensitivity (SALib Sobol and Morris) and the explorer's robustness band."""

from __future__ import annotations

import io
import json
import sys
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest
import xarray as xr

from scalejam_core.results import flat_metrics
from scalejam_core.scenario import Scenario
from scalejam_core.studies import parse_spec, robustness, run_sensitivity

SMALL = (1, 100_000)
# The unjammed run carries no wire tension: its peak force cannot depend on f_t, only on the
# spring (d_s). The estimators see exactly equal outputs when only f_t changes.
SPEC = {"preset": "tension", "steps": 40,
        "sample": {"n": 64, "seed": 4, "ranges": {"f_t": [2, 12], "d_s": [30, 45]}}}


def test_sobol_indices_find_the_one_parameter_that_matters():
    r = run_sensitivity(parse_spec(SPEC), "unjammed_peak_force_N", "sobol", chunk=100,
                        chunk_range=SMALL)
    assert r.names == ("f_t", "d_s") and r.n_designs == 64 * (2 + 2)
    s1, st = r.indices["S1"], r.indices["ST"]
    assert s1[0] == 0.0 and st[0] == 0.0  # f_t: no effect at all
    assert st[1] == pytest.approx(1.0, abs=0.05) and s1[1] == pytest.approx(1.0, abs=0.1)
    assert (r.indices["S1_conf"] >= 0).all() and r.indices["ST_conf"][1] > 0
    ds = r.dataset
    assert list(ds["parameter"].values) == ["f_t", "d_s"]
    np.testing.assert_array_equal(ds["sobol_S1"].values, s1)
    assert "confidence" in ds["sobol_ST_conf"].attrs["long_name"]
    assert ds.attrs["sensitivity_metric"] == "unjammed_peak_force_N"
    assert ds.sizes["sample"] == 256 and "jammed_peak_force_N" in ds


def test_sobol_indices_of_the_jammed_run_see_both():
    r = run_sensitivity(parse_spec(SPEC), "jammed_peak_force_N", chunk=100, chunk_range=SMALL)
    assert (r.indices["ST"] > 0.01).all()


def test_morris_screens_out_the_inert_parameter():
    r = run_sensitivity(parse_spec(SPEC), "unjammed_peak_force_N", "morris", chunk=100,
                        chunk_range=SMALL)
    assert r.n_designs == 64 * (2 + 1)
    assert r.indices["mu_star"][0] == 0.0 and r.indices["sigma"][0] == 0.0
    assert r.indices["mu_star"][1] > 0.0
    assert "morris_mu_star" in r.dataset and "mu*" in r.table()


def test_sensitivity_results_are_seeded():
    a = run_sensitivity(parse_spec(SPEC), "jammed_peak_force_N", chunk=100, chunk_range=SMALL)
    b = run_sensitivity(parse_spec(SPEC), "jammed_peak_force_N", chunk=100, chunk_range=SMALL)
    np.testing.assert_array_equal(a.indices["ST_conf"], b.indices["ST_conf"])


@pytest.mark.parametrize(("change", "metric", "match"), [
    ({}, "nope", r"metric = 'nope' is not a metric of a sweep"),
    ({}, "jammed_self_locking", r"is not a metric of a sweep"),
    ({"grid": {"alpha": [30, 60, 3]}}, "ratio_peak_force", r"remove the grid \(alpha\)"),
    ({"sample": {"n": 8, "ranges": {"mu_s": [0.005, 0.05], "mu_c": [0.005, 0.03]}}},
     "jammed_peak_force_N", r"has no value for \d+ of 32 designs: \d+ invalid \(mu_c > mu_s\)"),
    ({"sample": {"n": 8, "ranges": {"f_t": [0, 5]}}}, "ratio_elastic_stiffness",
     r"has no value for|where it does not exist"),
])
def test_sensitivity_refuses_what_it_cannot_analyse(change, metric, match):
    with pytest.raises(ValueError, match=match):
        run_sensitivity(parse_spec({**SPEC, **change}), metric, chunk=100, chunk_range=SMALL)


def test_cli_sensitivity_prints_and_writes_the_indices(tmp_path):
    from scalejam_core.cli import main

    spec = tmp_path / "s.json"
    spec.write_text(json.dumps(SPEC))
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(["sensitivity", str(spec), "--metric", "unjammed_peak_force_N",
                     "--no-progress"])
    assert code == 0, err.getvalue()
    text = out.getvalue()
    assert "S1" in text and "ST" in text and "+-95%" in text
    lines = {ln.split()[0]: ln.split() for ln in text.splitlines() if ln.startswith(("f_t", "d_s"))}
    assert float(lines["f_t"][1]) == 0.0 and float(lines["d_s"][3]) > 0.9
    written = tmp_path / "s.sensitivity.nc"
    assert str(written) in text
    with xr.open_dataset(written, engine="scipy") as ds:
        assert ds["sobol_ST"].values[1] > 0.9 and list(ds["parameter"].values) == ["f_t", "d_s"]


def test_missing_extras_say_how_to_install(monkeypatch):
    from scalejam_core.studies.sweep import dask_client

    monkeypatch.setitem(sys.modules, "SALib", None)
    with pytest.raises(ValueError, match=r"pip install 'scalejam\[study\]'"):
        run_sensitivity(parse_spec(SPEC), "jammed_peak_force_N")
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ValueError, match=r"pip install 'scalejam\[cluster\]'"):
        dask_client("tcp://127.0.0.1:8786")


# --- robustness --------------------------------------------------------------------------------


def test_robustness_of_a_zero_band_is_the_design_itself():
    s = Scenario.from_preset("bending-bent").with_steps(200)
    r = robustness(s, band=0.0, n=16)
    cmp = s.run()
    for tag, run in (("jammed", cmp.jammed), ("unjammed", cmp.unjammed)):
        for row in r.force_band[tag]:
            np.testing.assert_array_equal(row, run.force)
    np.testing.assert_array_equal(r.displacement, cmp.jammed.displacement)
    peak = r.spread["jammed_peak_force_N"]
    assert peak["min"] == peak["max"] == peak["nominal"] == cmp.jammed.metrics.peak_force_N


def test_robustness_band_spreads_and_each_sample_is_a_real_run():
    s = Scenario.from_preset("bending-bent").with_steps(200)
    r = robustness(s, band={"mu_s": 0.5, "mu_c": 0.5, "v_0": 0.9}, n=256, seed=1)
    assert r.sample.shape == (256, 3) and r.valid.all() and r.steps_per_cycle == 200
    assert r.bounds["mu_s"] == pytest.approx((0.015, 0.045))
    lo, mid, hi = (r.percentiles.index(p) for p in (0.0, 50.0, 100.0))
    band = r.force_band["jammed"]
    assert band.shape == (5, s.protocol.n_samples)
    assert (band[lo] <= band[mid]).all() and (band[mid] <= band[hi]).all()
    assert (band[hi] - band[lo]).max() > 0.0
    pk = r.spread["jammed_peak_force_N"]
    assert pk["min"] < pk["max"] and pk["count"] == 256.0
    for i in (0, 17, 200):
        values = dict(zip(r.names, r.sample[i].tolist(), strict=True))
        ref = flat_metrics(s.with_values(values).run())
        for key in ("jammed_peak_force_N", "ratio_elastic_stiffness", "jammed_loop_energy_J"):
            assert r.metrics[key][i] == pytest.approx(ref[key], rel=1e-12)


def test_robustness_masks_samples_where_mu_c_exceeds_mu_s():
    s = Scenario.from_preset("tension").with_steps(50).with_values({"mu_c": 0.025})
    r = robustness(s, band=0.5, n=64)
    assert 0 < (~r.valid).sum() < 64
    assert r.spread["jammed_peak_force_N"]["count"] == float(r.valid.sum())
    bad = ~r.valid
    assert (r.sample[bad, 1] > r.sample[bad, 0]).all()


@pytest.mark.parametrize(("preset", "names"), [("bending-bent", ("mu_s", "l_s0")),
                                              ("tension", ("mu_s", "v_0"))])
def test_the_band_in_windows_is_the_band_of_each_run(monkeypatch, preset, names):
    """The band advances all runs together a window of samples at a time (issue 18.1); its
    metrics and percentiles are those of each sample's own run, computed here one by one.
    Windows of 13 samples (not a divisor of the 401) and, in bending, several geometries."""
    from scalejam_core import _engine

    monkeypatch.setattr(_engine, "BAND_CELLS", 13 * 16 * 2, raising=False)  # 16 runs x 2 x 13
    s = Scenario.from_preset(preset).with_steps(200).with_values({"cycles": 2})
    pcts = (0.0, 5.0, 50.0, 95.0, 100.0)
    r = robustness(s, band=0.3, names=names, n=16, seed=3, percentiles=pcts)
    assert r.valid.all()
    runs = [s.with_values(dict(zip(names, row.tolist(), strict=True))).run()
            for row in r.sample]
    for tag in ("jammed", "unjammed"):
        forces = np.stack([getattr(c, tag).force for c in runs])
        np.testing.assert_allclose(r.force_band[tag], np.percentile(forces, pcts, axis=0),
                                   rtol=1e-13, atol=1e-16)
    for key in ("jammed_peak_force_N", "jammed_loop_energy_J", "jammed_break_force_N",
                "jammed_elastic_stiffness_N_per_m", "unjammed_end_force_N"):
        ref = np.array([flat_metrics(c)[key] for c in runs], dtype=float)
        np.testing.assert_allclose(r.metrics[key], ref, rtol=1e-13, atol=1e-16)


def test_the_band_holds_a_window_of_samples_not_every_run():
    """Peak memory of the explorer's band (256 runs) is bounded by one window of the engine's,
    not by the runs x samples: 256 x 2 x 4,001 time series are about 100 MB (issue 18.1)."""
    import tracemalloc

    from scalejam_core import _engine

    s = Scenario.from_preset("bending-bent").with_steps(2000).with_values({"cycles": 2})
    robustness(s.with_steps(50), n=16)  # imports and compiled code, outside the measure
    ns = s.protocol.n_samples
    # a window's outputs (<= 64 bytes a run-sample), the band and its copy (2 x 2 x 5 rows),
    # the nominal run's series (<= 100 bytes a sample), and 4 MB for the rest
    bound = _engine.BAND_CELLS * 64 + 2 * 2 * 5 * ns * 8 + 100 * ns + 4 * 2**20
    assert 256 * 2 * ns * 64 > 4 * bound  # the runs' own series would not fit
    tracemalloc.start()
    try:
        r = robustness(s, n=256)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert r.valid.all() and r.force_band["jammed"].shape == (5, ns)
    assert peak < bound, f"{peak / 2**20:.1f} MB"


def test_a_stopped_band_stops_between_windows(monkeypatch):
    """A band whose caller stops wanting it (a closed tab) ends at the next window, not after
    every run: ``stopped`` is asked before each window and True raises InterruptedError."""
    from scalejam_core import _engine

    monkeypatch.setattr(_engine, "BAND_CELLS", 16 * 2 * 50, raising=False)  # windows of 50
    s = Scenario.from_preset("tension").with_steps(200).with_values({"cycles": 2})
    asked: list[int] = []

    def stopped() -> bool:
        asked.append(1)
        return len(asked) > 2  # the first two windows run, the third is refused

    with pytest.raises(InterruptedError, match="stopped at sample 100 of 401"):
        robustness(s, n=16, stopped=stopped)
    assert len(asked) == 3
    assert robustness(s, n=16, stopped=lambda: False).valid.all()  # never stopped: a band


@pytest.mark.parametrize(("kw", "match"), [
    ({"n": 100}, r"n = 100 must be a power of 2"),
    ({"band": 1.5}, r"band of mu_s = 1.5 is out of range"),
    ({"names": ("zeta",)}, r"'zeta' cannot be varied here"),
    ({"names": ()}, r"names is empty"),
    ({"percentiles": (5, 150)}, r"percentiles = \(5, 150\) must lie in \[0, 100\]"),
])
def test_robustness_refuses_bad_requests(kw, match):
    with pytest.raises(ValueError, match=match):
        robustness(Scenario.from_preset("tension").with_steps(50), **kw)
