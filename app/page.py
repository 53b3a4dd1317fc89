"""The page a session draws on: one browser tab, every tab at once (presenter mode), or a test.

A session never talks to viser's client API directly; it asks its :class:`Page` to notify,
hand over a file, run the page script's functions, read what the tab reported, move the camera
or change the theme. :class:`TabPage` is one viser client; :class:`SharedPage` is the server
(every viewer); :class:`RecordingPage` keeps everything in lists for tests.
"""

from __future__ import annotations

import json
import secrets
import threading
import time
from collections.abc import Iterable
from concurrent.futures import Future
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from typing import Any, Literal, Protocol
from urllib.parse import urlsplit

import numpy as np
import viser
import viser._messages as vm

from .links import Camera
from .scene import Bounds, frame_camera

__all__ = ["REPORT_IDS", "Hello", "Page", "RecordingPage", "SharedPage", "TabPage", "call_on",
           "page_ids", "page_script"]

Kind = Literal["error", "warning", "info", "success"]
_COLORS: dict[Kind, Literal["red", "yellow", "blue", "green"]] = {
    "error": "red", "warning": "yellow", "info": "blue", "success": "green"}
# [s] between polls of a tab's report; a poll that finds nothing asks again, until the tab
# answers or leaves: a busy tab's report is late, never lost (nothing here is a deadline)
HELLO_POLL = 5.0
# [s] before reading again a report the tab answered as not written (its page script has not
# run the question: a protocol client runs none): without it the read spun at ~700 round
# trips a second for the tab's whole life
HELLO_REREAD = 0.25
# The keys of :meth:`Session.ids` naming hidden numbers the page script itself writes to (its
# window's width, a held slider, a publish's plots painted, its first plot drawn):
# app.security.gui lets these take values though hidden.
REPORT_IDS = ("width", "held", "painted", "ready")
MAX_REPORTED_PINS = 200_000  # [chars] of stored pins a tab's report may carry


@cache
def page_script() -> str:
    """The explorer's page script (``app/web/explorer.js``)."""
    return resources.files(__package__).joinpath("web/explorer.js").read_text(encoding="utf-8")


def _uuid(handle: Any) -> str:
    impl = getattr(handle, "_impl", None)
    return str(getattr(impl, "uuid", "")) if impl is not None else ""


def page_ids(widgets: Iterable[Any], *, undo: Any, redo: Any, map_cell: Any, held: Any,
             painted: Any) -> dict[str, Any]:
    """The ids the page script finds widgets by (``scalejam.ids``): every box a value is
    typed into (a slider's box is "number", a text box "text"), Undo, Redo, the design
    map's "go to cell" box, and the hidden numbers it reports a held slider and a publish's
    plots painted to (app.display). Never label text: renaming a label breaks nothing."""
    boxes: dict[str, str] = {}
    for h in widgets:
        kind = ("number" if isinstance(h, viser.GuiSliderHandle | viser.GuiNumberHandle)
                else "text" if isinstance(h, viser.GuiTextHandle) else "")
        if kind and _uuid(h) and h is not held and h is not painted:
            boxes[_uuid(h)] = kind
    return {"boxes": boxes, "undo": _uuid(undo), "redo": _uuid(redo), "mapCell": _uuid(map_cell),
            "held": _uuid(held), "painted": _uuid(painted)}


@dataclass(frozen=True)
class Hello:
    """What a tab reports when it opens."""

    query: str = ""  # the page's ?query, which may carry a scenario link
    origin: str = ""  # scheme://host:port the tab sees (for the shareable link)
    tab: str = ""  # a per-tab id that survives reloads (sessionStorage)
    renderer: str = ""  # the WebGL renderer's name
    software: bool = False  # a software rasteriser (SwiftShader, llvmpipe): use the fast path
    dark: bool = False  # the browser prefers a dark theme
    width: int = 0  # the window's width [CSS px] (0: not reported)
    # the tab's stored pins, read with the report ("": none stored; None: not reported, then
    # the session reads them itself, one more round trip behind everything sent meanwhile)
    pins: str | None = None
    arm_pins: str | None = None  # the tab's stored pinned arms, the same way

    @classmethod
    def parse(cls, text: str | None) -> Hello:
        try:
            d = json.loads(text) if text else {}
        except ValueError:
            d = {}
        if not isinstance(d, dict):
            d = {}
        r = d["renderer"] if isinstance(d.get("renderer"), dict) else {}
        as_str = lambda v: v[:2000] if isinstance(v, str) else ""  # noqa: E731
        return cls(query=as_str(d.get("query")), origin=_origin(as_str(d.get("origin"))),
                   tab=as_str(d.get("tab"))[:64],
                   renderer=as_str(r.get("name"))[:200], software=r.get("software") is True,
                   dark=d.get("dark") is True,
                   width=w if isinstance(w := d.get("width"), int) and 0 < w < 100_000 else 0,
                   pins=_stored(d), arm_pins=_stored(d, "armPins"))


def _stored(d: dict[str, Any], key: str = "pins") -> str | None:
    """The report's stored pins (or pinned arms): the text, "" when the tab has none, None when
    not reported (an older page script, or a text too long to trust here: the session reads it
    then)."""
    if key not in d:
        return None
    v = d[key]
    if v is None:
        return ""
    return v if isinstance(v, str) and len(v) <= MAX_REPORTED_PINS else None


def _origin(text: str) -> str:
    """``scheme://host[:port]`` when ``text`` is exactly an http(s) origin, else ""."""
    try:
        u = urlsplit(text)
    except ValueError:
        return ""
    if u.scheme not in ("http", "https") or not u.netloc or u.path not in ("", "/") or (
            u.query or u.fragment or "@" in u.netloc):
        return ""
    return f"{u.scheme}://{u.netloc}"


class Page(Protocol):
    def notify(self, title: str, body: str, kind: Kind = "error",
               client: Any = None) -> None: ...
    def download(self, name: str, data: bytes, client: Any = None) -> None: ...
    def call(self, function: str, *args: Any) -> None: ...
    def hello(self) -> Hello | None: ...
    def store(self, key: str, value: str) -> None: ...
    def load(self, key: str) -> str | None: ...
    def frame(self, b: Bounds) -> None: ...
    def aim(self, camera: Camera) -> None: ...
    def set_dark(self, dark: bool) -> None: ...


def _js_call(function: str, args: tuple[Any, ...]) -> str:
    """``window.scalejam.<function>(<args as JSON>)``: arguments are data, never code."""
    if not function.isidentifier():
        raise ValueError(f"function = {function!r} is not a name")
    params = ", ".join(json.dumps(a, allow_nan=False) for a in args)
    return f"window.scalejam && window.scalejam.{function}({params});"


def call_on(client: viser.ClientHandle, function: str, *args: Any) -> None:
    """Run the page script's ``function`` in one viewer's tab (in its own ordered stream)."""
    _run_on(client, _js_call(function, args))


def _run_on(client: viser.ClientHandle, source: str) -> None:
    # viser's own channel for plotly.js; tests/test_viser_internals.py checks it exists
    client.gui._websock_interface.queue_message(vm.RunJavascriptMessage(source=source))


def _theme(gui: Any, dark: bool) -> None:
    gui.configure_theme(show_share_button=False, control_width="large", dark_mode=dark,
                        show_logo=False)


def _aim(client: Any, position: tuple[float, float, float],
         look_at: tuple[float, float, float]) -> None:
    cam = client.camera
    with client.atomic():
        cam.up_direction = (0.0, 0.0, 1.0)
        cam.position = position
        cam.look_at = look_at


# Page calls whose latest one is all a viewer needs: viser keeps every server-wide script for
# new viewers unless its redundancy key repeats (tests/test_viser_internals.py checks the key).
LATEST_ONLY = frozenset({"setQuery", "setTitle", "showTab"})
# Presenter mode leaves these to each viewer's page: the 3D's resolution on a software renderer
# follows that viewer's own detail, which is always the coarse one (app.viewers), never the
# shared session's (its "High-quality rendering" on had a software viewer draw the coarse
# meshes at its full pixel ratio).
PER_VIEWER = frozenset({"render"})

@dataclass
class TabPage:
    """One browser tab (a viser client).

    The tab is asked for its report (:meth:`hello`) as soon as the page script is sent: the
    tab answers in the order it was sent things, so a question asked after the session's
    widgets and plotly.js (4.8 MB the tab evaluates first) waits seconds for them.
    """

    client: viser.ClientHandle
    _bounds: Bounds | None = None
    _aimed: tuple[Any, float] | None = None  # the position we set, and for which aspect
    _fixed: Camera | None = None  # a link's camera: kept instead of the framing
    _watching: bool = False
    _early: Future[Hello | None] | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self._run(page_script())
        nonce = self._ask()
        self._early = Future()
        threading.Thread(target=self._read_early, args=(nonce, self._early),
                         name="scalejam-hello-read", daemon=True).start()

    def _run(self, source: str) -> None:
        _run_on(self.client, source)

    def notify(self, title: str, body: str, kind: Kind = "error", client: Any = None) -> None:
        self.client.add_notification(title, body, color=_COLORS[kind],
                                     auto_close_seconds=10.0 if kind == "error" else 6.0)

    def download(self, name: str, data: bytes, client: Any = None) -> None:
        self.client.send_file_download(name, data, save_immediately=True)

    def call(self, function: str, *args: Any) -> None:
        self._run(_js_call(function, args))

    def hello(self) -> Hello | None:
        """The tab's report, however late; None if the tab left (or cannot store it). The
        first call returns the answer to the question asked when the page opened."""
        early, self._early = getattr(self, "_early", None), None
        if early is not None:
            return early.result()
        return self._read(self._ask())

    def _ask(self) -> str:
        nonce = secrets.token_hex(8)
        self.call("hello", nonce)
        return nonce

    def _read_early(self, nonce: str, into: Future[Hello | None]) -> None:
        try:
            into.set_result(self._read(nonce))
        except BaseException as e:  # handed to the caller of hello()
            into.set_exception(e)

    def _read(self, nonce: str) -> Hello | None:
        """The page script writes the report when it runs the ``hello`` call; viser answers the
        read that follows it in the same ordered stream, so an empty answer means the script
        has not run yet: ask again."""
        key = f"scalejam.hello.{nonce}"
        storage = self.client.local_storage
        while True:
            try:
                text = storage.get_item(key, timeout=HELLO_POLL)
            except TimeoutError:  # no answer yet (a busy tab): keep asking
                continue
            except RuntimeError:  # the tab left, or its browser refuses localStorage
                return None
            if text is not None:
                storage.remove_item(key)
                return Hello.parse(text)
            time.sleep(HELLO_REREAD)

    def store(self, key: str, value: str) -> None:
        self.client.local_storage.set_item(key, value)

    def load(self, key: str) -> str | None:
        try:  # no deadline: viser raises when the tab leaves
            return self.client.local_storage.get_item(key)
        except RuntimeError:
            return None

    def frame(self, b: Bounds) -> None:
        """Point this tab's camera at the bounds, for its own canvas shape.

        The tab reports its canvas with its camera messages: until the first arrives, and
        whenever the canvas changes shape (the panels dock, the window is resized) while
        the camera is still where we put it, the camera is aimed again. Once the user moves
        the camera, it is theirs.
        """
        self._bounds = b
        cam = self.client.camera
        if not self._watching:
            self._watching = True
            cam.on_update(self._camera_moved)
        if cam._state.update_timestamp != 0.0:  # the canvas is known
            self._aim(cam)

    def aim(self, camera: Camera) -> None:
        """Put the camera where a link says (from now on instead of the framing)."""
        self._fixed = camera
        if self.client.camera._state.update_timestamp != 0.0:
            _aim(self.client, *camera)

    def _aim(self, cam: Any) -> None:
        if self._fixed is not None:
            self._aimed = (np.asarray(self._fixed[0], dtype=float), cam.aspect)
            _aim(self.client, *self._fixed)
            return
        if self._bounds is None:
            return
        pos, look = frame_camera(self._bounds, cam.aspect, cam.fov)
        self._aimed = (np.asarray(pos, dtype=float), cam.aspect)
        _aim(self.client, pos, look)

    def _camera_moved(self, cam: Any) -> None:
        if self._aimed is None:
            self._aim(cam)
            return
        pos, aspect = self._aimed
        untouched = np.allclose(np.asarray(cam.position, dtype=float), pos, atol=1e-6)
        if untouched and abs(cam.aspect - aspect) > 0.02 * aspect:
            self._aim(cam)

    def set_dark(self, dark: bool) -> None:
        _theme(self.client.gui, dark)


@dataclass
class SharedPage:
    """Every tab at once: presenter mode (``serve --shared``)."""

    server: viser.ViserServer

    def __post_init__(self) -> None:
        self._run(page_script())

    def _run(self, source: str) -> None:
        self.server.gui._websock_interface.queue_message(vm.RunJavascriptMessage(source=source))

    def notify(self, title: str, body: str, kind: Kind = "error", client: Any = None) -> None:
        targets = [client] if client is not None else list(self.server.get_clients().values())
        for c in targets:
            c.add_notification(title, body, color=_COLORS[kind], auto_close_seconds=8.0)

    def download(self, name: str, data: bytes, client: Any = None) -> None:
        if client is not None:
            client.send_file_download(name, data, save_immediately=True)

    def call(self, function: str, *args: Any) -> None:
        if function in PER_VIEWER:
            return
        message = vm.RunJavascriptMessage(source=_js_call(function, args))
        if function in LATEST_ONLY:  # a new viewer replays the latest one, not every one
            key = f"scalejam.{function}"
            message.redundancy_key = lambda: key  # type: ignore[method-assign]
        self.server.gui._websock_interface.queue_message(message)

    def hello(self) -> Hello:
        return Hello()  # one state for everyone: no tab's link or renderer decides it

    def store(self, key: str, value: str) -> None:
        """Presenter mode keeps no per-tab state."""

    def load(self, key: str) -> str | None:
        return None

    def frame(self, b: Bounds) -> None:
        pos, look = frame_camera(b, 1.0, 1.0)  # new viewers: a safe, square-ish framing
        cam = self.server.initial_camera
        cam.position, cam.look_at, cam.up = pos, look, (0.0, 0.0, 1.0)
        for c in self.server.get_clients().values():
            if c.camera._state.update_timestamp != 0.0:  # a viewer whose canvas is known
                _aim(c, *frame_camera(b, c.camera.aspect, c.camera.fov))

    def aim(self, camera: Camera) -> None:
        """Presenter mode: the presenter's view is the shared one, not a link's."""

    def set_dark(self, dark: bool) -> None:
        _theme(self.server.gui, dark)


@dataclass
class RecordingPage:
    """A page for tests: every notification, file and call is kept."""

    hello_reply: Hello = field(default_factory=Hello)
    notes: list[tuple[str, str, str]] = field(default_factory=list)
    files: dict[str, bytes] = field(default_factory=dict)
    calls: list[tuple[str, tuple[Any, ...]]] = field(default_factory=list)
    storage: dict[str, str] = field(default_factory=dict)
    cameras: list[tuple[tuple[float, ...], tuple[float, ...]]] = field(default_factory=list)
    dark: bool = False

    def notify(self, title: str, body: str, kind: Kind = "error", client: Any = None) -> None:
        self.notes.append((kind, title, body))

    def download(self, name: str, data: bytes, client: Any = None) -> None:
        self.files[name] = data

    def call(self, function: str, *args: Any) -> None:
        _js_call(function, args)  # the same checks as a real page
        self.calls.append((function, args))

    def hello(self) -> Hello:
        return self.hello_reply

    def store(self, key: str, value: str) -> None:
        self.storage[key] = value

    def load(self, key: str) -> str | None:
        return self.storage.get(key)

    def frame(self, b: Bounds) -> None:
        self.cameras.append(frame_camera(b, 1.6, 1.0))

    def aim(self, camera: Camera) -> None:
        self.cameras.append(camera)

    def set_dark(self, dark: bool) -> None:
        self.dark = dark
