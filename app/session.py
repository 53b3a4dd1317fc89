"""One explorer session: its controls, its state, one model runner, its plots and scene.

A session binds to a viser GUI and scene API: a browser tab's own (``client.gui``/``.scene``)
by default, or the server's (every viewer shares one state) in presenter mode. Every control
change builds a new validated state and submits it to the session's runner; the latest request
wins and a failure shows a notification while the last good result stays on screen.
"""

from __future__ import annotations

import functools
import math
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from scalejam_core import Comparison
from scalejam_core.fileio import comparison_csv
from scalejam_core.geometry import Geometry, MeshSettings, build_geometry, pose_from_result
from scalejam_core.geometry.export import export_bytes
from scalejam_core.options import READINGS, ModelOptions
from scalejam_core.paramfile import MAX_PARAMETER_FILE_BYTES
from scalejam_core.paramfile import dumps as dump_parameter_file
from scalejam_core.paramfile import loads as load_parameter_file
from scalejam_core.presets import PRESET_NAMES
from scalejam_core.protocols import MAX_SAMPLES
from scalejam_core.scenario import Scenario

from . import plots
from .runner import LatestWins
from .scene import SceneView
from .state import CONTROL_GROUPS, geometry_key, quantity, value, with_value

__all__ = ["Computed", "Session"]

Notify = Callable[[str, str, Any], None]  # (title, body, client or None)
Download = Callable[[str, bytes, Any], None]  # (filename, content, client or None)
DEFAULT_PRESET_OF_CASE = {"tension": "tension", "bending": "bending-straight"}
ANIMATION_HZ = 30.0
CYCLE_SECONDS_AT_1X = 8.0  # one protocol cycle plays in this many seconds at speed 1
MARKER_PERIOD = 0.25  # [s] between plot-marker refreshes while playing


_GEOMETRY_CACHE: dict[tuple[Any, ...], Geometry] = {}
_GEOMETRY_CACHE_SIZE = 8
_GEOMETRY_LOCK = threading.Lock()


def _geometry(state: Scenario) -> Geometry:
    """The meshes for a state, rebuilt only when a geometry parameter changed."""
    key = geometry_key(state)
    with _GEOMETRY_LOCK:
        geom = _GEOMETRY_CACHE.get(key)
    if geom is None:
        geom = build_geometry(state.design, MeshSettings())
        with _GEOMETRY_LOCK:
            if len(_GEOMETRY_CACHE) >= _GEOMETRY_CACHE_SIZE:
                _GEOMETRY_CACHE.pop(next(iter(_GEOMETRY_CACHE)))
            _GEOMETRY_CACHE[key] = geom
    return geom


@dataclass(frozen=True, eq=False)
class Computed:
    """Everything one state shows."""

    state: Scenario
    comparison: Comparison
    antagonism: plots.Antagonism | None
    geometry: Geometry


def compute(state: Scenario, max_samples: int = MAX_SAMPLES) -> Computed:
    """Run the model for a state (pure; raises ValueError for a state the model refuses)."""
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
    return Computed(state, cmp, ant, _geometry(state))


def metrics_markdown(c: Computed) -> str:
    j, u, r = c.comparison.jammed.metrics, c.comparison.unjammed.metrics, c.comparison.ratios

    def f(v: float | None, scale: float, unit: str, spec: str = ".3g") -> str:
        return "-" if v is None else f"{format(v * scale, spec)} {unit}"

    def force(v: float | None) -> str:
        if v is None:
            return "-"
        return f(v, 1e3, "mN") if abs(v) < 1.0 else f(v, 1.0, "N")

    def ratio(v: float | None) -> str:
        return "-" if v is None else f"{v:.3g}x"

    rows = [
        ("peak force", force(j.peak_force_N), force(u.peak_force_N), ratio(r.peak_force)),
        ("break force", force(j.break_force_N), force(u.break_force_N), ""),
        ("break displacement", f(j.break_displacement_m, 1e3, "mm"),
         f(u.break_displacement_m, 1e3, "mm"), ""),
        ("elastic stiffness", f(j.elastic_stiffness_N_per_m, 1, "N/m"),
         f(u.elastic_stiffness_N_per_m, 1, "N/m"), ratio(r.elastic_stiffness)),
        ("plastic stiffness", f(j.plastic_stiffness_N_per_m, 1, "N/m"),
         f(u.plastic_stiffness_N_per_m, 1, "N/m"), ratio(r.plastic_stiffness)),
        ("loop energy", f(j.loop_energy_J, 1e3, "mJ"), f(u.loop_energy_J, 1e3, "mJ"), ""),
    ]
    lines = ["| | jammed | unjammed | ratio |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c_} | {d} |" for a, b, c_, d in rows]
    if j.self_locking:
        lines.append("\n**Self-locking faces** (tan alpha <= mu_s): the scales never slip.")
    return "\n".join(lines)


def _labels(state: Scenario) -> tuple[str, str]:
    ld = state.design.load
    return (f"jammed ({ld.f_t:g} N)", f"unjammed ({ld.f_t_unjammed:g} N)")


class Session:
    """Controls, state, runner, plots and scene of one explorer view."""

    def __init__(self, gui: Any, scene: Any, atomic: Callable[[], Any], *,
                 notify: Notify, download: Download, preset: str = "tension",
                 fast_render: bool = False, max_samples: int = MAX_SAMPLES) -> None:
        self._gui = gui
        self._notify = notify
        self._download = download
        self._local = threading.local()
        self._view_lock = threading.RLock()
        # viser runs callbacks concurrently: each change is a read-modify-write of the state
        self._state_lock = threading.RLock()
        self._closed = threading.Event()
        self._play = threading.Event()  # set while playing: the animator sleeps otherwise
        self.max_samples = max_samples
        self.state = Scenario.from_preset(preset)
        self.latest: Computed | None = None
        self.index = 0
        self.playing = False
        self.speed = 1.0
        self._geom_shown: Geometry | None = None
        self._last_marker = 0.0
        self._atomic = atomic
        self.view = SceneView(scene, atomic, fast=fast_render)
        self.handles: dict[str, Any] = {}
        self._build_gui()
        self.figures: dict[str, dict[str, Any]] = {k: plots.figure_dict(k, [])
                                                   for k in plots.TITLES}
        self.runner = LatestWins(functools.partial(compute, max_samples=max_samples),
                                 self._publish, self._failed)
        self.runner.submit(self.state)
        self._animator = threading.Thread(target=self._animate, name="scalejam-animate",
                                          daemon=True)
        self._animator.start()

    # --- controls ----------------------------------------------------------------------------
    def _build_gui(self) -> None:
        g = self._gui
        h = self.handles
        with g.add_folder("Case"):
            h["load_case"] = g.add_dropdown("load case", ("tension", "bending"),
                                            initial_value=self.state.design.load.kind)
            h["preset"] = g.add_dropdown("preset", PRESET_NAMES, initial_value=self.state.preset)
            h["reading"] = g.add_dropdown("reading", READINGS, initial_value=self.state.reading)
            h["reset"] = g.add_button("Reset to preset")
        h["load_case"].on_update(lambda e: self._set_case(e.target.value, e.client))
        h["preset"].on_update(lambda e: self._set_preset(e.target.value, self.state.reading,
                                                          e.client))
        h["reading"].on_update(lambda e: self._set_preset(self.state.preset, e.target.value,
                                                           e.client))
        h["reset"].on_click(lambda e: self._set_preset(self.state.preset, self.state.reading,
                                                        e.client))
        for group, names in CONTROL_GROUPS.items():
            with g.add_folder(group, expand_by_default=group in ("Actuation", "Protocol")):
                if group == "Actuation":
                    g.add_markdown("*Chamber pressure is an illustrative extension, not in the "
                                   "paper (the a_k / c_int split is arbitrary until measured).*")
                for name in names:
                    h[name] = self._control(name)
                if group == "Geometry":
                    straight = math.isinf(value(self.state, "r_0"))
                    h["straight"] = g.add_checkbox("straight module (r_0 = inf)",
                                                   initial_value=straight)
                    h["straight"].on_update(lambda e: self._set_straight(e.target.value,
                                                                         e.client))
        with g.add_folder("Model options", expand_by_default=False):
            for name, enum in ModelOptions.names().items():
                cur = getattr(self.state.design.options, name).value
                h[f"opt:{name}"] = g.add_dropdown(name, tuple(m.value for m in enum),
                                                  initial_value=cur)
                h[f"opt:{name}"].on_update(functools.partial(self._on_option, name))
        with g.add_folder("Animation"):
            h["play"] = g.add_button("Play")
            h["speed"] = g.add_slider("speed [x]", min=0.25, max=4.0, step=0.25,
                                      initial_value=1.0)
            h["time"] = g.add_slider("time step", min=0, max=self.state.protocol.n_samples - 1,
                                     step=1, initial_value=0)
        h["play"].on_click(lambda _: self._toggle_play())
        h["speed"].on_update(lambda e: setattr(self, "speed", float(e.target.value)))
        h["time"].on_update(lambda e: self._scrub(e.target.value))
        h["metrics"] = g.add_markdown("computing...")
        h["plot:hysteresis"] = g.add_plotly(plots.make_figure("hysteresis", []), aspect=1.3)
        h["plot:time"] = g.add_plotly(plots.make_figure("time", []), aspect=1.6)
        h["plot:antagonistic"] = g.add_plotly(plots.make_figure("antagonistic", []), aspect=1.3,
                                              visible=False)
        with g.add_folder("Export", expand_by_default=False):
            for key, label in (("csv", "Download curves (CSV)"),
                               ("json", "Download parameters (JSON)"),
                               ("html", "Download plots (HTML, offline)"),
                               ("stl", "Download one scale (STL, mm)")):
                h[f"export:{key}"] = g.add_button(label)
                h[f"export:{key}"].on_click(functools.partial(self._export, key))
            h["upload"] = g.add_upload_button("Load parameters (JSON)")
            h["upload"].on_upload(self._on_upload)
        self._sync_enabled()

    def _control(self, name: str) -> Any:
        q = quantity(name)
        unit = f" [{q.display_unit}]" if q.display_unit else ""
        label = f"{q.symbol}{unit}"
        v = value(self.state, name)
        lo, hi = q.ui
        init = min(max(v if math.isfinite(v) else hi, lo), hi)
        if name == "v_0":
            handle = self._gui.add_number(label, initial_value=init, min=lo, max=hi,
                                          step=q.step, hint=q.description)
        else:
            step = q.step if name != "steps_per_cycle" else 100
            handle = self._gui.add_slider(label, min=lo, max=hi, step=step, initial_value=init,
                                          hint=q.description)
        handle.on_update(functools.partial(self._on_value, name))
        return handle

    def _sync_enabled(self) -> None:
        tension = self.state.design.load.kind == "tension"
        straight = math.isinf(self.state.design.module.r_0)
        self.handles["pressure"].disabled = tension
        self.handles["r_0"].disabled = tension or straight
        self.handles["straight"].disabled = tension

    def _sync_controls(self) -> None:
        """Show the current state in every control, without triggering recomputation."""
        self._local.syncing = True
        try:
            h = self.handles
            for names in CONTROL_GROUPS.values():
                for name in names:
                    v = value(self.state, name)
                    if math.isfinite(v):
                        h[name].min = min(h[name].min, v)
                        h[name].max = max(h[name].max, v)
                        h[name].value = v
            h["straight"].value = math.isinf(self.state.design.module.r_0)
            h["preset"].value = self.state.preset
            h["reading"].value = self.state.reading
            h["load_case"].value = self.state.design.load.kind
            for name in ModelOptions.names():
                h[f"opt:{name}"].value = getattr(self.state.design.options, name).value
            self._sync_enabled()
        finally:
            self._local.syncing = False

    # --- changes -----------------------------------------------------------------------------
    def _syncing(self) -> bool:
        return getattr(self._local, "syncing", False)

    def _propose(self, make: Callable[[], Scenario], client: Any,
                 revert: Callable[[], None] | None = None) -> None:
        if self._syncing():
            return
        with self._state_lock:
            try:
                new = make()
            except (ValueError, TypeError) as e:
                self._notify("Invalid input", str(e), client)
                if revert is not None:
                    self._local.syncing = True
                    try:
                        revert()
                    finally:
                        self._local.syncing = False
                return
            self.state = new
            self._sync_enabled()
            self.runner.submit(new)

    def _on_value(self, name: str, event: Any) -> None:
        good = value(self.state, name)
        new = event.target.value

        def revert() -> None:
            if math.isfinite(good):
                event.target.value = good

        self._propose(lambda: with_value(self.state, name, new), event.client, revert)

    def _on_option(self, name: str, event: Any) -> None:
        good = getattr(self.state.design.options, name).value
        new = event.target.value
        self._propose(lambda: self.state.with_options(**{name: new}), event.client,
                      lambda: setattr(event.target, "value", good))

    def _set_straight(self, straight: bool, client: Any) -> None:
        r_0 = math.inf if straight else float(self.handles["r_0"].value)
        self._propose(lambda: self.state.with_values({"r_0": r_0}), client)

    def _set_preset(self, name: str, reading: str, client: Any) -> None:
        if self._syncing():
            return
        try:
            state = Scenario.from_preset(name, reading)  # type: ignore[arg-type]
        except ValueError as e:
            self._notify("Invalid preset", str(e), client)
            return
        self.apply_state(state)

    def _set_case(self, case: str, client: Any) -> None:
        if not self._syncing() and case != self.state.design.load.kind:
            self._set_preset(DEFAULT_PRESET_OF_CASE.get(case, "tension"), self.state.reading,
                             client)

    def apply_state(self, state: Scenario) -> None:
        """Replace the whole state (a preset, a file): controls follow, then one computation."""
        with self._state_lock:
            self.state = state
            self._sync_controls()
            self.runner.submit(state)

    # --- results -----------------------------------------------------------------------------
    def _failed(self, error: BaseException) -> None:
        self._notify("Not computed", f"{error} (the last good result stays on screen)", None)

    def _publish(self, c: Computed) -> None:
        if self._closed.is_set():  # the tab is gone: nothing to show it on
            return
        with self._view_lock, self._atomic():  # one flush for the whole update
            self.latest = c
            n = c.comparison.jammed.t.size
            self.index = min(self.index, n - 1)
            h = self.handles
            self._local.syncing = True
            try:
                if h["time"].max != n - 1:  # each assignment is a message: send changes only
                    h["time"].max = n - 1
                h["time"].value = self.index
            finally:
                self._local.syncing = False
            h["metrics"].content = metrics_markdown(c)
            if c.geometry is not self._geom_shown:
                self.view.build(c.geometry, _labels(c.state))
                self._geom_shown = c.geometry
            else:
                self.view.set_labels(_labels(c.state))
            self._plot("hysteresis", plots.hysteresis_traces(c.comparison, self.index))
            self._plot("time", plots.force_time_traces(c.comparison, self.index))
            if c.antagonism is not None:
                self._plot("antagonistic", plots.antagonistic_traces(c.antagonism))
            h["plot:antagonistic"].visible = c.antagonism is not None
            self._show_instant(force_markers=False)

    def _plot(self, kind: str, traces: list[dict[str, Any]]) -> None:
        # viser's GuiPlotlyHandle.figure setter validates a go.Figure and serialises it (tens
        # of ms); the JSON it sends is the handle's ``_plotly_json_str`` prop, which we set
        # directly. tests/test_viser_internals.py fails if a viser upgrade renames it.
        self.figures[kind] = plots.figure_dict(kind, traces)
        self.handles[f"plot:{kind}"]._plotly_json_str = plots.figure_json(kind, traces)

    def poses(self) -> tuple[Any, Any] | None:
        c = self.latest
        if c is None:
            return None
        return (pose_from_result(c.geometry, c.comparison.jammed, self.index),
                pose_from_result(c.geometry, c.comparison.unjammed, self.index))

    def _show_instant(self, force_markers: bool = True) -> None:
        with self._view_lock:
            p = self.poses()
            if p is None:
                return
            self.view.show(*p)
            now = time.monotonic()
            if force_markers and (not self.playing or now - self._last_marker >= MARKER_PERIOD):
                self._last_marker = now
                c = self.latest
                assert c is not None
                self._plot("hysteresis", plots.hysteresis_traces(c.comparison, self.index))
                self._plot("time", plots.force_time_traces(c.comparison, self.index))

    def _scrub(self, value: Any) -> None:
        if self._syncing() or self.latest is None:
            return
        n = self.latest.comparison.jammed.t.size
        self.index = int(min(max(int(value), 0), n - 1))
        self._show_instant()

    def _toggle_play(self) -> None:
        self.playing = not self.playing
        if self.playing:
            self._play.set()
        else:
            self._play.clear()
        self.handles["play"].label = "Pause" if self.playing else "Play"

    def _animate(self) -> None:
        carry = 0.0
        while not self._closed.is_set():
            if not self._play.wait(timeout=1.0):  # idle sessions cost no wake-ups
                continue
            if self._closed.wait(1.0 / ANIMATION_HZ) or self.latest is None:
                continue
            try:
                carry = self._tick(carry)
            except Exception:  # a failed frame must not stop the animation
                traceback.print_exc()

    def _tick(self, carry: float) -> float:
        """Advance the animation by one frame; returns the fractional step carried over."""
        c = self.latest
        assert c is not None
        n = c.comparison.jammed.t.size
        carry += self.speed * (n - 1) / (CYCLE_SECONDS_AT_1X * ANIMATION_HZ)
        step = int(carry)
        if step:
            self.index = (self.index + step) % n
            self._local.syncing = True
            try:
                self.handles["time"].value = self.index
            finally:
                self._local.syncing = False
            self._show_instant()
        return carry - step

    # --- files -------------------------------------------------------------------------------
    def _export(self, key: str, event: Any) -> None:
        c = self.latest
        if c is None:
            self._notify("Nothing to export yet", "wait for the first result", event.client)
            return
        name = c.state.preset
        if key == "csv":
            self._download(f"scalejam-{name}.csv", comparison_csv(c.comparison), event.client)
        elif key == "json":
            data = dump_parameter_file(c.state)
            self._download(f"scalejam-{name}.json", data, event.client)
        elif key == "html":
            figs = {k: f for k, f in self.figures.items()
                    if f["data"] and (k != "antagonistic" or c.antagonism is not None)}
            self._download(f"scalejam-{name}-plots.html", plots.plots_html(figs).encode(),
                           event.client)
        else:
            self._download(f"scalejam-{name}-scale.stl",
                           export_bytes(c.geometry, "scale", "stl"), event.client)

    def _on_upload(self, event: Any) -> None:
        f = event.target.value
        content = bytes(getattr(f, "content", b""))
        if len(content) > MAX_PARAMETER_FILE_BYTES:
            self._notify("File refused", f"{f.name} is {len(content)} bytes; the limit is 1 MiB",
                         event.client)
            return
        try:
            loaded = load_parameter_file(content)
        except ValueError as e:
            self._notify("File refused", str(e), event.client)
            return
        self.apply_state(loaded.scenario)

    def close(self) -> None:
        self._closed.set()
        self._play.set()
        self.runner.close()
