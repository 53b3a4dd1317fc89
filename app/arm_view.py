"""A tab's arm mode: its state, its runner, what it publishes, and its widgets' callbacks (the
widgets are :mod:`app.arm_panel`'s).

The "Arm of modules" folder switches the tab to an arm (MODEL.md section 12, an extension)
and holds its controls: the number of modules, a pattern, and per module a jam checkbox and
a wire tension. Each edit builds a new validated :class:`~app.arm_model.ArmState` (refused
with the reason, the last good state kept) and goes to the arm's own latest-wins runner, off
the GUI thread; the run is priced against the tab's budget. The "Arm" tab shows the tip
hysteresis of the pattern beside "none", the tip metrics with their ratios, the per-module
table and the pinned arms (A-D, their tip curves overlaid, their tip metrics beside); the
3D shows the arm (:mod:`app.arm_scene`) instead of the single module, posed at the instant
of the View folder's time step. The tab's address carries the arm's keys
(:meth:`ArmView.query`), and a link with them opens the arm (:meth:`ArmView.open`).
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Protocol

from scalejam_core.arm import MAX_MODULES, PATTERN_NAMES
from scalejam_core.geometry import Geometry
from scalejam_core.paramfile import MAX_PINS
from scalejam_core.scenario import Scenario

from . import theme
from .arm_model import (
    ArmComputed,
    ArmState,
    arm_pins_query,
    check_arm,
    compute_arm,
    parse_arm_pins,
    parse_arm_query,
)
from .arm_panel import CUSTOM_PATTERN, build_arm_controls, build_arm_tab
from .arm_scene import ArmPicture, ArmScene, arm_bounds
from .arm_tables import (
    arm_figure,
    arm_metrics_markdown,
    arm_modules_markdown,
    arm_pins_markdown,
)
from .controls import Controls
from .display import Display
from .links import ArmEntry, History, link_for
from .page import Page
from .panels import PIN_NAMES, Widgets
from .runner import LatestWins, failure_note
from .scene import GeometryCache, SceneView

__all__ = ["STORAGE_ARM_PINS", "ArmHost", "ArmShown", "ArmView"]

STORAGE_ARM_PINS = "scalejam.armpins."  # + the tab's id: the pinned arms survive a reload


class ArmHost(Protocol):
    """What the arm mode needs of its tab."""

    page: Page
    tab: str
    origin: str
    max_samples: int
    budget: int
    controls: Controls
    view: SceneView
    w: Widgets
    display: Display
    history: History

    @property
    def state(self) -> Scenario: ...

    @property
    def fast(self) -> bool: ...

    def allowed(self, client: Any) -> bool: ...


@dataclass(frozen=True, eq=False)
class ArmShown:
    """A computed arm and the geometry of each module (one per module, proximal first)."""

    computed: ArmComputed
    geoms: tuple[Geometry, ...]


@dataclass(frozen=True)
class _Request:
    arm: ArmState
    scenario: Scenario
    fast_mesh: bool
    pins: tuple[tuple[str, ArmState], ...]


class ArmView:
    """The arm mode of one tab."""

    def __init__(self, host: ArmHost, scene: Any, atomic: Callable[[], Any],
                 flush: Callable[[], None], geometry: GeometryCache,
                 picture: ArmPicture | None = None) -> None:
        self.host, self._atomic, self._flush, self._geometry = host, atomic, flush, geometry
        self._lock = threading.RLock()
        self.on = False
        self.state = ArmState()
        self.pins: list[tuple[str, ArmState]] = []  # pinned arms, A-D
        self._pin_cache: dict[Any, ArmComputed] = {}  # their runs (the runner's thread only)
        self.latest: ArmShown | None = None
        self.greeted = False  # the address bar follows the arm once the tab's link was read
        self._reframe = False  # the next pose frames the arm (the mode was turned on again)
        # the arm's 3D (presenter mode: each viewer's own, app.viewers.ViewerArms)
        self.scene: ArmPicture = picture if picture is not None else ArmScene(scene, atomic)
        self.runner: LatestWins[_Request, ArmShown] = LatestWins(
            self._compute, self._publish, self._failed)
        self._poser: LatestWins[int, int] = LatestWins(int, self._pose, self._failed)

    # --- building ----------------------------------------------------------------------------
    def build_controls(self, g: Any) -> None:
        self.controls = build_arm_controls(g, self.state)
        self._wire()

    def _wire(self) -> None:
        c, guard = self.controls, self._guarded
        c.mode.on_update(guard(lambda v, cl: self.set_mode(bool(v), cl)))
        c.modules.on_update(guard(self._on_modules))
        c.pattern.on_update(guard(self._on_pattern))
        for k in range(1, MAX_MODULES + 1):
            c.jam[k - 1].on_update(guard(functools.partial(self._on_jam, k)))
            c.tension[k - 1].on_update(guard(functools.partial(self._on_tension, k)))
        c.pin.on_click(lambda e: self.pin(e.client))
        c.unpin.on_click(lambda e: self.unpin(e.client))

    def _on_modules(self, value: Any, client: Any) -> None:
        self.change(lambda s: s.with_modules(int(value)), client)

    def _on_pattern(self, value: Any, client: Any) -> None:
        if value != CUSTOM_PATTERN:  # "as ticked" is what the boxes say, not a choice
            self.change(lambda s: s.with_pattern(str(value)), client)

    def _on_jam(self, k: int, value: Any, client: Any) -> None:
        self.change(lambda s: s.with_jam(k, bool(value)), client)

    def _on_tension(self, k: int, value: Any, client: Any) -> None:
        self.change(lambda s: s.with_tension(k, float(value)), client)

    def _guarded(self, fn: Callable[[Any, Any], None]) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            if not self.host.controls.writing:
                fn(event.target.value, event.client)
        return cb

    def build_tab(self, g: Any, tabs: Any) -> None:
        self.tab = build_arm_tab(g, tabs)
        # the View folder's instant (a scrub, or playback's writes) poses the arm there; its
        # theme restyles the plot
        self.host.w.time.on_update(lambda e: self.follow(int(e.target.value)))
        self.host.w.dark.on_update(lambda e: self.follow(self.host.display.index))

    def handles(self) -> Iterator[Any]:
        yield from self.controls.all()
        yield from self.tab.all()

    # --- the state ---------------------------------------------------------------------------
    def set_mode(self, on: bool, client: Any = None, *, record: bool = True) -> None:
        """Arm mode on (the arm's run, scene and address) or off (the single module's); a
        step of the tab's history unless ``record`` is False (an undo or redo)."""
        if not self.host.allowed(client):
            self._show_controls()
            return
        with self._lock:
            if on != self.on and self.tab.tab_id:  # on: the arm's results, not the module's;
                # off: no tab asked for (a viewer joining a shared tab replays the latest ask)
                self.host.page.call("showTab", self.tab.tab_id if on else "")
            # on again: the camera frames the arm (it was the module pair's), whether or not
            # the arm's nodes are built anew
            self._reframe = on and not self.on
            self.on = on
            self.scene.set_visible(on)
            self.host.view.set_visible(not on)
            self._show_controls()
            self.tab.plot.visible = on and self.latest is not None
            if on:
                self.submit()
            else:
                self.tab.note.content = ("*Arm mode is off: the 3D and the other tabs show "
                                         "one module.*")
                self.host.display.frame()  # the camera was the arm's
                self._address()
            if record:
                self._record()

    def change(self, make: Callable[[ArmState], ArmState], client: Any = None) -> bool:
        """A new arm state from the current one (True), or refused with the reason."""
        if not self.host.allowed(client):
            self._show_controls()
            return False
        with self._lock:
            try:
                new = make(self.state)
                check_arm(new, self.host.state, max_samples=self.host.max_samples,
                          budget=self.host.budget, pins=tuple(p for _, p in self.pins))
            except ValueError as e:
                self.host.page.notify("Refused", f"{e}. Nothing was changed.", "error", client)
                self._show_controls()
                return False
            self.state = new
            self._show_controls()
            self._record()
            self.submit()
        return True

    def entry(self) -> ArmEntry:
        """The arm mode as a step of the tab's history: its state, None when off."""
        return self.state if self.on else None

    def _record(self) -> None:
        self.host.history.push_arm(self.entry())
        self._buttons()

    def _buttons(self) -> None:
        h = self.host
        h.w.undo.disabled, h.w.redo.disabled = not h.history.can_undo, not h.history.can_redo

    def restore(self, entry: ArmEntry) -> bool:
        """Undo or redo reached ``entry`` (True: the arm follows it), or the arm is it already
        (False: the step was the scenario's)."""
        with self._lock:
            if entry == self.entry():
                return False
            if entry is not None:
                self.state = entry
            self.set_mode(entry is not None, record=False)
            self._buttons()
        return True

    def pin(self, client: Any = None) -> None:
        """Pin the arm on screen as the first free of A-D (refused with four)."""
        if not self.host.allowed(client):
            return
        with self._lock:
            if len(self.pins) >= MAX_PINS:
                self.host.page.notify("Four arms pinned already", "Unpin them first (at most "
                                      "A-D).", "warning", client)
                return
            name = self._free_name()
            try:
                check_arm(self.state, self.host.state, max_samples=self.host.max_samples,
                          budget=self.host.budget,
                          pins=(*(p for _, p in self.pins), self.state))
            except ValueError as e:
                self.host.page.notify("Not pinned", str(e), "error", client)
                return
            self.pins.append((name, self.state))
            self._pins_changed()

    def unpin(self, client: Any = None) -> None:
        if not self.host.allowed(client):
            return
        with self._lock:
            self.pins.clear()
            self._pins_changed()

    def _free_name(self) -> str:
        used = {n for n, _ in self.pins}
        return next(n for n in PIN_NAMES if n not in used)

    def _pins_changed(self) -> None:
        self._show_controls()
        if self.host.tab:  # stored per tab, as the single module's pins are
            self.host.page.store(STORAGE_ARM_PINS + self.host.tab, arm_pins_query(self.pins))
        self.submit()

    def _read_pins(self, query: str, stored: str | None) -> list[str]:
        """The link's pinned arms (what of them was refused, named), else the tab's stored
        ones (``stored``); each priced with the ones before it against the tab's budget."""
        pins, errors = parse_arm_pins(query, PIN_NAMES)
        if not pins and stored:
            pins = parse_arm_pins(stored, PIN_NAMES)[0]
        kept: list[tuple[str, ArmState]] = []
        for name, p in pins:
            try:
                check_arm(self.state, self.host.state, max_samples=self.host.max_samples,
                          budget=self.host.budget, pins=(*(q for _, q in kept), p))
                kept.append((name, p))
            except ValueError as e:
                errors.append(f"arm pin {name} refused: {e}")
        self.pins = kept
        return errors

    def open(self, query: str, stored_pins: str | None = None) -> list[str]:
        """Apply a tab's link: its arm keys (if any) open the arm mode with their values, its
        pinned arms (else the tab's stored ones, ``stored_pins``: app.startup reads them with
        the tab's report) are pinned; returns what of them was refused (the defaults stand for
        a refused key, a refused pin is dropped)."""
        state, errors = parse_arm_query(query)
        with self._lock:
            self.greeted = True
            if state is not None:
                self.state = state
            errors += self._read_pins(query, stored_pins)
            if self.pins:
                self._pins_changed()
            if state is not None:  # a step only if the tab was changed while its link was
                self.set_mode(True, record=self.host.history.can_undo)  # awaited (restart)
        return errors

    def _show_controls(self) -> None:
        c, s = self.controls, self.state
        shown: list[tuple[Any, Any]] = [
            (c.mode, self.on), (c.modules, s.modules),
            (c.pattern, s.pattern if s.pattern in PATTERN_NAMES else CUSTOM_PATTERN)]
        for k in range(1, MAX_MODULES + 1):
            shown += [(c.jam[k - 1], k in s.jam), (c.tension[k - 1], s.tensions[k - 1])]
        with self.host.controls.quiet():  # each assignment is a message: send changes only
            for handle, value in shown:
                if handle.value != value:
                    handle.value = value
            free = len(self.pins) < MAX_PINS
            label = f"Pin this arm as {self._free_name()}" if free else "Four pinned"
            if c.pin.label != label:
                c.pin.label, c.pin.disabled = label, not free
            if c.unpin.disabled != (not self.pins):
                c.unpin.disabled = not self.pins
            for k in range(1, MAX_MODULES + 1):
                for handle in (c.jam[k - 1], c.tension[k - 1]):
                    if handle.visible != (k <= s.modules):
                        handle.visible = k <= s.modules

    def link_query(self) -> str:
        """The arm's keys in arm mode, else ""."""
        return self.state.to_query() if self.on else ""

    def shared(self) -> tuple[str, tuple[tuple[str, ArmState], ...]]:
        """What Copy link carries of the arm: its keys (in arm mode) and the pinned arms."""
        with self._lock:
            return self.link_query(), tuple(self.pins)

    def query(self, scenario_query: str) -> str:
        """The tab's address query: the scenario's, and the arm's keys in arm mode."""
        arm = self.link_query()
        return f"{scenario_query}&{arm}" if arm else scenario_query

    def _address(self) -> None:
        h = self.host
        query = self.query(h.state.to_query())
        if self.greeted:
            h.page.call("setQuery", query)
        link = link_for(h.origin, query) if h.origin else f"?{query}"
        if h.w.link.value != link:
            h.w.link.value = link

    # --- running -----------------------------------------------------------------------------
    def submit(self) -> None:
        """Run the arm (in arm mode): the latest request wins."""
        if self.on:
            self.runner.submit(_Request(self.state, self.host.state, self.host.fast,
                                        tuple(self.pins)))

    def _compute(self, r: _Request) -> ArmShown:
        c = compute_arm(r.arm, r.scenario, max_samples=self.host.max_samples,
                        budget=self.host.budget, pins=r.pins, cache=self._pin_cache)
        arm = r.arm.arm()
        geoms = tuple(self._geometry.get(arm.design(i), fast=r.fast_mesh)
                      for i in range(r.arm.modules))
        return ArmShown(c, geoms)

    def _failed(self, error: BaseException) -> None:
        self.host.page.notify(*failure_note(error, "arm "), "error")

    def _publish(self, shown: ArmShown) -> None:
        with self._lock:
            if not self.on:
                return
            self.latest = shown
            c, t = shown.computed, self.tab
            with self._atomic():
                t.note.content = (f"*Pattern **{c.state.pattern}** beside none jammed; "
                                  "module 1 is at the base.*")
                self._plot(shown, self.host.display.index)
                t.plot.visible = True
                t.metrics.content = arm_metrics_markdown(c)
                t.modules.content = arm_modules_markdown(c)
                t.pins.content = arm_pins_markdown(c)
            self._flush()
        if not self.host.display.held_back():  # a held slider's view waits (app.display)
            self._address()
            self._pose(self.host.display.index)

    def _plot(self, shown: ArmShown, index: int) -> None:
        dark = bool(self.host.w.dark.value)  # the box, already changed when its callbacks run
        fig = arm_figure(shown.computed, index, dark=dark)
        self.tab.plot._plotly_json_str = theme.figure_json(fig, dark)  # as Display does

    def follow(self, index: int) -> None:
        """The View folder's instant changed: pose the arm there (latest wins)."""
        if self.on and self.latest is not None and not self.host.display.held_back():
            self._poser.submit(index)

    def _pose(self, index: int) -> None:
        with self._lock:
            shown = self.latest
            if shown is None or not self.on:
                return
            built = self.scene.show(shown.geoms, shown.computed.result, index,
                                    fast=self.host.fast)
            frame, self._reframe = built or self._reframe, False
            with self._atomic():
                self._plot(shown, index)
        if frame:
            self.host.page.frame(arm_bounds(shown.geoms))

    def for_review(self) -> ArmComputed | None:
        """The arm on screen, for the review (None when not in arm mode)."""
        return self.latest.computed if self.on and self.latest is not None else None

    def wait_idle(self, timeout: float) -> bool:
        return self.runner.wait_idle(timeout) and self._poser.wait_idle(timeout)

    def close(self) -> None:
        self.runner.close()
        self._poser.close()

