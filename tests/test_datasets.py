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


@pytest.mark.parametrize(("name", "engine"), [("r.nc", "scipy"), ("r.zarr", "zarr")])
def test_unwritten_chunks_of_a_partial_read_as_missing(tmp_path, name, engine):
    out = tmp_path / name
    with pytest.raises(KeyboardInterrupt):
        run_sweep(parse_spec(SPEC), out, executor=_Stop(), chunk=10, chunk_range=(1, 100),
                  progress=None)
    partial, _ = sidecars(out)
    with xr.open_dataset(partial, engine=engine) as ds:
        written = ds["valid"].values
        assert written[:10].all() and not written[10:].any()  # one chunk of three
        peak = ds["jammed_peak_force_N"].values
        assert np.isfinite(peak[:10]).all() and np.isnan(peak[10:]).all()  # not 0.0
        assert (ds["invalid_reason"].values[10:] == NOT_RUN).all()
        assert (ds["invalid_reason"].values[:10] == 0).all()
    run_sweep(parse_spec(SPEC), out, chunk=10, chunk_range=(1, 100), resume=True,
              progress=None)
    with xr.open_dataset(out, engine=engine) as ds:
        assert bool(ds["valid"].all()) and np.isfinite(ds["jammed_peak_force_N"]).all()


def test_boxes_cover_a_flat_range_exactly_in_order():
    from scalejam_core.studies.zarrstore import boxes

    rng = np.random.default_rng(0)
    for shape in [(7,), (3, 4), (2, 3, 5), (4, 1, 3, 2)]:
        n = int(np.prod(shape))
        for _ in range(30):
            a, b = sorted(rng.integers(0, n + 1, size=2))
            got = np.concatenate([np.arange(n).reshape(shape)[box].ravel()
                                  for box in boxes(int(a), int(b), shape)] or [np.array([])])
            np.testing.assert_array_equal(got, np.arange(a, b))


SPEC_3D = {"preset": "bending-bent", "grid": {"f_t": [0, 3, 3], "alpha": [30, 60, 4]},
           "sample": {"method": "sobol", "n": 8, "seed": 1,
                      "ranges": {"mu_s": [0.02, 0.1], "mu_c": [0.005, 0.03]}},
           "steps": 32}


def test_zarr_needs_only_the_zarr_extra_and_equals_the_netcdf(tmp_path):
    """Issue 20.7: the store is written natively (region writes), no dask, and unaligned
    chunks (7 designs over a 3 x 4 x 8 grid) land where the netCDF puts them."""
    import json
    import subprocess
    import sys

    code = ("import json, sys\nsys.modules['dask'] = None\nsys.modules['distributed'] = None\n"
            "from scalejam_core.studies import parse_spec, run_sweep\n"
            "run_sweep(parse_spec(json.loads(sys.argv[1])), sys.argv[2], chunk=7,"
            " chunk_range=(1, 100), progress=None)\n"
            "assert 'dask' not in {m.split('.')[0] for m in sys.modules if sys.modules[m]}")
    for out in ("r.zarr", "r.nc"):
        r = subprocess.run([sys.executable, "-c", code, json.dumps(SPEC_3D),
                            str(tmp_path / out)], capture_output=True, text=True, check=False)
        assert r.returncode == 0, r.stderr
    with xr.open_dataset(tmp_path / "r.zarr", engine="zarr") as z, \
            xr.open_dataset(tmp_path / "r.nc", engine="scipy") as n:
        assert dict(z.sizes) == dict(n.sizes) == {"f_t": 3, "alpha": 4, "sample": 8}
        assert z.attrs["spec"] == n.attrs["spec"]
        for name in n.variables:
            np.testing.assert_array_equal(z[name].values, n[name].values, err_msg=name)
            assert z[name].dtype == n[name].dtype, name
        assert z["invalid_reason"].attrs["flag_meanings"] == n["invalid_reason"].attrs[
            "flag_meanings"]



def test_the_sweep_bar_shows_seconds_per_design_when_designs_are_slow():
    """Issue 20.12: 3 designs in 90 s read "0 designs/s"."""
    from tqdm import tqdm

    from scalejam_core.studies.sweep import Progress

    slow = tqdm.format_meter(3, 100, 90.0, unit="designs", prefix="sweep",
                             bar_format=Progress.FORMAT)
    assert "30.00s/designs" in slow and "0 designs/s" not in slow and "left" in slow
    fast = tqdm.format_meter(5000, 10000, 2.0, unit="designs", prefix="sweep",
                             bar_format=Progress.FORMAT)
    assert "2500.00designs/s" in fast and " 50%" in fast
