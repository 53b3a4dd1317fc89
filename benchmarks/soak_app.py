"""Soak the explorer: the long versions of tests/test_hardening.py's load and churn checks.

    python benchmarks/soak_app.py                # 20 clients x 5 Hz x 60 s, 1,000 churns
    python benchmarks/soak_app.py --seconds 10 --churn 200

The server runs in its own process (``python -m app``), as it would for browsers. Reports the
round-trip median and p95, errors, whether every client ends on the model's result for its last
input, the server's RSS growth under load, and sessions left and RSS drift over the churn.
Targets (issue 5): p95 <= 150 ms, 0 errors, RSS growth < 30 MB under load; churn 0 errors,
0 sessions left, RSS flat after warm-up within 20 MB.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from serverproc import healthz, rss_mb, served  # noqa: E402
from test_hardening import connect, drive_load  # noqa: E402
from viser_client import ViserTestClient  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--hz", type=float, default=5.0)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--churn", type=int, default=1000)
    args = ap.parse_args(argv)
    with served() as (proc, port):
        clients, plots = connect(port, args.clients)
        drive_load(clients, plots, 2.0, args.hz)  # warm-up
        rss0 = rss_mb(proc.pid)
        times, errors, last = drive_load(clients, plots, args.seconds, args.hz)
        time.sleep(1.0)
        wrong = sum(f'"jammed ({last[k]:g} N)"' not in c.plot_json(plots[k])
                    for k, c in enumerate(clients) if k in last)
        rss1 = rss_mb(proc.pid)
        print(f"load: {args.clients} clients x {args.hz:g} Hz x {args.seconds:g} s: "
              f"{len(times)} round trips, median {statistics.median(times) * 1e3:.1f} ms, "
              f"p95 {np.percentile(times, 95) * 1e3:.1f} ms, errors {len(errors)}, "
              f"clients not on their last result {wrong}, RSS {rss0:.0f} -> {rss1:.0f} MB "
              f"({rss1 - rss0:+.1f} MB)")
        for c in clients:
            c.close()
        churn_errors = 0
        rss_warm = None
        for i in range(args.churn):
            try:
                c = ViserTestClient(port)
                if not c.wait_for(lambda c=c: bool(c.gui), 20):
                    churn_errors += 1
                c.close()
            except Exception:
                churn_errors += 1
            if i == min(99, args.churn - 1):
                time.sleep(1.0)
                rss_warm = rss_mb(proc.pid)
        deadline = time.monotonic() + 30
        while healthz(port) != "ok sessions=0" and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(1.0)
        rss_end = rss_mb(proc.pid)
        print(f"churn: {args.churn} connect/disconnect cycles: errors {churn_errors}, "
              f"{healthz(port)}, RSS after warm-up {rss_warm:.0f} MB -> {rss_end:.0f} MB "
              f"({rss_end - (rss_warm or rss_end):+.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
