"""The ``scalejam`` command line: presets, simulate, validate.

Bad input exits with status 2 and one line on stderr naming the parameter, its value and the
valid range.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .fileio import atomic_write, comparison_csv, dump_state, load_state
from .geometry import MeshSettings, build_geometry, export_part, pose_at, pose_from_result
from .geometry.export import FORMATS, PARTS
from .loadcases import compare
from .options import READINGS, ModelOptions
from .parameters import parameter_index
from .presets import PRESET_NAMES, get_preset, list_presets
from .protocols import PROTOCOL_QUANTITIES
from .results import Comparison
from .validate import validate_claims

__all__ = ["build_parser", "main"]

_PROTOCOL_SETTABLE = ("amplitude", "period", "cycles")


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


def _settable_help() -> str:
    lines = ["parameters for --set NAME=VALUE (values in the unit shown):"]
    for name, (group, q) in parameter_index().items():
        unit = f" [{q.display_unit}]" if q.display_unit else ""
        lines.append(f"  {name:<13}{q.description}{unit}, {q.range_text(display=True)} ({group})")
    for name in _PROTOCOL_SETTABLE:
        q = PROTOCOL_QUANTITIES[name]
        unit = f" [{q.display_unit}]" if q.display_unit else ""
        lines.append(f"  {name:<13}{q.description}{unit}, {q.range_text(display=True)} (protocol)")
    lines.append("")
    lines.append("options for --option NAME=VALUE (first value is the default):")
    for name, enum in ModelOptions.names().items():
        lines.append(f"  {name:<23}{' | '.join(m.value for m in enum)}")
    return "\n".join(lines)


Command = tuple[Callable[[Any], None], Callable[[argparse.Namespace], int]]


def build_parser(extra: dict[str, Command] | None = None) -> argparse.ArgumentParser:
    """The parser; ``extra`` adds commands from outside the core (the app's ``serve``)."""
    parser = argparse.ArgumentParser(
        prog="scalejam",
        description="Scale-jamming model of a STIFF-FLOP module's scaled helical sheath: "
                    "jammed against unjammed force-displacement cycles.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    sub.add_parser("presets", help="list the presets and their sources",
                   description="List the presets, each with the source it comes from.")

    sim = sub.add_parser(
        "simulate", help="run one preset, jammed and unjammed",
        description="Run a preset at its jammed and unjammed wire tension and report the "
                    "metrics (peak, break, stiffnesses, loop energy) and their ratios.",
        epilog=_settable_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    sim.add_argument("preset", choices=PRESET_NAMES, metavar="PRESET", nargs="?",
                     help=f"one of: {', '.join(PRESET_NAMES)} (or give --params)")
    sim.add_argument("--params", type=Path, default=None, metavar="FILE",
                     help="start from a saved parameter file (JSON) instead of a preset")
    sim.add_argument("--save-params", type=Path, default=None, metavar="FILE",
                     help="write the parameters actually run to FILE (JSON, atomically)")
    sim.add_argument("--reading", choices=READINGS, default="as-published",
                     help="which reading of the paper's equations (default: as-published)")
    sim.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                     help="change a parameter, in the unit listed below (repeatable)")
    sim.add_argument("--option", dest="options", action="append", default=[],
                     metavar="NAME=VALUE", help="choose a reading of one equation (repeatable)")
    sim.add_argument("--steps", type=int, default=None, metavar="N",
                     help="time steps per cycle (default 2000)")
    sim.add_argument("--json", action="store_true", help="print the metrics as JSON")
    sim.add_argument("--csv", type=Path, default=None, metavar="FILE",
                     help="write the time series of both runs to FILE")

    exp = sub.add_parser(
        "export-mesh", help="write a part's mesh (one scale is ready to print)",
        description="Export a mesh of a preset's geometry. STL and OBJ are in millimetres "
                    "(what slicers assume), GLB in metres. The scale is in its own frame; the "
                    "other parts are posed at rest or at the jammed run's peak force.")
    exp.add_argument("--part", choices=PARTS, default="scale", help="default: scale")
    exp.add_argument("--preset", choices=PRESET_NAMES, default="tension", metavar="PRESET",
                     help=f"one of: {', '.join(PRESET_NAMES)} (default: tension)")
    exp.add_argument("--reading", choices=READINGS, default="as-published")
    exp.add_argument("--state", choices=("rest", "peak"), default="rest",
                     help="pose of the spring, module and assembly (default: rest)")
    exp.add_argument("--teeth", type=int, default=MeshSettings.teeth,
                     help=f"teeth per scale face (default {MeshSettings.teeth})")
    exp.add_argument("--format", choices=FORMATS, default=None,
                     help="stl, glb or obj (default: from the --out suffix)")
    exp.add_argument("--out", type=Path, required=True, metavar="FILE", help="file to write")

    val = sub.add_parser(
        "validate", help="the paper's claims beside the model's figures",
        description="Print each quantitative claim of the paper beside the model's figure for "
                    "the same case, with a verdict: reproduced, partly, or not.")
    val.add_argument("--steps", type=int, default=2000, metavar="N",
                     help="time steps per cycle (default 2000)")
    for setup, _ in (extra or {}).values():
        setup(sub)
    return parser


def _split(item: str, flag: str) -> tuple[str, str]:
    name, sep, value = item.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise CliError(f"{flag} {item!r}: expected NAME=VALUE")
    return name.strip(), value.strip()


def _parse_number(name: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise CliError(f"--set {name}={text}: {text!r} is not a number") from None
    return v


def _apply(args: argparse.Namespace) -> tuple[Any, Any, str]:
    if args.params is not None:
        try:
            data = args.params.read_bytes()
        except OSError as e:
            raise CliError(f"--params {args.params}: {e.strerror}") from None
        try:
            name, args.reading, design, protocol = load_state(data)
        except ValueError as e:
            raise CliError(f"--params {args.params}: {e}") from None
    elif args.preset is None:
        raise CliError("give a PRESET or --params FILE")
    else:
        preset = get_preset(args.preset, args.reading)
        name, design, protocol = preset.name, preset.design, preset.protocol
    index = parameter_index()
    changes: dict[str, float] = {}
    proto_changes: dict[str, Any] = {}
    for item in args.sets:
        key, text = _split(item, "--set")
        if key in index:
            q = index[key][1]
            v = _parse_number(key, text)
            changes[key] = v * q.scale if math.isfinite(v) else v
        elif key in _PROTOCOL_SETTABLE:
            q = PROTOCOL_QUANTITIES[key]
            v = _parse_number(key, text)
            proto_changes[key] = v * q.scale if key != "cycles" else v
        else:
            known = ", ".join([*index, *_PROTOCOL_SETTABLE])
            raise CliError(f"--set {item}: unknown parameter {key!r}; known: {known}")
    opt_changes: dict[str, str] = {}
    names = ModelOptions.names()
    for item in args.options:
        key, text = _split(item, "--option")
        if key not in names:
            raise CliError(f"--option {item}: unknown option {key!r}; known: {', '.join(names)}")
        opt_changes[key] = text
    if args.steps is not None:
        proto_changes["steps_per_cycle"] = args.steps
    try:
        if opt_changes:
            design = dataclasses.replace(
                design, options=dataclasses.replace(design.options, **opt_changes))
        if changes:
            design = design.replace(**changes)
        if proto_changes:
            protocol = dataclasses.replace(protocol, **proto_changes)
    except ValueError as e:
        raise CliError(str(e)) from None
    return design, protocol, name


def _fmt(v: float | None, scale: float = 1.0, spec: str = ".4g") -> str:
    return "-" if v is None else format(v * scale, spec)


def _table(name: str, reading: str, cmp: Comparison) -> str:
    j, u, r = cmp.jammed.metrics, cmp.unjammed.metrics, cmp.ratios
    rows = [
        ("wire tension [N]", _fmt(j.wire_tension_N), _fmt(u.wire_tension_N), ""),
        ("peak force [mN]", _fmt(j.peak_force_N, 1e3), _fmt(u.peak_force_N, 1e3),
         _fmt(r.peak_force)),
        ("break force [mN]", _fmt(j.break_force_N, 1e3), _fmt(u.break_force_N, 1e3), ""),
        ("break displacement [mm]", _fmt(j.break_displacement_m, 1e3),
         _fmt(u.break_displacement_m, 1e3), ""),
        ("elastic stiffness [N/m]", _fmt(j.elastic_stiffness_N_per_m),
         _fmt(u.elastic_stiffness_N_per_m), _fmt(r.elastic_stiffness)),
        ("plastic stiffness [N/m]", _fmt(j.plastic_stiffness_N_per_m),
         _fmt(u.plastic_stiffness_N_per_m), _fmt(r.plastic_stiffness)),
        ("secant stiffness [N/m]", _fmt(j.secant_stiffness_N_per_m),
         _fmt(u.secant_stiffness_N_per_m), _fmt(r.secant_stiffness)),
        ("loop energy [mJ]", _fmt(j.loop_energy_J, 1e3), _fmt(u.loop_energy_J, 1e3), ""),
        ("end force [mN]", _fmt(j.end_force_N, 1e3, ".3g"), _fmt(u.end_force_N, 1e3, ".3g"), ""),
        ("self-locking faces", str(j.self_locking).lower(), str(u.self_locking).lower(), ""),
    ]
    head = f"{name} ({reading} reading, {cmp.jammed.load_case})"
    w = max(len(x[0]) for x in rows)
    lines = [head, f"{'':<{w}}  {'jammed':>12}  {'unjammed':>12}  {'ratio':>8}"]
    lines += [f"{a:<{w}}  {b:>12}  {c:>12}  {d:>8}" for a, b, c, d in rows]
    return "\n".join(lines)


def _json(name: str, reading: str, cmp: Comparison) -> dict[str, Any]:
    r = cmp.ratios
    return {
        "preset": name,
        "reading": reading,
        "load_case": cmp.jammed.load_case,
        "jammed": cmp.jammed.metrics.as_json(),
        "unjammed": cmp.unjammed.metrics.as_json(),
        "ratios": {"peak_force": r.peak_force, "elastic_stiffness": r.elastic_stiffness,
                   "plastic_stiffness": r.plastic_stiffness,
                   "secant_stiffness": r.secant_stiffness},
    }


def write_csv(path: Path, cmp: Comparison) -> None:
    """The time series of both runs, written atomically."""
    try:
        atomic_write(path, comparison_csv(cmp))
    except ValueError as e:
        raise CliError(f"--csv {path}: {e}") from None


def _cmd_presets() -> int:
    for p in list_presets():
        print(f"{p.name}\n  {p.description}\n  source: {p.source}")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    design, protocol, name = _apply(args)
    try:
        cmp = compare(design, protocol)
    except ValueError as e:
        raise CliError(str(e)) from None
    if args.csv is not None:
        write_csv(args.csv, cmp)
    if args.save_params is not None:
        try:
            atomic_write(args.save_params, dump_state(name, args.reading, design, protocol))
        except ValueError as e:
            raise CliError(f"--save-params {args.save_params}: {e}") from None
    if args.json:
        print(json.dumps(_json(name, args.reading, cmp), indent=2, allow_nan=False))
    else:
        print(_table(name, args.reading, cmp))
        if args.csv is not None:
            print(f"time series written to {args.csv}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    preset = get_preset(args.preset, args.reading)
    fmt = args.format or args.out.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise CliError(f"--out {args.out}: give --format ({', '.join(FORMATS)}) or a file "
                       "ending in one of them")
    try:
        geom = build_geometry(preset.design, MeshSettings(teeth=args.teeth))
        pose = pose_at(geom)
        if args.state == "peak":
            res = compare(preset.design, preset.protocol).jammed
            pose = pose_from_result(geom, res, int(np.argmax(np.abs(res.force))))
        path = export_part(geom, args.part, args.out, fmt, pose)
    except ValueError as e:
        raise CliError(str(e)) from None
    print(f"wrote {args.part} ({args.preset}, {args.state}) to {path}")
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    if args.steps < 8:
        raise CliError(f"--steps {args.steps}: must be at least 8")
    claims = validate_claims(steps_per_cycle=args.steps)
    print("The paper's claims against the model, as-published reading "
          "(verdicts: reproduced / partly / not)\n")
    for c in claims:
        print(f"{c.number}. {c.claim} [{c.source}]")
        print(f"   paper: {c.paper}")
        print(f"   model: {c.model}")
        print(f"   verdict: {c.verdict.upper()} - {c.note}\n")
    counts = {v: sum(c.verdict == v for c in claims) for v in ("reproduced", "partly", "not")}
    print(f"{counts['reproduced']} reproduced, {counts['partly']} partly, {counts['not']} not.")
    return 0


def main(argv: Sequence[str] | None = None, extra: dict[str, Command] | None = None) -> int:
    parser = build_parser(extra)
    args = parser.parse_args(argv)
    try:
        if extra and args.command in extra:
            return extra[args.command][1](args)
        if args.command == "presets":
            return _cmd_presets()
        if args.command == "simulate":
            if args.steps is not None and args.steps < 8:
                raise CliError(f"--steps {args.steps}: must be at least 8 (valid [8, 1000000])")
            return _cmd_simulate(args)
        if args.command == "export-mesh":
            return _cmd_export(args)
        return _cmd_validate(args)
    except CliError as e:
        print(f"scalejam: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
