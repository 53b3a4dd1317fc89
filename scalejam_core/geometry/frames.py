"""The constant-curvature axis, the helix wound on it, and their frames. Vectorised numpy.

Axis frame: at rest the axis runs along +z from the origin; bending curls it toward +x in the
x-z plane with curvature kappa = theta / L. For arc length s:
p(s) = s (f2(kappa s), 0, f1(kappa s)), T = (sin, 0, cos), N = (cos, 0, -sin), B = (0, 1, 0),
with f1(x) = sin(x)/x and f2(x) = (1 - cos x)/x evaluated without division, so theta -> 0 (a
straight module) is the ordinary limit, not a special case.

Helix: the wire centreline at coil angle phi in [0, 2 pi n_c], s = a phi with a = L/(2 pi n_c),
c(phi) = p(s) + R (cos phi N + sin phi B). Its frame (t, u, w): t the unit tangent, u the radial
direction from the axis (exactly normal to t), w = t x u. The frame follows the coil without any
twist of its own and has no seam.
"""

from __future__ import annotations

import numpy as np

__all__ = ["axis_frame", "helix", "matrix_to_wxyz", "rotate_about_x"]


def _f1(x: np.ndarray) -> np.ndarray:
    return np.sinc(x / np.pi)  # sin(x)/x


def _f2(x: np.ndarray) -> np.ndarray:
    h = np.sinc(x / (2.0 * np.pi))  # sin(x/2)/(x/2)
    return 0.5 * x * h * h  # (1 - cos x)/x = 2 sin^2(x/2)/x


def axis_frame(s: np.ndarray, length: float, theta: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Points p and frames T, N, B of the bent axis at arc lengths ``s`` [m], each (n, 3)."""
    s = np.asarray(s, dtype=np.float64)
    kappa = theta / length
    ks = kappa * s
    sin, cos = np.sin(ks), np.cos(ks)
    zero = np.zeros_like(s)
    p = np.stack([s * _f2(ks), zero, s * _f1(ks)], axis=-1)
    T = np.stack([sin, zero, cos], axis=-1)
    N = np.stack([cos, zero, -sin], axis=-1)
    B = np.stack([zero, np.ones_like(s), zero], axis=-1)
    return p, T, N, B


def helix(phi: np.ndarray, length: float, theta: float, n_c: float, radius: float
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Centreline c and frame (t, u, w) of the helix at coil angles ``phi`` [rad], each (n, 3).

    Written out by component (B is the constant y axis), as it runs every animation frame.
    """
    phi = np.asarray(phi, dtype=np.float64)
    a = length / (2.0 * np.pi * n_c)  # axial advance per radian of coil angle
    kappa = theta / length
    s = a * phi
    ks = kappa * s
    sk, ck = np.sin(ks), np.cos(ks)
    sp, cp = np.sin(phi), np.cos(phi)
    u = np.stack([cp * ck, sp, -cp * sk], axis=-1)  # cos(phi) N + sin(phi) B
    # dc/dphi = A T + R (-sin phi N + cos phi B), A = a (1 - kappa R cos phi)  (dN/ds = -kappa T)
    A = a * (1.0 - kappa * radius * cp)
    d = np.stack([A * sk - radius * sp * ck, radius * cp, A * ck + radius * sp * sk], axis=-1)
    t = d / np.sqrt(np.einsum("ij,ij->i", d, d))[:, None]
    w = np.stack([t[:, 1] * u[:, 2] - t[:, 2] * u[:, 1], t[:, 2] * u[:, 0] - t[:, 0] * u[:, 2],
                  t[:, 0] * u[:, 1] - t[:, 1] * u[:, 0]], axis=-1)  # t x u
    c = np.stack([s * _f2(ks), np.zeros_like(s), s * _f1(ks)], axis=-1) + radius * u
    return c, t, u, w


def matrix_to_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of rotation matrices ``R`` (n, 3, 3); w >= 0."""
    R = np.asarray(R, dtype=np.float64)
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    q = np.empty((R.shape[0], 4))
    # Shepperd's method: pick the largest of the four squared components for stability.
    t = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22,
                  1 - m00 - m11 + m22], axis=-1)
    k = np.argmax(t, axis=-1)
    r = np.sqrt(t[np.arange(len(k)), k]) * 2.0  # the largest of the four is >= 1
    m = R
    cases = [
        (r / 4, (m[:, 2, 1] - m[:, 1, 2]) / r, (m[:, 0, 2] - m[:, 2, 0]) / r,
         (m[:, 1, 0] - m[:, 0, 1]) / r),
        ((m[:, 2, 1] - m[:, 1, 2]) / r, r / 4, (m[:, 0, 1] + m[:, 1, 0]) / r,
         (m[:, 0, 2] + m[:, 2, 0]) / r),
        ((m[:, 0, 2] - m[:, 2, 0]) / r, (m[:, 0, 1] + m[:, 1, 0]) / r, r / 4,
         (m[:, 1, 2] + m[:, 2, 1]) / r),
        ((m[:, 1, 0] - m[:, 0, 1]) / r, (m[:, 0, 2] + m[:, 2, 0]) / r,
         (m[:, 1, 2] + m[:, 2, 1]) / r, r / 4),
    ]
    for i, c in enumerate(cases):
        sel = k == i
        for j in range(4):
            q[sel, j] = c[j][sel]
    q *= np.where(q[:, :1] < 0.0, -1.0, 1.0)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rotate_about_x(R: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """R @ Rx(angle) for each matrix: a roll about each frame's own first axis."""
    c, s = np.cos(angle), np.sin(angle)
    out = R.copy()
    out[:, :, 1] = c[:, None] * R[:, :, 1] + s[:, None] * R[:, :, 2]
    out[:, :, 2] = -s[:, None] * R[:, :, 1] + c[:, None] * R[:, :, 2]
    return out
