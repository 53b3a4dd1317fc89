"""The review benchmark runs (its figures are quoted in the README from a full run)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_report_benchmark_runs():
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_report.py"), "--quick"],
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    assert "6 states" in r.stdout and "array path" in r.stdout
    m = re.search(r"size: plain ([\d.]+) MB, explorable ([\d.]+) MB", r.stdout)
    assert m is not None, r.stdout
    assert float(m.group(2)) > float(m.group(1)) > 0  # the grid adds to the plain review
