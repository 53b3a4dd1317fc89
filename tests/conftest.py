"""Shared test setup: seeded hypothesis profiles and small helpers."""

from __future__ import annotations

import dataclasses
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
