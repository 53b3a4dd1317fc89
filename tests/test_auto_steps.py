"""Automatic steps (issue 9.2): what ``compare_auto`` claims, checked against fine references.

``compare_auto`` doubles the steps per cycle until the peak force, the break force and the loop
energy of both runs change by less than ``AUTO_TOLERANCE`` between doublings, within a sample
budget. Its claims are tested here on seeded random designs, including fast 1.2 s cycles with a
strong Stribeck drop (where 2,000 fixed steps are known to miss): the settled result agrees with
a 64,000-step reference within the tolerance; the budget is never exceeded; and a budget too
small to settle says so, as ``converged=False`` and a warning.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from scalejam_core import SampledProtocol, compare, compare_auto, get_preset
from scalejam_core.loadcases import AUTO_TOLERANCE

DEG = math.pi / 180.0
REFERENCE_STEPS = 64_000


def _designs(n: int, seed: int, period: float):
    """Seeded random designs around the presets: strong Stribeck drop, varied flank and wire."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        name = str(rng.choice(["tension", "bending-straight", "bending-bent"]))
        p = get_preset(name, str(rng.choice(["as-published", "physics-corrected"])))
        mu_s = float(rng.uniform(0.02, 0.3))
        design = p.design.replace(
            mu_s=mu_s, mu_c=mu_s * float(rng.uniform(0.0, 0.5)),
            v_0=float(10 ** rng.uniform(-5.5, -2.0)),
            sigma_s=float(rng.choice([-2e-3, 0.0, 10 ** rng.uniform(-2, 2)])),
            alpha=float(rng.uniform(30.0, 75.0)) * DEG,
            f_t=p.design.load.f_t * float(10 ** rng.uniform(-1, 0.5)))
        out.append((design, dataclasses.replace(p.protocol, period=period)))
    return out


def _rel(a: float | None, b: float | None, floor: float) -> float:
    assert (a is None) == (b is None)
    return 0.0 if a is None else abs(a - b) / max(abs(b), floor)


def _agreement(auto, ref, keys=("peak", "break", "loop")) -> float:
    """Largest relative difference of peak, break and loop energy, both runs (as compare_auto
    measures change: the energy against at least 1e-3 of |peak| x stroke)."""
    worst = 0.0
    for a, r in ((auto.jammed, ref.jammed), (auto.unjammed, ref.unjammed)):
        ma, mr = a.metrics, r.metrics
        scale = abs(mr.peak_force_N) * float(np.ptp(r.displacement))
        diffs = {"peak": _rel(ma.peak_force_N, mr.peak_force_N, 1e-12),
                 "break": _rel(ma.break_force_N, mr.break_force_N, 1e-12),
                 "loop": _rel(ma.loop_energy_J, mr.loop_energy_J, max(1e-3 * scale, 1e-18))}
        worst = max(worst, *(diffs[k] for k in keys))
    return worst


def _step_at(protocol, x: float) -> float:
    """The largest sample spacing of ``protocol`` around displacement x."""
    xs = np.asarray(protocol.x)
    i = int(np.argmin(np.abs(xs[: protocol.steps_per_cycle // 2 + 1] - x)))
    return float(np.abs(np.diff(xs[max(i - 1, 0): i + 2])).max())


@pytest.mark.parametrize("period", [1.2, 120.0])
def test_the_settled_result_agrees_with_a_fine_reference(period):
    for design, proto in _designs(10, seed=int(period * 10), period=period):
        auto = compare_auto(design, proto)
        assert auto.resolution.auto and auto.resolution.converged, auto.warnings
        assert auto.resolution.change is not None and auto.resolution.change <= AUTO_TOLERANCE
        assert auto.resolution.steps_per_cycle >= proto.steps_per_cycle
        ref = compare(design, dataclasses.replace(proto, steps_per_cycle=REFERENCE_STEPS))
        assert _agreement(auto, ref, ("peak", "loop")) <= AUTO_TOLERANCE, auto.resolution
        # The break is the first sample past the threshold. On doubled grids the coarse
        # grid's samples are kept, so the break sample is often the same one at N and 2N: a
        # change of 0 although it is still up to a step late (test below). What does hold:
        # the break lies within one sample of the reference's.
        fine = dataclasses.replace(proto, steps_per_cycle=auto.resolution.steps_per_cycle)
        ref_proto = dataclasses.replace(proto, steps_per_cycle=REFERENCE_STEPS)
        for a, r in ((auto.jammed, ref.jammed), (auto.unjammed, ref.unjammed)):
            xa, xr = a.metrics.break_displacement_m, r.metrics.break_displacement_m
            assert (xa is None) == (xr is None)
            if xa is not None:
                assert abs(xa - xr) <= max(_step_at(fine, xr), _step_at(ref_proto, xr))


def test_the_break_force_settles_within_the_tolerance():
    design, proto = _designs(10, seed=12, period=1.2)[9]
    auto = compare_auto(design, proto)
    ref = compare(design, dataclasses.replace(proto, steps_per_cycle=REFERENCE_STEPS))
    assert auto.resolution.converged
    assert _agreement(auto, ref, ("break",)) <= AUTO_TOLERANCE


def test_fixed_steps_miss_where_auto_does_not():
    # the kind of case: a 1.2 s tension cycle with a strong Stribeck drop, at 2k steps
    p = get_preset("tension")
    design = p.design.replace(mu_s=0.25, mu_c=0.02, v_0=3e-4, sigma_s=0.0)
    proto = dataclasses.replace(p.protocol, period=1.2)
    fixed = compare(design, proto)
    ref = compare(design, dataclasses.replace(proto, steps_per_cycle=REFERENCE_STEPS))
    auto = compare_auto(design, proto)
    assert auto.resolution.steps_per_cycle > proto.steps_per_cycle
    assert _agreement(auto, ref) <= AUTO_TOLERANCE
    assert _agreement(auto, ref) < _agreement(fixed, ref)


def test_the_budget_is_respected_and_not_settling_is_a_warning():
    p = get_preset("tension")
    design = p.design.replace(mu_s=0.25, mu_c=0.02, v_0=3e-4, sigma_s=0.0)
    proto = dataclasses.replace(p.protocol, period=1.2, steps_per_cycle=500)
    budget = 4 * 500 + 1  # room for two doublings, 500 -> 1000 -> 2000
    cmp = compare_auto(design, proto, max_samples=budget)
    res = cmp.resolution
    assert res.auto and res.converged is False
    assert res.steps_per_cycle * proto.cycles + 1 <= budget
    assert res.steps_per_cycle == 2000  # the finest resolution within the budget
    assert res.change is not None and res.change > AUTO_TOLERANCE
    assert any("did not settle" in w and f"{budget:,}" in w for w in cmp.warnings)
    # the result is the finest run, not the first
    assert cmp.jammed.t.size == 2001
    # a budget below the starting protocol is refused before anything runs
    with pytest.raises(ValueError, match="exceeds the budget"):
        compare_auto(design, proto, max_samples=400)


def test_several_cycles_count_against_the_budget():
    p = get_preset("bending-bent")
    proto = dataclasses.replace(p.protocol, cycles=3, steps_per_cycle=200)
    cmp = compare_auto(p.design, proto, max_samples=3 * 1600 + 1)
    assert cmp.resolution.steps_per_cycle * 3 + 1 <= 3 * 1600 + 1
    assert cmp.jammed.t.size == 3 * cmp.resolution.steps_per_cycle + 1


def test_automatic_steps_refuse_what_they_cannot_do():
    p = get_preset("tension")
    sampled = SampledProtocol(times=np.linspace(0, 1, 11), displacements=np.linspace(0, 0.01, 11))
    with pytest.raises(ValueError, match="sampled protocol"):
        compare_auto(p.design, sampled)  # type: ignore[arg-type]
    for bad in (0.0, 1.0, math.nan, -0.1):
        with pytest.raises(ValueError, match="tolerance"):
            compare_auto(p.design, p.protocol, tolerance=bad)


def test_fixed_steps_report_their_resolution():
    p = get_preset("tension")
    res = compare(p.design, p.protocol).resolution
    assert (res.steps_per_cycle, res.auto, res.converged) == (2000, False, None)
    assert compare(p.design, SampledProtocol(times=[0.0, 1.0], displacements=[0.0, 1e-3])
                   ).resolution.steps_per_cycle is None


def test_the_cli_reports_the_steps_it_used(capsys):
    import json

    from scalejam_core.cli import main

    assert main(["simulate", "tension", "--json", "--set", "period=1.2", "--set", "mu_s=0.25",
                 "--set", "mu_c=0.02", "--set", "sigma_s=0"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["resolution"]["auto"] is True and doc["resolution"]["converged"] is True
    assert doc["resolution"]["steps_per_cycle"] > 2000
    assert doc["resolution"]["tolerance"] == AUTO_TOLERANCE
    assert main(["simulate", "tension", "--json", "--steps", "500"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["resolution"] == {"steps_per_cycle": 500, "auto": False, "converged": None,
                                 "change": None, "tolerance": None}
