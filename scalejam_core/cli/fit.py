"""``scalejam fit``: fit free parameters to a measured force-displacement file."""

from __future__ import annotations

import argparse
import json
import sys
from typing import IO, Any

from ..fit import DEFAULT_BOOTSTRAP, DEFAULT_STARTS, FitResult, IntervalMethod, Loss, fit
from ..measurements import MAX_MEASUREMENT_BYTES, MIN_CURVE_ROWS, read_measurements
from ..paramfile import dumps as dump_parameter_file
from ._common import (
    CliError,
    Command,
    add_scenario_arguments,
    format_value,
    scenario_from_args,
    settable_help,
    text_table,
    write_output,
)

__all__ = ["COMMANDS", "Progress", "fit_figure", "fit_table"]

_FILE_HELP = f"""measurement file (CSV, at most {MAX_MEASUREMENT_BYTES // 2**20} MiB):
  a header row, then one row per sample; lines starting with # are comments.
  displacement_m or displacement_mm   required (extension in tension, tip travel in bending)
  force_N or force_mN                 required
  t_s                                 optional; else evenly spaced over cycles x period
  wire_tension_N                      optional, per row; each tension is its own curve
  curve                               optional label; each label is its own curve
  every curve needs at least {MIN_CURVE_ROWS} rows; time must increase within a curve.
  Units may be in brackets (position [mm], force [mN]; position is displacement, time is t);
  a header with semicolons and no commas makes a ;-separated file with decimal commas;
  --columns names the file's columns instead; a `scalejam simulate --csv` file is read as
  its jammed run (jammed_force_N, at the scenario's jammed tension).

"""


def _add_fit(sub: Any) -> None:
    p = sub.add_parser(
        "fit", help="fit parameters to measured force-displacement cycles",
        description="Fit the free parameters of a preset (or a parameter file) to measured "
                    "force-displacement cycles by bounded least squares, driven by the measured "
                    "displacement history, and report each value with its standard error, 95% "
                    "interval and the correlations, then the fit quality per curve.",
        epilog=_FILE_HELP + settable_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("data", metavar="DATA.csv", help="the measurement file (see below)")
    add_scenario_arguments(p)
    for action in p._actions:  # the model runs on the measured samples: no --steps
        if "--steps" in action.option_strings:
            action.help = argparse.SUPPRESS
    p.add_argument("--columns", default=None, metavar="BASE=COLUMN,...",
                   help="which of the file's columns hold what, e.g. "
                        "position=displacement_mm,force=force_N (others are ignored)")
    p.add_argument("--free", required=True, metavar="NAME,NAME",
                   help="the parameters to fit, comma-separated (any --set name), e.g. "
                        "mu_s,mu_c")
    p.add_argument("--bound", dest="bounds", action="append", default=[], metavar="NAME=LO:HI",
                   help="search NAME within [LO, HI] (--set units) instead of the range from "
                        "its metadata (repeatable)")
    p.add_argument("--loss", choices=[m.value for m in Loss], default=Loss.LINEAR.value,
                   help="linear (least squares, the default) or a robust loss against outliers")
    p.add_argument("--f-scale", type=float, default=None, metavar="N",
                   help="residual [N] beyond which a robust loss damps (default 1%% of the "
                        "largest measured force)")
    p.add_argument("--starts", type=int, default=DEFAULT_STARTS, metavar="K",
                   help=f"starts: the scenario's values plus K-1 Sobol points (default "
                        f"{DEFAULT_STARTS})")
    p.add_argument("--seed", type=int, default=0, help="seed of the Sobol starts and the "
                                                       "bootstrap (default 0)")
    p.add_argument("--interval", choices=[m.value for m in IntervalMethod
                                          if m is not IntervalMethod.NONE],
                   default=IntervalMethod.JACOBIAN.value,
                   help="how the 95%% intervals are found (default jacobian, replaced by "
                        "profile where the Jacobian is unreliable or two parameters correlate "
                        "beyond |r| = 0.95; none when the residuals are systematic)")
    p.add_argument("--bootstrap", type=int, default=DEFAULT_BOOTSTRAP, metavar="B",
                   help=f"bootstrap replicates (default {DEFAULT_BOOTSTRAP})")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--save-params", default=None, metavar="FITTED.json",
                   help="write the fitted scenario as a parameter file")
    p.add_argument("--plot", default=None, metavar="FIT.html",
                   help="write an offline HTML plot: measured points, the fitted model, "
                        "residuals")
    p.add_argument("--no-progress", "--quiet", dest="quiet", action="store_true",
                   help="no progress on stderr (--quiet: the same)")


class Progress:
    """Progress of a long fit on a stream (stderr, a tqdm bar with no known total): silent for
    the first ``delay`` seconds, then the model evaluations, the best cost and the time so far.
    A terminal redraws one line in place; a log gets a line at most every 5 s."""

    FORMAT = "{desc}: {n:,} model evaluations{postfix}, {elapsed} " \
             "(Ctrl-C stops with the best so far)"

    def __init__(self, stream: IO[str], delay: float = 1.0) -> None:
        from tqdm import tqdm  # noqa: PLC0415

        tty = bool(getattr(stream, "isatty", lambda: False)())
        self._bar = tqdm(total=None, file=stream, desc="fit", delay=delay, miniters=1,
                         mininterval=0.2 if tty else 5.0, bar_format=self.FORMAT)

    def __call__(self, evaluations: int, best_cost: float) -> None:
        self._bar.set_postfix_str(f"best cost {best_cost:.6g} N^2", refresh=False)
        self._bar.update(evaluations - self._bar.n)

    def close(self) -> None:
        self._bar.close()


def _columns(text: str | None) -> dict[str, str] | None:
    if text is None:
        return None
    out: dict[str, str] = {}
    for item in text.split(","):
        base, sep, name = item.partition("=")
        if not (sep and base.strip() and name.strip()):
            raise CliError(f"--columns {text!r}: expected BASE=COLUMN,..., e.g. "
                           "position=displacement_mm,force=force_N")
        out[base.strip()] = name.strip()
    return out


def _bounds(items: list[str]) -> dict[str, tuple[float, float]]:
    out: dict[str, tuple[float, float]] = {}
    for item in items:
        name, sep, rest = item.partition("=")
        lo, sep2, hi = rest.partition(":")
        try:
            if not (sep and sep2 and name.strip()):
                raise ValueError
            out[name.strip()] = (float(lo), float(hi))
        except ValueError:
            raise CliError(f"--bound {item!r}: expected NAME=LO:HI, e.g. mu_s=0.01:0.1") \
                from None
    return out


def fit_table(result: FitResult) -> str:
    """The plain-text report: parameters, then fit quality per curve, then warnings."""
    sc = result.scenario
    state = ("stopped early (best so far)" if result.stopped else
             "converged" if result.converged else "NOT converged")
    head = (f"fit of {len(result.parameters)} parameter(s) to {len(result.curves)} curve(s), "
            f"{result.n_points:,} points; {sc.preset} ({sc.reading} reading), "
            f"{result.loss.value} loss; {state} after {result.n_evaluations:,} model "
            "evaluations")
    rows = []
    for p in result.parameters:
        ci = p.ci95
        se = p.stderr  # each number to the digits its standard error supports
        rows.append((p.name, format_value(p.value, ".6g", error=se),
                     "-" if se is None else f"± {format_value(se, error=se)}",
                     "-" if ci is None else f"[{format_value(ci[0], '.6g', error=se)}, "
                     f"{format_value(ci[1], '.6g', error=se)}]", p.unit))
    lines = [head, "", text_table(("parameter", "value", "± stderr",
                                   f"95% interval ({result.interval.value})", "unit"), rows)]
    crow = [(c.name, format_value(c.wire_tension_N, "g"), c.view.value, f"{c.n_points:,}",
             format_value(c.rmse_N), format_value(c.r2, ".5f"), format_value(c.noise_N),
             format_value(c.lag1, ".2f"), "systematic" if c.systematic else "like noise")
            for c in result.curves]
    crow.append(("all", "", "", f"{result.n_points:,}", format_value(result.rmse_N),
                 format_value(result.r2, ".5f"), "", "", ""))
    lines += ["", text_table(("curve", "tension [N]", "view", "points", "RMSE [N]", "R^2",
                              "noise [N]", "lag-1 r", "residuals"), crow)]
    names = result.names
    pairs = [f"{names[a]}~{names[b]} {result.correlation[a][b]:+.3f}"
             for a in range(len(names)) for b in range(a + 1, len(names))
             if result.correlation[a][b] is not None]
    if pairs:
        lines += ["", "correlation: " + ", ".join(pairs)]
    lines += [f"warning: {w}" for w in result.warnings]
    return "\n".join(lines)


def fit_figure(result: FitResult) -> Any:
    """Measured points and the fitted model [mN vs mm], residuals underneath (a plotly Figure)."""
    from plotly.subplots import make_subplots  # noqa: PLC0415 (only --plot needs plotly)

    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, row_heights=[0.7, 0.3],
                        vertical_spacing=0.06)
    palette = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")
    for i, c in enumerate(result.curves):
        color = palette[i % len(palette)]
        x = (c.displacement_m * 1e3).tolist()
        fig.add_scatter(x=x, y=(c.force_measured_N * 1e3).tolist(), mode="markers",
                        marker={"size": 3, "color": color, "opacity": 0.5},
                        name=f"{c.name}: measured", legendgroup=c.name, row=1, col=1)
        fig.add_scatter(x=x, y=(c.force_model_N * 1e3).tolist(), mode="lines",
                        line={"color": color, "width": 2}, name=f"{c.name}: fitted model",
                        legendgroup=c.name, row=1, col=1)
        fig.add_scatter(x=x, y=(c.residual_N * 1e3).tolist(), mode="markers",
                        marker={"size": 3, "color": color}, name=f"{c.name}: residual",
                        legendgroup=c.name, showlegend=False, row=2, col=1)
    values = ", ".join(f"{p.name} = {p.value:.4g}" + (f" ± {p.stderr:.2g}" if p.stderr else "")
                       + (f" {p.unit}" if p.unit else "") for p in result.parameters)
    fig.update_layout(template="plotly_white", title={"text": f"Fit: {values}"},
                      legend={"orientation": "h", "y": -0.15})
    fig.update_yaxes(title_text="force [mN]", row=1, col=1)
    fig.update_yaxes(title_text="model - measured [mN]", row=2, col=1)
    fig.update_xaxes(title_text="displacement [mm]", row=2, col=1)
    return fig


def _run_fit(args: argparse.Namespace) -> int:
    if args.steps is not None:
        raise CliError("--steps does not apply to fit: the model runs on the measured samples")
    scenario, pins = scenario_from_args(args)
    try:
        data = read_measurements(args.data, columns=_columns(args.columns))
    except ValueError as e:
        raise CliError(str(e)) from None
    if data.note and not args.quiet:
        print(f"{args.data}: {data.note}", file=sys.stderr)
    bounds = _bounds(args.bounds)
    progress = None if args.quiet else Progress(sys.stderr)
    try:
        result = fit(data, scenario, args.free, loss=args.loss, f_scale=args.f_scale,
                     starts=args.starts, seed=args.seed, interval=args.interval,
                     n_bootstrap=args.bootstrap, bounds=bounds, progress=progress)
    except ValueError as e:
        raise CliError(str(e)) from None
    finally:
        if progress is not None:
            progress.close()
    if args.save_params is not None:
        write_output("--save-params", args.save_params,
                     dump_parameter_file(result.scenario, pins))
    if args.plot is not None:
        html = fit_figure(result).to_html(full_html=True, include_plotlyjs=True)
        write_output("--plot", args.plot, html.encode())
    if args.json:
        print(json.dumps(result.as_json(), indent=2, allow_nan=False))
    else:
        print(fit_table(result))
        for flag, path in (("fitted parameters", args.save_params), ("plot", args.plot)):
            if path is not None:
                print(f"{flag} written to {path}")
    return 130 if result.stopped else 0


COMMANDS: dict[str, Command] = {"fit": (_add_fit, _run_fit)}
