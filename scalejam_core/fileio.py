"""Files: atomic writes, and parameter sets as JSON with a schema version.

A parameter file holds a whole explorer state: the preset it started from, the reading, every
parameter (flat names, SI units; ``r_0: null`` is a straight module), every option and the
protocol. Reading one checks it as strictly as the constructors do: unknown keys and non-finite
numbers are errors that name the key.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from .options import READINGS, ModelOptions
from .parameters import Design, parameter_index
from .presets import PRESET_NAMES, get_preset
from .protocols import SinusoidProtocol
from .results import Comparison

__all__ = ["MAX_PARAMETER_FILE_BYTES", "SCHEMA_VERSION", "atomic_write", "comparison_csv",
           "csv_text_cell", "dump_state", "load_state"]

SCHEMA_VERSION = 1
MAX_PARAMETER_FILE_BYTES = 1 << 20  # 1 MiB: a parameter set is under 4 KiB


def atomic_write(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same directory, fsync, rename."""
    path = Path(path)
    if not path.parent.is_dir():
        raise ValueError(f"out = {str(path)!r}: directory {str(path.parent)!r} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def dump_state(preset: str, reading: str, design: Design, protocol: SinusoidProtocol) -> bytes:
    """The explorer state as a UTF-8 JSON document."""
    params: dict[str, Any] = {}
    for name, (group, _) in parameter_index().items():
        v = getattr(getattr(design, group), name)
        params[name] = None if (name == "r_0" and math.isinf(v)) else v
    doc = {
        "schema_version": SCHEMA_VERSION,
        "preset": preset,
        "reading": reading,
        "load_case": design.load.kind,
        "parameters": params,
        "options": {k: getattr(design.options, k).value for k in ModelOptions.names()},
        "protocol": {f.name: getattr(protocol, f.name) for f in dataclasses.fields(protocol)},
    }
    return json.dumps(doc, indent=2, allow_nan=False).encode()


class _NonFinite(float):
    """Marks a NaN/Infinity literal while parsing, so the error can name its key."""


def _mark_constant(name: str) -> float:
    return _NonFinite(float(name.replace("Infinity", "inf")))


def _find_non_finite(node: Any, path: str = "") -> str | None:
    if isinstance(node, _NonFinite):
        return path or "(top level)"
    if isinstance(node, dict):
        items = [(f"{path}.{k}" if path else str(k), v) for k, v in node.items()]
    elif isinstance(node, list):
        items = [(f"{path}[{i}]", v) for i, v in enumerate(node)]
    else:
        return None
    for p, v in items:
        found = _find_non_finite(v, p)
        if found is not None:
            return found
    return None


def _keys(where: str, got: dict[str, Any], allowed: set[str], required: set[str]) -> None:
    for k in got:
        if k not in allowed:
            raise ValueError(f"parameter file: unknown key {where}{k!r}")
    for k in sorted(required - set(got)):
        raise ValueError(f"parameter file: missing key {where}{k!r}")


def _migrate(doc: dict[str, Any]) -> dict[str, Any]:
    """Bring an older file up to SCHEMA_VERSION.

    Version 0 is the layout before the version field existed: no ``schema_version`` and no
    ``load_case`` (it followed from the preset).
    """
    if "schema_version" in doc:
        return doc
    doc = dict(doc)
    preset = doc.get("preset")
    if preset in PRESET_NAMES and "load_case" not in doc:
        doc["load_case"] = get_preset(preset).design.load.kind
    doc["schema_version"] = SCHEMA_VERSION
    return doc


def load_state(data: bytes | str) -> tuple[str, str, Design, SinusoidProtocol]:
    """(preset, reading, design, protocol) from a parameter file; ValueError naming the key."""
    raw = data.encode() if isinstance(data, str) else data
    if len(raw) > MAX_PARAMETER_FILE_BYTES:
        raise ValueError(f"parameter file is {len(raw)} bytes; the limit is "
                         f"{MAX_PARAMETER_FILE_BYTES} bytes (1 MiB)")
    try:
        doc = json.loads(raw.decode("utf-8"), parse_constant=_mark_constant)
    except UnicodeDecodeError:
        raise ValueError("parameter file is not UTF-8 text") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"parameter file is not valid JSON: {e.msg} at line {e.lineno}") from None
    bad = _find_non_finite(doc)
    if bad is not None:
        raise ValueError(f"parameter file: {bad} is not a finite number (NaN or Infinity)")
    if not isinstance(doc, dict):
        raise ValueError("parameter file must hold a JSON object")
    doc = _migrate(doc)
    top = {"schema_version", "preset", "reading", "load_case", "parameters", "options",
           "protocol"}
    _keys("", doc, top, top)
    version = doc["schema_version"]
    if not isinstance(version, int) or isinstance(version, bool):
        raise ValueError(f"parameter file: schema_version = {version!r} is not a whole number")
    if version > SCHEMA_VERSION:
        raise ValueError(f"parameter file: schema_version {version} is newer than this scalejam "
                         f"reads ({SCHEMA_VERSION}); upgrade scalejam")
    if version < 1:
        raise ValueError(f"parameter file: schema_version = {version} is not valid (>= 1)")
    preset, reading = doc["preset"], doc["reading"]
    if preset not in PRESET_NAMES:
        raise ValueError(f"parameter file: preset = {preset!r} is not one of "
                         f"{', '.join(PRESET_NAMES)}")
    if reading not in READINGS:
        raise ValueError(f"parameter file: reading = {reading!r} is not one of "
                         f"{', '.join(READINGS)}")
    base = get_preset(preset, reading)
    if doc["load_case"] != base.design.load.kind:
        raise ValueError(f"parameter file: load_case = {doc['load_case']!r} does not match "
                         f"preset {preset!r} ({base.design.load.kind})")
    params, options, proto = doc["parameters"], doc["options"], doc["protocol"]
    for key, value in (("parameters", params), ("options", options), ("protocol", proto)):
        if not isinstance(value, dict):
            raise ValueError(f"parameter file: {key} must be a JSON object")
    index = parameter_index()
    _keys("parameters.", params, set(index), set())
    _keys("options.", options, set(ModelOptions.names()), set())
    fields = {f.name for f in dataclasses.fields(SinusoidProtocol)}
    _keys("protocol.", proto, fields, set())
    changes: dict[str, Any] = {}
    for name, value in params.items():
        if name == "r_0" and value is None:
            changes[name] = math.inf  # null: a straight module
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"parameter file: parameters.{name} = {value!r} is not a number")
        changes[name] = value
    try:
        opts = dataclasses.replace(base.design.options, **options)
        design = dataclasses.replace(base.design, options=opts).replace(**changes)
        protocol = dataclasses.replace(base.protocol, **proto)
    except (TypeError, ValueError) as e:
        raise ValueError(f"parameter file: {e}") from None
    return preset, reading, design, protocol


_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def csv_text_cell(text: str) -> str:
    """A text cell a spreadsheet will not run as a formula (OWASP CSV injection guidance)."""
    return "'" + text if text.startswith(_FORMULA_START) else text


def comparison_csv(cmp: Comparison) -> bytes:
    """Both runs' time series as CSV (every cell a number, except the header)."""
    runs = (("jammed", cmp.jammed), ("unjammed", cmp.unjammed))
    bending = cmp.jammed.bending_angle is not None
    header = ["t_s", "displacement_m"] + (["bending_angle_rad"] if bending else [])
    cols: list[Any] = [cmp.jammed.t, cmp.jammed.displacement]
    if bending:
        cols.append(cmp.jammed.bending_angle)
    for tag, r in runs:
        header += [f"{tag}_force_N", f"{tag}_force_spring_N", f"{tag}_force_scales_N",
                   f"{tag}_force_module_N", f"{tag}_state", f"{tag}_slip_indicator_N"]
        cols += [r.force, r.force_spring, r.force_scales, r.force_module, r.state,
                 r.slip_indicator]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([csv_text_cell(h) for h in header])
    for row in zip(*(c.tolist() for c in cols), strict=True):
        w.writerow([repr(v) if isinstance(v, float) else v for v in row])
    return buf.getvalue().encode()
