"""What one tab computes for a state: the run, its pins, the studies, priced and pure (no viser).

A :class:`Request` carries the scenario, the pins and the studies the tab asks for; :func:`compute`
runs them and returns a :class:`Computed`. Every request is priced first, in samples x designs,
against the tab's budget (:func:`price`): a run whose own samples exceed the per-run budget is
refused whole, a study that would take the tab over its budget is refused with the reason while
the run stands, and ``stopped`` (the tab closed) ends the work between its parts.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from scalejam_core import Comparison, Design, derive
from scalejam_core.geometry import Geometry
from scalejam_core.options import PHYSICS_CORRECTED, options_for_reading
from scalejam_core.paramfile import Pin
from scalejam_core.protocols import check_sample_budget
from scalejam_core.scenario import Scenario
from scalejam_core.studies import DesignMap, Robustness, design_map, robustness

from . import plots
from .limits import DEFAULT_MAX_SAMPLES, DEFAULT_TAB_BUDGET
from .scene import GeometryCache

__all__ = ["MAP_SIDE", "ROBUST_N", "Computed", "MapSpec", "Request", "RobustSpec", "Stopped",
           "check_budget", "compute", "price", "spring_softening"]

MAP_SIDE = 25  # cells per side of the design map
ROBUST_N = 256  # Sobol points of the robustness band


class Stopped(Exception):
    """The tab that asked for the work has closed."""


@dataclass(frozen=True)
class MapSpec:
    x: str
    y: str
    metric: str
    n: int = MAP_SIDE


@dataclass(frozen=True)
class RobustSpec:
    band: float  # relative half-width of mu_s, mu_c, v_0


@dataclass(frozen=True, eq=False)
class Request:
    """What one computation needs: the scenario, the pins, the mesh detail and the studies."""

    scenario: Scenario
    pins: tuple[Pin, ...] = ()
    fast_mesh: bool = False
    map_spec: MapSpec | None = None
    robust: RobustSpec | None = None


@dataclass(frozen=True, eq=False)
class Computed:
    """Everything one state shows."""

    state: Scenario
    comparison: Comparison
    antagonism: plots.Antagonism | None
    geometry: Geometry
    pins: tuple[tuple[Pin, Comparison], ...] = ()
    map: DesignMap | None = None
    map_spec: MapSpec | None = None
    robust: Robustness | None = None
    study_error: str | None = None  # a study refused (by the core or the budget); the run stands

    @property
    def named_pins(self) -> tuple[tuple[str, Comparison], ...]:
        return tuple((p.name, cmp) for p, cmp in self.pins)


def spring_softening(design: Design) -> float:
    """How many times softer the bare spring is physics-corrected than as published."""
    published = derive(dataclasses.replace(design, options=options_for_reading("as-published")))
    corrected = derive(dataclasses.replace(design, options=PHYSICS_CORRECTED))
    return published.k_spring / corrected.k_spring


def check_budget(s: Scenario, max_samples: int) -> None:
    """The core's refusal (naming cycles, steps and the budget) at a server's per-run budget."""
    p = s.protocol
    check_sample_budget(p.n_samples, max_samples, cycles=p.cycles,
                        steps_per_cycle=p.steps_per_cycle)


def _designs(s: Scenario) -> int:
    """Designs one scenario runs (each jammed and unjammed): two with the antagonistic baseline."""
    d = s.design
    return 2 if d.load.kind == "bending" and d.load.pressure > 0.0 else 1


def _samples(s: Scenario, max_samples: int) -> int:
    """The samples one run of ``s`` may hold: its protocol's, or with automatic steps the most
    the refinement may reach (the per-run budget)."""
    return max_samples if s.auto_steps else s.protocol.n_samples


def price(request: Request, *, max_samples: int = DEFAULT_MAX_SAMPLES,
          run_samples: int | None = None, pin_samples: tuple[int, ...] | None = None
          ) -> dict[str, int]:
    """Samples x designs of each part of a request: ``run``, ``pins``, ``map`` and ``band``.

    Before the run, automatic steps are priced at the per-run budget; ``run_samples`` and
    ``pin_samples`` are the samples as computed. The map runs at the protocol's own steps,
    the band at the run's.
    """
    s = request.scenario
    run = run_samples if run_samples is not None else _samples(s, max_samples)
    pins = pin_samples if pin_samples is not None else tuple(
        _samples(p.scenario, max_samples) for p in request.pins)
    out = {"run": _designs(s) * run,
           "pins": sum(_designs(p.scenario) * n for p, n in zip(request.pins, pins,
                                                                   strict=True))}
    if request.map_spec is not None:
        out["map"] = request.map_spec.n ** 2 * s.protocol.n_samples
    if request.robust is not None:
        out["band"] = ROBUST_N * run
    return out


def _refusal(costs: dict[str, int], budget: int) -> str | None:
    total = sum(costs.values())
    if total <= budget:
        return None
    parts = ", ".join(f"{k} {v:,}" for k, v in costs.items() if v)
    return (f"this tab's work would take {total:,} samples x designs ({parts}); this server's "
            f"budget per tab is {budget:,}: fewer cycles or steps per cycle, or fewer studies")


def compute(request: Request, *, max_samples: int = DEFAULT_MAX_SAMPLES,
            budget: int = DEFAULT_TAB_BUDGET, geometry: GeometryCache | None = None,
            pin_cache: dict[str, Comparison] | None = None,
            stopped: Callable[[], bool] = lambda: False,
            study_slots: Any = None) -> Computed:
    """Run the model for a request (pure, apart from the caches).

    ValueError if the run itself is refused (its samples, or the run and pins over ``budget``);
    :class:`Stopped` if ``stopped()`` turns true between the parts. ``study_slots`` (the
    tab's :class:`~app.security.work.TabWork`: its core, one of the server's study slots, and
    the count against its client) is held while the map and the band run, so studies cannot
    take every core from other tabs' runs.
    """
    state = request.scenario
    d = state.design
    for s in (state, *(p.scenario for p in request.pins)):
        check_budget(s, max_samples)
    base = dict(price(request, max_samples=max_samples), map=0, band=0)
    why = _refusal(base, budget)
    if why is not None:
        raise ValueError(why)
    cmp = state.run(max_samples=max_samples)
    ant = None
    if d.load.kind == "bending" and d.load.pressure > 0.0:
        off = state.with_values({"pressure": 0.0}).run(max_samples=max_samples)
        ant = plots.Antagonism(neither=off.unjammed, jammed_only=off.jammed,
                               pressurized_only=cmp.unjammed, both=cmp.jammed)
    for r in (cmp.jammed, cmp.unjammed):  # the core never returns NaN; never send one anyway
        if not (np.isfinite(r.force).all() and np.isfinite(r.displacement).all()):
            raise ValueError("the model returned a non-finite force; result not shown")
    pins = []
    for pin in request.pins:
        if stopped():
            raise Stopped
        key = pin.scenario.digest()
        hit = pin_cache.get(key) if pin_cache is not None else None
        if hit is None:
            hit = pin.scenario.run(max_samples=max_samples)
            if pin_cache is not None:
                pin_cache[key] = hit
        pins.append((pin, hit))
    if pin_cache is not None:  # only what the current pins need
        keep = {p.scenario.digest() for p in request.pins}
        for key in [k for k in pin_cache if k not in keep]:
            del pin_cache[key]
    cache = geometry if geometry is not None else GeometryCache()
    dmap = robust = error = None
    costs = price(request, max_samples=max_samples, run_samples=int(cmp.jammed.t.size),
                  pin_samples=tuple(int(c.jammed.t.size) for _, c in pins))
    why = _refusal(costs, budget)
    slot = study_slots if study_slots is not None else contextlib.nullcontext()
    try:
        if why is not None and (request.map_spec or request.robust):
            raise ValueError(why)
        if request.map_spec is not None or request.robust is not None:
            with slot:
                dmap, robust = _studies(request, state, stopped)
    except ValueError as e:
        dmap, robust, error = None, None, str(e)
    if stopped():
        raise Stopped
    return Computed(state, cmp, ant, cache.get(d, fast=request.fast_mesh), tuple(pins),
                    dmap, request.map_spec, robust, error)


def _studies(request: Request, state: Scenario, stopped: Callable[[], bool]
             ) -> tuple[DesignMap | None, Robustness | None]:
    """The map (on one core) and the band a request asks for; Stopped between them and
    between the band's windows."""
    dmap = robust = None
    if request.map_spec is not None:
        if stopped():
            raise Stopped
        m = request.map_spec
        dmap = design_map(state, m.x, m.y, n=m.n, threads=1)
    if request.robust is not None:
        if stopped():
            raise Stopped
        try:
            robust = robustness(state, request.robust.band, n=ROBUST_N, stopped=stopped)
        except InterruptedError:  # the tab closed mid-band
            raise Stopped from None
    return dmap, robust
