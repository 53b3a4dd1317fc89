"""Parameter metadata, validation messages, presets and options."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from scalejam_core import ModelOptions, SinusoidProtocol, get_preset, list_presets
from scalejam_core.options import READINGS, options_for_reading
from scalejam_core.parameters import iter_quantities, parameter_index
from scalejam_core.presets import PRESET_NAMES


def test_flat_names_are_unique_and_documented():
    names = [n for _, n, _ in iter_quantities()]
    assert len(names) == len(set(names)) == len(parameter_index())
    for _, _, q in iter_quantities():
        assert q.unit is not None and q.source and q.description
        assert q.source.startswith(("Table 1", "assumption", "MODEL.md", "Table 1/"))


@pytest.mark.parametrize(("field", "value", "needle"), [
    ("d_s", -0.001, "spring.d_s = -0.001 m"),
    ("d_s", 0.0, "spring.d_s"),
    ("w", math.nan, "spring.w = nan is not finite"),
    ("h", math.inf, "spring.h = inf is not finite"),
    ("n_c", "three", "spring.n_c = 'three' is not a number"),
])
def test_spring_errors_name_field_value_and_range(field, value, needle):
    base = get_preset("tension").design.spring
    with pytest.raises(ValueError, match=r"valid range|must be in") as e:
        dataclasses.replace(base, **{field: value})
    assert needle in str(e.value)


def test_alpha_range_is_0_to_90_degrees():
    base = get_preset("tension").design.scales
    dataclasses.replace(base, alpha=math.pi / 2)  # 90 deg is a flat face: allowed
    with pytest.raises(ValueError, match=r"scales\.alpha .* must be in \[0\.00174533, 1\.5708\] rad"):
        dataclasses.replace(base, alpha=math.radians(91))
    with pytest.raises(ValueError, match=r"scales\.alpha"):
        dataclasses.replace(base, alpha=0.0)


def test_bending_past_pi_is_refused():
    d = get_preset("bending-bent").design
    with pytest.raises(ValueError, match=r"module\.r_0 .* past pi"):
        d.replace(r_0=0.035 / 3.2)
    p = get_preset("bending-bent")
    with pytest.raises(ValueError, match=r"amplitude must be in"):
        from scalejam_core import compare

        compare(p.design, dataclasses.replace(p.protocol, amplitude=0.02))


def test_pressure_in_tension_is_refused():
    d = get_preset("tension").design
    with pytest.raises(ValueError, match=r"load\.pressure"):
        d.replace(pressure=1e3)


def test_unknown_parameter_is_refused():
    with pytest.raises(ValueError, match="unknown parameter 'bogus'"):
        get_preset("tension").design.replace(bogus=1.0)


def test_options_parse_by_value_and_refuse_unknown():
    assert ModelOptions(kinematics="lever").kinematics.value == "lever"
    with pytest.raises(ValueError, match="option kinematics = 'bogus' is not one of"):
        ModelOptions(kinematics="bogus")
    with pytest.raises(ValueError, match="reading"):
        options_for_reading("sloppy")  # type: ignore[arg-type]


@pytest.mark.parametrize(("field", "value"), [
    ("steps_per_cycle", 4), ("steps_per_cycle", 10.5), ("cycles", 0), ("period", 0.0),
    ("amplitude", math.nan),
])
def test_protocol_validation(field, value):
    with pytest.raises(ValueError, match=f"protocol.{field}"):
        SinusoidProtocol(**{"amplitude": 0.01, field: value})


def test_sinusoid_matches_eq19():
    p = SinusoidProtocol(amplitude=0.01, period=120.0, steps_per_cycle=100)
    t = p.t
    expected = 0.01 * (math.sin(2 * math.pi * t[37] / 120.0 - math.pi / 2) + 1)
    assert p.x[37] == pytest.approx(expected, abs=1e-15)
    assert p.x[0] == 0.0 and p.x[-1] == 0.0
    assert p.xdot[25] == pytest.approx(0.01 * 2 * math.pi / 120.0, rel=1e-12)
    assert p.turn_index == 50


def test_every_preset_names_its_source_under_both_readings():
    for reading in READINGS:
        presets = list_presets(reading)
        assert [p.name for p in presets] == list(PRESET_NAMES)
        for p in presets:
            assert p.source and p.reading == reading
    assert "Table 1" in get_preset("tension").source


def test_table1_values_in_si():
    t = get_preset("tension").design
    assert t.spring.w == pytest.approx(1.2e-3) and t.spring.d_s == pytest.approx(38.2e-3)
    assert t.scales.alpha == pytest.approx(math.radians(50))
    b = get_preset("bending-straight").design
    assert b.scales.G_sc == pytest.approx(0.15 * 1.33e9)
    assert b.module.r_0 == pytest.approx(1.0)
    assert get_preset("bending-bent").protocol.amplitude == pytest.approx(5e-3)


def test_invalid_reason_codes_are_pinned():
    """Codes are stored in datasets: reordering or renaming parameters.RELATIONS (from which
    batch builds its codes) must fail here."""
    from scalejam_core import batch
    assert batch.INVALID_REASONS == (
        "valid", "a parameter is outside its range", "r_i >= r_o", "mu_c > mu_s",
        "r_o >= d_s/2", "theta_0 = l_s0/r_0 >= pi", "pressure in the tension case",
        "pressure > p_max", "stroke outside the kinematics' domain",
        "more samples than the budget")


def test_range_predicates_over_arrays_match_check_on_floats():
    """Quantity.not_finite/outside are batch's column masks and check's tests: an open bound,
    +inf where allowed, -inf and NaN. Catches a dropped lo_open, hi_open or allow_inf term."""
    index = parameter_index()
    cases = {"r_0": [0.0, 1e-3, math.inf, -math.inf, math.nan],  # (0, inf]
             "r_i": [0.0, 0.01, 0.05, 0.06, math.inf],  # [0, 0.05)
             "d_s": [1e-4, 1.0, 1.1, 5e-5, math.inf]}  # [1e-4, 1]
    expected = {"r_0": [True, False, False, True, True],
                "r_i": [False, False, True, True, True],
                "d_s": [False, False, True, True, True]}
    for name, values in cases.items():
        q = index[name][1]
        a = np.array(values)
        mask = q.not_finite(a) | q.outside(a)
        assert mask.tolist() == expected[name], name
        for v, bad in zip(values, expected[name], strict=True):
            if bad:
                with pytest.raises(ValueError, match=name):
                    q.check(name, v)
            else:
                assert q.check(name, v) == v


def test_each_relation_refuses_a_design_and_masks_a_column_alike():
    """One predicate per relation: the value that makes a Design raise its message is the
    value batch masks with that relation's code (catches a relation applied by one path only,
    or to the wrong load case)."""
    from scalejam_core import Scenario, batch
    from scalejam_core.parameters import RELATIONS
    bad_value = {"r_i >= r_o": ("r_i", 2.5e-3, "tension"),
                 "mu_c > mu_s": ("mu_c", 0.05, "tension"),
                 "r_o >= d_s/2": ("d_s", 4e-3, "tension"),
                 "theta_0 = l_s0/r_0 >= pi": ("r_0", 0.01, "bending-straight"),
                 "pressure in the tension case": ("pressure", 1e3, "tension"),
                 "pressure > p_max": ("pressure", 2e5, "bending-straight")}
    assert set(bad_value) == {rel.reason for rel in RELATIONS}
    for reason, (name, value, preset) in bad_value.items():
        base = Scenario.from_preset(preset)
        with pytest.raises(ValueError, match=name):
            base.design.replace(**{name: value})
        res = batch.run_columns(base, {name: [base.si(name), value]}, steps=50, invalid="mask")
        assert [batch.INVALID_REASONS[r] for r in res.reason] == ["valid", reason]
