"""A small smoke run of scripts/mutate.py: two physics mutants are caught, the copy is clean.

The full list (``python scripts/mutate.py``, about 10 minutes) is run by hand; this keeps the
script itself working: it copies the package, applies a substitution, runs tests against the
copy (never the repository), and reports each mutant as caught.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_two_mutants_are_caught_by_the_pinned_cycles():
    r = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "mutate.py"), "secant-x1.1", "backlash-max",
         "--tests", "tests/test_pinned_cycles.py", "tests/test_friction_bound.py"],
        capture_output=True, text=True, timeout=900, check=False, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "unmutated copy passes" in r.stdout
    assert "caught 2/2 = 100%" in r.stdout


def test_every_mutant_applies_exactly_once():
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import mutate
    finally:
        sys.path.pop(0)
    assert len(mutate.MUTANTS) >= 30
    assert len({m.name for m in mutate.MUTANTS}) == len(mutate.MUTANTS)
    areas = {m.area for m in mutate.MUTANTS}
    assert {"tension", "bending", "friction", "kinematics", "metrics", "options",
            "pressure"} <= areas
    for m in mutate.MUTANTS:
        text = mutate._path(ROOT, m).read_text()  # scalejam_core/, or app/ (issue 21)
        assert text.count(m.old) == 1, m.name
        assert m.old != m.new, m.name
        assert all((ROOT / t).is_file() for t in m.tests), m.name
