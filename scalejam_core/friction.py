"""Friction on the jagged scale faces: the Stribeck/LuGre coefficient, flank force and slip test.

The scalar laws the compiled kernel (:mod:`scalejam_core._kernel`) calls each step, written once:

* Eq. (6)/(15), :func:`stribeck`: |C(v)| = mu_c + (mu_s - mu_c) exp(-(v/v_0)^2) + sigma_s |v|,
  the steady-state curve of the LuGre model (:data:`scalejam_core.references.LUGRE`), floored at 0;
* Eq. (7), :func:`flank_ratio`: the force that slides a flank of slope alpha against wire
  tension f_t, f_j(C)/f_t = (cos a + C sin a) / (sin a - C cos a); +inf when tan a <= C (the face
  is self-locking: no finite f_j slides it);
* Eq. (4), :func:`slip_indicator`: i = f_j sin a - f_t cos a - sense mu_s (f_j cos a + f_t sin a);
  i > 0 slips.

They are compiled with numba and also callable from Python (tests check them against the
equations). The paper is :data:`scalejam_core.references.PAPER`.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["flank_ratio", "slip_indicator", "stribeck"]

# A negative viscous term sigma_s |v| can push the Stribeck curve below zero at high speed; a
# friction force that drives the motion is not friction, so the magnitude is floored here.
_MIN_FRICTION = 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def stribeck(v_abs: float, mu_s: float, mu_c: float, v_0: float, sigma_s: float) -> float:
    """|C(v)| of Eq. (6)/(15) for a slip speed magnitude v_abs [m/s]."""
    r = v_abs / v_0
    c = mu_c + (mu_s - mu_c) * math.exp(-r * r) + sigma_s * v_abs  # Eq. (6)
    return c if c > _MIN_FRICTION else _MIN_FRICTION


@njit(cache=True, nogil=True, error_model="numpy")
def flank_ratio(c: float, sin_a: float, cos_a: float) -> float:
    """f_j / f_t of Eq. (7) for a signed friction coefficient c; +inf when self-locking."""
    den = sin_a - c * cos_a  # Eq. (7) denominator: <= 0 means tan(alpha) <= C
    if den <= 0.0:
        return math.inf
    return (cos_a + c * sin_a) / den  # Eq. (7)


@njit(cache=True, nogil=True, error_model="numpy")
def slip_indicator(f_j: float, f_t: float, sense: float, mu_s: float, sin_a: float,
               cos_a: float) -> float:
    """Eq. (4): i = f_j sin a - f_t cos a - sense mu_s (f_j cos a + f_t sin a); i > 0 slips."""
    return f_j * sin_a - f_t * cos_a - sense * mu_s * (f_j * cos_a + f_t * sin_a)
