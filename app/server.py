"""The explorer server: viser, one session per browser tab (or one shared in presenter mode).

It binds to 127.0.0.1 unless told otherwise, reports the URL it really serves (viser moves to
the next free port without saying so) and never opens viser's public share tunnel.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import secrets
import threading
from typing import Any
from urllib.parse import quote

import viser

from .hardening import AccessPolicy, GuiGuard, access_policy, guard_gui
from .page import SharedPage, TabPage
from .scene import GeometryCache
from .session import Session

__all__ = ["Explorer"]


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
    """Give freed heap back to the OS after a session ends.

    Every new tab makes viser read and send plotly.js (3.6 MB) and the session's meshes; those
    large, short-lived buffers are freed, but glibc keeps the pages in its per-thread arenas, so
    without a trim the server's RSS climbs with every connect/disconnect (+365 MB over 1,000
    churn cycles, measured with benchmarks/soak_app.py).
    """
    if _LIBC is not None:
        _LIBC.malloc_trim(0)


class Explorer:
    """A running explorer. ``port=0`` picks a free port; read it back from :attr:`port`."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, *, preset: str = "tension",
                 shared: bool = False, fast_render: bool = False, verbose: bool = False,
                 token: str | None = None, allowed_origins: tuple[str, ...] = (),
                 allow_share: bool = False, max_samples: int = 200_000) -> None:
        if token is not None and not token:
            raise ValueError("token = '' is empty; give a token or None")
        self.token = token
        self._lock = threading.Lock()
        self.sessions: dict[int, Session] = {}
        self._gone: set[int] = set()  # disconnected before their session was registered
        self.policy = AccessPolicy(token=token, allowed_origins=allowed_origins,
                                   status=lambda: f"ok sessions={len(self.sessions)}")
        with access_policy(self.policy):
            self.server = viser.ViserServer(host=host, port=port, label="scalejam",
                                            verbose=verbose)
        self.guard = GuiGuard()
        guard_gui(self.server.gui, self.guard)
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
        self.max_samples = max_samples
        self.geometry = GeometryCache()  # one mesh cache for every session of this server
        self.shared_session: Session | None = None
        if shared:
            self.shared_session = Session(
                self.server.gui, self.server.scene, self.server.atomic,
                SharedPage(self.server), flush=self.server.flush, preset=preset,
                fast_render=fast_render,
                max_samples=max_samples, geometry=self.geometry, shared=True)
            self.guard.free.update(self.shared_session.controls.slider_uuids())
        else:
            self.server.on_client_connect(self._connect)
            self.server.on_client_disconnect(self._disconnect)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = "localhost" if self.host in ("0.0.0.0", "::") else self.host
        query = f"/?token={quote(self.token)}" if self.token else ""
        return f"http://{host}:{self.port}{query}"

    @staticmethod
    def new_token() -> str:
        return secrets.token_urlsafe(24)

    def _refuse_share(self, *args: Any, **kwargs: Any) -> None:
        self.share_requests += 1

    def _connect(self, client: viser.ClientHandle) -> None:
        guard_gui(client.gui, self.guard)
        session = Session(
            client.gui, client.scene, client.atomic, TabPage(client), flush=client.flush,
            preset=self._preset,
            fast_render=self._fast, max_samples=self.max_samples, geometry=self.geometry)
        self.guard.free.update(session.controls.slider_uuids())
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
            session.close()
            _release_freed_memory()

    def stop(self) -> None:
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for s in sessions:
            s.close()
        if self.shared_session is not None:
            self.shared_session.close()
        self.server.stop()
