"""The ``scalejam`` command line: one module per group of commands.

Bad input exits with status 2 and one line on stderr naming the parameter, its value and the
valid range. Commands register as ``COMMANDS`` in their module (``name -> (add, run)``) and by
name in :data:`CORE_COMMANDS` (``name -> (module, one-line help)``); the app adds ``serve`` and
``report`` the same way through ``main(extra=...)``.

**Only the command that runs is imported.** ``scalejam --help`` lists every command from the
table alone, and ``scalejam presets`` imports the model commands' module, not the model: the
compiled kernel (numba), the meshes (trimesh) and the explorer (viser) load when a command
needs them. Before a command that runs the model, a cold kernel cache is compiled with a
message (:mod:`scalejam_core.warmup`), not in silence.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

from .. import __version__
from ._common import (
    CliError,
    Command,
    add_scenario_arguments,
    read_parameter_file,
    scenario_from_args,
    write_output,
)

__all__ = ["CORE_COMMANDS", "CliError", "Command", "LazyCommand", "add_scenario_arguments",
           "build_parser", "main", "read_parameter_file", "scenario_from_args", "write_output"]

# (the module whose COMMANDS holds it, the one line `scalejam --help` shows)
LazyCommand = tuple[str, str]

_MODEL, _FIT, _STUDY = "scalejam_core.cli.model", "scalejam_core.cli.fit", "scalejam_core.cli.study"
CORE_COMMANDS: dict[str, LazyCommand] = {
    "presets": (_MODEL, "list the presets and their sources"),
    "simulate": (_MODEL, "run one preset, jammed and unjammed"),
    "compare": (_MODEL, "compare saved designs side by side (the explorer's pins)"),
    "validate": (_MODEL, "the paper's claims beside the model's figures"),
    "export-mesh": (_MODEL, "write a part's mesh (one scale is ready to print)"),
    "arm": ("scalejam_core.cli.arm", "an arm of modules in series, each jammed or not"),
    "fit": (_FIT, "fit parameters to measured force-displacement cycles"),
    "sweep": (_STUDY, "run a grid and/or sample of designs into a netCDF file or zarr store"),
    "sensitivity": (_STUDY, "Sobol or Morris indices of one metric (SALib)"),
    "plot": (_STUDY, "heat map or line plot of a sweep's metric (offline HTML)"),
}


# core commands that never run the model; the others compile its kernel first on a cold cache,
# saying so (the app's commands do it themselves, after checking their arguments)
_NO_KERNEL = frozenset({"presets", "plot"})


def load_command(table: Mapping[str, LazyCommand], name: str) -> Command:
    """Import the module of command ``name`` and return its (add, run)."""
    commands: dict[str, Command] = importlib.import_module(table[name][0]).COMMANDS
    return commands[name]


class _Subparsers:
    """The subparsers action, handing each command the one-line help of its table entry."""

    def __init__(self, sub: Any, help_text: str) -> None:
        self._sub, self._help = sub, help_text

    def add_parser(self, name: str, **kw: Any) -> argparse.ArgumentParser:
        kw["help"] = self._help
        parser: argparse.ArgumentParser = self._sub.add_parser(name, **kw)
        return parser


def _chosen(argv: Sequence[str]) -> str | None:
    """The command named on the command line (its first word not starting with -)."""
    return next((a for a in argv if not a.startswith("-")), None)


def build_parser(table: Mapping[str, LazyCommand], chosen: str | None = None
                 ) -> argparse.ArgumentParser:
    """The parser of ``table``'s commands: all of them by name and help, and ``chosen`` (if
    it is one) with its arguments, importing its module alone."""
    parser = argparse.ArgumentParser(
        prog="scalejam",
        description="Scale-jamming model of a STIFF-FLOP module's scaled helical sheath: "
                    "jammed against unjammed force-displacement cycles.",
    )
    parser.add_argument("--version", action="version", version=f"scalejam {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, (_, help_text) in table.items():
        if name == chosen:
            load_command(table, name)[0](_Subparsers(sub, help_text))
        else:
            sub.add_parser(name, help=help_text, add_help=False)
    return parser


def main(argv: Sequence[str] | None = None,
         extra: Mapping[str, LazyCommand] | None = None) -> int:
    """Run ``scalejam ARGV``; ``extra`` adds commands from outside the core (the app's)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    table = {**CORE_COMMANDS, **(extra or {})}
    chosen = _chosen(argv)
    args = build_parser(table, chosen if chosen in table else None).parse_args(argv)
    previous = warnings.formatwarning
    warnings.formatwarning = _one_line
    try:
        run = load_command(table, args.command)[1]
        if args.command in CORE_COMMANDS and args.command not in _NO_KERNEL:
            from ..warmup import announce_and_compile  # noqa: PLC0415  (numba)

            announce_and_compile(sys.stderr)
        return run(args)
    except CliError as e:
        print(f"scalejam: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("scalejam: interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.formatwarning = previous


def _one_line(message: Warning | str, category: type[Warning], filename: str, lineno: int,
              line: str | None = None) -> str:
    """``warnings.formatwarning`` for the command line: a warning as the CLI's own line
    (``scalejam: warning: ...``), not Python's ``file:line: Category: ...`` with a source
    line (an angle that looks like radians). Only the text changes: where warnings go (and
    whether a test records them) stays Python's."""
    del category, filename, lineno, line  # where in the library it was raised: not for users
    return f"scalejam: warning: {message}\n"


if __name__ == "__main__":
    sys.exit(main())
