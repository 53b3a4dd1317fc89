"""Study commands: sweep, sensitivity, plot (design studies over many designs)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ._common import CliError, Command, output_path, write_output

__all__ = ["COMMANDS"]

_SPEC_HELP = ("sweep file (JSON, or TOML by its .toml suffix) in the units --set uses: "
              '{"preset": "tension", "grid": {"f_t": [0, 20, 21]}, "sample": {"method": '
              '"sobol", "n": 1024, "seed": 0, "ranges": {"mu_s": [0.02, 0.1]}}, '
              '"steps": 2000}')


def _chunk(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None


def _add_engine(p: argparse.ArgumentParser) -> None:
    from ..studies.sweep import CHUNK_RANGE, DEFAULT_CHUNK  # noqa: PLC0415

    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the chunks on a Dask cluster, e.g. tcp://127.0.0.1:8786 (needs "
                        "pip install 'scalejam[cluster]'); default: in this process")
    p.add_argument("--chunk", type=_chunk, default=DEFAULT_CHUNK, metavar="N",
                   help=f"designs per chunk (default {DEFAULT_CHUNK:,}; valid "
                        f"{CHUNK_RANGE[0]:,}-{CHUNK_RANGE[1]:,})")
    p.add_argument("--no-progress", "--quiet", dest="no_progress", action="store_true",
                   help="no progress bar on stderr (--quiet: the same, as fit spells it)")


def _spec(path: str) -> Any:
    from ..studies.spec import load_spec  # noqa: PLC0415

    try:
        return load_spec(path)
    except ValueError as e:
        raise CliError(f"{path}: {e}") from None


def _executor(args: argparse.Namespace) -> Any:
    from ..studies.sweep import DaskExecutor  # noqa: PLC0415

    if args.scheduler is None:
        return None
    try:
        return DaskExecutor(args.scheduler)
    except ValueError as e:
        raise CliError(f"--scheduler {args.scheduler}: {e}") from None


def _add_sweep(sub: Any) -> None:
    p = sub.add_parser(
        "sweep",
        description="Run every design of a sweep file (grid x sample, jammed and unjammed) in "
                    "chunks, in this process or on a Dask cluster, streaming the metrics into "
                    "a netCDF file or a zarr store (one dimension per grid parameter, plus "
                    "'sample'). An interrupted sweep is finished with --resume.")
    p.add_argument("spec", metavar="SPEC", help=_SPEC_HELP)
    p.add_argument("--out", required=True, metavar="RESULT.nc|RESULT.zarr",
                   help="netCDF file to write (or a zarr store: pip install 'scalejam[zarr]')")
    p.add_argument("--resume", action="store_true",
                   help="finish the unfinished sweep at --out (skip the chunks already written)")
    _add_engine(p)


def _run_sweep(args: argparse.Namespace) -> int:
    from ..studies.sweep import run_sweep  # noqa: PLC0415

    spec = _spec(args.spec)
    executor = _executor(args)
    try:
        summary = run_sweep(spec, args.out, executor=executor, chunk=args.chunk,
                            resume=args.resume,
                            progress=None if args.no_progress else sys.stderr)
    except ValueError as e:
        raise CliError(f"{e}") from None
    finally:
        if executor is not None:
            executor.close()
    print(summary.text())
    return 0


def _add_sensitivity(sub: Any) -> None:
    from ..studies.sensitivity import METHODS  # noqa: PLC0415

    p = sub.add_parser(
        "sensitivity",
        description="Global sensitivity of a metric to the settings in the sweep file's "
                    "sample.ranges: SALib draws the points (sample.n is its N, sample.seed "
                    "seeds it), the sweep engine runs them, and the first-order and total "
                    "indices (Sobol) or mu*, sigma (Morris) are printed with confidence "
                    "intervals and written, with every design's metrics, to a netCDF file. "
                    "Needs pip install 'scalejam[study]'.")
    p.add_argument("spec", metavar="SPEC", help=_SPEC_HELP)
    p.add_argument("--metric", required=True, metavar="NAME",
                   help="a sweep variable, e.g. ratio_elastic_stiffness, jammed_peak_force_N")
    p.add_argument("--method", choices=METHODS, default="sobol", help="default: sobol")
    p.add_argument("--out", default=None, metavar="RESULT.nc",
                   help="netCDF file to write (default: SPEC's name with .sensitivity.nc)")
    _add_engine(p)


def _run_sensitivity(args: argparse.Namespace) -> int:
    from ..studies.sensitivity import run_sensitivity  # noqa: PLC0415

    spec = _spec(args.spec)
    out = args.out or str(Path(args.spec).with_suffix(".sensitivity.nc"))
    output_path("--out", out)
    executor = _executor(args)
    try:
        res = run_sensitivity(spec, args.metric, args.method, executor=executor,
                              chunk=args.chunk)
    except ValueError as e:
        raise CliError(str(e)) from None
    finally:
        if executor is not None:
            executor.close()
    write_output("--out", out, res.dataset.to_netcdf(engine="scipy"))
    print(res.table())
    print(f"indices and the {res.n_designs:,} designs' metrics written to {out}")
    return 0


def _add_plot(sub: Any) -> None:
    from ..studies.plots import REDUCTIONS  # noqa: PLC0415

    p = sub.add_parser(
        "plot",
        description="Plot a metric of a sweep (or sensitivity) result: a heat map over --x "
                    "and --y, or a line over --x alone; other dimensions are reduced (--reduce)"
                    " or pinned (--at NAME=VALUE). The HTML embeds plotly.js: it opens "
                    "offline.")
    p.add_argument("result", metavar="RESULT.nc")
    p.add_argument("--metric", required=True, metavar="NAME", help="e.g. ratio_peak_force")
    p.add_argument("--x", required=True, metavar="NAME", help="dimension along x")
    p.add_argument("--y", default=None, metavar="NAME", help="dimension along y (heat map)")
    p.add_argument("--reduce", choices=REDUCTIONS, default="mean",
                   help="how dimensions not plotted are reduced (default: mean, NaN skipped)")
    p.add_argument("--at", action="append", default=[], metavar="NAME=VALUE",
                   help="pin a dimension at the nearest value instead (repeatable)")
    p.add_argument("--out", required=True, metavar="FILE.html")


def _run_plot(args: argparse.Namespace) -> int:
    import xarray as xr  # noqa: PLC0415

    from ..studies.plots import study_figure  # noqa: PLC0415

    at = {}
    for item in args.at:
        name, sep, value = item.partition("=")
        try:
            at[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise CliError(f"--at {item!r}: expected NAME=VALUE with a number")
    path = Path(args.result)
    zarr_store = path.suffix.lower() == ".zarr"
    if not (path.is_dir() if zarr_store else path.is_file()):
        raise CliError(f"{args.result}: no such file")
    try:
        ds = xr.open_dataset(path, engine="zarr" if zarr_store else "scipy")
    except (OSError, ValueError, TypeError, ImportError) as e:
        raise CliError(f"{args.result}: not a result that scalejam wrote ({e})") from None
    with ds:
        try:
            fig = study_figure(ds, args.metric, args.x, args.y, reduce=args.reduce, at=at)
        except ValueError as e:
            raise CliError(str(e)) from None
    html = fig.to_html(include_plotlyjs=True, full_html=True)
    out = write_output("--out", args.out, html.encode())
    print(f"wrote {'heat map' if args.y else 'plot'} of {args.metric} to {out}")
    return 0


COMMANDS: dict[str, Command] = {
    "sweep": (_add_sweep, _run_sweep),
    "sensitivity": (_add_sensitivity, _run_sensitivity),
    "plot": (_add_plot, _run_plot),
}
