"""The explorer server: viser, one session per browser tab (or one shared in presenter mode).

It binds to 127.0.0.1 unless told otherwise, reports the URL it really serves (viser moves to
the next free port without saying so) and never opens viser's public share tunnel. What a
browser, a link or a client may do is decided in :mod:`app.security`, installed here.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import gc
import io
import os
import secrets
import threading
from typing import Any

import viser

from . import headless, wakeup
from .limits import DEFAULT_MAX_SAMPLES, DEFAULT_MAX_SESSIONS, DEFAULT_TAB_BUDGET
from .page import REPORT_IDS, Hello, SharedPage, TabPage
from .presenter import Presenter
from .scene import GeometryCache
from .security import StudySlots, TabWork, gate_of, install
from .security.gui import guard_gui
from .security.http import PING_INTERVAL, PING_TIMEOUT, STALL_SECONDS, TOKEN_PATH, AccessPolicy
from .session import Session
from .startup import warm_up
from .viewers import ViewerScenes

__all__ = ["DEFAULT_MAX_SAMPLES", "Explorer"]

RELEASE_DELAY = 1.0  # [s] after the last disconnect before freed memory is given back


def _libc() -> Any:
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return libc if hasattr(libc, "malloc_trim") and hasattr(libc, "mallopt") else None
    except OSError:  # not glibc: nothing to do
        return None


_LIBC = _libc()
_M_ARENA_MAX = -8  # glibc mallopt parameter
ARENAS = 2  # malloc arenas: one per core; glibc's default is 8 per core


def limit_malloc_arenas() -> None:
    """Fewer glibc arenas for a server with many short-lived threads (call before they start):
    with the default, memory freed by one thread's arena is not reused by the others."""
    if _LIBC is not None:
        _LIBC.mallopt(_M_ARENA_MAX, ARENAS)


def _release_freed_memory() -> None:
    """Give freed heap back to the OS after sessions end.

    Every new tab makes viser read and send plotly.js (3.6 MB) and the session's meshes; those
    large, short-lived buffers are freed, but glibc keeps the pages in its per-thread arenas, so
    without a trim the server's RSS climbs with every connect/disconnect (+365 MB over 1,000
    churn cycles, measured with benchmarks/soak_app.py). A session's objects refer to each other
    (callbacks hold the session), so a collection runs first.
    """
    gc.collect()
    if _LIBC is not None:
        _LIBC.malloc_trim(0)


def _software_viewer(client: viser.ClientHandle, hello: Hello) -> None:
    client.add_notification(
        "Software rendering", f"No GPU found ({hello.renderer or 'unknown'}): this viewer "
        "draws the shared scene with coarser meshes, without environment map or shadows. The "
        "other viewers are not changed.", color="blue", auto_close_seconds=6.0)


class Explorer:
    """A running explorer. ``port=0`` picks a free port; read it back from :attr:`port`."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, *, preset: str = "tension",
                 shared: bool = False, fast_render: bool = False, verbose: bool = False,
                 token: str | None = None, allowed_origins: tuple[str, ...] = (),
                 allow_share: bool = False, allowed_hosts: tuple[str, ...] = (),
                 max_sessions: int | None = DEFAULT_MAX_SESSIONS,
                 max_samples: int = DEFAULT_MAX_SAMPLES, tab_budget: int = DEFAULT_TAB_BUDGET,
                 stall_seconds: float = STALL_SECONDS,
                 ping_interval: float | None = PING_INTERVAL,
                 ping_timeout: float | None = PING_TIMEOUT) -> None:
        if max_sessions is not None and max_sessions < 1:
            raise ValueError(f"max_sessions = {max_sessions}: must be at least 1")
        if max_samples < 2:
            raise ValueError(f"max_samples = {max_samples}: must be at least 2")
        self.token = token
        self.max_samples = max_samples
        self.tab_budget = tab_budget
        self._lock = threading.Lock()
        self.sessions: dict[int, Session] = {}
        self._gone: set[int] = set()  # disconnected before their session was registered
        self._release_timer: threading.Timer | None = None
        # AccessPolicy checks the token (ValueError for an empty or non-URL-safe one)
        self.policy = AccessPolicy(token=token, allowed_origins=allowed_origins,
                                   bind_host=host, allowed_hosts=allowed_hosts,
                                   max_sessions=max_sessions, allow_share=allow_share,
                                   status=lambda: f"ok sessions={len(self.sessions)}",
                                   api=headless.api(max_samples, tab_budget),
                                   stall_seconds=stall_seconds, ping_interval=ping_interval,
                                   ping_timeout=ping_timeout)
        # viser 1.1.1 prints a boxed banner with its bare URL whatever `verbose` says; with a
        # token that URL answers 403, so unless asked for, the banner goes nowhere (the CLI
        # prints the URL that works).
        quiet = contextlib.nullcontext() if verbose else contextlib.redirect_stdout(io.StringIO())
        wakeup.install()  # before the server makes its message buffers (app/wakeup.py)
        with quiet:
            self.server, self.guard = install(self.policy, lambda: viser.ViserServer(
                host=host, port=port, label="scalejam", verbose=verbose))
        # viser's share tunnel relays the app through a public server: only when asked for.
        self.share_requests = 0
        if not allow_share:
            self.server.request_share_url = self._refuse_share  # type: ignore[method-assign]
        self.server.gui.configure_theme(show_share_button=False, control_width="large",
                                        dark_mode=False, show_logo=False)
        self.server.initial_camera.position = (0.0, -0.11, 0.055)
        self.server.initial_camera.look_at = (0.0, 0.0, 0.012)
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        self.host = host
        self.shared = shared
        self._preset, self._fast = preset, fast_render
        self.geometry = GeometryCache()  # one mesh cache for every session of this server
        threading.Thread(target=warm_up, args=(preset, self.geometry), name="scalejam-warm-up",
                         daemon=True).start()
        # studies (map, band) and fits of every tab share these: a core is always left for runs
        self.study_slots = StudySlots(max(1, (os.cpu_count() or 2) - 1))
        self.shared_session: Session | None = None
        self.presenter: Presenter | None = None
        self.viewers: ViewerScenes | None = None
        if shared:
            # one state for every viewer, each drawn at its own renderer's detail
            self.viewers = ViewerScenes(self.server, self.geometry, fast=fast_render,
                                        on_software=_software_viewer)
            self.shared_session = Session(
                self.server.gui, self.server.scene, self.server.atomic,
                SharedPage(self.server), flush=self.server.flush, preset=preset,
                fast_render=fast_render,
                max_samples=max_samples, budget=tab_budget, geometry=self.geometry,
                allowed=self._may_change, study_slots=TabWork(self.study_slots),
                view=self.viewers, arm_picture=self.viewers.arm)
            self.guard.free.update(self.shared_session.controls.slider_uuids())
            # every viewer's page reports a publish's plots painted (app.display): not a
            # control the presenter holds (a watcher's report refused was answered with a
            # "Controls locked" note and the number again, for ever)
            painted = self.shared_session.ids()["painted"]
            shared_controls = {h._impl.uuid for h in self.shared_session.widgets()
                               if hasattr(h, "_impl") and h._impl.uuid != painted}
            self.guard.reports.add(painted)
            self.presenter = Presenter(self.server, self.guard, shared_controls)
            # the scenes first: they send each viewer the page script the presenter calls
            for viewers in (self.viewers, self.presenter):
                self.server.on_client_connect(viewers.attach)
                self.server.on_client_disconnect(viewers.detach)
        else:
            self.server.on_client_connect(self._connect)
            self.server.on_client_disconnect(self._disconnect)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        """The page's URL; with a token it is in the path (``/t/<token>/``), which viser's
        client also uses for its websocket, so no cookie is needed."""
        host = "localhost" if self.host in ("0.0.0.0", "::") else self.host
        if ":" in host:
            host = f"[{host}]"
        path = f"{TOKEN_PATH}{self.token}/" if self.token else ""
        return f"http://{host}:{self.port}{path}"

    @staticmethod
    def new_token() -> str:
        return secrets.token_urlsafe(24)

    def _may_change(self, client: Any) -> bool:
        """Presenter mode: may this viewer change the shared state now (uploads included)?"""
        return self.presenter is None or self.presenter.may_change(client)

    def _refuse_share(self, *args: Any, **kwargs: Any) -> None:
        self.share_requests += 1

    def _connect(self, client: viser.ClientHandle) -> None:
        guard_gui(client.gui, self.guard)
        session = Session(
            client.gui, client.scene, client.atomic, TabPage(client), flush=client.flush,
            preset=self._preset,
            fast_render=self._fast, max_samples=self.max_samples, budget=self.tab_budget,
            geometry=self.geometry,
            study_slots=TabWork(self.study_slots, gate_of(self.server, client.client_id)),
            lazy=True)
        self.guard.free.update(session.controls.slider_uuids())
        ids = session.ids()  # hidden numbers the page reports to (app.page.REPORT_IDS)
        self.guard.reports.update(ids[k] for k in REPORT_IDS)
        with self._lock:
            gone = client.client_id in self._gone
            self._gone.discard(client.client_id)
            if not gone:
                self.sessions[client.client_id] = session
        if gone:  # the tab closed while its session was being built
            session.close()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
            if session is None:
                self._gone.add(client.client_id)
        if session is not None:
            self.guard.free.difference_update(session.controls.slider_uuids())
            ids = session.ids()
            self.guard.reports.difference_update(ids[k] for k in REPORT_IDS)
            session.close()
            self._release_soon()

    def _release_soon(self) -> None:
        """One collection and trim after a burst of disconnects, not one per session."""
        with self._lock:
            if self._release_timer is not None:
                return
            self._release_timer = threading.Timer(RELEASE_DELAY, self._release)
            self._release_timer.daemon = True
            self._release_timer.start()

    def _release(self) -> None:
        with self._lock:
            self._release_timer = None
        _release_freed_memory()

    def stop(self) -> None:
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
            if self._release_timer is not None:
                self._release_timer.cancel()
                self._release_timer = None
        for s in sessions:
            s.close()
        if self.shared_session is not None:
            self.shared_session.close()
        self.server.stop()
