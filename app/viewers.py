"""Presenter mode's render detail, per viewer: one shared scene, each viewer's own lighting.

Every viewer of ``serve --shared`` sees the same scene nodes, and no tab decides for the
others; but how a viewer lights them is its own browser's business. An environment map and
shadow-casting lights cost a software rasteriser (SwiftShader, llvmpipe) about ten times the
frame time, and viser applies a new viewer's widgets only between 3D frames: a software viewer
of a high-quality shared scene waited a minute and more for its panel. So the server-wide
scene carries the cheap lighting (no environment map, no shadows), which every viewer gets
first and a software one keeps; the lighting the shared session asks for (high quality unless
its "High-quality rendering" is off) goes to each viewer that reports a GPU, on that viewer's
own ``client.scene``. No viewer's report changes what another one sees.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import viser

from .page import Hello, TabPage

__all__ = ["ViewerLighting"]

_LIGHTING = ("configure_environment_map", "configure_default_lights")


class ViewerLighting:
    """The shared session's scene (stands in for the server's ``SceneApi``): every call goes
    to the shared scene, except the lighting, which goes to each viewer that reports a GPU.

    ``on_software(client, hello)`` is called for a viewer that reports a software renderer.
    """

    def __init__(self, server: viser.ViserServer,
                 on_software: Callable[[viser.ClientHandle, Hello], None] | None = None) -> None:
        self._scene = server.scene
        self._on_software = on_software
        self._lock = threading.Lock()
        self._wanted: dict[str, tuple[tuple[Any, ...], dict[str, Any]]] = {}
        self._attached: set[int] = set()  # the viewers still here
        self.gpu: dict[int, viser.ClientHandle] = {}  # the viewers lit as the session asks
        # what every viewer is lit by until it reports, and a software viewer keeps
        self._scene.configure_environment_map(None)
        self._scene.configure_default_lights(enabled=True, cast_shadow=False)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._scene, name)

    def configure_environment_map(self, *args: Any, **kwargs: Any) -> None:
        self._want("configure_environment_map", args, kwargs)

    def configure_default_lights(self, *args: Any, **kwargs: Any) -> None:
        self._want("configure_default_lights", args, kwargs)

    def _want(self, method: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> None:
        with self._lock:  # sent under the lock: a viewer reporting now gets the latest
            self._wanted[method] = (args, kwargs)
            for client in self.gpu.values():
                getattr(client.scene, method)(*args, **kwargs)

    # --- viewers ----------------------------------------------------------------------------
    def attach(self, client: viser.ClientHandle) -> None:
        """A new viewer: its own page script and report question are queued here, before any
        later call to its page (app/presenter.py's), and its report is awaited on a thread."""
        with self._lock:
            self._attached.add(client.client_id)
        # the viewer's own copy (in its own ordered stream: the server-wide copy of the
        # script may reach it after this viewer's messages)
        page = TabPage(client)
        threading.Thread(target=self._greet, args=(client, page), name="scalejam-viewer",
                         daemon=True).start()

    def detach(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._attached.discard(client.client_id)
            self.gpu.pop(client.client_id, None)

    def _greet(self, client: viser.ClientHandle, page: TabPage) -> None:
        hello = page.hello()
        if hello is None:
            return
        if hello.software:
            if self._on_software is not None:
                self._on_software(client, hello)
            return
        with self._lock:
            if client.client_id not in self._attached:  # it left meanwhile
                return
            self.gpu[client.client_id] = client
            for method in _LIGHTING:
                if method in self._wanted:
                    args, kwargs = self._wanted[method]
                    getattr(client.scene, method)(*args, **kwargs)
