"""Friction on the jagged scale faces: Stribeck/LuGre coefficient, flank force and slip test.

Eq. (6)/(15): C(v) = sgn(v) (mu_c + (mu_s - mu_c) exp(-(v/v_0)^2) + sigma_s |v|), the
steady-state curve of the LuGre model (Canudas de Wit et al., IEEE TAC 40(3), 1995).
Eq. (7): the force that slides a flank of slope alpha against wire tension f_t,
f_j(C) = f_t (cos a + C sin a) / (sin a - C cos a). When tan a <= C the face is self-locking:
no finite f_j slides it. The compiled kernel uses the ``_``-prefixed scalar versions; the public
functions are their checked, vectorised faces and never return inf or NaN.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .parameters import FrictionParams

__all__ = [
    "flank_force",
    "friction_coefficient",
    "is_self_locking",
    "slip_indicator",
]

# A negative viscous term sigma_s |v| can push the Stribeck curve below zero at high speed; a
# friction force that drives the motion is not friction, so the magnitude is floored here.
_MIN_FRICTION = 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def _stribeck(v_abs: float, mu_s: float, mu_c: float, v_0: float, sigma_s: float) -> float:
    """|C(v)| of Eq. (6)/(15) for a slip speed magnitude v_abs [m/s]."""
    r = v_abs / v_0
    c = mu_c + (mu_s - mu_c) * math.exp(-r * r) + sigma_s * v_abs  # Eq. (6)
    return c if c > _MIN_FRICTION else _MIN_FRICTION


@njit(cache=True, nogil=True, error_model="numpy")
def _flank_ratio(c: float, sin_a: float, cos_a: float) -> float:
    """f_j / f_t of Eq. (7) for a signed friction coefficient c; +inf when self-locking."""
    den = sin_a - c * cos_a  # Eq. (7) denominator: <= 0 means tan(alpha) <= C
    if den <= 0.0:
        return math.inf
    return (cos_a + c * sin_a) / den  # Eq. (7)


@njit(cache=True, nogil=True, error_model="numpy")
def _indicator(f_j: float, f_t: float, sense: float, mu_s: float, sin_a: float,
               cos_a: float) -> float:
    """Eq. (4): i = f_j sin a - f_t cos a - sense mu_s (f_j cos a + f_t sin a); i > 0 slips."""
    return f_j * sin_a - f_t * cos_a - sense * mu_s * (f_j * cos_a + f_t * sin_a)


def friction_coefficient(v: np.ndarray | float, friction: FrictionParams,
                         v_0: float | None = None) -> np.ndarray:
    """Signed Stribeck coefficient C(v) of Eq. (6) for slip speeds v [m/s].

    ``v_0`` [m/s] overrides ``friction.v_0`` (the CLI's mm/s reading passes it converted).
    """
    v = np.asarray(v, dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise ValueError("v must be finite slip speeds [m/s]")
    v0 = friction.v_0 if v_0 is None else v_0
    mag = (friction.mu_c + (friction.mu_s - friction.mu_c) * np.exp(-((v / v0) ** 2))
           + friction.sigma_s * np.abs(v))
    return np.sign(v) * np.maximum(mag, _MIN_FRICTION)


def is_self_locking(alpha: float, c: float) -> bool:
    """True when a flank of slope ``alpha`` [rad] cannot be slid at friction ``c``: tan a <= C."""
    return math.sin(alpha) - c * math.cos(alpha) <= 0.0


def flank_force(f_t: float, c: float, alpha: float) -> float | None:
    """Eq. (7): the face force f_j [N] that slides the flank; ``None`` when self-locking."""
    if not (math.isfinite(f_t) and math.isfinite(c) and math.isfinite(alpha)):
        raise ValueError(f"flank_force needs finite inputs, got f_t={f_t}, c={c}, alpha={alpha}")
    ratio = _flank_ratio(c, math.sin(alpha), math.cos(alpha))
    return None if math.isinf(ratio) else f_t * ratio


def slip_indicator(f_j: float, f_t: float, alpha: float, mu_s: float,
                   sense: float = 1.0) -> float:
    """Eq. (4) slip indicator [N]: positive means the face slips."""
    return _indicator(f_j, f_t, sense, mu_s, math.sin(alpha), math.cos(alpha))
