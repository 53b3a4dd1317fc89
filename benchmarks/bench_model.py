"""Speed of the model library, measured against a plain-Python baseline in the same run.

    python benchmarks/bench_model.py            # full run (about a minute)
    python benchmarks/bench_model.py --quick    # fewer repeats and designs (CI smoke run)
    python benchmarks/bench_model.py --json out.json

Reports medians (the machines are shared and noisy), and ratios to the baseline:

* pair: one jammed-plus-unjammed ``compare`` per preset at 2,000 steps per cycle, both with the
  bending kinematics recomputed every call ("cold kin.") and cached ("cached kin.", what a
  slider change of anything but the geometry costs);
* baseline: the same source run as plain per-step Python (``NUMBA_DISABLE_JIT=1``), timed in a
  subprocess of this run;
* batch: ``simulate_batch`` over 10,000 designs, in element-steps per second (designs x runs x
  samples / wall time), with and without the Python packing of the designs;
* cold start: a fresh interpreter importing the library and running its first pair, with the
  compiled-kernel cache warm, and with an empty cache (the first run after installing);
* arm: one cycle of a 3-module arm (``run_arm``, MODEL.md section 12) at 2,000 steps, all
  modules jammed, against the single-module bending pair timed alongside it;
* band memory: the peak memory (tracemalloc) of the explorer's robustness band (256 designs)
  at the most samples the explorer's per-tab budget admits for it, against the same rows run
  as whole time series (``run_series``, what the band did before issue 18.1).

Targets (issue 2): pair <= 0.2 ms and >= 100x the plain loop; batch >= 5e7 element-steps/s;
cold start <= 2 s; arm (issue 22) well under 10 ms; band memory (issue 18.1) bounded by one
window of the engine's (``_engine.BAND_CELLS``), not by designs x samples.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
import tracemalloc
from pathlib import Path

import numpy as np

from scalejam_core import _engine, compare, get_preset, simulate_batch
from scalejam_core import arm as arm_module
from scalejam_core import loadcases as sim_module
from scalejam_core.arm import Arm, default_protocol, run_arm
from scalejam_core.batch import pack_columns
from scalejam_core.scenario import Scenario
from scalejam_core.studies import robustness

PRESETS = ("tension", "bending-straight", "bending-bent", "antagonistic")


def median_time(fn, repeats: int, setup=None) -> float:
    fn()
    times = []
    for _ in range(repeats):
        if setup is not None:
            setup()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_pairs(repeats: int) -> dict[str, dict[str, float]]:
    out = {}
    for name in PRESETS:
        p = get_preset(name)
        cached = median_time(lambda p=p: compare(p.design, p.protocol), repeats)
        cold = median_time(lambda p=p: compare(p.design, p.protocol), repeats,
                           setup=_engine._kinematics.cache_clear)
        out[name] = {"cached_s": cached, "cold_s": cold}
    return out


BASELINE_CODE = textwrap.dedent("""
    import json, statistics, sys, time
    from scalejam_core import compare, get_preset
    res = {}
    for name in sys.argv[2:]:
        p = get_preset(name)
        times = []
        for _ in range(int(sys.argv[1])):
            t0 = time.perf_counter()
            compare(p.design, p.protocol)
            times.append(time.perf_counter() - t0)
        res[name] = statistics.median(times)
    print(json.dumps(res))
""")


def bench_baseline(repeats: int) -> dict[str, float]:
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    r = subprocess.run([sys.executable, "-c", BASELINE_CODE, str(repeats), *PRESETS],
                       capture_output=True, text=True, env=env, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def bench_batch(n_designs: int, repeats: int) -> dict[str, dict[str, float]]:
    out = {}
    rng = np.random.default_rng(20261213)
    for name in ("tension", "bending-straight"):
        p = get_preset(name)
        f_t = rng.uniform(0.0, 3.0 * p.design.load.f_t, n_designs)
        designs = [p.design.replace(f_t=float(f)) for f in f_t]
        element_steps = n_designs * 2 * p.protocol.n_samples
        total = median_time(lambda d=designs, p=p: simulate_batch(d, p.protocol), repeats)
        # kernel only: the designs packed once, outside the timing
        coef = np.stack([sim_module.pack(d)[0] for d in designs])
        tens = np.array([sim_module.wire_tensions(d) for d in designs])

        def kernel(coef=coef, tens=tens, p=p):
            _engine.run_metrics(coef, tens, p.protocol)

        kern = median_time(kernel, repeats)
        out[name] = {"designs": n_designs, "element_steps": element_steps,
                     "total_s": total, "kernel_s": kern,
                     "rate_total": element_steps / total, "rate_kernel": element_steps / kern}
    return out


COLD_CODE = textwrap.dedent("""
    import time
    t0 = time.perf_counter()
    from scalejam_core import compare, get_preset
    p = get_preset("bending-bent")
    compare(p.design, p.protocol)
    print(time.perf_counter() - t0)
""")


def bench_cold(repeats: int) -> dict[str, float]:
    def once(env: dict[str, str]) -> float:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", COLD_CODE], env=env, check=True,
                       capture_output=True, text=True)
        return time.perf_counter() - t0

    warm = statistics.median(once(dict(os.environ)) for _ in range(repeats))
    empties = []
    for _ in range(max(1, repeats // 2)):
        with tempfile.TemporaryDirectory() as d:
            empties.append(once(dict(os.environ, NUMBA_CACHE_DIR=d)))
    return {"warm_cache_s": warm, "empty_cache_s": statistics.median(empties)}


def bench_arm(repeats: int) -> dict[str, float]:
    """A 3-module cycle at 2,000 steps against the single-module bending pair, and the arm's
    compiled kernel alone on the same inputs (the rest is run_arm's Python: packing,
    checks, energies, metrics)."""
    arm = Arm.stack(3, jam="all")
    proto = default_protocol(arm, steps_per_cycle=2000)
    single = get_preset("bending-straight")
    AK = _engine.compiled_arm
    rows, n = arm_module._rows(arm), proto.n_samples
    out = (np.empty(n), np.empty((3, n)), np.empty((3, n)), np.empty((3, n), dtype=np.int8),
           np.zeros(3, dtype=np.int64), np.zeros(1))

    def kernel() -> None:
        AK.run_arm_kernel(rows, AK.JAC_CONFIGURATION, AK.KIN_CHORD, AK.RETURN_CONE, proto.t,
                          proto.x, *out)

    arm_s = median_time(lambda: run_arm(arm, proto), repeats)
    kernel_s = median_time(kernel, repeats)
    pair_s = median_time(lambda: compare(single.design, single.protocol), repeats)
    return {"arm_3_modules_s": arm_s, "kernel_s": kernel_s, "single_pair_s": pair_s,
            "ratio": arm_s / pair_s, "load_average_1min": os.getloadavg()[0]}


def bench_band(steps: int) -> dict[str, float]:
    """Peak traced memory [MB] of a 256-design band at ``steps`` per cycle, windows against
    whole series (the same rows, the same percentiles)."""
    s = Scenario.from_preset("bending-bent").with_steps(steps)
    robustness(s.with_steps(64), n=16)  # imports and compiled code first
    rows = pack_columns(s, {"mu_s": np.linspace(0.02, 0.04, 256)})
    pcts = (0.0, 5.0, 50.0, 95.0, 100.0)

    def whole() -> None:
        series = _engine.run_series(rows.coef, rows.tensions, s.protocol)
        for j in range(2):
            np.percentile(series.force[:, j, :], pcts, axis=0)

    out = {"samples": float(s.protocol.n_samples)}
    for key, fn in (("band_MB", lambda: robustness(s, n=256)),
                    ("windows_MB", lambda: _engine.run_band(rows.coef, rows.tensions,
                                                            s.protocol, pcts)),
                    ("whole_series_MB", whole)):
        tracemalloc.start()
        t0 = time.perf_counter()
        fn()
        out[key.replace("_MB", "_s")] = time.perf_counter() - t0
        out[key] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and designs")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE",
                    help="also write the figures as JSON")
    args = ap.parse_args(argv)
    reps = 30 if args.quick else 300
    n_designs = 500 if args.quick else 10_000

    print(f"scalejam model benchmark ({'quick' if args.quick else 'full'}), "
          f"{os.cpu_count()} cores, python {sys.version.split()[0]}")
    pairs = bench_pairs(reps)
    base = bench_baseline(2 if args.quick else 5)
    print("\none jammed + unjammed pair at 2,000 steps per cycle (median)")
    print(f"{'preset':<18}{'cold kin. [ms]':>15}{'cached kin. [ms]':>18}{'plain Python [ms]':>19}"
          f"{'speed-up (cold)':>17}")
    for name in PRESETS:
        c, w, b = pairs[name]["cold_s"], pairs[name]["cached_s"], base[name]
        print(f"{name:<18}{c * 1e3:>15.3f}{w * 1e3:>18.3f}{b * 1e3:>19.1f}{b / c:>16.0f}x")

    batch = bench_batch(n_designs, 3 if args.quick else 5)
    print(f"\nbatch of {n_designs:,} designs (jammed + unjammed, 2,001 samples; median)")
    for name, r in batch.items():
        print(f"{name:<18}{r['total_s']:.3f} s total -> {r['rate_total']:.3g} element-steps/s; "
              f"kernel only {r['kernel_s']:.3f} s -> {r['rate_kernel']:.3g} element-steps/s")

    arm = bench_arm(reps)
    print("\narm of 3 modules, all jammed, one cycle at 2,000 steps (median)")
    rest = arm["arm_3_modules_s"] - arm["kernel_s"]
    print(f"  3-module cycle     : {arm['arm_3_modules_s'] * 1e3:.3f} ms (kernel alone "
          f"{arm['kernel_s'] * 1e3:.3f} ms, the rest {rest * 1e3:.3f} ms)")
    print(f"  single-module pair : {arm['single_pair_s'] * 1e3:.3f} ms "
          f"(the arm costs {arm['ratio']:.1f}x; load average {arm['load_average_1min']:.2f})")

    # 15,500 steps: the band's 256 x 15,501 samples and the run's own fill the default per-tab
    # budget (app/limits.py, 4,000,000 samples x designs)
    band = bench_band(3000 if args.quick else 15500)
    print(f"\nrobustness band, 256 designs x {band['samples']:,.0f} samples (peak traced memory)")
    print(f"  robustness()          : {band['band_MB']:7.1f} MB ({band['band_s']:.2f} s)")
    print(f"  run_band (windows)    : {band['windows_MB']:7.1f} MB ({band['windows_s']:.2f} s)")
    print(f"  run_series (whole)    : {band['whole_series_MB']:7.1f} MB "
          f"({band['whole_series_s']:.2f} s, the band before issue 18.1)")

    cold = bench_cold(3 if args.quick else 5)
    print("\ncold start: new interpreter, import + first bending pair (median)")
    print(f"  compiled-kernel cache warm : {cold['warm_cache_s']:.2f} s")
    print(f"  cache empty (first run)    : {cold['empty_cache_s']:.2f} s")

    if args.json is not None:
        args.json.write_text(json.dumps({"pairs": pairs, "baseline": base, "batch": batch,
                                         "cold": cold, "arm": arm, "band": band}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
