"""Issue 9.1: with kinetic friction above static (sigma_s > 0) the scale force stays inside its
elastic bound and the cycle converges in the step count."""

from __future__ import annotations

import dataclasses
import math

import pytest

from scalejam_core import compare, derive, get_preset

DEG = math.pi / 180.0


def _run(sigma_s: float, period: float, alpha_deg: float, steps: int):
    p = get_preset("tension")
    d = p.design.replace(sigma_s=sigma_s, alpha=alpha_deg * DEG)
    return d, compare(d, dataclasses.replace(p.protocol, period=period, steps_per_cycle=steps))


@pytest.mark.parametrize("steps", [2000, 20000])
def test_the_issue_case_stays_under_the_elastic_envelope(steps):
    # `scalejam simulate tension --set sigma_s=100 --set period=0.05 --set alpha=30`: before the
    # fix the peak was 401.8 N at 2k steps and 1,904 N at 20k. No reading allows more than the
    # spring and the fully stuck scale chain together: (k_s + k_sc) 2a = 5.215 N (Table 1).
    d, cmp = _run(100.0, 0.05, 30.0, steps)
    der = derive(d)
    envelope = (der.k_s + der.k_sc) * 2 * 0.010
    assert envelope == pytest.approx(5.215, abs=5e-4)
    assert abs(cmp.jammed.metrics.peak_force_N) <= envelope * (1 + 1e-12)
    # the scale element alone never exceeds its elastic force from the seat
    assert (abs(cmp.jammed.force_scales) <= der.k_sc * cmp.jammed.displacement + 1e-12).all()


@pytest.mark.parametrize(("sigma_s", "period", "alpha_deg"),
                         [(100.0, 0.05, 30.0), (20.0, 1.2, 50.0), (100.0, 1.2, 50.0)])
def test_loop_energy_converges_in_the_step_count(sigma_s, period, alpha_deg):
    # before the fix sigma_s=20, period=1.2 gave 0.133 mJ at 2k steps and 0.0756 mJ at 100k
    energies = [_run(sigma_s, period, alpha_deg, n)[1].jammed.metrics.loop_energy_J
                for n in (2000, 16000, 128000)]
    assert energies[0] > 0.0
    assert energies[1] == pytest.approx(energies[2], rel=1e-3)
    assert energies[0] == pytest.approx(energies[2], rel=1e-2)


# Found by scripts/resolution_study.py (design 863 of seed 92): a 1.2 s tension cycle with
# sigma_s = 52 s/m (kinetic friction above static at speed) and almost no Coulomb base
# (mu_c = 3.5e-4, so 2 f_Cb is tiny). Its jammed loop energy is negative and converged:
# -0.04538 mJ at 2k steps, -0.04526 mJ with automatic steps (4k), -0.04535 mJ at 100k.
def _generating_design():
    p = get_preset("tension")
    d = p.design.replace(mu_s=0.03949006761769247, mu_c=0.0003476243009443928,
                         v_0=3.416611073121268e-05, sigma_s=52.33077860721028,
                         alpha=0.6642672026818157, f_t=26.36123457621217)
    return d, dataclasses.replace(p.protocol, period=1.2)


@pytest.mark.xfail(strict=True, reason=(
    "a known limit of MODEL.md's backlash return limit (docs/model.md, 'The return limit when "
    "kinetic friction exceeds static'): with friction that rises with speed (sigma_s = 52 "
    "s/m) and a tiny f_Cb a scale can slide back at a higher force than it rode up at, a "
    "converged -0.045 mJ (5e-4 of peak force x stroke). The run warns and names the cause; "
    "return_limit=cone has no such effect (the next tests)"))
def test_the_backlash_law_does_not_generate_energy_with_kinetic_above_static():
    d, proto = _generating_design()
    loop = compare(d, dataclasses.replace(proto, steps_per_cycle=16000)).jammed.metrics
    assert loop.loop_energy_J >= 0.0


def test_the_generating_case_is_converged_and_small():
    d, proto = _generating_design()
    energies = [compare(d, dataclasses.replace(proto, steps_per_cycle=n)).jammed.metrics
                for n in (2000, 16000)]
    e2, e16 = (m.loop_energy_J for m in energies)
    assert e16 < 0 and e2 == pytest.approx(e16, rel=0.01)
    work = abs(energies[1].peak_force_N) * 2 * proto.amplitude
    assert -e16 < 1e-3 * work  # 5e-4 of peak force x stroke


def test_a_settled_negative_loop_does_not_blame_the_resolution():
    from scalejam_core import compare_auto

    d, proto = _generating_design()
    cmp = compare_auto(d, proto)
    assert cmp.resolution.converged
    assert cmp.warnings and not any("try more steps" in w for w in cmp.warnings)


def test_the_cone_return_limit_does_not_generate_energy_there():
    d, proto = _generating_design()
    cone = dataclasses.replace(d, options=dataclasses.replace(d.options, return_limit="cone"))
    m = compare(cone, dataclasses.replace(proto, steps_per_cycle=16000)).jammed.metrics
    assert m.loop_energy_J > 0.0


def test_the_generating_case_warns_and_names_its_cause():
    from scalejam_core import compare_auto

    d, proto = _generating_design()
    w = compare_auto(d, proto).warnings
    assert any("sigma_s > 0" in x and "return_limit=cone" in x for x in w), w
