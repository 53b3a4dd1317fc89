"""The project's own lint rules (pyproject.toml [tool.ruff]) hold for the whole tree."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_is_clean():
    ruff = shutil.which("ruff")
    if ruff is None:
        pytest.fail("ruff is not installed: pip install -e '.[test]' brings it")
    r = subprocess.run([ruff, "check", str(ROOT)], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stdout + r.stderr
