"""One run's specification as one immutable value: preset, reading, design, protocol, steps.

A :class:`Scenario` is what every surface reads and writes: the parameter file
(:mod:`scalejam_core.paramfile`), the CLI's ``--set/--option/--params/--steps``, the explorer's
state, the page's URL query and the review report. Text becomes numbers and enums here, once:

* settings are named by their flat names (``f_t``, ``d_s``, ``amplitude``, ``cycles``) and given in
  the unit ``--set`` uses (the parameter's display unit: mm, GPa, deg, kPa, ...);
* options by ``ModelOptions`` field name and value string (``return_limit=cone``);
* ``steps`` is ``auto`` (refine until the metrics settle, the default) or a whole number.

Everything that differs from the preset (under the scenario's reading) is :meth:`Scenario.changes`;
the URL query and the reproducing command are built from it, so a link carries only what the
user changed.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any
from urllib.parse import parse_qsl, urlencode

from .options import READINGS, ModelOptions, Reading
from .parameters import Design, Quantity, parameter_index, warn_if_radians
from .presets import PRESET_NAMES, get_preset
from .protocols import MAX_SAMPLES, PROTOCOL_QUANTITIES, SinusoidProtocol, check_sample_budget

if TYPE_CHECKING:
    from .results import Comparison

__all__ = ["PROTOCOL_SETTINGS", "STEPS_AUTO", "Scenario", "display_text", "quantity",
           "setting_names"]

# Protocol fields a user may set by name (steps per cycle is set through ``steps``).
PROTOCOL_SETTINGS: tuple[str, ...] = ("amplitude", "period", "cycles")
STEPS_AUTO = "auto"
_STEPS_Q = PROTOCOL_QUANTITIES["steps_per_cycle"]
# Query keys that are not settings, so a link may carry them without an error.
_QUERY_KEYS = ("preset", "reading", "steps")
_NEIGHBOURS = 8  # ulps searched each way for display text that reproduces an SI value exactly


@functools.cache
def setting_names() -> tuple[str, ...]:
    """Every name ``--set`` accepts, in declaration order: parameters, then protocol fields."""
    return (*parameter_index(), *PROTOCOL_SETTINGS)


def quantity(name: str) -> Quantity:
    """The metadata (unit, range, source) of a setting."""
    if name in PROTOCOL_SETTINGS or name == "steps_per_cycle":
        return PROTOCOL_QUANTITIES[name]
    index = parameter_index()
    if name not in index:
        raise ValueError(f"unknown parameter {name!r}; known: {', '.join(setting_names())}")
    return index[name][1]


def _check_name(name: str) -> None:
    if name not in parameter_index() and name not in PROTOCOL_SETTINGS:
        raise ValueError(f"unknown parameter {name!r}; known: {', '.join(setting_names())}")


def parse_number(name: str, text: str) -> float:
    """A setting's display value from text: a decimal number (``inf`` only for ``r_0``).

    An angle that looks like radians warns (:func:`~scalejam_core.parameters.warn_if_radians`):
    typed text, a link and a file warn alike; values a program computes do not.
    """
    q = quantity(name)
    stripped = text.strip()
    try:
        v = float(stripped)
    except ValueError:
        raise ValueError(f"{name} = {text!r} is not a number; valid range "
                         f"{q.range_text(display=True)}") from None
    if math.isnan(v) or (math.isinf(v) and not (q.allow_inf and v > 0)):
        raise ValueError(f"{name} = {text!r} is not a finite number; valid range "
                         f"{q.range_text(display=True)}")
    warn_if_radians(name, q, v)
    return v


def parse_steps(text: str | int) -> int | None:
    """``auto`` -> None, else a whole number of steps per cycle in range."""
    if isinstance(text, str) and text.strip().lower() == STEPS_AUTO:
        return None
    if isinstance(text, bool) or not isinstance(text, (int, str)):
        raise ValueError(f"steps = {text!r} must be 'auto' or a whole number in "
                         f"{_STEPS_Q.range_text()}")
    try:
        n = int(text)
    except ValueError:
        raise ValueError(f"steps = {text!r} must be 'auto' or a whole number in "
                         f"{_STEPS_Q.range_text()}") from None
    _STEPS_Q.check("steps", n)
    return n


def display_text(si: float, scale: float) -> str:
    """Shortest decimal text d (display units) with float(d) * scale == si, if one is near.

    si / scale is within an ulp or two of the value the user typed, so the neighbours of the
    quotient are tried in order of distance; the first whose text reproduces si exactly wins.
    """
    if math.isinf(si):
        return "inf"
    d = si / scale
    up = down = d
    candidates = [d]
    for _ in range(_NEIGHBOURS):
        up, down = math.nextafter(up, math.inf), math.nextafter(down, -math.inf)
        candidates += [up, down]
    exact = [_tidy(repr(c)) for c in candidates if float(repr(c)) * scale == si]
    return min(exact, key=len) if exact else _tidy(repr(d))


def _tidy(text: str) -> str:
    return text[:-2] if text.endswith(".0") else text


@dataclass(frozen=True)
class Scenario:
    """A preset, a reading, the design and protocol run, and how the steps are chosen.

    ``auto_steps`` (the default) starts at ``protocol.steps_per_cycle`` and refines until the
    metrics settle (:func:`~scalejam_core.loadcases.compare_auto`); otherwise the protocol's
    steps are used as given.
    """

    preset: str
    reading: Reading
    design: Design
    protocol: SinusoidProtocol
    auto_steps: bool = True

    def __post_init__(self) -> None:
        if self.preset not in PRESET_NAMES:
            raise ValueError(f"preset = {self.preset!r} is not one of: {', '.join(PRESET_NAMES)}")
        if self.reading not in READINGS:
            raise ValueError(f"reading = {self.reading!r} is not one of: {', '.join(READINGS)}")
        if not isinstance(self.design, Design):
            raise ValueError(f"design is a {type(self.design).__name__}, not a Design")
        if not isinstance(self.protocol, SinusoidProtocol):
            raise ValueError(f"protocol is a {type(self.protocol).__name__}, not a "
                             "SinusoidProtocol")
        if not isinstance(self.auto_steps, bool):
            raise ValueError(f"auto_steps = {self.auto_steps!r} must be True or False")
        kind = get_preset(self.preset).design.load.kind
        if self.design.load.kind != kind:
            raise ValueError(f"load case {self.design.load.kind!r} does not match preset "
                             f"{self.preset!r} ({kind})")

    # --- construction ------------------------------------------------------------------------
    @classmethod
    def from_preset(cls, name: str, reading: Reading = "as-published") -> Scenario:
        p = get_preset(name, reading)
        return cls(name, reading, p.design, p.protocol)

    def base(self) -> Scenario:
        """The preset this scenario starts from, under the same reading."""
        return Scenario.from_preset(self.preset, self.reading)

    # --- reading values ----------------------------------------------------------------------
    def si(self, name: str) -> float:
        """A setting's SI value (r_0 = inf for a straight module)."""
        if name in PROTOCOL_SETTINGS:
            return float(getattr(self.protocol, name))
        _check_name(name)
        group = parameter_index()[name][0]
        return float(getattr(getattr(self.design, group), name))

    def value(self, name: str) -> float:
        """A setting in the unit ``--set`` uses."""
        v = self.si(name)
        return v if math.isinf(v) else v / quantity(name).scale

    @property
    def steps(self) -> int | None:
        """Steps per cycle when fixed; None when automatic."""
        return None if self.auto_steps else self.protocol.steps_per_cycle

    # --- changing values ---------------------------------------------------------------------
    def with_values(self, values: Mapping[str, float] | None = None, /,
                    **kw: float) -> Scenario:
        """A new scenario with settings changed, given as numbers in ``--set`` units.

        Every change is applied at once, so cross-parameter checks (mu_c <= mu_s, r_i < r_o)
        see the final values. Raises ``ValueError`` naming the parameter, its value and range.
        """
        changes = {**(values or {}), **kw}
        design_changes: dict[str, float] = {}
        proto_changes: dict[str, Any] = {}
        for name, v in changes.items():
            _check_name(name)
            q = quantity(name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f"{name} = {v!r} is not a number; valid range "
                                 f"{q.range_text(display=True)}")
            fv = float(v)
            if math.isnan(fv) or (math.isinf(fv) and not (q.allow_inf and fv > 0)):
                raise ValueError(f"{name} = {fv} is not finite; valid range "
                                 f"{q.range_text(display=True)}")
            si = fv if math.isinf(fv) else fv * q.scale
            if name == "cycles":
                if fv != int(fv):
                    raise ValueError(f"cycles = {v!r} must be a whole number; valid range "
                                     f"{q.range_text()}")
                proto_changes[name] = int(fv)
            elif name in PROTOCOL_SETTINGS:
                proto_changes[name] = si
            else:
                design_changes[name] = si
        design = self.design.replace(**design_changes) if design_changes else self.design
        protocol = (dataclasses.replace(self.protocol, **proto_changes) if proto_changes
                    else self.protocol)
        return dataclasses.replace(self, design=design, protocol=protocol)

    def with_text(self, settings: Mapping[str, str] | Iterable[tuple[str, str]]) -> Scenario:
        """Settings from text (``--set NAME=VALUE``, a URL query); ``steps`` may be included."""
        items = settings.items() if isinstance(settings, Mapping) else settings
        values: dict[str, float] = {}
        out = self
        for name, text in items:
            if name == "steps":
                out = out.with_steps(text)
                continue
            _check_name(name)
            values[name] = parse_number(name, text)
        return out.with_values(values)

    def with_options(self, **options: str) -> Scenario:
        """Options by name and value string (or enum)."""
        opts = ModelOptions.parse(self.design.options, **options)
        return dataclasses.replace(self, design=dataclasses.replace(self.design, options=opts))

    def with_steps(self, steps: int | str | None) -> Scenario:
        """``None`` or ``"auto"``: automatic steps; a whole number: that many per cycle."""
        n = None if steps is None else parse_steps(steps)
        if n is None:
            start = self.base().protocol.steps_per_cycle
            return dataclasses.replace(self, auto_steps=True, protocol=dataclasses.replace(
                self.protocol, steps_per_cycle=start))
        return dataclasses.replace(self, auto_steps=False,
                                   protocol=dataclasses.replace(self.protocol, steps_per_cycle=n))

    def with_reading(self, reading: Reading) -> Scenario:
        """The same changes over the preset under another reading.

        Every setting and option the user changed is kept; only what the user left at the
        preset's value follows the new reading.
        """
        if reading == self.reading:
            return self
        new = Scenario.from_preset(self.preset, reading)
        return new.apply_changes(self.changes())

    def with_preset(self, name: str) -> Scenario:
        """The preset ``name`` under this reading (a preset resets every setting)."""
        return Scenario.from_preset(name, self.reading)

    # --- what differs from the preset --------------------------------------------------------
    def changes(self) -> dict[str, str]:
        """Settings, options and steps that differ from the preset, as ``--set`` text.

        Keys are setting names, ``option:NAME`` for options and ``steps``; the values are the
        text that reproduces the value exactly.
        """
        base = self.base()
        out: dict[str, str] = {}
        for name in setting_names():
            si = self.si(name)
            if si != base.si(name):
                out[name] = (str(int(si)) if name == "cycles"
                             else display_text(si, quantity(name).scale))
        mine, theirs = self.design.options.as_strings(), base.design.options.as_strings()
        for name, value in mine.items():
            if value != theirs[name]:
                out[f"option:{name}"] = value
        if self.auto_steps != base.auto_steps or self.steps != base.steps:
            out["steps"] = STEPS_AUTO if self.auto_steps else str(self.steps)
        return out

    def apply_changes(self, changes: Mapping[str, str]) -> Scenario:
        """The inverse of :meth:`changes`: apply ``name -> text`` items over this scenario."""
        settings = {k: v for k, v in changes.items() if not k.startswith("option:")}
        options = {k[7:]: v for k, v in changes.items() if k.startswith("option:")}
        return self.with_options(**options).with_text(settings)

    def to_query(self) -> str:
        """The URL query that restores this scenario: preset, reading and what differs."""
        items = [("preset", self.preset)]
        if self.reading != READINGS[0]:
            items.append(("reading", self.reading))
        for key, text in self.changes().items():
            items.append((key[7:] if key.startswith("option:") else key, text))
        return urlencode(items)

    @classmethod
    def from_query(cls, query: str, default_preset: str = "tension"
                   ) -> tuple[Scenario, list[str]]:
        """A scenario from a URL query, and the errors of the items that were refused.

        Each item is applied on its own: a malformed or out-of-range one gets the same message
        as ``--set`` and the preset's value stays. Options are named without a prefix
        (``return_limit=cone``), as in :meth:`to_query`.
        """
        errors: list[str] = []
        pairs = parse_qsl(query.lstrip("?"), keep_blank_values=True)
        first: dict[str, str] = {}
        for key, value in pairs:
            if key in first and key in _QUERY_KEYS + setting_names():
                errors.append(f"{key} is given more than once; the first value is used")
                continue
            first.setdefault(key, value)
        preset = first.get("preset", default_preset)
        if preset not in PRESET_NAMES:
            errors.append(f"preset = {preset!r} is not one of: {', '.join(PRESET_NAMES)}")
            preset = default_preset
        reading = first.get("reading", READINGS[0])
        if reading not in READINGS:
            errors.append(f"reading = {reading!r} is not one of: {', '.join(READINGS)}")
            reading = READINGS[0]
        scenario = cls.from_preset(preset, reading)
        options = ModelOptions.names()
        numeric: dict[str, float] = {}
        for key, text in first.items():
            if key in ("preset", "reading"):
                continue
            try:
                if key == "steps":
                    scenario = scenario.with_steps(text)
                elif key in options:
                    scenario = scenario.with_options(**{key: text})
                elif key in setting_names():
                    numeric[key] = parse_number(key, text)
                else:
                    errors.append(f"unknown parameter {key!r} in the link; known: "
                                  f"{', '.join((*setting_names(), *options, *_QUERY_KEYS))}")
            except ValueError as e:
                errors.append(str(e))
        try:  # all at once, so that relations (mu_c <= mu_s) see the final values
            return scenario.with_values(numeric), errors
        except ValueError:
            pass
        # Some value is refused: apply them one by one, retrying the refused ones while any
        # succeeds (mu_c=0.3 may need mu_s=0.5 first), and report those that never fit.
        pending = dict(numeric)
        last: dict[str, str] = {}
        progress = True
        while pending and progress:
            progress = False
            for key, v in list(pending.items()):
                try:
                    scenario = scenario.with_values({key: v})
                except ValueError as e:
                    last[key] = str(e)
                else:
                    del pending[key]
                    progress = True
        errors += [last[k] for k in pending]
        return scenario, errors

    def cli_args(self) -> list[str]:
        """The ``scalejam simulate`` arguments that reproduce this scenario."""
        args = [self.preset]
        if self.reading != READINGS[0]:
            args += ["--reading", self.reading]
        for key, text in self.changes().items():
            if key == "steps":
                args += ["--steps", text]
            elif key.startswith("option:"):
                args += ["--option", f"{key[7:]}={text}"]
            else:
                args += ["--set", f"{key}={text}"]
        return args

    # --- files -------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Every parameter (flat names, SI; ``r_0: null`` straight), option and protocol field."""
        params: dict[str, Any] = {}
        for name, (group, _) in parameter_index().items():
            v = getattr(getattr(self.design, group), name)
            params[name] = None if (name == "r_0" and math.isinf(v)) else v
        proto = {f.name: getattr(self.protocol, f.name)
                 for f in dataclasses.fields(self.protocol)}
        if self.auto_steps:
            proto["steps_per_cycle"] = STEPS_AUTO
        return {
            "preset": self.preset,
            "reading": self.reading,
            "load_case": self.design.load.kind,
            "parameters": params,
            "options": self.design.options.as_strings(),
            "protocol": proto,
        }

    def digest(self) -> str:
        """SHA-256 of the canonical JSON of :meth:`to_dict`: equal scenarios, equal digests."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"),
                          allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()

    # --- running -----------------------------------------------------------------------------
    def run(self, *, max_samples: int = MAX_SAMPLES) -> Comparison:
        """Jammed against unjammed, with the steps this scenario asks for."""
        from .loadcases import compare, compare_auto  # noqa: PLC0415  (the kernel: numba)

        if self.auto_steps:
            return compare_auto(self.design, self.protocol, max_samples=max_samples)
        check_sample_budget(self.protocol.n_samples, max_samples, cycles=self.protocol.cycles,
                            steps_per_cycle=self.protocol.steps_per_cycle)
        return compare(self.design, self.protocol)
