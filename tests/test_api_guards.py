"""Issue 9.5: the smaller faults, each with a test.

A disagreeing PRESET beside --params is an error; the plastic-stiffness ratio has one
definition; the Python API refuses bools, text and 2-D sampled input; a run that generates
energy is warned about with its cause.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from scalejam_core import (
    FrictionParams,
    LoadCase,
    ModelOptions,
    Ratios,
    SampledProtocol,
    SinusoidProtocol,
    compare,
    get_preset,
)
from scalejam_core.cli import main
from scalejam_core.results import loading_stiffness


def test_params_with_a_disagreeing_preset_is_an_error(tmp_path, capsys):
    path = tmp_path / "tension.json"
    assert main(["simulate", "tension", "--steps", "200", "--save-params", str(path)]) == 0
    capsys.readouterr()
    code = main(["simulate", "bending-bent", "--params", str(path), "--json"])
    out, err = capsys.readouterr()
    assert code != 0 and out == ""
    assert "tension" in err and "bending-bent" in err
    # the same preset, or none, runs the file
    for argv in (["simulate", "tension", "--params", str(path), "--json"],
                 ["simulate", "--params", str(path), "--json"]):
        assert main(argv) == 0
        assert json.loads(capsys.readouterr().out)["preset"] == "tension"


def test_plastic_ratio_has_one_definition():
    p = get_preset("tension")
    proto = dataclasses.replace(p.protocol, steps_per_cycle=1000)
    # unjammed at 0 N: no break, so the plastic branch is compared with its whole loading branch
    cmp = compare(p.design, proto)
    u = cmp.unjammed.metrics
    assert u.break_force_N is None and loading_stiffness(u) == u.elastic_stiffness_N_per_m
    assert cmp.ratios.plastic_stiffness == pytest.approx(
        cmp.jammed.metrics.plastic_stiffness_N_per_m / u.elastic_stiffness_N_per_m, rel=1e-15)
    # unjammed at 2 N: it breaks too, so plastic over plastic
    cmp = compare(p.design.replace(f_t_unjammed=2.0), proto)
    u = cmp.unjammed.metrics
    assert u.break_force_N is not None
    assert cmp.ratios.plastic_stiffness == pytest.approx(
        cmp.jammed.metrics.plastic_stiffness_N_per_m / u.plastic_stiffness_N_per_m, rel=1e-15)
    assert cmp.ratios == Ratios.of(cmp.jammed.metrics, cmp.unjammed.metrics)


@pytest.mark.parametrize("value", [True, False, np.bool_(True), "10", b"10", None, [1.0],
                                   np.array([1.0])])
def test_the_python_api_refuses_what_is_not_a_number(value):
    with pytest.raises(ValueError, match=r"load\.f_t = .* is not a number"):
        LoadCase(kind="tension", f_t=value)
    with pytest.raises(ValueError, match=r"friction\.mu_s = .* is not a number"):
        FrictionParams(mu_s=value, mu_c=0.0, v_0=1e-4, sigma_s=0.0)
    with pytest.raises(ValueError, match="not a number"):
        get_preset("tension").design.replace(d_s=value)
    with pytest.raises(ValueError, match=r"protocol\.amplitude"):
        SinusoidProtocol(amplitude=value)


def test_the_python_api_takes_numpy_numbers():
    ld = LoadCase(kind="tension", f_t=np.float32(2.5))
    assert ld.f_t == 2.5 and type(ld.f_t) is float
    assert SinusoidProtocol(amplitude=0.01, steps_per_cycle=np.int64(100)).steps_per_cycle == 100


def test_two_dimensional_sampled_input_is_refused_not_flattened():
    t = np.linspace(0.0, 1.0, 10)
    with pytest.raises(ValueError, match=r"protocol\.displacements must be a 1-D array.*2x5"):
        SampledProtocol(times=t, displacements=np.zeros((2, 5)))
    with pytest.raises(ValueError, match=r"protocol\.times must be a 1-D array"):
        SampledProtocol(times=t.reshape(2, 5), displacements=np.zeros(10))
    with pytest.raises(ValueError, match="1-D"):
        SampledProtocol(times=t, displacements=np.array([True] * 10))


def test_a_run_that_generates_energy_is_warned_about_with_its_cause():
    p = get_preset("tension")
    lit = dataclasses.replace(p.design, options=ModelOptions(scale_law="literal"))
    cmp = compare(lit, p.protocol)
    assert cmp.jammed.metrics.loop_energy_J < 0
    assert len(cmp.warnings) == 1 and "scale_law=literal" in cmp.warnings[0]
    assert f"{cmp.jammed.metrics.loop_energy_J * 1e3:.3g} mJ" in cmp.warnings[0]
    b = get_preset("bending-bent")
    printed = dataclasses.replace(b.design, options=ModelOptions(module_damping="as-printed"))
    cmp = compare(printed, b.protocol)
    assert [w.split("'s")[0] for w in cmp.warnings] == ["the jammed run", "the unjammed run"]
    assert all("module_damping=as-printed" in w for w in cmp.warnings)
    # the default readings of every preset generate nothing and warn about nothing
    for name in ("tension", "bending-straight", "bending-bent", "antagonistic"):
        q = get_preset(name)
        assert compare(q.design, q.protocol).warnings == ()


def test_the_json_carries_the_warnings(capsys):
    assert main(["simulate", "tension", "--json", "--steps", "500",
                 "--option", "scale_law=literal"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["warnings"]) == 1 and "negative" in doc["warnings"][0]
