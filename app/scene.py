"""The 3D scene: jammed and unjammed assemblies side by side, built once, then only moved.

Each assembly is a batched mesh of identical scales (one pose and colour per scale), the spring
(tinted in its run's colour, the same as in the plots) and module meshes (their vertices follow
the deformation), the tension wire threading the scales' bores (seen through the
semi-transparent scales) with its pull drawn below the base, and a force arrow.
Every update happens inside ``atomic()`` so a frame never shows half of a pose.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from typing import Any, NamedTuple

import numpy as np

from scalejam_core import Design
from scalejam_core.geometry import Geometry, MeshSettings, Pose, build_geometry, pose_from_result
from scalejam_core.geometry.pose import STATE_COLORS, STICK_HIGH, STICK_LOW
from scalejam_core.results import ScaleState

from .plots import RUN_COLORS

__all__ = ["FAST_MESH", "FRAME_MARGIN", "SIDES", "Bounds", "GeometryCache", "SceneView",
           "add_base", "add_parts", "add_wire", "base_radius", "bounds", "color_key_markdown",
           "frame_camera", "framing_poses", "mesh_style", "pair_offset", "pose_parts", "pose_wire"]


def _rgb(hex_color: str) -> tuple[int, int, int]:
    h = hex_color.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


SIDES = ("jammed", "unjammed")
# Each assembly stands on a base in its run's colour, the colour of its curves in the plots;
# the springs (mostly hidden inside the scale chain) carry a darker shade of it.
BASE_COLORS = {side: _rgb(RUN_COLORS[side]) for side in SIDES}
SPRING_COLORS = {side: tuple(int(c * 0.8) for c in _rgb(RUN_COLORS[side])) for side in SIDES}
BASE_THICKNESS = 0.001  # [m]
MODULE_COLOR = (240, 190, 175)
WIRE_COLOR = (255, 120, 0)  # orange: near-black was lost among the scales and the module
# The wire runs inside the scales' bores: the scales are drawn this opaque so that it shows
# through them (their state colours stay readable), as does the spring inside them.
SCALE_OPACITY = 0.6
ARROW_COLOR = (20, 150, 60)
ARROW_M_PER_N = 0.02  # arrow length per newton of applied force [m/N] (display scale)
ARROW_MAX = 0.05  # [m]
PULL_M_PER_N = 0.002  # the wire's pull arrow below the base [m/N] (display scale)
PULL_MAX = 0.03  # [m]
# Coarser meshes for a software rasteriser (SwiftShader, llvmpipe), where a frame's time
# grows with the triangles drawn and blocks the page (plots included) while it is drawn. A
# scale keeps its teeth (two vertices per tooth: the tip and the root) and three slices (the
# middle one keeps the wire's bore around the wire at mid-scale; with two the chord cut it)
# in 296 triangles (652 at four per tooth and four slices, 1,956 at full detail); the frame
# against the previous meshes: benchmarks/bench_app.py --against-bare.
FAST_MESH = MeshSettings(angular_per_tooth=2, scale_slices=3, spring_per_turn=48,
                         module_angular=24, module_slices=12)


def mesh_style(fast: bool) -> dict[str, Any]:
    """How the meshes are shaded: shadows, except on the software path, which casts none and
    uses viser's three-tone toon material, whose fragment shader costs a software rasteriser
    about a third less a frame than the standard (physically based) one, where the frame's
    time is mostly the filling of pixels (benchmarks/bench_app.py --against-bare)."""
    if fast:
        return {"cast_shadow": False, "receive_shadow": False, "material": "toon3"}
    return {"cast_shadow": True, "receive_shadow": True}


class GeometryCache:
    """Meshes by what they depend on, shared by every session of a server (thread-safe).

    Only a geometry parameter (the spring, the scales' shape, the load case) or the mesh
    detail rebuilds them; anything else only moves them.
    """

    def __init__(self, size: int = 8) -> None:
        self._size = size
        self._lock = threading.Lock()
        self._items: OrderedDict[tuple[Any, ...], Geometry] = OrderedDict()

    @staticmethod
    def key(design: Design, fast: bool) -> tuple[Any, ...]:
        sc = design.scales
        return (dataclasses.astuple(design.spring), sc.r_o, sc.r_i, sc.phi_sc, sc.alpha,
                design.load.kind, fast)

    def get(self, design: Design, *, fast: bool) -> Geometry:
        key = self.key(design, fast)
        with self._lock:
            geom = self._items.get(key)
            if geom is not None:
                self._items.move_to_end(key)
                return geom
        geom = build_geometry(design, FAST_MESH if fast else MeshSettings())
        with self._lock:
            self._items[key] = geom
            while len(self._items) > self._size:
                self._items.popitem(last=False)
        return geom


def _hexa(c: np.ndarray | tuple[int, ...]) -> str:
    r, g, b = (int(v) for v in c)
    return f"#{r:02x}{g:02x}{b:02x}"


def color_key_markdown() -> str:
    """What the 3D colours mean (the scales' state; the bases' run)."""
    def sw(c: Any) -> str:
        return f"<span style='color:{_hexa(c)}'>&#9632;</span>"

    return (
        f"**Key.** Left: jammed ({sw(BASE_COLORS['jammed'])} base), right: unjammed "
        f"({sw(BASE_COLORS['unjammed'])} base), the colours of their curves. Scales: "
        f"{sw(STICK_LOW)} sticking, turning {sw(STICK_HIGH)} amber as a scale nears its "
        f"break; {sw(STATE_COLORS[ScaleState.RIDE_UP])} riding up a flank (slipping); "
        f"{sw(STATE_COLORS[ScaleState.SLIDE_DOWN])} sliding back; "
        f"{sw(STATE_COLORS[ScaleState.FREE])} free (no wire tension). "
        f"{sw(WIRE_COLOR)} the tension wire, seen through the scales: it threads their "
        "bores from the base to the tip and is pulled below the base; "
        f"{sw(ARROW_COLOR)} the applied force.")


class Bounds(NamedTuple):
    """The box the camera must show [m]: ``width`` (x) and ``height`` (z, from the base) about
    its middle at (``x_mid``, 0, ``z_mid``), and ``depth``, its half-extent in y (toward the
    camera: the nearest scales look the largest)."""

    width: float
    height: float
    z_mid: float
    x_mid: float
    depth: float = 0.0


def bounds(geom: Geometry, offset: float,
           poses: Sequence[tuple[Pose, Pose]] = ()) -> Bounds:
    """What the camera must show: both assemblies side by side, ``offset`` apart; with
    ``poses`` (pairs of jammed and unjammed poses: :func:`framing_poses`), as far as they reach
    bent, too (a bent spring leans toward +x, out of an upright framing)."""
    d = geom.design
    radius = 0.5 * d.spring.d_s + d.scales.r_o
    width = offset + 2.0 * radius
    height = d.spring.l_s0 + (radius if d.load.kind == "bending" else 0.0) + 0.02
    lo, hi, depth = -0.5 * width, 0.5 * width, radius
    for pair in poses:
        for sign, pose in zip((-1.0, 1.0), pair, strict=True):
            x = 0.5 * sign * offset + pose.scale_positions[:, 0]  # each scale: r_o about it
            lo = min(lo, float(x.min()) - d.scales.r_o)
            hi = max(hi, float(x.max()) + d.scales.r_o)
            height = max(height, float(pose.scale_positions[:, 2].max()) + d.scales.r_o + 0.02)
            depth = max(depth, float(np.abs(pose.scale_positions[:, 1]).max()) + d.scales.r_o)
    return Bounds(hi - lo, height, 0.5 * height - 0.005, 0.5 * (lo + hi), depth)


def framing_poses(geom: Geometry, comparison: Any) -> list[tuple[Pose, Pose]]:
    """Both assemblies at the start and at their largest stroke: what a framing must hold
    through a run."""
    runs = (comparison.jammed, comparison.unjammed)
    peaks = [int(np.argmax(np.abs(r.displacement))) for r in runs]
    return [(pose_from_result(geom, runs[0], i), pose_from_result(geom, runs[1], k))
            for i, k in ((0, 0), tuple(peaks))]


# From the look-at toward the camera: a little from above and in front, so that both the
# coils and the scales' faces show
_VIEW = np.array([0.0, -0.94, 0.34]) / math.hypot(0.94, 0.34)
_RIGHT = np.array([1.0, 0.0, 0.0])  # the canvas' x (the view has no yaw)
_UP = np.cross(_RIGHT, -_VIEW)  # the canvas' y (+z tilted toward the camera)
FRAME_MARGIN = 1.12  # the box's projection spans 1/1.12 of the canvas at most


def frame_camera(b: Bounds, aspect: float, fov: float) -> tuple[tuple[float, float, float],
                                                               tuple[float, float, float]]:
    """A camera (position, look-at) that shows the box ``b`` whole, with a margin.

    ``aspect`` is the canvas' width over height, ``fov`` its vertical field of view [rad].
    The distance is the least at which each corner of the box's outline projects inside the
    canvas (with :data:`FRAME_MARGIN`): a corner ``q`` from the look-at lies ``dist - q.v``
    in front of the camera, so it fits when ``dist >= q.v + margin |q.right| / tan(half_h)``
    (and so for up). Its nearest corners decide on wide canvases, its sides on narrow ones.
    """
    look = np.array([b.x_mid, 0.0, b.z_mid])
    tan_v = math.tan(0.5 * fov)
    tan_h = tan_v * min(max(aspect, 0.2), 5.0)
    # the box's outline at y = 0, and its front and back, narrower by the depth: round
    # assemblies reach their sides at their middle, their front and back at their axes
    corners = np.array([[i * (0.5 * b.width - abs(j) * b.depth), j * b.depth, k * 0.5 * b.height]
                        for i in (-1, 1) for j in (-1, 0, 1) for k in (-1, 1)])
    need = (corners @ _VIEW + FRAME_MARGIN * np.maximum(np.abs(corners @ _RIGHT) / tan_h,
                                                       np.abs(corners @ _UP) / tan_v))
    x, y, z = (float(v) for v in look + float(need.max()) * _VIEW)
    return (x, y, z), (b.x_mid, 0.0, b.z_mid)


def pair_offset(design: Design) -> float:
    """How far apart the jammed and unjammed assemblies stand, axis to axis [m]."""
    return 1.4 * design.spring.d_s


def base_radius(geom: Geometry) -> float:
    """The base's radius: the scales' outer reach, and 3 mm [m]."""
    return 0.5 * geom.design.spring.d_s + geom.design.scales.r_o + 0.003


def add_base(scene: Any, root: str, geom: Geometry, color: tuple[int, ...], fast: bool
             ) -> Any:
    """The disc an assembly stands on (in its run's colour); it casts no shadow and takes
    none."""
    style = {**mesh_style(fast), "cast_shadow": False, "receive_shadow": False}
    return scene.add_cylinder(f"{root}/base", radius=base_radius(geom), height=BASE_THICKNESS,
                              color=color, radial_segments=48,
                              position=(0.0, 0.0, -0.5 * BASE_THICKNESS - 0.0002), **style)


def add_parts(sc: Any, root: str, geom: Geometry, spring_color: tuple[int, ...],
              **kw: Any) -> dict[str, Any]:
    """The scales (posed later, see-through so that the wire shows), the spring and the module
    of one assembly under ``root``: their nodes by part name (``scales``, ``spring``,
    ``module``). ``kw``: the meshes' style (:func:`mesh_style`)."""
    n = geom.n_scales
    parts = {
        "scales": sc.add_batched_meshes_simple(
            f"{root}/scales", geom.scale.rest_vertices.astype(np.float32),
            geom.scale.faces.astype(np.uint32), batched_wxyzs=np.tile([1.0, 0, 0, 0], (n, 1)),
            batched_positions=np.zeros((n, 3)), batched_colors=np.full((n, 3), 128, np.uint8),
            lod="off", opacity=SCALE_OPACITY, **kw),
        "spring": sc.add_mesh_simple(
            f"{root}/spring", geom.spring.rest_vertices.astype(np.float32),
            geom.spring.faces.astype(np.uint32), color=spring_color, **kw),
    }
    if geom.module is not None:
        parts["module"] = sc.add_mesh_simple(
            f"{root}/module", geom.module.rest_vertices.astype(np.float32),
            geom.module.faces.astype(np.uint32), color=MODULE_COLOR, opacity=0.55,
            side="double", **kw)
    return parts


def pose_parts(nodes: dict[str, Any], key: str, pose: Pose) -> None:
    """Move one assembly's parts (:func:`add_parts`'s, kept as ``key/part``) to ``pose``."""
    sc = nodes[f"{key}/scales"]
    sc.batched_positions = pose.scale_positions.astype(np.float32)
    sc.batched_wxyzs = pose.scale_wxyzs.astype(np.float32)
    sc.batched_colors = pose.scale_colors
    nodes[f"{key}/spring"].vertices = pose.spring_vertices.astype(np.float32)
    if pose.module_vertices is not None and f"{key}/module" in nodes:
        nodes[f"{key}/module"].vertices = pose.module_vertices.astype(np.float32)


def add_wire(sc: Any, root: str) -> dict[str, Any]:
    """The tension wire of one assembly under ``root`` (posed later): its nodes by part name
    (``wire``, the polyline; ``pull``, the arrow of its tension below the base)."""
    return {
        "wire": sc.add_line_segments(
            f"{root}/wire", np.zeros((1, 2, 3), np.float32), colors=WIRE_COLOR,
            thickness=4.0, thickness_units="screen"),
        "pull": sc.add_arrows(
            f"{root}/pull", np.zeros((1, 2, 3), np.float32), colors=WIRE_COLOR,
            shaft_radius=0.0005, head_radius=0.0015, head_length=0.003),
    }


def pose_wire(nodes: dict[str, Any], key: str, pose: Pose, f_t: float) -> None:
    """Move one assembly's wire (:func:`add_wire`'s, kept as ``key/part``) to ``pose``, pulled
    with ``f_t`` [N]: the wire through every scale's bore (it shows through the scales), and
    its free length from the first scale down below the base, where it is pulled."""
    w = pose.wire_points.astype(np.float32)
    start = w[0]
    below = np.array([start[0], start[1], -0.004], np.float32)
    nodes[f"{key}/wire"].points = np.stack(
        [np.stack([start, below]), *np.stack([w[:-1], w[1:]], axis=1)])
    pull = min(PULL_MAX, PULL_M_PER_N * max(f_t, 0.0))
    nodes[f"{key}/pull"].points = np.array(
        [[below, below - np.array([0.0, 0.0, max(pull, 1e-4)], np.float32)]], dtype=np.float32)
    nodes[f"{key}/pull"].visible = f_t > 0.0


class SceneView:
    """Owns the scene nodes of both assemblies on one viser ``SceneApi``."""

    def __init__(self, scene: Any, atomic: Callable[[], AbstractContextManager[Any]], *,
                 fast: bool) -> None:
        self._scene = scene
        self._atomic = atomic
        self._nodes: dict[str, Any] = {}
        self._geom: Geometry | None = None
        self.offset = 0.0
        self.fast = fast
        self.visible = True  # False while the arm mode draws its own scene
        self.configure(fast=fast, dark=False)
        self._grid: Any = None  # with the first meshes: a tab's first frames draw nothing

    def configure(self, *, fast: bool, dark: bool) -> None:
        """Lighting for the renderer: an environment map and shadows cost ~10x in software."""
        self.fast = fast
        sc = self._scene
        if fast:
            sc.configure_environment_map(None)
            sc.configure_default_lights(enabled=True, cast_shadow=False)
        else:
            sc.configure_environment_map("studio", environment_intensity=0.55 if dark else 0.8)
            sc.configure_default_lights(enabled=True, cast_shadow=True)

    def build(self, geom: Geometry, labels: tuple[str, str]) -> None:
        """(Re)create every node for a new geometry."""
        for key in ("jammed/root", "unjammed/root"):  # removing a frame removes its children
            if key in self._nodes:
                self._nodes[key].remove()
        self._nodes.clear()
        self._geom = geom
        self.offset = pair_offset(geom.design)
        sc = self._scene
        if self._grid is None:
            self._grid = sc.add_grid("/grid", width=0.3, height=0.3, cell_size=0.01,
                                     section_size=0.05, plane="xy")
        kw = mesh_style(self.fast)
        for side, sign, label in zip(SIDES, (-1.0, 1.0), labels, strict=True):
            root = f"/{side}"
            self._nodes[f"{side}/root"] = sc.add_frame(
                root, position=(sign * self.offset / 2, 0.0, 0.0), show_axes=False,
                visible=self.visible)
            add_base(sc, root, geom, BASE_COLORS[side], self.fast)
            for part, node in add_parts(sc, root, geom, SPRING_COLORS[side], **kw).items():
                self._nodes[f"{side}/{part}"] = node
            for part, node in add_wire(sc, root).items():
                self._nodes[f"{side}/{part}"] = node
            self._nodes[f"{side}/arrow"] = sc.add_arrows(
                f"{root}/arrow", np.zeros((1, 2, 3), np.float32), colors=ARROW_COLOR,
                shaft_radius=0.0008, head_radius=0.002, head_length=0.004)
            top = geom.design.spring.l_s0 + 0.012
            self._nodes[f"{side}/label"] = sc.add_label(f"{root}/label", label,
                                                        position=(0.0, 0.0, top))

    def set_visible(self, visible: bool) -> None:
        """Show or hide both assemblies (kept across rebuilds)."""
        self.visible = visible
        for side in SIDES:
            node = self._nodes.get(f"{side}/root")
            if node is not None:
                node.visible = visible

    def set_labels(self, labels: tuple[str, str]) -> None:
        for side, text in zip(SIDES, labels, strict=True):
            node = self._nodes.get(f"{side}/label")
            if node is not None and node.text != text:
                node.text = text

    def show(self, jammed: Pose, unjammed: Pose, tensions: tuple[float, float]) -> None:
        """Move both assemblies to a pair of poses (``tensions`` [N]: the wires' pulls)."""
        if self._geom is None:
            return
        with self._atomic():
            for side, pose, f_t in zip(SIDES, (jammed, unjammed), tensions, strict=True):
                pose_parts(self._nodes, side, pose)
                pose_wire(self._nodes, side, pose, f_t)
                length = min(ARROW_MAX, ARROW_M_PER_N * pose.force_N)
                tip = pose.force_origin + pose.force_direction * max(length, 1e-4)
                self._nodes[f"{side}/arrow"].points = np.array(
                    [[pose.force_origin, tip]], dtype=np.float32)

    @property
    def geometry(self) -> Geometry | None:
        """The meshes this view was last built with (None: not yet)."""
        return self._geom

    def show_at(self, geom: Geometry, comparison: Any, index: int, design: Design) -> None:
        """Both assemblies at sample ``index`` of ``comparison``'s runs (of ``design``),
        posed on ``geom``, each wire pulled with its run's tension; nothing if this view's
        meshes are not ``geom``'s (a late request: its instant would not fit them)."""
        if geom is not self._geom:
            return
        runs = (comparison.jammed, comparison.unjammed)
        j, u = (pose_from_result(geom, r, index, design=design) for r in runs)
        self.show(j, u, tensions=(runs[0].wire_tension_N, runs[1].wire_tension_N))

    @property
    def scale_handle(self) -> Any:
        """The jammed assembly's batched scale mesh (tests read its poses)."""
        return self._nodes.get("jammed/scales")

    @property
    def wire_handle(self) -> Any:
        """The jammed assembly's tension wire (tests read its segments)."""
        return self._nodes.get("jammed/wire")
