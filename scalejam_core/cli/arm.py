"""The arm command: N modules in series, a jamming pattern against none (MODEL.md section 12)."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import math
from collections.abc import Mapping
from typing import Any

from ..arm import (
    ARM_OVERRIDES,
    MAX_MODULES,
    PATTERN_NAMES,
    Arm,
    ArmJacobian,
    ArmKinematics,
    ArmModule,
    ArmResult,
    compare_patterns,
    default_protocol,
    pattern_modules,
    run_arm,
    run_arm_auto,
)
from ..options import READINGS, ModelOptions, options_for_reading
from ..protocols import SinusoidProtocol
from ..results import METRIC_ROWS, Ratios, ScaleState
from ..scenario import PROTOCOL_SETTINGS, parse_number, parse_steps, quantity
from ._common import CliError, Command, format_value, text_table, write_output

__all__ = ["COMMANDS", "module_rows_json"]

EXTENSION = "an extension, not in the paper (MODEL.md section 12)"
# What --set may name: every module's own fields, Table 1's bending entries, the protocol.
_MODULE_SETTINGS = ("f_t", "l_s0", "r_0", *ARM_OVERRIDES)
_STATE_NAMES = {int(s): s.name.lower().replace("_", "-") for s in ScaleState}


def _help() -> str:
    lines = ["settings for --set NAME=VALUE, or I:NAME=VALUE for module I only (1 = proximal):"]
    for name in (*_MODULE_SETTINGS, *PROTOCOL_SETTINGS):
        q = quantity(name)
        unit = f" [{q.display_unit}]" if q.display_unit else ""
        what = ("wire tension of the jammed modules (I:f_t: module I's, when jammed)"
                if name == "f_t" else q.description)
        lines.append(f"  {name:<9}{what}{unit}, {q.range_text(display=True)}")
    lines.append("  (amplitude defaults to 7.5 mm x total length / 35 mm: the paper's stroke "
                 "ratio)")
    lines += ["", "options for --option NAME=VALUE (first value is the default):",
              f"  {'jacobian':<23}{' | '.join(e.value for e in ArmJacobian)}",
              f"  {'kinematics':<23}{' | '.join(e.value for e in ArmKinematics)}",
              "  and the single module's options (see `scalejam simulate --help`)"]
    return "\n".join(lines)


def _add(sub: Any) -> None:
    p = sub.add_parser(
        "arm", help="an arm of modules in series, a jamming pattern against none",
        description="Run N STIFF-FLOP modules in series (proximal first) under tip "
                    "displacement control, with the modules of a pattern jammed, beside the "
                    f"same arm with none jammed; {EXTENSION}.",
        epilog=_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--modules", type=int, default=3, metavar="N",
                   help=f"modules in series, 1 to {MAX_MODULES} (default 3)")
    p.add_argument("--jam", default="all", metavar="PATTERN",
                   help=f"{', '.join(PATTERN_NAMES)}, or module numbers such as 1,3 "
                        "(default: all)")
    p.add_argument("--patterns", action="store_true",
                   help="print a table of the patterns none, proximal, distal and all")
    p.add_argument("--reading", choices=READINGS, default=READINGS[0])
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                   help="change a setting in the unit listed below (repeatable)")
    p.add_argument("--option", dest="options", action="append", default=[],
                   metavar="NAME=VALUE", help="choose a reading (repeatable)")
    p.add_argument("--steps", default=None, metavar="N|auto",
                   help="time steps per cycle: 'auto' (the default) doubles them from 2000 "
                        "until the peak, break and loop energy settle to 0.2%%; or a number")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("--csv", default=None, metavar="FILE",
                   help="write the time series (tip, and each module) to FILE")


def _split(item: str) -> tuple[int | None, str, str]:
    name, sep, value = item.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise CliError(f"--set {item!r}: expected NAME=VALUE or I:NAME=VALUE")
    where, colon, key = name.strip().rpartition(":")
    if not colon:
        return None, key, value.strip()
    try:
        return int(where), key.strip(), value.strip()
    except ValueError:
        raise CliError(f"--set {item!r}: I in I:NAME must be a module number") from None


def _build(args: argparse.Namespace
           ) -> tuple[Arm, SinusoidProtocol, float, dict[int, float], bool]:
    """The arm (before its pattern), the protocol, the jammed tension, the modules' own
    tensions (by number, 1 = proximal) and whether auto steps."""
    n = args.modules
    if not 1 <= n <= MAX_MODULES:
        raise CliError(f"--modules: modules = {n}; an arm has 1 to {MAX_MODULES}")
    arm_opts: dict[str, str] = {}
    model_opts: dict[str, str] = {}
    for item in args.options:
        name, sep, value = item.partition("=")
        if not sep:
            raise CliError(f"--option {item!r}: expected NAME=VALUE")
        (arm_opts if name.strip() in ("jacobian", "kinematics") else model_opts)[
            name.strip()] = value.strip()
    try:
        options = ModelOptions.parse(options_for_reading(args.reading), **model_opts)
    except ValueError as e:
        raise CliError(f"--option: {e}") from None
    shared: dict[str, float] = {}
    own: list[dict[str, float]] = [{} for _ in range(n)]
    proto: dict[str, Any] = {}
    for item in args.sets:
        module, key, text = _split(item)
        if key not in _MODULE_SETTINGS and key not in PROTOCOL_SETTINGS:
            raise CliError(f"--set: unknown setting {key!r}; known: "
                           f"{', '.join((*_MODULE_SETTINGS, *PROTOCOL_SETTINGS))}")
        if module is not None and not 1 <= module <= n:
            raise CliError(f"--set {item}: module {module} is not one of 1 to {n}")
        if module is not None and key in PROTOCOL_SETTINGS:
            raise CliError(f"--set {item}: {key} is shared by the arm, not set per module")
        try:
            v = parse_number(key, text)
        except ValueError as e:
            raise CliError(f"--set: {e}") from None
        si = v if math.isinf(v) else v * quantity(key).scale
        if key in PROTOCOL_SETTINGS:
            proto[key] = int(v) if key == "cycles" and v == int(v) else si
        else:
            (shared if module is None else own[module - 1])[key] = si
    tension = shared.pop("f_t", 1.5)
    own_tension = {i + 1: values.pop("f_t") for i, values in enumerate(own) if "f_t" in values}
    try:
        mods = []
        for i in range(n):
            values = {**shared, **own[i]}
            mods.append(ArmModule(f_t=0.0, r_0=values.pop("r_0", 1.0),
                                  length=values.pop("l_s0", 0.035), overrides=values))
        arm = Arm(tuple(mods), options, **arm_opts)  # type: ignore[arg-type]
        auto = args.steps is None or parse_steps(args.steps) is None
        steps = 2000 if auto else int(args.steps)
        protocol = dataclasses.replace(default_protocol(arm, steps_per_cycle=steps), **proto)
    except ValueError as e:
        raise CliError(str(e)) from None
    return arm, protocol, tension, own_tension, auto


def _own_tensions(arm: Arm, jam: str, tension: float, own: dict[int, float],
                  protocol: SinusoidProtocol, auto: bool
                  ) -> tuple[ArmResult, ArmResult, Ratios]:
    """The pattern ``jam`` with the modules' own tensions (``tension`` for the others), and
    "none": the same runs :func:`compare_patterns` makes, at per-module tensions."""
    jammed = pattern_modules(jam, len(arm.modules))
    if not set(own) <= jammed:
        raise CliError(f"--set I:f_t: module(s) {sorted(set(own) - jammed)} not jammed "
                       f"(--jam {jam}); an unjammed module's wire is slack")
    try:
        pattern = dataclasses.replace(arm, modules=tuple(
            dataclasses.replace(m, f_t=own.get(i + 1, tension) if i + 1 in jammed else 0.0)
            for i, m in enumerate(arm.modules)))
        arms = [pattern, arm.with_pattern("none", 0.0)]
        r, none = (run_arm_auto(arms, protocol) if auto
                   else [run_arm(a, protocol) for a in arms])
    except ValueError as e:
        raise CliError(str(e)) from None
    return r, none, Ratios.of(r.metrics, none.metrics)


def module_rows_json(arm: Arm, r: ArmResult) -> list[dict[str, Any]]:
    """Per module of ``r`` (1 = proximal): its tension, size, slip and energies (``--json``)."""
    return [{"module": i + 1, "f_t_N": m.f_t_N, "length_m": arm.modules[i].length,
             "r_0_m": None if math.isinf(arm.modules[i].r_0) else arm.modules[i].r_0,
             "slipped": m.slipped, "self_locking": m.self_locking,
             "friction_energy_J": m.friction_energy_J, "damping_energy_J": m.damping_energy_J,
             "peak_angle_rad": float(m.angle[abs(m.angle).argmax()])}
            for i, m in enumerate(r.modules)]


def _csv(r: ArmResult, none: ArmResult) -> bytes:
    header = ["t_s", "displacement_m", "force_N"]
    cols: list[Any] = [r.t.tolist(), r.displacement.tolist(), r.force.tolist()]
    for i, m in enumerate(r.modules):
        header += [f"theta_{i + 1}_rad", f"scale_torque_{i + 1}_Nm", f"state_{i + 1}"]
        cols += [m.angle.tolist(), m.scale_torque.tolist(),
                 [_STATE_NAMES[int(v)] for v in m.state]]
    header.append("none_force_N")
    cols.append(none.force.tolist())
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in zip(*cols, strict=True):
        w.writerow([repr(v) if isinstance(v, float) else v for v in row])
    return buf.getvalue().encode()


def _steps_text(r: ArmResult) -> str:
    res = r.resolution
    text = f"{res.steps_per_cycle} steps per cycle"
    if res.auto:
        text += (f" (auto: metrics settled to {res.change:.2g})" if res.converged
                 else " (auto: not settled)")
    return text


def _head(args: argparse.Namespace, arm: Arm, none: ArmResult) -> str:
    return (f"arm of {len(arm.modules)} modules, {EXTENSION}\n({args.reading} reading, "
            f"jacobian {arm.jacobian.value}, kinematics {arm.kinematics.value}; "
            f"{_steps_text(none)})")


def _run(args: argparse.Namespace) -> int:
    arm, protocol, tension, own, auto = _build(args)
    if own and args.patterns:
        raise CliError("--set I:f_t: --patterns compares the patterns at one tension (--set "
                       "f_t=...)")
    if own:
        r, none, ratios = _own_tensions(arm, args.jam, tension, own, protocol, auto)
    else:
        patterns = PATTERN_NAMES if args.patterns else [args.jam]
        try:
            cmp = compare_patterns(arm, patterns, tension=tension, protocol=protocol,
                                   auto_steps=auto)
        except ValueError as e:
            raise CliError(str(e)) from None
        if args.patterns:
            return _print_patterns(_head(args, arm, cmp.results["none"]), cmp.results,
                                   cmp.ratios, args.json)
        name = next(k for k in cmp.patterns if k != "none") if len(cmp.patterns) > 1 else "none"
        r, none, ratios = cmp.results[name], cmp.results["none"], cmp.ratios[name]
    head = _head(args, arm, none)
    if args.csv is not None:
        write_output("--csv", args.csv, _csv(r, none))
    if args.json:
        doc = {"model": "arm", "extension": EXTENSION, "reading": args.reading,
               "jacobian": arm.jacobian.value, "kinematics": arm.kinematics.value,
               "jammed": list(r.jammed), "tension_N": tension,
               "pattern": r.metrics.as_json(), "none": none.metrics.as_json(),
               "ratios": ratios.as_json(), "tip_stiffness_N_per_m": r.tip_stiffness_N_per_m,
               "end_force_over_peak": r.end_drift,
               "modules": module_rows_json(arm, r), "resolution": r.resolution.as_json()}
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0
    rows = []
    for key, label, unit, scale, ratio_key in METRIC_ROWS:
        vals = [getattr(run.metrics, key) for run in (r, none)]
        shown = [v if v is None or isinstance(v, bool) else v * scale for v in vals]
        ratio = getattr(ratios, ratio_key) if ratio_key else None
        rows.append((f"{label} [{unit}]" if unit else label,
                     *[format_value(v) for v in shown], format_value(ratio) if ratio_key else ""))
    jam = ",".join(map(str, r.jammed)) or "none"
    print(head)
    print(text_table(("", f"jammed {jam}", "none", "ratio"), rows))
    print(f"small-deflection tip stiffness: {r.tip_stiffness_N_per_m:.4g} N/m (jammed), "
          f"{none.tip_stiffness_N_per_m:.4g} N/m (none)")
    drifts = (len(arm.modules) > 1 and arm.jacobian is ArmJacobian.CONFIGURATION
              and arm.kinematics is ArmKinematics.CHORD)
    cause = ("the drift of the non-integrable Jacobian, about 1e-5 per cycle, and backward "
             "Euler's damping lag" if drifts else "backward Euler's damping lag, O(dt)")
    print(f"end force / peak: {r.end_drift:.2g} (jammed), {none.end_drift:.2g} (none): "
          f"{cause} (docs/model.md)")
    mod_rows = [(f"module {m['module']}", format_value(m["f_t_N"]), format_value(m["slipped"]),
                 format_value(m["friction_energy_J"] * 1e3), format_value(
                     m["damping_energy_J"] * 1e3)) for m in module_rows_json(arm, r)]
    print(text_table(("", "f_t [N]", "slipped", "friction [mJ]", "damping [mJ]"), mod_rows))
    if args.csv is not None:
        print(f"time series written to {args.csv}")
    return 0


def _print_patterns(head: str, results: Mapping[str, ArmResult], ratios: Mapping[str, Ratios],
                    as_json: bool) -> int:
    if as_json:
        doc = {"model": "arm", "extension": EXTENSION,
               "patterns": {k: {"jammed": list(r.jammed), "metrics": r.metrics.as_json(),
                                "ratios": ratios[k].as_json(),
                                "slipped": [i + 1 for i, m in enumerate(r.modules)
                                            if m.slipped]}
                            for k, r in results.items()}}
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0
    rows = []
    for k, r in results.items():
        m, q = r.metrics, ratios[k]
        slipped = ",".join(str(i + 1) for i, mm in enumerate(r.modules) if mm.slipped) or "-"
        rows.append((k, ",".join(map(str, r.jammed)) or "-",
                     format_value(m.peak_force_N * 1e3), format_value(q.peak_force),
                     format_value(m.elastic_stiffness_N_per_m), format_value(q.elastic_stiffness),
                     format_value(m.loop_energy_J * 1e3), slipped))
    print(head)
    print(text_table(("pattern", "jammed", "peak [mN]", "x none", "elastic [N/m]", "x none",
                      "loop [mJ]", "slipped"), rows))
    return 0


COMMANDS: dict[str, Command] = {"arm": (_add, _run)}
