"""How sure a fit is: covariance, correlations, profile and bootstrap intervals."""

from __future__ import annotations

import math
from collections.abc import Sequence
from enum import Enum
from typing import Any

import numpy as np

from .bounds import FitBound
from .problem import Loss, Problem, refit

__all__ = ["CORRELATION_LIMIT", "DEFAULT_BOOTSTRAP", "IntervalMethod", "bootstrap", "correlation",
           "correlation_warnings", "covariance", "jacobian_intervals", "profile", "row_weights",
           "t_quantile"]

# Two parameters whose estimates correlate more than this cannot be told apart by the data.
CORRELATION_LIMIT = 0.95
DEFAULT_BOOTSTRAP = 200  # replicates; the percentile interval's 2.5% tail holds five of them
_PROFILE_BISECTIONS = 8
_PROFILE_MAX_STEPS = 12

class IntervalMethod(str, Enum):
    """How the 95% intervals are found."""

    JACOBIAN = "jacobian"  # s^2 (J^T J)^-1 at the optimum, t quantile with n - p dof
    PROFILE = "profile"  # profile likelihood: refit the others with one parameter fixed
    BOOTSTRAP = "bootstrap"  # residual bootstrap, percentile interval
    NONE = "none"  # none shown: the residuals are systematic, the model does not fit



def covariance(jac: np.ndarray, weights: np.ndarray, names: Sequence[str], warn: list[str]
                ) -> tuple[np.ndarray, np.ndarray]:
    """cov_z over the parameters the data determine, and which those are.

    The sandwich (J^T J)^-1 (J^T W J) (J^T J)^-1, W = diag(``weights``). In least squares W
    holds each curve's residual variance s_c^2 (curves measured at different tensions need not
    be equally noisy), and with one curve this is s^2 (J^T J)^-1.
    """
    p = jac.shape[1]
    norms = np.linalg.norm(jac, axis=0)
    live = norms > 1e-10 * max(float(norms.max()), 1e-300)
    for i in np.flatnonzero(~live):
        warn.append(f"{names[int(i)]} has no effect on the measured curves: it cannot be estimated "
                    "(fix it, or measure what depends on it)")
    cov = np.full((p, p), np.nan)
    if live.any():
        j = jac[:, live]
        jtj = j.T @ j
        cond = np.linalg.cond(jtj)
        if not math.isfinite(cond) or cond > 1e14:
            warn.append("the free parameters are redundant on these data (J^T J is singular, "
                        f"condition number {cond:.3g}): some cannot be estimated")
            bread = np.linalg.pinv(jtj)
        else:
            bread = np.linalg.inv(jtj)
        meat = (j * weights[:, None]).T @ j
        sandwich = bread @ meat @ bread
        cov[np.ix_(live, live)] = 0.5 * (sandwich + sandwich.T)  # symmetric to the last bit
    return cov, live


def t_quantile(dof: int) -> float:
    """The two-sided 95% quantile of Student's t with ``dof`` degrees of freedom."""
    from scipy import stats  # noqa: PLC0415 (scipy.stats costs 0.4 s to import)

    return float(stats.t.ppf(0.975, dof))


def jacobian_intervals(box: Sequence[FitBound], values: dict[str, float], se: np.ndarray,
                       live: np.ndarray, dof: int) -> list[tuple[float, float] | None]:
    """value ± t(0.975, n - p) x stderr, or None where the data do not determine it."""
    tq = t_quantile(dof)
    return [None if not (live[i] and math.isfinite(se[i])) else
            (values[b.name] - tq * se[i], values[b.name] + tq * se[i])
            for i, b in enumerate(box)]


def correlation(cov: np.ndarray, se: np.ndarray, live: np.ndarray) -> np.ndarray:
    """The correlation matrix of the estimates; NaN where it is undefined."""
    p = se.size
    corr = np.full((p, p), np.nan)
    for i in range(p):
        for k in range(p):
            if live[i] and live[k] and se[i] > 0.0 and se[k] > 0.0:
                corr[i, k] = 1.0 if i == k else float(
                    np.clip(cov[i, k] / (se[i] * se[k]), -1.0, 1.0))
    return corr


def correlation_warnings(names: Sequence[str], corr: np.ndarray, warn: list[str]) -> None:
    """A warning for each pair correlated beyond :data:`CORRELATION_LIMIT`."""
    for i in range(len(names)):
        for k in range(i + 1, len(names)):
            rik = abs(corr[i, k])
            if math.isfinite(rik) and rik > CORRELATION_LIMIT:
                shown = f"{rik:.2f}" if round(rik, 2) > CORRELATION_LIMIT else f"{rik:.4f}"
                warn.append(f"{names[i]} and {names[k]} cannot be told apart (|r| = "
                            f"{shown} > {CORRELATION_LIMIT})")


def _rho_derivatives(loss: Loss, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """rho'(z) and rho''(z) of scipy's loss functions."""
    if loss is Loss.LINEAR:
        return np.ones_like(z), np.zeros_like(z)
    if loss is Loss.SOFT_L1:
        return (1.0 + z) ** -0.5, -0.5 * (1.0 + z) ** -1.5
    if loss is Loss.HUBER:
        zz = np.maximum(z, 1.0)
        return np.where(z <= 1.0, 1.0, zz ** -0.5), np.where(z <= 1.0, 0.0, -0.5 * zz ** -1.5)
    return 1.0 / (1.0 + z), -1.0 / (1.0 + z) ** 2  # cauchy


def row_weights(prob: Problem, r: np.ndarray, p: int) -> np.ndarray:
    """The weight of each row of the (loss-scaled) Jacobian in the sandwich's middle [N^2].

    Least squares: the residual variance of the row's curve, SSR_c / n_c x n / (n - p).
    A robust loss: the M-estimator's psi(r)^2 / (rho' + 2 rho'' z), row by row, with scipy's
    loss-scaled Jacobian J_m (its J^T J is the cost's Gauss-Newton Hessian); times n / (n - p).
    """
    n = prob.n
    if prob.loss is Loss.LINEAR:
        out = np.empty(n)
        i = 0
        for c in prob.data.curves:
            j = i + c.n_points
            out[i:j] = float(np.mean(r[i:j] ** 2)) * n / (n - p)
            i = j
        return out
    z = (r / prob.f_scale) ** 2
    d1, d2 = _rho_derivatives(prob.loss, z)
    scale2 = np.maximum(d1 + 2.0 * d2 * z, np.finfo(float).eps)  # scipy floors it so too
    return (d1 * r) ** 2 / scale2 * n / (n - p)



def profile(prob: Problem, res: Any, se: np.ndarray, rise: float, warn: list[str]
             ) -> list[tuple[float, float] | None]:
    """Profile intervals: where 2 x cost rises to (1 + t^2/(n - p)) of its least value."""
    z_hat = np.asarray(res.x, dtype=float)
    s_min = 2.0 * float(res.cost)
    limit = s_min * (1.0 + rise)
    budget = 100 * max(len(prob.box) - 1, 1)
    out: list[tuple[float, float] | None] = []
    values = prob.values(z_hat)
    for i, b in enumerate(prob.box):
        v_hat = values[b.name]
        step_v = se[i] if math.isfinite(se[i]) and se[i] > 0.0 else 0.01 * max(abs(v_hat),
                                                                                 b.hi - b.lo)
        ends = []
        for sign in (-1.0, 1.0):
            bound = b.lo if sign < 0 else b.hi
            inside, z_in = v_hat, z_hat
            outside = None
            k = 1.0
            for _ in range(_PROFILE_MAX_STEPS):
                v = v_hat + sign * k * step_v
                if (v - bound) * sign >= 0.0:
                    v = bound
                s, z_opt = refit(prob, z_in, i, b.to_z(v), budget)
                if s < s_min * (1.0 - 1e-9):
                    warn.append(f"the profile of {b.name} found a lower cost than the fit "
                                f"at {b.name} = {v:g}: the fit stopped at a local minimum")
                    s_min, limit = s, s * (1.0 + rise)
                if s > limit:
                    outside = v
                    break
                inside, z_in = v, z_opt
                if v == bound:
                    break
                k *= 2.0
            if outside is None:
                warn.append(f"the profile interval of {b.name} reaches its "
                            f"{'lower' if sign < 0 else 'upper'} bound ({bound:g}) or the "
                            "search's end: the data do not bound it on that side")
                ends.append(inside)
                continue
            for _ in range(_PROFILE_BISECTIONS):
                mid = 0.5 * (inside + outside)
                s, z_opt = refit(prob, z_in, i, b.to_z(mid), budget)
                if s > limit:
                    outside = mid
                else:
                    inside, z_in = mid, z_opt
            ends.append(0.5 * (inside + outside))
        out.append((min(ends), max(ends)))
    return out


def bootstrap(prob: Problem, res: Any, n_boot: int, seed: int, budget: int,
               warn: list[str]) -> list[tuple[float, float] | None]:
    """Residual bootstrap: refit to model + resampled residuals (per curve); percentiles."""
    rng = np.random.default_rng(seed)
    z_hat = np.asarray(res.x, dtype=float)
    r = np.asarray(res.fun, dtype=float)
    model = prob.measured + r
    spans = []
    i = 0
    for c in prob.data.curves:
        spans.append((i, i + c.n_points))
        i += c.n_points
    draws = np.empty((n_boot, z_hat.size))
    try:
        for k in range(n_boot):
            target = model.copy()
            for a, b in spans:
                target[a:b] -= rng.choice(r[a:b], size=b - a, replace=True)
            prob.target = target
            _, z = refit(prob, z_hat, None, None, budget)
            draws[k] = list(prob.values(z).values())
    finally:
        prob.target = prob.measured
    lo, hi = np.percentile(draws, [2.5, 97.5], axis=0)
    warn.append(f"bootstrap intervals from {n_boot} residual resamples (independent residuals "
                "assumed)")
    return [(float(a), float(b)) for a, b in zip(lo, hi, strict=True)]


