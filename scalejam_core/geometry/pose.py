"""Posing the parts from a model result at one time index: the per-frame work of animation.

Only vertex positions of the deforming parts (spring, module) and the rigid scales' poses
change; faces never do. Scales are coloured by the scale element's state; the arrow shows the
applied force.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..parameters import Design, initial_bend
from ..results import ScaleState, SimulationResult
from .frames import axis_frame, matrix_to_wxyz, rotate_about_x
from .parts import Geometry, module_vertices, scale_frames, spring_vertices

__all__ = ["STATE_COLORS", "Pose", "pose_at", "pose_from_result"]

# sRGB per scale state; sticking scales blend from STICK_LOW to STICK_HIGH as they near the break.
# (a saturated blue: the pale 70, 130, 200 washed out against the grey spring under the
# environment map)
STICK_LOW = np.array([25, 90, 200], dtype=np.float64)
STICK_HIGH = np.array([245, 170, 40], dtype=np.float64)
STATE_COLORS = {
    ScaleState.RIDE_UP: np.array([220, 40, 40], dtype=np.uint8),
    ScaleState.SLIDE_DOWN: np.array([200, 60, 160], dtype=np.uint8),
    ScaleState.FREE: np.array([150, 150, 150], dtype=np.uint8),
}


@dataclass(frozen=True, eq=False)
class Pose:
    """Everything that moves, at one instant. World frame: the spring's base at the origin,
    its axis along +z at rest, bending toward +x."""

    scale_positions: np.ndarray  # (n, 3) [m]
    scale_wxyzs: np.ndarray  # (n, 4) unit quaternions, w first
    scale_colors: np.ndarray  # (n, 3) uint8
    scale_utilisation: np.ndarray  # (n,) flank force / static limit, 0..>1 (1 = breaking)
    spring_vertices: np.ndarray  # (V, 3)
    module_vertices: np.ndarray | None
    wire_points: np.ndarray  # (P, 3) polyline through the scales' bores
    force_origin: np.ndarray  # (3,) where the external force acts
    force_direction: np.ndarray  # (3,) unit, the direction the force pulls
    force_N: float
    axis_length: float  # [m]
    bending_angle: float  # [rad], 0 in tension


def _colors(state: int, util: np.ndarray) -> np.ndarray:
    if state in STATE_COLORS:
        return np.tile(STATE_COLORS[ScaleState(state)], (util.size, 1))
    f = np.clip(util, 0.0, 1.0)[:, None]
    return np.round(STICK_LOW + f * (STICK_HIGH - STICK_LOW)).astype(np.uint8)


@functools.lru_cache(maxsize=256)
def _shape(geom: Geometry, length: float, theta: float
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Scale frames, spring and module vertices for an axis length and angle (read-only).

    Cached: a change of wire tension or friction leaves the shape at an instant unchanged.
    """
    pos, R = scale_frames(geom, length, theta)
    spring = spring_vertices(geom.design, geom.spring_complex, geom.spring_phi, length,
                             theta)[geom.spring.used]
    mod = None
    if geom.module is not None:
        assert geom.module_complex is not None and geom.module_xi is not None  # with the module
        mod = module_vertices(geom.module_complex, geom.module_xi, length, theta)[geom.module.used]
    for a in (pos, R, spring, mod):
        if a is not None:
            a.setflags(write=False)
    return pos, R, spring, mod


def pose_at(geom: Geometry, *, extension: float = 0.0, theta: float | None = None,
            slider_offset: float = 0.0, state: int = ScaleState.STICK, utilisation: float = 0.0,
            force: float = 0.0, exaggeration: float = 1.0) -> Pose:
    """Pose for a state given directly: spring ``extension`` [m] (tension) or bending angle
    ``theta`` [rad] (bending; None = the design's rest angle), and the scale element's state."""
    d = geom.design
    sp = d.spring
    bending = d.load.kind == "bending"
    if not bending:
        length, th = sp.l_s0 + extension, 0.0
    else:
        length = sp.l_s0
        th = initial_bend(sp.l_s0, d.module.r_0) if theta is None else theta
    pos, R, spring, mod = _shape(geom, float(length), float(th))
    n = geom.n_scales
    if not bending and slider_offset != 0.0:
        # Eq. (2): the wire twists by 2 dl / d_s over its length; the slip s is what the
        # faces take, shared by the n contacts: scale k rolls by (k + 1/2) of one share.
        per_contact = 2.0 * slider_offset / sp.d_s / n
        R = rotate_about_x(R, exaggeration * per_contact * (np.arange(n) + 0.5))
    if bending:
        # Eq. (11): the torsion a scale's faces carry goes with cos(phi) around the coil.
        weight = np.abs(np.cos(geom.scale_phi_mid))
    else:
        weight = np.ones(n)
    util = max(utilisation, 0.0) * weight
    wire = (pos[:, None, :] + np.einsum("nij,pj->npi", R, geom.wire_local)).reshape(-1, 3)
    p_end, T_end, _, _ = axis_frame(np.array([length]), length, th)
    if bending:
        direction = _tip_direction(th)
    else:
        direction = T_end[0]
    sign = 1.0 if force >= 0 else -1.0
    return Pose(
        scale_positions=pos, scale_wxyzs=matrix_to_wxyz(R), scale_colors=_colors(state, util),
        scale_utilisation=util,
        spring_vertices=spring,
        module_vertices=mod, wire_points=wire, force_origin=p_end[0],
        force_direction=sign * direction, force_N=abs(float(force)), axis_length=length,
        bending_angle=th,
    )


def _tip_direction(theta: float) -> np.ndarray:
    """Unit tangent of the tip's path as theta grows: d/dtheta of L (f2(theta), 0, f1(theta))."""
    if abs(theta) < 1e-4:  # series; the truncated terms are below 1e-17
        d1, d2 = -theta / 3.0, 0.5 - theta * theta / 8.0
    else:
        c, s = math.cos(theta), math.sin(theta)
        d1 = (theta * c - s) / theta**2  # f1' with f1 = sin(t)/t
        d2 = (theta * s - (1.0 - c)) / theta**2  # f2' with f2 = (1 - cos t)/t
    v = np.array([d2, 0.0, d1])
    return v / np.linalg.norm(v)


def pose_from_result(geom: Geometry, result: SimulationResult, index: int,
                     exaggeration: float = 1.0, *, design: Design | None = None) -> Pose:
    """Pose at sample ``index`` of ``result``, a run of ``design`` (default ``geom.design``).

    Pass ``design`` when ``geom`` may have been built for another design with the same meshes
    (a cache keyed on what the meshes depend on): the scales' colours use the run's own
    friction.
    """
    n = result.t.size
    if not (isinstance(index, (int, np.integer)) and -n <= index < n):
        raise ValueError(f"index = {index!r} is out of range; valid [0, {n - 1}]")
    d = geom.design if design is None else design
    f_t = result.wire_tension_N
    state = int(result.state[index])
    util = 0.0
    if f_t > 0.0:
        # Eq. (4) normalised: i / (f_t (cos a + mu_s sin a)) + 1 = flank force / static limit
        a, mu = d.scales.alpha, d.friction.mu_s
        util = float(result.slip_indicator[index]) / (f_t * (math.cos(a) + mu * math.sin(a))) + 1
    theta = None if result.bending_angle is None else float(result.bending_angle[index])
    return pose_at(geom, extension=float(result.displacement[index]), theta=theta,
                   slider_offset=float(result.slider_offset[index]), state=state,
                   utilisation=util, force=float(result.force[index]),
                   exaggeration=exaggeration)

