"""Whether the residuals of a curve look like noise: the check a wrong model fails.

A model that misses a systematic part of a curve (a wrong option or reading, say) leaves
residuals that run in long stretches of one sign, however high R^2 is, and intervals computed
as if they were independent noise are far too narrow. Two figures per curve show it:

* the lag-1 autocorrelation of the residuals, sum r_i r_(i+1) / sum r_i^2 (about 0, within
  ±2/sqrt(n), for independent noise; 0.9 for a cone-limited cycle fitted with the backlash
  reading);
* the noise level the residuals imply, from successive differences (von Neumann):
  sqrt(mean((r_(i+1) - r_i)^2) / 2), which a slow systematic misfit barely moves, beside the
  RMSE, which it inflates.

A curve is *systematic* when its lag-1 autocorrelation exceeds :data:`LAG1_LIMIT` and is
significant (over :data:`LAG1_SIGMAS` standard errors 1/sqrt(n)); then no interval is shown.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["LAG1_LIMIT", "LAG1_SIGMAS", "implied_noise", "lag1", "systematic"]

LAG1_LIMIT = 0.5  # half of each residual carried into the next: a misfit, not noise
LAG1_SIGMAS = 4.0  # and beyond chance for white noise (sd 1/sqrt(n)): n >= 64 at the limit


def lag1(r: np.ndarray) -> float | None:
    """The lag-1 autocorrelation of the residuals ``r``; None when they are all zero."""
    d = np.asarray(r, dtype=float) - float(np.mean(r))
    ss = float(d @ d)
    return None if ss == 0.0 or d.size < 3 else float(d[:-1] @ d[1:]) / ss


def implied_noise(r: np.ndarray) -> float:
    """The noise sd the residuals imply, from successive differences [N]."""
    return math.sqrt(float(np.mean(np.diff(np.asarray(r, dtype=float)) ** 2)) / 2.0)


def systematic(rho: float | None, n: int) -> bool:
    """Whether a lag-1 autocorrelation ``rho`` over ``n`` residuals marks a misfit."""
    return rho is not None and rho > LAG1_LIMIT and rho * math.sqrt(n) > LAG1_SIGMAS
