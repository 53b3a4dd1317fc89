"""Presenter mode's 3D, per viewer: one shared state, each viewer's meshes and lighting its own.

Every viewer of ``serve --shared`` sees the same result at the same instant, and no tab decides
for the others; but how finely a viewer's browser draws it is that browser's business. An
environment map and shadow-casting lights cost a software rasteriser (SwiftShader, llvmpipe)
about ten times the frame time, and the full-detail meshes (223k triangles for the tension
preset) 234-460 ms a frame; viser's client draws a frame every second even when nothing
moves, and applies a new viewer's widgets only between frames. A software viewer of a
high-quality scene held a core for its frames, and a second viewer opened beside it took
1.64x the first's time to its first plot (0.92x with coarse meshes for both, same run,
``benchmarks/bench_app.py --against-bare``).

So the module pair is not on the server-wide scene: each viewer has a :class:`SceneView` of
its own on its ``client.scene``, built with the coarse meshes and the cheap lighting (no
environment map, no shadows) when it connects, which a software viewer, or one that never
reports, keeps. A viewer that reports a GPU is rebuilt at the detail and lit with the
lighting the shared session asks for (high quality unless its "High-quality rendering" is
off). Every viewer's poses come from the same result and instant, each on its own meshes.
No viewer's report changes what another one sees. The arm mode's arm is drawn the same way
(:class:`ViewerArms`): on each viewer's own scene, at that viewer's detail.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from typing import Any

import viser

from scalejam_core import Design
from scalejam_core.arm import ArmResult
from scalejam_core.geometry import Geometry

from .arm_scene import ArmScene, jammed_modules
from .page import Hello, TabPage
from .scene import GeometryCache, SceneView, pair_offset

__all__ = ["ViewerArms", "ViewerScenes"]


class _Viewer:
    """One viewer's module pair and arm, and whether it reported a GPU."""

    def __init__(self, client: viser.ClientHandle) -> None:
        self.view = SceneView(client.scene, client.atomic, fast=True)
        self.arm = ArmScene(client.scene, client.atomic)
        self.gpu = False  # the viewer reported a GPU


class ViewerScenes:
    """The shared session's module pair (stands in for its :class:`SceneView`): each call goes
    to every viewer's own view, at that viewer's detail.

    ``fast`` is the shared session's detail (True: the software path for everyone);
    ``on_software(client, hello)`` is called for a viewer that reports a software renderer.
    """

    def __init__(self, server: viser.ViserServer, geometry: GeometryCache, *, fast: bool,
                 on_software: Callable[[viser.ClientHandle, Hello], None] | None = None) -> None:
        self._geometry = geometry
        self._on_software = on_software
        self._lock = threading.RLock()  # a viewer's arrival is applied between two updates
        self._viewers: dict[int, _Viewer] = {}
        # viser runs a client's connect and disconnect callbacks on its pool, in no fixed
        # order: the viewers that left before they were attached
        self._gone: set[int] = set()
        self.fast = fast
        self.dark = False
        self.visible = True  # False while the arm mode draws its own scene
        self.offset = 0.0
        self._shown: tuple[Geometry, tuple[str, str]] | None = None  # the session's meshes
        # the instant on screen: (the session's meshes it is posed on, comparison, index,
        # the runs' design)
        self._instant: tuple[Geometry, Any, int, Design] | None = None
        self.arm = ViewerArms(self)  # the arm mode's arm, on every viewer's scene too
        # the server-wide scene (the grid, the axes) is lit cheaply for every viewer; each
        # viewer's own lighting comes with its view (its module pair and arm are its own)
        server.scene.configure_environment_map(None)
        server.scene.configure_default_lights(enabled=True, cast_shadow=False)

    @property
    def gpu(self) -> list[int]:
        """The viewers drawn at the shared session's detail (they reported a GPU)."""
        with self._lock:
            return [cid for cid, v in self._viewers.items() if v.gpu]

    def meshes(self) -> dict[int, Geometry | None]:
        """Each viewer's meshes, by client id (None: none built yet)."""
        with self._lock:
            return {cid: v.view.geometry for cid, v in self._viewers.items()}

    # --- the SceneView surface the session's Display uses --------------------------------------
    def configure(self, *, fast: bool, dark: bool) -> None:
        """The shared session's detail and theme: each viewer at its own detail; one whose
        detail changed is rebuilt now (the session's next result then only moves it)."""
        with self._lock:
            self.fast, self.dark = fast, dark
            for v in self._viewers.values():
                self._refresh(v)

    def build(self, geom: Geometry, labels: tuple[str, str]) -> None:
        with self._lock:
            self._shown = (geom, labels)
            self.offset = pair_offset(geom.design)
            for v in self._viewers.values():
                self._build(v)

    def set_labels(self, labels: tuple[str, str]) -> None:
        with self._lock:
            if self._shown is not None:
                self._shown = (self._shown[0], labels)
            for v in self._viewers.values():
                v.view.set_labels(labels)

    def set_visible(self, visible: bool) -> None:
        with self._lock:
            self.visible = visible
            for v in self._viewers.values():
                v.view.set_visible(visible)

    def show_at(self, geom: Geometry, comparison: Any, index: int, design: Design) -> None:
        with self._lock:
            if self._shown is None or geom is not self._shown[0]:
                return  # an instant of meshes no longer shown (a late request)
            self._instant = (geom, comparison, index, design)
            for v in self._viewers.values():
                self._pose(v)

    # --- viewers ----------------------------------------------------------------------------
    def attach(self, client: viser.ClientHandle) -> None:
        """A new viewer: its module pair at once, coarse and cheaply lit; its own page script
        and report question are queued here, before any later call to its page (app/presenter.py's),
        and its report is awaited on a thread."""
        # the viewer's own copy of the page script, first (in its own ordered stream: the
        # server-wide copy may reach it after this viewer's messages, the presenter's too)
        page = TabPage(client)
        with self._lock:
            if client.client_id in self._gone:  # it left before it was attached
                self._gone.discard(client.client_id)
                return
            v = self._viewers[client.client_id] = _Viewer(client)  # (its view lights it)
            v.view.set_visible(self.visible)
            v.arm.set_visible(self.arm.visible)
            self._build(v)
            self._pose_arm(v)
        threading.Thread(target=self._greet, args=(client, page), name="scalejam-viewer",
                         daemon=True).start()

    def detach(self, client: viser.ClientHandle) -> None:
        with self._lock:
            if self._viewers.pop(client.client_id, None) is None:
                self._gone.add(client.client_id)

    def _greet(self, client: viser.ClientHandle, page: TabPage) -> None:
        hello = page.hello()
        if hello is None:
            return
        if hello.software:
            if self._on_software is not None:
                self._on_software(client, hello)
            return
        with self._lock:
            v = self._viewers.get(client.client_id)
            if v is None:  # it left meanwhile
                return
            v.gpu = True
            self._refresh(v)

    # --- one viewer ---------------------------------------------------------------------------
    def _refresh(self, v: _Viewer) -> None:
        """``v`` at its detail (the session's, or coarse on a software renderer), lit for it,
        built and posed as every other viewer is."""
        v.view.configure(fast=self.fast or not v.gpu, dark=self.dark)
        self._build(v)
        self._pose_arm(v)

    def _build(self, v: _Viewer) -> None:
        if self._shown is None:
            return
        geom, labels = self._shown
        mine = self._geometry.get(geom.design, fast=v.view.fast)
        if mine is not v.view.geometry:
            v.view.build(mine, labels)
            self._pose(v)
        else:
            v.view.set_labels(labels)

    def _pose(self, v: _Viewer) -> None:
        """``v`` at the instant on screen, unless that instant is of other meshes than the
        session's latest (a new geometry is built before its first instant is shown)."""
        built = v.view.geometry
        if self._instant is None or self._shown is None or built is None:
            return
        geom, comparison, index, design = self._instant
        if geom is self._shown[0]:
            v.view.show_at(built, comparison, index, design)

    def _pose_arm(self, v: _Viewer) -> None:
        """``v``'s arm at the arm mode's instant, on meshes of ``v``'s own detail (built anew
        when the detail or the arm changed)."""
        if self.arm.instant is None:
            return
        geoms, r, index = self.arm.instant
        fast = v.view.fast
        v.arm.show([self._geometry.get(g.design, fast=fast) for g in geoms], r, index,
                   fast=fast)


class ViewerArms:
    """The shared session's arm (stands in for its :class:`~app.arm_scene.ArmScene`, as
    :class:`ViewerScenes` does for the module pair): on every viewer's own scene, at that
    viewer's detail. A software viewer drew the arm at the shared session's full detail."""

    def __init__(self, scenes: ViewerScenes) -> None:
        self._scenes = scenes
        self.visible = False
        self.instant: tuple[tuple[Geometry, ...], ArmResult, int] | None = None
        self._arm: tuple[tuple[Design, ...], tuple[bool, ...]] | None = None  # the arm shown

    def show(self, geoms: Sequence[Geometry], r: ArmResult, index: int, *, fast: bool
             ) -> bool:
        """Every viewer's arm at sample ``index`` of ``r`` (``fast``, the session's detail, is
        each viewer's own here); True for a new arm (the camera frames it)."""
        arm = (tuple(g.design for g in geoms), jammed_modules(r))
        with self._scenes._lock:
            new, self._arm = arm != self._arm, arm
            self.instant = (tuple(geoms), r, index)
            for v in self._scenes._viewers.values():
                self._scenes._pose_arm(v)
        return new

    def set_visible(self, visible: bool) -> None:
        with self._scenes._lock:
            self.visible = visible
            for v in self._scenes._viewers.values():
                v.arm.set_visible(visible)

    def meshes(self) -> dict[int, list[Geometry]]:
        """Each viewer's arm meshes, by client id (empty: none built yet; tests read them)."""
        with self._scenes._lock:
            return {cid: list(v.arm.geoms) for cid, v in self._scenes._viewers.items()}
