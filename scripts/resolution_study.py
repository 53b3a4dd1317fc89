"""How often a fixed 2,000 steps, and how often automatic steps, miss the loop energy (issue 9.2).

Random designs around the presets (seeded), run at a fast cycle (1.2 s by default) with a strong
Stribeck drop; among those whose jammed run breaks, the share whose jammed loop energy is more
than 3% off a 100,000-step reference, at a fixed 2,000 steps and with ``compare_auto``.

    python scripts/resolution_study.py                  # 2,000 designs, 1.2 s cycle
    python scripts/resolution_study.py --designs 500 --period 120
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from scalejam_core import compare_auto, get_preset, simulate_batch
from scalejam_core.loadcases import AUTO_TOLERANCE

DEG = math.pi / 180.0


def random_designs(n: int, seed: int, period: float):
    """(design, protocol) pairs: Table 1 cases with friction, flank, wire and stroke varied."""
    rng = np.random.default_rng(seed)
    names = ("tension", "bending-straight", "bending-bent")
    out = []
    for _ in range(n):
        p = get_preset(str(rng.choice(names)), str(rng.choice(["as-published",
                                                                "physics-corrected"])))
        mu_s = float(rng.uniform(0.02, 0.3))
        design = p.design.replace(
            mu_s=mu_s,
            mu_c=mu_s * float(rng.uniform(0.0, 0.5)),  # a strong Stribeck drop
            v_0=float(10 ** rng.uniform(-5.5, -2.0)),
            sigma_s=float(rng.choice([-2e-3, 0.0, 10 ** rng.uniform(-2, 2)])),
            alpha=float(rng.uniform(30.0, 75.0)) * DEG,
            f_t=p.design.load.f_t * float(10 ** rng.uniform(-1, 0.5)),
        )
        proto = dataclasses.replace(p.protocol, period=period,
                                    amplitude=p.protocol.amplitude * float(rng.uniform(0.5, 1)))
        out.append((design, proto))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--designs", type=int, default=2000)
    ap.add_argument("--period", type=float, default=1.2, help="cycle time [s]")
    ap.add_argument("--seed", type=int, default=92)
    ap.add_argument("--reference-steps", type=int, default=100_000)
    ap.add_argument("--off", type=float, default=0.03, help="relative error that counts as off")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    pairs = random_designs(args.designs, args.seed, args.period)
    by_proto: dict = {}
    for i, (_, p) in enumerate(pairs):
        by_proto.setdefault(p, []).append(i)
    loop = {steps: np.empty(len(pairs)) for steps in (2000, args.reference_steps)}
    broke = np.zeros(len(pairs), dtype=bool)
    for proto, idx in by_proto.items():
        for steps, energies in loop.items():
            b = simulate_batch([pairs[i][0] for i in idx],
                               dataclasses.replace(proto, steps_per_cycle=steps))
            energies[idx] = b.loop_energy_J[:, 0]
            if steps == args.reference_steps:
                broke[idx] = ~np.ma.getmaskarray(b.break_force_N[:, 0])
    auto = np.empty(len(pairs))
    auto_steps = np.empty(len(pairs), dtype=int)
    settled = np.zeros(len(pairs), dtype=bool)
    for i, (d, p) in enumerate(pairs):
        if broke[i]:
            c = compare_auto(d, p)
            auto[i] = c.jammed.metrics.loop_energy_J
            auto_steps[i] = c.resolution.steps_per_cycle
            settled[i] = bool(c.resolution.converged)
    ref = loop[args.reference_steps]
    work = np.array([abs(ref[i]) for i in range(len(pairs))])
    sel = broke & (work > 0)

    def share_off(values: np.ndarray) -> tuple[int, float, float]:
        err = np.abs(values[sel] - ref[sel]) / np.abs(ref[sel])
        return int((err > args.off).sum()), float((err > args.off).mean()), float(err.max())

    n = int(sel.sum())
    fixed_n, fixed_share, fixed_worst = share_off(loop[2000])
    auto_n, auto_share, auto_worst = share_off(auto)
    neg_fixed = int((loop[2000][sel] < 0).sum())
    neg_auto = int((auto[sel] < 0).sum())
    print(f"{args.designs} random designs, {args.period:g} s cycle, seed {args.seed}: "
          f"{n} break (jammed) with a non-zero reference loop energy")
    print(f"reference: {args.reference_steps:,} steps per cycle; 'off' = more than "
          f"{args.off:.0%} from it")
    print(f"fixed 2,000 steps: {fixed_n}/{n} off ({fixed_share:.2%}), worst "
          f"{fixed_worst:.1%}, {neg_fixed} negative")
    print(f"automatic steps (tolerance {AUTO_TOLERANCE:.1%}): {auto_n}/{n} off "
          f"({auto_share:.2%}), worst {auto_worst:.2%}, {neg_auto} negative; "
          f"{int(settled[sel].sum())}/{n} settled; steps per cycle median "
          f"{int(np.median(auto_steps[sel]))}, max {int(auto_steps[sel].max())}")
    print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
