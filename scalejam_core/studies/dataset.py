"""A sweep's result as a labelled array: one dimension per grid parameter, plus ``sample``.

Coordinates are the varied values in the unit ``--set`` uses (``units`` says which; ``si_scale``
turns them into SI); data variables are the metrics ``scalejam simulate --json`` prints, named
``jammed_<key>``, ``unjammed_<key>`` and ``ratio_<key>`` (SI, units in the name and in ``units``),
plus ``valid``, ``invalid_reason`` (a CF flag variable: codes into
:data:`scalejam_core.batch.INVALID_REASONS`, then :data:`NOT_RUN` for the designs of a chunk an
unfinished ``.partial`` has not written yet), ``steps_per_cycle`` and, with automatic steps,
``converged``. The attributes carry the spec, the scalejam version and the UTC time.

:func:`layout` describes the file once; the streaming writer (``netcdf3``) and the in-memory
builder (:func:`to_dataset`) both follow it, so a file and a live map have the same names.
"""

from __future__ import annotations

import datetime as dt
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..batch import INVALID_REASONS
from ..results import METRIC_KEYS, RATIO_KEYS
from ..scenario import quantity
from .netcdf3 import NcVariable

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["NOT_RUN", "NOT_RUN_REASON", "Layout", "coordinate_attrs", "flag_word", "layout",
           "metric_attrs", "metric_names", "to_dataset", "utc_now"]

# The code an unfinished sweep's file holds where a chunk has not run yet (the float metrics hold
# their _FillValue, NaN, and ``valid`` is false there); a finished file has none.
NOT_RUN = len(INVALID_REASONS)
NOT_RUN_REASON = "not run yet"

_WORDS = {"wire_tension_N": "effective wire tension", "peak_force_N": "peak force",
          "break_force_N": "break force", "break_displacement_m": "break displacement",
          "elastic_stiffness_N_per_m": "elastic stiffness",
          "plastic_stiffness_N_per_m": "plastic stiffness",
          "secant_stiffness_N_per_m": "secant stiffness", "loop_energy_J": "loop energy",
          "end_force_N": "end force", "self_locking": "self-locking faces (tan alpha <= mu_s)"}


def metric_names() -> tuple[str, ...]:
    """The data variables a sweep holds for each design, in the CLI's JSON order."""
    return (*(f"{t}_{k}" for t in ("jammed", "unjammed") for k in METRIC_KEYS),
            *(f"ratio_{k}" for k in RATIO_KEYS))


def _unit(key: str) -> str:
    for suffix, unit in (("_N_per_m", "N/m"), ("_N", "N"), ("_m", "m"), ("_J", "J")):
        if key.endswith(suffix):
            return unit
    return "1"


def metric_attrs(name: str) -> dict[str, Any]:
    """``units`` and ``long_name`` of a metric variable."""
    tag, _, key = name.partition("_")
    if tag == "ratio":
        return {"units": "1", "long_name": f"jammed / unjammed {key.replace('_', ' ')}"}
    if key == "self_locking":
        return {"long_name": f"{tag}: {_WORDS[key]}"}
    return {"units": _unit(key), "long_name": f"{tag}: {_WORDS[key]}"}


def coordinate_attrs(name: str) -> dict[str, Any]:
    """``units`` (the display unit), ``long_name``, ``symbol`` and ``si_scale`` of a setting."""
    q = quantity(name)
    return {"units": q.display_unit or "1", "long_name": q.description, "symbol": q.symbol,
            "si_scale": q.scale}


_RELATIONS = ((">=", " ge "), ("<=", " le "), (">", " gt "), ("<", " lt "), ("=", " eq "),
              ("/", " over "))


def flag_word(reason: str) -> str:
    """``reason`` as one CF flag meaning: only letters, digits and ``_ - . + @`` (CF-1.8,
    section 3.5), relations spelled out: "mu_c > mu_s" -> "mu_c_gt_mu_s"."""
    for sign, word in _RELATIONS:
        reason = reason.replace(sign, word)
    return "_".join(re.sub(r"[^A-Za-z0-9_.+@-]", " ", reason).split())


def utc_now() -> str:
    return dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


@dataclass(frozen=True)
class Layout:
    """Dimensions (name -> length), variables and global attributes of a result file."""

    sizes: dict[str, int]
    coords: tuple[NcVariable, ...]  # the grid's and the sample's values
    data: tuple[NcVariable, ...]  # one value per design each
    attrs: dict[str, Any]

    @property
    def variables(self) -> tuple[NcVariable, ...]:
        return (*self.coords, *self.data)


def layout(grid: tuple[tuple[str, np.ndarray], ...], sample_names: tuple[str, ...],
           n_sample: int, auto: bool, attrs: Mapping[str, Any]) -> Layout:
    """The file of a sweep over ``grid`` (name, values) and ``n_sample`` sampled points."""
    sizes = {name: int(v.size) for name, v in grid}
    dims = tuple(sizes)
    if sample_names:
        sizes["sample"] = n_sample
        dims = (*dims, "sample")
    f8, i1 = np.dtype("float64"), np.dtype("int8")
    coords = [NcVariable(name, (name,), f8, coordinate_attrs(name)) for name, _ in grid]
    coords += [NcVariable(name, ("sample",), f8, coordinate_attrs(name)) for name in sample_names]
    extra = {"coordinates": " ".join(sample_names)} if sample_names else {}
    data = []
    for name in metric_names():
        a = metric_attrs(name)
        if name.endswith("self_locking"):
            data.append(NcVariable(name, dims, i1, {**a, "dtype": "bool", **extra}))
        else:
            data.append(NcVariable(name, dims, f8, {**a, "_FillValue": np.nan, **extra}))
    data.append(NcVariable("valid", dims, i1, {
        "long_name": "the design passes every check a Design makes", "dtype": "bool", **extra}))
    reasons = (*INVALID_REASONS, NOT_RUN_REASON)
    data.append(NcVariable("invalid_reason", dims, i1, {
        "long_name": "why a design is invalid (its metrics are NaN)",
        "flag_values": np.arange(len(reasons), dtype=np.int8),
        "flag_meanings": " ".join(flag_word(r) for r in reasons),
        "comment": "flag meanings as words: " + "; ".join(reasons), **extra},
        fill=NOT_RUN))
    data.append(NcVariable("steps_per_cycle", dims, np.dtype("int32"), {
        "long_name": "time steps per cycle the design was run at (0: invalid)", "units": "1",
        **extra}))
    if auto:
        data.append(NcVariable("converged", dims, i1, {
            "long_name": "automatic steps settled within the sample budget", "dtype": "bool",
            **extra}))
    return Layout(sizes=sizes, coords=tuple(coords), data=tuple(data), attrs=dict(attrs))


def to_dataset(lay: Layout, coords: Mapping[str, np.ndarray],
               values: Mapping[str, np.ndarray]) -> xr.Dataset:
    """An in-memory Dataset with the file's layout (flat per-design arrays, row-major)."""
    import xarray as xr  # noqa: PLC0415  (xarray is slow to import; only studies need it)

    shape = tuple(lay.sizes.values())
    out_coords = {v.name: (v.dims, np.asarray(coords[v.name]), _plain(v.attrs))
                  for v in lay.coords}
    data = {}
    for v in lay.data:
        a = np.asarray(values[v.name]).reshape(shape)
        if v.attrs.get("dtype") == "bool":
            a = a.astype(bool)
        data[v.name] = (v.dims, a, _plain(v.attrs))
    return xr.Dataset(data, coords=out_coords, attrs=dict(lay.attrs))


def _plain(attrs: Mapping[str, Any]) -> dict[str, Any]:
    """Attributes without the file's encoding keys (xarray adds those when it writes)."""
    return {k: v for k, v in attrs.items() if k not in ("_FillValue", "dtype", "coordinates")}
