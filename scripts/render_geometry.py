"""Render the stretched and the bent assembly from the meshes to static/geometry.png.

    pip install -e '.[docs]' && python scripts/render_geometry.py

Offscreen matplotlib (Agg); no display or GPU needed. The scales are coloured by the model's
state at the jammed run's peak force (red: slipping, blue to amber: sticking, near the break).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from scalejam_core import compare, get_preset
from scalejam_core.geometry import build_geometry, pose_from_result
from scalejam_core.geometry.export import _quat_to_matrix, wire_tube


def _shade(tri: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-30
    light = np.array([0.4, -0.6, 0.7]) / np.linalg.norm([0.4, -0.6, 0.7])
    k = 0.35 + 0.65 * np.abs(n @ light)
    return np.clip(rgb * k[:, None], 0, 1)


def draw(ax, preset: str, title: str) -> None:
    p = get_preset(preset)
    g = build_geometry(p.design)
    res = compare(p.design, p.protocol).jammed
    i = int(np.argmax(np.abs(res.force)))
    pose = pose_from_result(g, res, i)
    R = _quat_to_matrix(pose.scale_wxyzs)
    tris, cols = [], []
    v0, f = g.scale.rest_vertices, g.scale.faces
    for k in range(g.n_scales):
        v = (v0 @ R[k].T + pose.scale_positions[k]) * 1e3
        tris.append(v[f])
        cols.append(np.tile(pose.scale_colors[k] / 255.0, (len(f), 1)))
    sv = pose.spring_vertices * 1e3
    tris.append(sv[g.spring.faces])
    cols.append(np.tile([0.55, 0.55, 0.6], (len(g.spring.faces), 1)))
    wt = wire_tube(pose.wire_points)
    tris.append((wt.vertices * 1e3)[wt.faces])
    cols.append(np.tile([0.1, 0.1, 0.1], (len(wt.faces), 1)))
    if g.module is not None:
        mv = pose.module_vertices * 1e3
        tris.append(mv[g.module.faces])
        cols.append(np.tile([0.95, 0.75, 0.7], (len(g.module.faces), 1)))
    T = np.concatenate(tris)
    C = _shade(T, np.concatenate(cols))
    ax.add_collection3d(Poly3DCollection(T, facecolors=C, edgecolors="none", linewidths=0))
    lo, hi = T.reshape(-1, 3).min(0), T.reshape(-1, 3).max(0)
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2
    for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, strict=True):
        setter(m - half, m + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=18, azim=-60)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_title(f"{title}\n{preset}, jammed, at the peak force {res.force[i] * 1e3:.0f} mN",
                 fontsize=9)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("static/geometry.png"))
    args = ap.parse_args()
    fig = plt.figure(figsize=(11, 5.5), dpi=110)
    draw(fig.add_subplot(1, 2, 1, projection="3d"), "tension", "Stretched")
    draw(fig.add_subplot(1, 2, 2, projection="3d"), "bending-bent", "Bent")
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
