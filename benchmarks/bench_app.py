"""Speed of the explorer: slider round trips over real websockets, server work, page load.

    python benchmarks/bench_app.py              # full run (about two minutes)
    python benchmarks/bench_app.py --quick      # fewer changes, for a smoke run
    python benchmarks/bench_app.py --no-browser # skip the Chromium page-load figure
    python benchmarks/bench_app.py --against-bare 3  # only issue 16's figures, 3 repeats

Figures (medians and 95th percentiles; the machines are shared and noisy):
* round trip: a protocol client (tests/viser_client.py) on 127.0.0.1 changes the wire-tension
  slider and waits for the hysteresis figure that shows the new value; 200 changes, one client;
  then 8 clients at once, each dragging the slider of its own session;
* server work per change: the session's compute + publish, in-process; the same-run baseline
  is the same publish through viser's ``GuiPlotlyHandle.figure`` (a validated ``go.Figure``);
* arm mode per change (issue 22): a tab in arm mode (3 modules, the bending preset's 2000
  steps) takes a new tension of module 1; from the change to its runs (the pattern and
  "none"), tables, plot and 3D published, in-process; against the same tab's single-module
  change (the wire tension) in the same run;
* page load: headless Chromium (SwiftShader) from navigation to the first frame that draws
  the assemblies;
* typed value to plot, in Chromium under SwiftShader (no GPU): type a wire tension into its box,
  press Enter, and wait until the page's hysteresis plot holds the new curve; and a drag of
  the slider's thumb (10 moves), until the plot holds the drag's last value. Measured on the
  software-renderer fast path the explorer switches a tab to on its own, against the same tab
  forced back to high quality (environment map, shadows, full meshes) in the same run.

* against a bare viser app (one slider, one plotly figure) served in the same run: page to
  first plot, a second ``--shared`` viewer against the first (opened once the first has
  settled, and again while the first is still loading), and a 10-move drag from
  mouse-up to the plot that shows its last value; the first design map in a fresh process.

Targets (issue 4): round trip median <= 50 ms and p95 <= 100 ms with one client, p95 <= 150 ms
with 8; server work median <= 16 ms; page load <= 5 s. Issue 10: typed value to plot under
SwiftShader under 1 s. Issue 16.4: page to first plot <= 1.5x the bare app, a second
``--shared`` viewer <= 1.5x the first, first design map <= 3 s; 16.5: a drag <= 1.5x the
bare app.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np
import viser

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from browser import (  # noqa: E402
    FIND_INPUT,
    MAX_TRIANGLES,
    PLOTS_READY,
    chromium_page,
    chromium_pages,
    page_constant,
    unavailable_reason,
)
from scalejam_app import plots, scene  # noqa: E402
from scalejam_app.compute import MapSpec, Request, compute  # noqa: E402
from scalejam_app.page import RecordingPage  # noqa: E402
from scalejam_app.scene import FAST_MESH, SceneView, bounds, frame_camera  # noqa: E402
from scalejam_app.server import Explorer  # noqa: E402
from scalejam_app.session import Session  # noqa: E402
from viser_client import ViserTestClient  # noqa: E402

from scalejam_core.geometry import build_geometry, pose_from_result  # noqa: E402
from scalejam_core.scenario import Scenario  # noqa: E402


def p95(xs: list[float]) -> float:
    return float(np.percentile(xs, 95))


def round_trips(port: int, n: int, offset: float, out: list[float]) -> None:
    c = ViserTestClient(port)
    try:
        h = c.wait_ready()
        slider = c.find("wire tension f_t [N]")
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


def bench_server_work(n: int) -> dict[str, float]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    s = Session(server.gui, server.scene, server.atomic, RecordingPage(), fast_render=True)
    s.wait_ready(60)
    s.runner.wait_idle(60)
    try:
        ours, base = [], []
        for i in range(n):
            st = s.state.with_values({"f_t": 2.0 + 0.01 * i})
            t0 = time.perf_counter()
            c = s._compute(Request(st))
            s._publish(c)
            ours.append(time.perf_counter() - t0)
            # baseline: the same figures through viser's validated go.Figure path
            t0 = time.perf_counter()
            c = s._compute(Request(st))
            s._publish(c)
            for kind, traces in (("hysteresis", plots.hysteresis_traces(c.comparison, 0)),
                                 ("time", plots.force_time_traces(c.comparison, 0))):
                s.results.plot(kind).figure = plots.make_figure(kind, traces)
            base.append(time.perf_counter() - t0)
        return {"median_s": statistics.median(ours), "baseline_median_s": statistics.median(base)}
    finally:
        s.close()
        server.stop()


def bench_arm_work(n: int) -> dict[str, float]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    s = Session(server.gui, server.scene, server.atomic, RecordingPage(), fast_render=True,
                preset="bending-straight")
    s.wait_ready(60)
    s.arm.set_mode(True)
    s.arm.wait_idle(120)  # the first run compiles (or loads) the arm's kernel
    try:
        arm, single = [], []
        for i in range(n):
            t0 = time.perf_counter()
            s.arm.change(lambda a, i=i: a.with_tension(1, 1.0 + 0.01 * i))
            s.arm.wait_idle(60)
            arm.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            s.change(lambda st, i=i: st.with_values({"f_t": 1.0 + 0.01 * i}))
            s.runner.wait_idle(60)
            s.arm.wait_idle(60)  # the single module's change reruns the arm too (its steps)
            single.append(time.perf_counter() - t0)
        return {"median_s": statistics.median(arm), "p95_s": p95(arm),
                "single_median_s": statistics.median(single)}
    finally:
        s.close()
        server.stop()


SHOWS = "(v) => document.querySelector('.js-plotly-plot').data[0].name.includes(`(${v} N)`)"


def bench_typed_and_dragged(repeats: int, quality: bool) -> dict[str, list[float]]:
    """Typed value -> plot, and a 10-move drag -> plot, in Chromium (SwiftShader)."""
    ex = Explorer(host="127.0.0.1", port=0)  # not --fast-render: the tab detects the renderer
    typed, dragged = [], []
    try:
        with chromium_page((1600, 1000)) as page:
            page.goto(ex.url)
            page.wait_for_function(PLOTS_READY, timeout=120_000)
            session = next(iter(ex.sessions.values()))
            session.wait_ready(60)
            if quality:  # the baseline: this tab forced back to the GPU path
                session.set_render(fast=False)
            session.runner.wait_idle(60)
            assert page.evaluate(FIND_INPUT, "wire tension f_t [N]")
            box = page.locator("[data-test='wire tension f_t [N]']")
            for i in range(repeats):
                v = 11 + i
                box.click()
                box.press("Control+a")
                box.type(str(v))
                t0 = time.perf_counter()
                box.press("Enter")
                page.wait_for_function(SHOWS, arg=v, timeout=120_000)
                typed.append(time.perf_counter() - t0)
            thumb = page.locator("[role=slider]").first
            b = thumb.bounding_box()
            assert b is not None
            for i in range(max(1, repeats // 2)):
                x, y = b["x"] + b["width"] / 2, b["y"] + b["height"] / 2
                page.mouse.move(x, y)
                page.mouse.down()
                t0 = time.perf_counter()
                for k in range(10):
                    page.mouse.move(x + 4 * (k + 1) * (1 if i % 2 == 0 else -1), y)
                page.mouse.up()
                last = float(session.controls.handles["f_t"].value)
                page.wait_for_function(SHOWS, arg=f"{last:g}", timeout=120_000)
                dragged.append(time.perf_counter() - t0)
                b = thumb.bounding_box()
                assert b is not None
    finally:
        ex.stop()
    return {"typed": typed, "dragged": dragged}


def bench_page_load(repeats: int) -> list[float]:
    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    out = []
    try:
        for _ in range(repeats):
            with chromium_page() as page:
                t0 = time.perf_counter()
                page.goto(ex.url)
                page.wait_for_function("() => !!window.__viserTestpoints", timeout=120_000)
                if page.evaluate(MAX_TRIANGLES, [20_000, 120_000]) <= 20_000:
                    raise RuntimeError("the assemblies were never drawn")
                out.append(time.perf_counter() - t0)
    finally:
        ex.stop()
    return out


class BareApp:
    """The baseline of issue 16.4: a bare viser app with one slider and one plotly figure,
    served the same way (127.0.0.1, port 0) in the same run."""

    def __init__(self) -> None:
        self.server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        x = np.linspace(0.0, 1.0, plots.MAX_POINTS)
        slider = self.server.gui.add_slider("f", min=0.0, max=20.0, step=0.1, initial_value=10.0)
        fig = plots.make_figure("hysteresis", [{"type": "scatter", "x": x.tolist(),
                                                "y": (10.0 * x).tolist(), "name": "f 10"}])
        plot = self.server.gui.add_plotly(fig)
        # viser runs callbacks on a thread pool: without the lock, a busy machine let an older
        # value's figure land after the newer one's, and a drag's last value was never shown
        lock = threading.Lock()

        @slider.on_update
        def _(_: object) -> None:
            with lock:  # the latest value is read and drawn last
                v = slider.value
                plot.figure = plots.make_figure("hysteresis", [{
                    "type": "scatter", "x": x.tolist(), "y": (v * x).tolist(),
                    "name": f"f {v:g}"}])

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.get_port()}/"

    def stop(self) -> None:
        self.server.stop()


# The value a slider's thumb shows (Mantine puts it in aria-valuenow), and whether the first
# plot's first trace is named for it: the bare app names it "f <v>", the explorer
# "jammed (<v> N)".
THUMB_VALUE = "(t) => Number(t.getAttribute('aria-valuenow'))"
NAMED = """([prefix, suffix]) => { const g = document.querySelector('.js-plotly-plot');
  return !!(g && g.data && g.data.length && g.data[0].name === prefix + suffix); }"""
# In the page: the time of the drag's mouse-up, and, for each redraw of the first plot, its
# first trace's name and the time the frame that shows it has been painted (a task after the
# next animation frame), on the page's own clock: no round trip to the test driver counts.
RECORD = """() => { const r = window.__drag = window.__drag || {up: 0, shown: []};
  if (!r.hooked) { r.hooked = true; window.addEventListener('pointerup', () => {
    r.up = performance.now(); }, true); }
  const g = document.querySelector('.js-plotly-plot');
  if (g && g.on && !g.__dragHooked) { g.__dragHooked = true;
    g.on('plotly_afterplot', () => { const name = g.data && g.data[0] && g.data[0].name;
      requestAnimationFrame(() => { const ch = new MessageChannel();
        ch.port1.onmessage = () => r.shown.push([name, performance.now()]);
        ch.port2.postMessage(0); }); }); }
  r.shown = []; }"""
PAINTED = """(name) => { const r = window.__drag; const hit = r.shown.find((s) => s[0] === name);
  return hit ? hit[1] - r.up : null; }"""


def drag_to_plot(page: Any, thumb: Any, sign: int, prefix: str, unit: str
                 ) -> tuple[float, float]:
    """Ten 4-px moves of a slider's thumb, then mouse-up. Seconds from mouse-up until the
    test driver sees the first plot hold the thumb's final value; and, on the page's clock,
    from the mouse-up to the painted frame that shows it (what a person sees: the driver's
    figure adds its round trips to the page, each of which waits behind a 3D frame).

    The thumb is found before the drag: the locator's search of the explorer's larger document
    took 80 ms a read against the bare app's 20 ms (2026-12-24, two jobs beside; an element
    handle reads in 2-3 ms in either), a cost of the test driver that counted against the
    explorer inside the timed window."""
    page.evaluate(RECORD)
    thumb = thumb.element_handle()
    b = thumb.bounding_box()
    assert b is not None
    x, y = b["x"] + b["width"] / 2, b["y"] + b["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(10):
        page.mouse.move(x + 4 * (k + 1) * sign, y)
    page.mouse.up()
    t0 = time.perf_counter()
    v = thumb.evaluate(THUMB_VALUE)
    page.wait_for_function(NAMED, arg=[prefix, f"{v:g}{unit}"], timeout=120_000)
    seen = time.perf_counter() - t0
    painted = page.wait_for_function(PAINTED, arg=f"{prefix}{v:g}{unit}", timeout=120_000)
    return seen, max(0.0, float(painted.json_value()) / 1e3)


def bench_drag_against_bare(repeats: int) -> dict[str, list[float]]:
    """Issue 16.5: the same 10-move drag on the bare app's slider and on the explorer's
    wire-tension slider (its fast path, picked by itself under SwiftShader), interleaved in
    one run, each app in a browser of its own (in one browser the two tabs share a renderer
    process, and the explorer's 3D frames delayed the bare app's plots)."""
    out: dict[str, list[float]] = {k: [] for k in ("bare", "explorer", "bare painted",
                                                   "explorer painted")}
    bare, ex = BareApp(), Explorer(host="127.0.0.1", port=0)
    try:
        with chromium_pages(2, (1600, 1000)) as (bp, ep):
            bp.goto(bare.url)
            bp.wait_for_function(PLOTS_READY, timeout=300_000)
            ep.goto(ex.url)
            ep.wait_for_function(PLOTS_READY, timeout=300_000)
            session = next(iter(ex.sessions.values()))
            session.wait_ready(120)
            session.runner.wait_idle(120)
            assert ep.evaluate(FIND_INPUT, "wire tension f_t [N]")
            # the f_t slider's thumb: the one in the same control as the labelled box
            thumb = ep.locator("[data-test='wire tension f_t [N]']").locator(
                "xpath=ancestor::div[.//*[@role='slider']][1]").locator("[role=slider]")
            for i in range(repeats):
                sign = 1 if i % 2 == 0 else -1
                for who, page, t, prefix, unit in (
                        ("bare", bp, bp.locator("[role=slider]").first, "f ", ""),
                        ("explorer", ep, thumb.first, "jammed (", " N)")):
                    seen, painted = drag_to_plot(page, t, sign, prefix, unit)
                    out[who].append(seen)
                    out[f"{who} painted"].append(painted)
    finally:
        bare.stop()
        ex.stop()
    return out


FRAMES = """() => new Promise((res) => { const ts = []; const m = window.__viserMutable;
  const f = () => { ts.push(performance.now());
    if (ts.length < 12) { m.requestRender(); requestAnimationFrame(f); } else res(ts); };
  m.requestRender(); requestAnimationFrame(f); })"""
# Resolves once the page's DOM has not changed for ``ms`` (or after ``cap`` ms): its panel is up
# and its first results are in. (Not "no long task": viser draws a heartbeat frame every second,
# which on a software renderer is a long task of its own.)
SETTLED = """([ms, cap]) => new Promise((res) => { const t0 = performance.now();
  let last = t0; const obs = new MutationObserver(() => { last = performance.now(); });
  obs.observe(document.body, { childList: true, subtree: true, attributes: true,
                               characterData: true });
  const f = () => { const now = performance.now();
    if (now - last >= ms || now - t0 >= cap) { obs.disconnect(); res(now - t0); }
    else setTimeout(f, 100); };
  f(); })"""
# The page's 3D pixel ratio, as app/web/explorer.js sets it on a software renderer (null: the
# device's).
FIXED_DPR = "(dpr) => window.__viserTestpoints.devSettings.set({fixedDpr: dpr})"
SOFTWARE_RESOLUTION = page_constant("SOFTWARE_RESOLUTION")  # app/web/explorer.js's
# The software path before issue 16.5: four vertices per tooth and four slices, the standard
# material, the device's pixel ratio: the baseline of the frame-time figure.
OLD_FAST_MESH = dataclasses.replace(FAST_MESH, angular_per_tooth=4, scale_slices=4)
OLD_STYLE = {"cast_shadow": False, "receive_shadow": False}


def bench_frame_time(repeats: int) -> dict[str, list[float]]:
    """One 3D frame of the tension preset's module pair framed as the explorer frames it
    (Chromium, SwiftShader, fast path, a 720 x 875 canvas, the size of the explorer's at
    1600 x 1000): the software path as it is and as it was before issue 16.5, alternated in
    one page [s]."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    c = compute(Request(Scenario.from_preset("tension"), fast_mesh=True))
    out: dict[str, list[float]] = {"now": [], "before": []}
    clients: list[viser.ClientHandle] = []
    connected = threading.Event()
    server.on_client_connect(lambda cl: (clients.append(cl), connected.set()))
    try:
        with chromium_page((720, 875)) as page:
            page.goto(f"http://127.0.0.1:{server.get_port()}/")
            page.wait_for_function("() => !!window.__viserTestpoints", timeout=120_000)
            assert connected.wait(120)
            client = clients[0]
            for i in range(2 * repeats):
                which = ("now", "before")[i % 2]
                server.scene.reset()
                with mock.patch.object(scene, "mesh_style", scene.mesh_style if which == "now"
                                       else lambda fast: OLD_STYLE):
                    view = SceneView(server.scene, server.atomic, fast=True)
                    geom = build_geometry(c.geometry.design,
                                          FAST_MESH if which == "now" else OLD_FAST_MESH)
                    view.build(geom, ("jammed", "unjammed"))
                view.show(pose_from_result(geom, c.comparison.jammed, 0),
                          pose_from_result(geom, c.comparison.unjammed, 0), (10.0, 0.0))
                cam = client.camera
                cam.position, cam.look_at = frame_camera(bounds(geom, view.offset),
                                                         720 / 875, cam.fov)
                page.evaluate(FIXED_DPR, SOFTWARE_RESOLUTION if which == "now" else None)
                page.wait_for_function(MAX_TRIANGLES, arg=[10_000 if which == "now" else
                                                           20_000, 60_000], timeout=120_000)
                ts = page.evaluate(FRAMES)
                out[which].append(statistics.median(np.diff(ts)) / 1e3)
    finally:
        server.stop()
    return out


def page_to_first_plot(url: str) -> float:
    """Navigation to the first plotly figure with data (Chromium, SwiftShader) [s]."""
    with chromium_page() as page:
        t0 = time.perf_counter()
        page.goto(url)
        page.wait_for_function(PLOTS_READY, timeout=300_000)
        return time.perf_counter() - t0


def bench_against_bare(repeats: int) -> dict[str, list[float]]:
    """Page to first plot: the explorer (one tab, its own session), a second viewer of a
    ``--shared`` explorer, and the bare app, interleaved. The second viewer opens while the
    first is still open: once the first has settled (its 3D drawn, then a second without a
    change on its page: the figure of issue 16.4), and again the moment the first shows its
    plot (two pages loading at once on two cores: shown, no target)."""
    out: dict[str, list[float]] = {"bare": [], "explorer": [], "shared first": [],
                                   "shared second": [], "second at once": []}
    bare, ex = BareApp(), Explorer(host="127.0.0.1", port=0)
    try:
        for _ in range(repeats):
            out["bare"].append(page_to_first_plot(bare.url))
            out["explorer"].append(page_to_first_plot(ex.url))
    finally:
        bare.stop()
        ex.stop()
    for _ in range(repeats):
        for when in ("settled", "at once"):
            shared = Explorer(host="127.0.0.1", port=0, shared=True)
            try:
                with chromium_page() as first:
                    t0 = time.perf_counter()
                    first.goto(shared.url)
                    first.wait_for_function(PLOTS_READY, timeout=300_000)
                    if when == "settled":
                        out["shared first"].append(time.perf_counter() - t0)
                        # the presenter's page is up: its 3D drawn, then a second without a
                        # change on the page (the audience opens the link after its load)
                        first.wait_for_function("() => !!window.__viserTestpoints")
                        first.evaluate(MAX_TRIANGLES, [5_000, 120_000])
                        first.evaluate(SETTLED, [1000, 60_000])
                    second = first.context.new_page()  # a second viewer, the first still open
                    t0 = time.perf_counter()
                    second.goto(shared.url)
                    second.wait_for_function(PLOTS_READY, timeout=300_000)
                    key = "shared second" if when == "settled" else "second at once"
                    out[key].append(time.perf_counter() - t0)
            finally:
                shared.stop()
    return out


MAP_TIMED = """
import sys, time
from scalejam_core.warmup import announce_and_compile
announce_and_compile(None)  # as `scalejam serve` does before it serves (a no-op when cached)
t0 = time.perf_counter()
from scalejam_app.compute import MapSpec, Request, compute
from scalejam_app.scene import GeometryCache
from scalejam_app.startup import warm_up
from scalejam_core.scenario import Scenario
imports = time.perf_counter() - t0
geometry = GeometryCache()
if sys.argv[1] == "warm-up":
    warm_up("tension", geometry)  # what a server does when it starts (app/server.py)
t0 = time.perf_counter()
compute(Request(Scenario.from_preset("tension"), fast_mesh=True,
                map_spec=MapSpec("alpha", "f_t", "jammed_peak_force_N")), geometry=geometry)
print(imports, time.perf_counter() - t0)
"""


def bench_first_map() -> dict[str, float]:
    """The first design map (25 x 25 over alpha and f_t, with the preset's first run) in a
    fresh Python process, after the server's start-up work (its imports and warm-up) and after
    the imports alone; and again in this process (warm) [s]."""
    out = {}
    for how in ("warm-up", "imports"):
        r = subprocess.run([sys.executable, "-c", MAP_TIMED, how], capture_output=True,
                           text=True, check=True)
        out["imports_s"], out[how] = (float(x) for x in r.stdout.split()[-2:])
    request = Request(Scenario.from_preset("tension"),
                      map_spec=MapSpec("alpha", "f_t", "jammed_peak_force_N"))
    compute(request)  # this process may not have run the model yet
    t0 = time.perf_counter()
    compute(request)
    out["warm"] = time.perf_counter() - t0
    return out


def print_first_map() -> None:
    m = bench_first_map()
    print(f"first design map (25 x 25) in a fresh server process: {m['warm-up']:.2f} s after "
          f"its start-up work (target <= 3 s), {m['imports']:.2f} s without the warm-up; "
          f"{m['warm']:.2f} s warm (the imports before it: {m['imports_s']:.2f} s)")


def against_bare(repeats: int) -> None:
    """Print issue 16's figures against the bare app (items 4 and 5), with load averages."""
    print(f"load average {os.getloadavg()[0]:.2f} (1 min) on {os.cpu_count()} cores")
    vs = bench_against_bare(repeats)
    med = {k: statistics.median(v) for k, v in vs.items()}
    print(f"page to first plot (Chromium, SwiftShader), medians of {len(vs['bare'])}: bare "
          f"viser app {med['bare']:.2f} s, explorer {med['explorer']:.2f} s "
          f"({med['explorer'] / med['bare']:.2f}x bare; target <= 1.5x); --shared: first "
          f"viewer {med['shared first']:.2f} s, second {med['shared second']:.2f} s "
          f"({med['shared second'] / med['shared first']:.2f}x the first; target <= 1.5x); a "
          f"second opened the moment the first shows its plot: {med['second at once']:.2f} s "
          f"({med['second at once'] / med['shared first']:.2f}x)")
    f = bench_frame_time(max(3, 2 * repeats))
    fn, fb = statistics.median(f["now"]), statistics.median(f["before"])
    print(f"3D frame of the module pair (SwiftShader, fast path), medians of {len(f['now'])}: "
          f"{fn * 1e3:.0f} ms as the software path draws it (coarser meshes, toon shading, "
          f"{SOFTWARE_RESOLUTION:g} of the pixel ratio), {fb * 1e3:.0f} ms as it drew it before "
          f"issue 16.5 ({fb / fn:.2f}x)")
    d = bench_drag_against_bare(max(3, 2 * repeats))
    b, e = statistics.median(d["bare"]), statistics.median(d["explorer"])
    print(f"10-move drag, mouse-up to plot (SwiftShader), medians of {len(d['bare'])}: bare "
          f"viser app {b:.3f} s, explorer {e:.3f} s ({e / b:.2f}x bare; target <= 1.5x)")
    b, e = statistics.median(d["bare painted"]), statistics.median(d["explorer painted"])
    print(f"  the same drags on the page's clock, mouse-up to the painted final plot: bare "
          f"{b * 1e3:.0f} ms, explorer {e * 1e3:.0f} ms ({e / max(b, 1e-3):.2f}x bare)")
    print(f"load average {os.getloadavg()[0]:.2f} (1 min)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-browser", action="store_true")
    ap.add_argument("--against-bare", type=int, metavar="N", default=0,
                    help="only issue 16's figures against the bare app, N repeats each")
    args = ap.parse_args(argv)
    if args.against_bare:
        print_first_map()
        reason = unavailable_reason()
        if reason:
            print(f"against the bare app: not measured ({reason})")
            return 0
        against_bare(args.against_bare)
        return 0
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
    a = bench_arm_work(max(10, n // 4))
    print(f"arm mode per change (3 modules, 2000 steps, both runs + tables + 3D): median "
          f"{a['median_s'] * 1e3:.1f} ms, p95 {a['p95_s'] * 1e3:.1f} ms; the same tab's "
          f"single-module change (with the arm rerun): {a['single_median_s'] * 1e3:.1f} ms")
    print_first_map()
    if args.no_browser:
        return 0
    reason = unavailable_reason()
    if reason:
        print(f"page load: not measured ({reason})")
        return 0
    against_bare(1 if args.quick else 3)
    loads = bench_page_load(2 if args.quick else 5)
    print(f"page load to first rendered frame (Chromium, SwiftShader), {len(loads)} loads: "
          f"median {statistics.median(loads):.2f} s, max {max(loads):.2f} s")
    k = 3 if args.quick else 8
    fast = bench_typed_and_dragged(k, quality=False)
    slow = bench_typed_and_dragged(max(2, k // 2), quality=True)
    for what in ("typed", "dragged"):
        f, q = statistics.median(fast[what]), statistics.median(slow[what])
        print(f"{what} value to plot (SwiftShader): fast path (auto-detected) median {f:.2f} s, "
              f"max {max(fast[what]):.2f} s ({len(fast[what])}); high quality median "
              f"{q:.2f} s ({len(slow[what])}): {q / f:.1f}x slower")
    return 0


if __name__ == "__main__":
    sys.exit(main())
