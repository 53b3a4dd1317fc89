"""Size and time of the explorable review (issue 19), against the plain review, same run.

    python benchmarks/bench_report.py            # bending-bent, f_t 11 x alpha 5 (about a minute)
    python benchmarks/bench_report.py --quick    # a 3 x 2 grid (CI smoke run)

Reports, for ``scalejam report bending-bent`` without and with ``--explore f_t=0:20:N
--explore alpha=20:60:M``: the file's size and what it is made of (plotly.js, the viser
recording, the grid's data: pose tracks, curves, meshes), the time to write it, and the model's
share of that time: the whole grid's metrics by the array path (``batch.run_columns``, median
of 5) and the per-state runs that give the curves and the poses. The issue's target: an 11 x 5
grid of bending-bent under 15 MB.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import time

import numpy as np
from scalejam_app.explore import parse_axis
from scalejam_app.report import Review, build_review

from scalejam_core.batch import run_columns
from scalejam_core.scenario import Scenario

PRESET = "bending-bent"


def _median(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def _parts(text: str) -> dict[str, int]:
    """Bytes of the file's big parts."""
    out = {"file": len(text.encode())}
    m = re.search(r'srcdoc="(.*?)"', text, re.S)
    out["viser recording (with its client)"] = len(m.group(1)) if m else 0
    m = re.search(r"<script>(/\*\*\s*\n\* plotly\.js.*?)</script>", text, re.S)
    out["plotly.js"] = len(m.group(1)) if m else 0
    m = re.search(r'id="scalejam-explore">(.*?)</script>', text, re.S)
    if m:
        d = json.loads(m.group(1))
        out["grid: pose tracks"] = sum(len(s["poses"]) for s in d["states"])
        out["grid: curves"] = sum(len(json.dumps(s["traces"])) for s in d["states"])
        out["grid: meshes"] = len(json.dumps(d["geometries"]))
        out["grid: all"] = len(m.group(1))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 3 x 2 grid")
    args = ap.parse_args()
    n_f, n_a = (3, 2) if args.quick else (11, 5)
    axes = (parse_axis(f"f_t=0:20:{n_f}"), parse_axis(f"alpha=20:60:{n_a}"))
    s = Scenario.from_preset(PRESET)
    cmp = s.run()
    build_review(Review(s, cmp))  # warm: the compile cache, viser's client, the meshes
    t = time.perf_counter()
    plain = build_review(Review(s, cmp))
    t_plain = time.perf_counter() - t
    t = time.perf_counter()
    explored = build_review(Review(s, cmp, explore=axes))
    t_explore = time.perf_counter() - t
    states = [s.with_values({"f_t": f, "alpha": a}) for f in axes[0].values
              for a in axes[1].values]
    cols = {k: np.array([x.si(k) for x in states]) for k in ("f_t", "alpha")}
    t_columns = _median(lambda: run_columns(s, cols), 5)
    t_runs = _median(lambda: [x.run() for x in states], 3)
    n = len(states)
    print(f"{PRESET}, --explore f_t=0:20:{n_f} --explore alpha=20:60:{n_a}: {n} states")
    print(f"  write the review: plain {t_plain:.2f} s, explorable {t_explore:.2f} s "
          f"(ratio {t_explore / t_plain:.2f})")
    print(f"  model: the grid's metrics by the array path {t_columns * 1e3:.1f} ms "
          f"(median of 5); the {n} per-state runs (curves, poses) {t_runs * 1e3:.1f} ms")
    p, e = _parts(plain), _parts(explored)
    print(f"  size: plain {p['file'] / 1e6:.2f} MB, explorable {e['file'] / 1e6:.2f} MB "
          f"(ratio {e['file'] / p['file']:.2f}; target for 11 x 5: under 15 MB)")
    for k, v in e.items():
        if k != "file":
            print(f"    {k}: {v / 1e6:.2f} MB" + (f" ({v / n / 1e3:.1f} kB per state)"
                                                 if k.startswith("grid: pose") else ""))


if __name__ == "__main__":
    main()
