"""Special functions the compiled kernels share: the sine integral of Eq. (10).

:mod:`scalejam_core._kernel` (one module) and :mod:`scalejam_core._arm_kernel` (an arm of them)
both integrate the module's chord, x_e = l (Si(theta) - Si(theta_0)); the series is written
once, here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["sine_integral"]

# Taylor coefficients of the sine integral Si(t) = sum (-1)^n t^(2n+1) / ((2n+1) (2n+1)!),
# enough terms for |t| <= pi to round-off (the first term left out is 1e-18 at t = pi).
_SI_COEF = np.array(
    [(-1.0) ** n / ((2 * n + 1) * math.factorial(2 * n + 1)) for n in range(14)]
)


@njit(cache=True, nogil=True, error_model="numpy")
def sine_integral(t: float) -> float:
    """Si(t) for |t| <= pi (Abramowitz & Stegun 5.2.14), by Horner's rule in t^2."""
    t2 = t * t
    acc = 0.0
    for n in range(_SI_COEF.size - 1, -1, -1):
        acc = acc * t2 + _SI_COEF[n]
    return acc * t
