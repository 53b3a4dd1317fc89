"""The examples run: the notebook headless (nbclient), the script as a user runs it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_notebook_runs_headless_and_shows_the_figures(tmp_path):
    import nbclient
    import nbformat

    nb = nbformat.read(ROOT / "examples" / "quickstart.ipynb", as_version=4)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not any(o.get("output_type") == "error" for o in c.outputs) for c in code)
    text = "".join(o.get("text", "") for o in code[0].outputs)
    assert "preset=bending-bent" in text and "peak force jammed" in text
    for cell in code[1:]:
        (shown,) = [o for o in cell.outputs if "data" in o]  # plotly: display_data
        fig = shown["data"]["application/vnd.plotly.v1+json"]
        names = [t.get("name", "") for t in fig["data"]]
        assert any(n.startswith("jammed") for n in names) and "unjammed" in " ".join(names)


def test_the_script_example_prints_its_table_and_writes_the_figure(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "tension_sweep.py"),
                        str(tmp_path)], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    rows = [ln.split() for ln in r.stdout.splitlines()[1:4]]
    assert [row[0] for row in rows] == ["2.0", "5.0", "10.0"]
    peaks = [float(row[1]) for row in rows]
    assert peaks == sorted(peaks) and peaks[0] < peaks[-1]  # more wire tension, more force
    html = (tmp_path / "hysteresis.html").read_text()
    assert "plotly" in html and "Force-displacement hysteresis" in html
