"""Speed of design studies, measured against today's simulate_batch and the bare kernel, same run.

    python benchmarks/bench_sweep.py            # full run (a few minutes: two 10^6 sweeps)
    python benchmarks/bench_sweep.py --quick    # small sizes (CI smoke run)
    python benchmarks/bench_sweep.py --json out.json

Reports medians (the machines are shared and noisy) and ratios:

* throughput, designs/s, jammed + unjammed at 2,000 steps per cycle, for tension and bending:
  the array path end to end (``compute_chunk``: columns -> packed rows -> kernel -> named
  metric arrays), ``simulate_batch`` as today (one Design per design, built and packed in
  Python), and the kernel alone (rows packed beforehand); ratio kernel-only / array path
  (issue target: at most 1.3);
* a 10^6-design tension sweep (``run_sweep`` into a netCDF file) in a fresh process: wall time
  and peak RSS, in-process and on a local Dask cluster of 2 workers x 1 thread (127.0.0.1),
  and its designs/s against the kernel-only figure above (the same mix of designs);
* design-map latency: a 25 x 25 map around a preset (explorer target: well under 1 s).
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
from pathlib import Path

import numpy as np

from scalejam_core import _kernel as K
from scalejam_core import batch, simulate_batch
from scalejam_core.scenario import Scenario
from scalejam_core.studies import design_map, parse_spec
from scalejam_core.studies.sweep import SweepPlan, compute_chunk

STEPS = 2000


def interleaved(fns: dict[str, object], repeats: int) -> dict[str, float]:
    """Median time of each function, timed in turn round after round (so that load from
    other processes on a shared machine falls on all of them alike)."""
    for fn in fns.values():
        fn()  # warm: compile cache, page cache, kinematics tables
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t0)
    out = {k: statistics.median(v) for k, v in times.items()}
    out.update({f"{k}_best": min(v) for k, v in times.items()})
    return out


def median_time(fn, repeats: int) -> float:
    return interleaved({"f": fn}, repeats)["f"]


def bench_throughput(n: int, repeats: int) -> dict[str, dict[str, float]]:
    out = {}
    for preset in ("tension", "bending-straight"):
        base = Scenario.from_preset(preset).with_steps(STEPS)
        f_t0 = base.value("f_t")
        spec = parse_spec({
            "preset": preset, "steps": STEPS,
            "grid": {"f_t": [0.5 * f_t0, 2.0 * f_t0, max(1, n // 100)]},
            "sample": {"method": "lhs", "n": 100, "seed": 1,
                       "ranges": {"mu_s": [0.03, 0.1], "mu_c": [0.005, 0.03]}}})
        plan = SweepPlan.from_spec(spec, chunk=spec.n_designs, chunk_range=(1, 10**7))
        designs_n = plan.n_designs
        cols = plan.columns(0, designs_n)

        def old(base=base, cols=cols):
            designs = [base.design.replace(f_t=float(a), mu_s=float(b), mu_c=float(c))
                       for a, b, c in zip(cols["f_t"], cols["mu_s"], cols["mu_c"], strict=True)]
            simulate_batch(designs, base.protocol)

        packed = batch.pack_columns(base, cols)
        coef, tens = packed.coef, packed.tensions
        proto = base.protocol
        metrics = np.empty((designs_n, 2, K.N_METRICS))
        theta, rate, row = batch.shared_kinematics(coef, proto)

        def kernel(coef=coef, tens=tens, metrics=metrics, theta=theta, rate=rate, row=row,
                   proto=proto):
            K.run_parallel(coef, tens, proto.x, proto.xdot, theta, rate, row,
                           proto.turn_index, metrics)

        t = interleaved({"sweep": lambda plan=plan: compute_chunk(plan, 0),
                         "simulate_batch": old, "kernel": kernel}, repeats)
        t_sweep, t_old, t_kernel = t["sweep"], t["simulate_batch"], t["kernel"]
        # the array path's own work, outside the kernel: single-threaded numpy, little
        # disturbed by other load (the figure the 1.3x target is about)
        res = batch.run_columns(base, cols)
        t_numpy = interleaved({"pack": lambda base=base, cols=cols: batch.pack_columns(base, cols),
                               "flat": res.flat}, repeats)
        element_steps = designs_n * 2 * proto.n_samples
        out[preset] = {"designs": designs_n, "sweep_s": t_sweep, "simulate_batch_s": t_old,
                       "kernel_s": t_kernel, "sweep_best_s": t["sweep_best"],
                       "simulate_batch_best_s": t["simulate_batch_best"],
                       "kernel_best_s": t["kernel_best"],
                       "sweep_designs_per_s": designs_n / t_sweep,
                       "simulate_batch_designs_per_s": designs_n / t_old,
                       "kernel_designs_per_s": designs_n / t_kernel,
                       "outside_kernel_s": t_numpy["pack"] + t_numpy["flat"],
                       "kernel_element_steps_per_s": element_steps / t_kernel,
                       "sweep_element_steps_per_s": element_steps / t_sweep}
    return out


SWEEP_CODE = textwrap.dedent("""
    import json, resource, sys, time
    from scalejam_core.studies import DaskExecutor, parse_spec, run_sweep
    spec = parse_spec(json.loads(sys.argv[1]))
    out, mode = sys.argv[2], sys.argv[3]
    executor, cluster, client = None, None, None
    if mode == "dask":
        from distributed import Client, LocalCluster
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None, silence_logs=50)
        client = Client(cluster)
        client.wait_for_workers(2)
        executor = DaskExecutor(client)
    t0 = time.perf_counter()
    summary = run_sweep(spec, out, executor=executor, chunk=int(sys.argv[4]), progress=None)
    seconds = time.perf_counter() - t0
    workers = {}
    if client is not None:
        workers = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
        client.close()
        cluster.close()
    print(json.dumps({"seconds": seconds, "designs": summary.n_designs,
                      "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      "worker_peak_rss_mb": [v / 1024 for v in workers.values()],
                      "executor": summary.executor}))
""")


def bench_big_sweep(n_grid: int, n_sample: int, mode: str, chunk: int) -> dict[str, float]:
    doc = {"preset": "tension", "steps": STEPS, "grid": {"f_t": [5, 20, n_grid]},
           "sample": {"method": "lhs", "n": n_sample, "seed": 2,
                      "ranges": {"mu_s": [0.03, 0.1], "mu_c": [0.005, 0.03]}}}
    with tempfile.TemporaryDirectory() as d:
        out = str(Path(d) / "sweep.nc")
        r = subprocess.run([sys.executable, "-c", SWEEP_CODE, json.dumps(doc), out, mode,
                            str(chunk)], capture_output=True, text=True, check=True)
        res = json.loads(r.stdout.strip().splitlines()[-1])
        res["file_mb"] = os.path.getsize(out) / 2**20
    return res


def bench_map(repeats: int, n: int) -> dict[str, dict[str, float]]:
    out = {}
    for preset, (x, y) in (("tension", ("alpha", "f_t")), ("bending-bent", ("alpha", "f_t")),
                           ("bending-bent", ("l_s0", "r_0"))):
        s = Scenario.from_preset(preset)
        t0 = time.perf_counter()
        design_map(s, x, y, n=n)
        first = time.perf_counter() - t0
        med = median_time(lambda s=s, x=x, y=y: design_map(s, x, y, n=n), repeats)
        out[f"{preset} {x} x {y}"] = {"first_s": first, "median_s": med}
    return out


def _load() -> str:
    return f"{os.getloadavg()[0]:.1f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke run)")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE",
                    help="also write the figures as JSON")
    args = ap.parse_args(argv)
    q = args.quick
    print(f"scalejam sweep benchmark ({'quick' if q else 'full'}), {os.cpu_count()} cores, "
          f"python {sys.version.split()[0]}; load average {_load()} (a shared machine: other "
          "processes' load shows in every figure, least in the ratios)")

    n = 1_000 if q else 10_000
    repeats = 2 if q else 11
    thr = bench_throughput(n, repeats)
    print(f"\nthroughput: {n:,} designs, jammed + unjammed at {STEPS:,} steps per cycle (median)")
    print(f"{'preset':<18}{'array path':>14}{'simulate_batch':>16}{'kernel only':>14}"
          f"{'array/kernel':>14}{'batch/array':>13}  (time ratios)")
    for name, r in thr.items():
        print(f"{name:<18}{r['sweep_designs_per_s']:>10,.0f} d/s"
              f"{r['simulate_batch_designs_per_s']:>12,.0f} d/s"
              f"{r['kernel_designs_per_s']:>10,.0f} d/s{r['sweep_s'] / r['kernel_s']:>13.2f}x"
              f"{r['simulate_batch_s'] / r['sweep_s']:>12.2f}x")
        print(f"{'':<18}kernel {r['kernel_element_steps_per_s']:.3g} element-steps/s, array path "
              f"{r['sweep_element_steps_per_s']:.3g}; packing + naming outside the kernel "
              f"{r['outside_kernel_s'] * 1e3:.0f} ms = "
              f"{r['outside_kernel_s'] / r['kernel_s']:.1%} of the kernel's time")
        print(f"{'':<18}best of {repeats} instead of median: array/kernel "
              f"{r['sweep_best_s'] / r['kernel_best_s']:.2f}x, simulate_batch/array "
              f"{r['simulate_batch_best_s'] / r['sweep_best_s']:.2f}x")

    n_grid, n_sample = (10, 1000) if q else (1000, 1000)
    chunk = 10_000 if q else 20_000
    big = {}
    for mode in ("inprocess", "dask"):
        load = _load()
        big[mode] = bench_big_sweep(n_grid, n_sample, mode, chunk)
        big[mode]["load"] = f"{load} -> {_load()}"
    print(f"\n{n_grid * n_sample:,}-design tension sweep ({STEPS:,} steps, chunks of {chunk:,}) "
          "into netCDF, fresh process")
    for r in big.values():
        workers = ", ".join(f"{v:.0f}" for v in r["worker_peak_rss_mb"])
        extra = f"; workers' peak RSS {workers} MB" if workers else ""
        print(f"  {r['executor']}: {r['seconds']:.1f} s, {r['designs'] / r['seconds']:,.0f} "
              f"designs/s, peak RSS {r['peak_rss_mb']:.0f} MB{extra}; file {r['file_mb']:.0f} MB"
              f" (load average {r['load']})")

    kernel_rate = thr["tension"]["kernel_designs_per_s"]
    for r in big.values():
        r["kernel_over_sweep"] = kernel_rate / (r["designs"] / r["seconds"])
    print("  end to end against kernel-only (tension, above): "
          + ", ".join(f"{r['kernel_over_sweep']:.2f}x" for r in big.values())
          + " (in-process, Dask)")

    side = 25
    maps = bench_map(3 if q else 20, side)
    print(f"\ndesign map {side} x {side} around a preset (its starting steps; first call and "
          "median)")
    for name, r in maps.items():
        print(f"  {name:<32} first {r['first_s'] * 1e3:7.1f} ms, "
              f"median {r['median_s'] * 1e3:7.1f} ms")

    if args.json is not None:
        args.json.write_text(json.dumps({"throughput": thr, "sweep": big, "map": maps}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
