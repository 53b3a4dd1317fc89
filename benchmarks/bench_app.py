"""Speed of the explorer: slider round trips over real websockets, server work, page load.

    python benchmarks/bench_app.py              # full run (about two minutes)
    python benchmarks/bench_app.py --quick      # fewer changes, for a smoke run
    python benchmarks/bench_app.py --no-browser # skip the Chromium page-load figure

Figures (medians and 95th percentiles; the machines are shared and noisy):
* round trip: a protocol client (tests/viser_client.py) on 127.0.0.1 changes the wire-tension
  slider and waits for the hysteresis figure that shows the new value; 200 changes, one client;
  then 8 clients at once, each dragging the slider of its own session;
* server work per change: the session's compute + publish, in-process; the same-run baseline
  is the same publish through viser's ``GuiPlotlyHandle.figure`` (a validated ``go.Figure``);
* page load: headless Chromium (SwiftShader) from navigation to the first frame that draws
  the assemblies (more than 50,000 triangles).

Targets (issue 4): round trip median <= 50 ms and p95 <= 100 ms with one client, p95 <= 150 ms
with 8; server work median <= 16 ms; page load <= 5 s.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time
from pathlib import Path

import numpy as np
import viser

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from browser import MAX_TRIANGLES, chromium_page, unavailable_reason  # noqa: E402
from viser_client import ViserTestClient  # noqa: E402

from app import plots  # noqa: E402
from app.server import Explorer  # noqa: E402
from app.session import Session, compute  # noqa: E402


def p95(xs: list[float]) -> float:
    return float(np.percentile(xs, 95))


def round_trips(port: int, n: int, offset: float, out: list[float]) -> None:
    c = ViserTestClient(port)
    try:
        h = c.wait_ready()
        slider = c.find("f_t [N]")
        for i in range(n):
            v = round(offset + 0.01 * (i + 1), 4)
            want = f'"jammed ({v:g} N)"'
            t0 = time.perf_counter()
            c.set_value(slider, v)
            if not c.wait_for(lambda want=want: want in c.plot_json(h), 10):
                raise RuntimeError(f"no update for {v}")
            out.append(time.perf_counter() - t0)
    finally:
        c.close()


def bench_round_trip(n: int, clients: int) -> list[float]:
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    try:
        times: list[float] = []
        threads = [threading.Thread(target=round_trips, args=(ex.port, n, 1.0 + k, times))
                   for k in range(clients)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        return times
    finally:
        ex.stop()


class _Quiet:
    def notify(self, *a: object) -> None:
        pass

    def download(self, *a: object) -> None:
        pass


def bench_server_work(n: int) -> dict[str, float]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    q = _Quiet()
    s = Session(server.gui, server.scene, server.atomic, notify=q.notify, download=q.download,
                fast_render=True)
    s.runner.wait_idle(60)
    try:
        ours, base = [], []
        for i in range(n):
            st = s.state.with_values({"f_t": 2.0 + 0.01 * i})
            t0 = time.perf_counter()
            c = compute(st)
            s._publish(c)
            ours.append(time.perf_counter() - t0)
            # baseline: the same figures through viser's validated go.Figure path
            t0 = time.perf_counter()
            c = compute(st)
            s._publish(c)
            for kind, traces in (("hysteresis", plots.hysteresis_traces(c.comparison, 0)),
                                 ("time", plots.force_time_traces(c.comparison, 0))):
                s.handles[f"plot:{kind}"].figure = plots.make_figure(kind, traces)
            base.append(time.perf_counter() - t0)
        return {"median_s": statistics.median(ours), "baseline_median_s": statistics.median(base)}
    finally:
        s.close()
        server.stop()


def bench_page_load(repeats: int) -> list[float]:
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    out = []
    try:
        for _ in range(repeats):
            with chromium_page() as page:
                t0 = time.perf_counter()
                page.goto(ex.url)
                page.wait_for_function("() => !!window.__viserTestpoints", timeout=120_000)
                if page.evaluate(MAX_TRIANGLES, [50_000, 120_000]) <= 50_000:
                    raise RuntimeError("the assemblies were never drawn")
                out.append(time.perf_counter() - t0)
    finally:
        ex.stop()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-browser", action="store_true")
    args = ap.parse_args(argv)
    n = 20 if args.quick else 200
    one = bench_round_trip(n, 1)
    print(f"slider round trip, 1 client, {len(one)} changes: median "
          f"{statistics.median(one) * 1e3:.1f} ms, p95 {p95(one) * 1e3:.1f} ms")
    many = bench_round_trip(max(5, n // 4), 8)
    print(f"slider round trip, 8 clients (own sessions), {len(many)} changes: median "
          f"{statistics.median(many) * 1e3:.1f} ms, p95 {p95(many) * 1e3:.1f} ms")
    w = bench_server_work(max(10, n // 2))
    print(f"server work per change (model + plots + scene): median {w['median_s'] * 1e3:.2f} ms;"
          f" through go.Figure: {w['baseline_median_s'] * 1e3:.2f} ms "
          f"({w['baseline_median_s'] / w['median_s']:.1f}x)")
    if args.no_browser:
        return 0
    reason = unavailable_reason()
    if reason:
        print(f"page load: not measured ({reason})")
        return 0
    loads = bench_page_load(2 if args.quick else 5)
    print(f"page load to first rendered frame (Chromium, SwiftShader), {len(loads)} loads: "
          f"median {statistics.median(loads):.2f} s, max {max(loads):.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
