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
