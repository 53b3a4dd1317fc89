"""Live studies around one design, for the explorer: a 2-D design map and a robustness band.

Both take the current :class:`~scalejam_core.scenario.Scenario` and return plain values (numpy
arrays, display units for the varied settings, SI for the metrics); the explorer draws them.
Both run at fixed steps (the scenario's, or its starting steps when they are automatic), so
their cost is known: a 25 x 25 map is 625 designs, a robustness band 256.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .. import _engine as E
from .._layout import N_METRICS
from ..batch import INVALID_REASONS, ColumnResult, pack_columns, run_columns, stroke_ok
from ..loadcases import compare
from ..results import flat_metrics
from ..scenario import Scenario, quantity, setting_names

__all__ = ["ROBUST_NAMES", "DesignMap", "Robustness", "design_map", "map_range", "robustness"]

ROBUST_NAMES = ("mu_s", "mu_c", "v_0")  # the friction coefficients no one knows well
_MAX_MAP_SIDE = 200  # points along one axis of a design map
_MAX_ROBUST_N = 4096


def _fixed_steps(scenario: Scenario, steps: int | str | None) -> int | str:
    if steps is not None:
        return steps
    return scenario.protocol.steps_per_cycle


def map_range(scenario: Scenario, name: str) -> tuple[float, float]:
    """The default axis of ``name`` (display units): its UI range, or +-50% of the current
    value within its metadata range; widened to include the current value."""
    q = quantity(name)
    v = scenario.value(name)
    lo_q = q.lo / q.scale
    hi_q = q.hi / q.scale
    if q.ui:
        lo, hi = q.ui
    elif v != 0.0 and math.isfinite(v):
        lo, hi = sorted((0.5 * v, 1.5 * v))
    else:
        lo, hi = lo_q, (hi_q if math.isfinite(hi_q) else lo_q + 1.0)
    lo, hi = max(lo, lo_q), min(hi, hi_q)
    if math.isfinite(v):
        lo, hi = min(lo, v), max(hi, v)
    return float(lo), float(hi)


def grid(lo: float, hi: float, m: int) -> np.ndarray:
    """``m`` evenly spaced values from ``lo`` to ``hi``, rounded to two digits finer than their
    spacing (alpha 60-80 in 4: 60, 66.67, 73.33, 80), so that a cell's value reads the same in
    its box, its link and its hover; the ends are rounded inwards, so they stay in [lo, hi]."""
    vals = np.linspace(lo, hi, m)
    d = max(0, math.ceil(-math.log10((hi - lo) / (m - 1))) + 2)
    q = 10.0 ** -d
    vals[1:-1] = np.round(vals[1:-1], d)
    first, last = round(lo, d), round(hi, d)
    if first < lo - 1e-6 * q:
        first = round(first + q, d)
    if last > hi + 1e-6 * q:
        last = round(last - q, d)
    if first < last:
        vals[0], vals[-1] = first, last
    return vals


@dataclass(frozen=True, eq=False)
class DesignMap:
    """Metrics over a grid of two settings around a design.

    ``values[metric]`` has shape (len(y_values), len(x_values)): row i is ``y_values[i]``, column
    j is ``x_values[j]`` (display units, the ``--set`` unit named by ``x_unit``/``y_unit``).
    ``current`` is the design's own (x, y). Invalid cells are NaN, with their reason in
    ``reason`` (codes into :data:`~scalejam_core.batch.INVALID_REASONS`).
    """

    x: str
    y: str
    x_values: np.ndarray
    y_values: np.ndarray
    x_unit: str
    y_unit: str
    current: tuple[float, float]
    values: dict[str, np.ndarray]
    reason: np.ndarray
    steps_per_cycle: int

    @property
    def valid(self) -> np.ndarray:
        return self.reason == 0

    def cell_values(self, i: int, j: int) -> dict[str, float]:
        """The settings (display units) of cell (i, j): what a click sets the sliders to."""
        return {self.x: float(self.x_values[j]), self.y: float(self.y_values[i])}

    def reason_text(self, i: int, j: int) -> str:
        return INVALID_REASONS[int(self.reason[i, j])]


def design_map(scenario: Scenario, x: str, y: str, *, n: int | tuple[int, int] = 25,
               x_range: tuple[float, float] | None = None,
               y_range: tuple[float, float] | None = None,
               steps: int | str | None = None, threads: int | None = None) -> DesignMap:
    """Every metric over an ``n`` x ``n`` grid (or (nx, ny)) of settings ``x`` and ``y`` around
    ``scenario``; ranges in display units, by default :func:`map_range`'s."""
    names = setting_names()
    for axis, name in (("x", x), ("y", y)):
        if name not in names:
            raise ValueError(f"{axis} = {name!r} is not a setting; known: {', '.join(names)}")
    if x == y:
        raise ValueError(f"x and y are both {x!r}; choose two different settings")
    nx, ny = (n, n) if isinstance(n, int) else n
    for axis, m in (("x", nx), ("y", ny)):
        if isinstance(m, bool) or not isinstance(m, int) or not 2 <= m <= _MAX_MAP_SIDE:
            raise ValueError(f"n ({axis}) = {m!r} is out of range; valid [2, {_MAX_MAP_SIDE}]")
    axes = []
    for name, rng, m in ((x, x_range, nx), (y, y_range, ny)):
        lo, hi = map_range(scenario, name) if rng is None else rng
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"the range of {name} = {rng!r} must be finite with lo < hi")
        vals = grid(lo, hi, m)
        if name == "cycles":
            vals = np.unique(np.round(vals))
        axes.append(vals)
    xv, yv = axes
    gx, gy = np.meshgrid(xv, yv)  # (ny, nx)
    cols = {x: gx.ravel() * quantity(x).scale, y: gy.ravel() * quantity(y).scale}
    res = run_columns(scenario, cols, steps=_fixed_steps(scenario, steps), invalid="mask",
                      threads=threads)
    shape = gx.shape
    values = {k: v.reshape(shape) for k, v in res.flat().items()}
    used = res.steps_per_cycle[res.valid]
    return DesignMap(x=x, y=y, x_values=xv, y_values=yv, x_unit=quantity(x).display_unit,
                     y_unit=quantity(y).display_unit,
                     current=(scenario.value(x), scenario.value(y)), values=values,
                     reason=res.reason.reshape(shape),
                     steps_per_cycle=int(used.max()) if used.size else 0)


@dataclass(frozen=True, eq=False)
class Robustness:
    """The spread of a design's metrics and force curves over a band of uncertain settings.

    ``sample`` (n, len(names)) holds the settings drawn (display units); ``metrics[key]`` each
    sample's value (NaN where it does not exist or the sample is invalid); ``spread[key]`` the
    nominal value and min, max, mean, std and the ``percentiles`` over the valid samples.
    ``force_band[tag]`` (tag ``jammed``/``unjammed``) has shape (len(percentiles), n_samples):
    the force [N] at each protocol sample, percentile by percentile over the design samples,
    against ``displacement`` [m]: a band to draw on the hysteresis plot.
    """

    names: tuple[str, ...]
    bounds: dict[str, tuple[float, float]]  # display units
    sample: np.ndarray
    reason: np.ndarray
    metrics: dict[str, np.ndarray]
    nominal: dict[str, float | bool | None]
    spread: dict[str, dict[str, float]]
    percentiles: tuple[float, ...]
    displacement: np.ndarray
    force_band: dict[str, np.ndarray]
    steps_per_cycle: int

    @property
    def valid(self) -> np.ndarray:
        return self.reason == 0


def robustness(scenario: Scenario, band: float | Mapping[str, float] = 0.2, *,
               names: Sequence[str] = ROBUST_NAMES, n: int = 256, seed: int = 0,
               percentiles: Sequence[float] = (0.0, 5.0, 50.0, 95.0, 100.0),
               steps: int | str | None = None,
               stopped: Callable[[], bool] | None = None) -> Robustness:
    """Metrics and force curves of ``scenario`` with each setting of ``names`` drawn (a
    scrambled Sobol sample of ``n``, seeded) from its value times (1 +- band), clipped to its
    metadata range. ``band``: one relative half-width for all, or one per name. ``stopped``:
    asked between windows of samples; True raises ``InterruptedError``."""
    from scipy.stats import qmc  # noqa: PLC0415  (scipy.stats is slow to import)

    names = tuple(names)
    if not names:
        raise ValueError("names is empty; give at least one setting to vary")
    for name in names:
        if name not in setting_names() or name == "cycles":
            raise ValueError(f"{name!r} cannot be varied here; give settings such as "
                             f"{', '.join(ROBUST_NAMES)}")
    if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= _MAX_ROBUST_N or n & (n - 1):
        raise ValueError(f"n = {n!r} must be a power of 2 in [2, {_MAX_ROBUST_N}] (Sobol points)")
    bands = {k: (band[k] if isinstance(band, Mapping) else band) for k in names}
    bounds: dict[str, tuple[float, float]] = {}
    for k, b in bands.items():
        if isinstance(b, bool) or not isinstance(b, (int, float)) or not 0.0 <= b <= 1.0:
            raise ValueError(f"band of {k} = {b!r} is out of range; valid [0, 1] (relative)")
        q = quantity(k)
        v = scenario.value(k)
        lo, hi = sorted((v * (1.0 - b), v * (1.0 + b)))
        bounds[k] = (max(lo, q.lo / q.scale), min(hi, q.hi / q.scale))
    pcts = tuple(float(p) for p in percentiles)
    if not pcts or not all(0.0 <= p <= 100.0 for p in pcts):
        raise ValueError(f"percentiles = {percentiles!r} must lie in [0, 100]")
    n_steps = _fixed_steps(scenario, steps)
    fixed = scenario.with_steps(n_steps)
    if fixed.auto_steps:  # "auto": the nominal design's automatic steps, for every sample
        n_steps = scenario.with_steps("auto").run().resolution.steps_per_cycle or n_steps
        fixed = scenario.with_steps(n_steps)
    protocol = fixed.protocol
    u = qmc.Sobol(len(names), scramble=True, rng=np.random.default_rng(seed)).random_base2(
        int(math.log2(n)))
    lows = np.array([bounds[k][0] for k in names])
    highs = np.array([bounds[k][1] for k in names])
    sample = lows + u * (highs - lows)
    cols = {k: sample[:, j] * quantity(k).scale for j, k in enumerate(names)}
    packed = pack_columns(fixed, cols)
    reason = packed.reason.copy()
    rows = np.flatnonzero(reason == 0)
    if fixed.design.load.kind == "bending" and rows.size:
        rows = stroke_ok(fixed, cols, packed, rows, protocol, reason, "mask")
    m = rows.size
    ns = protocol.n_samples
    metrics = np.full((n, 2, N_METRICS), np.nan)
    band_out = {t: np.full((len(pcts), ns), np.nan) for t in ("jammed", "unjammed")}
    if m:  # the metrics and the force's percentiles, not the m time series (issue 18.1)
        run_metrics, envelope = E.run_band(packed.coef[rows], packed.tensions[rows], protocol,
                                           pcts, stopped=stopped)
        E.snap(run_metrics, float(np.ptp(protocol.x)))
        metrics[rows] = run_metrics
        for j, tag in enumerate(("jammed", "unjammed")):
            band_out[tag] = envelope[j]
    steps_used = np.where(reason == 0, protocol.steps_per_cycle, 0)
    flat = ColumnResult(metrics=metrics, tensions=packed.tensions,
                        self_locking=packed.self_locking, reason=reason,
                        steps_per_cycle=steps_used, converged=None).flat()
    nominal = flat_metrics(compare(fixed.design, protocol))
    spread: dict[str, dict[str, float]] = {}
    ok = reason == 0
    for key, values in flat.items():
        if key.endswith("self_locking"):
            continue
        v = values[ok]
        v = v[np.isfinite(v)]
        nom = nominal[key]
        entry = {"nominal": math.nan if nom is None else float(nom), "count": float(v.size)}
        if v.size:
            entry.update(min=float(v.min()), max=float(v.max()), mean=float(v.mean()),
                         std=float(v.std()))
            for p, q in zip(pcts, np.percentile(v, pcts), strict=True):
                entry[f"p{p:g}"] = float(q)
        spread[key] = entry
    return Robustness(names=names, bounds=bounds, sample=sample, reason=reason, metrics=flat,
                      nominal=nominal, spread=spread, percentiles=pcts,
                      displacement=protocol.x, force_band=band_out,
                      steps_per_cycle=protocol.steps_per_cycle)

