"""The presets: the antagonistic preset's illustrative coefficient is the root it is said to be.

``presets.ANTAGONISTIC_C_INT`` (1.394 N) is stated as solved so that the jammed, pressurized peak
force is 4.5x the unjammed, unpressurized one (the paper's "up to 350%", MODEL.md section 7).
"""

from __future__ import annotations

import dataclasses

import pytest

from scalejam_core import compare, get_preset
from scalejam_core.presets import ANTAGONISTIC_C_INT


def _gain(c_int: float) -> float:
    ant = get_preset("antagonistic")
    neither = compare(get_preset("bending-bent").design, ant.protocol).unjammed
    design = dataclasses.replace(ant.design, module=dataclasses.replace(ant.design.module,
                                                                        c_int=c_int))
    return compare(design, ant.protocol).jammed.metrics.peak_force_N / neither.metrics.peak_force_N


def test_antagonistic_coefficient_is_the_root_to_three_decimals():
    # the gain rises with c_int; 1.394 N is the 4.5x target rounded to the millinewton
    assert _gain(ANTAGONISTIC_C_INT - 0.0005) < 4.5 < _gain(ANTAGONISTIC_C_INT + 0.0005)
    assert _gain(ANTAGONISTIC_C_INT) == pytest.approx(4.5, rel=0.005)


def test_antagonistic_preset_is_super_additive_and_labelled():
    ant, base = get_preset("antagonistic"), get_preset("bending-bent")
    both = compare(ant.design, ant.protocol).jammed.metrics.peak_force_N
    neither = compare(base.design, base.protocol).unjammed.metrics.peak_force_N
    jam_only = compare(base.design, base.protocol).jammed.metrics.peak_force_N
    press_only = compare(ant.design.replace(f_t=0.0), ant.protocol).jammed.metrics.peak_force_N
    assert both - neither > (jam_only - neither) + (press_only - neither)
    assert "ILLUSTRATIVE" in ant.source and "arbitrary" in ant.description


def test_zero_extension_coefficients_reproduce_the_paper_exactly():
    base = get_preset("bending-bent")
    pressurized = base.design.replace(pressure=50e3)  # a_k = a_s = c_int = 0 in the paper cases
    a = compare(base.design, base.protocol).jammed.force
    b = compare(pressurized, base.protocol).jammed.force
    assert (a == b).all()
