"""One explorer session: a tab's scenario, its history and pins, one model runner, publishing.

A session draws on a :class:`~app.page.Page` (a tab, or every tab in presenter mode) through a
viser GUI and scene API. Every change builds a new validated :class:`Scenario` and submits it
to the session's runner; the latest request wins, a failure shows a notification, and the last
good result stays on screen. The controls are built by :mod:`app.controls`, the animation runs
in :mod:`app.animation`, plots and scene are pure builders (:mod:`app.plots`, :mod:`app.scene`).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from scalejam_core import Comparison, Design, derive
from scalejam_core.fileio import comparison_csv
from scalejam_core.fit import FitResult
from scalejam_core.geometry import Geometry, pose_from_result
from scalejam_core.geometry.export import export_bytes
from scalejam_core.options import PHYSICS_CORRECTED, options_for_reading
from scalejam_core.paramfile import MAX_PARAMETER_FILE_BYTES, MAX_PINS, Pin
from scalejam_core.paramfile import dumps as dump_parameter_file
from scalejam_core.paramfile import loads as load_parameter_file
from scalejam_core.protocols import MAX_SAMPLES, check_sample_budget
from scalejam_core.results import metric_rows
from scalejam_core.scenario import Scenario, parse_number, quantity
from scalejam_core.studies import DesignMap, Robustness

from . import glossary, layout, plots, theme
from .analysis import Analysis, MapSpec, RobustSpec, compute_studies
from .animation import Animator
from .controls import DEFAULT_PRESET_OF_CASE, Controls, label_of, shown
from .links import (
    MAX_LINK_CHARS,
    History,
    camera_of,
    link_for,
    parse_shared,
    scenario_query,
    shared_query,
)
from .page import Hello, Page, page_ids
from .runner import LatestWins
from .scene import GeometryCache, SceneView, bounds, color_key_markdown

__all__ = ["Computed", "Request", "Session", "compare_markdown", "compute", "metrics_markdown",
           "spring_softening"]

MARKER_PERIOD = 0.25  # [s] between plot-marker refreshes while playing
SCENE_PERIOD_FAST = 0.3  # [s] between pose updates on the software path (about its frame time)
HELLO_FIRST_WAIT = 2.0  # [s] then the preset is shown while the tab's link is awaited
PIN_NAMES = ("A", "B", "C", "D")
STORAGE_PINS = "scalejam.pins."  # + the tab's id: pins survive a reload of that tab
NO_PINS = ("*No pins yet. \"Pin as A\" keeps the current design; change something and its "
           "curves, metrics and ratio to A show here.*")


def spring_softening(design: Design) -> float:
    """How many times softer the bare spring is physics-corrected than as published."""
    published = derive(dataclasses.replace(design, options=options_for_reading("as-published")))
    corrected = derive(dataclasses.replace(design, options=PHYSICS_CORRECTED))
    return published.k_spring / corrected.k_spring


@dataclass(frozen=True, eq=False)
class Request:
    """What one computation needs: the scenario, the pins, the mesh detail and the studies."""

    scenario: Scenario
    pins: tuple[Pin, ...] = ()
    fast_mesh: bool = False
    map_spec: MapSpec | None = None
    robust: RobustSpec | None = None


@dataclass(frozen=True, eq=False)
class Computed:
    """Everything one state shows."""

    state: Scenario
    comparison: Comparison
    antagonism: plots.Antagonism | None
    geometry: Geometry
    pins: tuple[tuple[Pin, Comparison], ...] = ()
    map: DesignMap | None = None
    map_spec: MapSpec | None = None
    robust: Robustness | None = None
    study_error: str | None = None  # a study the core refused; the run itself stands

    @property
    def named_pins(self) -> tuple[tuple[str, Comparison], ...]:
        return tuple((p.name, cmp) for p, cmp in self.pins)


def compute(request: Request, *, max_samples: int = MAX_SAMPLES,
            geometry: GeometryCache | None = None,
            pin_cache: dict[str, Comparison] | None = None) -> Computed:
    """Run the model for a request (pure, apart from the caches; ValueError if refused)."""
    state = request.scenario
    d = state.design
    cmp = state.run(max_samples=max_samples)
    ant = None
    if d.load.kind == "bending" and d.load.pressure > 0.0:
        off = state.with_values({"pressure": 0.0}).run(max_samples=max_samples)
        ant = plots.Antagonism(neither=off.unjammed, jammed_only=off.jammed,
                               pressurized_only=cmp.unjammed, both=cmp.jammed)
    for r in (cmp.jammed, cmp.unjammed):  # the core never returns NaN; never send one anyway
        if not (np.isfinite(r.force).all() and np.isfinite(r.displacement).all()):
            raise ValueError("the model returned a non-finite force; result not shown")
    pins = []
    for pin in request.pins:
        key = pin.scenario.digest()
        hit = pin_cache.get(key) if pin_cache is not None else None
        if hit is None:
            hit = pin.scenario.run(max_samples=max_samples)
            if pin_cache is not None:
                pin_cache[key] = hit
        pins.append((pin, hit))
    cache = geometry if geometry is not None else GeometryCache()
    try:
        dmap, robust = compute_studies(state, request.map_spec, request.robust)
        error = None
    except ValueError as e:
        dmap, robust, error = None, None, str(e)
    return Computed(state, cmp, ant, cache.get(d, fast=request.fast_mesh), tuple(pins),
                    dmap, request.map_spec, robust, error)


def _num(v: float | bool | None, unit: str, spec: str = ".3g") -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if v == 0:
        return f"0 {unit}".rstrip()
    return f"{format(v, spec)} {unit}".rstrip()


def _force(v: float | None) -> str:
    if v is None:
        return "—"
    return _num(v * 1e3, "mN") if abs(v) < 1.0 else _num(v, "N")


def _ratio(v: float | None) -> str:
    return "—" if v is None else f"{v:.3g}×"


_SHOWN = ("peak_force_N", "break_force_N", "break_displacement_m", "elastic_stiffness_N_per_m",
          "plastic_stiffness_N_per_m", "secant_stiffness_N_per_m", "loop_energy_J")


def metrics_markdown(c: Computed) -> str:
    """The metrics table: jammed, unjammed and their ratio, with why a value is missing."""
    cmp = c.comparison
    j = cmp.jammed.metrics
    rows = ["| | jammed | unjammed | ratio |", "|---|---|---|---|"]
    for r in metric_rows(cmp):
        if r.key not in _SHOWN:
            continue
        if r.key.endswith("_N"):
            jv = _force(None if r.jammed is None else r.jammed / r.scale)
            uv = _force(None if r.unjammed is None else r.unjammed / r.scale)
        else:
            jv, uv = _num(r.jammed, r.unit), _num(r.unjammed, r.unit)
        rows.append(f"| {r.label} | {jv} | {uv} | {_ratio(r.ratio) if r.ratio_key else ''} |")
    notes = []
    if j.self_locking:
        notes.append("**Self-locking faces** (tan alpha <= mu_s): the scales never slip, so "
                     "there is no break and no plastic branch.")
    elif j.break_force_N is None:
        notes.append("No break in the jammed run: the scales stay stuck over the whole stroke "
                     "(the plateau is above the peak force).")
    if cmp.unjammed.metrics.wire_tension_N <= 0.0:
        notes.append("— : the unjammed run has no wire tension, so its scales carry nothing and "
                     "never break; its plastic ratio is over its whole loading branch.")
    res = cmp.resolution
    steps = f"{res.steps_per_cycle:,} steps per cycle"
    if res.auto:
        steps += (" (chosen automatically: metrics settled)" if res.converged
                  else " (automatic steps did **not** settle; see the warning)")
    notes.append(steps + ".")
    notes += [f"**Warning:** {w}" for w in cmp.warnings]
    return "\n".join(rows) + "\n\n" + "\n\n".join(notes)


_COMPARE_ROWS = (
    ("jammed", "peak_force_N", "jammed peak force"),
    ("jammed", "break_force_N", "jammed break force"),
    ("jammed", "elastic_stiffness_N_per_m", "jammed elastic stiffness"),
    ("jammed", "plastic_stiffness_N_per_m", "jammed plastic stiffness"),
    ("jammed", "loop_energy_J", "jammed loop energy"),
    ("unjammed", "peak_force_N", "unjammed peak force"),
    ("unjammed", "elastic_stiffness_N_per_m", "unjammed stiffness"),
    ("ratio", "peak_force", "peak force ratio"),
    ("ratio", "elastic_stiffness", "elastic stiffness ratio"),
)


def compare_markdown(c: Computed) -> str:
    """Current against each pin: one column per pin, and current / A."""
    if not c.pins:
        return NO_PINS
    runs = [("current", c.comparison), *c.named_pins]
    head = "| | " + " | ".join(n for n, _ in runs) + f" | current/{c.pins[0][0].name} |"
    rows = [head, "|---" * (len(runs) + 2) + "|"]
    for side, key, label in _COMPARE_ROWS:
        vals = []
        for _, cmp in runs:
            if side == "ratio":
                vals.append(getattr(cmp.ratios, key))
            else:
                vals.append(getattr(getattr(cmp, side).metrics, key))
        if side == "ratio":
            cells = [_ratio(v) for v in vals]
        elif key.endswith("_N"):
            cells = [_force(v) for v in vals]
        elif key == "loop_energy_J":
            cells = [_num(None if v is None else v * 1e3, "mJ") for v in vals]
        else:
            cells = [_num(v, "N/m") for v in vals]
        a, cur = vals[1], vals[0]
        rel = "—" if a in (None, 0) or cur is None else f"{cur / a:.3g}×"
        rows.append(f"| {label} | " + " | ".join(cells) + f" | {rel} |")
    return "\n".join(rows)


def _labels(state: Scenario) -> tuple[str, str]:
    ld = state.design.load
    return (f"jammed ({ld.f_t:g} N)", f"unjammed ({ld.f_t_unjammed:g} N)")


class Session:
    """Scenario, history, pins, runner, plots and scene of one explorer view."""

    def __init__(self, gui: Any, scene: Any, atomic: Callable[[], Any], page: Page, *,
                 flush: Callable[[], None] | None = None,
                 preset: str = "tension", fast_render: bool = False,
                 max_samples: int = 200_000, geometry: GeometryCache | None = None,
                 shared: bool = False) -> None:
        self._gui = gui
        self.page = page
        self._atomic = atomic
        self._flush = flush or (lambda: None)
        self._scene_lock = threading.Lock()
        self._scene_next = 0.0
        self._scene_deferred = False
        self.max_samples = max_samples
        self._geometry = geometry if geometry is not None else GeometryCache()
        self._pin_cache: dict[str, Comparison] = {}
        self._view_lock = threading.RLock()
        self._state_lock = threading.RLock()  # viser runs callbacks concurrently
        self._export_lock = threading.Lock()  # one export in flight per session
        self._closed = threading.Event()
        self._forced_fast = fast_render
        self.fast = fast_render  # the software-renderer path: no env map, shadows, coarse mesh
        self.dark = False
        self.shared = shared
        self.state = Scenario.from_preset(preset)
        self.history = History(self.state)
        self.pins: list[Pin] = []
        self.tab = ""
        self.origin = ""
        self.latest: Computed | None = None
        self.index = 0
        self._geom_shown: Geometry | None = None
        self._last_marker = 0.0
        self.view = SceneView(scene, atomic, fast=fast_render)
        self.handles: dict[str, Any] = {}
        self._build()
        self.figures: dict[str, dict[str, Any]] = {k: plots.figure_dict(k, [])
                                                   for k in plots.TITLES}
        self.runner: LatestWins[Request, Computed] = LatestWins(
            self._compute, self._publish, self._failed)
        self.animator = Animator(self._advance, self._samples)
        self._started = threading.Event()
        self._greeted = False  # ui hook: the address bar follows only once the tab's query is read
        self.page.call("ids", page_ids(self.handles))  # ui hook: the page finds widgets by id
        threading.Thread(target=self._start, name="scalejam-hello", daemon=True).start()

    # --- layout ------------------------------------------------------------------------------
    def _build(self) -> None:
        g, h = self._gui, self.handles
        try:
            g.main_panel.dock_left()
            g.main_panel.set_width(340)
        except AttributeError:  # a GUI API without panels (tests' stand-ins)
            pass
        h["busy"] = g.add_progress_bar(100.0, animated=True, visible=True)
        with g.add_folder("Edit", expand_by_default=True):
            h["undo"] = g.add_button("Undo", disabled=True,
                                     hint="Back one change (Ctrl+Z outside a text box).")
            h["redo"] = g.add_button("Redo", disabled=True,
                                     hint="Forward one change (Ctrl+Shift+Z).")
        h["undo"].on_click(lambda e: self.undo(e.client))
        h["redo"].on_click(lambda e: self.redo(e.client))
        self.controls = Controls(g, self, self.state)
        h.update(self.controls.handles)
        self.analysis = Analysis(self)
        self.analysis.build_controls(g)
        h.update(self.analysis.h)
        with g.add_folder("Compare (pins)", expand_by_default=False):
            h["pin"] = g.add_button("Pin as A", hint="Keep the current design as a pin: its "
                                    "curves overlay the plots and its metrics get a column.")
            h["pin_pick"] = g.add_dropdown("pin", ("(none)",), initial_value="(none)",
                                           hint="The pin to rename, unpin or show in 3D.")
            h["pin_name"] = g.add_text("pin name", initial_value="", hint="Rename the pin "
                                       f"(at most {40} characters; Enter to apply).")
            h["unpin"] = g.add_button("Unpin", disabled=True)
            h["pin_3d"] = g.add_checkbox("show the pin in 3D (behind)", initial_value=False)
        h["pin"].on_click(lambda e: self.pin(e.client))
        h["unpin"].on_click(lambda e: self.unpin(h["pin_pick"].value, e.client))
        h["pin_name"].on_update(lambda e: self.rename_pin(h["pin_pick"].value,
                                                          e.target.value, e.client))
        h["pin_pick"].on_update(lambda e: self._sync_pins())
        h["pin_3d"].on_update(lambda e: self._show_instant())
        with g.add_folder("Share", expand_by_default=False):
            h["link"] = g.add_text("link to this state", initial_value="", disabled=True,
                                   hint="The page's address carries the scenario: open it in "
                                        "another tab or send it. It never holds the token.")
            h["copy"] = g.add_button("Copy link")
        h["copy"].on_click(lambda e: self._copy_link(e.client))
        with g.add_folder("View", expand_by_default=False):
            h["play"] = g.add_button("Play")
            h["speed"] = g.add_slider("playback speed [x]", min=0.25, max=4.0, step=0.25,
                                      initial_value=1.0)
            h["time"] = g.add_slider("time step", min=0, max=self.state.protocol.n_samples - 1,
                                     step=1, initial_value=0, hint="The instant the 3D shows.")
            h["dark"] = g.add_checkbox("dark theme", initial_value=False,
                                       hint="Dark panel, plots and scene.")
            h["quality"] = g.add_checkbox(
                "high-quality rendering", initial_value=not self.fast,
                hint="Environment map and shadows. Off by default in a software renderer "
                     "(no GPU), where they make every frame about ten times slower.")
            h["key"] = g.add_markdown(color_key_markdown())
        h["play"].on_click(lambda _: self._toggle_play())
        h["speed"].on_update(lambda e: setattr(self.animator, "speed", float(e.target.value)))
        h["time"].on_update(lambda e: self._scrub(e.target.value))
        h["dark"].on_update(lambda e: self.set_theme(dark=bool(e.target.value)))
        h["quality"].on_update(lambda e: self.set_render(fast=not e.target.value))
        with g.add_folder("Export", expand_by_default=False):
            for key, label in (("csv", "Download curves (CSV)"),
                               ("json", "Download parameters and pins (JSON)"),
                               ("html", "Download plots (HTML, offline)"),
                               ("review", "Download review (one HTML file)"),
                               ("stl", "Download one scale (STL, mm)")):
                h[f"export:{key}"] = g.add_button(label)
                h[f"export:{key}"].on_click(lambda e, k=key: self.export(k, e.client))
            h["upload"] = g.add_upload_button(
                "Load parameters (JSON)", hint="A file saved by 'Download parameters' or "
                "`scalejam simulate --save-params`; its pins come with it.")
            h["upload"].on_upload(self._on_upload)
        self._build_results()

    def _build_results(self) -> None:
        g, h = self._gui, self.handles
        panel = g.add_panel() if hasattr(g, "add_panel") else None
        if panel is not None:  # placed before it has content: moving it later remounts plots
            panel.dock_right()
            panel.set_width(430)
        tabs = panel if panel is not None else g.add_tab_group()
        with tabs.add_tab("Hysteresis"):
            h["plot:hysteresis"] = g.add_plotly(plots.make_figure("hysteresis", []),
                                                aspect=0.85)
            h["metrics"] = g.add_markdown("*computing...*")
            self._paper = glossary.build(g, h)  # ui hook: paper values, key, definitions
        with tabs.add_tab("Force vs time"):
            h["plot:time"] = g.add_plotly(plots.make_figure("time", []), aspect=0.75)
        with tabs.add_tab("Compare"):
            h["compare"] = g.add_markdown(NO_PINS)
        with tabs.add_tab("Antagonistic"):
            h["ant_note"] = g.add_markdown("")
            h["plot:antagonistic"] = g.add_plotly(plots.make_figure("antagonistic", []),
                                                  aspect=0.85, visible=False)
        self.analysis.build_tabs(g, tabs)
        h.update(self.analysis.h)
        self.results_panel = panel

    # --- startup: the tab's link, renderer and pins ------------------------------------------
    def _start(self) -> None:
        """Read the tab's report and apply it, however late (ui: no deadline decides)."""
        got: list[Hello | None] = []
        done = threading.Event()

        def ask() -> None:
            try:
                got.append(self.page.hello())
            finally:
                done.set()

        threading.Thread(target=ask, name="scalejam-hello-wait", daemon=True).start()
        if not done.wait(HELLO_FIRST_WAIT):
            with self._state_lock:  # a slow tab: the preset meanwhile (its address bar stays)
                self.controls.show(self.state)
            self._submit()
            done.wait()  # the page returns when the tab answers or leaves
        if got and got[0] is not None:
            self._greet(got[0])

    def _greet(self, hello: Hello) -> None:
        if self._closed.is_set():  # the tab left while it was being asked
            return
        self.tab = hello.tab
        self.origin = hello.origin
        if hello.software and not self.fast:
            self.set_render(fast=True, announce=False)
            self.page.notify("Software rendering", f"No GPU found ({hello.renderer or 'unknown'}"
                             "): the explorer uses its fast path (no environment map or "
                             "shadows, coarser meshes). 'High-quality rendering' under View "
                             "turns it back on.", "info")
        if hello.dark:
            self.set_theme(dark=True)
        if hasattr(self._gui, "main_panel"):  # ui hook: stack the panels on a narrow window
            layout.fit(self._gui.main_panel, self.results_panel, hello.width)
        pins: list[Pin] = []
        stored = self.page.load(STORAGE_PINS + hello.tab) if hello.tab else None
        if stored:
            try:
                pins = list(load_parameter_file(stored).pins)
            except ValueError:
                pins = []
        state = self.state
        link = parse_shared(scenario_query(hello.query), self.state.preset)  # ui hook
        pins = list(link.pins) or pins  # a link's pins win over the tab's stored ones
        if link.camera is not None:
            self.page.aim(link.camera)
        query = link.query
        if query or link.errors:
            state, errors = Scenario.from_query(query, default_preset=self.state.preset)
            errors = [*errors, *link.errors]
            if errors:
                self.page.notify("Some of the link was refused", "; ".join(errors[:5])
                                 + ("; ..." if len(errors) > 5 else "")
                                 + ". The preset's values stand for those.", "warning")
        with self._state_lock:
            self.pins = pins
            if self.history.can_undo:  # the user changed something while the link was awaited
                self.history.push(state)
            else:
                self.history = History(state)
            self.state = state
            self.controls.show(state)
            self._greeted = True
        self._sync_pins()
        self._submit()

    # --- the Handler interface for app.controls ----------------------------------------------
    def on_setting(self, name: str, value: float, client: Any) -> None:
        self._edit(name, lambda s: s.with_values({name: float(value)}), client, value)

    def on_setting_text(self, name: str, text: str, client: Any) -> None:
        try:
            v = parse_number(name, text)
        except ValueError as e:
            self._refuse(name, str(e), client)
            return
        self._edit(name, lambda s: s.with_values({name: v}), client, v)

    def on_option(self, name: str, value: str, client: Any) -> None:
        self._change(lambda s: s.with_options(**{name: value}), client)

    def on_preset(self, name: str, client: Any) -> None:
        self._change(lambda s: s.with_preset(name), client, reset=True)

    def on_load_case(self, case: str, client: Any) -> None:
        if case != self.state.design.load.kind:
            self._change(lambda s: s.with_preset(DEFAULT_PRESET_OF_CASE[case]), client,
                         reset=True)

    def on_reading(self, reading: str, client: Any) -> None:
        self._change(lambda s: s.with_reading(reading), client)  # type: ignore[arg-type]

    def on_straight(self, straight: bool, client: Any) -> None:
        if straight:
            self._change(lambda s: s.with_values({"r_0": math.inf}), client)
        else:
            r_0 = float(self.handles["r_0"].value)
            self._change(lambda s: s.with_values({"r_0": r_0}), client)

    def on_auto_steps(self, auto: bool, client: Any) -> None:
        steps = int(self.handles["steps"].value)
        self._change(lambda s: s.with_steps(None if auto else steps), client)

    def on_steps(self, steps: float, client: Any) -> None:
        self._change(lambda s: s.with_steps(round(steps)), client)

    def on_reset(self, client: Any) -> None:
        self._change(lambda s: s.with_preset(s.preset), client, reset=True)

    # --- changing the state ------------------------------------------------------------------
    def _refuse(self, name: str, why: str, client: Any) -> None:
        self.page.notify(f"{label_of(name)}: refused", f"{why}. The last good value "
                         f"({shown(name, self.state.value(name)):g} "
                         f"{quantity(name).display_unit}) stays.".replace(" )", ")"),
                         "error", client)
        self.controls.restore(name, self.state)
        self.page.call("refused", *self.controls.box(name))  # ui hook: select the value back

    def _edit(self, name: str, make: Callable[[Scenario], Scenario], client: Any,
              typed: float) -> None:
        """A numeric setting: refused with its reason, widened and flagged if unusual."""
        with self._state_lock:
            try:
                new = make(self.state)
            except ValueError as e:
                self._refuse(name, str(e), client)
                return
            try:  # the core's budget check, with this server's (smaller) budget
                self._check_budget(new)
            except ValueError as e:
                self._refuse(name, str(e), client)
                return
            self._accept(new, client)
        self.controls.set_label(name, label_of(name))  # a fitted ± no longer holds
        q = quantity(name)
        widened = self.controls.widen(name, typed)
        if q.ui and math.isfinite(typed) and not q.ui[0] <= typed <= q.ui[1]:
            self.page.notify(f"{label_of(name)} = {typed:g}: unusual value",
                             f"The usual range is {q.ui[0]:g} to {q.ui[1]:g} "
                             f"{q.display_unit}; the model runs it"
                             + (" (the slider now reaches it)" if widened else "")
                             + ", but check the value.", "warning", client)

    def _check_budget(self, s: Scenario) -> None:
        """The core's refusal (naming cycles, steps and the budget) at this server's budget."""
        p = s.protocol
        check_sample_budget(p.n_samples, self.max_samples, cycles=p.cycles,
                            steps_per_cycle=p.steps_per_cycle)

    def _change(self, make: Callable[[Scenario], Scenario], client: Any, *,
                reset: bool = False) -> None:
        with self._state_lock:
            try:
                new = make(self.state)
                self._check_budget(new)
            except ValueError as e:
                self.page.notify("Refused", f"{e}. Nothing was changed.", "error", client)
                self.controls.show(self.state)
                return
            self._accept(new, client)
            self.controls.show(new)
        if reset:
            self.page.notify(f"Preset {new.preset}", "Every parameter and option is the "
                             f"preset's ({new.reading} reading). Undo brings your values "
                             "back.", "info", client)

    def _accept(self, new: Scenario, client: Any) -> None:
        self.state = new
        self.history.push(new)
        self.controls.enable(new)
        self._submit()

    def apply_state(self, state: Scenario, pins: tuple[Pin, ...] | None = None) -> None:
        """Replace the whole state (a file, undo, redo): controls follow, then one computation."""
        with self._state_lock:
            self.state = state
            if pins is not None:
                self.pins = list(pins)
            self.controls.show(state)
        self._sync_pins()
        self._submit()

    def undo(self, client: Any = None) -> None:
        with self._state_lock:
            s = self.history.undo()
            if s is not None:
                self.apply_state(s)

    def redo(self, client: Any = None) -> None:
        with self._state_lock:
            s = self.history.redo()
            if s is not None:
                self.apply_state(s)

    # --- pins --------------------------------------------------------------------------------
    def pin(self, client: Any = None) -> None:
        with self._state_lock:
            if len(self.pins) >= MAX_PINS:
                self.page.notify("Four pins already", "Unpin one first (at most A-D).",
                                 "warning", client)
                return
            used = {p.name for p in self.pins}
            name = next(n for n in PIN_NAMES if n not in used) if len(used) < 4 else "D"
            self.pins.append(Pin(name, self.state))
        self._sync_pins(select=name)
        self._save_pins()
        self._submit()

    def unpin(self, name: str, client: Any = None) -> None:
        with self._state_lock:
            self.pins = [p for p in self.pins if p.name != name]
        self._sync_pins()
        self._save_pins()
        self._submit()

    def rename_pin(self, old: str, new: str, client: Any = None) -> None:
        new = new.strip()
        if not new or new == old:
            return
        with self._state_lock:
            if any(p.name == new for p in self.pins):
                self.page.notify("Pin not renamed", f"a pin is already called {new!r}",
                                 "error", client)
                return
            try:
                self.pins = [Pin(new, p.scenario) if p.name == old else p for p in self.pins]
            except ValueError as e:
                self.page.notify("Pin not renamed", str(e), "error", client)
                return
        self._sync_pins(select=new)
        self._save_pins()
        self._submit()

    def _sync_pins(self, select: str | None = None) -> None:
        h = self.handles
        names = tuple(p.name for p in self.pins)
        with self.controls.quiet():
            h["pin_pick"].options = names or ("(none)",)
            pick = select if select in names else (h["pin_pick"].value if h["pin_pick"].value
                                                   in names else (names[0] if names
                                                                  else "(none)"))
            h["pin_pick"].value = pick
            h["pin_name"].value = pick if names else ""
            h["unpin"].disabled = not names
            h["pin"].disabled = len(names) >= MAX_PINS
            free = [n for n in PIN_NAMES if n not in names]
            h["pin"].label = f"Pin as {free[0]}" if free else "Pin (four already)"

    def _save_pins(self) -> None:
        if self.tab:
            self.page.store(STORAGE_PINS + self.tab,
                            dump_parameter_file(self.state, tuple(self.pins)).decode())

    # --- running -----------------------------------------------------------------------------
    def _compute(self, request: Request) -> Computed:
        return compute(request, max_samples=self.max_samples, geometry=self._geometry,
                       pin_cache=self._pin_cache)

    def _submit(self) -> None:
        if self._closed.is_set():
            return
        self.handles["busy"].visible = True
        map_spec, robust = self.analysis.specs()
        self.runner.submit(Request(self.state, tuple(self.pins), self.fast, map_spec, robust))
        self._started.set()

    def _failed(self, error: BaseException) -> None:
        if not self.runner.pending:
            self.handles["busy"].visible = False
        self.page.notify("Not computed", f"{error}. The last good result stays on screen.",
                         "error")

    def _publish(self, c: Computed) -> None:
        if self._closed.is_set():  # the tab is gone: nothing to show it on
            return
        with self._view_lock:
            first = self.latest is None
            self.latest = c
            n = c.comparison.jammed.t.size
            self.index = min(self.index, n - 1)
            query = c.state.to_query()
            # 1. The panel and the plots, as one GUI-only batch: viser's client applies such a
            # batch at once, without waiting for a 3D frame (which takes a second in software).
            with self._atomic():
                self._publish_panel(c, n, query)
            self._flush()
            # 2. The scene, in a batch of its own.
            with self._atomic():
                if c.geometry is not self._geom_shown:
                    self.view.build(c.geometry, _labels(c.state))
                    self._geom_shown = c.geometry
                    first = True
                else:
                    self.view.set_labels(_labels(c.state))
                self._show_scene(c)
                if first:
                    self._frame(c.geometry)
                if self._greeted:  # ui hook: never before the tab's own query was read
                    self.page.call("setQuery", query)
                self.page.call("setTitle", f"scalejam: {c.state.preset} ({c.state.reading})")

    def _publish_panel(self, c: Computed, n: int, query: str) -> None:
        h = self.handles
        with self.controls.quiet():
            if h["time"].max != n - 1:  # each assignment is a message: send changes only
                h["time"].max = n - 1
            h["time"].value = self.index
        h["metrics"].content = metrics_markdown(c)
        self._paper.publish(c.state.preset)  # ui hook
        h["compare"].content = compare_markdown(c)
        self._plots(c)
        ant = c.antagonism is not None
        h["plot:antagonistic"].visible = ant
        h["ant_note"].content = ("" if ant else "*The antagonistic comparison needs chamber "
                                 "pressure in a bending case: try the antagonistic preset (an "
                                 "illustrative extension).*")
        self._note_reading(c.state)
        self.analysis.publish(c, self.dark)
        if c.study_error:
            self.page.notify("Study not computed", c.study_error, "warning")
        h["undo"].disabled = not self.history.can_undo
        h["redo"].disabled = not self.history.can_redo
        link = link_for(self.origin, query) if self.origin else f"?{query}"
        if h["link"].value != link:
            h["link"].value = link
        if not self.runner.pending:
            h["busy"].visible = False

    def _note_reading(self, s: Scenario) -> None:
        ratio = spring_softening(s.design)
        self.controls.set_note(
            "reading_note",
            f"*Physics-corrected section constants make the bare spring {ratio:.3g}× softer "
            f"than as published ({s.design.load.kind}), so jammed/unjammed ratios are far "
            "larger there.*")

    def _frame(self, geom: Geometry) -> None:
        self.page.frame(bounds(geom, self.view.offset))

    def _plots(self, c: Computed) -> None:
        self._plot("hysteresis", plots.hysteresis_traces(c.comparison, self.index,
                                                         pins=c.named_pins, dark=self.dark)
                   + self.analysis.extra_traces(c))
        self._plot("time", plots.force_time_traces(c.comparison, self.index, dark=self.dark))
        if c.antagonism is not None:
            self._plot("antagonistic", plots.antagonistic_traces(c.antagonism))

    def _plot(self, kind: str, traces: list[dict[str, Any]]) -> None:
        # viser's GuiPlotlyHandle.figure setter validates a go.Figure and serialises it (tens
        # of ms); the JSON it sends is the handle's ``_plotly_json_str`` prop, which we set
        # directly. tests/test_viser_internals.py fails if a viser upgrade renames it.
        self.figures[kind] = plots.figure_dict(kind, traces, dark=self.dark)
        self.handles[f"plot:{kind}"]._plotly_json_str = theme.figure_json(  # ui hook
            self.figures[kind], self.dark)

    # --- the instant on screen ---------------------------------------------------------------
    def _show_instant(self, force_markers: bool = True) -> None:
        """The current instant: the 3D poses (paced on the fast path) and the plot markers."""
        c = self.latest
        if c is None:
            return
        self._request_scene()
        now = time.monotonic()
        if force_markers and (not self.animator.playing
                              or now - self._last_marker >= MARKER_PERIOD):
            self._last_marker = now
            with self._view_lock, self._atomic():
                self._plots(c)
            self._flush()

    def _request_scene(self) -> None:
        """Send the poses now, or, on the software path, at most every SCENE_PERIOD_FAST.

        A software rasteriser draws a frame in a fraction of a second; poses sent faster
        than that only queue frames it cannot draw. The last request always arrives.
        """
        with self._scene_lock:
            now = time.monotonic()
            wait = self._scene_next - now
            if not self.fast or wait <= 0.0:
                self._scene_next = now + (SCENE_PERIOD_FAST if self.fast else 0.0)
                send = True
            else:
                send = False
                if not self._scene_deferred:
                    self._scene_deferred = True
                    t = threading.Timer(wait, self._deferred_scene)
                    t.daemon = True
                    t.start()
        if send:
            c = self.latest
            if c is not None:
                with self._view_lock, self._atomic():
                    self._show_scene(c)

    def _deferred_scene(self) -> None:
        with self._scene_lock:
            self._scene_deferred = False
        if not self._closed.is_set():
            self._request_scene()

    def _show_scene(self, c: Computed) -> None:
        with self._view_lock:
            j = pose_from_result(c.geometry, c.comparison.jammed, self.index)
            u = pose_from_result(c.geometry, c.comparison.unjammed, self.index)
            self.view.show(j, u, tensions=(c.comparison.jammed.wire_tension_N,
                                           c.comparison.unjammed.wire_tension_N))

    def _samples(self) -> int:
        c = self.latest
        return 0 if c is None else int(c.comparison.jammed.t.size)

    def _advance(self, step: int) -> None:
        n = self._samples()
        if n == 0:
            return
        self.index = (self.index + step) % n
        with self.controls.quiet():
            self.handles["time"].value = self.index
        self._show_instant()

    def _scrub(self, value: Any) -> None:
        if self.controls.writing or self.latest is None:
            return
        n = self.latest.comparison.jammed.t.size
        self.index = int(min(max(int(value), 0), n - 1))
        self._show_instant()

    def _toggle_play(self) -> None:
        self.animator.play(not self.animator.playing)
        self.handles["play"].label = "Pause" if self.animator.playing else "Play"

    # --- view preferences --------------------------------------------------------------------
    def set_theme(self, *, dark: bool) -> None:
        self.dark = dark
        self.page.set_dark(dark)
        self.view.configure(fast=self.fast, dark=dark)
        with self.controls.quiet():
            self.handles["dark"].value = dark
        c = self.latest
        if c is not None:
            with self._view_lock:
                self._plots(c)

    def set_render(self, *, fast: bool, announce: bool = True) -> None:
        if self.fast == fast:
            return
        self.fast = fast
        self.view.configure(fast=fast, dark=self.dark)
        with self.controls.quiet():
            self.handles["quality"].value = not fast
        self._submit()  # meshes of the new detail

    def _copy_link(self, client: Any) -> None:
        self._copy_shared_link(client)  # ui hook: app.links builds the link with pins, camera

    # --- files -------------------------------------------------------------------------------
    def export(self, key: str, client: Any = None) -> None:
        if not self._export_lock.acquire(blocking=False):
            self.page.notify("Export already running", "One export at a time: wait for the "
                             "file before asking for another.", "warning", client)
            return
        try:
            self._export(key, client)
        finally:
            self._export_lock.release()

    def _export(self, key: str, client: Any) -> None:
        c = self.latest
        if c is None:
            self.page.notify("Nothing to export yet", "wait for the first result", "warning",
                             client)
            return
        name = c.state.preset
        if key == "csv":
            self.page.download(f"scalejam-{name}.csv", comparison_csv(c.comparison), client)
        elif key == "json":
            data = dump_parameter_file(c.state, tuple(self.pins))
            self.page.download(f"scalejam-{name}.json", data, client)
        elif key == "html":
            figs = {k: f for k, f in self.figures.items()
                    if f["data"] and (k != "antagonistic" or c.antagonism is not None)}
            self.page.download(f"scalejam-{name}-plots.html", plots.plots_html(figs).encode(),
                               client)
        elif key == "review":
            from .report import Review, build_review  # noqa: PLC0415  (only when asked)

            text = build_review(Review(c.state, c.comparison, c.pins, origin=self.origin,
                                       fit=self.analysis.fit_result))
            self.page.download(f"scalejam-{name}-review.html", text.encode(), client)
        elif key == "stl":
            self.page.download(f"scalejam-{name}-scale.stl",
                               export_bytes(c.geometry, "scale", "stl"), client)
        else:
            raise ValueError(f"export {key!r} is not one of: csv, json, html, review, stl")

    def _on_upload(self, event: Any) -> None:
        f = event.target.value
        content = bytes(getattr(f, "content", b""))
        if len(content) > MAX_PARAMETER_FILE_BYTES:
            self.page.notify("File refused", f"{f.name} is {len(content):,} bytes; the limit "
                             f"is {MAX_PARAMETER_FILE_BYTES:,} bytes (1 MiB)", "error",
                             event.client)
            return
        try:
            loaded = load_parameter_file(content)
        except ValueError as e:
            self.page.notify("File refused", f"{f.name}: {e}", "error", event.client)
            return
        try:
            for s in (loaded.scenario, *(p.scenario for p in loaded.pins)):
                self._check_budget(s)
        except ValueError as e:
            self.page.notify("File refused", f"{f.name}: {e} (this server's budget)", "error",
                             event.client)
            return
        with self._state_lock:
            self.history.push(loaded.scenario)
            self.apply_state(loaded.scenario, loaded.pins)
        self._save_pins()
        self.page.notify("File loaded", f"{f.name}: {loaded.scenario.preset} "
                         f"({loaded.scenario.reading})"
                         + (f", pins {', '.join(p.name for p in loaded.pins)}"
                            if loaded.pins else ""), "success", event.client)

    def apply_fit(self, res: FitResult) -> None:
        """The fitted scenario becomes the state; each fitted slider shows its ± in its label."""
        with self._state_lock:
            self.history.push(res.scenario)
            self.apply_state(res.scenario)
            for name in res.names:
                label = self.analysis.stderr_label(name)
                if label is not None and name in self.controls.numeric:
                    self.controls.set_label(name, label)

    def _copy_shared_link(self, client: Any) -> None:
        cam = getattr(client, "camera", None)
        camera = None if cam is None else camera_of(cam.position, cam.look_at)
        with self._state_lock:
            state, pins = self.state, tuple(self.pins)
        origin = self.origin or ""
        link = link_for(origin, shared_query(state, pins, camera))
        what = "this state" + (f", pins {', '.join(p.name for p in pins)}" if pins else "")
        if len(link) > MAX_LINK_CHARS:
            link = link_for(origin, state.to_query())
            self.page.notify("Link too long", f"With its pins the link would be longer than "
                             f"{MAX_LINK_CHARS:,} characters, which mail and chat tools may "
                             "cut; the copied link carries the scenario only. 'Download "
                             "parameters and pins (JSON)' under Export carries the pins.",
                             "warning", client)
            what = "this state (without pins)"
        self.page.call("copy", link)
        self.page.notify("Link copied", f"Paste it anywhere: it reopens {what} and the view "
                         "(the token, if the server needs one, is not in it).", "success",
                         client)

    def close(self) -> None:
        self._closed.set()
        self.analysis.close()
        self.animator.close()
        self.runner.close()

