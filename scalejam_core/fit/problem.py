"""The fit's problem: residuals over the measured curves, as a function of the fit coordinates.

Each curve drives the model with its measured displacement history at its wire tension; the
residuals are model minus measured force [N] at every sample, curve after curve. The loss,
counting, progress and cancelling live here, and so do the two calls to scipy's optimiser (a
fit from one start, and a refit with one parameter held).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from enum import Enum
from typing import Any

import numpy as np

from ..loadcases import simulate
from ..measurements import Measurement
from ..scenario import Scenario
from .bounds import FitBound

__all__ = ["DIFF_STEP_SAMPLES", "Loss", "Problem", "Stopped", "refit", "rho", "solve"]

Vector = Sequence[float] | np.ndarray  # fit coordinates z, one per free parameter

# Relative finite-difference step in the fit coordinates: DIFF_STEP_SAMPLES / (samples of the
# shortest curve), within [DIFF_STEP_MIN, DIFF_STEP_MAX]. The break moves by whole samples, so
# the residuals have kinks about one sample's force increment apart; a step of ten of them
# measures the slope of the cost rather than of a kink, and stays small against its curvature
# (docs/model.md, "Fitting measured cycles"). 2,000 samples: 5e-3.
DIFF_STEP_SAMPLES = 10.0
DIFF_STEP_MIN, DIFF_STEP_MAX = 1e-3, 5e-2
_PROGRESS_INTERVAL = 0.1  # [s] between progress calls


class Loss(str, Enum):
    """The loss of ``least_squares``: ``linear`` is least squares; the others damp outliers."""

    LINEAR = "linear"
    SOFT_L1 = "soft_l1"
    HUBER = "huber"
    CAUCHY = "cauchy"



class Stopped(Exception):
    """Raised inside the residual function when the caller cancels."""


def cancelled(cancel: threading.Event | Callable[[], bool] | None) -> bool:
    if cancel is None:
        return False
    if isinstance(cancel, threading.Event):
        return cancel.is_set()
    return bool(cancel())


def rho(loss: Loss, z: np.ndarray) -> np.ndarray:
    """scipy's loss functions rho(z), z = (r / f_scale)^2."""
    if loss is Loss.LINEAR:
        return z
    if loss is Loss.SOFT_L1:
        return 2.0 * (np.sqrt(1.0 + z) - 1.0)
    if loss is Loss.HUBER:
        return np.where(z <= 1.0, z, 2.0 * np.sqrt(z) - 1.0)
    return np.log1p(z)  # cauchy


class Problem:
    """The residual function over the fit coordinates z, with counting, progress and cancel."""

    def __init__(self, data: Measurement, scenario: Scenario, box: tuple[FitBound, ...],
                 loss: Loss, f_scale: float,
                 progress: Callable[[int, float], None] | None,
                 cancel: threading.Event | Callable[[], bool] | None) -> None:
        self.data, self.scenario, self.box = data, scenario, box
        self.names = tuple(b.name for b in box)
        self.loss, self.f_scale = loss, f_scale
        self.progress, self.cancel = progress, cancel
        self.measured = np.concatenate([c.force_N for c in data.curves])
        self.n = self.measured.size
        # A design the model refuses (mu_c > mu_s, say) costs as if every sample were off by
        # ten times the largest measured force: large, finite, and never a minimum.
        self.refused_residual = 10.0 * float(np.max(np.abs(self.measured))) + 1e-3
        self.evaluations = 0
        self.refusals = 0
        self.best_cost = math.inf
        self.best_z: np.ndarray | None = None
        self.best_r: np.ndarray | None = None
        self._last_report = 0.0
        self._protocols: dict[float, list[Any]] = {}
        self.target = self.measured  # what the residuals are taken against (bootstrap: y*)
        shortest = min(c.n_points for c in data.curves)
        self.diff_step = min(max(DIFF_STEP_SAMPLES / shortest, DIFF_STEP_MIN), DIFF_STEP_MAX)

    def values(self, z: Vector) -> dict[str, float]:
        return {b.name: b.to_value(float(v)) for b, v in zip(self.box, z, strict=True)}

    def protocols(self, sc: Scenario) -> list[Any]:
        # the duration matters only to curves without measured times
        duration = 0.0 if self.data.has_time else sc.protocol.period * sc.protocol.cycles
        if duration not in self._protocols:
            self._protocols[duration] = [c.protocol(duration) for c in self.data.curves]
        return self._protocols[duration]

    def model(self, sc: Scenario) -> list[np.ndarray]:
        """The model's force [N] over every curve, or ValueError when it refuses the design."""
        return [simulate(sc.design, p, wire_tension=c.wire_tension_N).force
                for c, p in zip(self.data.curves, self.protocols(sc), strict=True)]

    def scenario_at(self, z: Vector) -> Scenario:
        return self.scenario.with_values(self.values(z))

    def feasible(self, z: Vector) -> bool:
        """Whether the model accepts the design at z (relations, bending stroke)."""
        try:
            self.model(self.scenario_at(z))
        except ValueError:
            return False
        return True

    def cost_of(self, r: np.ndarray) -> float:
        return 0.5 * self.f_scale ** 2 * float(np.sum(rho(self.loss, (r / self.f_scale) ** 2)))

    def __call__(self, z: np.ndarray) -> np.ndarray:
        if cancelled(self.cancel):
            raise Stopped
        try:
            forces = self.model(self.scenario_at(z))
        except ValueError:
            self.refusals += 1
            r = np.full(self.n, self.refused_residual)
        else:
            r = np.concatenate(forces) - self.target
        self.evaluations += 1
        cost = self.cost_of(r)
        if cost < self.best_cost:
            self.best_cost, self.best_z, self.best_r = cost, np.array(z, dtype=float), r
        now = time.monotonic()
        if self.progress is not None and now - self._last_report >= _PROGRESS_INTERVAL:
            self._last_report = now
            self.progress(self.evaluations, self.best_cost)
        return r

    def reset_best(self) -> None:
        self.best_cost, self.best_z, self.best_r = math.inf, None, None


def solve(prob: Problem, fun: Callable[[np.ndarray], np.ndarray], z0: np.ndarray,
                   lo: np.ndarray, hi: np.ndarray, budget: int) -> Any:
    """scipy's bounded trust-region least squares, with the fit's loss and difference step."""
    from scipy.optimize import least_squares  # noqa: PLC0415 (imported when a fit runs)

    # x_scale="jac": the trust region follows the columns' sizes, which differ by orders of
    # magnitude when two parameters nearly trade off (mu_s and alpha)
    return least_squares(fun, z0, jac="2-point", bounds=(lo, hi), method="trf",
                         loss=prob.loss.value, f_scale=prob.f_scale, diff_step=prob.diff_step,
                         x_scale="jac", max_nfev=budget)



def refit(prob: Problem, z0: np.ndarray, fixed: int | None, value: float | None,
           budget: int) -> tuple[float, np.ndarray]:
    """2 x the least cost with parameter ``fixed`` held at z = ``value``, and the optimum."""
    lo = np.array([b.to_z(b.lo) for b in prob.box])
    hi = np.array([b.to_z(b.hi) for b in prob.box])
    if fixed is None:
        keep = np.arange(z0.size)
    else:
        keep = np.array([i for i in range(z0.size) if i != fixed], dtype=int)
    full = z0.copy()
    if fixed is not None:
        full[fixed] = value
    if keep.size == 0:
        return 2.0 * prob.cost_of(prob(full)), full

    def inner(zk: np.ndarray) -> np.ndarray:
        zz = full.copy()
        zz[keep] = zk
        return prob(zz)

    start = np.clip(full[keep], lo[keep], hi[keep])
    res = solve(prob, inner, start, lo[keep], hi[keep], budget)
    out = full.copy()
    out[keep] = res.x
    return 2.0 * float(res.cost), out

