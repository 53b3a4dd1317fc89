"""Batched runs equal single runs and split into chunks."""

from __future__ import annotations

import numpy as np
import pytest

from scalejam_core import compare, get_preset, simulate_batch


def _designs():
    out = []
    for name in ("tension", "bending-straight", "bending-bent", "antagonistic"):
        p = get_preset(name)
        for f_t in (0.5, 1.5, 4.0):
            out.append((p.design.replace(f_t=f_t, d_s=0.04), p.protocol))
    return out


@pytest.mark.parametrize("parallel", [True, False])
def test_batch_equals_single_runs(parallel):
    groups: dict = {}
    for d, proto in _designs():
        groups.setdefault(proto, []).append(d)
    for proto, designs in groups.items():
        batch = simulate_batch(designs, proto, parallel=parallel)
        assert batch.peak_force_N.shape == (len(designs), 2)
        for i, d in enumerate(designs):
            c = compare(d, proto)
            for j, res in enumerate((c.jammed, c.unjammed)):
                m = res.metrics
                assert batch.peak_force_N[i, j] == pytest.approx(m.peak_force_N, rel=1e-12)
                assert batch.loop_energy_J[i, j] == pytest.approx(m.loop_energy_J, rel=1e-9,
                                                                  abs=1e-15)
                el = batch.elastic_stiffness_N_per_m[i, j]
                assert el is np.ma.masked if m.elastic_stiffness_N_per_m is None else \
                    el == pytest.approx(m.elastic_stiffness_N_per_m, rel=1e-9)
                bf = batch.break_force_N[i, j]
                assert (bf is np.ma.masked) == (m.break_force_N is None)


def test_batch_is_chunkable_and_has_no_nan():
    p = get_preset("tension")
    designs = [p.design.replace(f_t=f) for f in np.linspace(0.0, 20.0, 40)]
    whole = simulate_batch(designs, p.protocol)
    parts = [simulate_batch(designs[i:i + 7], p.protocol) for i in range(0, 40, 7)]
    stacked = np.concatenate([b.peak_force_N for b in parts])
    np.testing.assert_array_equal(whole.peak_force_N, stacked)
    assert not np.isnan(whole.break_force_N.data).any()
    assert whole.break_force_N.mask[0, 0]  # f_t = 0: no break


def test_batch_refuses_bad_input():
    p = get_preset("tension")
    with pytest.raises(ValueError, match="designs is empty"):
        simulate_batch([], p.protocol)
    with pytest.raises(ValueError, match=r"designs\[1\]"):
        simulate_batch([p.design, "nope"], p.protocol)  # type: ignore[list-item]


def test_batch_with_more_geometries_than_the_shared_tables():
    from scalejam_core._engine import MAX_SHARED_KINEMATICS as _MAX_SHARED_KINEMATICS
    from scalejam_core.protocols import SinusoidProtocol

    p = get_preset("bending-straight")
    proto = SinusoidProtocol(amplitude=p.protocol.amplitude, steps_per_cycle=40)
    n = _MAX_SHARED_KINEMATICS + 10
    designs = [p.design.replace(l_s0=float(v)) for v in np.linspace(0.030, 0.040, n)]
    batch = simulate_batch(designs, proto)
    for i in (0, n // 2, n - 1):
        m = compare(designs[i], proto).jammed.metrics
        assert batch.peak_force_N[i, 0] == pytest.approx(m.peak_force_N, rel=1e-12)
