"""No dead code in scalejam_core or app: vulture over the whole repository, every finding of
60% confidence or more in the two packages fails, except the names tests/vulture_whitelist.py
says are used where vulture cannot see it (viser reading handle attributes, public result
fields)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _findings() -> list[str]:
    r = subprocess.run([sys.executable, "-m", "vulture", "scalejam_core", "app", "tests",
                        "scripts", "benchmarks", "--min-confidence", "60"],
                       cwd=ROOT, capture_output=True, text=True, check=False)
    assert r.returncode in (0, 3), r.stderr  # 3: vulture found dead code (listed on stdout)
    return [ln for ln in r.stdout.splitlines() if ln.startswith(("scalejam_core/", "app/"))]



def test_no_dead_code_in_the_packages():
    dead = _findings()
    assert dead == [], "dead code (delete it, or say in tests/vulture_whitelist.py why it is " \
        "used):\n" + "\n".join(dead)


def test_the_check_finds_dead_code(tmp_path):
    """vulture as run here reports an unused function (so an empty list above means none)."""
    (tmp_path / "m.py").write_text("def used():\n    return 1\n\n\ndef unused():\n    return 2"
                                   "\n\n\nprint(used())\n")
    r = subprocess.run([sys.executable, "-m", "vulture", str(tmp_path), "--min-confidence",
                        "60"], capture_output=True, text=True, check=False)
    assert "unused function 'unused'" in r.stdout, r.stdout + r.stderr
    assert "'used'" not in r.stdout
