"""Every --set unit into SI, and back out through changes(), a link and a parameter file, exactly.

The unit factors are written here from the units' definitions, not read from the code, so a kPa
converted x100 or a value() in metres fails (issue 21.1). Round trips compare scenarios with ==
(frozen dataclasses of floats: bitwise equality) and their digests. The mutants each test
catches are in scripts/mutate.py's issue-21 block.
"""

from __future__ import annotations

import dataclasses
import json
import math
import random
import warnings
from urllib.parse import urlsplit

import pytest
from scalejam_app.links import link_for, scenario_query

from scalejam_core.cli import main
from scalejam_core.parameters import AngleUnitWarning
from scalejam_core.paramfile import dumps, loads
from scalejam_core.scenario import Scenario, quantity, setting_names

# SI per display unit, by definition; every other unit is shown in SI.
SI_PER_UNIT = {"mm": 1e-3, "GPa": 1e9, "deg": math.pi / 180.0, "kPa": 1e3}
BASE = "bending-straight"  # the one case where every setting applies (pressure included)
# A value for the settings whose preset value is 0 (their range starts there).
FROM_ZERO = {"pressure": "50", "f_t_unjammed": "1", "a_k": "1", "a_s": "1", "c_int": "1"}
NAMES = setting_names()


def _base() -> Scenario:
    return Scenario.from_preset(BASE)


def _text(name: str) -> str:
    """A typical value in --set units: 10% above the preset's, or FROM_ZERO's."""
    if name in FROM_ZERO:
        return FROM_ZERO[name]
    if name == "cycles":
        return "2"
    return f"{_base().value(name) * 1.1:.4g}"


def _per(name: str) -> float:
    return SI_PER_UNIT.get(quantity(name).display_unit, 1.0)


def _exact_round_trips(s: Scenario) -> None:
    base = s.base()
    # changes() and apply_changes(), the reproducing command's items
    assert base.apply_changes(s.changes()) == s
    # a link: the page's address, as app/links.py builds and reads it
    url = link_for("http://127.0.0.1:8080", s.to_query())
    back, errors = Scenario.from_query(scenario_query(urlsplit(url).query))
    assert errors == [] and back == s and back.digest() == s.digest()
    # a parameter file
    again = loads(dumps(s)).scenario
    assert again == s and again.digest() == s.digest()


@pytest.mark.parametrize("name", NAMES)
def test_every_set_unit_is_converted_to_si(name):
    # catches: kpa-x100 (and any other unit's factor)
    text = _text(name)
    s = _base().with_text({name: text})
    assert s.si(name) == pytest.approx(float(text) * _per(name), rel=1e-15)
    # value() reads it back in the unit --set uses; catches: value-in-si
    assert s.value(name) == pytest.approx(float(text), rel=1e-12)


def test_the_issue_figures_in_si():
    # catches: kpa-x100 (`--set pressure=50` ran at 5 kPa), value-in-si
    s = _base().with_text({"pressure": "50", "d_s": "40", "alpha": "45", "period": "60"})
    assert s.design.load.pressure == 50_000.0  # 50 kPa = 50,000 Pa
    assert s.design.spring.d_s == pytest.approx(0.040, rel=1e-15)
    assert s.design.scales.alpha == pytest.approx(math.pi / 4, rel=1e-15)
    assert s.protocol.period == 60.0
    # Table 1 values, read back in --set units: d_s 38.2 mm, alpha 50 deg, E_s 60.7 GPa,
    # r_0 1000 mm (straight), p_max 100 kPa (the section 7 assumption)
    t = Scenario.from_preset(BASE)
    for name, table1 in (("d_s", 38.2), ("alpha", 50.0), ("E_s", 60.7), ("r_0", 1000.0),
                         ("p_max", 100.0), ("f_t", 1.5), ("amplitude", 7.5)):
        assert t.value(name) == pytest.approx(table1, rel=1e-12), name


@pytest.mark.parametrize("name", NAMES)
def test_a_typical_value_round_trips_exactly(name):
    # catches: changes-off-1e-9, link-rounds-values
    s = _base().with_text({name: _text(name)})
    assert s.changes()[name] == _text(name)  # the shortest text: what was typed
    _exact_round_trips(s)


@pytest.mark.parametrize("name", [n for n in NAMES if n != "cycles"])
def test_seventeen_digit_values_round_trip_exactly(name):
    # catches: changes-off-1e-9, link-rounds-values (a value with more than 9 digits)
    rng = random.Random(name)
    base = _base()
    for _ in range(20):
        v = base.value(name) if name not in FROM_ZERO else float(FROM_ZERO[name])
        s = base.with_values({name: v * rng.uniform(0.9, 1.1)})
        _exact_round_trips(s)


def test_steps_options_and_many_settings_round_trip_together():
    # catches: changes-off-1e-9 (several scaled settings at once, with steps and an option)
    s = (_base().with_options(return_limit="cone")
         .with_text({n: _text(n) for n in ("d_s", "alpha", "pressure", "f_t", "mu_c")})
         .with_steps(700))
    assert s.changes()["steps"] == "700" and s.changes()["option:return_limit"] == "cone"
    _exact_round_trips(s)
    _exact_round_trips(s.with_steps("auto"))


# --- saved files: the shortest text that reads back exactly (issue 21.7) ---------------------

def test_files_hold_the_shortest_text_in_set_units():
    # catches: file-values-in-si
    raw = dumps(Scenario.from_preset("tension")).decode()
    # Table 1's 38.2 mm, not 0.038200000000000005 (m)
    assert '"d_s": 38.2,' in raw and "0.038200000000000005" not in raw
    assert '"alpha": 50,' in raw and '"E_s": 60.7,' in raw and '"amplitude": 10,' in raw
    for name in NAMES:
        if name == "cycles":
            continue
        text = _text(name)
        got = json.loads(dumps(_base().with_text({name: text})))
        where = "protocol" if name in ("amplitude", "period") else "parameters"
        assert repr(got[where][name]) in (text, f"{text}.0"), name  # what was typed


def _has_mm_form(si: float) -> bool:
    """Whether some float d (mm) gives d * 1e-3 == si: such a d is within 16 ulps of si / 1e-3
    (wider than the 8 the writer searches, so this is an independent check)."""
    lo = hi = si / 1e-3
    near = [lo]
    for _ in range(16):
        lo, hi = math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)
        near += [lo, hi]
    return any(x * 1e-3 == si for x in near)


def test_a_value_with_no_exact_display_form_is_kept_in_si():
    # catches: a writer that always writes the display text (the file would not read back)
    s = Scenario.from_preset("tension")
    si = 0.0382
    while _has_mm_form(si):  # a few percent of SI floats have none; find one
        si = math.nextafter(si, 1.0)
    odd = dataclasses.replace(s, design=s.design.replace(d_s=si))
    assert json.loads(dumps(odd))["parameters"]["d_s"] == {"si": si}
    assert loads(dumps(odd)).scenario == odd
    # 0.0382 m itself has one: 38.199999999999996 mm (38.2 mm is 0.038200000000000005 m)
    exact = dataclasses.replace(s, design=s.design.replace(d_s=0.0382))
    assert json.loads(dumps(exact))["parameters"]["d_s"] == 38.199999999999996
    assert loads(dumps(exact)).scenario == exact


def test_version_2_files_in_si_read_back_the_same_scenario():
    # catches: v2-read-as-display
    s = _base().with_text({"d_s": "40", "alpha": "45", "pressure": "50", "amplitude": "6"})
    old = {"schema_version": 2, **s.to_dict()}  # what version 2 wrote: SI values
    assert loads(json.dumps(old)).scenario == s


# --- angles that look like radians warn, the same way everywhere (issue 21.7) ----------------

def test_radians_typed_as_degrees_warn_on_every_surface(tmp_path, capsys):
    # catches: no-radians-warning
    base = Scenario.from_preset("tension")
    with pytest.warns(AngleUnitWarning, match=r"alpha = 0\.8727 deg looks like .*radians"):
        s = base.with_text({"alpha": "0.8727"})
    assert s.design.scales.alpha == pytest.approx(0.8727 * math.pi / 180)  # used as given
    with pytest.warns(AngleUnitWarning, match="phi_sc"):
        Scenario.from_query("preset=tension&phi_sc=0.5236")
    doc = json.loads(dumps(base))
    doc["parameters"]["alpha"] = 0.8727
    with pytest.warns(AngleUnitWarning, match="parameters.alpha"):
        loads(json.dumps(doc))
    with pytest.warns(AngleUnitWarning, match="alpha"):
        assert main(["simulate", "tension", "--set", "alpha=0.8727", "--steps", "100",
                     "--json"]) == 0
    capsys.readouterr()


def test_degrees_do_not_warn():
    # catches: a radians check that warns for ordinary angles (e.g. "<= 90" for alpha)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = Scenario.from_preset("tension").with_text({"alpha": "50", "phi_sc": "30"})
        loads(dumps(s.with_text({"alpha": "1.6", "phi_sc": "6.3"})))  # above pi/2 and 2 pi
