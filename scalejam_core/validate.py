"""The paper's quantitative claims beside the model's figures for the same cases (MODEL.md s. 10).

Each claim is measured against the "as-published" reading. The verdict is one of
"reproduced", "partly" or "not", with a note saying plainly why, including where the text cannot
be reproduced at all; "n/a" marks a figure that is an input of the model, not a prediction, and
is counted apart. Every number in a note is computed from the runs, not typed, and so is every
word that judges one (short, over, stiffer, low). The paper is
:data:`scalejam_core.references.PAPER`; its section 4 text numbers the figures one below their
captions, and the claims cite the captions (each note says so).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Literal

from .loadcases import compare
from .parameters import Design
from .presets import get_preset
from .results import Comparison

__all__ = ["CLAIM_METRICS", "HYSTERESIS_LOW", "SMALL_CHANGE", "VERDICTS", "Claim", "claims_for",
           "hysteresis_verdict", "small_change_verdict", "state_verdicts", "summary_counts",
           "validate_claims"]

Verdict = Literal["reproduced", "partly", "not", "n/a"]
VERDICTS: tuple[Verdict, ...] = ("reproduced", "partly", "not", "n/a")

# A figure within this relative distance of the paper's reproduces it; within the wider band
# (or right in direction and order of magnitude, where stated) it partly does.
REPRODUCED_REL = 0.15
PARTLY_REL = 0.50
# "A small change in stiffness" is read as within 10% (partly: within PARTLY_REL).
SMALL_CHANGE = 0.10
# "Very low hysteresis" is read as a loop under 5% of peak force x stroke (partly: under twice
# that); a loop of half the work is plainly not low.
HYSTERESIS_LOW = 0.05
# The paper's figures the claims are judged against, each once (section 4, Figs. 4-6; section 5).
PAPER_BLOCKING_N = 0.6  # [N] the bent module blocks up to this (claim 1)
PAPER_INCREASE = 0.40  # the stiffness and blocking-force increases, +40% (claims 2, 4, 5)
PAPER_LOAD_CAPACITY = 28.6  # load capacity to initial length, no unit given (claim 8)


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


def _increase_verdict(ratio: float | None, increase: float) -> Verdict:
    """A claimed relative increase (0.40 for +40%) against a jammed/unjammed ratio.

    The increase itself is compared, not the ratio: +15% against +40% is 63% short, "not",
    where the ratios 1.15 and 1.40 would look only 18% apart. A ratio of 1 or below is no
    increase at all.
    """
    if ratio is None or ratio <= 1.0:
        return "not"
    return _rel_verdict(ratio - 1.0, increase)


def _combine(*verdicts: Verdict) -> Verdict:
    """Every figure must reproduce for "reproduced"; none does for "not"; else "partly"."""
    if all(v == "reproduced" for v in verdicts):
        return "reproduced"
    return "not" if all(v == "not" for v in verdicts) else "partly"


def small_change_verdict(ratio: float | None) -> Verdict:
    """Claim 3: a stiffness ratio within SMALL_CHANGE of 1 reproduces "a small change"."""
    if ratio is None or abs(ratio - 1.0) > PARTLY_REL:
        return "not"
    return "reproduced" if abs(ratio - 1.0) <= SMALL_CHANGE else "partly"


def hysteresis_verdict(fraction: float | None) -> Verdict:
    """Claim 9: a loop under HYSTERESIS_LOW of peak force x stroke is "very low hysteresis"."""
    if fraction is None or fraction >= 2.0 * HYSTERESIS_LOW:
        return "not"
    return "reproduced" if fraction < HYSTERESIS_LOW else "partly"


def _against(ratio: float | None, increase: float) -> str:
    """A ratio's increase against a claimed one, in words: "+15% is 63% short of +40%"."""
    claimed = f"{increase * 100:+.0f}%"
    if ratio is None:
        return f"no figure to set against {claimed}"
    if ratio <= 1.0:
        return f"{_pct(ratio)} is no increase at all against {claimed}"
    gap = (ratio - 1.0) / increase - 1.0
    if abs(gap) < 0.005:
        return f"{_pct(ratio)} matches {claimed}"
    return f"{_pct(ratio)} is {abs(gap):.0%} {'short of' if gap < 0 else 'over'} {claimed}"


def _stiffer(ratio: float | None, than: str) -> str:
    """A stiffness ratio in words: "35% stiffer than X", "as stiff as X", or that there is none."""
    if ratio is None:
        return f"not comparable with {than} (no such branch)"
    change = ratio - 1.0
    if abs(change) < 0.005:
        return f"as stiff as {than}"
    return f"{abs(change):.0%} {'stiffer' if change > 0 else 'softer'} than {than}"


def _pct(ratio: float | None) -> str:
    return "n/a" if ratio is None else f"{(ratio - 1.0) * 100:+.0f}%"


def _off(model: float, paper: float) -> str:
    return f"{(model / paper - 1) * 100:+.0f}%"


# The section 4 text numbers its figures one below their captions (the text's Fig. 3 is the
# tension caption's Fig. 4, and so on). The claims cite the captions; each note says so.
def _fig(text: int) -> str:
    return f"the section 4 text cites this as Fig. {text}, the caption numbers it Fig. {text + 1}"


def validate_claims(steps_per_cycle: int = 2000,
                    designs: Mapping[str, Design] | None = None) -> list[Claim]:
    """Run the presets and judge each claim of the paper.

    ``designs`` replaces a preset's design by name ("tension", "bending-straight",
    "bending-bent"): the verdicts and notes follow the figures of whatever is run.
    """
    runs: dict[str, Comparison] = {}
    presets = {n: get_preset(n) for n in ("tension", "bending-straight", "bending-bent")}
    unknown = sorted(set(designs or {}) - set(presets))
    if unknown:
        raise ValueError(f"designs: {', '.join(map(repr, unknown))} is not one of "
                         f"{', '.join(presets)}")
    presets = {n: replace(p, design=(designs or {}).get(n, p.design))
               for n, p in presets.items()}
    for name, p in presets.items():
        runs[name] = compare(p.design, replace(p.protocol, steps_per_cycle=steps_per_cycle))
    ten, bs, bb = runs["tension"], runs["bending-straight"], runs["bending-bent"]
    claims: list[Claim] = []

    bent = bb.jammed.metrics
    f_peak, f_break = bent.peak_force_N, bent.break_force_N
    v_peak = _rel_verdict(f_peak, PAPER_BLOCKING_N)
    v_break = "not" if f_break is None else _rel_verdict(f_break, PAPER_BLOCKING_N)
    break_text = ("no break" if f_break is None
                  else f"break {f_break:.3f} N ({_off(f_break, PAPER_BLOCKING_N)})")
    claims.append(Claim(
        1, "the scales fix the module bent to r_0 = 30 mm and block up to 0.6 N",
        "section 4, Fig. 6", "0.6 N",
        f"peak {f_peak:.3f} N ({_off(f_peak, PAPER_BLOCKING_N)}) at the imposed stroke "
        f"{2e3 * presets['bending-bent'].protocol.amplitude:g} mm; {break_text} (jammed, "
        "bending-bent)",
        _combine(v_peak, v_break),
        "'block' can mean the force at the stroke the test imposed (the peak, which grows "
        "with the stroke) or the force at which the scales start to slip (the break); the "
        f"peak is {v_peak}, the break {v_break}; {_fig(5)}"))

    el = [r.ratios.elastic_stiffness for r in (bs, bb)]
    pl = [r.ratios.plastic_stiffness for r in (bs, bb)]
    best = max((v for v in el if v is not None), default=None)
    best_pl = max((v for v in pl if v is not None), default=None)
    plastic = ("has no ratio to compare" if best_pl is None or best is None
               else "is softer" if best_pl < best else "is stiffer" if best_pl > best
               else "is as stiff")
    claims.append(Claim(
        2, "bending stiffness increases up to 40% when jammed", "section 4, Figs. 5-6",
        "up to +40%",
        f"elastic branch {_pct(el[0])} straight, {_pct(el[1])} bent",
        _increase_verdict(best, PAPER_INCREASE),
        "on the elastic (pre-break) branch, the larger of the two cases: "
        f"{_against(best, PAPER_INCREASE)}; "
        f"the plastic branch {plastic} ({_pct(pl[0])} straight, {_pct(pl[1])} bent); "
        f"for the straight module {_fig(4)}"))

    change = ten.ratios.plastic_stiffness  # the one definition (results.Ratios)
    v = small_change_verdict(change)
    after = ("the scales carry a near-constant force, so only the spring's rate remains"
             if v == "reproduced" else
             "the scales' force still changes while they slip" if change is not None else
             "the jammed run does not break")
    claims.append(Claim(
        3, "a small change in stiffness constant in tension", "section 4, Fig. 4",
        "small change", f"plastic branch {_pct(change)} (jammed plastic / unjammed loading)", v,
        f"after the break the jammed chain is {_stiffer(change, 'the bare sheath')}: {after}; "
        f"on the elastic branch it is {_stiffer(ten.ratios.elastic_stiffness, 'the sheath')}; "
        "'small' is "
        f"read as within {SMALL_CHANGE:.0%} (partly within {PARTLY_REL:.0%}); {_fig(3)}"))

    r_t = ten.ratios.peak_force
    spring_peak = ten.unjammed.metrics.peak_force_N
    scales_part = ten.jammed.metrics.peak_force_N - spring_peak
    f_t = presets["tension"].design.load.f_t
    v = _increase_verdict(r_t, PAPER_INCREASE)
    share = "" if spring_peak == 0.0 else f", {scales_part / spring_peak:.2g} times"
    source = ("so the figure cannot be reproduced from the text" if v != "reproduced" else
              "so the agreement may be by chance")
    claims.append(Claim(
        4, "40% increase in blocking force in tension", "section 4, Fig. 4", "+40%",
        f"{_pct(r_t)} (peak force, {f_t:g} N wire tension)", v,
        f"{_against(r_t, PAPER_INCREASE)}: with {f_t:g} N wire tension the scales add "
        f"{scales_part:.2f} N "
        f"at the peak{share} the spring's {spring_peak:.2f} N; the paper says its parameters "
        f"were 'modified' per experiment, {source}; {_fig(3)}"))

    r_b = bs.ratios.peak_force
    k_b = presets["bending-straight"].design.module.k_B
    module_share = bs.unjammed.metrics.peak_force_N / bs.jammed.metrics.peak_force_N
    gap = None if r_b is None else r_b - 1.4
    why = ("jamming does not raise the peak force here" if r_b is None or r_b <= 1.0 else
           "right direction, smaller than measured, because the unjammed sheath and the "
           f"module (k_B = {k_b:g} N/m) already carry {module_share:.0%} of the jammed force"
           if gap is not None and gap < 0 else "right direction, larger than measured"
           if gap is not None and gap > 0 else "right direction, as measured")
    claims.append(Claim(
        5, "40% increase in blocking force in bending", "section 4, Fig. 5", "+40%",
        f"{_pct(r_b)} straight, {_pct(bb.ratios.peak_force)} bent (peak force)",
        _increase_verdict(r_b, PAPER_INCREASE),
        "judged on the straight module, the case the text cites; the increase is compared "
        f"with 40%, so {_against(r_b, PAPER_INCREASE)}: {why}; {_fig(4)}"))

    claims.append(Claim(
        6, "up to 350% increase in stiffness and blocking force, antagonistic",
        "section 4, Fig. 7", "+350%", "no figure from the paper's model", "not",
        "the paper gives no pressure model; the 'antagonistic' preset is an illustrative "
        "extension (MODEL.md section 7) whose coefficients were chosen to give +350%, so it "
        f"cannot confirm the figure; {_fig(6)}"))

    straight = presets["bending-straight"]
    l_s0 = straight.design.spring.l_s0
    stroke = 2 * straight.protocol.amplitude / l_s0
    claims.append(Claim(
        7, "deformation rate dx/l_s0 = 0.428 in bending", "section 5", "0.428",
        f"{stroke:.3f} (2 a / l_s0 = {2e3 * straight.protocol.amplitude:g} mm / "
        f"{l_s0 * 1e3:g} mm)", "n/a",
        "this is the input stroke of the straight-bending test, not a prediction of the "
        "model, so it is counted apart"))

    cap = bs.jammed.metrics.peak_force_N / l_s0
    claims.append(Claim(
        8, "load capacity to initial length 28.6 in the linear region", "section 5",
        "28.6 (no unit given)",
        f"{cap:.1f} N/m (jammed peak force / l_s0, straight bending)",
        _rel_verdict(cap, PAPER_LOAD_CAPACITY),
        "the paper gives neither the unit nor which force it divides; "
        "reading it as the jammed straight case's peak force in N over l_s0 in m (N/m) is ours"))

    jm = ten.jammed.metrics
    loop, work = jm.loop_energy_J, jm.peak_force_N * jm.peak_displacement_m
    fraction = loop / work if work > 0.0 else None
    v = hysteresis_verdict(fraction)
    shown = "of no work (no peak force x stroke)" if fraction is None else (
        f"{fraction * 100:.1f}% of peak force x stroke")
    loop_why = ("riding up a flank stores energy in the wire that sliding back returns, so "
                "little is lost" if v == "reproduced" else
                f"the faces dissipate {shown}, more than riding up a flank stores and sliding "
                "back returns")
    claims.append(Claim(
        9, "very low hysteresis of the jagged scales", "sections 1-2, 6", "low (qualitative)",
        f"loop energy {loop * 1e3:.2f} mJ, {shown} (tension)", v,
        f"{loop_why}; 'low' is read as under {HYSTERESIS_LOW:.0%} of peak force x stroke "
        f"(partly under {2 * HYSTERESIS_LOW:.0%})"))
    return claims


def summary_counts(claims: list[Claim]) -> str:
    """E.g. "3 reproduced, 2 partly, 3 not; 1 n/a (an input of the model, not a prediction)."."""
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


# The metrics-table rows (results.METRIC_ROWS fields) of the claims one load case's comparison
# decides (:func:`state_verdicts`); claims 6 and 7 have no model figure to judge.
CLAIM_METRICS: dict[int, tuple[str, ...]] = {
    1: ("peak_force_N", "break_force_N"), 2: ("elastic_stiffness_N_per_m",),
    3: ("plastic_stiffness_N_per_m",), 4: ("peak_force_N",), 5: ("peak_force_N",),
    8: ("peak_force_N",), 9: ("loop_energy_J",)}


def state_verdicts(preset: str, cmp: Comparison, l_s0: float) -> dict[int, Verdict]:
    """The verdicts of the claims about ``preset`` in :data:`CLAIM_METRICS`, judged on ``cmp``
    alone (one explored state; ``l_s0`` its spring's length [m], for claim 8), by the same
    rules as :func:`validate_claims`. Claims 2 and 5, which that judges over both bending
    cases or on the straight one, are judged here on this case; no model is run."""
    m, r = cmp.jammed.metrics, cmp.ratios
    work = m.peak_force_N * m.peak_displacement_m
    judged: dict[int, Verdict] = {
        1: _combine(_rel_verdict(m.peak_force_N, PAPER_BLOCKING_N), "not" if m.break_force_N is None
                    else _rel_verdict(m.break_force_N, PAPER_BLOCKING_N)),
        2: _increase_verdict(r.elastic_stiffness, PAPER_INCREASE),
        3: small_change_verdict(r.plastic_stiffness),
        4: _increase_verdict(r.peak_force, PAPER_INCREASE),
        5: _increase_verdict(r.peak_force, PAPER_INCREASE),
        8: _rel_verdict(m.peak_force_N / l_s0, PAPER_LOAD_CAPACITY),
        9: hysteresis_verdict(m.loop_energy_J / work if work > 0.0 else None)}
    return {n: v for n, v in judged.items() if preset in _CLAIM_PRESETS[n]}
