"""What a fit returns: the estimates, each curve beside the model, and the fit's record."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..measurements import CurveView, overlay_curves
from ..scenario import Scenario
from .bounds import FitBound
from .goodness import implied_noise, lag1, systematic
from .problem import Loss, Problem
from .uncertainty import IntervalMethod

__all__ = ["CurveFit", "FitResult", "ParameterEstimate", "StartOutcome", "curve_stats"]

@dataclass(frozen=True)
class ParameterEstimate:
    """One fitted parameter, in the unit ``--set`` uses."""

    name: str
    value: float
    stderr: float | None  # from the Jacobian; None when the data do not determine it
    ci95: tuple[float, float] | None  # by the result's interval method
    ci95_jacobian: tuple[float, float] | None
    unit: str
    start: float
    bounds: tuple[float, float]
    at_bound: bool

    def as_json(self) -> dict[str, Any]:
        return {"value": self.value, "stderr": self.stderr,
                "ci95": list(self.ci95) if self.ci95 else None, "unit": self.unit,
                "start": self.start, "bounds": list(self.bounds), "at_bound": self.at_bound}


@dataclass(frozen=True, eq=False)
class CurveFit:
    """One measured curve beside the fitted model: arrays in SI, one per sample."""

    name: str
    wire_tension_N: float  # the tension the model ran at
    view: CurveView
    rows: np.ndarray = field(repr=False)  # the file's line numbers
    t_s: np.ndarray = field(repr=False)
    displacement_m: np.ndarray = field(repr=False)
    force_measured_N: np.ndarray = field(repr=False)
    force_model_N: np.ndarray = field(repr=False)
    rmse_N: float = 0.0
    r2: float | None = None  # None when the measured force is constant
    lag1: float | None = None  # lag-1 autocorrelation of the residuals (see .goodness)
    noise_N: float = 0.0  # the noise sd the residuals imply, from successive differences

    @property
    def systematic(self) -> bool:
        """Whether the residuals run in stretches (a misfit), not like noise."""
        return systematic(self.lag1, self.n_points)

    @property
    def n_points(self) -> int:
        return int(self.force_measured_N.size)

    @property
    def residual_N(self) -> np.ndarray:
        """Model minus measured force [N]."""
        return self.force_model_N - self.force_measured_N

    def as_json(self) -> dict[str, Any]:
        return {"name": self.name, "wire_tension_N": self.wire_tension_N,
                "view": self.view.value, "n_points": self.n_points, "rmse_N": self.rmse_N,
                "r2": self.r2, "lag1": self.lag1, "noise_N": self.noise_N,
                "systematic": self.systematic}


@dataclass(frozen=True)
class StartOutcome:
    """Where one start began and ended (display units), its cost and scipy's status."""

    start: tuple[float, ...]
    end: tuple[float, ...]
    cost: float
    status: int  # least_squares status: > 0 converged, 0 evaluation budget, -1 stopped
    evaluations: int


@dataclass(frozen=True, eq=False)
class FitResult:
    """A fit: the estimates and their doubt, the fit quality, and the fitted scenario."""

    parameters: tuple[ParameterEstimate, ...]
    correlation: tuple[tuple[float | None, ...], ...]  # p x p; None where undefined
    curves: tuple[CurveFit, ...]
    rmse_N: float
    r2: float | None
    n_points: int
    converged: bool
    stopped: bool  # cancelled or interrupted: the best result so far
    message: str
    warnings: tuple[str, ...]
    scenario: Scenario  # the start scenario with the fitted values: ready to run or save
    start_scenario: Scenario
    n_evaluations: int  # model evaluations (each runs every curve), finite differences included
    cost: float  # 0.5 sum(rho(r^2)) at the optimum [N^2]
    sigma_N: float  # residual standard deviation, sqrt(2 cost/(n - p)) [N]
    loss: Loss
    f_scale_N: float
    interval: IntervalMethod
    starts: tuple[StartOutcome, ...]
    bounds: tuple[FitBound, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def parameter(self, name: str) -> ParameterEstimate:
        for p in self.parameters:
            if p.name == name:
                return p
        raise ValueError(f"{name!r} is not a free parameter of this fit "
                         f"({', '.join(self.names)})")

    def values(self) -> dict[str, float]:
        """The fitted values in ``--set`` units (what ``Scenario.with_values`` takes)."""
        return {p.name: p.value for p in self.parameters}

    def as_json(self) -> dict[str, Any]:
        """The document ``scalejam fit --json`` prints: values in ``--set`` units."""
        names = self.names
        return {
            "parameters": {p.name: p.as_json() for p in self.parameters},
            "rmse_N": self.rmse_N, "r2": self.r2, "n_points": self.n_points,
            "converged": self.converged, "stopped": self.stopped, "message": self.message,
            "correlation": {a: dict(zip(names, row, strict=True))
                            for a, row in zip(names, self.correlation, strict=True)},
            "curves": [c.as_json() for c in self.curves],
            "warnings": list(self.warnings), "n_evaluations": self.n_evaluations,
            "sigma_N": self.sigma_N, "loss": self.loss.value, "f_scale_N": self.f_scale_N,
            "interval": self.interval.value,
            "starts": [{"start": list(s.start), "end": list(s.end), "cost": s.cost,
                        "status": s.status} for s in self.starts],
            "preset": self.scenario.preset, "reading": self.scenario.reading,
            "changes": self.scenario.changes(),
        }



def curve_stats(prob: Problem, sc: Scenario, r: np.ndarray
           ) -> tuple[list[CurveFit], float, float | None]:
    """Each curve beside the model (``r`` = model - measured), RMSE and R^2 [N]."""
    overlays = overlay_curves(prob.data, sc)
    curves = []
    i = 0
    for c, o in zip(prob.data.curves, overlays, strict=True):
        ri = r[i:i + c.n_points]
        i += c.n_points
        curves.append(CurveFit(
            name=c.name, wire_tension_N=o.wire_tension_N, view=o.view, rows=c.rows,
            t_s=o.t_s, displacement_m=c.displacement_m, force_measured_N=c.force_N,
            force_model_N=_ro(c.force_N + ri), rmse_N=float(np.sqrt(np.mean(ri ** 2))),
            r2=_r2(c.force_N, ri), lag1=lag1(ri), noise_N=implied_noise(ri)))
    return curves, float(np.sqrt(np.mean(r ** 2))), _r2(prob.measured, r)


def _r2(measured: np.ndarray, r: np.ndarray) -> float | None:
    sst = float(np.sum((measured - measured.mean()) ** 2))
    return None if sst == 0.0 else 1.0 - float(np.sum(r ** 2)) / sst


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a

