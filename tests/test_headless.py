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


def test_an_arm_query_answers_with_the_arm_as_the_cli_prints_it(explorer, capsys):
    from scalejam_core.cli import main

    query = "preset=bending-straight&arm=3&jam=1,3&f_t3=2.5"
    status, body = _get(f"{explorer.url}{METRICS_PATH.lstrip('/')}?{query}")
    assert status == 200 and body["refused"] == []
    assert body["query"].endswith("arm=3&jam=1,3&f_t3=2.5")
    arm = body["arm"]
    assert arm["jammed"] == [1, 3] and arm["steps_per_cycle"] == 2000
    capsys.readouterr()
    assert main([*arm["command"].split()[1:], "--json"]) == 0  # the same arm from the CLI
    cli = json.loads(capsys.readouterr().out)
    for key in ("pattern", "none", "ratios", "modules", "tip_stiffness_N_per_m"):
        assert arm[key] == cli[key], key
    assert [m["f_t_N"] for m in arm["modules"]] == [1.5, 0.0, 2.5]
    assert "jammed" not in body  # the arm's reply, not the single module's


def test_an_arm_query_is_priced_against_a_tabs_budget_and_refusals_are_named():
    from scalejam_app.headless import metrics

    samples = 2001  # one cycle at the preset's 2000 steps
    status, raw, _ = metrics("preset=bending-straight&arm=4", 50_000, budget=3 * 2 * samples)
    body = json.loads(raw)
    assert status == 422 and f"{4 * 2 * samples:,} samples x modules x 2 runs" in body["error"]
    assert f"budget per tab is {3 * 2 * samples:,}" in body["error"]
    status, raw, _ = metrics("preset=bending-straight&arm=3", 50_000, budget=3 * 2 * samples)
    assert status == 200 and json.loads(raw)["arm"]["jammed"] == [1]
    status, raw, _ = metrics("preset=bending-straight&arm=9&f_t2=abc", 50_000)
    body = json.loads(raw)
    assert status == 200 and len(body["arm"]["modules"]) == 3  # the defaults stand
    assert any("modules = 9" in e for e in body["refused"])
    assert any("f_t2 = 'abc' is not a number" in e for e in body["refused"])
    status, raw, _ = metrics("preset=bending-straight&jam=1", 50_000)
    body = json.loads(raw)  # no arm=N: the single module, the stray key named
    assert status == 200 and "jammed" in body and "arm" not in body
    assert any("without arm=N" in e for e in body["refused"])
