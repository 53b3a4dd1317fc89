"""One explorer session: a tab's scenario, its history and pins, one model runner, publishing.

A session draws on a :class:`~app.page.Page` (a tab, or every tab in presenter mode) through a
viser GUI and scene API. Every change builds a new validated :class:`Scenario` and submits it
to the session's runner; the latest request wins, a failure shows a notification, and the last
good result stays on screen. The widgets are built by :mod:`app.panels`, :mod:`app.controls`
and :mod:`app.studies_panel`; control events become changes in :mod:`app.edits`; the
computation is :mod:`app.compute` (priced against the tab's budget), the tables
:mod:`app.tables`, the instant on screen :mod:`app.display`, the files :mod:`app.exports`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from typing import Any

from scalejam_core import Comparison
from scalejam_core.fit import FitResult
from scalejam_core.paramfile import MAX_PINS, Pin
from scalejam_core.paramfile import dumps as dump_parameter_file
from scalejam_core.scenario import Scenario

from . import explore, layout
from .arm_scene import ArmPicture
from .arm_view import ArmView
from .compute import Computed, Request, Stopped, check_budget, compute
from .controls import Controls
from .display import Display
from .edits import Edits
from .exports import export_file, export_once, read_parameter_upload
from .lazy import LazyGui
from .limits import DEFAULT_MAX_SAMPLES, DEFAULT_TAB_BUDGET
from .links import History, link_for
from .page import Page, page_ids
from .panels import (
    PIN_NAMES,
    Results,
    build_panel,
    build_results,
    edit_folder,
    results_tabs,
    show_pins,
)
from .runner import LatestWins, failure_note
from .scene import GeometryCache, SceneView
from .share import copy_shared_link
from .startup import STORAGE_PINS, start
from .studies_panel import StudiesPanel
from .tables import compare_markdown, metrics_markdown, reading_note
from .wiring import wire

__all__ = ["Session"]


class Session:
    """Scenario, history, pins, runner and publishing of one explorer view."""

    def __init__(self, gui: Any, scene: Any, atomic: Callable[[], Any], page: Page, *,
                 flush: Callable[[], None] | None = None,
                 preset: str = "tension", fast_render: bool = False,
                 max_samples: int = DEFAULT_MAX_SAMPLES, budget: int = DEFAULT_TAB_BUDGET,
                 geometry: GeometryCache | None = None,
                 allowed: Callable[[Any], bool] | None = None,
                 study_slots: Any = None, lazy: bool = False, view: Any = None,
                 arm_picture: ArmPicture | None = None) -> None:
        self._gui = gui
        self.page = page
        self._atomic = atomic
        self._flush = flush or (lambda: None)
        self.max_samples = max_samples
        self.budget = budget
        self._allowed = allowed
        self.study_slots = study_slots  # the tab's TabWork: its studies and fits hold it
        self._geometry = geometry if geometry is not None else GeometryCache()
        self._pin_cache: dict[str, Comparison] = {}
        self._state_lock = threading.RLock()  # viser runs callbacks concurrently
        self.export_lock = threading.Lock()  # one export in flight per session
        self._closed = threading.Event()
        self.state = Scenario.from_preset(preset)
        self.history = History(self.state)
        self.last_changed: str | None = None  # the setting changed last: the review explores it
        self.pins: list[Pin] = []
        self.tab = ""
        self.origin = ""
        self.latest: Computed | None = None
        # the module pair's 3D (presenter mode: each viewer's own, app.viewers.ViewerScenes)
        self.view = view if view is not None else SceneView(scene, atomic, fast=fast_render)
        self.arm = ArmView(self, scene, atomic, self._flush, self._geometry,  # the arm mode
                           arm_picture)
        with atomic():  # one batch: the client mounts the panel once, not widget by widget
            # a tab's collapsed folders mount their controls after its first plot (app.lazy)
            self._lazy = LazyGui(gui, atomic) if lazy else None
            self._build(fast_render)
        self.runner: LatestWins[Request, Computed] = LatestWins(
            self._compute, self._publish, self._failed)
        self._started = threading.Event()
        self._greeted = False  # the address bar follows the state once the tab's query is read
        self.page.call("ids", self.ids())  # the page finds widgets by these ids, never labels
        threading.Thread(target=start, args=(self,), name="scalejam-hello", daemon=True).start()

    # --- layout ------------------------------------------------------------------------------
    def _build(self, fast: bool) -> None:
        g = self._lazy if self._lazy is not None else self._gui
        busy, undo, redo = edit_folder(g)
        self.controls = Controls(g, Edits(self), self.state)
        self.studies = StudiesPanel(self)
        self.studies.build_controls(g)
        self.arm.build_controls(g)
        self.w = build_panel(g, busy, undo, redo, samples=self.state.protocol.n_samples,
                             fast=fast)
        tabs = results_tabs(g)
        self.results: Results = build_results(g, tabs)
        self.layout = layout.Layout(g, self.results.panel)  # re-fitted as the tab resizes
        self.studies.build_tabs(g, tabs)
        self.arm.build_tab(g, tabs)
        self.display = Display(self.view, self.page, self._atomic, self._flush, self.w,
                               self.results, self.controls, self.studies, lambda: self.latest,
                               self._address, fast=fast)
        wire(self.w, self.display, self)

    def widgets(self) -> Iterator[Any]:
        """Every widget of the tab (the presenter lock covers these in presenter mode)."""
        yield from self.controls.handles.values()
        yield from self.w.all()
        yield from self.results.all()
        yield from self.studies.handles()
        yield from self.arm.handles()

    def ids(self) -> dict[str, Any]:
        """The widget ids the page script uses (:func:`app.page.page_ids`)."""
        return {**page_ids(self.widgets(), undo=self.w.undo, redo=self.w.redo,
                           map_cell=self.studies.controls.map_go, held=self.w.held,
                           painted=self.w.painted),
                "width": self.layout.width_id,
                "ready": self._lazy.ready._impl.uuid if self._lazy is not None else ""}

    def wait_ready(self, timeout: float) -> bool:
        """Block until the tab has started and its first result is on screen."""
        return self._started.wait(timeout) and self.runner.wait_idle(timeout)

    @property
    def closed(self) -> bool:
        return self._closed.is_set()

    def preview(self) -> None:
        """The preset on screen while a slow tab's link is awaited (the address bar waits)."""
        with self._state_lock:
            self.controls.show(self.state)
        self.layout.show()
        self.submit()

    def fit_layout(self, width: int) -> None:
        """Stack the panels on a narrow window (:meth:`app.layout.Layout.first`)."""
        self.layout.first(width)

    def restart(self, state: Scenario, pins: list[Pin]) -> None:
        """Start over from ``state`` and ``pins`` (the tab's link and stored pins): controls
        and pins shown, one computation. A new history, unless the user changed something
        while the link was awaited (then the link's state is one more step, undoable)."""
        with self._state_lock:
            self.pins = pins
            if self.history.can_undo:
                self.history.push(state)
            else:
                self.history = History(state, self.arm.entry())
            self.state = state
            self.controls.show(state)
            self._greeted = True
        self.show_pins()
        self.submit()

    # --- changing the state ------------------------------------------------------------------
    def allowed(self, client: Any) -> bool:
        """May ``client`` change the state? (Presenter mode: only the presenter, when one
        presents; the refused client is told.) Calls from the server itself (None) may."""
        return client is None or self._allowed is None or self._allowed(client)

    def change(self, make: Callable[[Scenario], Scenario], client: Any = None, *,
               reset: bool = False, refused: Callable[[str], None] | None = None) -> bool:
        """A new state made from the current one (True), or refused with the reason (False:
        ``refused(reason)``, or a notification, and nothing changes)."""
        with self._state_lock:
            try:
                new = make(self.state)
                check_budget(new, self.max_samples)  # the core's check, this server's budget
            except ValueError as e:
                if refused is not None:
                    refused(str(e))
                else:
                    self.page.notify("Refused", f"{e}. Nothing was changed.", "error", client)
                    self.controls.show(self.state)
                return False
            self.last_changed = explore.changed_name(self.state, new, self.last_changed)
            self.state = new
            self.history.push(new)
            self.controls.enable(new)
            if refused is None:
                self.controls.show(new)
            self.submit()
        if reset:
            self.page.notify(f"Preset {new.preset}", "Every parameter and option is the "
                             f"preset's ({new.reading} reading). Undo brings your values "
                             "back.", "info", client)
        return True

    def apply_state(self, state: Scenario, pins: tuple[Pin, ...] | None = None) -> None:
        """Replace the whole state (a file, undo, redo): controls follow, then one computation."""
        with self._state_lock:
            self.state = state
            if pins is not None:
                self.pins = list(pins)
            self.controls.show(state)
        self.show_pins()
        self.submit()

    def undo(self, client: Any = None) -> None:
        with self._state_lock:
            self._went(self.history.undo())

    def redo(self, client: Any = None) -> None:
        with self._state_lock:
            self._went(self.history.redo())

    def _went(self, s: Scenario | None) -> None:
        """After an undo or redo: the arm's step (:meth:`ArmView.restore`), else the scenario's."""
        if s is not None and not self.arm.restore(self.history.arm):
            self.apply_state(s)

    def apply_fit(self, res: FitResult) -> None:
        """The fitted scenario becomes the state; each fitted slider shows its ± in its label."""
        with self._state_lock:
            self.history.push(res.scenario)
            self.apply_state(res.scenario)
            for name in res.names:
                label = self.studies.stderr_label(name)
                if label is not None and name in self.controls.numeric:
                    self.controls.set_label(name, label)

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
        self._pins_changed(select=name)

    def unpin(self, name: str, client: Any = None) -> None:
        with self._state_lock:
            self.pins = [p for p in self.pins if p.name != name]
        self._pins_changed()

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
        self._pins_changed(select=new)

    def _pins_changed(self, select: str | None = None) -> None:
        self.show_pins(select=select)
        self._save_pins()
        self.submit()

    def show_pins(self, select: str | None = None) -> None:
        """The pin widgets for the current pins (``select`` picked)."""
        with self.controls.quiet():
            show_pins(self.w, tuple(p.name for p in self.pins), select)

    def _save_pins(self) -> None:
        if self.tab:
            self.page.store(STORAGE_PINS + self.tab,
                            dump_parameter_file(self.state, tuple(self.pins)).decode())

    # --- running -----------------------------------------------------------------------------
    def _compute(self, request: Request) -> Computed:
        return compute(request, max_samples=self.max_samples, budget=self.budget,
                       geometry=self._geometry, pin_cache=self._pin_cache,
                       stopped=self._closed.is_set, study_slots=self.study_slots)

    def submit(self) -> None:
        """Compute the current state (with its pins and studies); the latest request wins."""
        if self._closed.is_set():
            return
        self.w.busy.visible = True
        map_spec, robust = self.studies.specs()
        self.runner.submit(Request(self.state, tuple(self.pins), self.fast, map_spec, robust))
        self.arm.submit()  # the arm runs at the Protocol folder's steps and cycles
        self._started.set()

    def _failed(self, error: BaseException) -> None:
        if isinstance(error, Stopped):
            return
        if not self.runner.pending:
            self.w.busy.visible = False
        self.page.notify(*failure_note(error), "error")

    def _publish(self, c: Computed) -> None:
        if self._closed.is_set():  # the tab is gone: nothing to show it on
            return
        with self.display.lock:
            first = self.latest is None
            self.latest = c
            query = self.arm.query(c.state.to_query())
            # 1. The panel and the plots, as one GUI-only batch: viser's client applies such a
            # batch at once, without waiting for a 3D frame (which takes a second in software).
            with self._atomic():
                self._publish_panel(c, query)
            self._flush()
            # 2. The scene and the address bar (never before the tab's own query was read).
            self.display.publish_view(c, first)

    def _address(self, c: Computed) -> str | None:
        """The address bar's query for a result (None: the tab's own is not read yet)."""
        return self.arm.query(c.state.to_query()) if self._greeted else None

    def _publish_panel(self, c: Computed, query: str) -> None:
        r, w = self.results, self.w
        self.display.publish_time(c)
        r.metrics.content = metrics_markdown(c)
        r.paper.publish(c.state.preset)
        r.compare.content = compare_markdown(c)
        self.display.plot_all(c)
        ant = c.antagonism is not None
        r.antagonistic.visible = ant
        r.ant_note.content = ("" if ant else "*The antagonistic comparison needs chamber "
                              "pressure in a bending case: try the antagonistic preset (an "
                              "illustrative extension).*")
        self.controls.set_note("reading_note", reading_note(c.state.design))
        self.studies.publish(c, self.dark)
        if c.study_error:
            self.page.notify("Study not computed", c.study_error, "warning")
        w.undo.disabled = not self.history.can_undo
        w.redo.disabled = not self.history.can_redo
        link = link_for(self.origin, query) if self.origin else f"?{query}"
        if w.link.value != link:
            w.link.value = link
        if not self.runner.pending:
            w.busy.visible = False

    # --- view preferences --------------------------------------------------------------------
    def set_theme(self, *, dark: bool) -> None:
        self.display.set_theme(dark=dark)

    def set_render(self, *, fast: bool) -> None:
        if self.display.set_render(fast=fast) and self._greeted:
            self.submit()  # meshes of the new detail (before the greeting, its restart does)

    @property
    def dark(self) -> bool:
        return self.display.dark

    @property
    def fast(self) -> bool:
        return self.display.fast

    def copy_link(self, client: Any) -> None:
        with self._state_lock:
            state, pins = self.state, tuple(self.pins)
        copy_shared_link(self.page, self.origin, state, pins, client, *self.arm.shared())

    # --- files -------------------------------------------------------------------------------
    def export(self, key: str, client: Any = None) -> None:
        def made() -> tuple[str, bytes] | None:
            c = self.latest
            return None if c is None else export_file(
                key, c, tuple(self.pins), self.display.figures, origin=self.origin,
                fit=self.studies.fit_result, explore_setting=self.last_changed,
                arm=self.arm.for_review())

        export_once(self.page, self.export_lock, made, client)

    def load_file(self, f: Any, client: Any = None) -> None:
        """An uploaded parameter file (``name``, ``content``): its scenario and pins replace the
        state, unless refused (its size, its contents, this server's budget, the lock)."""
        if not self.allowed(client):
            return
        try:
            loaded = read_parameter_upload(f, self.max_samples)
        except ValueError as e:
            self.page.notify("File refused", str(e), "error", client)
            return
        with self._state_lock:
            self.history.push(loaded.scenario)
            self.apply_state(loaded.scenario, loaded.pins)
        self._save_pins()
        self.page.notify("File loaded", f"{f.name}: {loaded.scenario.preset} "
                         f"({loaded.scenario.reading})"
                         + (f", pins {', '.join(p.name for p in loaded.pins)}"
                            if loaded.pins else ""), "success", client)

    def close(self) -> None:
        self._closed.set()
        self.studies.close()
        self.display.close()
        self.runner.close()
        self.arm.close()
