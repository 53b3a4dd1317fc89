"""Sweeps: the spec, the result file (names, units, values), chunking, resume, the CLI, maps."""

from __future__ import annotations

import io
import json
import math
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from scalejam_core import batch
from scalejam_core.cli import main
from scalejam_core.results import flat_metrics
from scalejam_core.scenario import Scenario
from scalejam_core.studies import design_map, map_range, parse_spec, run_sweep
from scalejam_core.studies.dataset import metric_names
from scalejam_core.studies.spec import MAX_DESIGNS, load_spec
from scalejam_core.studies.sweep import InProcess, SweepPlan, sidecars

SMALL = (1, 100_000)  # chunk sizes allowed in these tests (the CLI's floor is 10,000)
SPEC = {"preset": "bending-bent", "set": {"d_s": 40}, "option": {"return_limit": "cone"},
        "grid": {"f_t": [0, 5, 3], "alpha": [30, 60, 4]},
        "sample": {"method": "sobol", "n": 8, "seed": 3,
                   "ranges": {"mu_s": [0.03, 0.1], "mu_c": [0.005, 0.08]}},
        "steps": 64}


def _run(tmp_path: Path, doc=SPEC, chunk=10, name="r.nc", **kw):
    out = tmp_path / name
    summary = run_sweep(parse_spec(doc), out, chunk=chunk, chunk_range=SMALL, progress=None, **kw)
    return summary, out


def _cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


# --- the spec ----------------------------------------------------------------------------------


@pytest.mark.parametrize(("change", "match"), [
    ({"nope": 1}, r"unknown key 'nope'"),
    ({"preset": "bent"}, r"preset = 'bent' is not one of"),
    ({"grid": {"zeta": [0, 1, 2]}}, r"grid: unknown parameter 'zeta'"),
    ({"grid": {"f_t": [0, 5]}}, r"grid.f_t = \[0, 5\] must be \[start, stop, count\]"),
    ({"grid": {"f_t": [0, 5000, 3]}}, r"grid.f_t stop = 5000 N is out of range"),
    ({"grid": {"alpha": [20, 95, 3]}}, r"grid.alpha stop = .* \(95 deg\) is out of range"),
    ({"grid": {"f_t": [0, 5, 0]}}, r"grid.f_t count = 0 must be a whole number in \[1, 100,000\]"),
    ({"grid": {"f_t": [0, 5, 2.5]}}, r"grid.f_t count = 2.5 must be a whole number"),
    ({"grid": {"f_t": [0, 5, 1]}}, r"a count of 1 needs start == stop"),
    ({"grid": {"d_s": [30, 50, 3]}}, r"grid.d_s: d_s is also in set"),
    ({"grid": {"cycles": [1, 2, 3]}}, r"grid.cycles .* not whole numbers"),
    ({"sample": {"n": 8, "ranges": {"mu_s": [0.0, 3.0]}}}, r"sample.ranges.mu_s hi = 3 is out"),
    ({"sample": {"n": 8, "ranges": {"mu_s": [0.1, 0.05]}}}, r"lo must be below hi"),
    ({"sample": {"n": 8, "ranges": {"f_t": [1, 2]}}}, r"sample.ranges.f_t: f_t is also in grid"),
    ({"sample": {"n": 8, "ranges": {"cycles": [1, 2]}}}, r"cycles is a whole number"),
    ({"sample": {"n": 100, "ranges": {"mu_s": [0.03, 0.1]}}}, r"use 64 or 128 \(or method lhs\)"),
    ({"sample": {"n": 8, "method": "halton", "ranges": {"mu_s": [0.03, 0.1]}}},
     r"sample.method = 'halton' is not one of: sobol, lhs, uniform"),
    ({"sample": {"n": 2**21, "ranges": {"mu_s": [0.03, 0.1]}}}, r"sample.n = 2097152 must be"),
    ({"sample": {"ranges": {"mu_s": [0.03, 0.1]}}}, r"sample.n is missing"),
    ({"sample": {"n": 8, "ranges": {}}}, r"sample.ranges is empty"),
    ({"steps": 3}, r"steps: protocol.steps_per_cycle|steps: steps = 3 is out of range"),
    ({"steps": "sometimes"}, r"steps: steps = 'sometimes' must be 'auto'"),
    ({"set": {"mu_c": 0.5}}, r"set: friction.mu_c = 0.5 must not exceed friction.mu_s"),
    ({"option": {"return_limit": "wall"}}, r"option: option return_limit = 'wall' is not one"),
    ({"grid": {}, "sample": None}, r"sample must be an object"),
])
def test_bad_specs_are_refused_with_the_key_named(change, match):
    doc = {**SPEC, **change}
    with pytest.raises(ValueError, match=match):
        parse_spec(doc)


def test_a_spec_over_the_design_limit_is_refused():
    doc = {"preset": "tension", "grid": {"f_t": [0, 20, 10_000], "alpha": [20, 60, 10_000]}}
    with pytest.raises(ValueError, match=rf"10,000 x 10,000 = 100,000,000 designs is over the "
                                         rf"limit of {MAX_DESIGNS:,}"):
        parse_spec(doc)


def test_spec_files_json_and_toml(tmp_path):
    p = tmp_path / "s.json"
    p.write_text(json.dumps(SPEC))
    assert load_spec(p).n_designs == 3 * 4 * 8
    t = tmp_path / "s.toml"
    t.write_text('preset = "tension"\nsteps = 100\n[grid]\nf_t = [0, 10, 5]\n')
    assert load_spec(t).shape == (5,)
    bad = tmp_path / "b.json"
    bad.write_text('{"preset": "tension", "preset": "tension"}')
    with pytest.raises(ValueError, match="key 'preset' appears more than once"):
        load_spec(bad)
    bad.write_text('{"preset": "tension", "grid": {"f_t": [0, NaN, 3]}}')
    with pytest.raises(ValueError, match=r"grid.f_t\[1\] is not a finite number"):
        load_spec(bad)


def test_samples_are_seeded_and_inside_their_ranges():
    for method in ("sobol", "lhs", "uniform"):
        doc = {"preset": "tension", "sample": {"method": method, "n": 64, "seed": 11,
                                               "ranges": {"mu_s": [0.03, 0.1], "alpha": [30, 60]}}}
        a, b = parse_spec(doc).sample.draw(), parse_spec(doc).sample.draw()
        np.testing.assert_array_equal(a, b)
        assert a.shape == (64, 2)
        assert (a[:, 0] >= 0.03).all() and (a[:, 0] <= 0.1).all()
        assert (a[:, 1] >= 30).all() and (a[:, 1] <= 60).all()
        other = {**doc, "sample": {**doc["sample"], "seed": 12}}
        assert not np.array_equal(a, parse_spec(other).sample.draw())


# --- the result --------------------------------------------------------------------------------


def test_result_layout_units_and_attributes(tmp_path):
    summary, out = _run(tmp_path)
    assert summary.n_designs == 96 and summary.chunks_run == 10
    with xr.open_dataset(out, engine="scipy") as ds:
        assert dict(ds.sizes) == {"f_t": 3, "alpha": 4, "sample": 8}
        assert list(ds["f_t"].values) == [0.0, 2.5, 5.0]
        assert ds["alpha"].attrs["units"] == "deg" and ds["f_t"].attrs["units"] == "N"
        assert ds["mu_s"].dims == ("sample",) and "mu_s" in ds.coords
        assert ds["alpha"].attrs["si_scale"] == pytest.approx(math.pi / 180)
        for name in metric_names():
            assert ds[name].dims == ("f_t", "alpha", "sample")
        assert ds["jammed_peak_force_N"].attrs["units"] == "N"
        assert ds["ratio_elastic_stiffness"].attrs["units"] == "1"
        assert ds["jammed_elastic_stiffness_N_per_m"].attrs["units"] == "N/m"
        assert ds["jammed_loop_energy_J"].attrs["units"] == "J"
        assert ds["jammed_self_locking"].dtype == bool and ds["valid"].dtype == bool
        assert json.loads(ds.attrs["spec"])["grid"] == SPEC["grid"]
        assert ds.attrs["scalejam_version"] and ds.attrs["created_utc"].endswith("Z")
        assert (ds["steps_per_cycle"].values[ds["valid"].values] == 64).all()
        # mu_c > mu_s at some sample points: masked, with their reason, never a crash
        reason = ds["invalid_reason"].values
        mu_s, mu_c = ds["mu_s"].values, ds["mu_c"].values
        assert (reason[..., mu_c > mu_s] == batch.INVALID_REASONS.index("mu_c > mu_s")).all()
        assert np.isnan(ds["jammed_peak_force_N"].values[..., mu_c > mu_s]).all()
        assert 0 < (mu_c > mu_s).sum() < 8
        assert summary.invalid == {"mu_c > mu_s": int((mu_c > mu_s).sum()) * 12}


def test_every_value_equals_the_single_run(tmp_path):
    _, out = _run(tmp_path)
    base = parse_spec(SPEC).scenario
    with xr.open_dataset(out, engine="scipy") as ds:
        for i, j, k in [(0, 0, 0), (1, 2, 5), (2, 3, 7), (2, 1, 2)]:
            cell = ds.isel(f_t=i, alpha=j, sample=k)
            values = {n: float(cell[n]) for n in ("f_t", "alpha", "mu_s", "mu_c")}
            if values["mu_c"] > values["mu_s"]:
                assert not bool(cell["valid"])
                continue
            ref = flat_metrics(base.with_values(values).run())
            for key, want in ref.items():
                got = cell[key].item()
                if want is None:
                    assert math.isnan(got), key
                elif isinstance(want, bool):
                    assert got is want
                else:
                    assert got == pytest.approx(want, rel=1e-12, abs=0.0), key


def test_values_agree_with_the_simulate_command(tmp_path):
    doc = {"preset": "tension", "grid": {"f_t": [2, 14, 4], "d_s": [30, 45, 3]},
           "option": {"coulomb_base": "as-printed"}, "steps": 300}
    _, out = _run(tmp_path, doc, chunk=5)
    with xr.open_dataset(out, engine="scipy") as ds:
        for i, j in [(0, 0), (3, 2), (1, 1)]:
            cell = ds.isel(f_t=i, d_s=j)
            code, text, _ = _cli(["simulate", "tension", "--option", "coulomb_base=as-printed",
                                  "--steps", "300", "--json",
                                  "--set", f"f_t={float(cell['f_t'])!r}",
                                  "--set", f"d_s={float(cell['d_s'])!r}"])
            assert code == 0
            doc_ = json.loads(text)
            for tag in ("jammed", "unjammed"):
                for key, want in doc_[tag].items():
                    got = cell[f"{tag}_{key}"].item()
                    if want is None:
                        assert math.isnan(got)
                    elif not isinstance(want, bool):
                        assert got == pytest.approx(want, rel=1e-9, abs=0.0), (tag, key)
            for key, want in doc_["ratios"].items():
                got = cell[f"ratio_{key}"].item()
                assert math.isnan(got) if want is None else got == pytest.approx(want, rel=1e-9)


def test_chunk_size_does_not_change_the_numbers(tmp_path):
    _, a = _run(tmp_path, chunk=7, name="a.nc")
    _, b = _run(tmp_path, chunk=1000, name="b.nc")
    with xr.open_dataset(a, engine="scipy") as da, xr.open_dataset(b, engine="scipy") as db:
        for name in metric_names():
            np.testing.assert_array_equal(da[name].values, db[name].values)


def test_automatic_steps_are_recorded_per_design(tmp_path):
    doc = {"preset": "tension", "grid": {"f_t": [0, 10, 3]}, "steps": "auto"}
    _, out = _run(tmp_path, doc)
    with xr.open_dataset(out, engine="scipy") as ds:
        steps = ds["steps_per_cycle"].values
        assert ds["converged"].values.all()
        for i, f_t in enumerate(ds["f_t"].values):
            cmp = Scenario.from_preset("tension").with_values({"f_t": float(f_t)}).run()
            assert steps[i] == cmp.resolution.steps_per_cycle
            assert ds["jammed_peak_force_N"].values[i] == pytest.approx(
                cmp.jammed.metrics.peak_force_N, rel=1e-12)


# --- resume ------------------------------------------------------------------------------------


class _StopAfter(InProcess):
    """In-process, but Ctrl-C arrives after ``n`` chunks (deterministically)."""

    def __init__(self, n):
        super().__init__()
        self.n = n

    def map_unordered(self, plan, chunks):
        for i, item in enumerate(super().map_unordered(plan, chunks)):
            if i == self.n:
                raise KeyboardInterrupt
            yield item


def test_interrupt_leaves_a_file_that_resume_finishes(tmp_path):
    out = tmp_path / "r.nc"
    spec = parse_spec(SPEC)
    err = io.StringIO()
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, executor=_StopAfter(3), chunk=10, chunk_range=SMALL, progress=err)
    partial, journal = sidecars(out)
    assert not out.exists() and partial.exists() and journal.exists()
    assert "--resume" in err.getvalue()
    assert journal.read_text().splitlines()[1:] == ["0", "1", "2"]
    with pytest.raises(ValueError, match=r"holds an unfinished sweep: pass --resume"):
        run_sweep(spec, out, chunk=10, chunk_range=SMALL, progress=None)
    with pytest.raises(ValueError, match=r"started from another spec, chunk size"):
        run_sweep(spec, out, chunk=11, chunk_range=SMALL, progress=None, resume=True)
    with journal.open("a") as fh:
        fh.write("3")  # a line cut short by a crash: chunk 3 is not counted as done
    summary = run_sweep(spec, out, chunk=10, chunk_range=SMALL, progress=None, resume=True)
    assert (summary.chunks_resumed, summary.chunks_run) == (3, 7)
    assert not journal.exists()
    assert out.exists() and not partial.exists() and not journal.exists()
    ref = tmp_path / "ref.nc"
    run_sweep(spec, ref, chunk=10, chunk_range=SMALL, progress=None)
    with xr.open_dataset(out, engine="scipy") as a, xr.open_dataset(ref, engine="scipy") as b:
        for name in (*metric_names(), "valid", "invalid_reason", "steps_per_cycle"):
            np.testing.assert_array_equal(a[name].values, b[name].values)
        for name in ("f_t", "alpha", "mu_s", "mu_c"):
            np.testing.assert_array_equal(a[name].values, b[name].values)


def test_resume_refuses_a_damaged_partial_file(tmp_path):
    out = tmp_path / "r.nc"
    spec = parse_spec(SPEC)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, executor=_StopAfter(1), chunk=10, chunk_range=SMALL, progress=None)
    partial, _ = sidecars(out)
    data = bytearray(partial.read_bytes())
    data[10] ^= 0xFF
    partial.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="does not have this sweep's header"):
        run_sweep(spec, out, chunk=10, chunk_range=SMALL, progress=None, resume=True)


# --- the command line --------------------------------------------------------------------------


def test_cli_sweep_writes_the_file_with_progress(tmp_path):
    spec = tmp_path / "s.json"
    spec.write_text(json.dumps({"preset": "tension", "grid": {"f_t": [0, 20, 12_000]},
                                "steps": 16}))
    out = tmp_path / "r.nc"
    code, text, err = _cli(["sweep", str(spec), "--out", str(out), "--chunk", "10000"])
    assert code == 0, err
    assert "12,000 designs (2 chunk(s) run, 0 resumed)" in text
    assert "designs/s" in err and "left" in err and "100%" in err
    with xr.open_dataset(out, engine="scipy") as ds:
        assert ds.sizes["f_t"] == 12_000 and bool(ds["valid"].all())


@pytest.mark.parametrize(("argv", "match"), [
    (["--chunk", "10"], r"chunk = 10 designs is out of range; valid \[10,000, 100,000\]"),
    (["--out", "r.csv"], r"give a file name ending in .nc \(netCDF\) or .zarr"),
    (["--out", "no/such/dir/r.nc"], r"directory 'no/such/dir' does not exist"),
    (["--scheduler", "http://x"], r"must be an address such as tcp://127.0.0.1:8786"),
])
def test_cli_sweep_errors_are_one_line(tmp_path, monkeypatch, argv, match):
    import re

    monkeypatch.chdir(tmp_path)
    Path("s.json").write_text(json.dumps({"preset": "tension", "grid": {"f_t": [0, 20, 5]},
                                          "steps": 16}))
    args = ["sweep", "s.json", "--out", "r.nc", *argv]
    if argv[0] == "--out":
        args = ["sweep", "s.json", *argv]
    code, _, err = _cli(args)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("scalejam: error: ")
    assert re.search(match, err), err


def test_cli_bad_spec_file_is_one_line(tmp_path):
    spec = tmp_path / "s.json"
    spec.write_text(json.dumps({"preset": "tension", "grid": {"zeta": [0, 1, 2]}}))
    code, _, err = _cli(["sweep", str(spec), "--out", str(tmp_path / "r.nc")])
    assert code == 2 and "unknown parameter 'zeta'" in err and err.count("\n") == 1
    code, _, err = _cli(["sweep", str(tmp_path / "missing.json"), "--out", "r.nc"])
    assert code == 2 and "No such file" in err


def test_cli_ctrl_c_exits_130_and_says_how_to_resume(tmp_path, monkeypatch):
    from scalejam_core.studies import sweep as sweep_mod

    spec = tmp_path / "s.json"
    spec.write_text(json.dumps({"preset": "tension", "grid": {"f_t": [0, 20, 25_000]},
                                "steps": 8}))
    out = tmp_path / "r.nc"
    monkeypatch.setattr(sweep_mod, "InProcess", lambda: _StopAfter(1))
    code, _, err = _cli(["sweep", str(spec), "--out", str(out), "--chunk", "10000"])
    assert code == 130 and "--resume" in err and "interrupted" in err
    monkeypatch.undo()
    code, text, err = _cli(["sweep", str(spec), "--out", str(out), "--chunk", "10000",
                            "--resume", "--no-progress"])
    assert code == 0 and "(2 chunk(s) run, 1 resumed)" in text and err == ""


def test_cli_plot_heat_map_line_and_errors(tmp_path):
    _, out = _run(tmp_path)
    html = tmp_path / "map.html"
    code, text, err = _cli(["plot", str(out), "--x", "alpha", "--y", "f_t", "--metric",
                            "ratio_peak_force", "--out", str(html)])
    assert code == 0, err
    assert text.startswith("wrote heat map of ratio_peak_force")
    page = html.read_text()
    assert page.count("* plotly.js v") == 1  # the library, embedded once: opens offline
    assert '"type":"heatmap"' in page and "ratio_peak_force (mean over sample)" in page
    code, _, err = _cli(["plot", str(out), "--x", "f_t", "--metric", "jammed_peak_force_N",
                         "--at", "alpha=45", "--reduce", "max", "--out", str(tmp_path / "l.html")])
    assert code == 0, err
    assert "(max over sample)" in (tmp_path / "l.html").read_text()
    code, _, err = _cli(["plot", str(out), "--x", "beta", "--metric", "ratio_peak_force",
                         "--out", str(tmp_path / "x.html")])
    assert code == 2 and "'beta' is not a dimension or coordinate" in err
    code, _, err = _cli(["plot", str(out), "--x", "f_t", "--metric", "nope",
                         "--out", str(tmp_path / "x.html")])
    assert code == 2 and "metric = 'nope' is not in the result" in err
    code, _, err = _cli(["plot", str(tmp_path / "none.nc"), "--x", "f_t", "--metric", "x",
                         "--out", str(tmp_path / "x.html")])
    assert code == 2 and "no such file" in err


# --- the explorer's design map -----------------------------------------------------------------


def test_design_map_around_the_current_design():
    s = Scenario.from_preset("bending-bent").with_steps(200)
    m = design_map(s, "alpha", "f_t", n=(7, 5))
    assert m.values["ratio_peak_force"].shape == (5, 7)
    assert m.current == (pytest.approx(50.0), pytest.approx(1.5))
    assert m.x_values[0] <= 50.0 <= m.x_values[-1] and m.y_values[0] <= 1.5 <= m.y_values[-1]
    assert (m.x_values[0], m.x_values[-1]) == map_range(s, "alpha") == (10.0, 90.0)
    assert m.x_unit == "deg" and m.steps_per_cycle == 200
    i, j = 3, 4
    cell = s.with_values(m.cell_values(i, j))
    ref = flat_metrics(cell.run())
    for key in ("jammed_peak_force_N", "ratio_peak_force", "ratio_elastic_stiffness"):
        want = ref[key]
        got = m.values[key][i, j]
        assert math.isnan(got) if want is None else got == pytest.approx(want, rel=1e-12)


def test_a_map_cell_reads_the_same_in_its_box_its_link_and_its_hover():
    # alpha 60-80 deg in 4 columns: linspace gives 66.66666666666667, which a click wrote into
    # the box and the link; the grid's inner values carry two digits finer than its spacing.
    s = Scenario.from_preset("bending-bent").with_steps(50)
    m = design_map(s, "alpha", "E_sc", n=(4, 5), x_range=(60.0, 80.0))
    assert m.x_values.tolist() == [60.0, 66.67, 73.33, 80.0]
    # E_sc's default axis is +-50% of 0.8085 GPa: 0.40424999999999994 to 1.2127499999999998
    lo, hi = map_range(s, "E_sc")
    assert m.y_values.tolist() == [0.405, 0.606, 0.808, 1.011, 1.212]
    assert lo <= m.y_values[0] and m.y_values[-1] <= hi
    assert s.with_values(m.cell_values(0, 2)).value("alpha") == 73.33
    step = np.diff(m.x_values)  # still evenly spaced to within 1% of a step
    assert np.ptp(step) <= 0.01 * step.mean()


def test_design_map_masks_invalid_cells_and_refuses_bad_axes():
    s = Scenario.from_preset("tension").with_steps(50)
    m = design_map(s, "mu_s", "mu_c", n=6)
    below = m.y_values[:, None] > m.x_values[None, :]  # mu_c > mu_s
    assert (~m.valid[below]).all() and m.valid[~below].all()
    assert np.isnan(m.values["jammed_peak_force_N"][below]).all()
    assert m.reason_text(*np.argwhere(below)[0]) == "mu_c > mu_s"
    with pytest.raises(ValueError, match="x and y are both 'f_t'"):
        design_map(s, "f_t", "f_t")
    with pytest.raises(ValueError, match="y = 'zeta' is not a setting"):
        design_map(s, "f_t", "zeta")
    with pytest.raises(ValueError, match=r"n \(x\) = 1 is out of range"):
        design_map(s, "f_t", "alpha", n=(1, 5))


def test_sweep_plan_numbers_designs_row_major():
    plan = SweepPlan.from_spec(parse_spec(SPEC), chunk=10, chunk_range=SMALL)
    assert plan.shape == (3, 4, 8) and plan.n_chunks == 10 and plan.bounds(9) == (90, 96)
    cols = plan.display_columns(0, 96)
    assert cols["f_t"][:32].tolist() == [0.0] * 32 and cols["f_t"][32] == 2.5
    assert cols["alpha"][:8].tolist() == [30.0] * 8 and cols["alpha"][8] == 40.0
    np.testing.assert_array_equal(cols["mu_s"][:8], plan.sample[:, 0])
    si = plan.columns(0, 96)
    np.testing.assert_array_equal(si["alpha"], cols["alpha"] * (math.pi / 180.0))


def test_sweep_benchmark_runs(tmp_path):
    """The benchmark's smoke run (its figures are quoted from full runs, not asserted)."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, str(root / "benchmarks" / "bench_sweep.py"), "--quick",
                        "--json", str(out)], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    assert "simulate_batch" in r.stdout and "peak RSS" in r.stdout and "design map" in r.stdout
    doc = json.loads(out.read_text())
    assert set(doc) == {"throughput", "sweep", "map"} and "dask" in doc["sweep"]


def test_zarr_result_or_how_to_install_it(tmp_path, monkeypatch):
    """With the zarr extra the store holds the netCDF's values; without it, one clear line."""
    import importlib.util

    monkeypatch.chdir(tmp_path)
    Path("s.json").write_text(json.dumps({"preset": "tension", "grid": {"f_t": [0, 20, 50]},
                                          "steps": 32}))
    code, text, err = _cli(["sweep", "s.json", "--out", "r.zarr", "--no-progress"])
    assert code != 0 or "50 designs" in text
    if importlib.util.find_spec("zarr") is None:
        assert code == 2 and "pip install 'scalejam[zarr]'" in err
        return
    assert code == 0, err
    assert not Path("r.zarr.partial").exists() and not Path("r.zarr.journal").exists()
    assert _cli(["sweep", "s.json", "--out", "r.nc", "--no-progress"])[0] == 0
    with xr.open_dataset("r.zarr", engine="zarr") as z, xr.open_dataset("r.nc",
                                                                        engine="scipy") as n:
        assert z.attrs["spec"] == n.attrs["spec"]
        for name in (*metric_names(), "valid", "f_t"):
            np.testing.assert_array_equal(z[name].values, n[name].values)
    code, _, err = _cli(["plot", "r.zarr", "--x", "f_t", "--metric", "ratio_peak_force",
                         "--out", "p.html"])
    assert code == 0, err
    Path("notzarr.zarr").mkdir()
    code, _, err = _cli(["sweep", "s.json", "--out", "notzarr.zarr"])
    assert code == 2 and "exists and is not a zarr store" in err
