"""The benchmark scripts run (their figures are quoted from full runs, not asserted here)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_geometry_benchmark_runs():
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_geometry.py"),
                        "--quick"], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("\n") == 4 and "bending-bent" in r.stdout


def test_model_benchmark_runs(tmp_path):
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_model.py"), "--quick",
                        "--json", str(out)], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    assert "plain Python" in r.stdout and "element-steps/s" in r.stdout
    assert '"baseline"' in out.read_text()


def test_app_benchmark_runs():
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_app.py"), "--quick",
                        "--no-browser"], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    assert "round trip, 1 client" in r.stdout and "server work per change" in r.stdout
