"""The 3D scene: jammed and unjammed assemblies side by side, built once, then only moved.

Each assembly is a batched mesh of identical scales (one pose and colour per scale), the spring
and module meshes (their vertices follow the deformation), the tension wire and a force arrow.
Every update happens inside ``atomic()`` so a frame never shows half of a pose.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import Any

import numpy as np

from scalejam_core.geometry import Geometry, Pose

__all__ = ["SceneView"]

SPRING_COLOR = (150, 150, 160)
MODULE_COLOR = (240, 190, 175)
WIRE_COLOR = (30, 30, 30)
ARROW_COLOR = (20, 160, 60)
ARROW_M_PER_N = 0.02  # arrow length per newton of applied force [m/N] (display scale)
ARROW_MAX = 0.05  # [m]


class SceneView:
    """Owns the scene nodes of both assemblies on one viser ``SceneApi``."""

    def __init__(self, scene: Any, atomic: AbstractContextManager | Any, *, fast: bool) -> None:
        self._scene = scene
        self._atomic = atomic
        self._fast = fast
        self._nodes: dict[str, Any] = {}
        self._geom: Geometry | None = None
        self.offset = 0.0
        if fast:  # SwiftShader: an environment map and shadows cost ~10x per frame
            scene.configure_environment_map(None)
            scene.configure_default_lights(enabled=True, cast_shadow=False)
        else:
            scene.configure_environment_map("studio", environment_intensity=0.8)
            scene.configure_default_lights(enabled=True, cast_shadow=True)
        scene.add_grid("/grid", width=0.3, height=0.3, cell_size=0.01, section_size=0.05,
                       plane="xy")

    def _mesh_kw(self) -> dict[str, Any]:
        return {"cast_shadow": not self._fast, "receive_shadow": not self._fast}

    def build(self, geom: Geometry, labels: tuple[str, str]) -> None:
        """(Re)create every node for a new geometry."""
        for key in ("jammed/root", "unjammed/root"):  # removing a frame removes its children
            if key in self._nodes:
                self._nodes[key].remove()
        self._nodes.clear()
        self._geom = geom
        self.offset = 1.4 * geom.design.spring.d_s
        sc = self._scene
        kw = self._mesh_kw()
        for side, sign, label in (("jammed", -1.0, labels[0]), ("unjammed", 1.0, labels[1])):
            root = f"/{side}"
            self._nodes[f"{side}/root"] = sc.add_frame(
                root, position=(sign * self.offset / 2, 0.0, 0.0), show_axes=False)
            n = geom.n_scales
            self._nodes[f"{side}/scales"] = sc.add_batched_meshes_simple(
                f"{root}/scales", geom.scale.rest_vertices.astype(np.float32),
                geom.scale.faces.astype(np.uint32), batched_wxyzs=np.tile([1.0, 0, 0, 0], (n, 1)),
                batched_positions=np.zeros((n, 3)), batched_colors=np.full((n, 3), 128, np.uint8),
                lod="off", **kw)
            self._nodes[f"{side}/spring"] = sc.add_mesh_simple(
                f"{root}/spring", geom.spring.rest_vertices.astype(np.float32),
                geom.spring.faces.astype(np.uint32), color=SPRING_COLOR, **kw)
            if geom.module is not None:
                self._nodes[f"{side}/module"] = sc.add_mesh_simple(
                    f"{root}/module", geom.module.rest_vertices.astype(np.float32),
                    geom.module.faces.astype(np.uint32), color=MODULE_COLOR, opacity=0.55,
                    side="double", **kw)
            self._nodes[f"{side}/wire"] = sc.add_line_segments(
                f"{root}/wire", np.zeros((1, 2, 3), np.float32), colors=WIRE_COLOR,
                thickness=2.0)
            self._nodes[f"{side}/arrow"] = sc.add_arrows(
                f"{root}/arrow", np.zeros((1, 2, 3), np.float32), colors=ARROW_COLOR,
                shaft_radius=0.0008, head_radius=0.002, head_length=0.004)
            top = geom.design.spring.l_s0 + 0.012
            self._nodes[f"{side}/label"] = sc.add_label(f"{root}/label", label,
                                                        position=(0.0, 0.0, top))

    def set_labels(self, labels: tuple[str, str]) -> None:
        for side, text in zip(("jammed", "unjammed"), labels, strict=True):
            node = self._nodes.get(f"{side}/label")
            if node is not None and node.text != text:
                node.text = text

    def show(self, jammed: Pose, unjammed: Pose) -> None:
        """Move both assemblies to a pair of poses."""
        if self._geom is None:
            return
        with self._atomic():
            for side, pose in (("jammed", jammed), ("unjammed", unjammed)):
                sc = self._nodes[f"{side}/scales"]
                sc.batched_positions = pose.scale_positions.astype(np.float32)
                sc.batched_wxyzs = pose.scale_wxyzs.astype(np.float32)
                sc.batched_colors = pose.scale_colors
                self._nodes[f"{side}/spring"].vertices = pose.spring_vertices.astype(np.float32)
                if pose.module_vertices is not None and f"{side}/module" in self._nodes:
                    self._nodes[f"{side}/module"].vertices = pose.module_vertices.astype(
                        np.float32)
                w = pose.wire_points.astype(np.float32)
                self._nodes[f"{side}/wire"].points = np.stack([w[:-1], w[1:]], axis=1)
                length = min(ARROW_MAX, ARROW_M_PER_N * pose.force_N)
                tip = pose.force_origin + pose.force_direction * max(length, 1e-4)
                self._nodes[f"{side}/arrow"].points = np.array(
                    [[pose.force_origin, tip]], dtype=np.float32)

    @property
    def scale_handle(self) -> Any:
        """The jammed assembly's batched scale mesh (tests read its poses)."""
        return self._nodes.get("jammed/scales")
