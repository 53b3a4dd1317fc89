"""A sweep's files as their readers see them: CF flag words, and an unfinished ``.partial``
whose unwritten chunks read as missing, never as valid zeros (issue 20.12)."""

from __future__ import annotations

import re

import numpy as np
import pytest
import xarray as xr

from scalejam_core import batch
from scalejam_core.studies import parse_spec
from scalejam_core.studies.dataset import NOT_RUN, flag_word
from scalejam_core.studies.sweep import InProcess, SweepPlan, run_sweep, sidecars

SPEC = {"preset": "tension", "grid": {"f_t": [0, 20, 30]}, "steps": 32}
CF_WORD = re.compile(r"[A-Za-z0-9_.+@-]+")  # CF-1.8, section 3.5


def test_flag_meanings_are_cf_words_one_per_code(tmp_path):
    out = tmp_path / "r.nc"
    run_sweep(parse_spec(SPEC), out, chunk=10, chunk_range=(1, 100), progress=None)
    with xr.open_dataset(out, engine="scipy") as ds:
        attrs = ds["invalid_reason"].attrs
        words = attrs["flag_meanings"].split(" ")
        assert all(CF_WORD.fullmatch(w) for w in words), words
        assert len(set(words)) == len(words) == len(attrs["flag_values"])
        assert words[batch.INVALID_REASONS.index("mu_c > mu_s")] == "mu_c_gt_mu_s"
        assert words[NOT_RUN] == "not_run_yet"
        assert ds["invalid_reason"].dtype == np.int8 and int(ds["invalid_reason"].max()) == 0
    assert flag_word("theta_0 = l_s0/r_0 >= pi") == "theta_0_eq_l_s0_over_r_0_ge_pi"


class _Stop(InProcess):
    """Runs the first chunk, then stops as Ctrl-C would."""

    def map_unordered(self, plan: SweepPlan, chunks):
        for i, item in enumerate(super().map_unordered(plan, chunks)):
            if i == 1:
                raise KeyboardInterrupt
            yield item


def test_unwritten_chunks_of_a_partial_read_as_missing(tmp_path):
    out = tmp_path / "r.nc"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(parse_spec(SPEC), out, executor=_Stop(), chunk=10, chunk_range=(1, 100),
                  progress=None)
    partial, _ = sidecars(out)
    with xr.open_dataset(partial, engine="scipy") as ds:
        written = ds["valid"].values
        assert written[:10].all() and not written[10:].any()  # one chunk of three
        peak = ds["jammed_peak_force_N"].values
        assert np.isfinite(peak[:10]).all() and np.isnan(peak[10:]).all()  # not 0.0
        assert (ds["invalid_reason"].values[10:] == NOT_RUN).all()
        assert (ds["invalid_reason"].values[:10] == 0).all()
    run_sweep(parse_spec(SPEC), out, chunk=10, chunk_range=(1, 100), resume=True,
              progress=None)
    with xr.open_dataset(out, engine="scipy") as ds:
        assert bool(ds["valid"].all()) and np.isfinite(ds["jammed_peak_force_N"]).all()
