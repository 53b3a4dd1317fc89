"""The explorable review (issue 19): `scalejam report … --explore`, its data and its page.

The page's numbers are checked against `scalejam simulate --json` at the same point, the
curves against the plots' own builder, the 3D against the core's pose; the browser test opens
the file from file:// with the network off and moves every slider.
"""

from __future__ import annotations

import base64
import json
import re
import shlex
import zlib

import numpy as np
import pytest
from scalejam_app.cli import main as app_main

from scalejam_core.cli import main as core_main
from scalejam_core.paramfile import Pin, dumps
from scalejam_core.scenario import Scenario
from tests.browser import chromium_page, unavailable_reason

HOSTILE = ("<!--<script>", "</script>")
WAIT = 120_000  # ms: an event wait on a busy shared machine, never a timing check


def _block(text: str, block_id: str) -> dict:
    m = re.search(rf'<script type="application/json" id="{block_id}">(.*?)</script>', text, re.S)
    assert m is not None, block_id
    assert "<" not in m.group(1)  # every < escaped (\u003c): no text can end the block
    return json.loads(m.group(1))


def _simulate(capsys, *sets: str) -> dict:
    args = [a for s in sets for a in ("--set", s)]
    assert core_main(["simulate", "bending-bent", *args, "--json"]) == 0
    out = capsys.readouterr().out
    return json.loads(out[out.index("{"):])


# The paper's figures for bending-bent (claims 1, 2 and 5 of MODEL.md s. 10), typed from the
# paper, and their verdicts recomputed from simulate's numbers by the validation's rules.
PAPER = [[1, ["peak force", "break force"], "0.6 N", "section 4, Fig. 6"],
         [2, ["elastic stiffness"], "up to +40%", "section 4, Figs. 5-6"],
         [5, ["peak force"], "+40%", "section 4, Fig. 5"]]


def _rel(model: float, paper: float) -> str:
    rel = abs(model - paper) / paper
    return "reproduced" if rel <= 0.15 else "partly" if rel <= 0.50 else "not"


def _verdicts(ref: dict) -> list[str]:
    """Claims 1, 2, 5 judged on one state's simulate output."""
    jam, brk = ref["jammed"], ref["jammed"]["break_force_N"]
    both = [_rel(jam["peak_force_N"], 0.6), "not" if brk is None else _rel(brk, 0.6)]
    one = both[0] if both[0] == both[1] else "partly"

    def increase(r: float | None) -> str:
        return "not" if r is None or r <= 1.0 else _rel(r - 1.0, 0.40)

    return [one, increase(ref["ratios"]["elastic_stiffness"]),
            increase(ref["ratios"]["peak_force"])]


@pytest.fixture(scope="module")
def explored(tmp_path_factory):
    """A 3 x 2 grid over f_t and alpha, with two pins named to break an unescaped file."""
    d = tmp_path_factory.mktemp("explore")
    base = Scenario.from_preset("bending-bent")
    params = d / "hostile.json"
    params.write_bytes(dumps(base, [Pin(HOSTILE[0], base.with_values({"f_t": 2.0})),
                                    Pin(HOSTILE[1], base)]))
    out = d / "review.html"
    assert app_main(["report", "--params", str(params), "--explore", "f_t=0.5:1.5:3",
                     "--explore", "alpha=40:60:2", "--out", str(out)]) == 0
    return out


def test_every_state_holds_what_simulate_prints(explored, capsys):
    data = _block(explored.read_text(encoding="utf-8"), "scalejam-explore")
    assert [a["name"] for a in data["axes"]] == ["f_t", "alpha"]
    assert [a["values"] for a in data["axes"]] == [[0.5, 1.0, 1.5], [40.0, 60.0]]
    assert len(data["states"]) == 6
    assert data["paper"] == PAPER  # the paper's values, once: a wrong or missing one fails
    seen = set()
    for i in range(6):  # the last axis fastest
        st = data["states"][i]
        f_t, alpha = st["values"]
        assert (f_t, alpha) == (data["axes"][0]["values"][i // 2],
                                data["axes"][1]["values"][i % 2])
        ref = _simulate(capsys, f"f_t={f_t:g}", f"alpha={alpha:g}")
        rows = {r[0]: r for r in st["metrics"]}
        assert rows["peak force"][2] == pytest.approx(ref["jammed"]["peak_force_N"] * 1e3,
                                                      rel=1e-12)
        assert rows["peak force"][4] == pytest.approx(ref["ratios"]["peak_force"], rel=1e-12)
        assert st["verdicts"] == _verdicts(ref)  # judged on this state, not the preset
        seen.add(tuple(st["verdicts"]))
        brk = ref["jammed"]["break_force_N"]
        assert rows["break force"][2] == (None if brk is None else pytest.approx(brk * 1e3,
                                                                                rel=1e-12))
        # the reproduce line prints the same numbers
        cmd = shlex.split(st["command"])
        assert cmd[:2] == ["scalejam", "simulate"]
        assert core_main([*cmd[1:], "--json"]) == 0
        out = capsys.readouterr().out
        assert json.loads(out[out.index("{"):]) == ref
    assert len(seen) > 1  # the verdicts follow the slider (a preset's verdict copied fails)


def test_the_pose_track_is_the_cores_pose(explored):
    from scalejam_app.explore import POSITION_UNIT, QUATERNION_UNIT
    from scalejam_app.scene import GeometryCache

    from scalejam_core.geometry import pose_from_result

    data = _block(explored.read_text(encoding="utf-8"), "scalejam-explore")
    st, frames = data["states"][4], data["frames"]
    assert len(data["geometries"]) == 2  # alpha is a geometry parameter: two meshes
    n = data["geometries"][st["geometry"]]["n_scales"]
    raw = zlib.decompress(base64.b64decode(st["poses"]))
    assert len(raw) == frames * 2 * (8 + n * 17)
    bend = np.frombuffer(raw, np.float32, frames * 4).reshape(frames, 2, 2)
    pos = np.frombuffer(raw, np.int16, frames * 2 * n * 3, frames * 16).reshape(frames, 2, n, 3)
    s = Scenario.from_preset("bending-bent").with_values(dict(zip(("f_t", "alpha"),
                                                                  st["values"], strict=True)))
    cmp = s.run()
    geom = GeometryCache(size=1).get(s.design, fast=True)
    f = frames // 3
    i = int(np.linspace(0, cmp.jammed.t.size - 1, frames).round().astype(int)[f])
    p = pose_from_result(geom, cmp.jammed, i)
    assert bend[f, 0, 1] == pytest.approx(p.bending_angle, rel=1e-6)
    assert np.abs(pos[f, 0] * POSITION_UNIT - p.scale_positions).max() <= POSITION_UNIT
    assert QUATERNION_UNIT == pytest.approx(1 / 32767)


def test_the_grid_is_refused_past_the_size_limit(tmp_path, capsys, monkeypatch):
    import scalejam_app.explore

    monkeypatch.setattr(scalejam_app.explore, "MAX_REVIEW_BYTES", 2_000_000)
    out = tmp_path / "r.html"
    code = app_main(["report", "bending-bent", "--explore", "f_t=0:20:11", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    m = re.search(r"would be about (\d+) MB \(11 states\); the limit is 2 MB", err)
    assert m is not None, err
    assert int(m.group(1)) > 2


@pytest.mark.parametrize(("spec", "message"), [
    ("f_t", "name=start:stop:count"), ("nope=0:1:3", "name=start:stop:count"),
    ("f_t=0:1", "start:stop:count"), ("f_t=0:1:1", "count = '1' is out of range"),
    ("f_t=1:1:3", "must be finite and differ"), ("f_t=0:x:3", "f_t = 'x' is not a number"),
    ("f_t=-1:1:3", "f_t = -1 N is out of range")])
def test_a_bad_explore_is_refused_with_its_reason(tmp_path, capsys, spec, message):
    code = app_main(["report", "bending-bent", "--explore", spec, "--out",
                     str(tmp_path / "r.html")])
    err = capsys.readouterr().err
    assert code == 2 and message in err, err


# --- in a real browser, offline ---------------------------------------------------------------

BENIGN = ("GPU stall due to ReadPixels", "WebGL-")
PAGE_STATE = """() => {
  const hyst = document.getElementById('plot-hysteresis');
  return {shown: window.scalejamExplore.view.shown, command:
    document.getElementById('explore-command').textContent,
    metrics: document.getElementById('explore-metrics').innerText,
    jammed_y: hyst.data[0].y, jammed_name: hyst.data[0].name,
    names: hyst.data.map(t => t.name)};
}"""


def test_the_sliders_move_plots_metrics_and_3d_together_offline(explored, capsys):
    if (why := unavailable_reason()) is not None:
        pytest.skip(why)
    from scalejam_app import plots
    from scalejam_app.scene import GeometryCache

    from scalejam_core.geometry import pose_from_result

    data = _block(explored.read_text(encoding="utf-8"), "scalejam-explore")
    problems: list[str] = []
    base = Scenario.from_preset("bending-bent")
    pins = ((HOSTILE[0], base.with_values({"f_t": 2.0}).run()), (HOSTILE[1], base.run()))
    with chromium_page((1400, 1000)) as page:
        page.context.set_offline(True)
        page.on("console", lambda m: problems.append(f"{m.type}: {m.text}")
                if m.type == "error" and not any(b in m.text for b in BENIGN) else None)
        page.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
        page.goto(explored.as_uri())
        page.wait_for_function("() => window.scalejamExplore && "
                               "window.scalejamExplore.view.shown", timeout=WAIT)
        page.click("#explore-play")  # pause, then a frame a quarter into the cycle
        page.fill("#explore-frame", str(data["frames"] // 4))
        page.dispatch_event("#explore-frame", "input")
        last: tuple[str, ...] = ()
        moved_3d = 0
        for k, ax in enumerate(data["axes"]):
            for pos in (len(ax["values"]) - 1, 0, len(ax["values"]) // 2):
                page.fill(f"#explore-axis-{k}", str(pos))
                page.dispatch_event(f"#explore-axis-{k}", "input")
                i = page.evaluate("() => window.scalejamExplore.view.state")
                page.wait_for_function(f"() => window.scalejamExplore.view.shown.state === {i}",
                                       timeout=WAIT)
                got = page.evaluate(PAGE_STATE)
                st = data["states"][i]
                values = dict(zip(("f_t", "alpha"), st["values"], strict=True))
                assert values[ax["name"]] == ax["values"][pos]
                s = base.with_values(values)
                cmp = s.run()
                ref = _simulate(capsys, *(f"{n}={v:g}" for n, v in values.items()))
                # the metrics text: simulate's numbers at 4 significant digits
                peak = float(f"{ref['jammed']['peak_force_N'] * 1e3:.4g}")
                assert re.search(rf"peak force \[mN\]\t{peak:g}\t", got["metrics"]), got
                # beside it the paper's figures, and the verdicts at this state
                v = _verdicts(ref)
                assert (f"\t#1 0.6 N (section 4, Fig. 6): {v[0]}; #5 +40% (section 4, Fig. 5): "
                        f"{v[2]}\n") in got["metrics"], got["metrics"]
                assert (f"\t#2 up to +40% (section 4, Figs. 5-6): {v[1]}\n"
                        in got["metrics"]), got["metrics"]
                assert got["command"] == st["command"]
                # the plot: the plots' own curve for this state
                want = plots.hysteresis_traces(cmp, 0)[0]
                assert got["jammed_y"] == want["y"] and got["jammed_name"] == want["name"]
                # the pins stay: the same traces, the hostile names as plain text
                assert got["names"] == [t["name"] for t in plots.hysteresis_traces(
                    cmp, 0, pins=pins) if t["name"] != "now"]
                # the 3D: the core's pose of this state at the frame shown
                sh = got["shown"]
                geom = GeometryCache(size=1).get(s.design, fast=True)
                idx = np.linspace(0, cmp.jammed.t.size - 1, data["frames"]).round().astype(int)
                p = pose_from_result(geom, cmp.jammed, int(idx[sh["frame"]]))
                assert sh["bending_angle"] == pytest.approx(p.bending_angle, rel=1e-6)
                assert sh["first_scale"] == pytest.approx(p.scale_positions[0], abs=2e-5)
                assert sh["colors"] == np.asarray(p.scale_colors).reshape(-1).tolist()
                assert sh["frame"] == data["frames"] // 4
                now = (got["metrics"], json.dumps(got["jammed_y"]),
                       json.dumps([sh["first_scale"], sh["colors"], sh["bending_angle"],
                                   sh["geometry"]]),
                       json.dumps([np.round(p.scale_positions[0], 5).tolist(),
                                   np.asarray(p.scale_colors).reshape(-1).tolist(),
                                   GeometryCache.key(s.design, True)], default=str))
                if last:  # every move changed the metrics and the plot; the 3D as the core's
                    assert now[0] != last[0] and now[1] != last[1], (k, pos)
                    assert (now[2] != last[2]) == (now[3] != last[3]), (k, pos)
                    moved_3d += now[2] != last[2]
                last = now
        page.click("#explore-copy")  # the reproduce line is copyable (from file:// too)
        page.wait_for_function("() => document.getElementById('explore-copy').textContent"
                               " === 'Copied'", timeout=WAIT)
        assert moved_3d >= 3  # at least the alpha moves (the scales' own shape)
        # the hostile pin names are text on the page, not markup
        assert page.evaluate("() => document.body.innerText.includes('<!--<script>')")
        assert page.evaluate("() => document.scripts.length") == len(re.findall(
            r"<script[ >]", explored.read_text(encoding="utf-8")))
    assert not problems, problems


def test_a_states_verdicts_follow_the_validations_rules():
    """At each preset the per-state verdicts equal the validation's, for every claim judged on
    that one case (2 and 5 are judged over both bending cases there)."""
    from dataclasses import replace

    from scalejam_core.loadcases import compare
    from scalejam_core.presets import get_preset
    from scalejam_core.validate import CLAIM_METRICS, state_verdicts, validate_claims

    claims = {c.number: c.verdict for c in validate_claims()}
    checked = set()
    for preset in ("tension", "bending-straight", "bending-bent"):
        p = get_preset(preset)  # run as the validation runs it
        cmp = compare(p.design, replace(p.protocol, steps_per_cycle=2000))
        got = state_verdicts(preset, cmp, p.design.spring.l_s0)
        for n, v in got.items():
            if n not in (2, 5):
                assert v == claims[n], (preset, n)
                checked.add(n)
    assert checked == set(CLAIM_METRICS) - {2, 5}  # 1, 3, 4, 8, 9
