"""The camera frames the module pair whole through a run (issue 16.6): every scale of both
assemblies, upright and at their largest stroke, projects inside the canvas, at the shapes
the explorer's canvas takes between its panels (1024 px to 5120 px windows), for the tension
and both bending presets. The bent unjammed spring leans toward +x by the most; an upright
framing cut it at the canvas' right edge at 1024 px. On ultrawide canvases the nearest scales
decide: a camera framed at the look-at's depth put them past the canvas' top and bottom."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scalejam_app.scene import FAST_MESH, FRAME_MARGIN, bounds, frame_camera, framing_poses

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
    """Each scale's centre and its r_o in +-x, +-y, +-z (the framing's own measure of a
    scale; the nearest, in -y, look the largest)."""
    r = geom.design.scales.r_o
    out = []
    for pair in pairs:
        for sign, pose in zip((-1.0, 1.0), pair, strict=True):
            c = pose.scale_positions + np.array([0.5 * sign * offset, 0.0, 0.0])
            out += [c + d for d in ([r, 0, 0], [-r, 0, 0], [0, r, 0], [0, -r, 0], [0, 0, r],
                                    [0, 0, -r])]
    return np.concatenate(out)


@pytest.fixture(scope="module", params=["bending-bent", "bending-straight", "tension"])
def run(request):
    s = Scenario.from_preset(request.param).with_steps(400)
    geom = build_geometry(s.design, FAST_MESH)
    cmp = s.run()
    return request.param, geom, 1.4 * s.design.spring.d_s, framing_poses(geom, cmp)


# The 3D canvas between the docked panels: 1024x768 (stacked, 680 x 768), 1400x900 (630 x 900),
# 1920x1080 (1150 x 1080), 2560x1440 (1790 x 1440), and the ultrawide 3440x1440 (2670 x 1440)
# and 5120x1440 (4350 x 1440), where the camera framed at the look-at's depth put the nearest
# scales past the canvas' top and bottom.
@pytest.mark.parametrize("aspect", [680 / 768, 630 / 900, 1150 / 1080, 1790 / 1440,
                                    2670 / 1440, 4350 / 1440])
def test_every_scale_is_inside_the_canvas_upright_and_at_the_largest_stroke(run, aspect):
    _, geom, offset, pairs = run
    cam = frame_camera(bounds(geom, offset, pairs), aspect, FOV)
    xy = _ndc(_reach(geom, offset, pairs), cam, aspect)
    assert np.abs(xy).max() <= 1.0, np.abs(xy).max(axis=0)


def test_the_bent_unjammed_spring_leans_out_of_the_upright_box(run):
    """The upright framing cut the bent unjammed spring at the canvas' right edge at 1024 px:
    its scales reach past the upright box in +x, and the framing's box holds them."""
    name, geom, offset, pairs = run
    upright, framed = bounds(geom, offset), bounds(geom, offset, pairs)
    x = _reach(geom, offset, pairs)[:, 0]
    if name == "bending-bent":  # the defect the poses fix
        assert x.max() > upright.x_mid + 0.5 * upright.width
    assert x.max() <= framed.x_mid + 0.5 * framed.width + 1e-12
    assert x.min() >= framed.x_mid - 0.5 * framed.width - 1e-12
    if name == "tension":  # nothing leans: the framing's box is the upright one
        assert framed.x_mid == pytest.approx(0.0, abs=1e-9)


def test_the_camera_comes_no_farther_than_the_margin_asks(run):
    """The least distance, not a loose one: some corner of the box's outline projects at
    exactly 1/FRAME_MARGIN of the canvas' half-size (else the camera could come closer)."""
    _, geom, offset, pairs = run
    b = bounds(geom, offset, pairs)
    for aspect in (680 / 768, 2670 / 1440):
        cam = frame_camera(b, aspect, FOV)
        corners = np.array([[b.x_mid + i * (0.5 * b.width - abs(j) * b.depth), j * b.depth,
                             b.z_mid + k * 0.5 * b.height]
                            for i in (-1, 1) for j in (-1, 0, 1) for k in (-1, 1)])
        assert np.abs(_ndc(corners, cam, aspect)).max() == pytest.approx(1.0 / FRAME_MARGIN)
