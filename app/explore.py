"""The explorable review (issue 19): a grid of states precomputed for sliders in the file.

``--explore f_t=0:20:11`` (one or two, in ``--set`` units) makes a grid of scenarios around the
review's. Its metrics come from the core's array path (:func:`scalejam_core.batch.run_columns`,
one call for the whole grid); the plots' curves and the 3D pose tracks need time series, which
only the per-design path keeps, so each state is also run once (``Scenario.run``, a few
milliseconds). Per state the file stores only what changes: the curves as the plots draw them
(already decimated to ``plots.MAX_POINTS`` per curve, the break markers exact), the metrics rows,
the verdicts of the paper's claims on that state (:func:`scalejam_core.validate.state_verdicts`,
from the state's own run; the paper's values and sources are written once), the reproduce line,
and a compact pose track (scale positions, orientations and colours, and the
module's bend: its axis length and bending angle) at the animation's frame rate, deflated and in
base64. The meshes are written once per geometry (``review_explore.js`` bends the module and
draws it). The explorer's Export explores the setting changed last (:func:`export_axes`).
"""

from __future__ import annotations

import base64
import math
import shlex
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from scalejam_core import Comparison, Design
from scalejam_core.batch import run_columns
from scalejam_core.geometry import Geometry, pose_from_result
from scalejam_core.results import METRIC_ROWS, metric_rows
from scalejam_core.scenario import Scenario, parse_number, quantity, setting_names
from scalejam_core.validate import CLAIM_METRICS, Claim, state_verdicts

from .scene import GeometryCache, pair_offset

__all__ = ["MAX_AXES", "MAX_REVIEW_BYTES", "Axis", "changed_name", "explore_data", "export_axes",
           "geometry_data", "metrics_rows", "paper_rows", "parse_axis"]

MAX_AXES = 2
MAX_COUNT = 101  # grid points per axis
MAX_REVIEW_BYTES = 50_000_000  # a grid whose file would pass this is refused


@dataclass(frozen=True)
class Axis:
    """One explored parameter: its name and grid values, in ``--set`` units."""

    name: str
    values: tuple[float, ...]

    @property
    def label(self) -> str:
        unit = quantity(self.name).display_unit
        return f"{self.name} [{unit}]" if unit else self.name


def parse_axis(spec: str) -> Axis:
    """``name=start:stop:count`` -> :class:`Axis` (``ValueError`` naming what is wrong)."""
    name, sep, rng = spec.partition("=")
    name = name.strip()
    if not sep or name not in setting_names():
        raise ValueError(f"--explore {spec!r}: give name=start:stop:count with a parameter "
                         f"name of --set ({', '.join(setting_names())})")
    parts = rng.split(":")
    if len(parts) != 3:
        raise ValueError(f"--explore {spec!r}: the range is start:stop:count")
    start, stop = parse_number(name, parts[0]), parse_number(name, parts[1])
    try:
        count = int(parts[2])
    except ValueError:
        count = 0
    if not 2 <= count <= MAX_COUNT:
        raise ValueError(f"--explore {spec!r}: count = {parts[2]!r} is out of range; valid "
                         f"2 to {MAX_COUNT}")
    if not (math.isfinite(start) and math.isfinite(stop)) or start == stop:
        raise ValueError(f"--explore {spec!r}: start and stop must be finite and differ")
    values = tuple(float(f"{v:.12g}") for v in np.linspace(start, stop, count))
    return Axis(name, values)


def changed_name(old: Scenario, new: Scenario, last: str | None) -> str | None:
    """The setting a change from ``old`` to ``new`` touched (else ``last``): what the explorer's
    Export explores by default."""
    for name in setting_names():
        if old.si(name) != new.si(name):
            return name
    return last


EXPORT_COUNT = 11  # grid points of the explorer's Export
EXPORT_DEFAULT = "f_t"  # explored when nothing was changed yet: the jamming control


def export_axes(state: Scenario, name: str | None) -> tuple[Axis, ...]:
    """What the explorer's Export explores: ``name`` (the setting last changed, else the wire
    tension) over its slider's range, else (a point there is invalid: mu_s below mu_c, …)
    from half to one and a half times its value; nothing when neither grid is valid."""
    name = name or EXPORT_DEFAULT
    q, v = quantity(name), state.value(name)
    for lo, hi in ((q.ui or (0.5 * v, 1.5 * v)), (0.5 * v, 1.5 * v)):
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo == hi:
            continue
        ax = Axis(name, tuple(float(f"{x:.12g}") for x in np.linspace(lo, hi, EXPORT_COUNT)))
        try:
            _grid(state, (ax,))
        except ValueError:
            continue
        return (ax,)
    return ()


def _grid(base: Scenario, axes: Sequence[Axis]) -> list[tuple[dict[str, float], Scenario]]:
    """Every grid point and its state, the last axis fastest (``ValueError`` names an invalid
    point)."""
    points: list[dict[str, float]] = [{}]
    for ax in axes:
        points = [{**p, ax.name: v} for p in points for v in ax.values]
    return [(p, base.with_values(p)) for p in points]


def _opt(v: float) -> float | None:
    return None if math.isnan(v) else float(v)


def metrics_rows(flat: dict[str, np.ndarray], i: int, template: Comparison) -> list[list[Any]]:
    """Design ``i``'s metrics table from the array path's columns, in display units:
    [label, unit, jammed, unjammed, ratio] (None where a metric does not exist)."""
    rows = []
    for m in metric_rows(template):
        vals: list[Any] = []
        for tag in ("jammed", "unjammed"):
            v = flat[f"{tag}_{m.key}"][i]
            vals.append(bool(v) if m.key == "self_locking" else _opt(float(v) * m.scale))
        ratio = _opt(float(flat[f"ratio_{m.ratio_key}"][i])) if m.ratio_key else None
        rows.append([m.label, m.unit, *vals, ratio, m.ratio_key is not None])
    return rows


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(zlib.compress(a.tobytes(), 9)).decode("ascii")


POSITION_UNIT = 1e-5  # [m]: scale positions are stored as int16 multiples of 10 µm
QUATERNION_UNIT = 1.0 / 32767.0  # orientations as int16


def _poses(geom: Geometry, cmp: Comparison, frames: int, design: Design) -> str:
    """A state's pose track (deflated, base64), per frame and side: the module's axis length
    and bending angle (float32 [m], [rad]), then every scale's position (int16, 10 µm),
    orientation (int16 w, x, y, z) and colour (uint8 RGB), each block after the other."""
    n = geom.n_scales
    bend = np.empty((frames, 2, 2), np.float32)
    pos = np.empty((frames, 2, n, 3))
    wxyz = np.empty((frames, 2, n, 4))
    rgb = np.empty((frames, 2, n, 3), np.uint8)
    idx = np.linspace(0, cmp.jammed.t.size - 1, frames).round().astype(int)
    for f, i in enumerate(idx):
        for s, run in enumerate((cmp.jammed, cmp.unjammed)):
            p = pose_from_result(geom, run, int(i), design=design)
            bend[f, s] = p.axis_length, p.bending_angle
            pos[f, s], wxyz[f, s], rgb[f, s] = p.scale_positions, p.scale_wxyzs, p.scale_colors
    if np.abs(pos).max() >= 32767 * POSITION_UNIT:
        raise ValueError(f"a scale is {np.abs(pos).max():.3g} m from its base; the pose track "
                         f"stores up to {32767 * POSITION_UNIT:.3g} m")
    raw = b"".join([bend.tobytes(), np.round(pos / POSITION_UNIT).astype(np.int16).tobytes(),
                    np.round(wxyz / QUATERNION_UNIT).astype(np.int16).tobytes(), rgb.tobytes()])
    return base64.b64encode(zlib.compress(raw, 9)).decode("ascii")


def geometry_data(geom: Geometry, offset: float) -> dict[str, Any]:
    """The meshes, written once: the scale, the module at rest (bent in the page), the bases."""
    def mesh(m: Any) -> dict[str, str]:
        return {"v": _b64(m.rest_vertices.astype(np.float32)),
                "f": _b64(m.faces.astype(np.uint32))}

    d = geom.design
    return {"scale": mesh(geom.scale), "module": None if geom.module is None else mesh(geom.module),
            "n_scales": geom.n_scales, "offset": offset, "position_unit": POSITION_UNIT,
            "quaternion_unit": QUATERNION_UNIT,
            "base_radius": 0.5 * d.spring.d_s + d.scales.r_o + 0.003}


def paper_rows(claims: Sequence[Claim]) -> list[list[Any]]:
    """The paper's values beside the metrics: [claim number, metrics-table labels, the
    paper's figure, its source] per claim one state's run decides."""
    label = {key: words for key, words, *_ in METRIC_ROWS}
    return [[c.number, [label[k] for k in CLAIM_METRICS[c.number]], c.paper, c.source]
            for c in claims if c.number in CLAIM_METRICS]


def explore_data(base: Scenario, axes: Sequence[Axis], *, frames: int,
                 figures: Callable[[Scenario, Comparison], list[tuple[str, dict[str, Any]]]],
                 fixed_bytes: int, claims: Sequence[Claim],
                 limit: int | None = None) -> dict[str, Any]:
    """Everything the page needs per grid state (see the module's docstring).

    ``claims`` are the paper's about the preset (:func:`scalejam_core.validate.claims_for`):
    their values are written once (:func:`paper_rows`), their verdicts per state.

    Each distinct geometry (an explored ``alpha``, ``d_s``, …) has its meshes written once.
    ``figures`` makes a state's figures (the static review's own); ``fixed_bytes`` is the rest
    of the file, for the size check: a grid whose file would pass ``limit`` is refused with the
    size it would have, after its first state (``limit`` None: :data:`MAX_REVIEW_BYTES`).
    """
    limit = MAX_REVIEW_BYTES if limit is None else limit
    if not 1 <= len(axes) <= MAX_AXES or len({a.name for a in axes}) != len(axes):
        raise ValueError(f"--explore: give 1 to {MAX_AXES} different parameters")
    grid = _grid(base, axes)
    paper = paper_rows(claims)
    cols = {a.name: np.array([s.si(a.name) for _, s in grid]) for a in axes}
    flat = run_columns(base, cols).flat()
    cache = GeometryCache(size=MAX_COUNT)  # the meshes of every value of one axis, kept
    geometries: dict[tuple[Any, ...], int] = {}
    meshes: list[dict[str, Any]] = []
    out_states: list[dict[str, Any]] = []
    traces: list[list[list[Any]]] = []
    used = fixed_bytes
    for i, (point, s) in enumerate(grid):
        cmp = s.run()
        figs = figures(s, cmp)
        verdicts = state_verdicts(s.preset, cmp, s.design.spring.l_s0)
        geom = cache.get(s.design, fast=True)
        key = GeometryCache.key(s.design, True)
        if key not in geometries:  # a geometry parameter explored: its meshes, once each
            geometries[key] = len(meshes)
            meshes.append(geometry_data(geom, pair_offset(s.design)))
        traces.append([[[t.get("x", []), t.get("y", []), t.get("name", "")] for t in f["data"]]
                       for _, f in figs])
        out_states.append({
            "values": [point[a.name] for a in axes],
            "metrics": metrics_rows(flat, i, cmp),
            "verdicts": [verdicts[p[0]] for p in paper],
            "warnings": list(cmp.warnings),
            "command": "scalejam simulate " + shlex.join(s.cli_args()),
            "geometry": geometries[key],
            "poses": _poses(geom, cmp, frames, s.design)})
        if i == 0:
            per_state = len(str(out_states[0])) + len(str(traces[0]))
            would = fixed_bytes + per_state * len(grid)
            if would > limit:
                raise ValueError(f"--explore: the review would be about {would / 1e6:.0f} MB "
                                 f"({len(grid)} states); the limit is {limit / 1e6:.0f} MB. "
                                 "Explore fewer points.")
            used = would
    # Curves that are the same in every state (the pins) stay in the figures as written.
    changing = [[k for k in range(len(fig)) if any(t[j][k] != fig[k] for t in traces)]
                for j, fig in enumerate(traces[0])]
    for st, tr in zip(out_states, traces, strict=True):
        st["traces"] = [[tr[j][k] for k in ks] for j, ks in enumerate(changing)]
    return {"axes": [{"name": a.name, "label": a.label, "values": list(a.values)} for a in axes],
            "changing": changing, "paper": paper, "states": out_states, "frames": frames,
            "geometries": meshes, "estimated_bytes": used}
