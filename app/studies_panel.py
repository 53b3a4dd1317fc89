"""The explorer's studies of the current design: the design map, the robustness band and the
fit to an uploaded measurement.

The map and the band are computed with every state, in the session's own runner (latest wins,
priced against the tab's budget, the map on one core), when their tab asks for them; the core
does the work (:mod:`scalejam_core.studies`). A fit runs in a thread of the tab's own (never
viser's shared pool), one at a time, capped in curves, rows and evaluations, with a progress bar
and a cancel; its result sets the sliders and shows each fitted value's standard error. The
studies and the fit hold the tab's ``study_slots`` while they run (one core of the server's,
counted against the tab's client: :mod:`app.security.work`). The panel talks to its tab through
:class:`Host`.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from scalejam_core.fit import FitResult
from scalejam_core.fit import fit as run_fit
from scalejam_core.measurements import CurveView, Measurement, overlay_curves, parse_measurements
from scalejam_core.scenario import Scenario, quantity, setting_names
from scalejam_core.studies import DesignMap, Robustness
from scalejam_core.studies.dataset import metric_attrs, metric_names

from . import plots, theme
from .compute import MAP_SIDE, ROBUST_N, Computed, MapSpec, RobustSpec
from .controls import label_of
from .limits import MAX_FIT_CURVES, MAX_FIT_EVALUATIONS, MAX_FIT_ROWS, MAX_UPLOAD_BYTES
from .page import Page
from .tables import fit_markdown, metric_unit, plain, robust_markdown

__all__ = ["FIT_CANDIDATES", "Host", "StudiesPanel", "StudyControls", "StudyTabs", "axis_menu"]

FIT_CANDIDATES = ("mu_s", "mu_c", "v_0", "sigma_s", "alpha", "E_sc", "G_sc", "k_B", "sigma_B",
                  "f_t")
FIT_DEFAULT = ("mu_s", "mu_c")


class Host(Protocol):
    """What the studies panel needs of its tab."""

    page: Page

    @property
    def dark(self) -> bool: ...

    @property
    def state(self) -> Scenario: ...

    def submit(self) -> None: ...

    def change(self, make: Callable[[Scenario], Scenario], client: Any = None) -> bool: ...

    def apply_fit(self, res: FitResult) -> None: ...

    def allowed(self, client: Any) -> bool: ...

    @property
    def study_slots(self) -> Any: ...


@dataclass
class StudyControls:
    """The panel's folders: the map and band settings, the measurement and the fit."""

    map_on: Any
    map_x: Any
    map_y: Any
    map_metric: Any
    map_go: Any
    robust_on: Any
    robust_band: Any
    measure: Any
    measure_note: Any
    free: dict[str, Any]  # setting name -> its checkbox
    fit: Any
    fit_cancel: Any
    fit_progress: Any


@dataclass
class StudyTabs:
    """The result tabs: the map, the robustness table, the fit table and its residuals."""

    map_note: Any
    map_plot: Any
    robust: Any
    fit_table: Any
    residuals: Any


def metric_label(key: str) -> str:
    """A metric's name in words (``jammed_peak_force_N``: "jammed: peak force")."""
    return str(metric_attrs(key).get("long_name", key))


def metric_menu() -> dict[str, str]:
    """The map's metric menu: each metric's words -> its key."""
    return {metric_label(k): k for k in metric_names()}


def axis_menu() -> dict[str, str]:
    """The map's axis menus: each setting as its control is labelled (words, symbol, unit:
    "flank slope alpha [deg]") -> its key (what the map, the links and the cell box use)."""
    return {label_of(n): n for n in setting_names()}


def map_figure(m: DesignMap, metric: str, dark: bool = False) -> dict[str, Any]:
    """The design map as a plotly heat map, the current design marked; the colour bar says
    what its colours are: the metric in words, and its unit (a ratio has none)."""
    unit, factor = metric_unit(metric)
    label = metric_label(metric)
    z = np.where(np.isfinite(m.values[metric]), m.values[metric] * factor, np.nan)
    heat = {"type": "heatmap", "x": m.x_values.tolist(), "y": m.y_values.tolist(),
            "z": [[None if not math.isfinite(v) else round(float(v), 6) for v in row]
                  for row in z],
            "colorscale": "Viridis",
            "colorbar": {"title": {"text": label + (f" [{unit}]" if unit else ""),
                                   "side": "right"}},
            "hovertemplate": f"{m.x} %{{x:.4g}}, {m.y} %{{y:.4g}}: %{{z:.4g}}"
                             f"{' ' + unit if unit else ''}<extra>click to go there</extra>",
            "name": "map"}
    here = {"type": "scatter", "mode": "markers", "x": [m.current[0]], "y": [m.current[1]],
            "name": "current design", "marker": {"symbol": "x-thin-open", "size": 16,
                                                  "color": "#ffffff" if not dark else "#111111",
                                                  "line": {"width": 3}}}
    fig = plots.figure_dict("hysteresis", [heat, here], dark=dark,
                            title=f"Design map: {label}")
    fig["layout"]["xaxis"]["title"]["text"] = label_of(m.x)
    fig["layout"]["yaxis"]["title"]["text"] = label_of(m.y)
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
    """The measured points, in the colour of the run each curve belongs with (names escaped:
    plotly renders a trace name's tags)."""
    out = []
    for c in overlay_curves(m, scenario):
        tag = "unjammed" if c.view is CurveView.UNJAMMED else "jammed"
        idx = plots.pick_indices(c.displacement_mm.size)
        out.append({"type": "scatter", "mode": "markers", "x": c.displacement_mm[idx].tolist(),
                    "y": c.force_mN[idx].tolist(), "name": f"measured: {plain(c.name)}",
                    "marker": {"size": 4, "color": plots.RUN_COLORS[tag], "opacity": 0.6,
                               "symbol": "circle-open"}})
    return out


def residual_figure(res: FitResult, dark: bool = False) -> dict[str, Any]:
    traces = []
    for c in res.curves:
        idx = plots.pick_indices(c.t_s.size)
        traces.append({"type": "scatter", "mode": "markers", "x": c.t_s[idx].round(5).tolist(),
                       "y": (c.residual_N[idx] * 1e3).round(5).tolist(), "name": plain(c.name),
                       "marker": {"size": 4}})
    fig = plots.figure_dict("time", traces, dark=dark, title="Fit residuals (measured - model)")
    fig["layout"]["yaxis"]["title"]["text"] = "residual [mN]"
    return fig


def check_fit_size(m: Measurement) -> None:
    """ValueError if a measurement is more than the explorer fits (``scalejam fit`` takes it)."""
    if len(m.curves) > MAX_FIT_CURVES:
        raise ValueError(f"{len(m.curves):,} curves; the explorer fits at most {MAX_FIT_CURVES} "
                         "(use `scalejam fit` for more)")
    if m.n_points > MAX_FIT_ROWS:
        raise ValueError(f"{m.n_points:,} points; the explorer fits at most {MAX_FIT_ROWS:,} "
                         "(use `scalejam fit` for more)")


class StudiesPanel:
    """Controls, tabs and state of the design map, the robustness band and the fit."""

    def __init__(self, host: Host) -> None:
        self.host = host
        self.measurement: Measurement | None = None
        self.fit_result: FitResult | None = None
        self._fit_thread: threading.Thread | None = None
        self._cancel = threading.Event()
        self.metrics = metric_menu()  # the map's metric menu: words -> key
        self.axes = axis_menu()  # the map's axis menus: label -> key
        self.controls: StudyControls
        self.tabs: StudyTabs

    # --- building ----------------------------------------------------------------------------
    def build_controls(self, g: Any) -> StudyControls:
        with g.add_folder("Design map and robustness", expand_by_default=False):
            map_on = g.add_checkbox("show the design map", initial_value=False,
                                    hint=f"A {MAP_SIDE} x {MAP_SIDE} map of one metric over two "
                                         "settings around the current design, recomputed with "
                                         "every change. Click a cell to go there.")
            map_x = g.add_dropdown("map across", list(self.axes), initial_value=label_of("alpha"))
            map_y = g.add_dropdown("map up", list(self.axes), initial_value=label_of("f_t"))
            map_metric = g.add_dropdown("map of", list(self.metrics),
                                        initial_value=metric_label("ratio_elastic_stiffness"))
            map_go = g.add_text("go to map cell (x, y)", initial_value="",
                                hint="Clicking a cell of the map fills this in; or type 'x, y' "
                                     "in the map's units and press Enter.")
            robust_on = g.add_checkbox(
                "show the robustness band", initial_value=False,
                hint=f"{ROBUST_N} Sobol samples of mu_s, mu_c and v_0 within the band around "
                     "the current design: their 5-95% force range on the hysteresis plot and "
                     "the metrics' spread in the Robustness tab.")
            robust_band = g.add_slider("friction band [±%]", min=1, max=50, step=1,
                                       initial_value=20)
        with g.add_folder("Fit to a measurement", expand_by_default=False):
            measure = g.add_upload_button(
                "Upload measurement (CSV)",
                hint="displacement_m|mm and force_N|mN columns; optional t_s, wire_tension_N, "
                     "curve. The points overlay the hysteresis plot.")
            measure_note = g.add_markdown("*No measurement yet.*")
            with g.add_folder("free parameters", expand_by_default=True):
                free = {name: g.add_checkbox(label_of(name), initial_value=name in FIT_DEFAULT)
                        for name in FIT_CANDIDATES}
            fit = g.add_button("Fit", disabled=True,
                               hint="Bounded least squares from the current values, several "
                                    "starts; then the sliders take the fit.")
            fit_cancel = g.add_button("Cancel the fit", disabled=True)
            fit_progress = g.add_progress_bar(0.0, visible=False)
        c = self.controls = StudyControls(map_on, map_x, map_y, map_metric, map_go, robust_on,
                                          robust_band, measure, measure_note, free, fit,
                                          fit_cancel, fit_progress)
        for h in (map_on, map_x, map_y, map_metric, robust_on, robust_band):
            h.on_update(lambda _: self.host.submit())
        map_go.on_update(lambda e: self.go(e.target.value, e.client))
        measure.on_upload(lambda e: self.load_measurement(e.target.value, e.client))
        fit.on_click(lambda e: self.start_fit(e.client))
        fit_cancel.on_click(lambda _: self.cancel_fit())
        return c

    def build_tabs(self, g: Any, tabs: Any) -> StudyTabs:
        with tabs.add_tab("Design map"):
            map_note = g.add_markdown("*Tick 'show the design map' (panel, Design map and "
                                      "robustness) to compute it.*")
            map_plot = g.add_plotly(plots.empty_figure("hysteresis"), aspect=0.9,
                                    visible=False)
        with tabs.add_tab("Robustness"):
            robust = g.add_markdown("*Tick 'show the robustness band' to compute it.*")
        with tabs.add_tab("Fit"):
            fit_table = g.add_markdown("*Upload a measurement, choose the free parameters, and "
                                       "press Fit.*")
            residuals = g.add_plotly(plots.empty_figure("time"), aspect=0.75, visible=False)
        self.tabs = StudyTabs(map_note, map_plot, robust, fit_table, residuals)
        return self.tabs

    def handles(self) -> list[Any]:
        """Every widget of the panel (for the presenter lock)."""
        c, t = self.controls, self.tabs
        return [c.map_on, c.map_x, c.map_y, c.map_metric, c.map_go, c.robust_on, c.robust_band,
                c.measure, *c.free.values(), c.fit, c.fit_cancel, t.map_plot]

    # --- what a request carries ----------------------------------------------------------------
    def specs(self) -> tuple[MapSpec | None, RobustSpec | None]:
        c = self.controls
        m = (MapSpec(self.axes[c.map_x.value], self.axes[c.map_y.value],
                     self.metrics[c.map_metric.value])
             if c.map_on.value else None)
        r = RobustSpec(float(c.robust_band.value) / 100.0) if c.robust_on.value else None
        return m, r

    def extra_traces(self, c: Computed) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        if c.robust is not None:
            out += band_traces(c.robust)
        if self.measurement is not None:
            out += measured_traces(self.measurement, c.state)
        return out

    def publish(self, c: Computed, dark: bool) -> None:
        t = self.tabs
        if c.map is not None and c.map_spec is not None:
            t.map_plot._plotly_json_str = theme.figure_json(
                map_figure(c.map, c.map_spec.metric, dark), dark)
            t.map_plot.visible = True
            bad = int((~c.map.valid).sum())
            t.map_note.content = (
                f"{c.map.x} {c.map.x_values[0]:.4g} to {c.map.x_values[-1]:.4g} "
                f"{c.map.x_unit}, {c.map.y} {c.map.y_values[0]:.4g} to "
                f"{c.map.y_values[-1]:.4g} {c.map.y_unit}, at {c.map.steps_per_cycle:,} steps "
                "per cycle; × marks the current design; click a cell to go there."
                + (f" {bad} cells are not valid designs (blank)." if bad else ""))
        elif not self.controls.map_on.value:
            t.map_plot.visible = False
        if c.robust is not None:
            t.robust.content = robust_markdown(c.robust)

    # --- the map's cell ------------------------------------------------------------------------
    def go(self, text: str, client: Any = None) -> None:
        """Go to the map cell typed (or clicked) as 'x, y' in the map's units."""
        x, y = self.axes[self.controls.map_x.value], self.axes[self.controls.map_y.value]
        parts = [p for p in text.replace(";", ",").split(",") if p.strip()]
        if not parts:
            return
        page = self.host.page
        if len(parts) != 2:
            page.notify("Map cell refused", f"{text!r}: give 'x, y' ({x}, {y})", "error",
                        client)
            return
        try:
            vx, vy = float(parts[0]), float(parts[1])
        except ValueError:
            page.notify("Map cell refused", f"{text!r} is not two numbers", "error", client)
            return
        self.host.change(lambda sc: sc.with_values({x: vx, y: vy}), client)

    # --- measurement and fit -------------------------------------------------------------------
    def load_measurement(self, f: Any, client: Any = None) -> None:
        """An uploaded measurement file (``name``, ``content``): parsed, shown, ready to fit."""
        page = self.host.page
        if not self.host.allowed(client):
            return
        content = bytes(getattr(f, "content", b""))
        if len(content) > MAX_UPLOAD_BYTES:
            page.notify("Measurement refused", f"{f.name} is {len(content):,} bytes; "
                        f"the explorer takes up to {MAX_UPLOAD_BYTES:,} (use `scalejam fit` "
                        "for bigger files)", "error", client)
            return
        try:
            m = parse_measurements(content, source=f.name)
        except ValueError as e:
            page.notify("Measurement refused", str(e), "error", client)
            return
        self.measurement = m
        tensions = sorted({c.wire_tension_N for c in m.curves if c.wire_tension_N is not None})
        self.controls.measure_note.content = (
            f"**{plain(f.name)}**: {len(m.curves)} curve(s), {m.n_points:,} points"
            + (f", tensions {', '.join(f'{t:g}' for t in tensions)} N" if tensions else "")
            + ". Shown on the hysteresis plot.")
        self.controls.fit.disabled = False
        page.notify("Measurement loaded", f"{f.name}: {len(m.curves)} curve(s)", "success",
                    client)
        self.host.submit()

    def free(self) -> list[str]:
        return [n for n, box in self.controls.free.items() if box.value]

    @property
    def fitting(self) -> bool:
        return self._fit_thread is not None and self._fit_thread.is_alive()

    def start_fit(self, client: Any = None) -> None:
        page = self.host.page
        if self.measurement is None:
            page.notify("Nothing to fit", "upload a measurement first", "warning", client)
            return
        free = self.free()
        if not free:
            page.notify("Nothing to fit", "tick at least one free parameter", "warning", client)
            return
        if self.fitting:
            page.notify("A fit is running", "one fit at a time: cancel it or wait", "warning",
                        client)
            return
        try:
            check_fit_size(self.measurement)
        except ValueError as e:
            page.notify("Fit refused", str(e), "error", client)
            return
        self._cancel.clear()
        c = self.controls
        c.fit.disabled = True
        c.fit_cancel.disabled = False
        c.fit_progress.value = 0.0
        c.fit_progress.visible = True
        self._fit_thread = threading.Thread(target=self._fit,
                                            args=(self.host.state, free, client),
                                            name="scalejam-fit", daemon=True)
        self._fit_thread.start()

    def cancel_fit(self) -> None:
        self._cancel.set()

    def _fit(self, start: Scenario, free: list[str], client: Any) -> None:
        c, t, page = self.controls, self.tabs, self.host.page
        assert self.measurement is not None

        slot = self.host.study_slots

        def progress(evaluations: int, cost: float) -> None:
            # the evaluations a fit takes are not known in advance: fill towards 95%
            c.fit_progress.value = min(95.0, 100.0 * (1.0 - math.exp(-evaluations / 150.0)))
            if slot is not None:
                slot.pause()  # a study waiting for a core goes first
        try:
            with slot if slot is not None else contextlib.nullcontext():
                res = run_fit(self.measurement, start, free, progress=progress,
                              cancel=self._cancel, max_evaluations=MAX_FIT_EVALUATIONS)
        except ValueError as e:
            page.notify("Fit refused", str(e), "error", client)
            return
        finally:
            c.fit.disabled = self.measurement is None
            c.fit_cancel.disabled = True
            c.fit_progress.visible = False
        self.fit_result = res
        t.fit_table.content = fit_markdown(res)
        t.residuals._plotly_json_str = theme.figure_json(residual_figure(res, self.host.dark),
                                                         self.host.dark)
        t.residuals.visible = True
        self.host.apply_fit(res)
        page.notify("Fit stopped" if res.stopped else "Fit done",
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
