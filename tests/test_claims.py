"""The paper's claims that MODEL.md section 10 says the text reproduces, and the validate table."""

from __future__ import annotations

import dataclasses

import pytest

from scalejam_core import compare, get_preset
from scalejam_core.validate import summary_counts, validate_claims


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
    # claim 1: the peak at the imposed stroke reproduces 0.6 N, the break force does not
    assert claims[1].verdict == "partly"
    assert "break 0.387 N (-35%)" in claims[1].model and "peak 0.652 N (+9%)" in claims[1].model
    assert claims[2].verdict == "reproduced"
    assert claims[3].verdict == "reproduced"
    assert claims[4].verdict == "not"  # +40% blocking force in tension (MODEL.md section 10)
    assert claims[5].verdict == "not"  # straight bending: +15% is 63% short of +40%
    assert claims[6].verdict == "not"  # 350% needs the section 7 extension
    assert claims[7].verdict == "n/a"  # the input stroke 15 mm / 35 mm, not a prediction
    assert "cannot" in claims[4].note
    assert "input stroke" in claims[7].note
    assert summary_counts(list(claims.values())) == (
        "3 reproduced, 2 partly, 3 not; 1 n/a (an input of the model, not a prediction).")


def test_validate_uses_the_one_plastic_ratio():
    p = get_preset("tension")
    cmp = compare(p.design, dataclasses.replace(p.protocol, steps_per_cycle=1000))
    claim = validate_claims(steps_per_cycle=1000)[2]
    assert claim.number == 3
    assert f"{(cmp.ratios.plastic_stiffness - 1) * 100:+.0f}%" in claim.model


def test_validate_notes_are_computed_and_say_what_is_ours():
    claims = {c.number: c for c in validate_claims(steps_per_cycle=1000)}
    p = get_preset("tension")
    cmp = compare(p.design, dataclasses.replace(p.protocol, steps_per_cycle=1000))
    spring = cmp.unjammed.metrics.peak_force_N
    scales = cmp.jammed.metrics.peak_force_N - spring
    assert f"scales add {scales:.2f} N" in claims[4].note
    assert f"spring's {spring:.2f} N" in claims[4].note
    # the paper gives 28.6 without a unit: the unit is our reading, and says so
    assert claims[8].paper == "28.6 (no unit given)"
    assert "is ours" in claims[8].note
    # the section 4 text numbers its figures one below the captions; the notes say so
    for n, text_fig in ((1, 5), (4, 3), (5, 4), (6, 6)):
        assert f"cites this as Fig. {text_fig}, the caption numbers it Fig. {text_fig + 1}" \
            in claims[n].note, n


@pytest.mark.parametrize(("ratio", "verdict"), [
    (1.40, "reproduced"), (1.46, "reproduced"), (1.30, "partly"), (1.15, "not"),
    (1.0, "not"), (0.8, "not"), (2.0, "not"), (None, "not")])
def test_an_increase_is_judged_on_the_increase(ratio, verdict):
    from scalejam_core.validate import _increase_verdict

    assert _increase_verdict(ratio, 0.40) == verdict
