"""The 3D scene in-process. Issue 16.8: the tension wire is drawn threading the scales: the
wire the scene draws passes through the bore of every scale the scene draws (a void in the
scale's solid with the scale's material on both sides of it), in order along the spring,
straight and bent, from the base to the tip; and the scales are see-through, so it shows.
So does each module's wire in arm mode."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from scalejam_app.arm_scene import ArmScene
from scalejam_app.scene import FAST_MESH, SceneView

from scalejam_core import get_preset
from scalejam_core.arm import Arm, ArmModule, run_arm
from scalejam_core.geometry import build_geometry, pose_at


def _rotations(wxyz: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotation matrices of unit quaternions (w, x, y, z)."""
    w, x, y, z = np.asarray(wxyz, float).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], axis=-2)


def _winding(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The generalised winding number of a closed mesh at each point: 1 inside, 0 outside."""
    out = np.empty(len(points))
    tri = vertices[faces]  # (F, 3, 3)
    for i, p in enumerate(points):
        a, b, c = (tri[:, j] - p for j in range(3))
        la, lb, lc = (np.linalg.norm(v, axis=1) for v in (a, b, c))
        num = np.einsum("ij,ij->i", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc
               + np.einsum("ij,ij->i", a, c) * lb + np.einsum("ij,ij->i", b, c) * la)
        out[i] = 2.0 * np.arctan2(num, den).sum() / (4.0 * np.pi)
    return out


@pytest.mark.parametrize(("preset", "extension", "theta"), [
    ("tension", 0.0, None), ("tension", 0.012, None), ("bending-bent", 0.0, None),
    ("bending-bent", 0.0, 1.2)])
def test_the_drawn_wire_threads_every_drawn_scales_bore(viser_server, preset, extension, theta):
    geom = build_geometry(get_preset(preset).design)
    view = SceneView(viser_server.scene, contextlib.nullcontext, fast=True)
    view.build(geom, ("jammed", "unjammed"))
    pose = pose_at(geom, extension=extension, theta=theta)
    view.show(pose, pose, (10.0, 0.0))
    scales, wire = view.scale_handle, view.wire_handle
    assert scales.opacity is not None and scales.opacity < 1.0  # see-through: the wire shows
    assert wire.visible
    _assert_threads(np.asarray(wire.points, float), scales, geom)


def _assert_threads(segs: np.ndarray, scales, geom) -> None:
    """``segs``, a wire as drawn, threads the bore of each scale of ``scales`` (a batched mesh
    of ``geom``'s scale, in the wire's frame), in order from the base to the tip."""
    # first the free length from the first scale down below the base, where it is pulled
    chain = segs[1:]
    assert np.allclose(segs[0, 0], chain[0, 0])
    assert segs[0, 1, 2] < min(0.0, chain[:, :, 2].min())
    assert np.allclose(chain[1:, 0], chain[:-1, 1])  # one unbroken polyline
    points = np.concatenate([chain[:, 0], chain[-1:, 1]])
    n = geom.n_scales
    assert points.shape == (3 * n, 3)  # entry, middle and exit of every scale's bore
    # each scale's three points, in that scale's own frame as drawn
    R = _rotations(scales.batched_wxyzs)
    pos = np.asarray(scales.batched_positions, float)
    local = np.einsum("kji,kpj->kpi", R, points.reshape(n, 3, 3) - pos[:, None, :])
    verts, faces = geom.scale.rest_vertices, geom.scale.faces
    assert np.all(_winding(local.reshape(-1, 3), verts, faces) < 0.5)  # in the bore, not in it
    # across the bore (radially in the scale's wall) the scale's material is on both sides
    st, sc = geom.settings, geom.design.scales
    r_b = min(st.bore_radius, 0.25 * (sc.r_o - sc.r_i))
    radial = np.array([0.0, np.cos(st.bore_angle), np.sin(st.bore_angle)])
    mid = local[:, 1]
    for side in (-1.5, 1.5):
        assert np.all(_winding(mid + side * r_b * radial, verts, faces) > 0.5)
    # in order along the spring: from the base (the first scale) up to the tip (the last)
    step = np.linalg.norm(np.diff(points, axis=0), axis=1)
    assert step.max() <= 0.51 * np.linalg.norm(np.diff(pos, axis=0), axis=1).min()


def test_each_arm_modules_wire_threads_its_scales_and_pulls_with_its_tension(viser_server):
    """Issue 16.8 in arm mode: each module draws its own wire through its own scales' bores,
    pulled (the arrow below its base) only where its wire is tensioned."""
    arm = Arm((ArmModule(f_t=2.0), ArmModule(f_t=0.0), ArmModule(f_t=1.5)))
    r = run_arm(arm)
    geoms = [build_geometry(arm.design(i), FAST_MESH) for i in range(3)]
    scene = ArmScene(viser_server.scene, contextlib.nullcontext)
    for index in (0, r.t.size // 3):  # built at the first instant, then only moved
        scene.show(geoms, r, index, fast=True)
        for k, geom in enumerate(geoms):
            segs, pulled = scene.wire(k)
            _assert_threads(segs, scene.scale_handle(k), geom)
            assert pulled == (arm.modules[k].f_t > 0.0)
