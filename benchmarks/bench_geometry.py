"""Speed of the geometry: posing at a new time index (per animation frame) and a full rebuild.

    python benchmarks/bench_geometry.py [--quick]

Medians over many calls. The same-run baseline is rebuilding every mesh at each frame (what a
scene that does not separate "build" from "move" would pay): the ratio is what building once
saves. Targets (issue 3): pose <= 1 ms, full rebuild <= 30 ms.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from scalejam_core import compare, get_preset
from scalejam_core.geometry import build_geometry, pose_from_result


def median(fn, repeats: int) -> float:
    fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    reps = 50 if args.quick else 500
    print(f"{'preset':<18}{'scales':>7}{'triangles':>11}{'pose [ms]':>11}{'rebuild [ms]':>14}"
          f"{'rebuild/pose':>14}")
    for name in ("tension", "bending-straight", "bending-bent"):
        p = get_preset(name)
        g = build_geometry(p.design)
        res = compare(p.design, p.protocol).jammed
        counter = iter(range(10**9))

        def pose(g=g, res=res, counter=counter):
            pose_from_result(g, res, (next(counter) * 37) % res.t.size)

        t_pose = median(pose, reps)
        t_build = median(lambda p=p: build_geometry(p.design), max(10, reps // 10))
        tris = g.n_scales * len(g.scale.faces) + len(g.spring.faces) + (
            len(g.module.faces) if g.module is not None else 0)
        print(f"{name:<18}{g.n_scales:>7}{tris:>11,}{t_pose * 1e3:>11.3f}{t_build * 1e3:>14.2f}"
              f"{t_build / t_pose:>13.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
