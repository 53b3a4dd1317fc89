"""Fitting measured cycles: recovery of known parameters, the doubt reported, stops, the CLI.

The recovery tests make "measurements" from the model itself at parameters that differ from the
preset, add Gaussian noise of 1% of each curve's peak force (seeded), and fit from the preset's
values. Over 20 seeds each true value must lie inside its 95% interval at least 17 times, and
every estimate must be within 5% of the truth. The curves have 2,000 samples per cycle, the
paper's step count (the Eq. (19) cycle, t_f = 120 s); the bent-module case measures eight
cycles jammed and one unjammed, because friction carries a fifth of the bending force there
(see test_bending_recovery_mu_s_and_k_B).
"""

from __future__ import annotations

import itertools
import json
import math
import os
import re
import subprocess
import sys
import threading
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from scalejam_core import Measurement, SampledProtocol, Scenario, fit, simulate
from scalejam_core.cli import main
from scalejam_core.fit import CORRELATION_LIMIT, FitResult, IntervalMethod, Loss, fit_bounds
from scalejam_core.paramfile import loads as load_parameter_file

ROOT = Path(__file__).resolve().parents[1]
SEEDS = range(20)
NOISE = 0.01  # of each curve's peak |force|


def cycles(scenario: Scenario, n_per_cycle: int = 2000, n_cycles: int = 1
           ) -> SampledProtocol:
    """The scenario's Eq. (19) sinusoid, sampled as a bench would (both ends included)."""
    p = scenario.protocol
    t = np.linspace(0.0, n_cycles * p.period, n_cycles * n_per_cycle + 1)
    x = p.amplitude * (1.0 - np.cos(2.0 * np.pi * t / p.period))
    return SampledProtocol(t, x)


def measure(truth: Scenario, tensions: dict[float, SampledProtocol], seed: int,
            noise: float = NOISE) -> Measurement:
    """The model at ``truth`` over each protocol and tension, plus seeded Gaussian noise."""
    rng = np.random.default_rng(seed)
    x, f, t, w = [], [], [], []
    for ft, proto in tensions.items():
        force = simulate(truth.design, proto, wire_tension=ft).force
        f.append(force + rng.normal(0.0, noise * np.max(np.abs(force)), force.size))
        x.append(proto.x)
        t.append(proto.t)
        w.append(np.full(force.size, ft))
    return Measurement.from_arrays(np.concatenate(x), np.concatenate(f), t_s=np.concatenate(t),
                                   wire_tension_N=np.concatenate(w))


def recovery(preset: str, truth_values: dict[str, float],
             tensions: dict[float, SampledProtocol] | None = None, n_cycles: int = 1,
             **kw: object) -> tuple[dict[str, int], dict[str, float], list[FitResult]]:
    """Coverage counts and worst relative errors over SEEDS."""
    start = Scenario.from_preset(preset)
    truth = start.with_values(truth_values)
    if tensions is None:
        tensions = {start.design.load.f_t: cycles(start, n_cycles=n_cycles)}
    covered = dict.fromkeys(truth_values, 0)
    worst = dict.fromkeys(truth_values, 0.0)
    results = []
    for seed in SEEDS:
        result = fit(measure(truth, tensions, seed), start, list(truth_values), seed=seed, **kw)
        assert result.converged, result.message
        results.append(result)
        for p in result.parameters:
            true = truth_values[p.name]
            assert p.ci95 is not None and p.stderr is not None
            covered[p.name] += p.ci95[0] <= true <= p.ci95[1]
            worst[p.name] = max(worst[p.name], abs(p.value / true - 1.0))
    return covered, worst, results


def assert_recovered(covered: dict[str, int], worst: dict[str, float]) -> None:
    for name, count in covered.items():
        assert count >= 17, f"{name}: true value inside its 95% interval in {count} of 20 " \
                            f"fits ({covered}, worst {worst})"
        assert worst[name] < 0.05, f"{name}: an estimate is {worst[name]:.1%} off ({worst})"


def test_tension_recovery_mu_s_and_mu_c():
    covered, worst, results = recovery("tension", {"mu_s": 0.036, "mu_c": 0.02})
    assert_recovered(covered, worst)
    # the values were moved from the preset's (0.03, 0.01), and the fits start there
    assert all(r.parameter("mu_s").start == 0.03 for r in results)
    assert all(r.r2 is not None and r.r2 > 0.99 for r in results)


def test_bending_recovery_mu_s_and_k_B():
    """The bent module (r_0 = 30 mm): eight jammed cycles at 1.5 N and one unjammed cycle.

    In bending the scales carry about 0.14 N of the 0.65 N peak, so 1% noise on one jammed
    2,000-sample cycle leaves mu_s uncertain by 3% (and correlated with k_B, |r| = 0.95, which
    the fit warns about): 5% cannot hold for 20 seeds out of so little. The unjammed cycle
    fixes k_B on its own, and eight jammed cycles bring mu_s to 1.7%. Two starts instead of six
    keep the twenty 18,000-point fits to seconds (on seeds 0-4 six starts and two gave mu_s
    within 1.1% of each other, under one standard error).
    """
    start = Scenario.from_preset("bending-bent")
    tensions = {1.5: cycles(start, n_cycles=8), 0.0: cycles(start)}
    covered, worst, _ = recovery("bending-bent", {"mu_s": 0.036, "k_B": 40.0}, tensions,
                                 starts=2)
    assert_recovered(covered, worst)


def test_joint_fit_of_three_tensions():
    start = Scenario.from_preset("tension")
    proto = cycles(start)
    tensions = {3.0: proto, 6.0: proto, 10.0: proto}
    covered, worst, results = recovery("tension", {"mu_s": 0.036, "mu_c": 0.02}, tensions)
    assert_recovered(covered, worst)
    r = results[0]
    assert [c.wire_tension_N for c in r.curves] == [3.0, 6.0, 10.0]
    assert r.n_points == 3 * proto.n_samples
    # the curves at higher tension carry more force and more noise: each has its own RMSE
    rmse = [c.rmse_N for c in r.curves]
    assert rmse[0] < rmse[1] < rmse[2]


def single_tension_fit(free, truth_values, seed=0, **kw):
    start = Scenario.from_preset("tension")
    truth = start.with_values(truth_values)
    data = measure(truth, {10.0: cycles(start)}, seed)
    return fit(data, start, free, seed=seed, **kw), data, start


def test_mu_s_and_alpha_from_one_curve_cannot_be_told_apart():
    result, _, _ = single_tension_fit(["mu_s", "alpha"], {"mu_s": 0.036, "alpha": 52.0})
    r = result.correlation[0][1]
    assert r is not None and abs(r) > CORRELATION_LIMIT
    assert any(w.startswith("mu_s and alpha cannot be told apart (|r| = ") and
               w.endswith(f" > {CORRELATION_LIMIT})") for w in result.warnings), result.warnings
    # and a well-posed pair does not warn
    good, _, _ = single_tension_fit(["mu_s", "mu_c"], {"mu_s": 0.036, "mu_c": 0.02})
    assert not any("told apart" in w for w in good.warnings)


def test_a_parameter_without_effect_is_named_and_left_at_its_start():
    # the tension case does not use the scales' Young modulus (only G_sc, through k_sc)
    result, _, start = single_tension_fit(["mu_s", "E_sc"], {"mu_s": 0.036})
    e = result.parameter("E_sc")
    assert e.stderr is None and e.ci95 is None and e.value == start.value("E_sc")
    assert any(w.startswith("E_sc has no effect") for w in result.warnings)
    assert result.parameter("mu_s").stderr is not None
    assert result.correlation[0][1] is None


def test_fitted_scenario_runs_and_reproduces_the_fitted_curve():
    result, data, start = single_tension_fit(["mu_s", "mu_c"], {"mu_s": 0.036, "mu_c": 0.02})
    sc = result.scenario
    assert sc.preset == start.preset and sc.value("mu_s") == result.parameter("mu_s").value
    assert set(sc.changes()) == {"mu_s", "mu_c"}
    curve = data.curves[0]
    model = simulate(sc.design, curve.protocol(120.0), wire_tension=10.0).force
    np.testing.assert_allclose(result.curves[0].force_model_N, model, rtol=0, atol=1e-12)
    res = result.curves[0].residual_N
    assert result.rmse_N == pytest.approx(float(np.sqrt(np.mean(res ** 2))))
    # saved, loaded, the same scenario
    from scalejam_core.paramfile import dumps
    assert load_parameter_file(dumps(sc)).scenario.digest() == sc.digest()


def test_progress_reports_evaluations_and_the_best_cost():
    calls = []
    result, _, _ = single_tension_fit(["mu_s", "mu_c"], {"mu_s": 0.036, "mu_c": 0.02},
                                      progress=lambda n, c: calls.append((n, c)))
    assert calls, "progress was never called"
    assert calls[-1][0] == result.n_evaluations
    assert calls[-1][1] == pytest.approx(result.cost)
    evals = [n for n, _ in calls]
    assert evals == sorted(evals)


def start_rmse(start: Scenario, data: Measurement) -> float:
    c = data.curves[0]
    model = simulate(start.design, c.protocol(120.0), wire_tension=c.wire_tension_N).force
    return float(np.sqrt(np.mean((model - c.force_N) ** 2)))


@pytest.mark.parametrize("how", ["callable", "ctrl-c"])
def test_a_stopped_fit_returns_the_best_so_far(how):
    calls = {"n": 0}

    def cancel() -> bool:  # asked before every model evaluation
        calls["n"] += 1
        if calls["n"] == 40:
            if how == "ctrl-c":
                raise KeyboardInterrupt
            return True
        return False

    result, data, start = single_tension_fit(["mu_s", "mu_c"], {"mu_s": 0.036, "mu_c": 0.02},
                                             cancel=cancel)
    assert result.stopped and not result.converged
    assert result.n_evaluations == 39
    word = "interrupted (Ctrl-C)" if how == "ctrl-c" else "cancelled"
    assert any(word in w for w in result.warnings), result.warnings
    assert all(p.stderr is None and math.isfinite(p.value) for p in result.parameters)
    # the best so far is at least as good as the start, and a scenario ready to run
    assert result.rmse_N <= start_rmse(start, data)
    assert result.scenario.value("mu_s") == result.parameter("mu_s").value
    result.scenario.run()


def test_cancel_with_an_event_set_from_another_thread():
    event = threading.Event()

    def progress(n, c):  # the first call comes with the first evaluation: set it from a thread
        if not event.is_set():
            setter = threading.Thread(target=event.set)
            setter.start()
            setter.join()  # set before the next evaluation asks: no timing involved

    result, data, start = single_tension_fit(["mu_s", "mu_c"], {"mu_s": 0.036, "mu_c": 0.02},
                                             cancel=event, progress=progress, starts=1000)
    assert result.stopped and result.n_evaluations == 1
    assert result.rmse_N <= start_rmse(start, data)
    assert any("cancelled" in w for w in result.warnings)


def test_a_design_the_model_refuses_costs_but_does_not_crash():
    # true mu_c just under mu_s: the search steps into mu_c > mu_s, which Design refuses
    result, _, _ = single_tension_fit(["mu_c"], {"mu_s": 0.03, "mu_c": 0.0295})
    assert result.converged
    assert result.parameter("mu_c").value == pytest.approx(0.0295, rel=0.05)
    assert result.parameter("mu_c").value <= 0.03


def test_robust_loss_resists_outliers():
    start = Scenario.from_preset("tension")
    truth = start.with_values(mu_s=0.036, mu_c=0.02)
    data = measure(truth, {10.0: cycles(start)}, seed=3)
    rng = np.random.default_rng(11)
    f = np.array(data.curves[0].force_N)
    bad = rng.choice(f.size, size=f.size // 20, replace=False)  # 5% of the points
    f[bad] += 0.3  # [N], a fifth of the peak
    spoiled = Measurement.from_arrays(data.curves[0].displacement_m, f,
                                      t_s=data.curves[0].t_s, wire_tension_N=10.0)
    plain = fit(spoiled, start, ["mu_s", "mu_c"])
    robust = fit(spoiled, start, ["mu_s", "mu_c"], loss="soft_l1")
    assert robust.loss is Loss.SOFT_L1 and robust.f_scale_N == pytest.approx(0.01 * f.max())
    err = {k: abs(robust.parameter(k).value / v - 1) for k, v in
           (("mu_s", 0.036), ("mu_c", 0.02))}
    err_plain = {k: abs(plain.parameter(k).value / v - 1) for k, v in
                 (("mu_s", 0.036), ("mu_c", 0.02))}
    assert max(err.values()) < 0.05, err
    assert max(err_plain.values()) > 2 * max(err.values()), (err_plain, err)


@pytest.mark.parametrize("method", ["profile", "bootstrap"])
def test_profile_and_bootstrap_intervals(method):
    kw = {"n_bootstrap": 60} if method == "bootstrap" else {}
    result, _, _ = single_tension_fit(["mu_s", "mu_c"], {"mu_s": 0.036, "mu_c": 0.02},
                                      interval=method, **kw)
    assert result.interval is IntervalMethod(method)
    for p in result.parameters:
        lo, hi = p.ci95
        jlo, jhi = p.ci95_jacobian
        assert lo < p.value < hi
        # nearly linear here: the three methods agree on the width to within a factor 1.5
        assert 1 / 1.5 < (hi - lo) / (jhi - jlo) < 1.5, (method, p)
    if method == "bootstrap":  # seeded: the same intervals again
        again, _, _ = single_tension_fit(["mu_s", "mu_c"], {"mu_s": 0.036, "mu_c": 0.02},
                                         interval=method, **kw)
        assert again.parameter("mu_s").ci95 == result.parameter("mu_s").ci95


def test_bounds_come_from_the_metadata_or_a_finite_range():
    sc = Scenario.from_preset("tension")
    b = {x.name: x for x in fit_bounds(sc, ["mu_s", "v_0", "E_sc", "sigma_s", "k_B"])}
    assert (b["mu_s"].lo, b["mu_s"].hi, b["mu_s"].reason) == (0.0, 2.0, "metadata")
    assert (b["v_0"].lo, b["v_0"].hi) == (1e-6, 1e-3) and b["v_0"].log  # the UI range
    assert b["E_sc"].lo == pytest.approx(5.39 / 100) and b["E_sc"].hi == pytest.approx(539)
    assert (b["sigma_s"].lo, b["sigma_s"].hi) == (-0.01, 0.01)
    assert (b["k_B"].lo, b["k_B"].hi) == (0.0, 1e4)
    given = fit_bounds(sc, ["mu_s"], {"mu_s": (0.01, 0.1)})[0]
    assert (given.lo, given.hi, given.reason) == (0.01, 0.1, "given")
    for box, words in (({"mu_s": (0.01, 3.0)}, "mu_s = [0.01, 3] must be"),
                       ({"mu_s": (0.04, 0.1)}, "does not hold the start value 0.03"),
                       ({"mu_c": (0.0, 0.1)}, "'mu_c' is not a free parameter")):
        with pytest.raises(ValueError, match=words.replace("[", r"\[").replace("]", r"\]")):
            fit_bounds(sc, ["mu_s"], box)


@pytest.mark.parametrize(("kw", "words"), [
    ({"free": ["mu_x"]}, "unknown parameter 'mu_x'"),
    ({"free": ["cycles"]}, "cycles is a whole number"),
    ({"free": ["mu_s", "mu_s"]}, "'mu_s' is given more than once"),
    ({"free": []}, "give one or more parameter names"),
    ({"free": ["r_0"]}, "r_0 = inf cannot be a start value"),
    ({"loss": "l2"}, "loss = 'l2' is not one of: linear, soft_l1, huber, cauchy"),
    ({"interval": "wald"}, "interval = 'wald' is not one of"),
    ({"starts": 0}, r"starts = 0 must be a whole number in \[1, 1000\]"),
    ({"f_scale": -1.0}, "f_scale = -1.0 N must be a positive number"),
])
def test_bad_fit_arguments_name_what_is_wrong(kw, words):
    start = Scenario.from_preset("tension")
    data = measure(start, {10.0: cycles(start, 200)}, 0)
    args = {"free": ["mu_s"], **kw}
    with pytest.raises(ValueError, match=words):
        fit(data, start, **args)


# --- the command line ------------------------------------------------------------------------

def write_csv(path: Path, data: Measurement, units: str = "mm") -> Path:
    factor = 1e3 if units == "mm" else 1.0
    lines = ["# synthetic bench test: the model plus 1% noise",
             f"t_s,displacement_{units},force_N,wire_tension_N"]
    for c in data.curves:
        for t, x, f in zip(c.t_s, c.displacement_m, c.force_N, strict=True):
            lines.append(f"{float(t)!r},{float(x) * factor!r},{float(f)!r},{c.wire_tension_N!r}")
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def bench_file(tmp_path_factory):
    start = Scenario.from_preset("tension")
    truth = start.with_values(mu_s=0.036, mu_c=0.02)
    proto = cycles(start, 500)
    data = measure(truth, {3.0: proto, 10.0: proto}, seed=5)
    return write_csv(tmp_path_factory.mktemp("fit") / "bench.csv", data)


def test_cli_json_has_the_documented_shape(capsys, bench_file):
    code = main(["fit", str(bench_file), "tension", "--free", "mu_s,mu_c,G_sc", "--json",
                 "--quiet"])
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    doc = json.loads(out)
    for key in ("parameters", "rmse_N", "r2", "n_points", "converged", "correlation",
                "curves"):
        assert key in doc
    assert set(doc["parameters"]) == {"mu_s", "mu_c", "G_sc"}
    g = doc["parameters"]["G_sc"]
    assert {"value", "stderr", "ci95", "unit"} <= set(g)
    assert g["unit"] == "GPa" and 1.0 < g["value"] < 2.0  # --set units: GPa, not Pa
    assert g["ci95"][0] < g["value"] < g["ci95"][1]
    assert doc["correlation"]["mu_s"]["mu_s"] == 1.0
    assert doc["correlation"]["mu_s"]["mu_c"] == doc["correlation"]["mu_c"]["mu_s"]
    assert doc["n_points"] == 1002 and doc["converged"] is True
    assert [c["wire_tension_N"] for c in doc["curves"]] == [3.0, 10.0]
    assert {"name", "n_points", "rmse_N", "r2"} <= set(doc["curves"][0])


def test_cli_table_save_params_and_plot(capsys, bench_file, tmp_path):
    saved, plot = tmp_path / "fitted.json", tmp_path / "fit.html"
    code = main(["fit", str(bench_file), "tension", "--free", "mu_s,mu_c", "--save-params",
                 str(saved), "--plot", str(plot), "--quiet"])
    out, _ = capsys.readouterr()
    assert code == 0
    lines = out.splitlines()
    assert any(line.startswith("mu_s ") and "±" in line and "[" in line for line in lines)
    assert any(line.startswith("all ") for line in lines)
    assert "RMSE [N]" in out and "R^2" in out
    sc = load_parameter_file(saved.read_bytes()).scenario
    assert 0.033 < sc.value("mu_s") < 0.039 and 0.017 < sc.value("mu_c") < 0.023
    html = plot.read_text()
    assert "<script src=" not in html  # nothing fetched: it works offline
    assert html.count("* plotly.js v") == 1  # the library's banner: embedded once
    assert "model - measured [mN]" in html


@pytest.mark.parametrize(("text", "words"), [
    ("displacement_mm,force_kN\n", "unknown unit 'kN' for force"),
    ("force_N\n", "no displacement_m or displacement_mm column"),
])
def test_cli_bad_file_exits_2_with_one_line(capsys, tmp_path, text, words):
    path = tmp_path / "bad.csv"
    path.write_text(text + "1,2\n" * 12)
    code = main(["fit", str(path), "tension", "--free", "mu_s"])
    _, err = capsys.readouterr()
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("scalejam: error: ") and words in err


def test_cli_refuses_steps_and_a_bad_bound(capsys, bench_file):
    assert main(["fit", str(bench_file), "tension", "--free", "mu_s", "--steps", "100"]) == 2
    assert "--steps does not apply to fit" in capsys.readouterr().err
    assert main(["fit", str(bench_file), "tension", "--free", "mu_s", "--bound", "mu_s"]) == 2
    assert "expected NAME=LO:HI" in capsys.readouterr().err


_SHOWN = re.compile(r"fit: ([\d,]+) model evaluations, best cost \S+ N\^2, \d\d:\d\d "
                    r"\(Ctrl-C stops with the best so far\)")


def test_the_cli_shows_progress_after_its_delay_and_not_with_quiet(capsys, bench_file,
                                                                   monkeypatch):
    # catches a bar shown before its one-second delay, one that ignores --quiet, and one that
    # loses the evaluations or the best cost. The fit's and tqdm's clocks are replaced by one
    # that moves a second a reading (or not at all): no sleeps.
    import tqdm.std

    from scalejam_core.fit import problem

    def use_clock(clock):
        monkeypatch.setattr(tqdm.std, "time", clock)
        monkeypatch.setattr(problem, "time", SimpleNamespace(monotonic=clock))

    argv = ["fit", str(bench_file), "tension", "--free", "mu_s", "--json"]
    use_clock(lambda: 0.0)  # a fit that takes no time: silent
    assert main(argv) == 0
    assert capsys.readouterr().err == ""
    ticks = itertools.count()
    use_clock(lambda: float(next(ticks)))
    assert main([*argv, "--quiet"]) == 0
    assert capsys.readouterr().err == ""
    assert main(argv) == 0
    err = capsys.readouterr().err
    shown = [line for line in err.replace("\r", "\n").splitlines() if line]
    assert len(shown) >= 2 and all(_SHOWN.fullmatch(line) for line in shown), err
    counts = [int(_SHOWN.fullmatch(line)[1].replace(",", "")) for line in shown]
    assert counts == sorted(counts) and counts[0] > 1


# The child sends itself SIGINT from its first progress call (the first model evaluation), so
# the real signal path (handler, KeyboardInterrupt inside the optimiser) runs with no timing.
_SIGINT_CHILD = """
import os, signal, sys
from scalejam_core.cli import fit as cli_fit, main
shown = cli_fit.Progress.__call__
def progress(self, evaluations, best_cost):
    if evaluations == 1:
        sys.stderr.write("fit: first evaluation\\n")
        os.kill(os.getpid(), signal.SIGINT)
    shown(self, evaluations, best_cost)
cli_fit.Progress.__call__ = progress
sys.exit(main(sys.argv[1:]))
"""


def test_ctrl_c_in_the_cli_stops_with_the_best_so_far(bench_file):
    """A long fit (many starts) shows progress on stderr; SIGINT prints the best so far."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.run(
        [sys.executable, "-c", _SIGINT_CHILD, "fit", str(bench_file), "tension", "--free",
         "mu_s,mu_c,G_sc,alpha", "--starts", "1000"],
        capture_output=True, text=True, env=env, timeout=600, check=False)
    assert proc.stderr.startswith("fit: first evaluation"), proc.stderr
    assert proc.returncode == 130, proc.stderr
    assert "stopped early (best so far)" in proc.stdout
    assert "interrupted (Ctrl-C) after 1 model evaluations" in proc.stdout
    assert "Traceback" not in proc.stderr


def test_fit_benchmark_runs():
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_fit.py"), "--quick"],
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    table, _, parse = r.stdout.partition("\n\n")
    rows = [line.split() for line in table.splitlines()[2:]]
    assert [(row[0], row[1]) for row in rows] == [("2", "1"), ("4", "1"), ("2", "3"),
                                                  ("4", "3")]
    assert all(int(row[3].replace(",", "")) > 0 for row in rows)
    assert parse.startswith("read_measurements, 100,000 rows") and "pandas.read_csv" in parse
