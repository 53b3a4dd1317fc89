"""Speed of ``scalejam_core.fit``, against the cost of one model evaluation in the same run.

    python benchmarks/bench_fit.py            # full run (about half a minute)
    python benchmarks/bench_fit.py --quick    # one repeat, 500 points per curve (smoke run)

Fits of two free parameters (mu_s, mu_c) and of four (mu_s, mu_c, G_sc, alpha) to one curve
(10 N) and to three curves (3, 6 and 10 N) of the tension preset, 2,000 points each: the model
with only the free parameters moved, plus 1% noise (seeded), fitted from the preset's values
with the default six starts. Reports the median wall time over repeats, the model evaluations a
fit takes (finite differences included; each evaluation runs every curve) and the time per
evaluation, beside the baseline: one evaluation of the residual function alone (one
``Scenario.with_values`` and one ``simulate`` per curve) timed on its own. The fit's own
overhead (scipy's trust-region steps, the statistics) is the difference.

Target (issue: fitting): a two-parameter fit of one curve in under 2 s on this machine.

Then the measurement reader: ``read_measurements`` on a generated file of 10^6 rows (10^5 with
``--quick``; displacement_mm, force_N and wire_tension_N at ten tensions, 19 MiB), against
``pandas.read_csv`` on the same file in the same run, medians of three. Target (issue 21.6):
within 3 x pandas.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from scalejam_core import Measurement, SampledProtocol, Scenario, fit, simulate
from scalejam_core.measurements import read_measurements

TRUTH = {"mu_s": 0.036, "mu_c": 0.02, "G_sc": 1.5, "alpha": 52.0}
FREE = {2: ["mu_s", "mu_c"], 4: ["mu_s", "mu_c", "G_sc", "alpha"]}
TENSIONS = {1: (10.0,), 3: (3.0, 6.0, 10.0)}
POINTS = 2000


def measurement(start: Scenario, tensions: tuple[float, ...], free: list[str],
                points: int = POINTS, seed: int = 0) -> Measurement:
    truth = start.with_values({k: TRUTH[k] for k in free})
    p = start.protocol
    t = np.linspace(0.0, p.period, points)
    proto = SampledProtocol(t, p.amplitude * (1.0 - np.cos(2.0 * np.pi * t / p.period)))
    rng = np.random.default_rng(seed)
    x, f, w = [], [], []
    for ft in tensions:
        force = simulate(truth.design, proto, wire_tension=ft).force
        f.append(force + rng.normal(0.0, 0.01 * np.max(np.abs(force)), force.size))
        x.append(proto.x)
        w.append(np.full(points, ft))
    return Measurement.from_arrays(np.concatenate(x), np.concatenate(f),
                                   t_s=np.tile(t, len(tensions)),
                                   wire_tension_N=np.concatenate(w))


def evaluation_time(start: Scenario, data: Measurement, repeats: int) -> float:
    """One residual evaluation: the scenario at new values and the model over every curve."""
    protos = [c.protocol(start.protocol.period) for c in data.curves]
    values = {k: start.value(k) * 1.001 for k in ("mu_s", "mu_c")}

    def once() -> None:
        sc = start.with_values(values)
        for c, p in zip(data.curves, protos, strict=True):
            simulate(sc.design, p, wire_tension=c.wire_tension_N)

    once()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        once()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def write_measurement_file(path: Path, rows: int, seed: int = 0) -> None:
    """A bench-like file of three numbers a row (19 MiB at 10^6 rows): ten tensions."""
    rng = np.random.default_rng(seed)
    per = rows // 10
    x = 10.0 * (1.0 - np.cos(2.0 * np.pi * np.arange(per) / per))
    f = np.tile(0.15 * x, 10) + rng.normal(0.0, 0.01, 10 * per)
    w = np.repeat(np.arange(1, 11), per)
    with path.open("w") as out:
        out.write("displacement_mm,force_N,wire_tension_N\n")
        out.writelines(f"{a:.4f},{b:.5f},{c}\n"
                       for a, b, c in zip(np.tile(x, 10).tolist(), f.tolist(), w.tolist(),
                                          strict=True))


def parse_comparison(rows: int, repeats: int = 3) -> tuple[float, float]:
    """Median seconds of read_measurements and of pandas.read_csv on one generated file."""
    import pandas as pd  # noqa: PLC0415

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.csv"
        write_measurement_file(path, rows)
        ours, theirs = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            m = read_measurements(path)
            ours.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            frame = pd.read_csv(path)
            theirs.append(time.perf_counter() - t0)
        assert m.n_points == len(frame) == rows, (m.n_points, len(frame))
        size = path.stat().st_size
    t_ours, t_pd = statistics.median(ours), statistics.median(theirs)
    print(f"read_measurements, {rows:,} rows ({size / 2**20:.1f} MiB): {t_ours:.3f} s; "
          f"pandas.read_csv: {t_pd:.3f} s; ratio {t_ours / t_pd:.2f} (target within 3)")
    return t_ours, t_pd


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="one repeat, 500 points per curve")
    args = ap.parse_args(argv)
    repeats = 1 if args.quick else 7
    points = 500 if args.quick else POINTS
    start = Scenario.from_preset("tension")
    print(f"scalejam fit benchmark ({'quick' if args.quick else 'full'}), {os.cpu_count()} "
          f"cores, python {sys.version.split()[0]}; tension preset, {points:,} points per "
          f"curve, median of {repeats}")
    print(f"{'free':>4} {'curves':>6} {'fit [s]':>9} {'evaluations':>12} "
          f"{'per eval. [ms]':>15} {'baseline eval. [ms]':>20} {'converged':>10}")
    for n_curves, tensions in TENSIONS.items():
        for p, free in FREE.items():
            data = measurement(start, tensions, free, points)
            base = evaluation_time(start, data, 50 if args.quick else 200)
            fit(data, start, free)  # compiles and warms the caches
            times, evals, ok = [], 0, True
            for _ in range(repeats):
                t0 = time.perf_counter()
                r = fit(data, start, free)
                times.append(time.perf_counter() - t0)
                evals, ok = r.n_evaluations, ok and r.converged
            t = statistics.median(times)
            print(f"{p:>4} {n_curves:>6} {t:>9.3f} {evals:>12,} {t / evals * 1e3:>15.3f} "
                  f"{base * 1e3:>20.3f} {str(ok).lower():>10}")
    print()
    parse_comparison(100_000 if args.quick else 1_000_000)
    return 0


if __name__ == "__main__":
    sys.exit(main())
