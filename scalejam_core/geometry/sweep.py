"""Watertight meshes by extruding a 2D quad complex through slices.

A cross-section is a set of quad cells over 2D nodes (for example a polar grid with some cells
removed to make holes). Extruding it through K slices gives hexahedra whose union's boundary is
closed by construction: the cells at the first and the last slice (the caps) and, along every
slice step, each boundary edge of the complex (an edge of exactly one cell). A caller maps each
(node, slice) to a 3D point; the faces only depend on the complex, so a deforming part keeps
its faces and moves its vertices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Complex", "extrude_faces", "polar_complex"]


@dataclass(frozen=True, eq=False)
class Complex:
    """Quad cells over 2D nodes given as (rho, psi) pairs (or any two coordinates)."""

    nodes: np.ndarray  # (n_nodes, 2)
    cells: np.ndarray  # (n_cells, 4) node indices, counter-clockwise in (rho, psi)

    def boundary_edges(self) -> np.ndarray:
        """Directed edges (a, b) that belong to exactly one cell, oriented as in that cell."""
        e = np.concatenate([self.cells[:, [0, 1]], self.cells[:, [1, 2]],
                            self.cells[:, [2, 3]], self.cells[:, [3, 0]]])
        key = np.sort(e, axis=1)
        _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        return e[counts[inv.ravel()] == 1]


def polar_complex(radii: np.ndarray, angles: np.ndarray, keep=None) -> Complex:
    """A periodic polar grid: radial nodes x angular nodes over a full turn.

    ``keep(i_radial_band, j_angle) -> bool`` may drop cells to make holes.
    """
    radii = np.asarray(radii, dtype=np.float64)
    angles = np.asarray(angles, dtype=np.float64)
    nr, na = radii.size, angles.size
    rr, aa = np.meshgrid(radii, angles, indexing="ij")
    nodes = np.stack([rr.ravel(), aa.ravel()], axis=-1)
    cells = []
    for i in range(nr - 1):
        for j in range(na):
            if keep is not None and not keep(i, j):
                continue
            j1 = (j + 1) % na
            cells.append((i * na + j, (i + 1) * na + j, (i + 1) * na + j1, i * na + j1))
    return Complex(nodes=nodes, cells=np.array(cells, dtype=np.int64))


def extrude_faces(cx: Complex, n_slices: int) -> np.ndarray:
    """Triangle faces over vertices indexed ``slice * n_nodes + node``, for ``n_slices`` >= 2.

    The orientation is consistent; callers check the sign of the volume and flip if needed.
    """
    n = cx.nodes.shape[0]
    quads = []
    c = cx.cells
    quads.append(c[:, ::-1])  # first cap, facing back
    quads.append(c + (n_slices - 1) * n)  # last cap
    e = cx.boundary_edges()
    k = np.arange(n_slices - 1)[:, None]
    a, b = e[:, 0][None, :] + k * n, e[:, 1][None, :] + k * n
    quads.append(np.stack([a, b, b + n, a + n], axis=-1).reshape(-1, 4))
    q = np.concatenate(quads)
    return np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
