"""A tab's scenario as a link, and its undo/redo history (the arm mode's edits too).

The page's address carries the scenario (``Scenario.to_query``: the preset, the reading and
what differs from it, in ``--set`` units), so a link reopens exactly that state and a reload
restores it; in arm mode it carries the arm's keys too (``arm=3&jam=1``,
:mod:`app.arm_model`), which :func:`parse_shared` keeps apart. "Copy link" adds the pins
(``pin.A=<A's own query>``), the pinned arms (``armpin.A=<that arm's query>``), both escaped
once more (:mod:`app.nesting`: viser's client unescapes the address once on load), and the
camera (``camera=px,py,pz,lx,ly,lz``), up to :data:`MAX_LINK_CHARS`. The token is never part of it.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol
from urllib.parse import parse_qsl, urlencode

from scalejam_core.paramfile import MAX_PINS, Pin
from scalejam_core.scenario import Scenario

from .arm_model import ArmState, is_arm_key
from .nesting import nest, unnest

__all__ = ["CAMERA_KEY", "HISTORY_LIMIT", "MAX_LINK_CHARS", "PIN_PREFIX", "VIEWER_KEYS",
           "ArmEntry", "ArmLink", "Camera", "History", "Shared", "camera_of", "copy_link",
           "link_for", "parse_shared", "scenario_query", "shared_query"]

HISTORY_LIMIT = 200  # undo steps kept per tab
# Query keys viser's client reads for itself (client/src: App.tsx, DevSettingsStore.ts,
# SearchParamsUtils.ts): not part of a scenario, so not reported as unknown parameters.
VIEWER_KEYS = frozenset({
    "websocket", "playbackPath", "darkMode", "showStats", "fixedDpr", "logCamera",
    "dummyWindowDimensions", "dummyWindowTitle", "initialCameraPosition", "initialCameraLookAt",
    "initialCameraUp", "initialCameraFov", "initialCameraNear", "initialCameraFar",
})


def scenario_query(query: str) -> str:
    """A page's query without viser's own keys."""
    pairs = parse_qsl(query.lstrip("?"), keep_blank_values=True)
    return urlencode([(k, v) for k, v in pairs if k not in VIEWER_KEYS])


PIN_PREFIX = "pin."  # pin.<name>=<the pin's own scenario query>
CAMERA_KEY = "camera"  # camera=px,py,pz,lx,ly,lz: position and look-at point [m]
# A link longer than this may be cut by mail clients, chat tools and older servers (2,000 is
# the long-standing safe length for a URL); a longer one is not offered.
MAX_LINK_CHARS = 2000
Camera = tuple[tuple[float, float, float], tuple[float, float, float]]


@dataclass(frozen=True)
class Shared:
    """What a link carries besides the scenario."""

    query: str  # the scenario's own query (``Scenario.from_query`` reads it)
    pins: tuple[Pin, ...] = ()
    camera: Camera | None = None
    errors: tuple[str, ...] = ()  # pins or a camera the link could not give
    arm: str = ""  # the arm mode's keys (``arm=3&jam=1``), for :meth:`ArmLink.open`


class ArmLink(Protocol):
    """A tab's arm mode, as a link opens it (:class:`app.arm_view.ArmView`)."""

    def open(self, query: str, stored_pins: str | None = None) -> list[str]: ...


def shared_query(scenario: Scenario, pins: tuple[Pin, ...] = (),
                 camera: Camera | None = None, arm: str = "", arm_pins: str = "") -> str:
    """The query of a link that reopens the scenario, its pins, the camera, the arm (``arm``:
    its keys, "" outside arm mode) and the pinned arms (``arm_pins``: ``armpin.A=...``)."""
    items = parse_qsl(scenario.to_query(), keep_blank_values=True)
    items += parse_qsl(arm, keep_blank_values=True)
    items += [nest(PIN_PREFIX, p.name, p.scenario.to_query()) for p in pins]
    items += parse_qsl(arm_pins, keep_blank_values=True)
    if camera is not None:
        items.append((CAMERA_KEY, ",".join(f"{v:.5g}" for v in (*camera[0], *camera[1]))))
    return urlencode(items)


def camera_of(position: Sequence[float], look_at: Sequence[float]) -> Camera:
    p, q = [float(x) for x in position], [float(x) for x in look_at]
    return (p[0], p[1], p[2]), (q[0], q[1], q[2])


def _camera(text: str) -> Camera:
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 6 or not all(math.isfinite(x) and abs(x) < 1e3 for x in v):
        raise ValueError(f"camera = {text[:60]!r} must be six finite numbers "
                         "(px,py,pz,lx,ly,lz in m)")
    return camera_of(v[:3], v[3:])


def parse_shared(query: str, default_preset: str = "tension") -> Shared:
    """Split a page's query (viser's own keys already dropped) into the scenario's query, the
    pins and the camera; a pin or camera that cannot be read is an error, never a crash."""
    kept: list[tuple[str, str]] = []
    arm: list[tuple[str, str]] = []
    pins: list[Pin] = []
    errors: list[str] = []
    camera: Camera | None = None
    for k, v in parse_qsl(query.lstrip("?"), keep_blank_values=True):
        if k.startswith(PIN_PREFIX):
            if len(pins) >= MAX_PINS:
                errors.append(f"pin {k[len(PIN_PREFIX):]!r}: at most {MAX_PINS} pins")
                continue
            name, pin_query = unnest(k[len(PIN_PREFIX):], v)
            s, bad = Scenario.from_query(pin_query, default_preset=default_preset)
            try:
                pins.append(Pin(name, s))
            except ValueError as e:
                errors.append(str(e))
                continue
            errors += [f"pin {name}: {b}" for b in bad]
        elif is_arm_key(k):
            arm.append((k, v))
        elif k == CAMERA_KEY:
            try:
                camera = _camera(v)
            except ValueError as e:
                errors.append(str(e))
        else:
            kept.append((k, v))
    return Shared(urlencode(kept), tuple(pins), camera, tuple(errors), urlencode(arm))


def link_for(origin: str, query: str) -> str:
    """The shareable URL of a scenario's query (``Scenario.to_query``) on an explorer at
    ``origin`` (scheme://host:port)."""
    return f"{origin.rstrip('/')}/?{query}"


ArmEntry = ArmState | None  # the arm mode in a history step: its state, None when off


@dataclass
class History:
    """States the user went through: undo walks back, redo forward, a new change forks. A
    step is the scenario and the arm mode (``arm``: :class:`~app.arm_model.ArmState`, None
    when off); an edit changes one of them (:meth:`push`, :meth:`push_arm`)."""

    present: Scenario
    arm: ArmEntry = None
    _past: list[tuple[Scenario, ArmEntry]] = field(default_factory=list)
    _future: list[tuple[Scenario, ArmEntry]] = field(default_factory=list)
    limit: int = HISTORY_LIMIT
    # the arm's edits push from their own callbacks: each step is one locked list operation
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def push(self, scenario: Scenario) -> None:
        """A new scenario the user made (equal states are not steps)."""
        self._step(scenario, self.arm)

    def push_arm(self, arm: ArmEntry) -> None:
        """A new arm the user made (arm mode on or off, or an edit of the arm)."""
        self._step(self.present, arm)

    def _step(self, scenario: Scenario, arm: ArmEntry) -> None:
        with self._lock:
            if (scenario, arm) == (self.present, self.arm):
                return
            self._past.append((self.present, self.arm))
            del self._past[: max(0, len(self._past) - self.limit)]
            self._future.clear()
            self.present, self.arm = scenario, arm

    def undo(self) -> Scenario | None:
        """Back one step: the scenario then (see :attr:`arm` for the arm), None at the start."""
        return self._walk(self._past, self._future)

    def redo(self) -> Scenario | None:
        return self._walk(self._future, self._past)

    def _walk(self, source: list[tuple[Scenario, ArmEntry]],
              sink: list[tuple[Scenario, ArmEntry]]) -> Scenario | None:
        with self._lock:
            if not source:
                return None
            sink.append((self.present, self.arm))
            self.present, self.arm = source.pop()
            return self.present

    @property
    def can_undo(self) -> bool:
        return bool(self._past)

    @property
    def can_redo(self) -> bool:
        return bool(self._future)


def copy_link(origin: str, state: Scenario, pins: tuple[Pin, ...],
              camera: Camera | None, arm: str = "", arm_pins: str = "") -> tuple[str, bool]:
    """What "Copy link" copies: the scenario, the pins, the camera, the arm's keys and the
    pinned arms (and True), or the scenario and the arm alone (and False) when that link
    would be longer than :data:`MAX_LINK_CHARS`."""
    link = link_for(origin, shared_query(state, pins, camera, arm, arm_pins))
    if len(link) <= MAX_LINK_CHARS:
        return link, True
    return link_for(origin, shared_query(state, arm=arm)), False
