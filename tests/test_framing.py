"""The camera frames the module pair whole through a run (issue 16.6): every scale of both
assemblies, upright and at their largest stroke, projects inside the canvas, at the shapes
the explorer's canvas takes between its panels (1024 px to 2560 px windows), for the tension
and both bending presets. The bent unjammed spring leans toward +x
by the most; an upright framing cut it at the canvas' right edge at 1024 px."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scalejam_app.scene import FAST_MESH, bounds, frame_camera, framing_poses

from scalejam_core.geometry import build_geometry
from scalejam_core.scenario import Scenario

FOV = 1.0  # [rad] viser's default vertical field of view (the RecordingPage's too)


def _ndc(points: np.ndarray, camera, aspect: float) -> np.ndarray:
    """Normalised device x, y of ``points`` (n, 3) for a camera (position, look-at), +z up:
    inside the canvas where both are within [-1, 1]."""
    pos, look = (np.asarray(v, float) for v in camera)
    fwd = (look - pos) / np.linalg.norm(look - pos)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    rel = points - pos
    depth = rel @ fwd
    assert (depth > 0).all()  # all in front of the camera
    t = math.tan(0.5 * FOV)
    return np.stack([(rel @ right) / (depth * t * aspect), (rel @ up) / (depth * t)], -1)


def _reach(geom, offset, pairs) -> np.ndarray:
    """Each scale's centre and its r_o in +-x, +-z (the framing's own measure of a scale)."""
    r = geom.design.scales.r_o
    out = []
    for pair in pairs:
        for sign, pose in zip((-1.0, 1.0), pair, strict=True):
            c = pose.scale_positions + np.array([0.5 * sign * offset, 0.0, 0.0])
            out += [c + d for d in ([r, 0, 0], [-r, 0, 0], [0, 0, r], [0, 0, -r])]
    return np.concatenate(out)


@pytest.fixture(scope="module", params=["bending-bent", "bending-straight", "tension"])
def run(request):
    s = Scenario.from_preset(request.param).with_steps(400)
    geom = build_geometry(s.design, FAST_MESH)
    cmp = s.run()
    return request.param, geom, 1.4 * s.design.spring.d_s, framing_poses(geom, cmp)


# The 3D canvas between the docked panels: 1024x768 (stacked, 680 x 768), 1400x900 (630 x 900),
# 1920x1080 (1150 x 1080) and 2560x1440 (1790 x 1440).
@pytest.mark.parametrize("aspect", [680 / 768, 630 / 900, 1150 / 1080, 1790 / 1440])
def test_every_scale_is_inside_the_canvas_upright_and_at_the_largest_stroke(run, aspect):
    _, geom, offset, pairs = run
    cam = frame_camera(bounds(geom, offset, pairs), aspect, FOV)
    xy = _ndc(_reach(geom, offset, pairs), cam, aspect)
    assert np.abs(xy).max() <= 1.0, np.abs(xy).max(axis=0)


def test_the_upright_framing_cut_the_bent_unjammed_spring_at_1024_px(run):
    name, geom, offset, pairs = run
    aspect = 680 / 768
    upright = frame_camera(bounds(geom, offset), aspect, FOV)
    xy = _ndc(_reach(geom, offset, pairs), upright, aspect)
    if name == "bending-bent":  # the defect this framing fixes
        assert xy[:, 0].max() > 1.0
    if name == "tension":  # nothing leans: the framing is the upright one
        assert bounds(geom, offset, pairs)[3] == pytest.approx(0.0, abs=1e-9)
