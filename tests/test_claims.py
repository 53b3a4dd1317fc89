"""The paper's claims that MODEL.md section 10 says the text reproduces, and the validate table."""

from __future__ import annotations

import pytest

from scalejam_core import compare, get_preset
from scalejam_core.validate import validate_claims


def test_bent_module_blocks_about_0_6_newton():
    # Paper, section 4 / Fig. 6: "block up to 0.6 [N] external force for r_0 = 30 [mm]".
    p = get_preset("bending-bent")
    peak = compare(p.design, p.protocol).jammed.metrics.peak_force_N
    assert peak == pytest.approx(0.6, rel=0.15)


def test_bending_stiffness_rises_up_to_about_40_percent():
    # Paper, section 4: "it is increased up to 40% in the bending test" (elastic branch).
    ratios = [compare(p.design, p.protocol).ratios.elastic_stiffness
              for p in (get_preset("bending-straight"), get_preset("bending-bent"))]
    assert all(r > 1.0 for r in ratios)
    assert max(ratios) == pytest.approx(1.40, abs=0.10)


def test_plastic_stiffness_in_tension_is_unchanged():
    # Paper, section 4: "There is a small change in stiffness constant for tension case".
    p = get_preset("tension")
    cmp = compare(p.design, p.protocol)
    jammed_plastic = cmp.jammed.metrics.plastic_stiffness_N_per_m
    assert jammed_plastic == pytest.approx(cmp.unjammed.metrics.elastic_stiffness_N_per_m,
                                           rel=0.05)


def test_validate_says_plainly_what_does_not_reproduce():
    claims = {c.number: c for c in validate_claims(steps_per_cycle=1000)}
    assert claims[1].verdict == "reproduced"
    assert claims[2].verdict == "reproduced"
    assert claims[3].verdict == "reproduced"
    assert claims[4].verdict == "not"  # +40% blocking force in tension (MODEL.md section 10)
    assert claims[5].verdict == "partly"  # straight bending: right direction, smaller
    assert claims[6].verdict == "not"  # 350% needs the section 7 extension
    assert "cannot" in claims[4].note
    assert "input stroke" in claims[7].note


def test_antagonistic_preset_hits_its_illustrative_target():
    # MODEL.md section 7: jammed + pressurized peak = 4.5x unjammed, unpressurized (bent case).
    ant = get_preset("antagonistic")
    base = get_preset("bending-bent")
    both = compare(ant.design, ant.protocol).jammed.metrics.peak_force_N
    neither = compare(base.design, base.protocol).unjammed.metrics.peak_force_N
    assert both / neither == pytest.approx(4.5, rel=0.005)
    # and the effect is super-additive: more than the sum of either gain alone
    jam_only = compare(base.design, base.protocol).jammed.metrics.peak_force_N
    press_only = compare(ant.design.replace(f_t=0.0), ant.protocol).jammed.metrics.peak_force_N
    assert both - neither > (jam_only - neither) + (press_only - neither)
    assert "ILLUSTRATIVE" in ant.source


def test_zero_extension_coefficients_reproduce_the_paper_exactly():
    base = get_preset("bending-bent")
    pressurized = base.design.replace(pressure=50e3)  # a_k = a_s = c_int = 0 in the paper cases
    a = compare(base.design, base.protocol).jammed.force
    b = compare(pressurized, base.protocol).jammed.force
    assert (a == b).all()
