"""The Docker image installs exact, hash-checked versions (requirements/docker.lock) and keeps
its token requirement whatever CMD it is given."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from serverproc import read_url

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "requirements" / "docker.lock"


def _pins() -> dict[str, tuple[str, list[str]]]:
    text = LOCK.read_text().replace("\\\n", " ")
    pins = {}
    for line in text.splitlines():
        m = re.match(r"^([A-Za-z0-9_.-]+)==(\S+)\s+(.*)$", line)
        if m:
            pins[m[1].lower().replace("_", "-")] = (m[2], re.findall(r"--hash=sha256:(\w+)", m[3]))
    return pins


def test_every_locked_package_is_exact_and_hashed():
    pins = _pins()
    assert len(pins) > 20, "no pins in requirements/docker.lock"
    for name, (version, hashes) in pins.items():
        assert hashes and all(len(h) == 64 for h in hashes), name
        assert re.fullmatch(r"[0-9][0-9A-Za-z.+!-]*", version), (name, version)
    assert "pip-compile" in LOCK.read_text()  # made by pip-tools (README says how to refresh)
    options = [ln for ln in LOCK.read_text().splitlines() if ln.startswith("-")]
    assert options == []  # no index, mirror or wheel folder of the machine it was made on


def test_the_lock_covers_the_project_and_its_build_backend():
    text = (ROOT / "pyproject.toml").read_text()  # (tomllib is 3.11+; the project takes 3.10)
    deps = []  # the core's and the explorer's (the image serves the explorer)
    for head in ("dependencies", "explorer"):
        block = re.search(rf"^{head} = \[(.*?)^\]", text, re.S | re.M)[1]
        deps += re.findall(r'^\s*"([^"]+)"', block, re.M)
    assert "viser==1.1.1" in deps
    pins = _pins()
    for dep in deps:
        name = re.match(r"[A-Za-z0-9_.-]+", dep)[0].lower().replace("_", "-")
        assert name in pins, f"{name} (pyproject.toml) is not in requirements/docker.lock"
    assert pins["viser"][0] == "1.1.1"  # the version tests/test_viser_internals.py checks
    for name in ("setuptools", "wheel"):
        assert name in pins, f"{name} (the build backend) is not locked"


def test_the_dockerfile_installs_from_the_lock_only():
    text = (ROOT / "Dockerfile").read_text()
    assert "COPY requirements/docker.lock" in text
    assert "pip install --require-hashes --no-deps -r requirements/docker.lock" in text
    assert "pip install --no-deps --no-build-isolation --no-index ." in text
    assert "SCALEJAM_REQUIRE_TOKEN=1" in text  # a CMD override cannot drop the token


def test_a_server_told_to_require_a_token_by_the_environment_makes_one_up():
    """What the image's SCALEJAM_REQUIRE_TOKEN=1 does for ``docker run IMAGE serve ...``."""
    env = {k: v for k, v in os.environ.items() if k != "SCALEJAM_TOKEN"}
    proc = subprocess.Popen([sys.executable, "-m", "scalejam_app.cli", "serve", "--port", "0",
                             "--fast-render"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**env, "SCALEJAM_REQUIRE_TOKEN": "1"})
    try:
        url = read_url(proc)
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
    assert re.fullmatch(r"http://127\.0\.0\.1:\d+/t/[A-Za-z0-9_-]{20,}/", url), url
