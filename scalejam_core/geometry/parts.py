"""The parts: one jagged scale, the flat-wire spring, the STIFF-FLOP module, the tension wire.

Built once per geometry from the same ``Design`` the model uses; :mod:`.pose` then only moves
them. Sizes are SI; every display-only choice (tooth count, bore size, module size, mesh
resolution) is a named field of :class:`MeshSettings`, labelled as an assumption where the paper
is silent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from ..parameters import Design, initial_bend
from .frames import axis_frame, helix
from .sweep import Complex, extrude_faces, polar_complex

__all__ = ["Geometry", "MeshSettings", "build_geometry", "scale_count", "tooth_height"]


@dataclass(frozen=True)
class MeshSettings:
    """Display and printing choices. None of these is in the paper."""

    teeth: int = 6  # teeth per scale end face (assumption: the paper's figure is missing)
    bore_radius: float = 0.3e-3  # tension-wire bore half-width [m] (assumption: thin wire)
    bore_angle: float = math.pi / 2  # where the bore sits around the scale (toward +w) [rad]
    module_clearance: float = 0.5e-3  # gap between the module and the scales [m] (assumption)
    lumen_fraction: float = 0.15  # module lumen radius / module radius (assumption)
    angular_per_tooth: int = 8  # mesh resolution around a scale, per tooth
    scale_slices: int = 12  # mesh slices along a scale
    spring_per_turn: int = 96  # spring samples per coil turn
    module_angular: int = 48
    module_slices: int = 24

    def __post_init__(self) -> None:
        if not (isinstance(self.teeth, int) and 1 <= self.teeth <= 64):
            raise ValueError(f"teeth = {self.teeth!r} must be a whole number in [1, 64]")
        if not (self.angular_per_tooth >= 2 and self.angular_per_tooth % 2 == 0):
            raise ValueError(f"angular_per_tooth = {self.angular_per_tooth} must be even, >= 2")


def scale_count(design: Design) -> int:
    """n_sc = 2 pi n_c / phi_sc (Table 1), rounded to whole scales."""
    n = 2.0 * math.pi * design.spring.n_c / design.scales.phi_sc
    return max(1, round(n))


def tooth_height(design: Design, teeth: int) -> float:
    """Sawtooth height [m] at the mean face radius for flank slope alpha.

    alpha = 90 deg is a flat face (MODEL.md section 4), so the flank rises at 90 deg - alpha from
    the face plane over half a tooth pitch: H = cot(alpha) pi r_m / teeth.
    """
    sc = design.scales
    r_m = 0.5 * (sc.r_o + sc.r_i)
    return math.cos(sc.alpha) / math.sin(sc.alpha) * math.pi * r_m / teeth


def _sawtooth(psi: np.ndarray, teeth: int) -> np.ndarray:
    """0 at the valleys psi = 2 pi j / teeth, 1 at the peaks half-way between."""
    x = psi * teeth / (2.0 * math.pi)
    return 1.0 - np.abs(2.0 * (x - np.floor(x)) - 1.0)


@dataclass(frozen=True, eq=False)
class Part:
    """A mesh whose vertices are ``map(params)``: faces fixed, vertices recomputed per pose.

    ``used`` picks, from the full (slice, node) grid a pose computes, the vertices the faces
    reference (an extrusion's interior nodes between its caps are not).
    """

    faces: np.ndarray  # (F, 3) into the used vertices
    rest_vertices: np.ndarray  # (V, 3)
    used: np.ndarray  # (V,) indices into the full grid

    @classmethod
    def compact(cls, faces: np.ndarray, grid_vertices: np.ndarray) -> Part:
        faces = _oriented(faces, grid_vertices)
        used, inverse = np.unique(faces, return_inverse=True)
        return cls(faces=inverse.reshape(faces.shape), rest_vertices=grid_vertices[used],
                   used=used)

    def mesh(self, vertices: np.ndarray | None = None) -> trimesh.Trimesh:
        v = self.rest_vertices if vertices is None else vertices
        return trimesh.Trimesh(vertices=v, faces=self.faces, process=False)


@dataclass(frozen=True, eq=False)
class Geometry:
    """Everything the scene needs for one design geometry, at rest."""

    design: Design
    settings: MeshSettings
    n_scales: int
    phi_scale: float  # coil angle per scale (2 pi n_c / n_scales) [rad]
    scale: Part  # one scale, in its own frame: x = helix tangent, y = radial, z = t x u
    scale_phi_mid: np.ndarray  # coil angle of each scale's frame origin [rad]
    spring_complex: Complex
    spring_phi: np.ndarray  # coil angles of the spring's slices
    spring: Part
    module_complex: Complex | None  # None in tension: the paper's tension test has no module
    module_xi: np.ndarray | None
    module: Part | None
    wire_local: np.ndarray  # bore centre points of one scale, in its frame (3, 3)
    module_radius: float


def _oriented(faces: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    m = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    return faces[:, ::-1].copy() if m.volume < 0 else faces


def _scale_part(design: Design, st: MeshSettings, phi_scale: float
                ) -> tuple[Part, np.ndarray]:
    sp, sc = design.spring, design.scales
    r_m = 0.5 * (sc.r_o + sc.r_i)
    r_b = min(st.bore_radius, 0.25 * (sc.r_o - sc.r_i))
    half = r_b / r_m  # angular half-width of the bore
    n_ang = st.teeth * st.angular_per_tooth
    angles = np.linspace(0.0, 2.0 * math.pi, n_ang, endpoint=False)
    bore_edges = np.array([st.bore_angle - half, st.bore_angle + half]) % (2 * math.pi)
    angles = np.unique(np.concatenate([angles, bore_edges]))
    radii = np.array([sc.r_i, r_m - r_b, r_m + r_b, sc.r_o])
    lo, hi = bore_edges

    def keep(i: int, j: int) -> bool:
        a = angles[j]
        inside = (lo <= a < hi) if lo < hi else (a >= lo or a < hi)
        return not (i == 1 and inside)

    cx = polar_complex(radii, angles, keep)
    rest_len = sp.l_s0
    ell = math.hypot(rest_len / (2 * math.pi * sp.n_c), sp.d_s / 2)  # arc length per radian
    g = tooth_height(design, st.teeth) * _sawtooth(cx.nodes[:, 1], st.teeth) / ell
    xi = np.linspace(0.0, 1.0, st.scale_slices)
    # coil angle of every (slice, node): the frame origin (mid-arc, teeth ignored) is phi = 0
    phi = (-0.5 * phi_scale + g[None, :] + xi[:, None] * phi_scale).ravel()
    rho = np.tile(cx.nodes[:, 0], xi.size)[:, None]
    psi = np.tile(cx.nodes[:, 1], xi.size)[:, None]
    # place on a rest helix centred so that phi = 0 is mid-coil (any phi works: screw symmetry)
    c, _, u, w = helix(phi + math.pi * sp.n_c, rest_len, 0.0, sp.n_c, sp.d_s / 2)
    world = c + rho * (np.cos(psi) * u + np.sin(psi) * w)
    c0, t0, u0, w0 = helix(np.array([math.pi * sp.n_c]), rest_len, 0.0, sp.n_c, sp.d_s / 2)
    R0 = np.stack([t0[0], u0[0], w0[0]], axis=-1)  # columns: world from scale
    local = (world - c0[0]) @ R0
    part = Part.compact(extrude_faces(cx, xi.size), local)
    # the bore centreline at the start, middle and end of the scale, in the scale frame
    gb = tooth_height(design, st.teeth) * _sawtooth(np.array([st.bore_angle]), st.teeth)[0] / ell
    phib = -0.5 * phi_scale + gb + np.array([0.0, 0.5, 1.0]) * phi_scale
    cb, _, ub, wb = helix(phib + math.pi * sp.n_c, rest_len, 0.0, sp.n_c, sp.d_s / 2)
    bore = cb + r_m * (math.cos(st.bore_angle) * ub + math.sin(st.bore_angle) * wb)
    return part, (bore - c0[0]) @ R0


def _spring_complex(design: Design) -> Complex:
    sp = design.spring
    nodes = np.array([[-sp.h / 2, -sp.w / 2], [sp.h / 2, -sp.w / 2], [sp.h / 2, sp.w / 2],
                      [-sp.h / 2, sp.w / 2]])  # (along u: h, along w: w)
    return Complex(nodes=nodes, cells=np.array([[0, 1, 2, 3]]))


def spring_vertices(design: Design, cx: Complex, phi: np.ndarray, length: float,
                    theta: float) -> np.ndarray:
    """The flat wire swept along the helix of a given axis length and bending angle."""
    c, _, u, w = helix(phi, length, theta, design.spring.n_c, design.spring.d_s / 2)
    a, b = cx.nodes[:, 0], cx.nodes[:, 1]
    v = np.empty((phi.size, a.size, 3))
    for j in range(a.size):  # four corners: cheaper than a broadcast of (n, 4, 3) products
        v[:, j, :] = c + a[j] * u + b[j] * w
    return v.reshape(-1, 3)


def _module_complex(radius: float, st: MeshSettings) -> Complex:
    lumen = st.lumen_fraction * radius
    angles = np.linspace(0.0, 2 * math.pi, st.module_angular, endpoint=False)
    half = math.radians(25.0)
    centres = np.radians([90.0, 210.0, 330.0])  # three chambers at 120 deg
    edges = np.concatenate([(centres - half) % (2 * math.pi), (centres + half) % (2 * math.pi)])
    angles = np.unique(np.concatenate([angles, edges]))
    radii = np.array([lumen, 0.35 * radius, 0.75 * radius, radius])

    def keep(i: int, j: int) -> bool:
        if i != 1:
            return True
        a = angles[j]
        d = np.abs((a - centres + math.pi) % (2 * math.pi) - math.pi)  # to each chamber centre
        return not bool(np.any(d < half - 1e-12))

    return polar_complex(radii, angles, keep)


def module_vertices(cx: Complex, xi: np.ndarray, length: float, theta: float) -> np.ndarray:
    """The module's soft body bent with the spring axis (constant curvature).

    A cross-section point (a, b) = rho (cos psi, sin psi) sits at p(s) + a N(s) + b B; with
    N = (cos ks, 0, -sin ks) and B = y this is written out by component.
    """
    p, _, N, _ = axis_frame(xi * length, length, theta)
    a = cx.nodes[:, 0] * np.cos(cx.nodes[:, 1])
    b = cx.nodes[:, 0] * np.sin(cx.nodes[:, 1])
    v = np.empty((xi.size, a.size, 3))
    v[:, :, 0] = p[:, 0, None] + N[:, 0, None] * a[None, :]
    v[:, :, 1] = b[None, :]
    v[:, :, 2] = p[:, 2, None] + N[:, 2, None] * a[None, :]
    return v.reshape(-1, 3)


def build_geometry(design: Design, settings: MeshSettings | None = None) -> Geometry:
    """Build every part at rest. Rebuild only when a geometry parameter changes."""
    st = settings or MeshSettings()
    sp = design.spring
    n_sc = scale_count(design)
    phi_scale = 2.0 * math.pi * sp.n_c / n_sc
    scale, wire_local = _scale_part(design, st, phi_scale)
    cx_s = _spring_complex(design)
    spring_phi = np.linspace(0.0, 2 * math.pi * sp.n_c, max(8, round(st.spring_per_turn * sp.n_c)))
    sv = spring_vertices(design, cx_s, spring_phi, sp.l_s0, 0.0)
    spring = Part.compact(extrude_faces(cx_s, spring_phi.size), sv)
    module_radius = sp.d_s / 2 - design.scales.r_o - st.module_clearance
    cx_m = xi = module = None
    if design.load.kind == "bending" and module_radius > 0:
        cx_m = _module_complex(module_radius, st)
        xi = np.linspace(0.0, 1.0, st.module_slices)
        theta_0 = initial_bend(sp.l_s0, design.module.r_0)
        mv = module_vertices(cx_m, xi, sp.l_s0, theta_0)
        module = Part.compact(extrude_faces(cx_m, xi.size), mv)
    return Geometry(
        design=design, settings=st, n_scales=n_sc, phi_scale=phi_scale, scale=scale,
        scale_phi_mid=(np.arange(n_sc) + 0.5) * phi_scale, spring_complex=cx_s,
        spring_phi=spring_phi, spring=spring, module_complex=cx_m, module_xi=xi, module=module,
        wire_local=wire_local, module_radius=max(module_radius, 0.0),
    )


def scale_frames(geom: Geometry, length: float, theta: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, 3) and rotation matrices (n, 3, 3) of the scales on the posed helix."""
    sp = geom.design.spring
    c, t, u, w = helix(geom.scale_phi_mid, length, theta, sp.n_c, sp.d_s / 2)
    return c, np.stack([t, u, w], axis=-1)

