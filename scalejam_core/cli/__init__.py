"""The ``scalejam`` command line: one module per group of commands.

Bad input exits with status 2 and one line on stderr naming the parameter, its value and the
valid range. Commands register as ``COMMANDS`` in their module (``name -> (add, run)``); the
app adds ``serve`` and ``report`` through ``main(extra=...)``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ._common import (
    CliError,
    Command,
    add_scenario_arguments,
    read_parameter_file,
    scenario_from_args,
    write_output,
)
from .fit import COMMANDS as FIT_COMMANDS
from .model import COMMANDS as MODEL_COMMANDS
from .study import COMMANDS as STUDY_COMMANDS

__all__ = ["CliError", "Command", "add_scenario_arguments", "build_parser", "core_commands",
           "main", "read_parameter_file", "scenario_from_args", "write_output"]


def core_commands() -> dict[str, Command]:
    """The model library's commands, in the order ``--help`` lists them."""
    return {**MODEL_COMMANDS, **FIT_COMMANDS, **STUDY_COMMANDS}


def build_parser(extra: dict[str, Command] | None = None) -> argparse.ArgumentParser:
    """The parser; ``extra`` adds commands from outside the core (the app's ``serve``)."""
    parser = argparse.ArgumentParser(
        prog="scalejam",
        description="Scale-jamming model of a STIFF-FLOP module's scaled helical sheath: "
                    "jammed against unjammed force-displacement cycles.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for add, _ in {**core_commands(), **(extra or {})}.values():
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None, extra: dict[str, Command] | None = None) -> int:
    commands = {**core_commands(), **(extra or {})}
    parser = build_parser(extra)
    args = parser.parse_args(argv)
    try:
        return commands[args.command][1](args)
    except CliError as e:
        print(f"scalejam: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("scalejam: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
