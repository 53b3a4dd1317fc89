"""What one tab shows of its latest result at the current instant: the 3D poses, the plots
with their markers, playback, the theme and the renderer's detail.

The scene is paced on the software path (a software rasteriser draws a frame in a fraction
of a second: poses sent faster only queue frames it cannot draw); plot markers are refreshed
at most every ``MARKER_PERIOD`` while playing. The session publishes each new result through
:meth:`Display.publish_time`, :meth:`Display.plot_all` and :meth:`Display.publish_view`.

While the page reports a slider held (:meth:`Display.hold`), the software path sends no view
batch at all: viser's client applies a batch that touches the scene (or runs a page script)
only inside a 3D frame, which a software renderer takes 0.1-0.5 s to draw on the page's main
thread, and every later batch queues behind it. So during a drag the plots follow the slider
at the speed of a bare plot, and the 3D and the address bar catch up when it is let go.

For the same reason a new result's view waits, on the software path, until the page reports
the result's plots painted (:meth:`Display.painted`): sent right behind the plots, its frame
ran before their paint, and a typed value's plot (or a drag's last) showed a frame late. Each
publish is numbered in a GUI-only batch after its plots; the page answers once they are drawn
and the view follows. Only events order this: the page's reports, never a clock.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from scalejam_core.geometry import Geometry
from scalejam_core.scenario import Scenario

from . import plots, theme
from .animation import Animator
from .compute import Computed
from .controls import Controls
from .page import Page
from .panels import PAINT_TOKENS, Results, Widgets
from .scene import Bounds, SceneView, bounds, framing_poses
from .studies_panel import StudiesPanel
from .tables import plain

__all__ = ["MARKER_PERIOD", "SCENE_PERIOD_FAST", "Display"]

MARKER_PERIOD = 0.25  # [s] between plot-marker refreshes while playing
SCENE_PERIOD_FAST = 0.3  # [s] between pose updates on the software path (about its frame time)


def _labels(state: Scenario) -> tuple[str, str]:
    ld = state.design.load
    return (f"jammed ({ld.f_t:g} N)", f"unjammed ({ld.f_t_unjammed:g} N)")


class Display:
    """The instant on screen, its playback, plots, theme and render detail, for one tab."""

    def __init__(self, view: SceneView, page: Page, atomic: Callable[[], Any],
                 flush: Callable[[], None], widgets: Widgets, results: Results,
                 controls: Controls, studies: StudiesPanel,
                 latest: Callable[[], Computed | None],
                 address: Callable[[Computed], str | None], *, fast: bool) -> None:
        self.view, self.page, self._atomic, self._flush = view, page, atomic, flush
        self.w, self.results, self.controls, self.studies = widgets, results, controls, studies
        self._latest = latest
        # the address bar's query for a result, when its view is sent (None: not before the
        # tab's own query is read); read then, not at its publish: a view may wait (and the
        # arm mode's keys change meanwhile)
        self._address = address
        self.lock = threading.RLock()  # one publish or instant update at a time
        self._scene_lock = threading.Lock()
        self._scene_next = 0.0
        self._scene_deferred = False
        self._held = False  # the page reports a slider held (the software path waits for it)
        self._waiting = False  # a view was held back (sent by the next publish)
        # the software path's view waits for the page to report its plots painted: the last
        # publish's number, whether the page reports (it has once), a view that waits
        self._token = 0
        self._acks = False
        self._view_due = False
        self._closed = threading.Event()
        self._geom_shown: Geometry | None = None
        self._last_marker = 0.0
        self.index = 0
        self.fast = fast  # the software-renderer path: no env map, shadows, coarse mesh
        self.dark = False
        self.figures: dict[str, dict[str, Any]] = {k: plots.figure_dict(k, [])
                                                   for k in plots.TITLES}
        # late-bound: the animator calls whatever ``advance`` is at the time (tests wrap it)
        self.animator = Animator(lambda step: self.advance(step), self.samples)  # noqa: PLW0108

    # --- a new result ------------------------------------------------------------------------
    def publish_time(self, c: Computed) -> None:
        n = c.comparison.jammed.t.size
        self.index = min(self.index, n - 1)
        with self.controls.quiet():
            if self.w.time.max != n - 1:  # each assignment is a message: send changes only
                self.w.time.max = n - 1
            self.w.time.value = self.index

    def publish_view(self, c: Computed, first: bool) -> None:
        """The batch a 3D frame applies: the scene, the address bar and the title. On the
        software path it is held back while a slider is held, and waits for the page to report
        this publish's plots painted (:meth:`painted`), except a tab's first result."""
        with self.lock:
            if not first and self.held_back():
                return
            self._waiting = False
            if self.fast:
                self._ask_painted()
                if self._acks and not first:
                    self._view_due = True
                    return
            self._send_view(c, first)

    def _send_view(self, c: Computed, first: bool) -> None:
        with self.lock:
            self._view_due = False
            with self._atomic():
                self.publish_scene(c, first)
                query = self._address(c)
                if query is not None:
                    self.page.call("setQuery", query)
                self.page.call("setTitle", f"scalejam: {c.state.preset} ({c.state.reading})")

    def _ask_painted(self) -> None:
        """Number this publish (a GUI-only batch, after its plots): the page answers -k once
        the plots before it are painted."""
        self._token = self._token % PAINT_TOKENS + 1
        with self._atomic():
            self.w.painted.value = self._token
        self._flush()

    @property
    def reporting(self) -> bool:
        """The page has reported a publish's plots painted: the software path's views wait
        for its reports from now on."""
        with self.lock:
            return self._acks

    def painted(self, value: float) -> None:
        """The page reports the plots of publish ``-value`` painted: that publish's view is
        sent now, if it is still the latest (a newer publish waits for its own report). The
        first report turns the wait on; a page that never reports (a protocol client, an
        older page script) gets each view with its plots."""
        k = -int(value)
        if k <= 0:  # the server's own number (viser calls back on the server's writes too)
            return
        with self.lock:
            self._acks = True
            if k != self._token or not self._view_due or self.held_back():
                return  # (held: the release submits the state once more)
            c = self._latest()
            if c is not None:
                self._send_view(c, False)

    def held_back(self) -> bool:
        """True while a slider is held on the software path: the caller's view (the scene,
        the address bar) waits, and the release submits the state once more."""
        with self.lock:
            self._waiting = self._waiting or (self._held and self.fast)
            return self._held and self.fast

    def hold(self, held: bool) -> bool:
        """The page reports a slider held (True) or let go. True when it was let go with a
        view held back: the caller submits the state once more, so that the view sent is the
        latest result's whichever of the release and the slider's last value the server
        reads first (a stale result is never published, :class:`app.runner.LatestWins`)."""
        with self.lock:
            self._held = held
            waiting, self._waiting = self._waiting, False
        if not held and waiting:
            with self._scene_lock:  # the poses go with the address bar: one frame, not two
                self._scene_next = 0.0
        return not held and waiting

    def publish_scene(self, c: Computed, first: bool) -> None:
        """A new result's scene: new meshes at once; new poses and labels paced like the
        instant's on the software path (each is a frame, and a drag's results otherwise queue
        more frames than a software renderer can draw)."""
        if c.geometry is not self._geom_shown:
            self.view.build(c.geometry, _labels(c.state))
            self._geom_shown = c.geometry
            first = True
        if first:
            self._show_scene(c)
        else:
            self._request_scene()
        if first and self.view.visible:  # (the arm mode frames its own scene)
            self.frame()

    def frame(self) -> None:
        """Aim the camera at the module pair on screen."""
        c = self._latest()
        if c is not None:
            self.page.frame(self.framed(c))

    def framed(self, c: Computed) -> Bounds:
        """What the camera frames of a result: the module pair upright and as bent as it gets."""
        return bounds(c.geometry, self.view.offset, framing_poses(c.geometry, c.comparison))

    def plot_all(self, c: Computed) -> None:
        """The plots at the current instant (pin names escaped: plotly renders tags in a trace
        name)."""
        pins = tuple((plain(n), cmp) for n, cmp in c.named_pins)
        self._plot("hysteresis", plots.hysteresis_traces(c.comparison, self.index, pins=pins,
                                                         dark=self.dark)
                   + self.studies.extra_traces(c))
        self._plot("time", plots.force_time_traces(c.comparison, self.index, dark=self.dark))
        if c.antagonism is not None:
            self._plot("antagonistic", plots.antagonistic_traces(c.antagonism))

    def _plot(self, kind: str, traces: list[dict[str, Any]]) -> None:
        # viser's GuiPlotlyHandle.figure setter validates a go.Figure and serialises it (tens
        # of ms); the JSON it sends is the handle's ``_plotly_json_str`` prop, which we set
        # directly. tests/test_viser_internals.py fails if a viser upgrade renames it.
        self.figures[kind] = plots.figure_dict(kind, traces, dark=self.dark)
        self.results.plot(kind)._plotly_json_str = theme.figure_json(self.figures[kind],
                                                                     self.dark)

    # --- the instant on screen ---------------------------------------------------------------
    def show(self, force_markers: bool = True) -> None:
        """The current instant: the 3D poses (paced on the fast path) and the plot markers."""
        c = self._latest()
        if c is None:
            return
        self._request_scene()
        now = time.monotonic()
        if force_markers and (not self.animator.playing
                              or now - self._last_marker >= MARKER_PERIOD):
            self._last_marker = now
            with self.lock, self._atomic():
                self.plot_all(c)
            self._flush()

    def _request_scene(self) -> None:
        """Send the poses now, or, on the software path, at most every SCENE_PERIOD_FAST; the
        last request always arrives (a held slider's, when it is let go)."""
        if self.held_back():
            return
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
            with self.lock, self._atomic():  # the latest result read under the publish's lock
                c = self._latest()
                if c is not None:
                    self._show_scene(c)

    def _deferred_scene(self) -> None:
        with self._scene_lock:
            self._scene_deferred = False
        if not self._closed.is_set():
            self._request_scene()

    def _show_scene(self, c: Computed) -> None:
        with self.lock:
            self.view.set_labels(_labels(c.state))  # sends only a label that changed
            self.view.show_at(c.geometry, c.comparison, self.index, c.state.design)

    # --- playback ----------------------------------------------------------------------------
    def samples(self) -> int:
        """Samples per run of the result on screen (0: none yet)."""
        c = self._latest()
        return 0 if c is None else int(c.comparison.jammed.t.size)

    def advance(self, step: int) -> None:
        """Move the instant ``step`` samples on (wrapping at the end of the run)."""
        n = self.samples()
        if n == 0:
            return
        self.index = (self.index + step) % n
        with self.controls.quiet():
            self.w.time.value = self.index
        self.show()

    def scrub(self, value: Any) -> None:
        if self.controls.writing or self._latest() is None:
            return
        self.index = int(min(max(int(value), 0), self.samples() - 1))
        self.show()

    def toggle_play(self) -> None:
        self.animator.play(not self.animator.playing)
        self.w.play.label = "Pause" if self.animator.playing else "Play"

    def set_speed(self, speed: float) -> None:
        self.animator.speed = speed

    # --- view preferences --------------------------------------------------------------------
    def set_theme(self, *, dark: bool) -> None:
        self.dark = dark
        self.page.set_dark(dark)
        self.view.configure(fast=self.fast, dark=dark)
        with self.controls.quiet():
            self.w.dark.value = dark
        c = self._latest()
        if c is not None:
            with self.lock:
                self.plot_all(c)

    def set_render(self, *, fast: bool) -> bool:
        """Switch the render detail; True if it changed (the meshes must be rebuilt)."""
        if self.fast == fast:
            return False
        self.fast = fast
        self.view.configure(fast=fast, dark=self.dark)
        self.page.call("render", fast)  # a software renderer's page draws the 3D finer, or not
        with self.controls.quiet():
            self.w.quality.value = not fast
        return True

    def close(self) -> None:
        self._closed.set()
        self.animator.close()
