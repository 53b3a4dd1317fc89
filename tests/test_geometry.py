"""Geometry: one printable scale, the chain on the deformed helix, bending, poses and export."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import trimesh

from scalejam_core import compare, get_preset
from scalejam_core.geometry import (
    MeshSettings,
    build_geometry,
    export_part,
    pose_at,
    pose_from_result,
    scale_count,
    tooth_height,
)
from scalejam_core.geometry.export import part_mesh
from scalejam_core.geometry.frames import helix


@pytest.fixture(scope="module")
def tension():
    p = get_preset("tension")
    return p, build_geometry(p.design)


@pytest.fixture(scope="module")
def bent():
    p = get_preset("bending-bent")
    return p, build_geometry(p.design)


def _posed_scale_vertices(geom, pose):
    w, x, y, z = pose.scale_wxyzs.T
    R = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], axis=-2)
    return np.einsum("kij,vj->kvi", R, geom.scale.rest_vertices) + pose.scale_positions[:, None]


# --- one scale -----------------------------------------------------------------------------------
@pytest.mark.parametrize("teeth", [1, 6, 11])
def test_scale_is_watertight_and_printable(tension, teeth):
    p, _ = tension
    g = build_geometry(p.design, MeshSettings(teeth=teeth))
    m = g.scale.mesh()
    assert m.is_watertight and m.is_winding_consistent and m.volume > 0
    assert m.euler_number == -2  # a solid ring with one bore through it: genus 2


def test_scale_volume_matches_the_analytic_solid(tension):
    p, g = tension
    sp, sc = p.design.spring, p.design.scales
    r_b = min(g.settings.bore_radius, 0.25 * (sc.r_o - sc.r_i))
    arc = g.phi_scale * math.hypot(sp.l_s0 / (2 * math.pi * sp.n_c), sp.d_s / 2)
    # annulus area x arc length at the coil radius, less the bore (a 2 r_b x 2 r_b polar sector:
    # area 1/2 ((r_m + r_b)^2 - (r_m - r_b)^2) (2 r_b / r_m) = 4 r_b^2); the teeth need no
    # correction: both end faces carry the same sawtooth, so each column keeps its arc length.
    analytic = (math.pi * (sc.r_o**2 - sc.r_i**2) - 4 * r_b**2) * arc
    assert g.scale.mesh().volume == pytest.approx(analytic, rel=0.02)


def test_scale_cross_section_matches_r_o(tension):
    p, g = tension
    sc = p.design.scales
    sp = p.design.spring
    v = g.scale.rest_vertices
    # distance of every vertex from the helix centreline, sampled densely in the scale's frame
    phi = np.linspace(-g.phi_scale, g.phi_scale, 4001) + np.pi * sp.n_c
    c = helix(phi, sp.l_s0, 0.0, sp.n_c, sp.d_s / 2)[0]
    c0, t0, u0, w0 = helix(np.array([np.pi * sp.n_c]), sp.l_s0, 0.0, sp.n_c, sp.d_s / 2)
    line = (c - c0[0]) @ np.stack([t0[0], u0[0], w0[0]], axis=-1)
    dist = np.min(np.linalg.norm(v[:, None, :] - line[None, :, :], axis=-1), axis=1)
    assert dist.max() == pytest.approx(sc.r_o, rel=0.01)
    assert dist.min() == pytest.approx(sc.r_i, rel=0.01)
    ext = g.scale.mesh().extents
    assert ext[2] == pytest.approx(2 * sc.r_o, rel=0.01)  # across the coil, along t x u
    assert 2 * sc.r_o < ext[1] < 2 * sc.r_o + 0.1 * p.design.spring.d_s  # plus the arc's sag


def test_tooth_height_follows_alpha(tension):
    p, _ = tension
    assert tooth_height(p.design.replace(alpha=math.pi / 2), 6) == pytest.approx(0.0, abs=1e-18)
    r_m = 0.5 * (2.35e-3 + 0.8e-3)
    assert tooth_height(p.design, 6) == pytest.approx(math.pi * r_m / 6 / math.tan(math.radians(50)))


# --- chain layout --------------------------------------------------------------------------------
def test_scale_count_is_2_pi_n_c_over_phi_sc(tension, bent):
    for p, g in (tension, bent):
        d = p.design
        assert g.n_scales == scale_count(d) == round(2 * math.pi * d.spring.n_c / d.scales.phi_sc)
    assert tension[1].n_scales == 36 and bent[1].n_scales == 60  # 3 and 5 turns of 30 deg


@pytest.mark.parametrize("extension", [0.0, 0.004, 0.02])
def test_scale_centres_lie_on_the_deformed_helix(tension, extension):
    p, g = tension
    sp = p.design.spring
    pose = pose_at(g, extension=extension)
    length = sp.l_s0 + extension
    # independent: a straight helix x = R cos phi, y = R sin phi, z = L phi / (2 pi n_c)
    phi = (np.arange(g.n_scales) + 0.5) * g.phi_scale
    expected = np.stack([sp.d_s / 2 * np.cos(phi), sp.d_s / 2 * np.sin(phi),
                         length * phi / (2 * np.pi * sp.n_c)], axis=-1)
    np.testing.assert_allclose(pose.scale_positions, expected, rtol=0, atol=1e-9)


def test_neighbouring_scales_touch_face_to_face_at_rest(tension):
    p, g = tension
    pose = pose_at(g)
    v = _posed_scale_vertices(g, pose)
    # the caps are the first and last grid slices; compaction keeps their order
    n_grid = (g.scale.used.max() + 1) // g.settings.scale_slices
    first = g.scale.used < n_grid
    last = g.scale.used >= (g.settings.scale_slices - 1) * n_grid
    end_faces, start_faces = v[:-1][:, last], v[1:][:, first]
    assert first.sum() == last.sum() == n_grid
    gap = np.linalg.norm(end_faces - start_faces, axis=-1).max()
    arc = g.phi_scale * math.hypot(p.design.spring.l_s0 / (6 * math.pi), p.design.spring.d_s / 2)
    assert gap < 0.01 * arc
    assert gap < 1e-9  # in fact they coincide: the rest helix is a screw


# --- bending -------------------------------------------------------------------------------------
# up to L / R = 1.83 rad: past it the axis bends tighter than the coil radius and the helix
# around it overlaps itself (the display shows it; no distance to a circle is then defined)
@pytest.mark.parametrize("theta", [1e-12, 0.3, 1.1667, 1.8])
def test_scale_centres_keep_their_distance_from_the_bent_axis(bent, theta):
    p, g = bent
    L, R = p.design.spring.l_s0, p.design.spring.d_s / 2
    pose = pose_at(g, theta=theta)
    rho = L / theta  # the axis is a circle of radius rho centred at (rho, 0, 0) in the x-z plane
    x, y, z = pose.scale_positions.T
    dist = np.hypot(np.hypot(x - rho, z) - rho, y)
    np.testing.assert_allclose(dist, R, rtol=0, atol=1e-9 * max(1.0, rho))


def test_tip_frame_matches_constant_curvature(bent):
    p, g = bent
    L = p.design.spring.l_s0
    theta = 1.3
    pose = pose_at(g, theta=theta)
    rho = L / theta
    np.testing.assert_allclose(pose.force_origin, [rho * (1 - math.cos(theta)), 0.0,
                                                   rho * math.sin(theta)], atol=1e-15)
    # the spring's last slice is centred on the tip, in the plane normal to the tip tangent
    end = pose.spring_vertices[-4:].mean(axis=0)
    T = np.array([math.sin(theta), 0.0, math.cos(theta)])
    off = end - pose.force_origin
    assert np.linalg.norm(off) == pytest.approx(p.design.spring.d_s / 2, rel=1e-6)
    assert abs(off @ T) < 1e-9


def test_straight_module_has_no_nan(bent):
    p, _ = bent
    g = build_geometry(p.design.replace(r_0=math.inf))
    pose = pose_at(g, theta=0.0)
    for a in (pose.scale_positions, pose.scale_wxyzs, pose.spring_vertices, pose.module_vertices,
              pose.wire_points, pose.force_direction):
        assert np.isfinite(a).all()
    np.testing.assert_allclose(pose.force_direction, [1.0, 0.0, 0.0], atol=1e-12)
    assert g.module.mesh().is_watertight


def test_module_fills_the_inner_envelope(bent):
    p, g = bent
    d = p.design
    assert g.module_radius == pytest.approx(d.spring.d_s / 2 - d.scales.r_o - 0.5e-3)
    m = g.module.mesh()
    assert m.is_watertight and m.volume > 0
    assert m.euler_number == -6  # a solid cylinder with a lumen and three chambers: genus 4


# --- poses ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["tension", "bent"])
def test_poses_are_unit_and_continuous_over_a_cycle(request, which):
    p, g = request.getfixturevalue(which)
    res = compare(p.design, p.protocol).jammed
    poses = [pose_from_result(g, res, i) for i in range(res.t.size)]
    q = np.stack([ps.scale_wxyzs for ps in poses])
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-12)
    dq = np.abs(np.einsum("tkj,tkj->tk", q[1:], q[:-1]))  # |cos| of half the rotation step
    assert np.arccos(np.clip(dq, -1, 1)).max() < 0.01  # no step rotates a scale by > 1 deg
    pos = np.stack([ps.scale_positions for ps in poses])
    assert np.linalg.norm(np.diff(pos, axis=0), axis=-1).max() < 0.005 * p.design.spring.d_s
    for ps in poses:
        assert np.isfinite(ps.spring_vertices).all() and ps.scale_colors.dtype == np.uint8


def test_colours_follow_the_scale_state(tension):
    p, g = tension
    cmp = compare(p.design, p.protocol)
    res = cmp.jammed
    slip = int(np.flatnonzero(res.slipping)[0])
    stick = pose_from_result(g, res, 1)
    assert (stick.scale_utilisation < 1).all()
    assert not np.array_equal(stick.scale_colors[0], pose_from_result(g, res, slip).scale_colors[0])
    free = pose_from_result(g, cmp.unjammed, 500)
    assert (free.scale_colors == free.scale_colors[0]).all()


def test_pose_index_is_checked(tension):
    p, g = tension
    res = compare(p.design, p.protocol).jammed
    with pytest.raises(ValueError, match="index"):
        pose_from_result(g, res, res.t.size)


# --- export --------------------------------------------------------------------------------------
def test_exported_stl_reloads_as_the_same_mesh(tension, tmp_path):
    _, g = tension
    path = export_part(g, "scale", tmp_path / "scale.stl")
    back = trimesh.load(path)
    ours = g.scale.mesh()
    assert back.is_watertight
    assert len(back.faces) == len(ours.faces)
    assert len(back.vertices) == len(ours.vertices)
    np.testing.assert_allclose(np.sort(back.vertices, axis=0), np.sort(ours.vertices * 1e3, axis=0),
                               rtol=0, atol=1e-5)  # mm, float32 in the file
    assert back.volume == pytest.approx(ours.volume * 1e9, rel=1e-5)


@pytest.mark.parametrize("fmt", ["glb", "obj"])
def test_assembly_exports(bent, tmp_path, fmt):
    _, g = bent
    path = export_part(g, "assembly", tmp_path / f"a.{fmt}")
    assert path.stat().st_size > 10_000
    assert len(part_mesh(g, "assembly").faces) > g.n_scales * len(g.scale.faces)


def test_export_refuses_bad_requests(tension, tmp_path):
    _, g = tension
    with pytest.raises(ValueError, match="format"):
        export_part(g, "scale", tmp_path / "x.ply")
    with pytest.raises(ValueError, match="module"):
        export_part(g, "module", tmp_path / "m.stl")
    with pytest.raises(ValueError, match="does not exist"):
        export_part(g, "scale", tmp_path / "nope" / "x.stl")


def test_helix_frame_is_orthonormal_and_seamless():
    phi = np.linspace(0, 10 * np.pi, 5001)
    for theta in (0.0, 0.7, 2.9):
        _, t, u, w = helix(phi, 0.035, theta, 5, 0.0191)
        for a, b in ((t, u), (t, w), (u, w)):
            np.testing.assert_allclose(np.einsum("ij,ij->i", a, b), 0, atol=1e-12)
        for a in (t, u, w):
            np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1, atol=1e-12)
            assert np.linalg.norm(np.diff(a, axis=0), axis=1).max() < 0.01  # no seam, no flips


def test_cli_export_mesh(tmp_path, capsys):
    from scalejam_core.cli import main

    out = tmp_path / "s.stl"
    assert main(["export-mesh", "--part", "scale", "--out", str(out)]) == 0
    assert trimesh.load(out).is_watertight
    assert main(["export-mesh", "--part", "assembly", "--preset", "bending-bent", "--state",
                 "peak", "--format", "glb", "--out", str(tmp_path / "a.glb")]) == 0
    assert main(["export-mesh", "--part", "module", "--out", str(tmp_path / "m.stl")]) == 2
    assert "no module" in capsys.readouterr().err


def test_a_scales_colour_follows_the_runs_own_friction_on_shared_meshes():
    """The explorer's mesh cache keys on what the meshes depend on, not friction: a geometry
    built for mu_s = 0.015 serves a run at 0.06. Passed the run's design, the pose colours
    the scales by that run's utilisation (Eq. 4 with its own mu_s), as a geometry built for
    it does; without it, by the mesh's (the explorer's colours were off after a mu_s change,
    in the shared viewers of presenter mode and in the review's explored states)."""
    p = get_preset("tension")
    low = dataclasses.replace(p.design, friction=dataclasses.replace(p.design.friction,
                                                                      mu_s=0.015))
    high = dataclasses.replace(p.design, friction=dataclasses.replace(p.design.friction,
                                                                       mu_s=0.06))
    res = compare(high, p.protocol).jammed
    coarse = MeshSettings(angular_per_tooth=2, scale_slices=3)
    shared, own = build_geometry(low, coarse), build_geometry(high, coarse)
    i = int(res.metrics.break_index) // 2  # loading, before the first slip: sticking
    right = pose_from_result(own, res, i).scale_colors
    assert np.array_equal(pose_from_result(shared, res, i, design=high).scale_colors, right)
    assert not np.array_equal(pose_from_result(shared, res, i).scale_colors, right)
