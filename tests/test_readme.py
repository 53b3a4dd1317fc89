"""The README's Python example runs as written and prints what it says it does."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_the_readme_has_one_python_example():
    assert len(_python_blocks()) == 1


def test_the_readme_python_example_runs_and_prints_sane_numbers():
    out = io.StringIO()
    namespace: dict = {}
    with contextlib.redirect_stdout(out):
        exec(compile(_python_blocks()[0], str(README), "exec"), namespace)
    lines = out.getvalue().splitlines()
    assert len(lines) == 2, out.getvalue()
    peak, ratio = map(float, lines[0].split())
    # bending-bent, jammed: the paper's "block up to 0.6 N" (docs/model.md section 8), and the
    # elastic stiffness ratio of about 1.4 (the paper's "up to 40%")
    assert peak == pytest.approx(0.652, abs=0.001)
    assert ratio == pytest.approx(1.43, abs=0.01)
    # a changed design, in SI; and the same change as a scenario in --set units, whose link
    # names just what changed and whose automatic steps settle at 2,000 x a power of 2
    d = namespace["d"]
    assert d.load.f_t == 3.0 and d.spring.d_s == 0.040
    query, steps = lines[1].split()
    assert query == "preset=bending-bent&d_s=40&f_t=3"
    assert int(steps) in (4000, 8000, 16000) and namespace["s"].design == d


def test_every_model_md_section_the_code_cites_has_an_anchor_in_docs():
    root = README.parent
    cited = set()
    for path in (root / "scalejam_core").rglob("*.py"):
        cited |= {int(n) for n in re.findall(r"MODEL\.md (?:section|s\.) ?(\d+)", path.read_text())}
    doc = (root / "docs" / "model.md").read_text()
    anchors = {int(n) for n in re.findall(r'<a id="model-(\d+)"></a>', doc)}
    assert cited, "the code cites no MODEL.md section?"
    assert cited <= anchors, sorted(cited - anchors)
    assert anchors == set(range(1, 13))  # MODEL.md has sections 1-12
