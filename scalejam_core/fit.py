"""Fit the model to measured force-displacement cycles, and report how sure the fit is.

Pipeline: :class:`~scalejam_core.measurements.Measurement` + :class:`~scalejam_core.scenario.
Scenario` + free parameter names -> :func:`fit` -> :class:`FitResult`. The optimiser is scipy's
``least_squares`` (trust-region reflective, bounded); this module writes only the residual
function, the bounds from the parameters' metadata, and the statistics at the optimum.

* Each curve drives the model with its measured displacement history (a ``SampledProtocol``),
  at its measured wire tension (``simulate(..., wire_tension=...)``, which bypasses the section 7
  pressure coupling: the tension a bench measures is the effective one). A curve without a
  tension was measured at the scenario's jammed tension, coupling included.
* Residuals are model minus measured force [N] at every sample, loading and unloading.
* The free parameters are optimised in scaled coordinates (see :class:`FitBound`); values come
  back in the units ``--set`` uses.
* The stick/slip break makes the cost non-smooth: the fit starts from the scenario's values and
  from a seeded Sobol sample near them inside the box, keeps the best, and takes finite
  differences with a relative step of about ten samples' worth (:data:`DIFF_STEP_SAMPLES`), not
  machine-epsilon steps. Profile and bootstrap intervals are offered where the Jacobian is not
  to be trusted (docs/model.md, "Fitting measured cycles").
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from .loadcases import simulate
from .measurements import CurveView, Measurement, overlay_curves, read_measurements
from .scenario import Scenario, quantity, setting_names

Vector = Sequence[float] | np.ndarray  # fit coordinates z, one per free parameter

__all__ = ["CORRELATION_LIMIT", "DEFAULT_STARTS", "DIFF_STEP_SAMPLES", "CurveFit", "FitBound",
           "FitResult", "IntervalMethod", "Loss", "ParameterEstimate", "StartOutcome", "fit",
           "fit_bounds"]

# Two parameters whose estimates correlate more than this cannot be told apart by the data.
CORRELATION_LIMIT = 0.95
# Relative finite-difference step in the fit coordinates: DIFF_STEP_SAMPLES / (samples of the
# shortest curve), within [DIFF_STEP_MIN, DIFF_STEP_MAX]. The break moves by whole samples, so
# the residuals have kinks about one sample's force increment apart; a step of ten of them
# measures the slope of the cost rather than of a kink, and stays small against its curvature
# (docs/model.md, "Fitting measured cycles"). 2,000 samples: 5e-3.
DIFF_STEP_SAMPLES = 10.0
DIFF_STEP_MIN, DIFF_STEP_MAX = 1e-3, 5e-2
DEFAULT_STARTS = 6  # the scenario's values and five Sobol points
DEFAULT_BOOTSTRAP = 200  # replicates; the percentile interval's 2.5% tail holds five of them
_PROGRESS_INTERVAL = 0.1  # [s] between progress calls
# A box is "absurdly wide" past these: then the UI range (or the start x/÷ 100) is searched.
_WIDE_DECADES = 1e4  # hi/lo of a positive range
_WIDE_SPAN = 1e3  # span of a range through zero, over the start's magnitude
_FALLBACK_FACTOR = 100.0  # start/100 .. start*100 when a wide range has no UI range
_LOG_RATIO = 100.0  # a positive box wider than this is searched in log coordinates
# The extra starts are drawn near the start, where the cost carries information: within a
# factor of 4 in log coordinates, within 3 x the start's magnitude in linear ones (far from it,
# a friction coefficient never lets the scales slip and the cost is flat).
_LOG_SPREAD = math.log(4.0)
_LINEAR_SPREAD = 3.0
_AT_BOUND = 1e-6  # an estimate this close to a bound (share of the box) is at it
_PROFILE_BISECTIONS = 8
_PROFILE_MAX_STEPS = 12


class Loss(str, Enum):
    """The loss of ``least_squares``: ``linear`` is least squares; the others damp outliers."""

    LINEAR = "linear"
    SOFT_L1 = "soft_l1"
    HUBER = "huber"
    CAUCHY = "cauchy"


class IntervalMethod(str, Enum):
    """How the 95% intervals are found."""

    JACOBIAN = "jacobian"  # s^2 (J^T J)^-1 at the optimum, t quantile with n - p dof
    PROFILE = "profile"  # profile likelihood: refit the others with one parameter fixed
    BOOTSTRAP = "bootstrap"  # residual bootstrap, percentile interval


@dataclass(frozen=True)
class FitBound:
    """Where one free parameter is searched, in display units, and why there.

    Coordinates: ``log`` boxes use z = 1 + ln(v/lo); linear ones z = 1 + (v - lo)/typ with
    typ the start's magnitude, so that z is of order one and never near zero (the relative
    finite-difference step stays meaningful).
    """

    name: str
    lo: float
    hi: float
    log: bool
    typ: float
    reason: str  # "metadata", "UI range (metadata range too wide)", "start x/÷ 100", "given"

    def to_z(self, v: float) -> float:
        return 1.0 + (math.log(v / self.lo) if self.log else (v - self.lo) / self.typ)

    def to_value(self, z: float) -> float:
        v = self.lo * math.exp(z - 1.0) if self.log else self.lo + (z - 1.0) * self.typ
        return min(max(v, self.lo), self.hi)

    def dv_dz(self, v: float) -> float:
        return v if self.log else self.typ


def _wide(lo: float, hi: float, start: float) -> bool:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return True
    if lo > 0.0:
        return hi / lo > _WIDE_DECADES
    return start != 0.0 and (hi - lo) > _WIDE_SPAN * abs(start)


def fit_bounds(scenario: Scenario, free: Sequence[str],
               bounds: Mapping[str, tuple[float, float]] | None = None) -> tuple[FitBound, ...]:
    """The search box of each free parameter [display units].

    The metadata range (``quantity(name).lo/hi``); where it is infinite or absurdly wide (a
    positive range over four decades, or a range through zero over 1,000 times the start), the
    parameter's UI range instead, or start/100 .. start x 100 when it has none; always widened
    to hold the start. ``bounds`` (display units) overrides, within the metadata range.
    """
    out = []
    given = dict(bounds or {})
    for name in given:
        if name not in free:
            raise ValueError(f"bounds: {name!r} is not a free parameter ({', '.join(free)})")
    for name in free:
        q = quantity(name)
        start = scenario.value(name)
        lo, hi = q.lo / q.scale, q.hi / q.scale
        if q.lo_open:
            lo = math.nextafter(lo, math.inf) if lo != 0.0 else min(1e-9 * hi, 1e-9)
        if q.hi_open:
            hi = math.nextafter(hi, -math.inf)
        meta = (lo, hi)
        reason = "metadata"
        if name in given:
            glo, ghi = (float(v) for v in given[name])
            if not (math.isfinite(glo) and math.isfinite(ghi) and meta[0] <= glo < ghi
                    <= meta[1]):
                raise ValueError(f"bounds: {name} = [{glo:g}, {ghi:g}] must be an increasing "
                                 f"pair within {q.range_text(display=True)}")
            if not glo <= start <= ghi:
                raise ValueError(f"bounds: {name} = [{glo:g}, {ghi:g}] does not hold the start "
                                 f"value {start:g} {q.display_unit}".rstrip())
            lo, hi, reason = glo, ghi, "given"
        elif _wide(lo, hi, start):
            if q.ui:
                lo, hi = max(lo, q.ui[0]), min(hi, q.ui[1])
                reason = "UI range (metadata range too wide)"
            elif start > 0.0:
                lo = max(lo, start / _FALLBACK_FACTOR)
                hi = min(hi, start * _FALLBACK_FACTOR)
                reason = "start x/÷ 100 (metadata range too wide, no UI range)"
            lo, hi = min(lo, start), max(hi, start)
        log = lo > 0.0 and hi / lo > _LOG_RATIO
        typ = abs(start) if start != 0.0 else (hi - lo) / 100.0
        out.append(FitBound(name, lo, hi, log, max(typ, (hi - lo) * 1e-6), reason))
    return tuple(out)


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
                "r2": self.r2}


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


class _Stopped(Exception):
    """Raised inside the residual function when the caller cancels."""


def _cancelled(cancel: threading.Event | Callable[[], bool] | None) -> bool:
    if cancel is None:
        return False
    if isinstance(cancel, threading.Event):
        return cancel.is_set()
    return bool(cancel())


def _rho(loss: Loss, z: np.ndarray) -> np.ndarray:
    """scipy's loss functions rho(z), z = (r / f_scale)^2."""
    if loss is Loss.LINEAR:
        return z
    if loss is Loss.SOFT_L1:
        return 2.0 * (np.sqrt(1.0 + z) - 1.0)
    if loss is Loss.HUBER:
        return np.where(z <= 1.0, z, 2.0 * np.sqrt(z) - 1.0)
    return np.log1p(z)  # cauchy


class _Problem:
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
        return 0.5 * self.f_scale ** 2 * float(np.sum(_rho(self.loss, (r / self.f_scale) ** 2)))

    def __call__(self, z: np.ndarray) -> np.ndarray:
        if _cancelled(self.cancel):
            raise _Stopped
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


def _parse_free(free: str | Sequence[str], scenario: Scenario) -> tuple[str, ...]:
    names = [n.strip() for n in (free.split(",") if isinstance(free, str) else free)]
    if not names or any(not n for n in names):
        raise ValueError(f"free = {free!r}: give one or more parameter names, such as "
                         "mu_s,mu_c")
    known = setting_names()
    for n in names:
        if n not in known:
            raise ValueError(f"free: unknown parameter {n!r}; known: {', '.join(known)}")
        if n == "cycles":
            raise ValueError("free: cycles is a whole number and cannot be fitted; set it "
                             "with --set cycles=N")
        if names.count(n) > 1:
            raise ValueError(f"free: {n!r} is given more than once")
        if not math.isfinite(scenario.value(n)):
            raise ValueError(f"free: {n} = inf cannot be a start value; set a finite {n} "
                             "(--set) to fit it")
    return tuple(names)


def _enum(cls: type[Enum], value: Any, what: str) -> Any:
    if isinstance(value, cls):
        return value
    try:
        return cls(value)
    except ValueError:
        raise ValueError(f"{what} = {value!r} is not one of: "
                         f"{', '.join(m.value for m in cls)}") from None


def fit(data: Measurement | str | Path, scenario: Scenario, free: str | Sequence[str], *,
        loss: Loss | str = Loss.LINEAR, f_scale: float | None = None,
        starts: int = DEFAULT_STARTS, seed: int = 0,
        interval: IntervalMethod | str = IntervalMethod.JACOBIAN,
        n_bootstrap: int = DEFAULT_BOOTSTRAP,
        bounds: Mapping[str, tuple[float, float]] | None = None,
        max_evaluations: int | None = None,
        progress: Callable[[int, float], None] | None = None,
        cancel: threading.Event | Callable[[], bool] | None = None) -> FitResult:
    """Fit the ``free`` parameters of ``scenario`` to the measured curves in ``data``.

    ``data``: a :class:`Measurement` or the path of a measurement file. ``free``: setting names
    (any ``--set`` name but ``cycles``), a list or comma-separated text. ``loss``/``f_scale``
    [N]: a robust loss damps residuals beyond f_scale (default 1% of the largest measured
    force). ``starts``: the scenario's values plus ``starts - 1`` Sobol points in the box, drawn
    with ``seed``. ``interval``: how the 95% intervals are found (the Jacobian's are always
    reported too). ``max_evaluations``: the model-evaluation budget of each start (default
    100 per free parameter). ``progress(evaluations, best_cost)`` is called at most every
    0.1 s and once at the end; ``cancel`` (an Event, or a callable that returns True) and
    Ctrl-C stop the fit with the best result so far (``converged=False``, ``stopped=True``).
    """
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario is a {type(scenario).__name__}, not a Scenario")
    if not isinstance(data, Measurement):
        data = read_measurements(data)
    names = _parse_free(free, scenario)
    loss_: Loss = _enum(Loss, loss, "loss")
    method: IntervalMethod = _enum(IntervalMethod, interval, "interval")
    peak = float(max(np.max(np.abs(c.force_N)) for c in data.curves))
    if f_scale is None:
        f_scale = 0.01 * peak if peak > 0.0 else 1.0
    if not (isinstance(f_scale, (int, float)) and math.isfinite(f_scale) and f_scale > 0.0):
        raise ValueError(f"f_scale = {f_scale!r} N must be a positive number")
    for what, v, least, most in (("starts", starts, 1, 1000),
                                 ("n_bootstrap", n_bootstrap, 10, 100_000)):
        if isinstance(v, bool) or not isinstance(v, int) or not least <= v <= most:
            raise ValueError(f"{what} = {v!r} must be a whole number in [{least}, {most}]")
    p = len(names)
    n = data.n_points
    if n <= p:
        raise ValueError(f"{n} measured points cannot determine {p} free parameters")
    budget = 100 * p if max_evaluations is None else int(max_evaluations)
    if budget < 1:
        raise ValueError(f"max_evaluations = {max_evaluations!r} must be at least 1")
    box = fit_bounds(scenario, names, bounds)
    prob = _Problem(data, scenario, box, loss_, float(f_scale), progress, cancel)
    try:
        prob.model(scenario)
    except ValueError as e:
        raise ValueError(f"the start scenario cannot run over the measured curves: {e}") from None
    z0 = np.array([b.to_z(scenario.value(b.name)) for b in box])
    lo = np.array([b.to_z(b.lo) for b in box])
    hi = np.array([b.to_z(b.hi) for b in box])
    spread = np.array([_LOG_SPREAD if b.log else _LINEAR_SPREAD for b in box])
    region = (np.maximum(lo, z0 - spread), np.minimum(hi, z0 + spread))
    firsts = [z0, *_sobol_starts(prob, *region, starts - 1, seed)]
    outcomes: list[StartOutcome] = []
    best: Any = None
    stopped = False
    warn: list[str] = []
    for z_start in firsts:
        before = prob.evaluations
        try:
            res = _least_squares(prob, prob, z_start, lo, hi, budget)
        except (_Stopped, KeyboardInterrupt) as e:
            stopped = True
            why = "cancelled" if isinstance(e, _Stopped) else "interrupted (Ctrl-C)"
            warn.append(f"the fit was {why} after {prob.evaluations} model evaluations; the "
                        "result is the best found so far and its uncertainties are not "
                        "computed")
            outcomes.append(StartOutcome(_disp(prob, z_start), _disp(prob, prob.best_z),
                                         prob.best_cost, -1, prob.evaluations - before))
            break
        outcomes.append(StartOutcome(_disp(prob, z_start), _disp(prob, res.x), float(res.cost),
                                     int(res.status), prob.evaluations - before))
        if best is None or res.cost < best.cost:
            best = res
    if stopped:
        return _stopped_result(prob, box, outcomes, warn, method)
    return _finish(prob, best, outcomes, method, n_bootstrap, seed, budget, warn)


def _least_squares(prob: _Problem, fun: Callable[[np.ndarray], np.ndarray], z0: np.ndarray,
                   lo: np.ndarray, hi: np.ndarray, budget: int) -> Any:
    """scipy's bounded trust-region least squares, with the fit's loss and difference step."""
    from scipy.optimize import least_squares  # noqa: PLC0415 (imported when a fit runs)

    # x_scale="jac": the trust region follows the columns' sizes, which differ by orders of
    # magnitude when two parameters nearly trade off (mu_s and alpha)
    return least_squares(fun, z0, jac="2-point", bounds=(lo, hi), method="trf",
                         loss=prob.loss.value, f_scale=prob.f_scale, diff_step=prob.diff_step,
                         x_scale="jac", max_nfev=budget)


def _disp(prob: _Problem, z: Any) -> tuple[float, ...]:
    return () if z is None else tuple(prob.values(z).values())


def _sobol_starts(prob: _Problem, lo: np.ndarray, hi: np.ndarray, k: int, seed: int
                  ) -> list[np.ndarray]:
    """``k`` feasible points of a scrambled Sobol sequence in the box (seeded)."""
    if k <= 0:
        return []
    from scipy.stats import qmc  # noqa: PLC0415 (scipy.stats costs 0.4 s to import)

    sampler = qmc.Sobol(d=lo.size, scramble=True, seed=seed)
    out: list[np.ndarray] = []
    for _ in range(8):  # draws of 2^m points; infeasible ones (mu_c > mu_s) are skipped
        m = max(1, math.ceil(math.log2(max(2 * k, 2))))
        for u in sampler.random_base2(m) if sampler.num_generated == 0 else sampler.random(
                2 ** m):
            z = lo + u * (hi - lo)
            if prob.feasible(z):
                out.append(z)
                if len(out) == k:
                    return out
    return out


def _stats(prob: _Problem, sc: Scenario, r: np.ndarray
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
            r2=_r2(c.force_N, ri)))
    return curves, float(np.sqrt(np.mean(r ** 2))), _r2(prob.measured, r)


def _r2(measured: np.ndarray, r: np.ndarray) -> float | None:
    sst = float(np.sum((measured - measured.mean()) ** 2))
    return None if sst == 0.0 else 1.0 - float(np.sum(r ** 2)) / sst


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _stopped_result(prob: _Problem, box: tuple[FitBound, ...], outcomes: list[StartOutcome],
                    warn: list[str], interval: IntervalMethod) -> FitResult:
    z = prob.best_z if prob.best_z is not None else np.array([b.to_z(prob.scenario.value(
        b.name)) for b in box])
    r = prob.best_r if prob.best_r is not None else np.zeros(prob.n)
    values = prob.values(z)
    params = tuple(ParameterEstimate(
        name=b.name, value=values[b.name], stderr=None, ci95=None, ci95_jacobian=None,
        unit=quantity(b.name).display_unit, start=prob.scenario.value(b.name),
        bounds=(b.lo, b.hi), at_bound=False) for b in box)
    fitted = prob.scenario.with_values(values)
    curves, rmse, r2 = _stats(prob, fitted, r)
    p = len(box)
    return FitResult(
        parameters=params, correlation=tuple((None,) * p for _ in range(p)),
        curves=tuple(curves), rmse_N=rmse, r2=r2, n_points=prob.n, converged=False,
        stopped=True, message="stopped before convergence", warnings=tuple(warn),
        scenario=fitted, start_scenario=prob.scenario,
        n_evaluations=prob.evaluations, cost=prob.cost_of(r),
        sigma_N=math.sqrt(2.0 * prob.cost_of(r) / max(prob.n - p, 1)), loss=prob.loss,
        f_scale_N=prob.f_scale, interval=interval, starts=tuple(outcomes), bounds=box)


def _covariance(jac: np.ndarray, weights: np.ndarray, names: Sequence[str], warn: list[str]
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


def _row_weights(prob: _Problem, r: np.ndarray, p: int) -> np.ndarray:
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


def _finish(prob: _Problem, res: Any, outcomes: list[StartOutcome], interval: IntervalMethod,
            n_bootstrap: int, seed: int, budget: int, warn: list[str]) -> FitResult:
    box, names = prob.box, prob.names
    p, n = len(box), prob.n
    dof = n - p
    z = np.asarray(res.x, dtype=float)
    values = prob.values(z)
    r = np.asarray(res.fun, dtype=float)
    cost = float(res.cost)
    s2 = 2.0 * cost / dof
    # res.jac is d r / d z (scaled by the robust loss's weights when the loss is not linear);
    # the chain rule takes it to display units: d r / d v = (d r / d z) / (d v / d z).
    dvdz = np.array([b.dv_dz(values[b.name]) for b in box])
    cov_z, live = _covariance(np.asarray(res.jac, dtype=float), _row_weights(prob, r, p),
                              names, warn)
    if not live.all():
        # a parameter without effect wandered with the starts: put it back where it began, if
        # the cost does not notice (it has no effect there either)
        back = z.copy()
        back[~live] = [b.to_z(prob.scenario.value(b.name)) for b, k in zip(box, live,
                                                                            strict=True) if not k]
        r_back = prob(back)
        if prob.cost_of(r_back) <= cost * (1.0 + 1e-12):
            z, r, values = back, r_back, prob.values(back)
            values.update({b.name: prob.scenario.value(b.name)
                           for b, k in zip(box, live, strict=True) if not k})
    cov = cov_z * np.outer(dvdz, dvdz)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    from scipy import stats  # noqa: PLC0415 (scipy.stats costs 0.4 s to import)

    tq = float(stats.t.ppf(0.975, dof))
    converged = bool(res.status > 0)
    if not converged:
        warn.append(f"the best start did not converge within {budget} evaluations "
                    f"({res.message})")
    corr = np.full((p, p), np.nan)
    for i in range(p):
        for k in range(p):
            if live[i] and live[k] and se[i] > 0.0 and se[k] > 0.0:
                corr[i, k] = 1.0 if i == k else float(
                    np.clip(cov[i, k] / (se[i] * se[k]), -1.0, 1.0))
    for i in range(p):
        for k in range(i + 1, p):
            rik = abs(corr[i, k])
            if math.isfinite(rik) and rik > CORRELATION_LIMIT:
                shown = f"{rik:.2f}" if round(rik, 2) > CORRELATION_LIMIT else f"{rik:.4f}"
                warn.append(f"{names[i]} and {names[k]} cannot be told apart (|r| = "
                            f"{shown} > {CORRELATION_LIMIT})")
    at_bound = []
    for b in box:
        v, width = values[b.name], b.hi - b.lo
        edge = v - b.lo <= _AT_BOUND * width or b.hi - v <= _AT_BOUND * width
        at_bound.append(edge)
        if edge:
            side = "lower" if v - b.lo <= _AT_BOUND * width else "upper"
            bound = b.lo if side == "lower" else b.hi
            warn.append(f"{b.name} = {v:g} is at its {side} bound ({bound:g}, "
                        f"{b.reason}): its interval is not reliable; widen the bounds or fix "
                        "it")
    _relation_warning(prob, z, warn)
    _multimodal_warning(prob, outcomes, cost, warn)
    jac_ci = [None if not (live[i] and math.isfinite(se[i])) else
              (values[b.name] - tq * se[i], values[b.name] + tq * se[i])
              for i, b in enumerate(box)]
    ci: list[tuple[float, float] | None] = list(jac_ci)
    method = interval
    try:
        if interval is IntervalMethod.PROFILE:
            ci = _profile(prob, res, se, tq ** 2 / dof, warn)
        elif interval is IntervalMethod.BOOTSTRAP:
            ci = _bootstrap(prob, res, n_bootstrap, seed, budget, warn)
    except (_Stopped, KeyboardInterrupt):
        warn.append(f"the {interval.value} intervals were stopped before they finished; the "
                    "intervals shown are the Jacobian's")
        ci, method = list(jac_ci), IntervalMethod.JACOBIAN
    params = tuple(ParameterEstimate(
        name=b.name, value=values[b.name],
        stderr=float(se[i]) if live[i] and math.isfinite(se[i]) else None,
        ci95=ci[i], ci95_jacobian=jac_ci[i], unit=quantity(b.name).display_unit,
        start=prob.scenario.value(b.name), bounds=(b.lo, b.hi), at_bound=at_bound[i])
        for i, b in enumerate(box))
    prob.reset_best()
    fitted = prob.scenario.with_values(values)
    curves, rmse, r2 = _stats(prob, fitted, r)  # res.fun: the plain residuals, whatever the loss
    if prob.progress is not None:
        prob.progress(prob.evaluations, cost)
    correlation = tuple(tuple(None if not math.isfinite(c) else float(c) for c in row)
                        for row in corr)
    return FitResult(
        parameters=params, correlation=correlation, curves=tuple(curves), rmse_N=rmse, r2=r2,
        n_points=n, converged=converged, stopped=False, message=str(res.message),
        warnings=tuple(warn), scenario=fitted,
        start_scenario=prob.scenario, n_evaluations=prob.evaluations, cost=cost,
        sigma_N=math.sqrt(s2), loss=prob.loss, f_scale_N=prob.f_scale, interval=method,
        starts=tuple(outcomes), bounds=box)


def _relation_warning(prob: _Problem, z: np.ndarray, warn: list[str]) -> None:
    """Warn when a finite-difference step from the optimum crosses a relation (mu_c <= mu_s)."""
    for i, b in enumerate(prob.box):
        for sign in (1.0, -1.0):
            zz = z.copy()
            zz[i] = min(max(zz[i] + sign * 2.0 * prob.diff_step * max(1.0, abs(zz[i])),
                            b.to_z(b.lo)), b.to_z(b.hi))
            if not prob.feasible(zz):
                warn.append(f"the optimum lies on a limit the model enforces (moving {b.name} "
                            "by a finite-difference step gives a design it refuses, such as "
                            "mu_c > mu_s): the Jacobian there is not reliable")
                return


def _multimodal_warning(prob: _Problem, outcomes: list[StartOutcome], cost: float,
                        warn: list[str]) -> None:
    """Warn when another start ended as deep (within 1%) at clearly different values."""
    best = min(outcomes, key=lambda o: o.cost)
    for o in outcomes:
        if o is best or o.status <= 0 or o.cost > cost * 1.01 + 1e-300:
            continue
        far = [b.name for b, x, y in zip(prob.box, o.end, best.end, strict=True)
               if abs(b.to_z(x) - b.to_z(y)) > 0.05 * max(1.0, abs(b.to_z(y)))]
        if far:
            warn.append(f"two starts ended as deep (cost within 1%) at different {', '.join(far)}"
                        ": the data may not single out one optimum")
            return


def _refit(prob: _Problem, z0: np.ndarray, fixed: int | None, value: float | None,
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
    res = _least_squares(prob, inner, start, lo[keep], hi[keep], budget)
    out = full.copy()
    out[keep] = res.x
    return 2.0 * float(res.cost), out


def _profile(prob: _Problem, res: Any, se: np.ndarray, rise: float, warn: list[str]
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
                s, z_opt = _refit(prob, z_in, i, b.to_z(v), budget)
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
                s, z_opt = _refit(prob, z_in, i, b.to_z(mid), budget)
                if s > limit:
                    outside = mid
                else:
                    inside, z_in = mid, z_opt
            ends.append(0.5 * (inside + outside))
        out.append((min(ends), max(ends)))
    return out


def _bootstrap(prob: _Problem, res: Any, n_boot: int, seed: int, budget: int,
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
            _, z = _refit(prob, z_hat, None, None, budget)
            draws[k] = list(prob.values(z).values())
    finally:
        prob.target = prob.measured
    lo, hi = np.percentile(draws, [2.5, 97.5], axis=0)
    warn.append(f"bootstrap intervals from {n_boot} residual resamples (independent residuals "
                "assumed)")
    return [(float(a), float(b)) for a, b in zip(lo, hi, strict=True)]

