"""What the commands share: the user-error type, scenario arguments, output files, tables."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..fileio import atomic_write, check_output_path, read_capped
from ..formatting import PLAIN
from ..formatting import format_value as _format_value
from ..options import READINGS, ModelOptions
from ..parameters import parameter_index
from ..paramfile import MAX_PARAMETER_FILE_BYTES, ParameterFile, Pin
from ..paramfile import loads as load_parameter_file
from ..presets import PRESET_NAMES
from ..protocols import PROTOCOL_QUANTITIES
from ..scenario import PROTOCOL_SETTINGS, Scenario, quantity

__all__ = ["CliError", "Command", "add_scenario_arguments", "read_parameter_file",
           "scenario_from_args", "settable_help", "write_output"]

# (add the subparser, run the parsed arguments -> exit status)
Command = tuple[Callable[[Any], None], Callable[[argparse.Namespace], int]]


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


def settable_help() -> str:
    lines = ["parameters for --set NAME=VALUE (values in the unit shown):"]
    for name, (group, q) in parameter_index().items():
        unit = f" [{q.display_unit}]" if q.display_unit else ""
        lines.append(f"  {name:<13}{q.description}{unit}, {q.range_text(display=True)} ({group})")
    for name in PROTOCOL_SETTINGS:
        q = PROTOCOL_QUANTITIES[name]
        unit = f" [{q.display_unit}]" if q.display_unit else ""
        lines.append(f"  {name:<13}{q.description}{unit}, {q.range_text(display=True)} (protocol)")
    lines.append("")
    lines.append("options for --option NAME=VALUE (first value is the default):")
    for name, enum in ModelOptions.names().items():
        lines.append(f"  {name:<23}{' | '.join(m.value for m in enum)}")
    return "\n".join(lines)


def add_scenario_arguments(p: argparse.ArgumentParser, *, preset: bool = True) -> None:
    """PRESET, --params, --reading, --set, --option and --steps: everything a Scenario needs."""
    if preset:
        p.add_argument("preset", choices=PRESET_NAMES, metavar="PRESET", nargs="?",
                       help=f"one of: {', '.join(PRESET_NAMES)} (or give --params)")
    p.add_argument("--params", type=str, default=None, metavar="FILE",
                   help="start from a saved parameter file (JSON) instead of a preset")
    p.add_argument("--reading", choices=READINGS, default=None,
                   help="which reading of the paper's equations (default: as-published, or "
                        "the file's)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                   help="change a parameter, in the unit listed below (repeatable)")
    p.add_argument("--option", dest="options", action="append", default=[],
                   metavar="NAME=VALUE", help="choose a reading of one equation (repeatable)")
    q = quantity("steps_per_cycle")
    p.add_argument("--steps", default=None, metavar="N|auto",
                   help="time steps per cycle: 'auto' (the default) doubles them from 2000 "
                        "until the peak, break and loop energy settle to 0.2%%; or a whole "
                        f"number in {q.range_text()}")


def _split(item: str, flag: str) -> tuple[str, str]:
    name, sep, value = item.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise CliError(f"{flag} {item!r}: expected NAME=VALUE")
    return name.strip(), value.strip()


def read_parameter_file(flag: str, path: str) -> ParameterFile:
    try:
        data = read_capped(path, MAX_PARAMETER_FILE_BYTES, "parameter file")
    except IsADirectoryError:
        raise CliError(f"{flag} {path}: is a directory; give a parameter file (JSON)") from None
    except OSError as e:
        raise CliError(f"{flag} {path}: {e.strerror or e}") from None
    except ValueError as e:
        raise CliError(f"{flag} {path}: {e}") from None
    try:
        return load_parameter_file(data)
    except ValueError as e:
        raise CliError(f"{flag} {path}: {e}") from None


def scenario_from_args(args: argparse.Namespace) -> tuple[Scenario, tuple[Pin, ...]]:
    """The scenario the arguments describe (and the pins of a --params file)."""
    preset = getattr(args, "preset", None)
    pins: tuple[Pin, ...] = ()
    if args.params is not None:
        pf = read_parameter_file("--params", args.params)
        scenario, pins = pf.scenario, pf.pins
        if preset is not None and preset != scenario.preset:
            raise CliError(f"--params {args.params} holds preset {scenario.preset!r}, but "
                           f"PRESET is {preset!r}: give one or the other (or the same)")
        if args.reading is not None and args.reading != scenario.reading:
            try:
                scenario = scenario.with_reading(args.reading)
            except ValueError as e:
                raise CliError(f"--reading {args.reading}: {e}") from None
    elif preset is None:
        raise CliError("give a PRESET or --params FILE")
    else:
        scenario = Scenario.from_preset(preset, args.reading or READINGS[0])
    settings: list[tuple[str, str]] = []
    for item in args.sets:
        settings.append(_split(item, "--set"))
    options: dict[str, str] = {}
    for item in args.options:
        key, text = _split(item, "--option")
        options[key] = text
    try:
        scenario = scenario.with_options(**options)
    except ValueError as e:
        raise CliError(f"--option: {e}") from None
    try:
        scenario = scenario.with_text(settings)
    except ValueError as e:
        raise CliError(f"--set: {e}") from None
    if args.steps is not None:
        try:
            scenario = scenario.with_steps(args.steps)
        except ValueError as e:
            raise CliError(f"--steps {args.steps}: {e}") from None
    return scenario, pins


def output_path(flag: str, path: str | Path) -> Path:
    """Check a file to be written before the work that fills it, or raise CliError."""
    try:
        return check_output_path(path)
    except ValueError as e:
        raise CliError(f"{flag} {e}") from None


def write_output(flag: str, path: str | Path, data: bytes) -> Path:
    """Write a file atomically, or raise CliError naming the flag (a directory, no folder)."""
    try:
        return atomic_write(path, data)
    except ValueError as e:
        raise CliError(f"{flag} {path}: {e}") from None


def format_value(v: float | bool | None, spec: str = ".4g", *,
                 error: float | None = None) -> str:
    return _format_value(v, spec, **PLAIN, error=error)


def text_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Left-aligned first column, right-aligned others."""
    widths = [max(len(str(r[i])) for r in (header, *rows)) for i in range(len(header))]
    out = []
    for r in (header, *rows):
        cells = [f"{r[0]:<{widths[0]}}"] + [f"{c:>{w}}" for c, w in zip(r[1:], widths[1:],
                                                                        strict=True)]
        out.append("  ".join(cells).rstrip())
    return "\n".join(out)
