"""The one-file design review: ``scalejam report`` and the explorer's "Download review".

One HTML file that opens offline, from disk, with no server: the jammed and unjammed
assemblies animated over the cycle (a viser scene recording in viser's own client, with play,
pause and scrub), the interactive plots (plotly.js embedded once) with every pin overlaid, the
metrics with the paper's figures and ``validate``'s verdicts, every parameter with its unit,
value and source, and a provenance stamp with the command and link that reproduce it.

The recording is made by the explorer's own :class:`~app.scene.SceneView` (the same build and
show as the live 3D) on a loopback server of its own, framed as the explorer frames a new
viewer. ``--explore`` adds sliders over a grid of precomputed states (:mod:`app.explore`).
A review exported in arm mode adds the arm (:func:`_arm`): its tip hysteresis beside "none",
the tip metrics with their ratios, the per-module table, the pinned arms and the lines that
reproduce it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import html
import io
import json
import platform
import shlex
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import plotly
import plotly.offline
import viser

import scalejam_core
from scalejam_core import Comparison
from scalejam_core.fit import FitResult
from scalejam_core.formatting import format_value as _fmt
from scalejam_core.geometry import Geometry, pose_from_result
from scalejam_core.options import OPTION_HELP, READING_HELP
from scalejam_core.paramfile import Pin
from scalejam_core.results import comparison_json, metric_rows
from scalejam_core.scenario import Scenario, quantity, setting_names

from . import arm_tables, explore, plots
from .arm_model import ArmComputed
from .controls import label_of, shown
from .scene import (
    BASE_COLORS,
    MODULE_COLOR,
    SIDES,
    GeometryCache,
    SceneView,
    bounds,
    color_key_markdown,
    frame_camera,
    pair_offset,
)

__all__ = ["Review", "build_review", "record_scene", "review_camera"]

FRAMES = 72  # animation frames over one cycle
CYCLE_SECONDS = 8.0  # one cycle plays in this many seconds
REVIEW_FOV = 1.0  # [rad] the vertical field of view the review's 3D is framed for


@dataclass(frozen=True, eq=False)
class Review:
    scenario: Scenario
    comparison: Comparison
    pins: tuple[tuple[Pin, Comparison], ...] = ()
    origin: str = ""  # scheme://host:port for a full link, when known
    command: str = ""  # how it was made (the CLI line), when known
    fit: FitResult | None = None  # a fit made in the explorer, with its residuals
    explore: tuple[explore.Axis, ...] = ()  # sliders over a grid of states (issue 19)
    arm: ArmComputed | None = None  # the arm on screen, when exported in arm mode


def _git_commit() -> str:
    root = Path(scalejam_core.__file__).resolve().parents[1]
    try:
        r = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True,
                           text=True, timeout=5, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    out = r.stdout.strip()
    return out if r.returncode == 0 and len(out) == 40 else "unknown (not a git checkout)"


# A script for the recording's page: viser's client warns each viewer on a software
# rasteriser with a toast; the review's receiver did not ask for that, so it is taken away.
_NO_SOFTWARE_TOAST = """<script>new MutationObserver(function(){
document.querySelectorAll('.mantine-Notification-root').forEach(function(n){
if(n.textContent.indexOf('Software WebGL rendering detected')>=0)n.remove();});})
.observe(document.documentElement,{childList:true,subtree:true});</script>"""


def review_camera(geom: Geometry, offset: float) -> tuple[tuple[float, float, float],
                                                          tuple[float, float, float]]:
    """The review's camera (position, look-at): the explorer's framing of a new viewer."""
    return frame_camera(bounds(geom, offset), 1.0, REVIEW_FOV)


def record_scene(r: Review, frames: int = FRAMES) -> str:
    """The animated 3D as a standalone viser page (its client with the recording inside),
    drawn by the explorer's own :class:`~app.scene.SceneView`."""
    d = r.scenario.design
    geom = GeometryCache(size=1).get(d, fast=True)
    # A server of its own on loopback, only to record with viser's scene serializer (no
    # browser ever connects); its banner is not the user's business.
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        runs = (r.comparison.jammed, r.comparison.unjammed)
        view = SceneView(server.scene, server.atomic, fast=True)
        view.build(geom, tuple(f"{side} ({run.wire_tension_N:g} N)"  # type: ignore[arg-type]
                               for side, run in zip(SIDES, runs, strict=True)))
        cam = server.initial_camera
        cam.position, cam.look_at = review_camera(geom, view.offset)
        cam.up, cam.fov = (0.0, 0.0, 1.0), REVIEW_FOV
        rec = server.get_scene_serializer()
        tensions = (runs[0].wire_tension_N, runs[1].wire_tension_N)
        for i in np.linspace(0, runs[0].t.size - 1, frames).round().astype(int):
            view.show(pose_from_result(geom, runs[0], int(i)),
                      pose_from_result(geom, runs[1], int(i)), tensions)
            rec.insert_sleep(CYCLE_SECONDS / frames)
        page = rec.as_html()
        head = page.index("</head>")
        return page[:head] + _NO_SOFTWARE_TOAST + page[head:]
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def _table(head: list[str], rows: list[list[str]]) -> str:
    h = "".join(f"<th>{html.escape(c)}</th>" for c in head)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>"
                   for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def _metrics(cmp: Comparison) -> str:
    rows = []
    for m in metric_rows(cmp):
        rows.append([m.label + (f" [{m.unit}]" if m.unit else ""), _fmt(m.jammed),
                     _fmt(m.unjammed), _fmt(m.ratio) if m.ratio_key else ""])
    return _table(["metric", "jammed", "unjammed", "ratio"], rows)


def _claims(s: Scenario) -> str:
    from scalejam_core.validate import claims_for  # noqa: PLC0415

    claims = claims_for(s.preset)
    if not claims:
        return "<p>No claim of the paper is about this load case.</p>"
    rows = [[str(c.number), c.claim, c.paper, c.model, c.verdict, c.note] for c in claims]
    return ("<p>The paper's claims for this load case, measured on the preset (as-published "
            "reading; your changes are in the metrics above):</p>"
            + _table(["#", "claim", "paper", "model", "verdict", "note"], rows))


def _parameters(s: Scenario) -> str:
    base = s.base()
    rows = []
    for name in setting_names():
        q = quantity(name)
        rows.append([label_of(name), f"{shown(name, s.value(name)):g}", q.display_unit or "-",
                     "changed" if s.si(name) != base.si(name) else "", q.source])
    opts = s.design.options.as_strings()
    base_opts = base.design.options.as_strings()
    orows = [[name, value, "changed" if value != base_opts[name] else "", OPTION_HELP[name]]
             for name, value in opts.items()]
    steps = ("automatic (refined until the metrics settle)" if s.auto_steps
             else f"{s.protocol.steps_per_cycle} per cycle")
    return (f"<p>Preset <b>{html.escape(s.preset)}</b>, reading <b>{html.escape(s.reading)}"
            f"</b> ({html.escape(READING_HELP[s.reading])}); steps {html.escape(steps)}.</p>"
            + _table(["parameter", "value", "unit", "vs preset", "source"], rows)
            + "<h3>Model options</h3>"
            + _table(["option", "value", "vs reading", "what it reads"], orows))


def _figures(r: Review) -> list[tuple[str, dict[str, Any]]]:
    cmp = r.comparison
    pins = tuple((p.name, c) for p, c in r.pins)
    figs = [("hysteresis", plots.figure_dict("hysteresis", plots.hysteresis_traces(
        cmp, 0, pins=pins))),
        ("time", plots.figure_dict("time", plots.force_time_traces(cmp, 0)))]
    s = r.scenario
    if s.design.load.kind == "bending" and s.design.load.pressure > 0:
        off = s.with_values({"pressure": 0.0}).run()
        ant = plots.Antagonism(neither=off.unjammed, jammed_only=off.jammed,
                               pressurized_only=cmp.unjammed, both=cmp.jammed)
        figs.append(("antagonistic",
                     plots.figure_dict("antagonistic", plots.antagonistic_traces(ant))))
    if r.fit is not None:
        from .studies_panel import residual_figure  # noqa: PLC0415  (the explorer's own figure)

        figs.append(("residuals", residual_figure(r.fit)))
    for _, f in figs:  # no "current instant" markers in a static file
        f["data"] = [t for t in f["data"] if t.get("name") != "now"]
    return figs


def _fit(r: Review) -> str:
    if r.fit is None:
        return ""
    res = r.fit
    rows = [[label_of(p.name), f"{p.value:.5g}", "—" if p.stderr is None else f"{p.stderr:.3g}",
             "—" if p.ci95 is None else f"{p.ci95[0]:.4g} to {p.ci95[1]:.4g}", p.unit or "-"]
            for p in res.parameters]
    curves = [[c.name, f"{c.rmse_N * 1e3:.3g}", "—" if c.r2 is None else f"{c.r2:.4f}"]
              for c in res.curves]
    return ("<h2 id='fit'>Fit to the measurement</h2>"
            f"<p>{res.n_points:,} points; RMSE {res.rmse_N * 1e3:.3g} mN; "
            f"{'converged' if res.converged else 'not converged'}. The residuals are plotted "
            "above.</p>"
            + _table(["parameter", "value", "± std. error", "95% interval", "unit"], rows)
            + _table(["curve", "RMSE [mN]", "R²"], curves)
            + "".join(f"<p><b>Warning:</b> {html.escape(w)}</p>" for w in res.warnings))


def _arm(r: Review, link: str) -> tuple[str, str]:
    """The arm's section and its plot's script ("", "" outside arm mode)."""
    c = r.arm
    if c is None:
        return "", ""
    fig = arm_tables.arm_figure(c, 0)
    fig["data"] = [t for t in fig["data"] if t.get("name") != "now"]  # a static file
    arm_link = f"{link}&{c.state.to_query()}"
    section = (
        f"<h2 id='arm'>An arm of {c.state.modules} modules (extension)</h2>"
        f"<p class='note'>{html.escape(arm_tables.EXTENSION_NOTE.strip('*'))}</p>"
        "<div id='plot-arm' class='plot'></div><h3>Tip</h3>"
        + _table(["tip", arm_tables.pattern_label(c), "none", "ratio"],
                 [list(row) for row in arm_tables.tip_rows(c)])
        + "<h3>Modules (1 = proximal)</h3>"
        + _table(list(arm_tables.MODULE_HEAD), [list(row) for row in arm_tables.module_rows(c)])
        + ("<h3>Pinned arms</h3>" + _table(list(arm_tables.PIN_HEAD), [
            list(row) for row in arm_tables.pin_rows(c)]) if c.pins else "")
        + _table(["", ""], [["reproduce the arm (CLI)", c.command],
                            ["reproduce the arm (explorer link)", arm_link]]))
    script = (f"Plotly.newPlot('plot-arm',{_json_block(fig['data'])},"
              f"{_json_block(fig['layout'])},{{responsive:true,displaylogo:false}});")
    return section, script


def _json_block(doc: Any) -> str:
    """JSON for a <script> block: every ``<`` escaped, so no text in it (a pin named
    ``<!--<script>`` or ``</script>``) can end or change the block."""
    return json.dumps(doc, allow_nan=False, separators=(",", ":")).replace("<", "\\u003c")


def _explore(r: Review, figs: list[tuple[str, dict[str, Any]]], fixed_bytes: int,
             frames: int) -> tuple[str, str]:
    """The sliders' section with its data, and its script (see :mod:`app.explore`)."""
    from scalejam_core.validate import claims_for  # noqa: PLC0415

    s = r.scenario
    geom = GeometryCache(size=1).get(s.design, fast=True)
    offset = pair_offset(s.design)
    position, look_at = review_camera(geom, offset)

    def figures(state: Scenario, cmp: Comparison) -> list[tuple[str, dict[str, Any]]]:
        return _figures(dataclasses.replace(r, scenario=state, comparison=cmp))

    data = explore.explore_data(s, r.explore, frames=frames, figures=figures,
                                fixed_bytes=fixed_bytes, claims=claims_for(s.preset))
    data["plots"] = [f"plot-{k}" for k, _ in figs]
    data["scene"] = {"cycle_seconds": CYCLE_SECONDS,
                     "camera": {"position": position, "look_at": look_at, "fov": REVIEW_FOV},
                     "base_colors": [[c / 255 for c in BASE_COLORS[side]] for side in SIDES],
                     "module_color": [c / 255 for c in MODULE_COLOR]}
    sliders = []
    for k, ax in enumerate(r.explore):
        here = int(np.argmin(np.abs(np.array(ax.values) - s.value(ax.name))))
        sliders.append(
            f'<p><label for="explore-axis-{k}">{html.escape(label_of(ax.name))}</label> '

            f'<input type="range" id="explore-axis-{k}" min="0" max="{len(ax.values) - 1}" '
            f'step="1" value="{here}"> <b id="explore-value-{k}"></b> '
            f"({ax.values[0]:g} to {ax.values[-1]:g}, {len(ax.values)} points)</p>")
    script = (Path(__file__).parent / "web" / "review_explore.js").read_text(encoding="utf-8")
    return (f"""<h2 id="explore">Explore</h2>
<p class="note">{len(data["states"])} states precomputed by the model; moving a slider shows
that grid point in the 3D below (the scales and the module; the spring and the wire are in the
full 3D further down, for the review's own design), in the plots and in this table, offline.
Pins stay fixed. The paper column gives the paper's figure for a metric, its source and the
claim's verdict judged on this point alone.</p>
{"".join(sliders)}
<p>Reproduce this point: <code id="explore-command"></code>
<button id="explore-copy" type="button">Copy</button></p>
<canvas id="explore-3d"></canvas>
<p><button id="explore-play" type="button">Pause</button>
<input type="range" id="explore-frame" min="0" max="{frames - 1}" step="1" value="0"
aria-label="frame"></p>
<table><thead><tr><th>metric</th><th>jammed</th><th>unjammed</th><th>ratio</th>
<th>paper (verdict here)</th></tr></thead>
<tbody id="explore-metrics"></tbody></table><p id="explore-warnings"></p>
<script type="application/json" id="scalejam-explore">{_json_block(data)}</script>""",
            f"<script>{script}</script>")


STYLE = """
body{font:14px/1.45 system-ui,sans-serif;color:#212529;max-width:1180px;margin:1.5rem auto;
padding:0 1rem}h1{font-size:1.5rem}h2{font-size:1.15rem;margin-top:2rem;border-bottom:1px solid
#dee2e6}table{border-collapse:collapse;margin:.5rem 0;font-size:13px}td,th{border:1px solid
#dee2e6;padding:3px 7px;text-align:left;vertical-align:top}th{background:#f1f3f5}
iframe{width:100%;height:540px;border:1px solid #dee2e6}.plots{display:grid;
grid-template-columns:repeat(auto-fit,minmax(460px,1fr));gap:1rem}code{font-size:12px}
.note{color:#495057}#explore-3d{width:100%;height:540px;border:1px solid #dee2e6}
"""


def build_review(r: Review, *, frames: int = FRAMES) -> str:
    """The review as one HTML document (a string)."""
    s, cmp = r.scenario, r.comparison
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")
    query = s.to_query()
    link = f"{r.origin.rstrip('/')}/?{query}" if r.origin else f"?{query}"
    command = r.command or ("scalejam report " + shlex.join(s.cli_args()) + (  # pins: the JSON
        f" --params scalejam-{s.preset}.json" if r.pins else "") + " --out review.html")
    scene = record_scene(r, frames)
    figs = _figures(r)
    plot_divs = "".join(f'<div id="plot-{k}" class="plot"></div>' for k, _ in figs)
    plot_js = "".join(
        f"Plotly.newPlot('plot-{k}',{_json_block(f['data'])},{_json_block(f['layout'])},"
        "{responsive:true,displaylogo:false});" for k, f in figs)
    pins = ""
    if r.pins:
        rows = []
        for p, pc in r.pins:
            rows.append([p.name, p.scenario.preset, p.scenario.reading, _fmt(
                pc.jammed.metrics.peak_force_N * 1e3, unit="mN"), _fmt(pc.ratios.peak_force),
                _fmt(pc.ratios.elastic_stiffness), "?" + p.scenario.to_query()])
        pins = ("<h2 id='pins'>Pinned designs</h2><p>Overlaid on the hysteresis plot in "
                "their own dash.</p>" + _table(["pin", "preset", "reading",
                                                 "jammed peak", "peak ratio",
                                                 "elastic ratio", "link query"], rows))
    data = {"simulate": {"preset": s.preset, "reading": s.reading, **comparison_json(cmp)},
            "scenario": s.to_dict(), "digest": s.digest(),
            "pins": [{"name": p.name, "scenario": p.scenario.to_dict(),
                      "simulate": {"preset": p.scenario.preset, "reading": p.scenario.reading,
                                   **comparison_json(pc)}} for p, pc in r.pins]}
    provenance = [
        ["scalejam", scalejam_core.__version__], ["git commit", _git_commit()], ["made", now],
        ["scenario digest (SHA-256)", s.digest()],
        ["Python", platform.python_version()], ["numpy", np.__version__],
        ["viser", viser.__version__], ["plotly", plotly.__version__],
        ["reproduce (CLI)", command], ["reproduce (explorer link)", link],
    ]
    arm_html, arm_js = _arm(r, link)
    if r.arm is not None:
        data["arm"] = {"state": r.arm.state.to_query(), "command": r.arm.command,
                       "pattern": r.arm.result.metrics.as_json(),
                       "none": r.arm.none.metrics.as_json(), "ratios": r.arm.ratios.as_json(),
                       "modules": [list(row) for row in arm_tables.module_rows(r.arm)]}
    base_bytes = len(plotly.offline.get_plotlyjs()) + len(scene) + 200_000
    explore_html, explore_js = _explore(r, figs, base_bytes, frames) if r.explore else ("", "")
    key = color_key_markdown().replace("**Key.**", "<b>Key.</b>")
    title = f"scalejam review: {s.preset} ({s.reading})"
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<meta name="viewport" content="width=device-width,initial-scale=1"><style>{STYLE}</style>
<script>{plotly.offline.get_plotlyjs()}</script></head><body>
<h1>{html.escape(title)}</h1>
<p class="note">Scale-jamming explorer review. Model: <i>Stiffness Control of Soft Robotic
Manipulator for MIS Using Scale Jamming</i>, as read in the project's model document.
Made {html.escape(now)}; scenario {s.digest()[:12]}.</p>
{explore_html}
<h2 id="scene">Jammed against unjammed, over the cycle</h2>
<iframe title="3D: jammed and unjammed assemblies" srcdoc="{html.escape(scene, quote=True)}">
</iframe>
<p class="note">{key} Use the player under the 3D to pause, scrub and change speed.</p>
<h2 id="plots">Plots</h2><div class="plots">{plot_divs}</div>
<h2 id="metrics">Metrics</h2>{_metrics(cmp)}
{"".join(f"<p><b>Warning:</b> {html.escape(w)}</p>" for w in cmp.warnings)}
<h3>The paper's figures</h3>{_claims(s)}
{arm_html}
{pins}
{_fit(r)}
<h2 id="parameters">Every parameter</h2>{_parameters(s)}
<h2 id="provenance">Provenance</h2>{_table(["", ""], provenance)}
<script type="application/json" id="scalejam-data">{_json_block(data)}</script>
<script>{plot_js}{arm_js}</script>
{explore_js}
</body></html>
"""
