"""``scalejam report``: the one-file design review, from the command line.

Light on purpose: the review's builder (viser, plotly) is imported only when it runs, so the
other commands start fast.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any

from scalejam_core.cli import (
    CliError,
    Command,
    add_scenario_arguments,
    read_parameter_file,
    scenario_from_args,
    write_output,
)
from scalejam_core.paramfile import MAX_PINS, Pin
from scalejam_core.warmup import announce_and_compile

from . import require_explorer

__all__ = ["COMMANDS"]


def _add_report(sub: Any) -> None:
    p = sub.add_parser(
        "report", help="write a one-file design review (HTML, opens offline)",
        description="Write one self-contained HTML file: the jammed and unjammed assemblies "
                    "animated over the cycle, the interactive plots with every pin overlaid, "
                    "the metrics beside the paper's figures, every parameter with its source, "
                    "and a provenance stamp. It opens from disk with no server or network.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="example:\n  scalejam report bending-bent --set f_t=3 --pin a.json --out "
               "review.html")
    add_scenario_arguments(p)
    p.add_argument("--pin", action="append", default=[], metavar="FILE",
                   help=f"a parameter file to overlay as a pin (repeatable, up to {MAX_PINS})")
    p.add_argument("--explore", action="append", default=[], metavar="NAME=START:STOP:COUNT",
                   help="sliders in the file over a parameter (in --set units; once or twice): "
                        "every grid state is precomputed")
    p.add_argument("--out", required=True, metavar="FILE", help="the HTML file to write")


def _run_report(args: argparse.Namespace) -> int:
    require_explorer("scalejam report")
    from .explore import parse_axis  # noqa: PLC0415
    from .report import Review, build_review  # noqa: PLC0415  (viser and plotly only here)

    scenario, file_pins = scenario_from_args(args)
    try:
        axes = tuple(parse_axis(spec) for spec in args.explore)
    except ValueError as e:
        raise CliError(str(e)) from None
    pins = list(file_pins)
    for path in args.pin:
        if len(pins) >= MAX_PINS:
            raise CliError(f"--pin {path}: at most {MAX_PINS} pins (A-D)")
        pins.append(Pin("ABCD"[len(pins)], read_parameter_file("--pin", path).scenario))
    announce_and_compile(sys.stderr)
    print(f"report: running the design{f' and {len(pins)} pin(s)' if pins else ''} ...",
          file=sys.stderr, flush=True)
    try:
        cmp = scenario.run()
        ran = tuple((p, p.scenario.run()) for p in pins)
    except ValueError as e:
        raise CliError(str(e)) from None
    pin_args = [a for path in args.pin for a in ("--pin", path)]
    command = ("scalejam report " + shlex.join([*scenario.cli_args(), *pin_args])
               + f" --out {shlex.quote(args.out)}")
    explore_args = [a for spec in args.explore for a in ("--explore", spec)]
    command = command.replace(" --out ", " " + shlex.join(explore_args) + " --out ", 1) \
        if explore_args else command
    print("report: building the review (the 3D frames and the plots"
          + (f", {len(axes)} explored setting(s)" if axes else "") + ") ...", file=sys.stderr,
          flush=True)
    try:
        text = build_review(Review(scenario, cmp, ran, command=command, explore=axes))
    except ValueError as e:
        raise CliError(str(e)) from None
    path = write_output("--out", args.out, text.encode())
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


COMMANDS: dict[str, Command] = {"report": (_add_report, _run_report)}
