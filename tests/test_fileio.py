"""Parameter files: round trips, strict checking, size cap; atomic writes."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scalejam_core import get_preset
from scalejam_core.fileio import atomic_write, loads_strict
from scalejam_core.options import ReturnLimit
from scalejam_core.paramfile import (
    MAX_PARAMETER_FILE_BYTES,
    MAX_PINS,
    SCHEMA_VERSION,
    Pin,
    dumps,
    loads,
)
from scalejam_core.presets import PRESET_NAMES
from scalejam_core.scenario import Scenario


def dump_state(preset, reading, design, protocol) -> bytes:
    return dumps(Scenario(preset, reading, design, protocol, auto_steps=False))


def load_state(raw):
    s = loads(raw).scenario
    return s.preset, s.reading, s.design, s.protocol


def _doc(name="tension"):
    p = get_preset(name)
    return json.loads(dump_state(name, "as-published", p.design, p.protocol))


def _si_doc(name="tension"):
    """A version 2 file: every number in SI (Scenario.to_dict, what version 2 wrote)."""
    p = get_preset(name)
    return {"schema_version": 2, **Scenario(name, "as-published", p.design, p.protocol,
                                            auto_steps=False).to_dict()}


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
    (lambda d: d.update(schema_version=0), "schema_version = 0 is not valid"),
    (lambda d: d["protocol"].update(steps_per_cycle="sometimes"), "'auto'"),
    (lambda d: d["options"].update(kinematics=3), "options.kinematics = 3 is not text"),
    (lambda d: d.update(pins={}), "pins must be a JSON list"),
    (lambda d: d.update(pins=[{"name": "A"}]), "missing key pins[0].'scenario'"),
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
    with pytest.raises(ValueError, match=r"parameters\.f_t is not a finite number"):
        load_state(text)
    with pytest.raises(ValueError, match=r"protocol\.period is not a finite number"):
        load_state(json.dumps(_doc()).replace('"period": 120.0', '"period": -Infinity'))
    with pytest.raises(ValueError, match="the limit is 1,048,576 bytes"):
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
    # issue 8.11: a directory is a clear error, not an IsADirectoryError traceback
    with pytest.raises(ValueError, match="is a directory"):
        atomic_write(tmp_path, b"")
    with pytest.raises(ValueError, match="is a directory"):
        atomic_write(f"{tmp_path}/new-dir/", b"")


@pytest.mark.parametrize("umask", [0o022, 0o027, 0o077])
def test_atomic_write_gives_the_mode_a_plain_write_gives(tmp_path, umask):
    """Issue 20.2: colleagues can read what the CLI writes (0644 under umask 022), as they
    could a file written with open(); a replaced file keeps its own mode."""
    import os
    import stat

    old = os.umask(umask)
    try:
        (tmp_path / "plain.html").write_bytes(b"x")
        atomic_write(tmp_path / "review.html", b"x")
        kept = tmp_path / "kept.csv"
        kept.write_bytes(b"old")
        os.chmod(kept, 0o600)
        atomic_write(kept, b"new")
    finally:
        os.umask(old)
    mode = stat.S_IMODE((tmp_path / "review.html").stat().st_mode)
    assert mode == stat.S_IMODE((tmp_path / "plain.html").stat().st_mode) == 0o666 & ~umask
    assert stat.S_IMODE(kept.stat().st_mode) == 0o600
    assert kept.read_bytes() == b"new"


def test_version_0_files_are_migrated():
    d = _si_doc("bending-bent")
    d.pop("schema_version")
    d.pop("load_case")
    preset, _, design, _ = load_state(json.dumps(d))
    assert preset == "bending-bent" and design.load.kind == "bending"


def test_csv_text_cells_cannot_run_as_formulas():
    from scalejam_core.fileio import csv_text_cell

    for evil in ("=HYPERLINK(\"x\")", "+1+1", "-2+3", "@SUM(A1)", "\t=1", "\r=1"):
        assert csv_text_cell(evil).startswith("'")
    assert csv_text_cell("t_s") == "t_s"


@settings(max_examples=1000)
@given(name=st.sampled_from(PRESET_NAMES), f_t=st.floats(0.0, 50.0), mu=st.floats(0.0, 0.3),
       steps=st.integers(8, 5000), straight=st.booleans())
def test_1000_parameter_file_round_trips(name, f_t, mu, steps, straight):
    p = get_preset(name)
    design = p.design.replace(f_t=f_t, mu_s=mu, mu_c=mu / 2)
    if straight and design.load.kind == "bending":
        design = design.replace(r_0=math.inf)
    proto = dataclasses.replace(p.protocol, steps_per_cycle=steps)
    assert load_state(dump_state(name, "physics-corrected", design, proto)) == (
        name, "physics-corrected", design, proto)


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=False)
    | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=12), inner,
                                                                 max_size=4),
    max_leaves=12)


@settings(max_examples=1000)
@given(data=st.data())
def test_1000_fuzzed_files_give_clear_errors_and_no_crash(data):
    doc = _doc(data.draw(st.sampled_from(PRESET_NAMES)))
    kind = data.draw(st.sampled_from(["value", "drop", "add", "bytes", "truncate"]))
    if kind == "bytes":
        raw = data.draw(st.binary(max_size=200))
    else:
        if kind == "value":
            section = data.draw(st.sampled_from(["parameters", "options", "protocol", None]))
            target = doc if section is None else doc[section]
            key = data.draw(st.sampled_from(sorted(target)))
            target[key] = data.draw(JSON_VALUES)
        elif kind == "drop":
            doc.pop(data.draw(st.sampled_from(sorted(doc))))
        elif kind == "add":
            doc[data.draw(st.text(min_size=1, max_size=10))] = data.draw(JSON_VALUES)
        raw = json.dumps(doc).encode()
        if kind == "truncate":
            raw = raw[: data.draw(st.integers(0, len(raw) - 1))]
    try:
        load_state(raw)
    except ValueError as e:
        assert str(e).startswith(("parameter file", "option ")) or "parameter file" in str(e)


KILL_WRITER = """
import sys
from scalejam_core.fileio import atomic_write
path, a, b = sys.argv[1], open(sys.argv[2], "rb").read(), open(sys.argv[3], "rb").read()
atomic_write(path, b)
print("ready", flush=True)  # imported and one save done: the test may kill from now on
i = 1
while True:
    atomic_write(path, a if i % 2 else b)
    i += 1
"""


def test_kill_9_during_repeated_saves_leaves_the_old_or_the_new_file(tmp_path):
    import random
    import signal
    import subprocess
    import sys
    import time

    a_state = get_preset("tension")
    b_state = get_preset("bending-bent")
    a = dump_state("tension", "as-published", a_state.design, a_state.protocol)
    b = dump_state("bending-bent", "as-published", b_state.design, b_state.protocol)
    (tmp_path / "a.json").write_bytes(a)
    (tmp_path / "b.json").write_bytes(b)
    target = tmp_path / "state.json"
    rng = random.Random(9)
    for _ in range(8):
        proc = subprocess.Popen([sys.executable, "-c", KILL_WRITER, str(target),
                                 str(tmp_path / "a.json"), str(tmp_path / "b.json")],
                                stdout=subprocess.PIPE, text=True)
        # wait for the writer to say it is saving (importing the package takes about a second,
        # longer on a loaded machine), then kill it at a random moment among its saves
        assert proc.stdout is not None and proc.stdout.readline() == "ready\n"
        time.sleep(rng.random() * 0.2)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
        assert target.read_bytes() in (a, b)
        assert load_state(target.read_bytes())[0] in ("tension", "bending-bent")


def test_duplicate_keys_are_refused_naming_the_key():
    # issue 8.11: last-wins duplicates let a file say two things at once
    text = json.dumps(_doc()).replace('"f_t": 10.0', '"f_t": 10.0, "f_t": 999.0')
    with pytest.raises(ValueError, match="key 'f_t' appears more than once"):
        load_state(text)


def test_deep_nesting_is_a_clear_error_not_a_recursion_error():
    # issue 8.11: 100,000-deep nesting raised an uncaught RecursionError
    for raw in ("[" * 100_000 + "]" * 100_000, '{"a":' * 40 + "1" + "}" * 40):
        with pytest.raises(ValueError, match="nested more than 32 levels"):
            loads(raw)


def test_strict_json_is_shared_and_names_what_it_reads():
    with pytest.raises(ValueError, match="sweep spec: key 'x' appears more than once"):
        loads_strict('{"x": 1, "x": 2}', "sweep spec", 1000)
    with pytest.raises(ValueError, match="sweep spec is 2,000 bytes"):
        loads_strict(b" " * 2000, "sweep spec", 1000)


def test_auto_steps_and_pins_round_trip():
    s = Scenario.from_preset("bending-bent").with_values({"f_t": 2.5})
    assert s.auto_steps
    pins = (Pin("A", Scenario.from_preset("bending-bent")),
            Pin("stiff one", s.with_values({"alpha": 30.0}).with_steps(500)))
    raw = dumps(s, pins)
    assert json.loads(raw)["protocol"]["steps_per_cycle"] == "auto"
    back = loads(raw)
    assert back.scenario == s and back.pins == pins
    assert back.pins[1].scenario.steps == 500
    with pytest.raises(ValueError, match="at most 4"):
        dumps(s, [pins[0]] * (MAX_PINS + 1))
    with pytest.raises(ValueError, match="pin name"):
        Pin("", s)


def test_version_1_files_keep_their_fixed_steps():
    d = _si_doc("tension")
    d["schema_version"] = 1
    assert loads(json.dumps(d)).scenario.steps == 2000
