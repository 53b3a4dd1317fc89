"""Global sensitivity of one metric to the sampled settings: Sobol (Saltelli) and Morris indices.

SALib draws the points (``SALib.sample.sobol`` or ``SALib.sample.morris``) from the spec's
``sample.ranges`` with its ``seed``, the sweep engine runs them (in-process or on a Dask
cluster, in chunks), and SALib's analysers give the indices with their confidence intervals
(bootstrap, ``conf_level``). The result is the sweep's Dataset over ``sample`` with the indices
added over a ``parameter`` dimension:

* Sobol: ``sobol_S1``, ``sobol_S1_conf`` (first order), ``sobol_ST``, ``sobol_ST_conf`` (total);
* Morris: ``morris_mu_star``, ``morris_mu_star_conf``, ``morris_sigma``, ``morris_mu``.

``sample.n`` is SALib's N: Sobol runs N (D + 2) designs (N a power of 2), Morris N (D + 1)
(N trajectories); D is the number of ranges.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..batch import INVALID_REASONS
from .dataset import metric_names, to_dataset, utc_now
from .spec import SweepSpec
from .sweep import CHUNK_RANGE, DEFAULT_CHUNK, Executor, InProcess, SweepPlan, sweep_layout

__all__ = ["METHODS", "SensitivityResult", "run_sensitivity"]

METHODS = ("sobol", "morris")
MORRIS_LEVELS = 4  # grid levels of the Morris design (SALib's default)
_RESAMPLES = 1000  # bootstrap resamples for the confidence intervals
_INSTALL = "pip install 'scalejam[study]'"


def _salib() -> Any:
    try:
        import SALib  # noqa: PLC0415, F401  (an optional extra)
    except ImportError:
        raise ValueError(f"sensitivity needs SALib: {_INSTALL}") from None
    from SALib.analyze import morris as morris_analyze  # noqa: PLC0415
    from SALib.analyze import sobol as sobol_analyze  # noqa: PLC0415
    from SALib.sample import morris as morris_sample  # noqa: PLC0415
    from SALib.sample import sobol as sobol_sample  # noqa: PLC0415

    return sobol_sample, sobol_analyze, morris_sample, morris_analyze


@dataclass(frozen=True, eq=False)
class SensitivityResult:
    """Indices of ``metric`` per parameter (``indices[name]`` arrays over ``names``)."""

    method: str
    metric: str
    names: tuple[str, ...]
    indices: dict[str, np.ndarray]
    conf_level: float
    n_designs: int
    dataset: Any  # xarray.Dataset: samples, every metric, and the indices

    def table(self) -> str:
        pct = f"{self.conf_level:.0%}"
        if self.method == "sobol":
            head = f"{'parameter':<14}{'S1':>9}{'+-' + pct:>9}{'ST':>9}{'+-' + pct:>9}"
            rows = [f"{n:<14}{s1:>9.3f}{c1:>9.3f}{st:>9.3f}{ct:>9.3f}"
                    for n, s1, c1, st, ct in zip(self.names, self.indices["S1"],
                                                 self.indices["S1_conf"], self.indices["ST"],
                                                 self.indices["ST_conf"], strict=True)]
        else:
            head = f"{'parameter':<14}{'mu*':>11}{'+-' + pct:>11}{'sigma':>11}{'mu':>11}"
            rows = [f"{n:<14}{a:>11.4g}{b:>11.4g}{c:>11.4g}{d:>11.4g}"
                    for n, a, b, c, d in zip(self.names, self.indices["mu_star"],
                                             self.indices["mu_star_conf"],
                                             self.indices["sigma"], self.indices["mu"],
                                             strict=True)]
        title = (f"{self.method} indices of {self.metric} over {self.n_designs:,} designs "
                 f"({pct} confidence intervals)")
        return "\n".join([title, head, *rows])


def run_sensitivity(spec: SweepSpec, metric: str, method: str = "sobol", *,
                    executor: Executor | None = None, chunk: int = DEFAULT_CHUNK,
                    conf_level: float = 0.95,
                    chunk_range: tuple[int, int] = CHUNK_RANGE) -> SensitivityResult:
    """Sobol or Morris indices of ``metric`` (a sweep variable, e.g. ``ratio_peak_force``)."""
    import xarray as xr  # noqa: PLC0415

    if metric not in metric_names() or metric.endswith("self_locking"):
        known = [m for m in metric_names() if not m.endswith("self_locking")]
        raise ValueError(f"metric = {metric!r} is not a metric of a sweep; known: "
                         f"{', '.join(known)}")
    if method not in METHODS:
        raise ValueError(f"method = {method!r} is not one of: {', '.join(METHODS)}")
    if not 0.0 < conf_level < 1.0:
        raise ValueError(f"conf_level = {conf_level!r} is out of range; valid (0, 1)")
    if spec.grid:
        raise ValueError("sensitivity takes its parameters from sample.ranges; remove the grid "
                         f"({', '.join(n for n, _ in spec.grid)}) or move it into the ranges")
    if spec.sample is None:
        raise ValueError("sensitivity needs sample.ranges (the parameters and their bounds) "
                         "and sample.n")
    s = spec.sample
    sobol_sample, sobol_analyze, morris_sample, morris_analyze = _salib()
    problem = {"num_vars": len(s.names), "names": list(s.names),
               "bounds": [list(b) for b in s.bounds]}
    if method == "sobol":
        if s.n & (s.n - 1):
            raise ValueError(f"sample.n = {s.n}: Sobol indices need N a power of 2")
        x = sobol_sample.sample(problem, s.n, calc_second_order=False, seed=s.seed)
    else:
        x = morris_sample.sample(problem, s.n, num_levels=MORRIS_LEVELS, seed=s.seed)
    plan = SweepPlan(scenario=spec.scenario, grid=(), sample_names=s.names,
                     sample=np.ascontiguousarray(x), steps=spec.steps,
                     chunk=max(min(chunk, chunk_range[1]), chunk_range[0]))
    ex: Executor = InProcess() if executor is None else executor
    values: dict[str, np.ndarray] = {}
    for chunk_k, arrays in ex.map_unordered(plan, range(plan.n_chunks)):
        start, stop = plan.bounds(chunk_k)
        for name, a in arrays.items():
            values.setdefault(name, np.empty(plan.n_designs, dtype=a.dtype))[start:stop] = a
    y = values[metric]
    bad = ~np.isfinite(y)
    if bad.any():
        codes = values["invalid_reason"][bad]
        why = [f"{int((codes == c).sum()):,} invalid ({INVALID_REASONS[c]})"
               for c in np.unique(codes) if c]
        absent = int((codes == 0).sum())
        if absent:
            why.append(f"{absent:,} where it does not exist")
        raise ValueError(f"{metric} has no value for {int(bad.sum()):,} of {y.size:,} designs: "
                         f"{'; '.join(why)}; narrow sample.ranges (or choose another metric)")
    if method == "sobol":
        r = sobol_analyze.analyze(problem, y, calc_second_order=False,
                                  num_resamples=_RESAMPLES, conf_level=conf_level, seed=s.seed)
        keys = ("S1", "S1_conf", "ST", "ST_conf")
    else:
        r = morris_analyze.analyze(problem, x, y, num_resamples=_RESAMPLES,
                                   conf_level=conf_level, num_levels=MORRIS_LEVELS, seed=s.seed)
        keys = ("mu_star", "mu_star_conf", "sigma", "mu")
    indices = {k: np.asarray(r[k], dtype=np.float64) for k in keys}
    lay = sweep_layout(plan, spec, utc_now())
    coords = {n: x[:, j] for j, n in enumerate(plan.sample_names)}
    ds = to_dataset(lay, coords, values)
    words = {"S1": "first-order Sobol index", "ST": "total Sobol index",
             "mu_star": "Morris mean absolute elementary effect",
             "sigma": "Morris standard deviation of the elementary effects",
             "mu": "Morris mean elementary effect"}
    for k in keys:
        base = k.removesuffix("_conf")
        long = words[base] + (f" ({conf_level:.0%} confidence half-width)" if k.endswith("_conf")
                              else "") + f" of {metric}"
        ds[f"{method}_{k}"] = xr.Variable(("parameter",), indices[k],
                                          {"long_name": long, "units": "1" if method == "sobol"
                                           else ds[metric].attrs.get("units", "1")})
    ds = ds.assign_coords(parameter=("parameter", np.array(s.names, dtype=str)))
    ds.attrs.update(title=f"scalejam {method} sensitivity of {metric}",
                    sensitivity_method=method, sensitivity_metric=metric,
                    sensitivity_conf_level=conf_level, sensitivity_N=s.n,
                    sensitivity_resamples=_RESAMPLES)
    if method == "morris":
        ds.attrs["morris_levels"] = MORRIS_LEVELS
    return SensitivityResult(method=method, metric=metric, names=s.names, indices=indices,
                             conf_level=conf_level, n_designs=plan.n_designs, dataset=ds)

