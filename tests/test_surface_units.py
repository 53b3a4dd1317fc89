"""Units through the public surface: metric rows, the simulate table and compare's ratios.

Each display value is checked against its SI value with a unit table written here, not read from
the code (issue 21.1): a row printed in N under an "mN" label, or compare's B/A columns showing
A/B, fails. The mutants each test catches are in scripts/mutate.py's issue-21 block.
"""

from __future__ import annotations

import dataclasses
import json
import re

import pytest

from scalejam_core import compare, get_preset
from scalejam_core.cli import main
from scalejam_core.results import metric_rows

# SI per display unit, by the definition of each prefix (mN = 1e-3 N, mm = 1e-3 m, mJ = 1e-3 J).
SI_PER_UNIT = {"N": 1.0, "mN": 1e-3, "mm": 1e-3, "mJ": 1e-3, "N/m": 1.0, "": 1.0}
# The SI unit a Metrics field is in, from its name (MODEL.md section 8).
SI_UNIT = {"_N": "N", "_m": "m", "_J": "J", "_N_per_m": "N/m"}
# The words each metric is printed under (simulate's and compare's tables).
LABELS = {"wire_tension_N": "wire tension", "peak_force_N": "peak force",
          "break_force_N": "break force", "break_displacement_m": "break displacement",
          "elastic_stiffness_N_per_m": "elastic stiffness",
          "plastic_stiffness_N_per_m": "plastic stiffness",
          "secant_stiffness_N_per_m": "secant stiffness", "loop_energy_J": "loop energy",
          "end_force_N": "end force", "self_locking": "self-locking faces"}


def _si_unit(key: str) -> str:
    for suffix in ("_N_per_m", "_N", "_m", "_J"):
        if key.endswith(suffix):
            return SI_UNIT[suffix]
    return ""


def run(capsys, *argv: str) -> str:
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == 0, err
    return out


@pytest.fixture(scope="module")
def comparisons():
    out = {}
    for name in ("tension", "bending-bent"):
        p = get_preset(name)
        out[name] = compare(p.design, dataclasses.replace(p.protocol, steps_per_cycle=500))
    return out


@pytest.mark.parametrize("name", ["tension", "bending-bent"])
def test_every_metric_row_is_its_si_value_in_the_unit_it_names(comparisons, name):
    # catches: break-force-row-in-N (and any other row's factor)
    cmp = comparisons[name]
    rows = metric_rows(cmp)
    assert {r.key for r in rows} >= {"peak_force_N", "break_force_N", "loop_energy_J"}
    for r in rows:
        si_unit = _si_unit(r.key)
        assert r.unit in (si_unit, f"m{si_unit}"), (r.key, r.unit)
        per = SI_PER_UNIT[r.unit]
        assert r.scale == pytest.approx(1.0 / per, rel=1e-15), r.key
        for run_, shown in ((cmp.jammed, r.jammed), (cmp.unjammed, r.unjammed)):
            si = getattr(run_.metrics, r.key)
            if si is None or isinstance(si, bool):
                assert shown == si, r.key
            else:
                assert shown * per == pytest.approx(si, rel=1e-12), r.key


def test_the_tension_break_force_row_is_about_1189_mN(comparisons):
    # catches: break-force-row-in-N. The figure: 1.189 N shown as 1.189 "mN".
    row = {r.key: r for r in metric_rows(comparisons["tension"])}["break_force_N"]
    assert row.unit == "mN"
    assert 1000.0 < row.jammed < 1400.0


def _table(out: str) -> dict[str, tuple[str, list[str]]]:
    """A text table's rows by label without its unit: (unit, cells)."""
    rows = {}
    for line in out.splitlines():
        parts = re.split(r"\s{2,}", line.strip())
        if len(parts) >= 2:
            label = re.fullmatch(r"(.*?)(?: \[(.*)\])?", parts[0])
            assert label is not None
            rows[label.group(1)] = (label.group(2) or "", parts[1:])
    return rows


@pytest.mark.parametrize("preset", ["tension", "bending-bent"])
def test_simulate_table_shows_the_json_metrics_in_the_units_it_names(capsys, preset):
    # catches: break-force-row-in-N
    doc = json.loads(run(capsys, "simulate", preset, "--steps", "500", "--json"))
    table = _table(run(capsys, "simulate", preset, "--steps", "500"))
    checked = 0
    for key, si in doc["jammed"].items():
        unit, cells = table[LABELS[key]]
        if si is None or isinstance(si, bool):
            assert cells[0] == ("-" if si is None else str(si).lower()), key
            continue
        digits = 3 if key == "end_force_N" else 4
        assert float(cells[0]) * SI_PER_UNIT[unit] == pytest.approx(
            si, rel=0.6 * 10 ** (1 - digits)), key
        checked += 1
    assert checked >= 7


@pytest.fixture(scope="module")
def two_files(tmp_path_factory):
    """Parameter files A (the tension preset) and B (half the wire tension), 500 steps."""
    folder = tmp_path_factory.mktemp("compare")
    a, b = folder / "a.json", folder / "b.json"
    for path, sets in ((a, []), (b, ["--set", "f_t=5", "--set", "d_s=45"])):
        assert main(["simulate", "tension", "--steps", "500", *sets,
                     "--save-params", str(path), "--json"]) == 0
    return a, b


def _over(a, b):
    """B/A by hand: None where either is missing, a flag, or A is 0."""
    if a is None or b is None or isinstance(a, bool) or isinstance(b, bool) or a == 0:
        return None
    return b / a


def test_compare_json_vs_first_is_each_design_over_the_first(capsys, two_files):
    # catches: compare-vs-first-inverted
    capsys.readouterr()
    doc = json.loads(run(capsys, "compare", *map(str, two_files), "--json"))
    a, b = doc["designs"]
    flat = {}
    for d in (a, b):
        flat[d["name"]] = {**{f"jammed_{k}": v for k, v in d["jammed"].items()},
                           **{f"unjammed_{k}": v for k, v in d["unjammed"].items()},
                           **{f"ratio_{k}": v for k, v in d["ratios"].items()}}
    assert set(doc["vs_first"]["B"]) == set(flat["B"])
    far = 0
    for key, got in doc["vs_first"]["B"].items():
        want = _over(flat["A"][key], flat["B"][key])
        assert got == want, key
        far += want is not None and abs(want - 1.0) > 0.1
        if want is not None:
            assert doc["vs_first"]["A"][key] == 1.0, key
    assert far >= 3  # the check can tell B/A from A/B


def test_compare_table_b_over_a_column_is_b_over_a(capsys, two_files):
    # catches: compare-columns-A-over-B
    capsys.readouterr()
    doc = json.loads(run(capsys, "compare", *map(str, two_files), "--json"))
    out = run(capsys, "compare", *map(str, two_files))
    header = next(line for line in out.splitlines() if line.split() == ["A", "B", "B/A"])
    assert header.index("B/A") > header.index("B")  # the third column is B/A
    table = _table(out)
    a, b = doc["designs"]
    far = 0
    for tag in ("jammed", "unjammed"):
        for key in ("peak_force_N", "break_force_N", "elastic_stiffness_N_per_m",
                    "loop_energy_J", "wire_tension_N"):
            cells = table[f"{tag} {LABELS[key]}"][1]
            want = _over(a[tag][key], b[tag][key])
            if want is None:
                assert cells[2] == "-", (tag, key)
                continue
            assert float(cells[2]) == pytest.approx(want, rel=6e-4), (tag, key)
            far += abs(want - 1.0) > 0.1
    for key in ("peak_force", "elastic_stiffness"):
        cell = table[f"jammed/unjammed {key.replace('_', ' ')}"][1][2]
        assert float(cell) == pytest.approx(_over(a["ratios"][key], b["ratios"][key]),
                                            rel=6e-4), key
    assert far >= 3
