"""validate's verdicts at both sides of every threshold, and with perturbed presets (issue 21.3).

Every verdict must be able to reach "not", and every note must follow the figure it describes:
the notes are checked against figures computed here from compare(), not against the notes' own
numbers. The mutants each test catches are in scripts/mutate.py's issue-21 block.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from scalejam_core import compare, get_preset
from scalejam_core.cli import main
from scalejam_core.validate import (
    HYSTERESIS_LOW,
    SMALL_CHANGE,
    hysteresis_verdict,
    small_change_verdict,
    validate_claims,
)

STEPS = 500
EPS = 1e-6


@pytest.mark.parametrize(("fraction", "verdict"), [
    (0.0, "reproduced"), (0.05 - EPS, "reproduced"), (0.05 + EPS, "partly"),
    (0.10 - EPS, "partly"), (0.10 + EPS, "not"), (0.975, "not"), (None, "not")])
def test_hysteresis_at_both_sides_of_each_edge(fraction, verdict):
    # catches: hysteresis-5-to-50, claim9-never-not
    assert hysteresis_verdict(fraction) == verdict


@pytest.mark.parametrize(("ratio", "verdict"), [
    (1.0, "reproduced"), (1.10 - EPS, "reproduced"), (1.10 + EPS, "partly"),
    (0.90 + EPS, "reproduced"), (0.90 - EPS, "partly"), (1.50 - EPS, "partly"),
    (1.50 + EPS, "not"), (0.50 + EPS, "partly"), (0.50 - EPS, "not"), (None, "not")])
def test_small_change_at_both_sides_of_each_edge(ratio, verdict):
    # catches: small-change-10-to-30
    assert small_change_verdict(ratio) == verdict


@pytest.mark.parametrize(("model", "verdict"), [
    (1.15 - EPS, "reproduced"), (1.15 + EPS, "partly"), (0.85 + EPS, "reproduced"),
    (0.85 - EPS, "partly"), (1.50 - EPS, "partly"), (1.50 + EPS, "not"),
    (0.50 + EPS, "partly"), (0.50 - EPS, "not")])
def test_relative_verdict_at_both_sides_of_each_edge(model, verdict):
    # catches: a moved REPRODUCED_REL (0.15) or PARTLY_REL (0.50), or < for <=
    from scalejam_core.validate import _rel_verdict

    assert _rel_verdict(model, 1.0) == verdict


def _cmp(name: str, **changes: float):
    p = get_preset(name)
    return compare(p.design.replace(**changes),
                   dataclasses.replace(p.protocol, steps_per_cycle=STEPS))


def _claims(**designs):
    return {c.number: c for c in validate_claims(STEPS, {
        k.replace("_", "-"): get_preset(k.replace("_", "-")).design.replace(**v)
        for k, v in designs.items()})}


FLAT = {"alpha": math.pi / 2, "mu_s": 1.0, "mu_c": 1.0, "sigma_s": 0.0}


def test_flat_faces_with_mu_1_are_not_low_hysteresis():
    # The issue: a loop near peak x stroke was scored "partly" for "very low hysteresis".
    # catches: hysteresis-5-to-50, claim9-never-not
    jm = _cmp("tension", **FLAT).jammed.metrics
    fraction = jm.loop_energy_J / (jm.peak_force_N * jm.peak_displacement_m)
    assert fraction > 0.9  # friction at mu = 1 on flat faces: nearly all the work is lost
    claim = _claims(tension=FLAT)[9]
    assert claim.verdict == "not"
    assert f"{fraction * 100:.1f}% of peak force x stroke" in claim.model
    assert "dissipate" in claim.note and "little is lost" not in claim.note
    preset = _claims()[9]
    assert preset.verdict == "reproduced" and "little is lost" in preset.note


def test_claim_5_note_follows_its_figure():
    # catches: note-always-short
    # k_B = 0: the straight module's increase is over +40%, not short of it (the issue's
    # "+74% is 85% short: right direction").
    r = _cmp("bending-straight", k_B=0.0).ratios.peak_force
    note = _claims(bending_straight={"k_B": 0.0})[5].note
    assert r - 1.0 > 0.40
    assert f"{(r - 1) * 100:+.0f}% is {(r - 1) / 0.4 - 1:.0%} over +40%" in note
    assert "short" not in note and "larger than measured" in note
    # the preset: short, and the module's share of the jammed force is computed
    base = _cmp("bending-straight")
    r = base.ratios.peak_force
    share = base.unjammed.metrics.peak_force_N / base.jammed.metrics.peak_force_N
    note = _claims()[5].note
    assert f"{(r - 1) * 100:+.0f}% is {1 - (r - 1) / 0.4:.0%} short of +40%" in note
    assert f"already carry {share:.0%} of the jammed force" in note


def test_no_wire_tension_is_no_increase_and_says_so():
    # catches: note-always-short's kin, a fixed "right direction" (the issue's +0% at f_t = 0)
    # f_t = 0: +0% is no increase, never "right direction"
    claims = _claims(tension={"f_t": 0.0}, bending_straight={"f_t": 0.0},
                     bending_bent={"f_t": 0.0})
    for n in (2, 4, 5):
        assert claims[n].verdict == "not", n
        assert "no increase at all" in claims[n].note, n
        assert "right direction" not in claims[n].note, n
    assert claims[3].verdict == "not"  # no break, no plastic branch: nothing small about it


def test_claim_4_words_follow_the_scales_share():
    # catches: a fixed "far above the spring's" (at f_t = 0.5 N the scales add less)
    cmp = _cmp("tension")
    spring = cmp.unjammed.metrics.peak_force_N
    scales = cmp.jammed.metrics.peak_force_N - spring
    note = _claims()[4].note
    assert f"scales add {scales:.2f} N at the peak, {scales / spring:.2g} times the spring's" \
        in note
    low = _cmp("tension", f_t=0.5)
    spring, scales = (low.unjammed.metrics.peak_force_N,
                      low.jammed.metrics.peak_force_N - low.unjammed.metrics.peak_force_N)
    assert scales < spring  # not "far above" here
    assert f"{scales / spring:.2g} times the spring's" in _claims(tension={"f_t": 0.5})[4].note


def test_every_judged_claim_can_reach_not():
    # catches: claim9-never-not (and any verdict fixed to one value)
    reached: dict[int, set[str]] = {}
    for designs in ({}, {"tension": FLAT}, {"bending_straight": {"k_B": 0.0}},
                    {"tension": {"f_t": 0.0}, "bending_straight": {"f_t": 0.0}},
                    {"bending_bent": {"k_B": 300.0}}):
        for n, c in _claims(**designs).items():
            reached.setdefault(n, set()).add(c.verdict)
    for n, verdicts in reached.items():
        if n != 7:  # the input stroke: n/a, an input of the model
            assert "not" in verdicts, (n, verdicts)
    assert "reproduced" in reached[9] and "reproduced" in reached[3]


def test_validate_out_of_range_steps_is_one_line_exit_2(capsys):
    # catches: validate-steps-traceback
    for steps in ("2000000", "3"):
        code = main(["validate", "--steps", steps])
        out, err = capsys.readouterr()
        assert code == 2 and out == ""
        assert err.count("\n") == 1 and err.startswith(f"scalejam: error: --steps {steps}: ")
        assert "must be in [8, 1e+06]" in err


def test_the_thresholds_are_the_documented_readings():
    # last, so that -x (scripts/mutate.py) reports the behaviour tests above first.
    # "'low' is read as under 5%", "'small' is read as within 10%" (the notes and docs/model.md)
    assert HYSTERESIS_LOW == 0.05 and SMALL_CHANGE == 0.10
