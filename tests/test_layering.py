"""scalejam_core never imports the viewer."""

from __future__ import annotations

import subprocess
import sys


def test_core_does_not_import_viser():
    code = ("import sys, scalejam_core, scalejam_core.cli, scalejam_core.validate; "
            "from scalejam_core import compare, get_preset; p = get_preset('tension'); "
            "compare(p.design, p.protocol); "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('viser', 'app')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       check=False)
    assert r.returncode == 0, r.stdout + r.stderr
