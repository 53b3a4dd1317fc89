"""Soak the explorer: the long versions of tests/test_hardening.py's load and churn checks.

    python benchmarks/soak_app.py                # 20 clients x 5 Hz x 60 s, 1,000 churns
    python benchmarks/soak_app.py --seconds 10 --churn 200

The server runs in its own process (``python -m scalejam_app``), as it would for browsers.
Reports the round-trip median and p95, errors, whether every client ends on the model's result
for its last input, the server's RSS growth under load, and sessions left and RSS drift over
the churn; then how long one tab waits for its result while another tab's computation takes 3 s.
Targets (checked here, not in the tests: they depend on how busy the machine is): p95 <= 150 ms,
0 errors, RSS growth < 30 MB under load; churn 0 errors, 0 sessions left, RSS flat after
warm-up within 20 MB; the other tab's round trip < 2 s (and well under the 3 s computation).
Memory and latency under attack are benchmarks/soak_security.py's.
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

from scalejam_app.server import Explorer  # noqa: E402
from serverproc import rss_mb, served, status  # noqa: E402
from test_hardening import connect, drive_load  # noqa: E402
from viser_client import ViserTestClient  # noqa: E402

P95_TARGET = 0.150  # [s]
RSS_LOAD_TARGET = 30.0  # [MB]
RSS_CHURN_TARGET = 20.0  # [MB]
OTHER_TAB_TARGET = 2.0  # [s], while one tab computes for 3 s


def verdict(ok: bool) -> str:
    return "ok" if ok else "MISSED"


def slow_session_figure(repeats: int = 5) -> str:
    """One tab's computation takes 3 s; how long another tab waits for its own result."""
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    waits: list[float] = []
    try:
        a, b = ViserTestClient(ex.port), ViserTestClient(ex.port)
        a.wait_ready()
        hb = b.wait_ready()
        slow = ex.sessions[min(ex.sessions)]
        real_fn = slow.runner._fn

        def slow_fn(state):
            time.sleep(3.0)
            return real_fn(state)

        slow.runner._fn = slow_fn
        for k in range(repeats):
            a.set_value(a.find("wire tension f_t [N]"), 3.0 + k)
            time.sleep(0.2)
            v = 8.0 + k
            t0 = time.perf_counter()
            b.set_value(b.find("wire tension f_t [N]"), v)
            b.wait_for(lambda v=v: f'"jammed ({v:g} N)"' in b.plot_json(hb), 30)
            waits.append(time.perf_counter() - t0)
            slow.runner.wait_idle(30)
        a.close()
        b.close()
    finally:
        ex.stop()
    worst = max(waits)
    return (f"slow session: the other tab's round trip while one computes for 3 s: median "
            f"{statistics.median(waits) * 1e3:.0f} ms, worst {worst * 1e3:.0f} ms "
            f"(ratio to the 3 s computation {worst / 3.0:.2f}; target < "
            f"{OTHER_TAB_TARGET:g} s: {verdict(worst < OTHER_TAB_TARGET)})")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--hz", type=float, default=5.0)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--churn", type=int, default=1000)
    args = ap.parse_args(argv)
    with served("--max-sessions", str(max(64, args.clients + 8))) as (proc, port):
        clients, plots = connect(port, args.clients)
        drive_load(clients, plots, 2.0, args.hz)  # warm-up
        rss0 = rss_mb(proc.pid)
        times, errors, last = drive_load(clients, plots, args.seconds, args.hz)
        time.sleep(1.0)
        wrong = sum(f'"jammed ({last[k]:g} N)"' not in c.plot_json(plots[k])
                    for k, c in enumerate(clients) if k in last)
        rss1 = rss_mb(proc.pid)
        p95 = float(np.percentile(times, 95))
        print(f"load: {args.clients} clients x {args.hz:g} Hz x {args.seconds:g} s: "
              f"{len(times)} round trips, median {statistics.median(times) * 1e3:.1f} ms, "
              f"p95 {p95 * 1e3:.1f} ms (target <= {P95_TARGET * 1e3:.0f} ms: "
              f"{verdict(p95 <= P95_TARGET)}), errors {len(errors)}, "
              f"clients not on their last result {wrong}, RSS {rss0:.0f} -> {rss1:.0f} MB "
              f"({rss1 - rss0:+.1f} MB; target < {RSS_LOAD_TARGET:g} MB: "
              f"{verdict(rss1 - rss0 < RSS_LOAD_TARGET)})")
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
        while status(port) != "ok sessions=0" and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(2.0)  # freed memory is given back a second after the last tab leaves
        rss_end = rss_mb(proc.pid)
        drift = rss_end - (rss_warm or rss_end)
        print(f"churn: {args.churn} connect/disconnect cycles: errors {churn_errors}, "
              f"{status(port)}, RSS after warm-up {rss_warm:.0f} MB -> {rss_end:.0f} MB "
              f"({drift:+.1f} MB; target within {RSS_CHURN_TARGET:g} MB: "
              f"{verdict(abs(drift) <= RSS_CHURN_TARGET)})")
    print(slow_session_figure())
    return 0


if __name__ == "__main__":
    sys.exit(main())
