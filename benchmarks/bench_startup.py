"""How long the command line takes to start, against ``python -c "import numpy"`` in the same run.

Each command is started afresh ``--repeat`` times, alternating with the baseline so that a
busy machine slows both alike; the medians and their ratio are printed. The target (issue
20.8): ``scalejam --help`` and ``scalejam presets`` well under 1 s on a quiet machine, a small
multiple of importing numpy.

    python benchmarks/bench_startup.py            # 7 runs each
    python benchmarks/bench_startup.py --quick    # 2 runs each (the test suite's smoke run)
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

BASELINE = ("python -c 'import numpy'", [sys.executable, "-c", "import numpy"])


def _scalejam() -> list[str]:
    """The installed ``scalejam`` entry point beside this Python (what a user runs)."""
    script = Path(sys.executable).with_name("scalejam")
    if not script.exists():
        sys.exit(f"bench_startup: no {script}; install the project (pip install -e .)")
    return [str(script)]


def _seconds(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="2 runs each")
    ap.add_argument("--json", default=None, metavar="FILE", help="also write the figures")
    args = ap.parse_args()
    repeat = 2 if args.quick else args.repeat
    exe = _scalejam()
    commands = [("scalejam --help", [*exe, "--help"]), ("scalejam presets", [*exe, "presets"]),
                ("scalejam simulate --help", [*exe, "simulate", "--help"])]
    _seconds(BASELINE[1])  # warm the file cache for both
    _seconds(commands[0][1])
    base: list[float] = []
    times: dict[str, list[float]] = {name: [] for name, _ in commands}
    for _ in range(repeat):
        for name, cmd in commands:
            base.append(_seconds(BASELINE[1]))
            times[name].append(_seconds(cmd))
    b = statistics.median(base)
    print(f"{BASELINE[0]:<28} {b:6.3f} s  (baseline, median of {len(base)})")
    doc: dict[str, dict[str, float]] = {"baseline": {"median_s": b}}
    for name, ts in times.items():
        m = statistics.median(ts)
        print(f"{name:<28} {m:6.3f} s  {m / b:5.1f} x baseline  (median of {len(ts)})")
        doc[name] = {"median_s": m, "ratio": m / b}
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
