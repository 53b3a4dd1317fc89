"""Model commands: presets, simulate, compare, validate, export-mesh."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING, Any

from ..fileio import comparison_csv
from ..paramfile import dumps as dump_parameter_file
from ..presets import PRESET_NAMES, list_presets
from ..scenario import Scenario
from ._common import (
    CliError,
    Command,
    add_scenario_arguments,
    format_value,
    output_path,
    read_parameter_file,
    scenario_from_args,
    settable_help,
    text_table,
    write_output,
)

if TYPE_CHECKING:
    from ..results import Comparison

__all__ = ["COMMANDS", "simulate_json"]

# Each command imports the model (numba), the meshes (trimesh) or the claims when it is chosen
# or runs (the command line loads one command's arguments), so `scalejam presets` starts in a
# fraction of a second.


def _add_presets(sub: Any) -> None:
    sub.add_parser("presets",
                   description="List the presets, each with the source it comes from.")


def _run_presets(args: argparse.Namespace) -> int:
    for p in list_presets():
        print(f"{p.name}\n  {p.description}\n  source: {p.source}")
    return 0


def _add_simulate(sub: Any) -> None:
    sim = sub.add_parser(
        "simulate",
        description="Run a preset (or a parameter file) at its jammed and unjammed wire "
                    "tension and report the metrics (peak, break, stiffnesses, loop energy) "
                    "and their ratios.",
        epilog=settable_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    add_scenario_arguments(sim)
    sim.add_argument("--save-params", default=None, metavar="FILE",
                     help="write the parameters actually run to FILE (JSON, atomically)")
    sim.add_argument("--json", action="store_true", help="print the metrics as JSON")
    sim.add_argument("--csv", default=None, metavar="FILE",
                     help="write the time series of both runs to FILE")


def run_scenario(scenario: Scenario) -> Comparison:
    try:
        return scenario.run()
    except ValueError as e:
        raise CliError(str(e)) from None


def simulate_json(scenario: Scenario, cmp: Comparison) -> dict[str, Any]:
    """The document ``scalejam simulate --json`` prints."""
    from ..results import comparison_json  # noqa: PLC0415

    return {"preset": scenario.preset, "reading": scenario.reading, **comparison_json(cmp)}


def _table(scenario: Scenario, cmp: Comparison) -> str:
    from ..results import metric_rows  # noqa: PLC0415

    rows = []
    for r in metric_rows(cmp):
        label = f"{r.label} [{r.unit}]" if r.unit else r.label
        spec = ".3g" if r.key == "end_force_N" else ".4g"
        rows.append((label, format_value(r.jammed, spec), format_value(r.unjammed, spec),
                     format_value(r.ratio) if r.ratio_key else ""))
    res = cmp.resolution
    steps = (f"{res.steps_per_cycle} steps per cycle"
             + (f" (auto: metrics settled to {res.change:.2g})" if res.auto and res.converged
                else " (auto: not settled)" if res.auto else ""))
    head = (f"{scenario.preset} ({scenario.reading} reading, {cmp.jammed.load_case}; "
            f"{steps})")
    lines = [head, text_table(("", "jammed", "unjammed", "ratio"), rows)]
    lines += [f"warning: {w}" for w in cmp.warnings]
    return "\n".join(lines)


def _run_simulate(args: argparse.Namespace) -> int:
    scenario, pins = scenario_from_args(args)
    cmp = run_scenario(scenario)
    if args.csv is not None:
        write_output("--csv", args.csv, comparison_csv(cmp))
    if args.save_params is not None:
        write_output("--save-params", args.save_params, dump_parameter_file(scenario, pins))
    if args.json:
        print(json.dumps(simulate_json(scenario, cmp), indent=2, allow_nan=False))
    else:
        print(_table(scenario, cmp))
        if args.csv is not None:
            print(f"time series written to {args.csv}")
    return 0


def _add_compare(sub: Any) -> None:
    p = sub.add_parser(
        "compare",
        description="Run each parameter file (JSON, as the explorer's Export or "
                    "`simulate --save-params` writes) and print their metrics side by side, "
                    "with each design's ratio to the first (A).")
    p.add_argument("files", nargs="+", metavar="FILE", help="two or more parameter files")
    p.add_argument("--json", action="store_true", help="print the comparison as JSON")


def _run_compare(args: argparse.Namespace) -> int:
    from ..results import flat_metrics, metric_rows  # noqa: PLC0415

    if len(args.files) < 2:
        raise CliError("compare needs at least two parameter files")
    names = [chr(ord("A") + i) if i < 26 else f"#{i + 1}" for i in range(len(args.files))]
    runs: list[tuple[str, str, Scenario, Comparison]] = []
    for name, path in zip(names, args.files, strict=True):
        scenario = read_parameter_file("compare", path).scenario
        runs.append((name, path, scenario, run_scenario(scenario)))
    flat = [flat_metrics(c) for *_, c in runs]
    if args.json:
        doc = {"designs": [{"name": n, "file": f, **simulate_json(s, c)}
                           for n, f, s, c in runs],
               "vs_first": {n: {k: _over(fl.get(k), flat[0].get(k)) for k in fl}
                            for (n, *_), fl in zip(runs, flat, strict=True)}}
        print(json.dumps(doc, indent=2, allow_nan=False))
        return 0
    header = ["", *[f"{n}" for n, *_ in runs], *[f"{n}/A" for n, *_ in runs[1:]]]
    rows = []
    tables = [metric_rows(c) for *_, c in runs]
    for tag in ("jammed", "unjammed"):
        for i, r in enumerate(tables[0]):
            label = f"{tag} {r.label}" + (f" [{r.unit}]" if r.unit else "")
            vals = [getattr(t[i], tag) for t in tables]
            rows.append([label, *[format_value(v) for v in vals],
                         *[format_value(_over(v, vals[0])) for v in vals[1:]]])
    for key in ("peak_force", "elastic_stiffness", "plastic_stiffness", "secant_stiffness"):
        vals = [fl[f"ratio_{key}"] for fl in flat]
        rows.append([f"jammed/unjammed {key.replace('_', ' ')}", *[format_value(v) for v in vals],
                     *[format_value(_over(v, vals[0])) for v in vals[1:]]])
    lines = [f"{n}: {f} ({s.preset}, {s.reading})" for n, f, s, _ in runs]
    print("\n".join(lines) + "\n\n" + text_table(header, rows))
    return 0


def _over(a: Any, b: Any) -> float | None:
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None or b == 0:
        return None
    return float(a) / float(b)


def _add_export(sub: Any) -> None:
    from ..geometry import MeshSettings  # noqa: PLC0415  (trimesh)
    from ..geometry.export import FORMATS, PARTS  # noqa: PLC0415

    exp = sub.add_parser(
        "export-mesh",
        description="Export a mesh of a design's geometry: a preset's, changed with --set, or "
                    "a parameter file's (--params). STL and OBJ are in millimetres (what "
                    "slicers assume), GLB in metres. The scale is in its own frame; the other "
                    "parts are posed at rest or at the jammed run's peak force.",
        epilog=settable_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    exp.add_argument("--part", choices=PARTS, default="scale", help="default: scale")
    exp.add_argument("--preset", choices=PRESET_NAMES, default=None, metavar="PRESET",
                     help=f"one of: {', '.join(PRESET_NAMES)} (default: tension, or the "
                          "--params file's)")
    add_scenario_arguments(exp, preset=False)
    exp.add_argument("--state", choices=("rest", "peak"), default="rest",
                     help="pose of the spring, module and assembly (default: rest)")
    exp.add_argument("--teeth", type=int, default=MeshSettings.teeth,
                     help=f"teeth per scale face (default {MeshSettings.teeth})")
    exp.add_argument("--format", choices=FORMATS, default=None,
                     help="stl, glb or obj (default: from the --out suffix)")
    exp.add_argument("--out", required=True, metavar="FILE", help="file to write")


def _run_export(args: argparse.Namespace) -> int:
    import numpy as np  # noqa: PLC0415

    from ..geometry import (  # noqa: PLC0415  (trimesh)
        MeshSettings,
        build_geometry,
        export_part,
        pose_at,
        pose_from_result,
    )
    from ..geometry.export import FORMATS  # noqa: PLC0415

    if args.preset is None and args.params is None:
        args.preset = "tension"
    scenario, _ = scenario_from_args(args)
    out = output_path("--out", args.out)
    fmt = args.format or out.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise CliError(f"--out {args.out}: give --format ({', '.join(FORMATS)}) or a file "
                       "ending in one of them")
    try:
        geom = build_geometry(scenario.design, MeshSettings(teeth=args.teeth))
        pose = pose_at(geom)
        if args.state == "peak":
            res = scenario.run().jammed
            pose = pose_from_result(geom, res, int(np.argmax(np.abs(res.force))))
        path = export_part(geom, args.part, out, fmt, pose)
    except ValueError as e:
        raise CliError(str(e)) from None
    print(f"wrote {args.part} ({scenario.preset}, {args.state}) to {path}")
    return 0


def _add_validate(sub: Any) -> None:
    val = sub.add_parser(
        "validate",
        description="Print each quantitative claim of the paper beside the model's figure for "
                    "the same case, with a verdict: reproduced, partly, not, or n/a (an input "
                    "of the model, not a prediction).")
    val.add_argument("--steps", type=int, default=2000, metavar="N",
                     help="time steps per cycle (default 2000)")


def _run_validate(args: argparse.Namespace) -> int:
    from ..scenario import quantity  # noqa: PLC0415
    from ..validate import summary_counts, validate_claims  # noqa: PLC0415

    try:  # the range of steps, then anything the runs refuse: one line, exit 2 (as simulate)
        quantity("steps_per_cycle").check("steps", args.steps)
        claims = validate_claims(steps_per_cycle=args.steps)
    except ValueError as e:
        raise CliError(f"--steps {args.steps}: {e}") from None
    print("The paper's claims against the model, as-published reading "
          "(verdicts: reproduced / partly / not / n/a)\n")
    for c in claims:
        print(f"{c.number}. {c.claim} [{c.source}]")
        print(f"   paper: {c.paper}")
        print(f"   model: {c.model}")
        print(f"   verdict: {c.verdict.upper()} - {c.note}\n")
    print(summary_counts(claims))
    return 0


COMMANDS: dict[str, Command] = {
    "presets": (_add_presets, _run_presets),
    "simulate": (_add_simulate, _run_simulate),
    "compare": (_add_compare, _run_compare),
    "validate": (_add_validate, _run_validate),
    "export-mesh": (_add_export, _run_export),
}
