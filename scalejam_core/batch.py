"""The array path: a base scenario plus columns of parameters -> metric arrays, no Design objects.

Pipeline: ``Scenario`` + ``{name: array}`` -> :func:`pack_columns` (which designs are valid, and
the kernel's coefficient rows and wire tensions, packed by :func:`_engine.pack`, the same code
that packs one Design) -> :func:`run_packed` (the compiled kernel, the bending kinematics shared
per geometry) -> :class:`ColumnResult`, whose
:meth:`~ColumnResult.flat` arrays carry the names ``scalejam simulate --json`` prints
(``jammed_<key>``, ``unjammed_<key>``, ``ratio_<key>``).

Columns are in **SI** (the unit of :meth:`Scenario.si`; ``--set`` and sweep specs use display
units and convert with ``quantity(name).scale``). Any parameter of a Design may be a column, and
so may the protocol's ``amplitude``, ``period`` and ``cycles`` (designs that share a protocol
are run together). Options and the load case are the base scenario's.

Exactness: each design's coefficient row is bit for bit the row :func:`loadcases.pack` builds for
the same Design: both are :func:`_engine.pack`, on floats there and on arrays here, and the
derived constants come from :func:`spring.derive` itself, evaluated once per distinct geometry.
So the metrics equal those of ``compare`` for the same design and steps
(``tests/test_batch_arrays.py`` checks both).

Invalid designs (a value out of its range, mu_c > mu_s, r_i >= r_o, r_o >= d_s/2,
theta_0 >= pi, pressure in tension or above p_max, a stroke outside the kinematics' domain, a
run over the sample budget) raise ``ValueError`` naming the first one, or, with
``invalid="mask"``, are left out: their metrics are NaN and :attr:`ColumnResult.reason` holds a
code into :data:`INVALID_REASONS`. A sweep masks: a box of sampled friction coefficients has
corners where mu_c > mu_s, and dropping them would break the rectangular array.
"""

from __future__ import annotations

import dataclasses
import math
import types
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from . import _engine as E
from ._engine import AUTO_TOLERANCE, shared_kinematics
from ._engine import run_metrics as run_packed
from ._layout import (
    M_BREAK_F,
    M_BREAK_X,
    M_END_F,
    M_K_EL,
    M_K_PL,
    M_K_SEC,
    M_LOOP,
    M_PEAK_F,
    N_METRICS,
)
from .parameters import RELATIONS, Design, parameter_index
from .protocols import MAX_SAMPLES, SinusoidProtocol, check_sample_budget
from .results import METRIC_KEYS, RATIO_KEYS, BatchMetrics
from .scenario import PROTOCOL_SETTINGS, Scenario, parse_steps, quantity, setting_names
from .spring import derive

__all__ = ["INVALID_REASONS", "ColumnResult", "Packed", "column_names", "design_scenario",
           "pack_columns", "run_columns", "run_packed", "shared_kinematics", "stroke_ok"]

# Codes of ColumnResult.reason (0: valid). CF-style flag meanings in a dataset's attributes.
# Code 2 + j is parameters.RELATIONS[j], the check a Design makes on the same values.
INVALID_REASONS: tuple[str, ...] = (
    "valid",
    "a parameter is outside its range",
    *(rel.reason for rel in RELATIONS),
    "stroke outside the kinematics' domain",
    "more samples than the budget",
)
_RANGE, _FIRST_RELATION = 1, 2
_STROKE, _BUDGET = len(INVALID_REASONS) - 2, len(INVALID_REASONS) - 1

# Inputs of spring.derive: a column among these changes the derived constants.
_DERIVE_INPUTS = ("E_s", "G_s", "w", "h", "d_s", "n_c", "l_s0", "E_sc", "G_sc", "r_o", "r_i",
                  "r_0")

# Metric key of the CLI's JSON -> kernel metric slot (wire tension and self-locking aside).
_SLOTS = {"peak_force_N": M_PEAK_F, "break_force_N": M_BREAK_F,
          "break_displacement_m": M_BREAK_X, "elastic_stiffness_N_per_m": M_K_EL,
          "plastic_stiffness_N_per_m": M_K_PL, "secant_stiffness_N_per_m": M_K_SEC,
          "loop_energy_J": M_LOOP, "end_force_N": M_END_F}


def column_names() -> tuple[str, ...]:
    """Every name that may be a column: the design's parameters and the protocol's fields."""
    return setting_names()


@dataclass(frozen=True, eq=False)
class Packed:
    """Kernel inputs of n designs. Rows of invalid designs hold the base design's values."""

    coef: np.ndarray  # (n, N_COEF) coefficient rows
    tensions: np.ndarray  # (n, 2) effective wire tension, jammed and unjammed [N]
    self_locking: np.ndarray  # (n,) tan(alpha) <= mu_s
    reason: np.ndarray  # (n,) int8 codes into INVALID_REASONS
    protocol_keys: np.ndarray  # (n, 3) amplitude [m], period [s], cycles of each design

    @property
    def n(self) -> int:
        return int(self.coef.shape[0])


@dataclass(frozen=True, eq=False)
class ColumnResult:
    """Metrics of n designs, jammed (run 0) and unjammed (run 1).

    ``metrics`` holds the kernel's slots (``_layout.M_*``), NaN where a metric does not exist
    and for every slot of an invalid design. ``steps_per_cycle`` is what each design was run at
    (0 when invalid); ``converged`` says, with automatic steps, whether its metrics settled
    within the budget (``None`` with fixed steps).
    """

    metrics: np.ndarray  # (n, 2, N_METRICS)
    tensions: np.ndarray  # (n, 2) [N]
    self_locking: np.ndarray  # (n,) bool
    reason: np.ndarray  # (n,) int8
    steps_per_cycle: np.ndarray  # (n,) int64
    converged: np.ndarray | None  # (n,) bool, automatic steps only

    @property
    def n(self) -> int:
        return int(self.metrics.shape[0])

    @property
    def valid(self) -> np.ndarray:
        return self.reason == 0

    def flat(self) -> dict[str, np.ndarray]:
        """``jammed_<key>``, ``unjammed_<key>`` and ``ratio_<key>`` arrays (SI; NaN for None).

        The keys and values of :func:`results.flat_metrics` for each design; ``self_locking``
        is boolean, everything else float64.
        """
        out: dict[str, np.ndarray] = {}
        ok = self.valid
        for j, tag in enumerate(("jammed", "unjammed")):
            for key in METRIC_KEYS:
                if key == "wire_tension_N":
                    out[f"{tag}_{key}"] = np.where(ok, self.tensions[:, j], np.nan)
                elif key == "self_locking":
                    out[f"{tag}_{key}"] = self.self_locking.copy()
                else:
                    out[f"{tag}_{key}"] = self.metrics[:, j, _SLOTS[key]].copy()
        m = self.metrics
        # results.Ratios.of, column by column; plastic: results.loading_stiffness(unjammed)
        u_loading = np.where(np.isnan(m[:, 1, M_K_PL]) & np.isnan(m[:, 1, M_BREAK_F]),
                             m[:, 1, M_K_EL], m[:, 1, M_K_PL])
        pairs = {"peak_force": (m[:, 0, M_PEAK_F], m[:, 1, M_PEAK_F]),
                 "elastic_stiffness": (m[:, 0, M_K_EL], m[:, 1, M_K_EL]),
                 "plastic_stiffness": (m[:, 0, M_K_PL], u_loading),
                 "secant_stiffness": (m[:, 0, M_K_SEC], m[:, 1, M_K_SEC])}
        for key in RATIO_KEYS:
            a, b = pairs[key]
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                out[f"ratio_{key}"] = np.where(np.isnan(a) | np.isnan(b) | (b == 0.0), np.nan,
                                               a / b)
        return out

    def batch_metrics(self) -> BatchMetrics:
        """The result as :class:`BatchMetrics` (every design must be valid)."""
        if not self.valid.all():
            i = int(np.flatnonzero(~self.valid)[0])
            raise ValueError(f"design {i} is invalid ({INVALID_REASONS[self.reason[i]]}); "
                             "BatchMetrics holds valid designs only")
        return BatchMetrics.from_array(self.metrics, self.tensions, self.self_locking)


# --- columns and validity ---------------------------------------------------------------------


def _as_columns(columns: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], int]:
    if not columns:
        raise ValueError("columns is empty; give at least one parameter column")
    known = set(column_names())
    out: dict[str, np.ndarray] = {}
    n = -1
    first = ""
    for name, values in columns.items():
        if name not in known:
            raise ValueError(f"unknown parameter {name!r}; known: {', '.join(column_names())}")
        a = np.asarray(values)
        if a.dtype.kind not in "iuf":
            raise ValueError(f"column {name} must hold real numbers; got {a.dtype}")
        if a.ndim != 1:
            raise ValueError(f"column {name} must be 1-D; got shape {a.shape}")
        if n < 0:
            n, first = a.size, name
        elif a.size != n:
            raise ValueError(f"column {name} has {a.size} values but column {first} has {n}")
        out[name] = np.ascontiguousarray(a, dtype=np.float64)
    if n == 0:
        raise ValueError("the columns have no values; give at least one design")
    return out, n


def _out_of_range(name: str, a: np.ndarray) -> np.ndarray:
    """Mask of the values that Quantity.check (and whole-number fields) would refuse."""
    q = quantity(name)
    with np.errstate(invalid="ignore"):
        bad = q.not_finite(a) | q.outside(a)
        if name == "cycles":  # SinusoidProtocol's whole-number check
            bad |= np.floor(a) != a
    return np.asarray(bad)


def _derived(design: Design, cols: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """spring.derive's constants: scalars, or arrays when a geometry column varies."""
    varied = [k for k in _DERIVE_INPUTS if k in cols]
    if not varied:
        d = derive(design)
        return {f: getattr(d, f) for f in E.DERIVED}
    stack = np.stack([cols[k] for k in varied], axis=1)
    uniq, inv = np.unique(stack, axis=0, return_inverse=True)
    index = parameter_index()
    groups = {g: dict(vars(getattr(design, g))) for g in ("spring", "scales", "module")}
    table = np.empty((uniq.shape[0], len(E.DERIVED)))
    for j, row in enumerate(uniq.tolist()):
        for k, v in zip(varied, row, strict=True):
            groups[index[k][0]][k] = v
        # derive() reads plain attributes: a namespace skips the dataclasses' validation, which
        # the columns have already passed (vectorised, in _validity)
        ns: Any = types.SimpleNamespace(
            spring=types.SimpleNamespace(**groups["spring"]),
            scales=types.SimpleNamespace(**groups["scales"]),
            module=types.SimpleNamespace(**groups["module"]),
            load=design.load, options=design.options)
        d = derive(ns)
        table[j] = [getattr(d, f) for f in E.DERIVED]
    inv = inv.reshape(-1)
    return {f: table[inv, i] for i, f in enumerate(E.DERIVED)}


def _validity(base: Scenario, cols: Mapping[str, np.ndarray], n: int) -> np.ndarray:
    """Reason codes of the checks a Design and its protocol make on construction."""
    reason = np.zeros(n, dtype=np.int8)
    for name, a in cols.items():
        reason[(reason == 0) & _out_of_range(name, a)] = _RANGE

    def v(name: str) -> Any:
        return cols[name] if name in cols else base.si(name)

    kind = base.design.load.kind
    for code, rel in enumerate(RELATIONS, start=_FIRST_RELATION):
        # the base design passed every check: only a relation that reads a column can fail
        if rel.kind in (None, kind) and any(k in cols for k in rel.names):
            with np.errstate(invalid="ignore", divide="ignore"):
                bad = np.broadcast_to(rel.bad(*(v(k) for k in rel.names)), (n,))
            reason[(reason == 0) & bad] = code
    return reason


def design_scenario(base: Scenario, columns: Mapping[str, Any], i: int) -> Scenario:
    """Design ``i`` of the columns as a Scenario (built and checked as any Scenario is)."""
    cols, n = _as_columns(columns)
    if not 0 <= i < n:
        raise ValueError(f"design index {i} is out of range; valid [0, {n - 1}]")
    design_changes = {k: float(a[i]) for k, a in cols.items() if k not in PROTOCOL_SETTINGS}
    proto_changes: dict[str, Any] = {k: float(a[i]) for k, a in cols.items()
                                     if k in PROTOCOL_SETTINGS}
    design = base.design.replace(**design_changes) if design_changes else base.design
    protocol = (SinusoidProtocol(**{**dataclasses.asdict(base.protocol), **proto_changes})
                if proto_changes else base.protocol)
    return dataclasses.replace(base, design=design, protocol=protocol)


def _raise_for(base: Scenario, cols: Mapping[str, np.ndarray], i: int, code: int,
               steps: int) -> None:
    """Raise the error a Design (or the stroke check) gives for design ``i``, naming it."""
    try:
        s = design_scenario(base, cols, i)
        protocol = dataclasses.replace(s.protocol, steps_per_cycle=steps)
        rows, _ = E.pack_design(s.design)
        E.check_stroke(s.design, rows.coef[0], protocol)
    except ValueError as e:
        raise ValueError(f"design {i}: {e}") from None
    raise ValueError(f"design {i}: {INVALID_REASONS[code]}")  # pragma: no cover - checks agree


# --- packing ----------------------------------------------------------------------------------


def pack_columns(base: Scenario, columns: Mapping[str, Any]) -> Packed:
    """The kernel's inputs for every design of the columns (SI), checked, without a Design.

    Rows of designs that fail a check (see :attr:`Packed.reason`) are packed from the base
    design's values instead, so that no arithmetic sees an invalid value.
    """
    cols, n = _as_columns(columns)
    reason = _validity(base, cols, n)
    ok = reason == 0
    safe = {k: (a if ok.all() else np.where(ok, a, base.si(k))) for k, a in cols.items()}
    design = base.design

    def v(name: str) -> Any:
        return safe[name] if name in safe else base.si(name)

    rows = E.pack(v, _derived(design, safe), design.options, design.load.kind == "bending", n)
    keys = np.empty((n, 3))
    for j, name in enumerate(PROTOCOL_SETTINGS):
        keys[:, j] = v(name)
    return Packed(coef=rows.coef, tensions=rows.tensions, self_locking=rows.self_locking,
                  reason=reason, protocol_keys=keys)


# --- running ----------------------------------------------------------------------------------


def _steps_of(base: Scenario, steps: int | str | None) -> tuple[int, bool]:
    """(start steps per cycle, automatic?) of a request."""
    if steps is None:
        return base.protocol.steps_per_cycle, base.auto_steps
    n = parse_steps(steps)
    if n is None:
        return base.with_steps(None).protocol.steps_per_cycle, True
    return n, False


def run_columns(base: Scenario, columns: Mapping[str, Any], *, steps: int | str | None = None,
                invalid: Literal["raise", "mask"] = "raise", threads: int | None = None,
                tolerance: float = AUTO_TOLERANCE, max_samples: int = MAX_SAMPLES,
                snap: bool = True) -> ColumnResult:
    """Jammed and unjammed metrics of every design of ``columns`` (name -> SI values) over
    ``base``.

    ``steps``: None takes the scenario's (automatic or fixed); a whole number, or ``"auto"``:
    every design is run at N and 2N steps per cycle, and those whose peak force, break force and
    loop energy still changed by more than ``tolerance`` are refined again, as
    :func:`~scalejam_core.loadcases.compare_auto` does for one design (same test, same budget
    ``max_samples``), so each design ends at the steps ``compare_auto`` would choose.
    ``invalid``: "raise" (``ValueError`` for the first invalid design) or "mask" (see the
    module's docstring). ``snap``: round-off loop energies are set to 0, as ``compare`` does.
    """
    if invalid not in ("raise", "mask"):
        raise ValueError(f"invalid = {invalid!r} is not one of: raise, mask")
    if not (math.isfinite(tolerance) and 0.0 < tolerance < 1.0):
        raise ValueError(f"tolerance = {tolerance!r} is out of range; valid (0, 1)")
    start, auto = _steps_of(base, steps)
    cols, n = _as_columns(columns)
    packed = pack_columns(base, cols)
    reason = packed.reason.copy()
    if invalid == "raise" and reason.any():
        i = int(np.flatnonzero(reason)[0])
        _raise_for(base, cols, i, int(reason[i]), start)
    metrics = np.full((n, 2, N_METRICS), np.nan)
    used = np.zeros(n, dtype=np.int64)
    converged = np.zeros(n, dtype=bool) if auto else None
    keys = packed.protocol_keys
    if any(k in cols for k in PROTOCOL_SETTINGS):
        uniq, inv = np.unique(keys, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
    else:  # one protocol: no need to sort the designs by it
        uniq, inv = keys[:1], np.zeros(n, dtype=np.int64)
    bending = base.design.load.kind == "bending"
    for g, (amplitude, period, cycles_f) in enumerate(uniq.tolist()):
        rows = np.flatnonzero((inv == g) & (reason == 0))
        if rows.size == 0:
            continue
        cycles = int(cycles_f)
        if cycles * start + 1 > max_samples:
            if invalid == "raise":
                check_sample_budget(cycles * start + 1, max_samples, cycles=cycles,
                                    steps_per_cycle=start)
            reason[rows] = _BUDGET
            continue

        def run(rows: np.ndarray, n_steps: int, amplitude: float = amplitude,
                period: float = period, cycles: int = cycles) -> tuple[np.ndarray, np.ndarray,
                                                                       float]:
            """Metrics of the rows still valid at n_steps, those rows, and the stroke."""
            protocol = SinusoidProtocol(amplitude=amplitude, period=period, cycles=cycles,
                                        steps_per_cycle=n_steps)
            if bending:
                rows = stroke_ok(base, cols, packed, rows, protocol, reason, invalid)
            m = E.run_metrics(packed.coef[rows], packed.tensions[rows], protocol,
                              threads=threads)
            stroke = float(np.ptp(protocol.x))
            if snap:
                E.snap(m, stroke)
            return m, rows, stroke

        prev, rows, _ = run(rows, start)
        metrics[rows] = prev
        used[rows] = start
        if not auto:
            continue
        used[rows], change = E.refine(run, metrics, rows, start, cycles, tolerance=tolerance,
                                      max_samples=max_samples)
        assert converged is not None
        converged[rows] = change <= tolerance
    bad = reason != 0
    metrics[bad] = np.nan
    used[bad] = 0
    if converged is not None:
        converged[bad] = False
    return ColumnResult(metrics=metrics, tensions=packed.tensions, self_locking=packed.self_locking,
                        reason=reason, steps_per_cycle=used, converged=converged)


def stroke_ok(base: Scenario, cols: Mapping[str, np.ndarray], packed: Packed, rows: np.ndarray,
              protocol: SinusoidProtocol, reason: np.ndarray, invalid: str) -> np.ndarray:
    """The rows whose bending stroke stays in the kinematics' domain; the others are marked
    (``reason``) or, with ``invalid="raise"``, the first raises."""
    bad = E.stroke_bad(packed.coef[rows], protocol)
    if not bad.any():
        return rows
    if invalid == "raise":
        i = int(rows[np.flatnonzero(bad)[0]])
        _raise_for(base, cols, i, _STROKE, protocol.steps_per_cycle)
    reason[rows[bad]] = _STROKE
    return rows[~bad]
