"""Parameter files: round trips, strict checking, size cap; atomic writes."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from scalejam_core import get_preset
from scalejam_core.fileio import (
    MAX_PARAMETER_FILE_BYTES,
    SCHEMA_VERSION,
    atomic_write,
    dump_state,
    load_state,
)
from scalejam_core.options import ReturnLimit
from scalejam_core.presets import PRESET_NAMES


def _doc(name="tension"):
    p = get_preset(name)
    return json.loads(dump_state(name, "as-published", p.design, p.protocol))


@given(name=st.sampled_from(PRESET_NAMES), f_t=st.floats(0.0, 50.0),
       amplitude=st.floats(0.5e-3, 4e-3), ret=st.sampled_from(list(ReturnLimit)))
def test_round_trip(name, f_t, amplitude, ret):
    p = get_preset(name)
    design = dataclasses.replace(p.design.replace(f_t=f_t), options=dataclasses.replace(
        p.design.options, return_limit=ret))
    proto = dataclasses.replace(p.protocol, amplitude=amplitude)
    preset, reading, d2, p2 = load_state(dump_state(name, "as-published", design, proto))
    assert (preset, reading) == (name, "as-published")
    assert d2 == design and p2 == proto


def test_straight_module_is_null_not_infinity():
    p = get_preset("bending-straight")
    d = p.design.replace(r_0=math.inf)
    text = dump_state("bending-straight", "as-published", d, p.protocol).decode()
    assert '"r_0": null' in text and "Infinity" not in text
    assert load_state(text)[2].module.r_0 == math.inf


@pytest.mark.parametrize(("mutate", "needle"), [
    (lambda d: d.update(extra=1), "unknown key 'extra'"),
    (lambda d: d["parameters"].update(bogus=1), "unknown key parameters.'bogus'"),
    (lambda d: d["options"].update(kinematics="nope"), "option kinematics"),
    (lambda d: d["parameters"].update(d_s="wide"), "parameters.d_s"),
    (lambda d: d["parameters"].update(d_s=-1.0), "spring.d_s"),
    (lambda d: d.update(schema_version=SCHEMA_VERSION + 1), "newer than this scalejam"),
    (lambda d: d.update(schema_version="1"), "schema_version"),
    (lambda d: d.pop("protocol"), "missing key 'protocol'"),
    (lambda d: d.update(preset="other"), "preset = 'other'"),
    (lambda d: d.update(load_case="bending"), "does not match"),
    (lambda d: d["protocol"].update(steps_per_cycle=3), "protocol.steps_per_cycle"),
])
def test_bad_files_name_the_key(mutate, needle):
    d = _doc()
    mutate(d)
    with pytest.raises(ValueError, match="parameter file") as e:
        load_state(json.dumps(d))
    assert needle in str(e.value)


def test_non_finite_and_oversized_files_are_refused():
    text = json.dumps(_doc()).replace('"f_t": 10.0', '"f_t": NaN')
    with pytest.raises(ValueError, match="NaN is not a finite number"):
        load_state(text)
    with pytest.raises(ValueError, match="1 MiB"):
        load_state(b" " * (MAX_PARAMETER_FILE_BYTES + 1))
    for junk in (b"\xff\xfe", b"[1, 2]", b"{not json"):
        with pytest.raises(ValueError, match="parameter file"):
            load_state(junk)


def test_atomic_write_replaces_and_leaves_no_temp(tmp_path):
    path = tmp_path / "state.json"
    atomic_write(path, b"old")
    atomic_write(path, b"new")
    assert path.read_bytes() == b"new"
    assert [p.name for p in tmp_path.iterdir()] == ["state.json"]
    with pytest.raises(ValueError, match="does not exist"):
        atomic_write(tmp_path / "no" / "x", b"")
