"""The sweep file: JSON (or TOML) naming a scenario, a grid and a sample, in ``--set`` units.

.. code-block:: json

    {"preset": "bending-bent", "reading": "as-published",
     "set": {"d_s": 40},
     "option": {"return_limit": "cone"},
     "grid": {"f_t": [0, 5, 11], "alpha": [20, 60, 9]},
     "sample": {"method": "sobol", "n": 4096, "seed": 0,
                "ranges": {"mu_s": [0.02, 0.1], "mu_c": [0.005, 0.03]}},
     "steps": 2000}

* ``grid`` entries are ``[start, stop, count]``: ``numpy.linspace``, both ends included;
* ``sample`` draws ``n`` points from the ``ranges`` with ``sobol`` (scrambled; ``n`` a power of
  2), ``lhs`` or ``uniform`` (``scipy.stats.qmc`` / numpy, seeded by ``seed``, default 0);
* grid and sample combine as an outer product: every sample at every grid point;
* ``steps`` is a whole number of steps per cycle or ``"auto"`` (the default, as for
  ``scalejam simulate``).

Values are in the unit ``--set`` uses (mm, deg, GPa, ...), so a design of the result is run again
by ``scalejam simulate PRESET --set NAME=VALUE ...`` with its coordinates. Every error is a
``ValueError`` naming the key, its value and what is allowed.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..fileio import loads_strict, read_capped
from ..options import READINGS
from ..paramfile import MAX_PARAMETER_FILE_BYTES
from ..presets import PRESET_NAMES
from ..scenario import STEPS_AUTO, Scenario, parse_steps, quantity, setting_names

__all__ = ["MAX_DESIGNS", "MAX_GRID_COUNT", "MAX_SAMPLE_N", "MAX_SPEC_BYTES", "SAMPLE_METHODS",
           "SampleSpec", "SweepSpec", "load_spec", "parse_spec"]

# A sweep file is a few hundred bytes: refuse anything over the parameter file's 1 MiB cap.
MAX_SPEC_BYTES = MAX_PARAMETER_FILE_BYTES
MAX_GRID_COUNT = 100_000  # points of one grid entry
MAX_SAMPLE_N = 1 << 20  # points of a sample (1,048,576)
MAX_DESIGNS = 10_000_000  # grid points x sample points of one sweep
SAMPLE_METHODS = ("sobol", "lhs", "uniform")
_KEYS = ("preset", "reading", "set", "option", "grid", "sample", "steps")
_SAMPLE_KEYS = ("method", "n", "seed", "ranges")


@dataclass(frozen=True, eq=False)
class SampleSpec:
    """Points drawn from a box: ``names`` and ``bounds`` (lo, hi) in display units."""

    method: str
    n: int
    seed: int
    names: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]

    def draw(self) -> np.ndarray:
        """The (n, len(names)) sample in display units, the same for the same spec."""
        from scipy.stats import qmc  # noqa: PLC0415  (scipy.stats is slow to import)

        d = len(self.names)
        rng = np.random.default_rng(self.seed)
        if self.method == "sobol":
            u = qmc.Sobol(d, scramble=True, rng=rng).random_base2(int(math.log2(self.n)))
        elif self.method == "lhs":
            u = qmc.LatinHypercube(d, rng=rng).random(self.n)
        else:
            u = rng.random((self.n, d))
        lo = np.array([b[0] for b in self.bounds])
        hi = np.array([b[1] for b in self.bounds])
        return lo + u * (hi - lo)


@dataclass(frozen=True, eq=False)
class SweepSpec:
    """A parsed sweep file: the base scenario, the grid and the sample (display units)."""

    scenario: Scenario
    grid: tuple[tuple[str, np.ndarray], ...]  # (name, display values) per dimension
    sample: SampleSpec | None
    steps: int | None  # None: automatic
    document: dict[str, Any]  # the spec as given, with defaults filled (for the attributes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(v.size for _, v in self.grid) + ((self.sample.n,) if self.sample else ())

    @property
    def n_designs(self) -> int:
        return math.prod(self.shape)

    def canonical(self) -> str:
        """The spec as canonical JSON text (sorted keys, no spaces)."""
        return json.dumps(self.document, sort_keys=True, separators=(",", ":"),
                          ensure_ascii=True, allow_nan=False)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a sweep file (``.toml`` as TOML, anything else as JSON)."""
    p = Path(path)
    try:
        raw = read_capped(p, MAX_SPEC_BYTES, f"sweep file {p.name}")
    except IsADirectoryError:
        raise ValueError(f"{str(p)!r} is a directory; give a sweep file (JSON)") from None
    except OSError as e:
        raise ValueError(f"{str(p)!r}: {e.strerror or e}") from None
    if p.suffix.lower() == ".toml":
        return parse_spec(_loads_toml(raw, p.name))
    return parse_spec(loads_strict(raw, f"sweep file {p.name}", MAX_SPEC_BYTES))


def _loads_toml(raw: bytes, name: str) -> Any:
    try:
        import tomllib  # noqa: PLC0415  (Python 3.11+)
    except ImportError:  # pragma: no cover - Python 3.10
        raise ValueError(f"sweep file {name}: TOML needs Python 3.11 or newer; use JSON") from None
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"sweep file {name} is not valid TOML: {e}") from None


def _number(where: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{where} = {v!r} is not a number")
    f = float(v)
    if not math.isfinite(f):
        raise ValueError(f"{where} = {v!r} is not a finite number")
    return f


def _whole(where: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ValueError(f"{where} = {v!r} must be a whole number in [{lo:,}, {hi:,}]")
    return v


def _table(where: str, v: Any) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise ValueError(f"{where} must be an object of name: value, not {type(v).__name__}")
    return v


def _check_name(where: str, name: str) -> None:
    if name not in setting_names():
        raise ValueError(f"{where}: unknown parameter {name!r}; known: "
                         f"{', '.join(setting_names())}")


def _check_display(where: str, name: str, value: float) -> None:
    """``value`` (display units) against the parameter's range, in the metadata's words."""
    q = quantity(name)
    q.check(where, value if math.isinf(value) else value * q.scale)


def parse_spec(doc: Any) -> SweepSpec:
    """Check a parsed sweep document and build its :class:`SweepSpec`."""
    if not isinstance(doc, dict):
        raise ValueError("sweep file: the top level must be an object")
    unknown = [k for k in doc if k not in _KEYS]
    if unknown:
        raise ValueError(f"sweep file: unknown key {unknown[0]!r}; known: {', '.join(_KEYS)}")
    preset = doc.get("preset")
    if preset not in PRESET_NAMES:
        raise ValueError(f"preset = {preset!r} is not one of: {', '.join(PRESET_NAMES)}")
    reading = doc.get("reading", READINGS[0])
    if reading not in READINGS:
        raise ValueError(f"reading = {reading!r} is not one of: {', '.join(READINGS)}")
    scenario = Scenario.from_preset(preset, reading)
    options = _table("option", doc.get("option", {}))
    for k, v in options.items():
        if not isinstance(v, str):
            raise ValueError(f"option.{k} = {v!r} must be text, such as \"cone\"")
    try:
        scenario = scenario.with_options(**options)
    except ValueError as e:
        raise ValueError(f"option: {e}") from None
    sets = _table("set", doc.get("set", {}))
    values = {}
    for k, v in sets.items():
        _check_name("set", k)
        values[k] = _number(f"set.{k}", v)
    try:
        scenario = scenario.with_values(values)
    except ValueError as e:
        raise ValueError(f"set: {e}") from None
    steps_raw = doc.get("steps", STEPS_AUTO)
    try:
        steps = parse_steps(steps_raw)
    except ValueError as e:
        raise ValueError(f"steps: {e}") from None
    scenario = scenario.with_steps(steps)

    grid = []
    for name, entry in _table("grid", doc.get("grid", {})).items():
        _check_name("grid", name)
        if name in sets:
            raise ValueError(f"grid.{name}: {name} is also in set; give it in one place")
        if not (isinstance(entry, list) and len(entry) == 3):
            raise ValueError(f"grid.{name} = {entry!r} must be [start, stop, count]")
        start = _number(f"grid.{name} start", entry[0])
        stop = _number(f"grid.{name} stop", entry[1])
        count = _whole(f"grid.{name} count", entry[2], 1, MAX_GRID_COUNT)
        if count == 1 and start != stop:
            raise ValueError(f"grid.{name} = {entry!r}: a count of 1 needs start == stop")
        _check_display(f"grid.{name} start", name, start)
        _check_display(f"grid.{name} stop", name, stop)
        vals = np.linspace(start, stop, count)
        if name == "cycles" and not np.array_equal(vals, np.round(vals)):
            raise ValueError(f"grid.cycles = {entry!r} gives cycles that are not whole numbers")
        grid.append((name, vals))

    sample = None
    if "sample" in doc:
        sample = _parse_sample(_table("sample", doc["sample"]), sets, [g for g, _ in grid])
    if not grid and sample is None:
        raise ValueError("sweep file: give a grid, a sample or both")
    spec = SweepSpec(scenario=scenario, grid=tuple(grid), sample=sample, steps=steps,
                     document={})
    if spec.n_designs > MAX_DESIGNS:
        shape = " x ".join(f"{n:,}" for n in spec.shape)
        raise ValueError(f"sweep file: {shape} = {spec.n_designs:,} designs is over the limit "
                         f"of {MAX_DESIGNS:,}; use fewer grid points or sample points")
    document = {"preset": preset, "reading": reading, "set": sets, "option": options,
                "grid": {n: list(doc["grid"][n]) for n, _ in grid},
                "steps": STEPS_AUTO if steps is None else steps}
    if sample is not None:
        document["sample"] = {"method": sample.method, "n": sample.n, "seed": sample.seed,
                              "ranges": {k: list(b) for k, b in zip(sample.names, sample.bounds,
                                                                     strict=True)}}
    return SweepSpec(scenario=scenario, grid=spec.grid, sample=sample, steps=steps,
                     document=document)


def _parse_sample(s: dict[str, Any], sets: dict[str, Any], grid: list[str]) -> SampleSpec:
    unknown = [k for k in s if k not in _SAMPLE_KEYS]
    if unknown:
        raise ValueError(f"sample: unknown key {unknown[0]!r}; known: {', '.join(_SAMPLE_KEYS)}")
    method = s.get("method", "sobol")
    if method not in SAMPLE_METHODS:
        raise ValueError(f"sample.method = {method!r} is not one of: {', '.join(SAMPLE_METHODS)}")
    if "n" not in s:
        raise ValueError("sample.n is missing: how many points to draw")
    n = _whole("sample.n", s["n"], 1, MAX_SAMPLE_N)
    if method == "sobol" and n & (n - 1):
        up = 1 << n.bit_length()
        raise ValueError(f"sample.n = {n}: Sobol points keep their balance only in powers of 2; "
                         f"use {up >> 1:,} or {up:,} (or method lhs)")
    seed = _whole("sample.seed", s.get("seed", 0), 0, 2**63 - 1)
    ranges = _table("sample.ranges", s.get("ranges"))
    if not ranges:
        raise ValueError("sample.ranges is empty: give at least one name: [lo, hi]")
    names, bounds = [], []
    for name, r in ranges.items():
        _check_name("sample.ranges", name)
        if name in sets or name in grid:
            where = "set" if name in sets else "grid"
            raise ValueError(f"sample.ranges.{name}: {name} is also in {where}; give it in one "
                             "place")
        if name == "cycles":
            raise ValueError("sample.ranges.cycles: cycles is a whole number; put it in grid")
        if not (isinstance(r, list) and len(r) == 2):
            raise ValueError(f"sample.ranges.{name} = {r!r} must be [lo, hi]")
        lo = _number(f"sample.ranges.{name} lo", r[0])
        hi = _number(f"sample.ranges.{name} hi", r[1])
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"sample.ranges.{name} = {r!r} must be finite")
        if not lo < hi:
            raise ValueError(f"sample.ranges.{name} = {r!r}: lo must be below hi")
        _check_display(f"sample.ranges.{name} lo", name, lo)
        _check_display(f"sample.ranges.{name} hi", name, hi)
        names.append(name)
        bounds.append((lo, hi))
    return SampleSpec(method=method, n=n, seed=seed, names=tuple(names), bounds=tuple(bounds))
