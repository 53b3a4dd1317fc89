"""Parameter files: a :class:`~scalejam_core.scenario.Scenario` (and its pins) as JSON.

A file holds the preset it started from, the reading, every parameter (flat names, in the unit
``--set`` uses: mm, GPa, deg, kPa, ...; ``r_0: null`` is a straight module), every option, the
protocol (amplitude in mm, period in s; ``steps_per_cycle`` a whole number or ``"auto"``) and,
optionally, up to :data:`MAX_PINS` pinned scenarios for comparison. Each value is written as the
shortest number that reads back to the same SI value (``d_s: 38.2``, not
``0.038200000000000005`` m); the rare SI value that no number in the display unit reproduces
exactly is written as ``{"si": value}``, so a file always reads back exactly. Reading one checks
it as strictly as the constructors do: unknown or duplicate keys and non-finite numbers are
errors that name the key, and an angle that looks like radians warns as ``--set`` does.
Older schema versions (SI values) are migrated; newer ones are refused.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from .fileio import loads_strict
from .options import READINGS, ModelOptions
from .parameters import parameter_index, warn_if_radians
from .presets import PRESET_NAMES, get_preset
from .protocols import PROTOCOL_QUANTITIES, SinusoidProtocol
from .scenario import STEPS_AUTO, Scenario, display_text, quantity

__all__ = ["MAX_PARAMETER_FILE_BYTES", "MAX_PINS", "SCHEMA_VERSION", "ParameterFile", "Pin",
           "dumps", "loads"]

SCHEMA_VERSION = 3
MAX_PARAMETER_FILE_BYTES = 1 << 20  # 1 MiB: a parameter set is under 4 KiB, with pins 20 KiB
MAX_PINS = 4  # A-D
MAX_PIN_NAME = 40  # characters
_WHAT = "parameter file"
_SCENARIO_KEYS = {"preset", "reading", "load_case", "parameters", "options", "protocol"}
_SI_KEY = "si"  # {"si": value}: an SI value with no exact form in the display unit


@dataclass(frozen=True)
class Pin:
    """A scenario kept for comparison under a short name ("A", or one the user gave)."""

    name: str
    scenario: Scenario

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"pin name = {self.name!r} must be non-empty text")
        if len(self.name) > MAX_PIN_NAME or any(not c.isprintable() for c in self.name):
            raise ValueError(f"pin name = {self.name!r} must be at most {MAX_PIN_NAME} "
                             "printable characters")
        if not isinstance(self.scenario, Scenario):
            raise ValueError(f"pin {self.name!r}: scenario is a "
                             f"{type(self.scenario).__name__}, not a Scenario")


@dataclass(frozen=True)
class ParameterFile:
    scenario: Scenario
    pins: tuple[Pin, ...] = ()


def _display(name: str, si: Any) -> Any:
    """A setting's SI value as the shortest number in its display unit that reproduces it."""
    scale = quantity(name).scale
    if si is None or isinstance(si, (int, str)) or scale == 1.0:
        return si  # null (a straight r_0), whole numbers, "auto", and SI display units
    text = display_text(si, scale)
    if float(text) * scale != si:
        return {_SI_KEY: si}
    return int(text) if text.lstrip("-").isdigit() else float(text)


def _to_file(scenario: Scenario) -> dict[str, Any]:
    doc = scenario.to_dict()
    for key in ("parameters", "protocol"):
        doc[key] = {k: v if k == "steps_per_cycle" else _display(k, v)
                    for k, v in doc[key].items()}
    return doc


def dumps(scenario: Scenario, pins: Sequence[Pin] = ()) -> bytes:
    """The scenario (and pins) as a UTF-8 JSON document."""
    if len(pins) > MAX_PINS:
        raise ValueError(f"pins: {len(pins)} given; at most {MAX_PINS} (A-D)")
    doc: dict[str, Any] = {"schema_version": SCHEMA_VERSION, **_to_file(scenario)}
    if pins:
        doc["pins"] = [{"name": p.name, "scenario": _to_file(p.scenario)} for p in pins]
    return json.dumps(doc, indent=2, allow_nan=False).encode()


def _keys(where: str, got: dict[str, Any], allowed: set[str], required: set[str]) -> None:
    for k in got:
        if k not in allowed:
            raise ValueError(f"{_WHAT}: unknown key {where}{k!r}")
    for k in sorted(required - set(got)):
        raise ValueError(f"{_WHAT}: missing key {where}{k!r}")


def _migrate(doc: dict[str, Any]) -> dict[str, Any]:
    """Bring an older file up to SCHEMA_VERSION.

    Version 0 has no ``schema_version`` and no ``load_case`` (it followed from the preset).
    Version 1 always had a whole number of steps (it ran with those steps) and no pins.
    Version 2 is version 3 with every number in SI (``loads`` reads them so).
    """
    doc = dict(doc)
    if "schema_version" not in doc:
        preset = doc.get("preset")
        if preset in PRESET_NAMES and "load_case" not in doc:
            doc["load_case"] = get_preset(preset).design.load.kind
        doc["schema_version"] = 1
    if doc["schema_version"] == 1:
        doc["schema_version"] = 2
    if doc["schema_version"] == 2:
        doc["schema_version"] = 3
    return doc


def _si(where: str, name: str, value: Any, si: bool) -> Any:
    """A file's number in SI: display units (``{"si": v}`` in SI) from version 3, SI before."""
    if not si and isinstance(value, dict) and set(value) == {_SI_KEY}:
        value, si = value[_SI_KEY], True
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{_WHAT}: {where}{name} = {value!r} is not a number")
    q = quantity(name)
    if si or q.scale == 1.0:
        return value
    warn_if_radians(f"{where}{name}", q, value)
    return value * q.scale


def _scenario(doc: Any, where: str, si: bool) -> Scenario:
    if not isinstance(doc, dict):
        raise ValueError(f"{_WHAT}: {where or 'the document'} must be a JSON object")
    _keys(where, doc, _SCENARIO_KEYS, _SCENARIO_KEYS)
    preset, reading = doc["preset"], doc["reading"]
    if preset not in PRESET_NAMES:
        raise ValueError(f"{_WHAT}: {where}preset = {preset!r} is not one of "
                         f"{', '.join(PRESET_NAMES)}")
    if reading not in READINGS:
        raise ValueError(f"{_WHAT}: {where}reading = {reading!r} is not one of "
                         f"{', '.join(READINGS)}")
    base = Scenario.from_preset(preset, reading)
    if doc["load_case"] != base.design.load.kind:
        raise ValueError(f"{_WHAT}: {where}load_case = {doc['load_case']!r} does not match "
                         f"preset {preset!r} ({base.design.load.kind})")
    params, options, proto = doc["parameters"], doc["options"], doc["protocol"]
    for key, value in (("parameters", params), ("options", options), ("protocol", proto)):
        if not isinstance(value, dict):
            raise ValueError(f"{_WHAT}: {where}{key} must be a JSON object")
    index = parameter_index()
    _keys(f"{where}parameters.", params, set(index), set())
    _keys(f"{where}options.", options, set(ModelOptions.names()), set())
    fields = {f.name for f in dataclasses.fields(SinusoidProtocol)}
    _keys(f"{where}protocol.", proto, fields, set())
    changes = {name: math.inf if name == "r_0" and value is None  # null: a straight module
               else _si(f"{where}parameters.", name, value, si) for name, value in params.items()}
    proto = dict(proto)
    steps = proto.pop("steps_per_cycle", base.protocol.steps_per_cycle)
    proto = {name: _si(f"{where}protocol.", name, value, si) for name, value in proto.items()}
    for name, value in options.items():
        if not isinstance(value, str):
            raise ValueError(f"{_WHAT}: {where}options.{name} = {value!r} is not text")
    try:
        opts = ModelOptions.parse(base.design.options, **options)
        design = dataclasses.replace(base.design, options=opts).replace(**changes)
        protocol = dataclasses.replace(base.protocol, **proto)
        scenario = dataclasses.replace(base, design=design, protocol=protocol)
        if steps == STEPS_AUTO:
            return scenario.with_steps(None)
        if isinstance(steps, bool) or not isinstance(steps, int):
            raise ValueError(f"protocol.steps_per_cycle = {steps!r} must be a whole number "
                             "or 'auto'")
        return scenario.with_steps(int(PROTOCOL_QUANTITIES["steps_per_cycle"].check(
            "protocol.steps_per_cycle", steps)))
    except (TypeError, ValueError) as e:
        raise ValueError(f"{_WHAT}: {where}{e}") from None


def loads(data: bytes | str) -> ParameterFile:
    """A parameter file's scenario and pins; ``ValueError`` naming the key on any fault."""
    doc = loads_strict(data, _WHAT, MAX_PARAMETER_FILE_BYTES)
    if not isinstance(doc, dict):
        raise ValueError(f"{_WHAT} must hold a JSON object")
    version = doc.get("schema_version", 0)
    if not isinstance(version, int) or isinstance(version, bool):
        raise ValueError(f"{_WHAT}: schema_version = {version!r} is not a whole number")
    if version > SCHEMA_VERSION:
        raise ValueError(f"{_WHAT}: schema_version {version} is newer than this scalejam "
                         f"reads ({SCHEMA_VERSION}); upgrade scalejam")
    if version < 0 or (version == 0 and "schema_version" in doc):
        raise ValueError(f"{_WHAT}: schema_version = {version} is not valid (>= 1)")
    si = "schema_version" not in doc or version < 3  # older files hold SI values
    doc = _migrate(doc)
    _keys("", doc, {"schema_version", "pins", *_SCENARIO_KEYS}, {"schema_version"})
    scenario = _scenario({k: v for k, v in doc.items() if k in _SCENARIO_KEYS}, "", si)
    raw_pins = doc.get("pins", [])
    if not isinstance(raw_pins, list):
        raise ValueError(f"{_WHAT}: pins must be a JSON list")
    if len(raw_pins) > MAX_PINS:
        raise ValueError(f"{_WHAT}: pins has {len(raw_pins)} entries; at most {MAX_PINS}")
    pins = []
    for i, item in enumerate(raw_pins):
        if not isinstance(item, dict):
            raise ValueError(f"{_WHAT}: pins[{i}] must be a JSON object")
        _keys(f"pins[{i}].", item, {"name", "scenario"}, {"name", "scenario"})
        try:
            pins.append(Pin(item["name"], _scenario(item["scenario"], f"pins[{i}].scenario.", si)))
        except ValueError as e:
            msg = str(e)
            raise ValueError(msg if msg.startswith(_WHAT) else f"{_WHAT}: pins[{i}]: {msg}"
                             ) from None
    return ParameterFile(scenario, tuple(pins))
