"""Wrong argument types to the run functions (issue 21.7): an error naming the argument and
what it must be, never an AttributeError from deep inside."""

from __future__ import annotations

import numpy as np
import pytest

from scalejam_core import compare, compare_auto, get_preset, simulate, simulate_batch


@pytest.fixture(scope="module")
def preset():
    return get_preset("tension")


@pytest.mark.parametrize("design", [None, "tension", 3.0, {"f_t": 10.0}])
@pytest.mark.parametrize("fn", [compare, compare_auto, simulate])
def test_a_design_that_is_not_one_is_named(preset, fn, design):
    with pytest.raises(TypeError, match=r"^design must be a scalejam_core\.Design .*got "
                       + type(design).__name__):
        fn(design, preset.protocol)


@pytest.mark.parametrize("protocol", [None, "x", np.linspace(0.0, 1.0, 5)])
@pytest.mark.parametrize("fn", [compare, simulate])
def test_a_protocol_that_is_not_one_is_named(preset, fn, protocol):
    with pytest.raises(TypeError, match=r"^protocol must be a scalejam_core\.SinusoidProtocol "
                       "or SampledProtocol; got " + type(protocol).__name__):
        fn(preset.design, protocol)


def test_a_batch_with_a_wrong_protocol_is_named(preset):
    with pytest.raises(TypeError, match=r"^protocol must be .*got str"):
        simulate_batch([preset.design], "x")  # type: ignore[arg-type]


@pytest.mark.parametrize("value", ["5", True, [5.0], complex(5, 0)])
def test_a_wire_tension_that_is_not_a_number_is_named(preset, value):
    with pytest.raises(TypeError, match=r"^wire_tension must be a number of newtons in "
                       r"\[0, 1000\] .*got " + type(value).__name__):
        simulate(preset.design, preset.protocol, wire_tension=value)


def test_numbers_of_any_real_type_are_taken_and_ranges_still_refused(preset):
    want = simulate(preset.design, preset.protocol, wire_tension=5.0).metrics.peak_force_N
    for value in (5, np.float32(5.0), np.int64(5)):
        got = simulate(preset.design, preset.protocol, wire_tension=value).metrics.peak_force_N
        assert got == want
    with pytest.raises(ValueError, match=r"wire_tension = -1.0 N is out of range; valid "
                       r"\[0, 1000\] N"):
        simulate(preset.design, preset.protocol, wire_tension=-1.0)
