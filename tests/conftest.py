"""Shared test setup: seeded hypothesis profiles and small helpers."""

from __future__ import annotations

import builtins
import dataclasses
import io
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

# CI runs the property tests with at least 2,000 examples each; a developer's run uses fewer.
# Both are derandomized: the same examples every run (the seed is the test's own source).
settings.register_profile(
    "ci", max_examples=2000, derandomize=True, deadline=None,
    suppress_health_check=[HealthCheck.too_slow])
settings.register_profile(
    "dev", max_examples=200, derandomize=True, deadline=None,
    suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))


def with_steps(protocol, steps: int):
    return dataclasses.replace(protocol, steps_per_cycle=steps)


def all_finite(*arrays) -> bool:
    return all(np.isfinite(np.asarray(a, dtype=float)).all() for a in arrays if a is not None)


@pytest.fixture(params=["tension", "bending-straight", "bending-bent", "antagonistic"])
def preset_name(request) -> str:
    return request.param


@pytest.fixture
def viser_server():
    """A bare viser server on 127.0.0.1 (a free port), for sessions driven directly."""
    import viser  # the core's tests do not need it

    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield s
    s.stop()


@pytest.fixture
def explorer():
    """A running explorer on 127.0.0.1 (a free port), fast rendering, stopped afterwards."""
    from scalejam_app.server import Explorer

    ex = Explorer(host="127.0.0.1", port=0, fast_render=True)
    yield ex
    ex.stop()


@pytest.fixture
def pair(explorer):
    """An attacker's connection to ``explorer`` and an honest one (with its hysteresis plot's
    uuid); the attacker connects first."""
    from viser_client import ViserTestClient

    attacker, honest = ViserTestClient(explorer.port), ViserTestClient(explorer.port)
    try:
        attacker.wait_ready()
        yield attacker, honest, honest.wait_ready()
    finally:
        attacker.close()
        honest.close()


class _CappedFile:
    """A binary file that fails the test when asked for more than ``limit`` bytes in all."""

    def __init__(self, fh, limit: int):
        self._fh, self.limit, self.asked = fh, limit, 0

    def read(self, n: int = -1) -> bytes:
        if n is None or n < 0 or self.asked + n > self.limit:
            raise AssertionError(f"asked for {n} bytes after {self.asked}; the limit is "
                                 f"{self.limit}")
        self.asked += n
        return self._fh.read(n)

    def fileno(self) -> int:
        return self._fh.fileno()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self._fh.close()


@pytest.fixture
def reads_at_most(monkeypatch):
    """``reads_at_most(path, n)``: from then on, ``open(path)`` (and ``Path(path).read_bytes()``)
    gives a file that fails the test when asked for more than ``n`` bytes; returns the list of
    those files opened, for the test to check that the reader went through one."""
    real_open = builtins.open

    def install(path, limit: int) -> list[_CappedFile]:
        opened: list[_CappedFile] = []

        def opener(file, mode="r", *args, **kwargs):
            fh = real_open(file, mode, *args, **kwargs)
            if isinstance(file, (str, os.PathLike)) and os.fspath(file) == os.fspath(path):
                opened.append(_CappedFile(fh, limit))
                return opened[-1]
            return fh

        monkeypatch.setattr(builtins, "open", opener)
        monkeypatch.setattr(io, "open", opener)
        return opened

    return install
