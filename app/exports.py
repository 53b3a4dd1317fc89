"""The files a tab exports (curves, parameters and pins, plots, the review, one scale's mesh)
and the parameter file it takes."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from scalejam_core.fileio import comparison_csv
from scalejam_core.fit import FitResult
from scalejam_core.geometry.export import export_bytes
from scalejam_core.paramfile import ParameterFile, Pin
from scalejam_core.paramfile import dumps as dump_parameter_file
from scalejam_core.paramfile import loads as load_parameter_file

from . import plots
from .arm_model import ArmComputed
from .compute import Computed, check_budget
from .explore import export_axes
from .limits import MAX_UPLOAD_BYTES
from .page import Page

__all__ = ["export_file", "export_once", "read_parameter_upload"]


def export_file(key: str, c: Computed, pins: tuple[Pin, ...], figures: dict[str, dict[str, Any]],
                *, origin: str = "", fit: FitResult | None = None,
                explore_setting: str | None = None, arm: ArmComputed | None = None
                ) -> tuple[str, bytes]:
    """(file name, content) of export ``key`` (csv, json, html, review or stl) of ``c``; the
    review explores ``explore_setting`` (the setting changed last; else the wire tension)
    and includes ``arm`` (the arm on screen, in arm mode)."""
    name = c.state.preset
    if key == "csv":
        return f"scalejam-{name}.csv", comparison_csv(c.comparison)
    if key == "json":
        return f"scalejam-{name}.json", dump_parameter_file(c.state, pins)
    if key == "html":
        figs = {k: f for k, f in figures.items()
                if f["data"] and (k != "antagonistic" or c.antagonism is not None)}
        return f"scalejam-{name}-plots.html", plots.plots_html(figs).encode()
    if key == "review":
        from .report import Review, build_review  # noqa: PLC0415  (only when asked)

        text = build_review(Review(c.state, c.comparison, c.pins, origin=origin, fit=fit,
                                   explore=export_axes(c.state, explore_setting), arm=arm))
        return f"scalejam-{name}-review.html", text.encode()
    if key == "stl":
        return f"scalejam-{name}-scale.stl", export_bytes(c.geometry, "scale", "stl")
    raise ValueError(f"export {key!r} is not one of: csv, json, html, review, stl")


def read_parameter_upload(f: Any, max_samples: int) -> ParameterFile:
    """An uploaded parameter file (``name``, ``content``), or ValueError naming the file and why
    (its size, its contents, a run over this server's budget)."""
    content = bytes(getattr(f, "content", b""))
    if len(content) > MAX_UPLOAD_BYTES:
        raise ValueError(f"{f.name} is {len(content):,} bytes; the limit is "
                         f"{MAX_UPLOAD_BYTES:,} bytes ({MAX_UPLOAD_BYTES >> 20} MiB)")
    try:
        loaded = load_parameter_file(content)
    except ValueError as e:
        raise ValueError(f"{f.name}: {e}") from None
    for s in (loaded.scenario, *(p.scenario for p in loaded.pins)):
        try:
            check_budget(s, max_samples)
        except ValueError as e:
            raise ValueError(f"{f.name}: {e} (this server's budget)") from None
    return loaded


def export_once(page: Page, lock: threading.Lock, made: Callable[[], tuple[str, bytes] | None],
                client: Any = None) -> None:
    """One export at a time per tab: download what ``made()`` gives (file name, content), or
    say why not (another export is running; no result yet)."""
    if not lock.acquire(blocking=False):
        page.notify("Export already running", "One export at a time: wait for the file before "
                    "asking for another.", "warning", client)
        return
    try:
        file = made()
        if file is None:
            page.notify("Nothing to export yet", "wait for the first result", "warning", client)
            return
        page.download(*file, client)
    finally:
        lock.release()
