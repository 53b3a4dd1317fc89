"""Fit the model to measured force-displacement cycles, and report how sure the fit is.

Pipeline: :class:`~scalejam_core.measurements.Measurement` + :class:`~scalejam_core.scenario.
Scenario` + free parameter names -> :func:`fit` -> :class:`FitResult`. The optimiser is scipy's
``least_squares`` (trust-region reflective, bounded); this package writes only the residual
function (:mod:`.problem`), the bounds from the parameters' metadata (:mod:`.bounds`), and the
statistics at the optimum (:mod:`.uncertainty`); :mod:`.result` holds what a fit returns, and
this module runs the starts and puts the result together.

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
from collections.abc import Callable, Mapping, Sequence
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from ..measurements import Measurement, read_measurements
from ..scenario import Scenario, quantity, setting_names
from .bounds import FitBound, at_bound, fit_bounds
from .problem import DIFF_STEP_SAMPLES, Loss, Problem, Stopped, solve
from .result import CurveFit, FitResult, ParameterEstimate, StartOutcome, curve_stats
from .uncertainty import (
    CORRELATION_LIMIT,
    DEFAULT_BOOTSTRAP,
    IntervalMethod,
    bootstrap,
    correlation,
    correlation_warnings,
    covariance,
    jacobian_intervals,
    profile,
    row_weights,
    t_quantile,
)

__all__ = ["CORRELATION_LIMIT", "DEFAULT_BOOTSTRAP", "DEFAULT_STARTS", "DIFF_STEP_SAMPLES",
           "CurveFit", "FitBound", "FitResult", "IntervalMethod", "Loss", "ParameterEstimate",
           "StartOutcome", "fit", "fit_bounds"]

DEFAULT_STARTS = 6  # the scenario's values and five Sobol points
# The extra starts are drawn near the start, where the cost carries information: within a
# factor of 4 in log coordinates, within 3 x the start's magnitude in linear ones (far from it,
# a friction coefficient never lets the scales slip and the cost is flat).
_LOG_SPREAD = math.log(4.0)
_LINEAR_SPREAD = 3.0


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
    prob = Problem(data, scenario, box, loss_, float(f_scale), progress, cancel)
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
            res = solve(prob, prob, z_start, lo, hi, budget)
        except (Stopped, KeyboardInterrupt) as e:
            stopped = True
            why = "cancelled" if isinstance(e, Stopped) else "interrupted (Ctrl-C)"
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




def _disp(prob: Problem, z: Any) -> tuple[float, ...]:
    return () if z is None else tuple(prob.values(z).values())


def _sobol_starts(prob: Problem, lo: np.ndarray, hi: np.ndarray, k: int, seed: int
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




def _stopped_result(prob: Problem, box: tuple[FitBound, ...], outcomes: list[StartOutcome],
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
    curves, rmse, r2 = curve_stats(prob, fitted, r)
    p = len(box)
    return FitResult(
        parameters=params, correlation=tuple((None,) * p for _ in range(p)),
        curves=tuple(curves), rmse_N=rmse, r2=r2, n_points=prob.n, converged=False,
        stopped=True, message="stopped before convergence", warnings=tuple(warn),
        scenario=fitted, start_scenario=prob.scenario,
        n_evaluations=prob.evaluations, cost=prob.cost_of(r),
        sigma_N=math.sqrt(2.0 * prob.cost_of(r) / max(prob.n - p, 1)), loss=prob.loss,
        f_scale_N=prob.f_scale, interval=interval, starts=tuple(outcomes), bounds=box)




def _finish(prob: Problem, res: Any, outcomes: list[StartOutcome], interval: IntervalMethod,
            n_bootstrap: int, seed: int, budget: int, warn: list[str]) -> FitResult:
    """The statistics at the best start's optimum ``res``, packed as a :class:`FitResult`."""
    box = prob.box
    dof = prob.n - len(box)
    cost = float(res.cost)
    z, r, values, cov_z, live = _optimum(prob, res, warn)
    # res.jac is d r / d z (scaled by the robust loss's weights when the loss is not linear);
    # the chain rule takes it to display units: d r / d v = (d r / d z) / (d v / d z).
    dvdz = np.array([b.dv_dz(values[b.name]) for b in box])
    cov = cov_z * np.outer(dvdz, dvdz)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    converged = bool(res.status > 0)
    if not converged:
        warn.append(f"the best start did not converge within {budget} evaluations "
                    f"({res.message})")
    corr = correlation(cov, se, live)
    correlation_warnings(prob.names, corr, warn)
    edges = at_bound(box, values, warn)
    on_limit = _relation_warning(prob, z, warn)
    _multimodal_warning(prob, outcomes, cost, warn)
    prob.reset_best()
    fitted = prob.scenario.with_values(values)
    curves, rmse, r2 = curve_stats(prob, fitted, r)  # plain residuals, whatever the loss
    jac_ci = jacobian_intervals(box, values, se, live, dof)
    method = _interval_kind(prob.names, interval, curves, corr, on_limit, warn)
    ci, method = _intervals(prob, res, method, se, jac_ci, n_bootstrap, seed, budget, warn)
    shown = method is not IntervalMethod.NONE
    params = tuple(ParameterEstimate(
        name=b.name, value=values[b.name],
        stderr=float(se[i]) if shown and live[i] and math.isfinite(se[i]) else None,
        ci95=ci[i] if live[i] else None, ci95_jacobian=jac_ci[i],
        unit=quantity(b.name).display_unit, start=prob.scenario.value(b.name),
        bounds=(b.lo, b.hi), at_bound=edges[i])
        for i, b in enumerate(box))
    if prob.progress is not None:
        prob.progress(prob.evaluations, cost)
    return FitResult(
        parameters=params, correlation=tuple(tuple(None if not math.isfinite(c) else float(c)
                                                   for c in row) for row in corr),
        curves=tuple(curves), rmse_N=rmse, r2=r2, n_points=prob.n, converged=converged,
        stopped=False, message=str(res.message), warnings=tuple(warn), scenario=fitted,
        start_scenario=prob.scenario, n_evaluations=prob.evaluations, cost=cost,
        sigma_N=math.sqrt(2.0 * cost / dof), loss=prob.loss, f_scale_N=prob.f_scale,
        interval=method, starts=tuple(outcomes), bounds=box)


def _optimum(prob: Problem, res: Any, warn: list[str]
             ) -> tuple[np.ndarray, np.ndarray, dict[str, float], np.ndarray, np.ndarray]:
    """(z, residuals, values, cov_z, live) at the optimum, parameters without effect parked.

    A parameter without effect wandered with the starts: it is put back where it began, if the
    cost does not notice (it has no effect there either).
    """
    box = prob.box
    z = np.asarray(res.x, dtype=float)
    r = np.asarray(res.fun, dtype=float)
    values = prob.values(z)
    cov_z, live = covariance(np.asarray(res.jac, dtype=float),
                             row_weights(prob, r, len(box)), prob.names, warn)
    if not live.all():
        back = z.copy()
        back[~live] = [b.to_z(prob.scenario.value(b.name)) for b, k in zip(box, live,
                                                                            strict=True) if not k]
        r_back = prob(back)
        if prob.cost_of(r_back) <= float(res.cost) * (1.0 + 1e-12):
            z, r, values = back, r_back, prob.values(back)
            values.update({b.name: prob.scenario.value(b.name)
                           for b, k in zip(box, live, strict=True) if not k})
    return z, r, values, cov_z, live


def _interval_kind(names: Sequence[str], asked: IntervalMethod, curves: Sequence[CurveFit],
                   corr: np.ndarray, on_limit: bool, warn: list[str]) -> IntervalMethod:
    """The intervals to show: none for a misfit; profile where the Jacobian's cannot be trusted.

    A curve whose residuals are systematic (see :mod:`.goodness`) gets a warning in words, and
    then no interval is shown: every method here assumes independent noise. Where the optimum
    lies on a limit the model enforces, or two estimates correlate beyond
    :data:`CORRELATION_LIMIT`, Jacobian intervals are replaced by profile-likelihood ones.
    """
    misfits = [c for c in curves if c.systematic]
    for c in misfits:
        warn.append(f"curve {c.name!r}: the residuals are systematic, not noise (lag-1 "
                    f"autocorrelation {c.lag1:.2f}; RMSE {c.rmse_N * 1e3:.3g} mN against "
                    f"{c.noise_N * 1e3:.3g} mN of noise implied by successive differences): "
                    "the model misses part of this curve; check its options and reading")
    if misfits:
        warn.append("no intervals are shown: with systematic residuals no interval here would "
                    "hold the truth as often as it claims")
        return IntervalMethod.NONE
    if asked is not IntervalMethod.JACOBIAN:
        return asked
    p = len(names)
    pairs = [f"{names[i]} and {names[k]}" for i in range(p) for k in range(i + 1, p)
             if math.isfinite(corr[i, k]) and abs(corr[i, k]) > CORRELATION_LIMIT]
    why = (["the optimum lies on a limit the model enforces"] if on_limit else []) + (
        [f"{', '.join(pairs)} correlate beyond |r| = {CORRELATION_LIMIT}"] if pairs else [])
    if not why:
        return asked
    warn.append(f"the Jacobian intervals are not reliable here ({'; '.join(why)}): the "
                "intervals shown are profile-likelihood ones")
    return IntervalMethod.PROFILE


def _intervals(prob: Problem, res: Any, interval: IntervalMethod, se: np.ndarray,
               jac_ci: list[tuple[float, float] | None], n_bootstrap: int, seed: int,
               budget: int, warn: list[str]
               ) -> tuple[list[tuple[float, float] | None], IntervalMethod]:
    """The intervals shown, by ``interval``; the Jacobian's when the others are stopped."""
    dof = prob.n - len(prob.box)
    if interval is IntervalMethod.NONE:
        return [None] * len(prob.box), interval
    try:
        if interval is IntervalMethod.PROFILE:
            return profile(prob, res, se, t_quantile(dof) ** 2 / dof, warn), interval
        if interval is IntervalMethod.BOOTSTRAP:
            return bootstrap(prob, res, n_bootstrap, seed, budget, warn), interval
    except (Stopped, KeyboardInterrupt):
        warn.append(f"the {interval.value} intervals were stopped before they finished; the "
                    "intervals shown are the Jacobian's")
    return list(jac_ci), IntervalMethod.JACOBIAN


def _relation_warning(prob: Problem, z: np.ndarray, warn: list[str]) -> bool:
    """Warn (and True) when a finite-difference step from the optimum crosses a relation."""
    for i, b in enumerate(prob.box):
        for sign in (1.0, -1.0):
            zz = z.copy()
            zz[i] = min(max(zz[i] + sign * 2.0 * prob.diff_step * max(1.0, abs(zz[i])),
                            b.to_z(b.lo)), b.to_z(b.hi))
            if not prob.feasible(zz):
                warn.append(f"the optimum lies on a limit the model enforces (moving {b.name} "
                            "by a finite-difference step gives a design it refuses, such as "
                            "mu_c > mu_s): the Jacobian there is not reliable")
                return True
    return False


def _multimodal_warning(prob: Problem, outcomes: list[StartOutcome], cost: float,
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


