"""The arm mode's 3D: N modules stacked from a clamped base, each in its own spring with its
own scales, posed by the run at one instant.

Each module is the single module's geometry (:mod:`scalejam_core.geometry`, through the
session's :class:`~app.scene.GeometryCache`) posed by :func:`~scalejam_core.geometry.pose_at`
at its own angle theta_i, in a frame of its own at the tip of the module below it: the chord
geometry of MODEL.md section 12 (module k turns the frame by theta_k and moves it by its
chord). A jammed module's spring is in the jammed colour, an unjammed one's in the unjammed
colour; the scales are coloured by their state, as for one module, and each module's
tension wire threads its scales and is pulled below its base with that module's tension, as
the module pair's (:func:`~app.scene.pose_wire`). Nodes are built once per arm, then only
moved, inside ``atomic()``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from typing import Any, Protocol

import numpy as np

from scalejam_core.arm import ArmResult
from scalejam_core.geometry import Geometry, Pose, pose_at

from .scene import (
    ARROW_COLOR,
    ARROW_M_PER_N,
    ARROW_MAX,
    SPRING_COLORS,
    Bounds,
    add_base,
    add_parts,
    add_wire,
    base_radius,
    mesh_style,
    pose_parts,
    pose_wire,
)

__all__ = ["ArmPicture", "ArmScene", "arm_bounds", "jammed_modules", "module_frames"]

ROOT = "/arm"
_BASE_COLOR = (120, 120, 120)  # the clamp every arm stands on


def module_frames(angles: Sequence[float], lengths: Sequence[float]
                  ) -> list[tuple[np.ndarray, float]]:
    """Each module's base (position [m], turn about y [rad]): module k's arc of length l_k
    turned by theta_k ends at l_k (f2, 0, f1)(theta_k) in its own frame (the chord)."""
    out = []
    pos, turn = np.zeros(3), 0.0
    for th, length in zip(angles, lengths, strict=True):
        out.append((pos.copy(), turn))
        half = 0.5 * th
        chord = length * (math.sin(half) / half if half != 0.0 else 1.0)
        psi = turn + half  # the chord's direction from the base's axis (+z toward +x)
        pos = pos + chord * np.array([math.sin(psi), 0.0, math.cos(psi)])
        turn += th
    out.append((pos, turn))  # the tip
    return out


def _wxyz(turn: float) -> tuple[float, float, float, float]:
    """The rotation about +y by ``turn`` (it takes +z to (sin, 0, cos))."""
    return (math.cos(0.5 * turn), 0.0, math.sin(0.5 * turn), 0.0)


def jammed_modules(r: ArmResult) -> tuple[bool, ...]:
    """Which of the arm's modules are jammed (a wire tension on: its spring's colour)."""
    return tuple(m.f_t_N > 0.0 for m in r.modules)


def arm_bounds(geoms: Sequence[Geometry]) -> Bounds:
    """What the camera must show: the stacked arm and its sideways stroke."""
    radius = max(0.5 * g.design.spring.d_s + g.design.scales.r_o for g in geoms)
    height = sum(g.design.spring.l_s0 for g in geoms) + radius + 0.02
    return Bounds(2.0 * (radius + 0.4 * height), height, 0.5 * height - 0.005, 0.0, radius)


class ArmPicture(Protocol):
    """What the arm mode draws its arm on: one scene (:class:`ArmScene`), or in presenter mode
    every viewer's own, each at its own detail (:class:`app.viewers.ViewerArms`)."""

    visible: bool

    def show(self, geoms: Sequence[Geometry], r: ArmResult, index: int, *, fast: bool
             ) -> bool: ...

    def set_visible(self, visible: bool) -> None: ...


class ArmScene:
    """The nodes of one arm on a viser ``SceneApi``, hidden until the arm mode shows them."""

    def __init__(self, scene: Any, atomic: Callable[[], AbstractContextManager[Any]]) -> None:
        self._scene = scene
        self._atomic = atomic
        self._nodes: dict[str, Any] = {}
        self._built: tuple[tuple[Geometry, ...], tuple[bool, ...]] | None = None
        self.visible = False

    def _build(self, geoms: tuple[Geometry, ...], jammed: tuple[bool, ...], fast: bool) -> None:
        if "root" in self._nodes:
            self._nodes["root"].remove()  # removing a frame removes its children
        self._nodes.clear()
        sc, kw = self._scene, mesh_style(fast)
        self._nodes["root"] = sc.add_frame(ROOT, show_axes=False, visible=self.visible)
        add_base(sc, ROOT, geoms[0], _BASE_COLOR, fast)
        radius = base_radius(geoms[0])
        for i, (geom, jam) in enumerate(zip(geoms, jammed, strict=True)):
            root = f"{ROOT}/m{i}"
            self._nodes[f"{i}/frame"] = sc.add_frame(root, show_axes=False)
            color = SPRING_COLORS["jammed" if jam else "unjammed"]
            parts = {**add_parts(sc, root, geom, color, **kw), **add_wire(sc, root)}
            for part, node in parts.items():
                self._nodes[f"{i}/{part}"] = node
            self._nodes[f"{i}/label"] = sc.add_label(
                f"{root}/label", f"{i + 1}{' jammed' if jam else ''}",
                position=(-radius - 0.004, 0.0, 0.5 * geom.design.spring.l_s0))
        self._nodes["arrow"] = sc.add_arrows(
            f"{ROOT}/arrow", np.zeros((1, 2, 3), np.float32), colors=ARROW_COLOR,
            shaft_radius=0.0008, head_radius=0.002, head_length=0.004)
        self._built = (geoms, jammed)

    def show(self, geoms: Sequence[Geometry], r: ArmResult, index: int, *, fast: bool) -> bool:
        """Pose the arm of ``geoms`` (one per module) at sample ``index`` of ``r``; True if
        its nodes were (re)built (a new arm: the camera should frame it)."""
        geoms = tuple(geoms)
        jammed = jammed_modules(r)
        i = min(max(int(index), 0), r.t.size - 1)
        angles = [float(m.angle[i]) for m in r.modules]
        poses = [pose_at(g, theta=th, state=int(m.state[i]))
                 for g, th, m in zip(geoms, angles, r.modules, strict=True)]
        frames = module_frames(angles, [g.design.spring.l_s0 for g in geoms])
        with self._atomic():
            built = self._built is None or self._built[0] != geoms or self._built[1] != jammed
            if built:
                self._build(geoms, jammed, fast)
            for k, (pose, (pos, turn)) in enumerate(zip(poses, frames, strict=False)):
                self._place(k, pose, pos, turn, r.modules[k].f_t_N)
            tip, force = frames[-1][0], float(r.force[i])
            length = max(min(ARROW_MAX, ARROW_M_PER_N * abs(force)), 1e-4)
            end = tip + np.array([math.copysign(length, force), 0.0, 0.0])
            self._nodes["arrow"].points = np.array([[tip, end]], dtype=np.float32)
        return built

    def _place(self, k: int, pose: Pose, pos: np.ndarray, turn: float, f_t: float) -> None:
        frame = self._nodes[f"{k}/frame"]
        frame.position = tuple(float(v) for v in pos)
        frame.wxyz = _wxyz(turn)
        pose_parts(self._nodes, str(k), pose)
        pose_wire(self._nodes, str(k), pose, f_t)

    @property
    def geoms(self) -> tuple[Geometry, ...]:
        """The meshes the arm is built with (none yet: empty)."""
        return self._built[0] if self._built is not None else ()

    def set_visible(self, visible: bool) -> None:
        self.visible = visible
        root = self._nodes.get("root")
        if root is not None and root.visible != visible:
            root.visible = visible

    def scale_colors(self, k: int) -> np.ndarray:
        """Module ``k``'s scale colours as sent (tests read them)."""
        return np.asarray(self._nodes[f"{k}/scales"].batched_colors)

    def spring_color(self, k: int) -> tuple[int, ...]:
        """Module ``k``'s spring colour as sent."""
        return tuple(int(v) for v in self._nodes[f"{k}/spring"].color)

    def scale_handle(self, k: int) -> Any:
        """Module ``k``'s batched scale mesh (tests read its poses)."""
        return self._nodes[f"{k}/scales"]

    def wire(self, k: int) -> tuple[np.ndarray, bool]:
        """Module ``k``'s tension wire as sent: its segments (in the module's frame [m]) and
        whether its pull is shown."""
        return (np.asarray(self._nodes[f"{k}/wire"].points, float),
                bool(self._nodes[f"{k}/pull"].visible))

    def placement(self, k: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Module ``k``'s frame as sent: its base (position [m], wxyz)."""
        frame = self._nodes[f"{k}/frame"]
        return (tuple(float(v) for v in frame.position), tuple(float(v) for v in frame.wxyz))
