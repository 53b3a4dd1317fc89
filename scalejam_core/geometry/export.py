"""Mesh export: one scale ready to print, or the posed spring, module or whole assembly.

STL and OBJ are written in millimetres (what slicers assume); GLB in metres (glTF's unit).
Files are written atomically (``scalejam_core.fileio.atomic_write``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

import numpy as np
import trimesh

from ..fileio import atomic_write
from .parts import Geometry
from .pose import Pose, pose_at
from .sweep import Complex, extrude_faces

__all__ = ["FORMATS", "PARTS", "export_bytes", "export_part", "part_mesh"]

PartName = Literal["scale", "spring", "module", "assembly"]
PARTS: tuple[str, ...] = ("scale", "spring", "module", "assembly")
FORMATS: tuple[str, ...] = ("stl", "glb", "obj")
WIRE_RADIUS = 0.15e-3  # [m] tension wire drawn in the assembly (assumption: thin steel wire)


def _quat_to_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], axis=-2)


def wire_tube(points: np.ndarray, radius: float = WIRE_RADIUS) -> trimesh.Trimesh:
    """A square tube along a polyline, with parallel-transported frames (no twist)."""
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-12])
    p = points[keep]
    t = np.gradient(p, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    ref = np.array([0.0, 0.0, 1.0]) if abs(t[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    n = np.empty_like(p)
    n[0] = np.cross(t[0], ref)
    n[0] /= np.linalg.norm(n[0])
    for i in range(1, len(p)):  # project the previous normal: parallel transport
        v = n[i - 1] - np.dot(n[i - 1], t[i]) * t[i]
        n[i] = v / np.linalg.norm(v)
    b = np.cross(t, n)
    cx = Complex(nodes=np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]) * radius,
                 cells=np.array([[0, 1, 2, 3]]))
    v = (p[:, None, :] + cx.nodes[None, :, 0, None] * n[:, None, :]
         + cx.nodes[None, :, 1, None] * b[:, None, :]).reshape(-1, 3)
    mesh = trimesh.Trimesh(vertices=v, faces=extrude_faces(cx, len(p)), process=False)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def part_mesh(geom: Geometry, part: PartName, pose: Pose | None = None) -> trimesh.Trimesh:
    """The mesh of ``part`` in metres: the scale in its own frame, the others posed."""
    if part == "scale":
        return geom.scale.mesh()
    pose = pose or pose_at(geom)
    if part == "spring":
        return geom.spring.mesh(pose.spring_vertices)
    if part == "module":
        if geom.module is None:
            raise ValueError("part = 'module' does not exist in the tension case (no module)")
        return geom.module.mesh(pose.module_vertices)
    if part != "assembly":
        raise ValueError(f"part = {part!r} is not one of: {', '.join(PARTS)}")
    R = _quat_to_matrix(pose.scale_wxyzs)
    v0 = geom.scale.rest_vertices
    scales = [trimesh.Trimesh(vertices=v0 @ R[k].T + pose.scale_positions[k],
                              faces=geom.scale.faces, process=False)
              for k in range(geom.n_scales)]
    parts = [*scales, geom.spring.mesh(pose.spring_vertices), wire_tube(pose.wire_points)]
    if geom.module is not None:
        parts.append(geom.module.mesh(pose.module_vertices))
    mesh = trimesh.util.concatenate(parts)
    assert isinstance(mesh, trimesh.Trimesh)
    return mesh


def export_bytes(geom: Geometry, part: PartName, fmt: str, pose: Pose | None = None) -> bytes:
    """``part`` as an stl, glb or obj file's content (STL and OBJ in mm, GLB in m)."""
    if fmt not in FORMATS:
        raise ValueError(f"format = {fmt!r} is not one of: {', '.join(FORMATS)}")
    mesh = part_mesh(geom, part, pose).copy()
    if fmt in ("stl", "obj"):
        mesh.apply_scale(1e3)  # millimetres for printing
    data = mesh.export(file_type=fmt)
    if isinstance(data, str):
        return data.encode()
    assert isinstance(data, bytes), type(data)  # one mesh exports as bytes, never a dict
    return data


def export_part(geom: Geometry, part: PartName, path: str | os.PathLike, fmt: str | None = None,
                pose: Pose | None = None) -> Path:
    """Write ``part`` to ``path`` as stl, glb or obj (from the suffix unless ``fmt`` is given)."""
    path = Path(path)
    fmt = (fmt or path.suffix.lstrip(".")).lower()
    return atomic_write(path, export_bytes(geom, part, fmt, pose))
