"""The explorer's studies of the current design: the design map, the robustness band and the
fit to an uploaded measurement.

The map and the band are computed with every state, in the session's own runner (latest wins),
when their tab asks for them; the core does the work (:mod:`scalejam_core.studies`). A fit runs
in a thread of the session's own (never viser's shared pool), one at a time, with a progress
bar and a cancel; its result sets the sliders and shows each fitted value's standard error.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from scalejam_core.fit import FitResult
from scalejam_core.fit import fit as run_fit
from scalejam_core.measurements import CurveView, Measurement, overlay_curves, parse_measurements
from scalejam_core.scenario import Scenario, quantity, setting_names
from scalejam_core.studies import DesignMap, Robustness, design_map, robustness
from scalejam_core.studies.dataset import metric_attrs, metric_names

from . import plots, theme
from .controls import label_of

if TYPE_CHECKING:
    from .session import Computed, Session

__all__ = ["FIT_CANDIDATES", "MAP_SIDE", "Analysis", "MapSpec", "RobustSpec", "compute_studies"]

MAP_SIDE = 25  # cells per side of the design map
ROBUST_N = 256  # Sobol points of the robustness band
FIT_CANDIDATES = ("mu_s", "mu_c", "v_0", "sigma_s", "alpha", "E_sc", "G_sc", "k_B", "sigma_B",
                  "f_t")
FIT_DEFAULT = ("mu_s", "mu_c")
MAX_MEASUREMENT_UPLOAD = 1 << 20  # the explorer's upload cap (the CLI reads up to 20 MiB)
_SCALE = {"N": ("mN", 1e3), "m": ("mm", 1e3), "J": ("mJ", 1e3)}


@dataclass(frozen=True)
class MapSpec:
    x: str
    y: str
    metric: str
    n: int = MAP_SIDE


@dataclass(frozen=True)
class RobustSpec:
    band: float  # relative half-width of mu_s, mu_c, v_0


def compute_studies(scenario: Scenario, map_spec: MapSpec | None, robust: RobustSpec | None
                    ) -> tuple[DesignMap | None, Robustness | None]:
    """The studies a request asks for (pure; a study the core refuses raises ValueError)."""
    m = None if map_spec is None else design_map(scenario, map_spec.x, map_spec.y,
                                                  n=map_spec.n)
    r = None if robust is None else robustness(scenario, robust.band, n=ROBUST_N)
    return m, r


def _metric_unit(metric: str) -> tuple[str, float]:
    unit = metric_attrs(metric).get("units", "")
    for si, (shown, factor) in _SCALE.items():
        if unit == si:
            return shown, factor
    return unit, 1.0


def map_figure(m: DesignMap, metric: str, dark: bool = False) -> dict[str, Any]:
    """The design map as a plotly heat map, the current design marked."""
    unit, factor = _metric_unit(metric)
    z = np.where(np.isfinite(m.values[metric]), m.values[metric] * factor, np.nan)
    heat = {"type": "heatmap", "x": m.x_values.tolist(), "y": m.y_values.tolist(),
            "z": [[None if not math.isfinite(v) else round(float(v), 6) for v in row]
                  for row in z],
            "colorscale": "Viridis", "colorbar": {"title": {"text": unit}},
            "hovertemplate": f"{m.x} %{{x:.4g}}, {m.y} %{{y:.4g}}: %{{z:.4g}} {unit}"
                             "<extra>click to go there</extra>", "name": "map"}
    here = {"type": "scatter", "mode": "markers", "x": [m.current[0]], "y": [m.current[1]],
            "name": "current design", "marker": {"symbol": "x-thin-open", "size": 16,
                                                  "color": "#ffffff" if not dark else "#111111",
                                                  "line": {"width": 3}}}
    label = metric_attrs(metric).get("long_name", metric)
    fig = plots.figure_dict("hysteresis", [heat, here], dark=dark,
                            title=f"Design map: {label}")
    fig["layout"]["xaxis"] = {"title": {"text": label_of(m.x)}}
    fig["layout"]["yaxis"] = {"title": {"text": label_of(m.y)}}
    fig["layout"]["legend"] = {"orientation": "h", "y": -0.25}
    return fig


def band_traces(r: Robustness) -> list[dict[str, Any]]:
    """The 5-95% band of each run's force over the sample, as filled areas [mm, mN]."""
    lo, hi = r.percentiles.index(5.0), r.percentiles.index(95.0)
    x = (r.displacement * 1e3)
    idx = plots.pick_indices(x.size)
    out = []
    for tag in ("jammed", "unjammed"):
        band = r.force_band[tag] * 1e3
        if not np.isfinite(band).all():
            continue
        xs = np.concatenate([x[idx], x[idx][::-1]]).round(5).tolist()
        ys = np.concatenate([band[hi][idx], band[lo][idx][::-1]]).round(5).tolist()
        out.append({"type": "scatter", "mode": "lines", "x": xs, "y": ys, "fill": "toself",
                    "line": {"width": 0, "color": plots.RUN_COLORS[tag]}, "opacity": 0.25,
                    "name": f"{tag}: 5-95% over the friction band", "hoverinfo": "skip"})
    return out


def measured_traces(m: Measurement, scenario: Scenario) -> list[dict[str, Any]]:
    """The measured points, in the colour of the run each curve belongs with."""
    out = []
    for c in overlay_curves(m, scenario):
        tag = "unjammed" if c.view is CurveView.UNJAMMED else "jammed"
        idx = plots.pick_indices(c.displacement_mm.size)
        out.append({"type": "scatter", "mode": "markers", "x": c.displacement_mm[idx].tolist(),
                    "y": c.force_mN[idx].tolist(), "name": f"measured: {c.name}",
                    "marker": {"size": 4, "color": plots.RUN_COLORS[tag], "opacity": 0.6,
                               "symbol": "circle-open"}})
    return out


def robust_markdown(r: Robustness) -> str:
    rows = ["| metric | nominal | 5% | 95% | spread |", "|---|---|---|---|---|"]
    for key in ("jammed_peak_force_N", "jammed_break_force_N", "jammed_elastic_stiffness_N_per_m",
                "jammed_loop_energy_J", "ratio_peak_force", "ratio_elastic_stiffness"):
        sp = r.spread.get(key)
        if not sp or not sp.get("count"):
            continue
        unit, factor = _metric_unit(key)
        nom = sp["nominal"]
        cells = [f"{v * factor:.4g}" for v in (nom, sp["p5"], sp["p95"])]
        rel = (sp["p95"] - sp["p5"]) / abs(nom) if nom else math.nan
        rows.append(f"| {metric_attrs(key).get('long_name', key)} [{unit}] | "
                    + " | ".join(cells) + f" | {rel:.1%} |")
    bounds = ", ".join(f"{k} {lo:.4g} to {hi:.4g}" for k, (lo, hi) in r.bounds.items())
    bad = int((~r.valid).sum())
    note = f" ({bad} samples left out: mu_c above mu_s)" if bad else ""
    return (f"{ROBUST_N} Sobol samples over {bounds}{note}; the band on the hysteresis plot "
            "is their 5-95% range.\n\n" + "\n".join(rows))


def fit_markdown(res: FitResult) -> str:
    rows = ["| parameter | value | ± std. error | 95% interval | unit |", "|---|---|---|---|---|"]
    for p in res.parameters:
        se = "—" if p.stderr is None else f"{p.stderr:.3g}"
        ci = "—" if p.ci95 is None else f"{p.ci95[0]:.4g} to {p.ci95[1]:.4g}"
        rows.append(f"| {label_of(p.name)} | {p.value:.5g} | {se} | {ci} | {p.unit or '-'} |")
    curves = [f"{c.name}: RMSE {c.rmse_N * 1e3:.3g} mN" + (f", R² {c.r2:.4f}"
                                                         if c.r2 is not None else "")
              for c in res.curves]
    head = (f"**Fit** of {', '.join(res.names)} to {res.n_points:,} points: RMSE "
            f"{res.rmse_N * 1e3:.3g} mN" + (f", R² {res.r2:.4f}" if res.r2 is not None else "")
            + (", converged." if res.converged else ", **not converged**."))
    warn = "".join(f"\n\n**Warning:** {w}" for w in res.warnings)
    return head + "\n\n" + "\n".join(rows) + "\n\n" + "; ".join(curves) + "." + warn


def residual_figure(res: FitResult, dark: bool = False) -> dict[str, Any]:
    traces = []
    for c in res.curves:
        idx = plots.pick_indices(c.t_s.size)
        traces.append({"type": "scatter", "mode": "markers", "x": c.t_s[idx].round(5).tolist(),
                       "y": (c.residual_N[idx] * 1e3).round(5).tolist(), "name": c.name,
                       "marker": {"size": 4}})
    fig = plots.figure_dict("time", traces, dark=dark, title="Fit residuals (measured - model)")
    fig["layout"]["yaxis"] = {"title": {"text": "residual [mN]"}}
    return fig


class Analysis:
    """Controls, tabs and state of the design map, the robustness band and the fit."""

    def __init__(self, session: Session) -> None:
        self.s = session
        self.measurement: Measurement | None = None
        self.fit_result: FitResult | None = None
        self._fit_thread: threading.Thread | None = None
        self._cancel = threading.Event()
        self.h: dict[str, Any] = {}

    # --- building ----------------------------------------------------------------------------
    def build_controls(self, g: Any) -> None:
        h, s = self.h, self.s
        names = setting_names()
        with g.add_folder("Design map and robustness", expand_by_default=False):
            h["map_on"] = g.add_checkbox("show the design map", initial_value=False,
                                         hint=f"A {MAP_SIDE} x {MAP_SIDE} map of one metric "
                                              "over two settings around the current design, "
                                              "recomputed with every change. Click a cell to "
                                              "go there.")
            h["map_x"] = g.add_dropdown("map across", names, initial_value="alpha")
            h["map_y"] = g.add_dropdown("map up", names, initial_value="f_t")
            h["map_metric"] = g.add_dropdown("map of", metric_names(),
                                             initial_value="ratio_elastic_stiffness")
            h["map_go"] = g.add_text("go to map cell (x, y)", initial_value="",
                                     hint="Clicking a cell of the map fills this in; or type "
                                          "'x, y' in the map's units and press Enter.")
            h["robust_on"] = g.add_checkbox(
                "show the robustness band", initial_value=False,
                hint=f"{ROBUST_N} Sobol samples of mu_s, mu_c and v_0 within the band around "
                     "the current design: their 5-95% force range on the hysteresis plot and "
                     "the metrics' spread in the Robustness tab.")
            h["robust_band"] = g.add_slider("friction band [±%]", min=1, max=50, step=1,
                                            initial_value=20)
        for key in ("map_on", "map_x", "map_y", "map_metric", "robust_on", "robust_band"):
            h[key].on_update(lambda _: s._submit())
        h["map_go"].on_update(lambda e: self._go(e.target.value, e.client))
        with g.add_folder("Fit to a measurement", expand_by_default=False):
            h["measure"] = g.add_upload_button(
                "Upload measurement (CSV)",
                hint="displacement_m|mm and force_N|mN columns; optional t_s, wire_tension_N, "
                     "curve. The points overlay the hysteresis plot.")
            h["measure_note"] = g.add_markdown("*No measurement yet.*")
            with g.add_folder("free parameters", expand_by_default=True):
                for name in FIT_CANDIDATES:
                    h[f"free:{name}"] = g.add_checkbox(label_of(name),
                                                       initial_value=name in FIT_DEFAULT)
            h["fit"] = g.add_button("Fit", disabled=True,
                                    hint="Bounded least squares from the current values, "
                                         "several starts; then the sliders take the fit.")
            h["fit_cancel"] = g.add_button("Cancel the fit", disabled=True)
            h["fit_progress"] = g.add_progress_bar(0.0, visible=False)
        h["measure"].on_upload(self._on_measure)
        h["fit"].on_click(lambda e: self.start_fit(e.client))
        h["fit_cancel"].on_click(lambda _: self._cancel.set())

    def build_tabs(self, g: Any, tabs: Any) -> None:
        h = self.h
        with tabs.add_tab("Design map"):
            h["map_note"] = g.add_markdown("*Tick 'show the design map' (panel, Design map "
                                           "and robustness) to compute it.*")
            h["plot:map"] = g.add_plotly(plots.make_figure("hysteresis", []), aspect=0.9,
                                         visible=False)
        with tabs.add_tab("Robustness"):
            h["robust"] = g.add_markdown("*Tick 'show the robustness band' to compute it.*")
        with tabs.add_tab("Fit"):
            h["fit_table"] = g.add_markdown("*Upload a measurement, choose the free "
                                            "parameters, and press Fit.*")
            h["plot:residuals"] = g.add_plotly(plots.make_figure("time", []), aspect=0.75,
                                               visible=False)

    # --- what a request carries ----------------------------------------------------------------
    def specs(self) -> tuple[MapSpec | None, RobustSpec | None]:
        h = self.h
        m = None
        if h["map_on"].value:
            m = MapSpec(h["map_x"].value, h["map_y"].value, h["map_metric"].value)
        r = RobustSpec(float(h["robust_band"].value) / 100.0) if h["robust_on"].value else None
        return m, r

    def extra_traces(self, c: Computed) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        if c.robust is not None:
            out += band_traces(c.robust)
        if self.measurement is not None:
            out += measured_traces(self.measurement, c.state)
        return out

    def publish(self, c: Computed, dark: bool) -> None:
        h = self.h
        if c.map is not None and c.map_spec is not None:
            h["plot:map"]._plotly_json_str = theme.figure_json(  # ui hook: the page's theme
                map_figure(c.map, c.map_spec.metric, dark), dark)
            h["plot:map"].visible = True
            bad = int((~c.map.valid).sum())
            h["map_note"].content = (
                f"{c.map.x} {c.map.x_values[0]:.4g} to {c.map.x_values[-1]:.4g} "
                f"{c.map.x_unit}, {c.map.y} {c.map.y_values[0]:.4g} to "
                f"{c.map.y_values[-1]:.4g} {c.map.y_unit}, at {c.map.steps_per_cycle:,} steps "
                "per cycle; × marks the current design; click a cell to go there."
                + (f" {bad} cells are not valid designs (blank)." if bad else ""))
        elif not h["map_on"].value:
            h["plot:map"].visible = False
        if c.robust is not None:
            h["robust"].content = robust_markdown(c.robust)

    # --- the map's cell ------------------------------------------------------------------------
    def _go(self, text: str, client: Any) -> None:
        x, y = self.h["map_x"].value, self.h["map_y"].value
        parts = [p for p in text.replace(";", ",").split(",") if p.strip()]
        if not parts:
            return
        if len(parts) != 2:
            self.s.page.notify("Map cell refused", f"{text!r}: give 'x, y' ({x}, {y})",
                               "error", client)
            return
        try:
            vx, vy = float(parts[0]), float(parts[1])
        except ValueError:
            self.s.page.notify("Map cell refused", f"{text!r} is not two numbers", "error",
                               client)
            return
        self.s._change(lambda sc: sc.with_values({x: vx, y: vy}), client)

    # --- measurement and fit -------------------------------------------------------------------
    def _on_measure(self, event: Any) -> None:
        f = event.target.value
        content = bytes(getattr(f, "content", b""))
        if len(content) > MAX_MEASUREMENT_UPLOAD:
            self.s.page.notify("Measurement refused", f"{f.name} is {len(content):,} bytes; "
                               f"the explorer takes up to {MAX_MEASUREMENT_UPLOAD:,} (use "
                               "`scalejam fit` for bigger files)", "error", event.client)
            return
        try:
            m = parse_measurements(content, source=f.name)
        except ValueError as e:
            self.s.page.notify("Measurement refused", str(e), "error", event.client)
            return
        self.measurement = m
        tensions = sorted({c.wire_tension_N for c in m.curves if c.wire_tension_N is not None})
        self.h["measure_note"].content = (
            f"**{f.name}**: {len(m.curves)} curve(s), {m.n_points:,} points"
            + (f", tensions {', '.join(f'{t:g}' for t in tensions)} N" if tensions else "")
            + ". Shown on the hysteresis plot.")
        self.h["fit"].disabled = False
        self.s.page.notify("Measurement loaded", f"{f.name}: {len(m.curves)} curve(s)",
                           "success", event.client)
        self.s._submit()

    def free(self) -> list[str]:
        return [n for n in FIT_CANDIDATES if self.h[f"free:{n}"].value]

    def start_fit(self, client: Any = None) -> None:
        if self.measurement is None:
            self.s.page.notify("Nothing to fit", "upload a measurement first", "warning",
                               client)
            return
        free = self.free()
        if not free:
            self.s.page.notify("Nothing to fit", "tick at least one free parameter",
                               "warning", client)
            return
        if self._fit_thread is not None and self._fit_thread.is_alive():
            self.s.page.notify("A fit is running", "one fit at a time: cancel it or wait",
                               "warning", client)
            return
        self._cancel.clear()
        h = self.h
        h["fit"].disabled = True
        h["fit_cancel"].disabled = False
        h["fit_progress"].value = 0.0
        h["fit_progress"].visible = True
        start = self.s.state
        self._fit_thread = threading.Thread(target=self._fit, args=(start, free, client),
                                            name="scalejam-fit", daemon=True)
        self._fit_thread.start()

    def _fit(self, start: Scenario, free: list[str], client: Any) -> None:
        h = self.h
        assert self.measurement is not None

        def progress(evaluations: int, cost: float) -> None:
            # the evaluations a fit takes are not known in advance: fill towards 95%
            h["fit_progress"].value = min(95.0, 100.0 * (1.0 - math.exp(-evaluations / 150.0)))

        try:
            res = run_fit(self.measurement, start, free, progress=progress,
                          cancel=self._cancel)
        except ValueError as e:
            self.s.page.notify("Fit refused", str(e), "error", client)
            return
        finally:
            h["fit"].disabled = self.measurement is None
            h["fit_cancel"].disabled = True
            h["fit_progress"].visible = False
        self.fit_result = res
        h["fit_table"].content = fit_markdown(res)
        h["plot:residuals"]._plotly_json_str = theme.figure_json(  # ui hook
            residual_figure(res, self.s.dark), self.s.dark)
        h["plot:residuals"].visible = True
        self.s.apply_fit(res)
        self.s.page.notify("Fit stopped" if res.stopped else "Fit done",
                           f"{', '.join(res.names)}: RMSE {res.rmse_N * 1e3:.3g} mN"
                           + ("; the best so far is applied" if res.stopped else
                              "; the sliders show the fitted values"),
                           "info" if res.stopped else "success", client)

    def stderr_label(self, name: str) -> str | None:
        """A fitted parameter's label with its ± (None when it was not fitted)."""
        res = self.fit_result
        if res is None or name not in res.names:
            return None
        p = res.parameter(name)
        if p.stderr is None:
            return None
        q = quantity(name)
        return f"{label_of(name)} ±{p.stderr:.2g}{' ' + q.display_unit if q.display_unit else ''}"

    def close(self) -> None:
        self._cancel.set()
