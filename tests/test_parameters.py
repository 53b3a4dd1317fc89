"""Parameter metadata, validation messages, presets and options."""

from __future__ import annotations

import dataclasses
import math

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
