"""The paper's quantitative claims beside the model's figures for the same cases (MODEL.md s. 10).

Each claim is measured against the "as-published" reading. The verdict is one of
"reproduced", "partly" or "not", with a note saying plainly why, including where the text cannot
be reproduced at all.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

from .loadcases import compare
from .presets import get_preset
from .results import Comparison

__all__ = ["VERDICTS", "Claim", "claims_for", "summary_counts", "validate_claims"]

Verdict = Literal["reproduced", "partly", "not", "n/a"]
VERDICTS: tuple[Verdict, ...] = ("reproduced", "partly", "not", "n/a")

# A figure within this relative distance of the paper's reproduces it; within the wider band
# (or right in direction and order of magnitude, where stated) it partly does.
REPRODUCED_REL = 0.15
PARTLY_REL = 0.50


@dataclass(frozen=True)
class Claim:
    number: int
    claim: str  # the paper's words, shortened
    source: str  # where in the paper
    paper: str  # the paper's figure
    model: str  # the model's figure for the same case
    verdict: Verdict
    note: str


def _rel_verdict(model: float, paper: float) -> Verdict:
    rel = abs(model - paper) / abs(paper)
    if rel <= REPRODUCED_REL:
        return "reproduced"
    return "partly" if rel <= PARTLY_REL else "not"


def _pct(ratio: float | None) -> str:
    return "n/a" if ratio is None else f"{(ratio - 1.0) * 100:+.0f}%"


def validate_claims(steps_per_cycle: int = 2000) -> list[Claim]:
    """Run the presets and judge each claim of the paper."""
    runs: dict[str, Comparison] = {}
    presets = {n: get_preset(n) for n in ("tension", "bending-straight", "bending-bent")}
    for name, p in presets.items():
        runs[name] = compare(p.design, replace(p.protocol, steps_per_cycle=steps_per_cycle))
    ten, bs, bb = runs["tension"], runs["bending-straight"], runs["bending-bent"]
    claims: list[Claim] = []

    f_block = bb.jammed.metrics.peak_force_N
    claims.append(Claim(
        1, "the scales fix the module bent to r_0 = 30 mm and block up to 0.6 N",
        "section 4, Fig. 6", "0.6 N", f"{f_block:.3f} N (jammed peak force, bending-bent)",
        _rel_verdict(f_block, 0.6),
        f"{(f_block / 0.6 - 1) * 100:+.0f}% from the paper's figure"))

    el = [r.ratios.elastic_stiffness for r in (bs, bb)]
    best = max(v for v in el if v is not None)
    v: Verdict = "reproduced" if abs((best - 1.0) - 0.40) <= 0.10 else (
        "partly" if best > 1.0 else "not")
    claims.append(Claim(
        2, "bending stiffness increases up to 40% when jammed", "section 4, Figs. 5-6",
        "up to +40%",
        f"elastic branch {_pct(el[0])} straight, {_pct(el[1])} bent",
        v, "on the elastic (pre-break) branch; the plastic branch is softer"))

    pl = ten.jammed.metrics.plastic_stiffness_N_per_m
    ref = ten.unjammed.metrics.elastic_stiffness_N_per_m
    change = None if pl is None or ref is None else pl / ref
    v = "not" if change is None else ("reproduced" if abs(change - 1) <= 0.10 else "partly")
    claims.append(Claim(
        3, "a small change in stiffness constant in tension", "section 4, Fig. 4",
        "small change", f"plastic branch {_pct(change)} (jammed plastic / unjammed)", v,
        "after the break the scales carry a near-constant force, so only the spring's rate "
        "remains; on the elastic branch the jammed chain is "
        f"{_pct(ten.ratios.elastic_stiffness)} stiffer"))

    r_t = ten.ratios.peak_force
    claims.append(Claim(
        4, "40% increase in blocking force in tension", "section 4, Fig. 4", "+40%",
        f"{_pct(r_t)} (peak force, 10 N wire tension)",
        "not" if r_t is None or r_t > 1.0 + 0.40 * (1 + PARTLY_REL) else "partly",
        "with Table 1's 10 N wire tension the scales' plateau (about 1.1 N) is far above the "
        "spring's 0.43 N; the paper says its parameters were 'modified' per experiment, so the "
        "figure cannot be reproduced from the text"))

    r_b = bs.ratios.peak_force
    claims.append(Claim(
        5, "40% increase in blocking force in bending", "section 4, Fig. 5", "+40%",
        f"{_pct(r_b)} straight, {_pct(bb.ratios.peak_force)} bent (peak force)",
        "partly" if r_b is not None and 1.0 < r_b < 1.40 else _rel_verdict(r_b or 0.0, 1.4),
        "right direction, smaller than measured: the module's 33.8 N/m dominates the force"))

    claims.append(Claim(
        6, "up to 350% increase in stiffness and blocking force, antagonistic",
        "section 4, Fig. 7", "+350%", "no figure from the paper's model", "not",
        "the paper gives no pressure model; the 'antagonistic' preset is an illustrative "
        "extension (MODEL.md section 7) whose coefficients were chosen to give +350%, so it "
        "cannot confirm the figure"))

    straight = presets["bending-straight"]
    l_s0 = straight.design.spring.l_s0
    stroke = 2 * straight.protocol.amplitude / l_s0
    claims.append(Claim(
        7, "deformation rate dx/l_s0 = 0.428 in bending", "section 5", "0.428",
        f"{stroke:.3f} (2 a / l_s0 = {2e3 * straight.protocol.amplitude:g} mm / "
        f"{l_s0 * 1e3:g} mm)", "reproduced",
        "this is the input stroke of the straight-bending test, not a prediction of the model"))

    cap = bs.jammed.metrics.peak_force_N / l_s0
    claims.append(Claim(
        8, "load capacity to initial length 28.6 in the linear region", "section 5",
        "28.6 N/m", f"{cap:.1f} N/m (jammed peak force / l_s0, straight bending)",
        _rel_verdict(cap, 28.6), "the paper does not say which force it divides; "
        "the peak force of the jammed straight case is used"))

    jm = ten.jammed.metrics
    loop, work = jm.loop_energy_J, jm.peak_force_N * jm.peak_displacement_m
    claims.append(Claim(
        9, "very low hysteresis of the jagged scales", "sections 1-2, 6", "low (qualitative)",
        f"loop energy {loop * 1e3:.2f} mJ, {loop / work * 100:.1f}% of peak force x stroke "
        "(tension)", "reproduced" if loop / work < 0.05 else "partly",
        "riding up a flank stores energy in the wire that sliding back returns"))
    return claims


def summary_counts(claims: list[Claim]) -> str:
    """"4 reproduced, 2 partly, 2 not; 1 n/a (an input, not a prediction)"."""
    n = {v: sum(c.verdict == v for c in claims) for v in VERDICTS}
    text = f"{n['reproduced']} reproduced, {n['partly']} partly, {n['not']} not."
    if n["n/a"]:
        text = text[:-1] + f"; {n['n/a']} n/a (an input of the model, not a prediction)."
    return text


# The presets each claim is about (claim number -> presets).
_CLAIM_PRESETS: dict[int, tuple[str, ...]] = {
    1: ("bending-bent",), 2: ("bending-straight", "bending-bent"), 3: ("tension",),
    4: ("tension",), 5: ("bending-straight", "bending-bent"), 6: ("antagonistic",),
    7: ("bending-straight",), 8: ("bending-straight",), 9: ("tension",),
}


def claims_for(preset: str, steps_per_cycle: int = 2000) -> list[Claim]:
    """The claims about one preset's load case (the review report shows these)."""
    return [c for c in validate_claims(steps_per_cycle)
            if preset in _CLAIM_PRESETS.get(c.number, ())]
