"""A tab's start: its link, renderer, theme and stored pins, asked of the page once.

The first result waits up to ``HELLO_FIRST_WAIT`` for the answer; a slow tab sees the preset
meanwhile (its address bar untouched), then its link's state whenever the answer arrives: no
deadline decides. A link is checked like any edit (refused parts are named, the preset's
values stand for them); its pins win over the tab's stored ones, its camera is the view.
"""

from __future__ import annotations

import threading
from typing import Any, Protocol

from scalejam_core.paramfile import Pin
from scalejam_core.paramfile import loads as load_parameter_file
from scalejam_core.scenario import Scenario

from . import plots
from .arm_view import STORAGE_ARM_PINS
from .compute import MapSpec, Request, check_budget, compute
from .links import ArmLink, parse_shared, scenario_query
from .page import Hello, Page

__all__ = ["HELLO_FIRST_WAIT", "STORAGE_PINS", "StartHost", "greet", "start", "warm_up"]

HELLO_FIRST_WAIT = 2.0  # [s] the first result waits this long for the tab's link
STORAGE_PINS = "scalejam.pins."  # + the tab's id: pins survive a reload of that tab


class StartHost(Protocol):
    """What a tab's start needs of the tab."""

    page: Page
    tab: str
    origin: str
    max_samples: int
    arm: ArmLink

    @property
    def state(self) -> Scenario: ...

    @property
    def fast(self) -> bool: ...

    @property
    def closed(self) -> bool: ...

    def set_render(self, *, fast: bool) -> None: ...

    def set_theme(self, *, dark: bool) -> None: ...

    def submit(self) -> None: ...

    def preview(self) -> None: ...

    def fit_layout(self, width: int) -> None: ...

    def restart(self, state: Scenario, pins: list[Pin]) -> None: ...


def warm_up(preset: str, geometry: Any) -> None:
    """What a server's first tab would otherwise wait for, done when the server starts (run in
    a thread of its own): the compiled kernels loaded from numba's cache (the series kernel,
    and the parallel one the design map runs on), the preset's meshes on both render paths, in
    the server's shared ``geometry`` cache (:class:`app.scene.GeometryCache`), and the plots'
    first, empty figures."""
    for kind in plots.TITLES:
        plots.empty_figure(kind)
    state = Scenario.from_preset(preset)
    for fast in (True, False):
        compute(Request(state, fast_mesh=fast), geometry=geometry)
    compute(Request(state, fast_mesh=True, map_spec=MapSpec("alpha", "f_t",
                                                             "jammed_peak_force_N", n=3)),
            geometry=geometry)


def start(host: StartHost) -> None:
    """Ask the page, then greet (run in a thread of its own)."""
    got: list[Hello | None] = []
    done = threading.Event()

    def ask() -> None:
        try:
            got.append(host.page.hello())
        finally:
            done.set()

    threading.Thread(target=ask, name="scalejam-hello-wait", daemon=True).start()
    previewed = not done.wait(HELLO_FIRST_WAIT)
    if previewed:
        host.preview()  # a slow tab: the preset meanwhile
        done.wait()  # the page returns when the tab answers or leaves
    if got and got[0] is not None:
        greet(host, got[0])
    elif not previewed and not host.closed:  # no report (a browser refusing localStorage):
        host.preview()  # the preset, in the default layout


def _link_state(host: StartHost, query: str, link_errors: list[str]) -> Scenario:
    state, errors = Scenario.from_query(query, default_preset=host.state.preset)
    errors = [*errors, *link_errors]
    try:  # a link may not hand a tab more than this server's per-run budget
        check_budget(state, host.max_samples)
    except ValueError as e:
        errors, state = [*errors, str(e)], host.state
    if errors:
        host.page.notify("Some of the link was refused", "; ".join(errors[:5])
                         + ("; ..." if len(errors) > 5 else "")
                         + ". The preset's values stand for those.", "warning")
    return state


def _stored(host: StartHost, reported: str | None, key: str) -> str | None:
    """What the tab stores under ``key`` (+ its id): as its report carried it, else read from
    the tab (one more round trip, behind everything sent meanwhile)."""
    if reported is not None:
        return reported
    return host.page.load(key + host.tab) if host.tab else None


def greet(host: StartHost, hello: Hello) -> None:
    """Apply a page's answer: renderer, theme, the tab's stored pins and its link's state."""
    if host.closed:  # the tab left while it was being asked
        return
    host.tab = hello.tab
    host.origin = hello.origin
    if hello.software and not host.fast:
        host.set_render(fast=True)
        host.page.notify("Software rendering", f"No GPU found ({hello.renderer or 'unknown'}): "
                         "the explorer uses its fast path (no environment map or shadows, "
                         "coarser meshes, simpler shading, the 3D at a lower resolution). "
                         "'High-quality rendering' under View turns it back on.", "info")
    if hello.dark:
        host.set_theme(dark=True)
    host.fit_layout(hello.width)
    pins: list[Pin] = []
    stored = _stored(host, hello.pins, STORAGE_PINS)
    if stored:
        try:
            pins = list(load_parameter_file(stored).pins)
        except ValueError:
            pins = []
    link = parse_shared(scenario_query(hello.query), host.state.preset)
    errors = list(link.errors)
    linked: list[Pin] = []
    for pin in link.pins:  # a link's pin may not hand a tab more than the per-run budget either
        try:
            check_budget(pin.scenario, host.max_samples)
            linked.append(pin)
        except ValueError as e:
            errors.append(f"pin {pin.name}: {e}")
    pins = linked or pins  # a link's pins win over the tab's stored ones
    if link.camera is not None:
        host.page.aim(link.camera)
    # before the restart: its first address has the arm
    errors += host.arm.open(link.arm, _stored(host, hello.arm_pins, STORAGE_ARM_PINS))
    state = _link_state(host, link.query, errors) if link.query or errors else host.state
    host.restart(state, pins)
