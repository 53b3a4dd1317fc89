"""Result values: one run's time series and metrics, a jammed/unjammed comparison, a batch.

Every array is read-only and has one sample per protocol sample.

A metric that does not exist for a run (no break, say) is **missing**, and missing has one
representation per kind of container: ``None`` in a Python value (:class:`Metrics`,
:class:`Ratios`, :func:`flat_metrics`, and ``null`` in JSON), NaN in a float array (the kernel's
slots, ``batch.ColumnResult``, the studies' maps, bands and datasets). :class:`BatchMetrics`
predates the rule and keeps its public ``numpy.ma`` fields: they mask exactly the NaN entries
of the kernel's slots (and hold 0 under the mask). Nothing else holds inf or NaN.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from enum import IntEnum

import numpy as np

from . import _layout as L
from .parameters import LoadCaseKind

__all__ = ["METRIC_KEYS", "RATIO_KEYS", "BatchMetrics", "Comparison", "MetricRow", "Metrics",
           "Ratios", "Resolution", "ScaleState", "SimulationResult", "comparison_json",
           "flat_metrics", "loading_stiffness", "metric_rows"]


class ScaleState(IntEnum):
    """What the scale chain is doing at a sample."""

    SLIDE_DOWN = L.SLIDE_DOWN  # sliding back toward the seat
    STICK = L.STICK  # jammed: elastic
    RIDE_UP = L.RIDE_UP  # slipping up a flank: the plastic plateau
    FREE = L.FREE  # unjammed: no wire tension, the scales carry nothing


def _opt(v: float) -> float | None:
    return None if math.isnan(v) else float(v)


@dataclass(frozen=True)
class Metrics:
    """What one cycle reports (MODEL.md section 8). SI units, named in each field."""

    wire_tension_N: float  # effective wire tension of the run (pressure coupling included)
    peak_force_N: float  # signed force of largest magnitude
    peak_displacement_m: float  # displacement at the peak force
    break_force_N: float | None  # force at the first stick-to-slip transition while loading
    break_displacement_m: float | None
    elastic_stiffness_N_per_m: float | None  # least squares, loading branch before the break
    plastic_stiffness_N_per_m: float | None  # least squares, loading branch after the break
    secant_stiffness_N_per_m: float | None  # (peak force - start force) / peak displacement
    loop_energy_J: float  # closed integral of F dx over the protocol; positive = dissipated
    end_force_N: float  # force at the last sample
    start_force_N: float  # force at the first sample
    self_locking: bool  # tan(alpha) <= mu_s: the faces can never slip
    break_index: int | None = None  # the sample of the break (None without one)
    break_step_N: float | None = None  # the loading force's step over the sample before it

    @classmethod
    def from_row(cls, row: np.ndarray, wire_tension: float, self_locking: bool) -> Metrics:
        return cls(
            wire_tension_N=float(wire_tension),
            peak_force_N=float(row[L.M_PEAK_F]),
            peak_displacement_m=float(row[L.M_PEAK_X]),
            break_force_N=_opt(row[L.M_BREAK_F]),
            break_displacement_m=_opt(row[L.M_BREAK_X]),
            elastic_stiffness_N_per_m=_opt(row[L.M_K_EL]),
            plastic_stiffness_N_per_m=_opt(row[L.M_K_PL]),
            secant_stiffness_N_per_m=_opt(row[L.M_K_SEC]),
            loop_energy_J=float(row[L.M_LOOP]),
            end_force_N=float(row[L.M_END_F]),
            start_force_N=float(row[L.M_START_F]),
            self_locking=bool(self_locking),
            break_index=None if math.isnan(row[L.M_BREAK_INDEX]) else int(row[L.M_BREAK_INDEX]),
            break_step_N=_opt(row[L.M_BREAK_STEP]),
        )

    JSON_KEYS = (
        "wire_tension_N", "peak_force_N", "break_force_N", "break_displacement_m",
        "elastic_stiffness_N_per_m", "plastic_stiffness_N_per_m", "secant_stiffness_N_per_m",
        "loop_energy_J", "end_force_N", "self_locking",
    )

    def as_json(self) -> dict[str, float | bool | None]:
        """The CLI's JSON shape for one run."""
        d = asdict(self)
        return {k: d[k] for k in self.JSON_KEYS}


METRIC_KEYS: tuple[str, ...] = Metrics.JSON_KEYS
RATIO_KEYS: tuple[str, ...] = ("peak_force", "elastic_stiffness", "plastic_stiffness",
                               "secant_stiffness")


def _ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0.0:
        return None
    return a / b


def loading_stiffness(m: Metrics) -> float | None:
    """The stiffness of the loading branch after the break, or of the whole branch without one.

    An unjammed run (0 N) never breaks, so it has no plastic branch: its one loading branch is
    what a jammed run's plastic branch is compared with.
    """
    if m.plastic_stiffness_N_per_m is not None:
        return m.plastic_stiffness_N_per_m
    return m.elastic_stiffness_N_per_m if m.break_force_N is None else None


@dataclass(frozen=True)
class Ratios:
    """Jammed over unjammed; ``None`` where either side does not exist or the divisor is 0.

    ``plastic_stiffness`` is the jammed run's plastic (post-break) stiffness over the unjammed
    run's :func:`loading_stiffness`: its post-break branch if it breaks, else its whole loading
    branch. It asks "once the scales slip, how much stiffer than the bare sheath is it?", the
    paper's "small change in stiffness constant in tension". The CLI, the explorer and
    ``validate`` all use this one definition.
    """

    peak_force: float | None
    elastic_stiffness: float | None
    plastic_stiffness: float | None
    secant_stiffness: float | None

    @classmethod
    def of(cls, jammed: Metrics, unjammed: Metrics) -> Ratios:
        return cls(
            peak_force=_ratio(jammed.peak_force_N, unjammed.peak_force_N),
            elastic_stiffness=_ratio(jammed.elastic_stiffness_N_per_m,
                                     unjammed.elastic_stiffness_N_per_m),
            plastic_stiffness=_ratio(jammed.plastic_stiffness_N_per_m,
                                     loading_stiffness(unjammed)),
            secant_stiffness=_ratio(jammed.secant_stiffness_N_per_m,
                                    unjammed.secant_stiffness_N_per_m),
        )

    def as_json(self) -> dict[str, float | None]:
        return {k: getattr(self, k) for k in RATIO_KEYS}


@dataclass(frozen=True)
class Resolution:
    """How finely the protocol was sampled, and (with automatic steps) whether it settled.

    ``change`` is the largest relative change of the peak force, break force and loop energy
    between the last two resolutions tried (``None`` unless the steps were chosen
    automatically); ``converged`` says whether it fell below ``tolerance`` within the budget.
    """

    steps_per_cycle: int | None  # None for a sampled protocol
    auto: bool = False
    converged: bool | None = None
    change: float | None = None
    tolerance: float | None = None

    def as_json(self) -> dict[str, object]:
        return {"steps_per_cycle": self.steps_per_cycle, "auto": self.auto,
                "converged": self.converged, "change": self.change,
                "tolerance": self.tolerance}


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """One run over a protocol. Forces in N, displacement in m, time in s.

    ``force = force_spring + force_scales + force_module``. ``bending_angle`` [rad] is ``None``
    in tension, where it does not exist. ``slip_indicator`` is Eq. (4) [N] on the worked flank
    for the trial force of the step: positive means the faces slip. ``slider_offset`` is the
    scale element's slip s from its seat, in the load case's coordinate (m or rad).
    """

    load_case: LoadCaseKind
    t: np.ndarray = field(repr=False)
    displacement: np.ndarray = field(repr=False)
    force: np.ndarray = field(repr=False)
    force_spring: np.ndarray = field(repr=False)
    force_scales: np.ndarray = field(repr=False)
    force_module: np.ndarray = field(repr=False)
    state: np.ndarray = field(repr=False)  # int8 ScaleState codes
    slip_indicator: np.ndarray = field(repr=False)
    slider_offset: np.ndarray = field(repr=False)  # s: m of extension (tension), rad (bending)
    bending_angle: np.ndarray | None = field(repr=False)
    metrics: Metrics

    @property
    def wire_tension_N(self) -> float:
        return self.metrics.wire_tension_N

    @property
    def slipping(self) -> np.ndarray:
        """Boolean mask of the samples where the scales slip."""
        return (self.state == ScaleState.RIDE_UP) | (self.state == ScaleState.SLIDE_DOWN)


@dataclass(frozen=True, eq=False)
class Comparison:
    """The same design run at the jammed and at the unjammed wire tension.

    ``warnings`` are plain sentences a user must see beside the numbers (a run that generates
    energy, automatic steps that did not settle within their budget).
    """

    jammed: SimulationResult
    unjammed: SimulationResult
    ratios: Ratios
    resolution: Resolution = Resolution(steps_per_cycle=None)
    warnings: tuple[str, ...] = ()


def flat_metrics(cmp: Comparison) -> dict[str, float | bool | None]:
    """Every metric as ``jammed_<key>``, ``unjammed_<key>`` and ``ratio_<key>`` (SI)."""
    out: dict[str, float | bool | None] = {}
    for tag, run in (("jammed", cmp.jammed), ("unjammed", cmp.unjammed)):
        for k, v in run.metrics.as_json().items():
            out[f"{tag}_{k}"] = v
    for k, v in cmp.ratios.as_json().items():
        out[f"ratio_{k}"] = v
    return out


def comparison_json(cmp: Comparison) -> dict[str, object]:
    """The metrics part of ``scalejam simulate --json``."""
    return {
        "load_case": cmp.jammed.load_case,
        "jammed": cmp.jammed.metrics.as_json(),
        "unjammed": cmp.unjammed.metrics.as_json(),
        "ratios": cmp.ratios.as_json(),
        "resolution": cmp.resolution.as_json(),
        "warnings": list(cmp.warnings),
    }


@dataclass(frozen=True)
class MetricRow:
    """One row of the metrics table, in display units (the CLI and the explorer print these)."""

    key: str  # the Metrics field, e.g. "peak_force_N"
    label: str  # words, e.g. "peak force"
    unit: str  # display unit, e.g. "mN"
    scale: float  # display = SI * scale
    jammed: float | bool | None
    unjammed: float | bool | None
    ratio: float | None
    ratio_key: str | None  # the Ratios field, when the row has one


# (Metrics field, words, display unit, SI -> display factor, Ratios field)
METRIC_ROWS: tuple[tuple[str, str, str, float, str | None], ...] = (
    ("wire_tension_N", "wire tension", "N", 1.0, None),
    ("peak_force_N", "peak force", "mN", 1e3, "peak_force"),
    ("break_force_N", "break force", "mN", 1e3, None),
    ("break_displacement_m", "break displacement", "mm", 1e3, None),
    ("elastic_stiffness_N_per_m", "elastic stiffness", "N/m", 1.0, "elastic_stiffness"),
    ("plastic_stiffness_N_per_m", "plastic stiffness", "N/m", 1.0, "plastic_stiffness"),
    ("secant_stiffness_N_per_m", "secant stiffness", "N/m", 1.0, "secant_stiffness"),
    ("loop_energy_J", "loop energy", "mJ", 1e3, None),
    ("end_force_N", "end force", "mN", 1e3, None),
    ("self_locking", "self-locking faces", "", 1.0, None),
)


def metric_rows(cmp: Comparison) -> list[MetricRow]:
    """The metrics table of a comparison, values in display units (None: does not exist)."""
    rows = []
    for key, label, unit, scale, ratio_key in METRIC_ROWS:
        vals = []
        for run in (cmp.jammed, cmp.unjammed):
            v = getattr(run.metrics, key)
            vals.append(v if v is None or isinstance(v, bool) else v * scale)
        ratio = getattr(cmp.ratios, ratio_key) if ratio_key else None
        rows.append(MetricRow(key, label, unit, scale, vals[0], vals[1], ratio, ratio_key))
    return rows


@dataclass(frozen=True, eq=False)
class BatchMetrics:
    """Metrics of many designs: each field has shape (n_designs, n_runs).

    Run 0 is jammed, run 1 unjammed. Metrics that do not exist for a run are masked
    (``numpy.ma``; the hidden data is 0, never NaN).
    """

    wire_tension_N: np.ndarray
    peak_force_N: np.ndarray
    peak_displacement_m: np.ndarray
    break_force_N: np.ma.MaskedArray
    break_displacement_m: np.ma.MaskedArray
    elastic_stiffness_N_per_m: np.ma.MaskedArray
    plastic_stiffness_N_per_m: np.ma.MaskedArray
    secant_stiffness_N_per_m: np.ma.MaskedArray
    loop_energy_J: np.ndarray
    end_force_N: np.ndarray
    self_locking: np.ndarray  # shape (n_designs,)

    @property
    def n_designs(self) -> int:
        return int(self.peak_force_N.shape[0])

    @classmethod
    def from_array(cls, m: np.ndarray, tensions: np.ndarray, self_locking: np.ndarray
                   ) -> BatchMetrics:
        def masked(j: int) -> np.ma.MaskedArray:
            col = m[:, :, j]
            bad = np.isnan(col)
            return np.ma.MaskedArray(np.where(bad, 0.0, col), mask=bad)

        return cls(
            wire_tension_N=tensions.copy(),
            peak_force_N=m[:, :, L.M_PEAK_F].copy(),
            peak_displacement_m=m[:, :, L.M_PEAK_X].copy(),
            break_force_N=masked(L.M_BREAK_F),
            break_displacement_m=masked(L.M_BREAK_X),
            elastic_stiffness_N_per_m=masked(L.M_K_EL),
            plastic_stiffness_N_per_m=masked(L.M_K_PL),
            secant_stiffness_N_per_m=masked(L.M_K_SEC),
            loop_energy_J=m[:, :, L.M_LOOP].copy(),
            end_force_N=m[:, :, L.M_END_F].copy(),
            self_locking=self_locking.copy(),
        )
