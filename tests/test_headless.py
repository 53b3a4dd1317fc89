"""Driving the explorer without a browser (issue 16.10): the JSON metrics route, behind the
page's token and within the server's sample budget."""

from __future__ import annotations

import json
import re
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from scalejam_app.headless import METRICS_PATH
from scalejam_app.server import Explorer

from scalejam_core.scenario import Scenario


@pytest.fixture(scope="module")
def explorer():
    ex = Explorer(host="127.0.0.1", port=0, token=Explorer.new_token(), max_samples=50_000)
    yield ex
    ex.stop()


def _get(url: str) -> tuple[int, dict]:
    try:
        with urllib.request.urlopen(url, timeout=120) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        body = e.read()
        return e.code, (json.loads(body) if body.startswith(b"{") else {"text": body.decode()})


def test_the_metrics_of_a_link_query_match_the_model(explorer):
    status, body = _get(f"{explorer.url}{METRICS_PATH.lstrip('/')}?preset=bending-bent&f_t=3")
    assert status == 200
    s, _ = Scenario.from_query("preset=bending-bent&f_t=3")
    cmp = s.run(max_samples=50_000)
    assert body["query"] == s.to_query() and body["refused"] == []
    assert body["jammed"]["peak_force_N"] == pytest.approx(cmp.jammed.metrics.peak_force_N)


def test_refused_items_and_the_budget_are_reported(explorer):
    status, body = _get(f"{explorer.url}{METRICS_PATH.lstrip('/')}?f_t=-4")
    assert status == 200 and any("f_t" in e for e in body["refused"])
    status, body = _get(f"{explorer.url}{METRICS_PATH.lstrip('/')}?cycles=40&steps=5000")
    assert status == 422 and "50,000" in body["error"].replace("50000", "50,000")


def test_the_route_needs_the_token(explorer):
    status, _ = _get(f"http://127.0.0.1:{explorer.port}{METRICS_PATH}?f_t=3")
    assert status == 403
    status, body = _get(f"http://127.0.0.1:{explorer.port}{METRICS_PATH}?f_t=3"
                        f"&token={explorer.token}")
    assert status == 200 and body["jammed"]["wire_tension_N"] == 3.0


def test_the_readme_headless_example_runs(capsys):
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = re.search(r"\*\*Headless\.\*\*.*?```py\n(.*?)```", text, flags=re.S)
    assert block is not None
    exec(compile(block.group(1), "README.md (headless)", "exec"), {})
    lines = capsys.readouterr().out.splitlines()
    peak = float(next(x for x in lines if re.fullmatch(r"[-+0-9.e]+", x.strip())))
    s, _ = Scenario.from_query("preset=bending-bent&f_t=3")
    assert peak == pytest.approx(s.run().jammed.metrics.peak_force_N)
