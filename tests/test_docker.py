"""The Docker image's install steps, replayed without a Docker engine (.ci/docker_replay.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_dockerfile_is_slim_non_root_with_token_and_healthcheck():
    text = (ROOT / "Dockerfile").read_text()
    assert "FROM python:3.11-slim" in text
    assert "USER scalejam" in text and "HEALTHCHECK" in text
    assert '"--host", "0.0.0.0"' in text and '"--require-token"' in text


def test_dockerfile_install_steps_replay_and_serve():
    r = subprocess.run([sys.executable, str(ROOT / ".ci" / "docker_replay.py")],
                       capture_output=True, text=True, check=False, timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-4000:]
    assert "smoke test passed" in r.stdout
