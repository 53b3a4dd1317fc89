"""The one-file review (`scalejam report`, the explorer's export) and `scalejam compare`."""

from __future__ import annotations

import json
import math
import re

import pytest
from scalejam_app.cli import main as app_main

from scalejam_core.cli import main as core_main

MAX_REVIEW_BYTES = 10_000_000  # issue 11.4: under 10 MB for a preset


def _run(capsys, fn, *argv):
    code = fn(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _data(text: str) -> dict:
    m = re.search(r'<script type="application/json" id="scalejam-data">(.*?)</script>', text,
                  re.S)
    assert m is not None
    return json.loads(m.group(1).replace("<\\/", "</"))


@pytest.fixture(scope="module")
def review(tmp_path_factory):
    d = tmp_path_factory.mktemp("review")
    pin = d / "a.json"
    assert core_main(["simulate", "bending-bent", "--save-params", str(pin)]) == 0
    out = d / "review.html"
    code = app_main(["report", "bending-bent", "--set", "f_t=3", "--option",
                     "return_limit=cone", "--pin", str(pin), "--out", str(out)])
    assert code == 0
    return out


def test_the_review_holds_what_simulate_prints(review, capsys):
    text = review.read_text(encoding="utf-8")
    code, out, _ = _run(capsys, core_main, "simulate", "bending-bent", "--set", "f_t=3",
                        "--option", "return_limit=cone", "--json")
    assert code == 0
    assert _data(text)["simulate"] == json.loads(out)
    assert review.stat().st_size < MAX_REVIEW_BYTES


def test_the_review_is_self_contained_and_stamped(review):
    text = review.read_text(encoding="utf-8")
    # offline: no tag loads anything from anywhere (plotly.js's own code mentions URLs in
    # strings it never fetches; the Chromium test opens the file with the network off)
    tags = re.sub(r"<script[^>]*>.*?</script>", "", text, flags=re.S)
    assert "<script src" not in text and not re.search(r'(src|href)="(https?:)?//', tags)
    assert text.count("Plotly.newPlot(") == 2  # hysteresis and force-time (no pressure)
    assert len(re.findall(r"plotly\.js v\d", text)) <= 1  # plotly.js embedded once
    assert "__VISER_EMBED_DATA__" in text  # the 3D recording in viser's own client
    for needle in ("scalejam", "git commit", "scenario digest (SHA-256)", "Python", "numpy",
                   "viser", "reproduce (CLI)", "scalejam report bending-bent --set f_t=3",
                   "?preset=bending-bent&amp;f_t=3&amp;return_limit=cone"):
        assert needle in text, needle
    data = _data(text)
    assert data["pins"][0]["name"] == "A" and data["pins"][0]["scenario"]["preset"] == \
        "bending-bent"
    assert re.search(r"wire tension f_t \[N\]</td><td>3</td><td>N</td><td>changed", text)
    assert re.search(r"return_limit</td><td>cone</td><td>changed", text)
    assert "A: jammed (1.5 N)" in text  # the pin's curves are overlaid


def test_the_explorer_exports_the_same_review(tmp_path):
    import viser
    from scalejam_app.page import RecordingPage
    from scalejam_app.session import Session

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    page = RecordingPage()
    s = Session(server.gui, server.scene, server.atomic, page, preset="bending-bent")
    try:
        assert s.wait_ready(60)
        s.pin()
        assert s.runner.wait_idle(60)
        s.w.exports["review"].value = True
        text = page.files["scalejam-bending-bent-review.html"].decode()
        assert _data(text)["pins"][0]["name"] == "A"
        assert _data(text)["digest"] == s.state.digest()
        # issue 19: sliders over the parameter last changed (nothing yet: the wire tension)
        m = re.search(r'id="scalejam-explore">(.*?)</script>', text, re.S)
        assert m is not None
        axes = json.loads(m.group(1))["axes"]
        assert [a["name"] for a in axes] == ["f_t"] and len(axes[0]["values"]) == 11
    finally:
        s.close()
        server.stop()


def test_export_explores_the_setting_last_changed():
    from scalejam_app.explore import changed_name, export_axes

    from scalejam_core.scenario import Scenario, quantity

    s = Scenario.from_preset("bending-bent")
    t = s.with_values({"mu_s": 0.2})
    assert changed_name(s, t, "f_t") == "mu_s"
    assert changed_name(t, t, "f_t") == "f_t"  # no change: the last one stays
    (ax,) = export_axes(t, "f_t")
    assert ax.name == "f_t" and (ax.values[0], ax.values[-1]) == quantity("f_t").ui
    # mu_s's slider starts at 0, below this design's mu_c: half to 1.5 times the value
    (ax,) = export_axes(t, "mu_s")
    assert ax.name == "mu_s" and (ax.values[0], ax.values[-1]) == (0.1, 0.3)
    assert export_axes(t, None)[0].name == "f_t"
    assert export_axes(s.with_values({"r_0": math.inf}), "r_0") == ()  # a straight module


def test_report_refuses_a_directory_and_too_many_pins(tmp_path, capsys):
    code, _, err = _run(capsys, app_main, "report", "tension", "--out", str(tmp_path))
    assert code == 2 and "is a directory" in err
    pin = tmp_path / "p.json"
    core_main(["simulate", "tension", "--save-params", str(pin)])
    capsys.readouterr()
    code, _, err = _run(capsys, app_main, "report", "tension", *["--pin", str(pin)] * 5,
                        "--out", str(tmp_path / "r.html"))
    assert code == 2 and "at most 4 pins" in err


def test_compare_prints_the_same_numbers_as_simulate(tmp_path, capsys):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    _run(capsys, core_main, "simulate", "bending-bent", "--save-params", str(a))
    _run(capsys, core_main, "simulate", "bending-bent", "--set", "f_t=3", "--save-params",
         str(b))
    _, ja, _ = _run(capsys, core_main, "simulate", "--params", str(a), "--json")
    _, jb, _ = _run(capsys, core_main, "simulate", "--params", str(b), "--json")
    code, out, _ = _run(capsys, core_main, "compare", str(a), str(b), "--json")
    assert code == 0
    doc = json.loads(out)
    for design, ref in zip(doc["designs"], (ja, jb), strict=True):
        got = {k: v for k, v in design.items() if k not in ("name", "file")}
        assert got == json.loads(ref)
    ra, rb = json.loads(ja), json.loads(jb)
    want = rb["jammed"]["peak_force_N"] / ra["jammed"]["peak_force_N"]
    assert doc["vs_first"]["B"]["jammed_peak_force_N"] == pytest.approx(want, rel=1e-12)
    code, text, _ = _run(capsys, core_main, "compare", str(a), str(b))
    assert code == 0 and "B/A" in text and "jammed peak force [mN]" in text
    code, _, err = _run(capsys, core_main, "compare", str(a))
    assert code == 2 and "at least two" in err
