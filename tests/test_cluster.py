"""A real Dask cluster on 127.0.0.1 (2 worker processes x 1 thread) gives the in-process numbers."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stderr, redirect_stdout

import numpy as np
import pytest
import xarray as xr

from scalejam_core.studies import DaskExecutor, parse_spec, run_sweep
from scalejam_core.studies.dataset import metric_names
from scalejam_core.studies.sensitivity import run_sensitivity
from scalejam_core.studies.sweep import numba_shares

SMALL = (1, 100_000)
SPEC = {"preset": "bending-straight", "grid": {"f_t": [0, 4, 5], "alpha": [30, 70, 3]},
        "sample": {"method": "lhs", "n": 40, "seed": 5,
                   "ranges": {"mu_s": [0.03, 0.09], "v_0": [1e-5, 1e-3]}},
        "steps": 48}


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, silence_logs=50)
    c = Client(cluster)
    c.wait_for_workers(2)
    yield c
    c.close()
    cluster.close()


def test_cluster_sweep_equals_the_in_process_sweep(client, tmp_path):
    spec = parse_spec(SPEC)
    local = tmp_path / "local.nc"
    remote = tmp_path / "remote.nc"
    run_sweep(spec, local, chunk=100, chunk_range=SMALL, progress=None)
    ex = DaskExecutor(client)
    assert ex.threads == 2 and "2 worker(s)" in ex.description
    summary = run_sweep(spec, remote, executor=ex, chunk=100, chunk_range=SMALL, progress=None)
    assert summary.chunks_run == 6  # 600 designs in chunks of 100: tasks are chunks
    with xr.open_dataset(local, engine="scipy") as a, xr.open_dataset(remote, engine="scipy") as b:
        for name in (*metric_names(), "valid", "invalid_reason", "steps_per_cycle", "mu_s"):
            np.testing.assert_array_equal(a[name].values, b[name].values)
        assert a.attrs["spec"] == b.attrs["spec"]


def test_cluster_workers_get_their_share_of_the_cores(client):
    import os

    shares = numba_shares(client)
    assert len(shares) == 2
    cores = len(os.sched_getaffinity(0))
    # two 1-thread workers on this host: each task gets the host's cores over 2
    assert set(shares.values()) == {max(1, cores // 2)}


class _FakeClient:
    def __init__(self, workers, cpus):
        self._workers, self._cpus = workers, cpus

    def scheduler_info(self, n_workers=-1):
        return {"workers": self._workers}

    def run(self, fn):
        return self._cpus


def test_shares_split_each_host_between_its_tasks():
    workers = {"tcp://a:1": {"host": "a", "nthreads": 1},
               "tcp://a:2": {"host": "a", "nthreads": 1},
               "tcp://b:1": {"host": "b", "nthreads": 4},
               "tcp://c:1": {"host": "c", "nthreads": 1}}
    cpus = {"tcp://a:1": 2, "tcp://a:2": 2, "tcp://b:1": 16, "tcp://c:1": 16}
    assert numba_shares(_FakeClient(workers, cpus)) == {
        "tcp://a:1": 1, "tcp://a:2": 1, "tcp://b:1": 4, "tcp://c:1": 16}


def test_cli_sweep_on_the_scheduler(client, tmp_path):
    from scalejam_core.cli import main

    address = client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    spec = tmp_path / "s.json"
    spec.write_text(json.dumps({"preset": "tension", "grid": {"f_t": [0, 20, 10_500]},
                                "steps": 16}))
    out = tmp_path / "r.nc"
    buf, err = io.StringIO(), io.StringIO()
    with redirect_stdout(buf), redirect_stderr(err):
        code = main(["sweep", str(spec), "--out", str(out), "--scheduler", address,
                     "--chunk", "10000"])
    assert code == 0, err.getvalue()
    assert "on Dask at tcp://127.0.0.1:" in buf.getvalue()
    with xr.open_dataset(out, engine="scipy") as ds:
        assert bool(ds["valid"].all()) and np.isfinite(ds["jammed_peak_force_N"]).all()


def test_sensitivity_on_the_cluster_equals_in_process(client):
    spec = parse_spec({"preset": "tension", "steps": 40,
                       "sample": {"n": 32, "seed": 2, "ranges": {"f_t": [2, 12],
                                                                 "alpha": [30, 70]}}})
    a = run_sensitivity(spec, "jammed_peak_force_N", chunk=50, chunk_range=SMALL)
    b = run_sensitivity(spec, "jammed_peak_force_N", executor=DaskExecutor(client), chunk=50,
                        chunk_range=SMALL)
    for key in ("S1", "ST", "S1_conf", "ST_conf"):
        np.testing.assert_array_equal(a.indices[key], b.indices[key])
