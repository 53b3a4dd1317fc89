"""The command line: JSON shape, CSV, tables and exit codes for bad input."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from scalejam_core.cli import main

METRIC_KEYS = {"wire_tension_N", "peak_force_N", "break_force_N", "break_displacement_m",
               "elastic_stiffness_N_per_m", "plastic_stiffness_N_per_m",
               "secant_stiffness_N_per_m", "loop_energy_J", "end_force_N", "self_locking"}


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_json_has_exactly_the_documented_shape(capsys):
    code, out, _ = run(capsys, "simulate", "tension", "--json")
    assert code == 0
    doc = json.loads(out)
    assert set(doc) == {"preset", "reading", "load_case", "jammed", "unjammed", "ratios",
                        "resolution", "warnings"}
    assert (doc["preset"], doc["reading"], doc["load_case"]) == ("tension", "as-published",
                                                                 "tension")
    assert set(doc["jammed"]) == METRIC_KEYS and set(doc["unjammed"]) == METRIC_KEYS
    assert set(doc["ratios"]) == {"peak_force", "elastic_stiffness", "plastic_stiffness",
                                  "secant_stiffness"}
    assert doc["unjammed"]["break_force_N"] is None  # null where a value does not exist
    # the unjammed run never breaks: its whole loading branch is what the plastic one is over
    assert doc["ratios"]["plastic_stiffness"] == pytest.approx(
        doc["jammed"]["plastic_stiffness_N_per_m"] / doc["unjammed"]["elastic_stiffness_N_per_m"])
    assert doc["jammed"]["peak_force_N"] == pytest.approx(1.5216, rel=1e-3)
    assert doc["resolution"]["auto"] and doc["resolution"]["converged"]
    assert doc["resolution"]["steps_per_cycle"] >= 2000 and doc["warnings"] == []


def test_set_option_and_reading_change_the_result(capsys):
    _, base, _ = run(capsys, "simulate", "bending-bent", "--json")
    _, out, _ = run(capsys, "simulate", "bending-bent", "--json", "--set", "f_t=3",
                    "--set", "d_s=40", "--option", "return_limit=cone",
                    "--reading", "physics-corrected", "--steps", "500")
    a, b = json.loads(base), json.loads(out)
    assert b["reading"] == "physics-corrected"
    assert b["jammed"]["wire_tension_N"] == 3.0
    assert a["jammed"]["peak_force_N"] != b["jammed"]["peak_force_N"]


def test_set_uses_display_units(capsys):
    # d_s is given in mm: 38.2 mm is the Table 1 value, so the result must not change
    _, base, _ = run(capsys, "simulate", "tension", "--json")
    _, same, _ = run(capsys, "simulate", "tension", "--json", "--set", "d_s=38.2",
                     "--set", "alpha=50")
    assert json.loads(base) == json.loads(same)


def test_csv_writes_both_time_series(capsys, tmp_path):
    path = tmp_path / "out.csv"
    code, out, _ = run(capsys, "simulate", "bending-straight", "--csv", str(path), "--steps", "100")
    assert code == 0 and "peak force" in out
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:3] == ["t_s", "displacement_m", "bending_angle_rad"]
    assert "jammed_force_N" in rows[0] and "unjammed_force_N" in rows[0]
    assert len(rows) == 1 + 101
    assert float(rows[-1][1]) == 0.0


@pytest.mark.parametrize(("argv", "needle"), [
    (["simulate", "tension", "--set", "d_s=-1"], "spring.d_s"),
    (["simulate", "tension", "--set", "d_s=abc"], "'abc' is not a number"),
    (["simulate", "tension", "--set", "bogus=1"], "unknown parameter 'bogus'"),
    (["simulate", "tension", "--set", "d_s"], "expected NAME=VALUE"),
    (["simulate", "tension", "--option", "kinematics=bogus"], "option kinematics"),
    (["simulate", "tension", "--option", "bogus=1"], "unknown option 'bogus'"),
    (["simulate", "tension", "--steps", "3"], "--steps 3"),
    (["simulate", "bending-bent", "--set", "amplitude=30"], "amplitude must be in"),
    (["simulate", "tension", "--set", "mu_c=0.5"], "friction.mu_c"),
    (["simulate", "tension", "--csv", "/nonexistent/dir/x.csv"], "does not exist"),
])
def test_bad_input_exits_2_with_one_line(capsys, argv, needle):
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert needle in err
    assert err.count("\n") == 1 and err.startswith("scalejam: error:")


def test_argparse_errors_exit_nonzero(capsys):
    with pytest.raises(SystemExit) as e:
        main(["simulate", "nonsense"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["simulate", "tension", "--reading", "sloppy"])
    assert e.value.code == 2


def test_presets_lists_sources(capsys):
    code, out, _ = run(capsys, "presets")
    assert code == 0
    for name in ("tension", "bending-straight", "bending-bent", "antagonistic"):
        assert f"\n{name}\n" in f"\n{out}"
    assert out.count("source:") == 4


def test_validate_prints_each_claim_with_a_verdict(capsys):
    code, out, _ = run(capsys, "validate", "--steps", "500")
    assert code == 0
    assert out.count("verdict:") == 9
    assert "NOT" in out and "PARTLY" in out and "REPRODUCED" in out
    assert "cannot be reproduced from the text" in out


def test_help_lists_units_for_set():
    out = subprocess.run([sys.executable, "-m", "scalejam_core", "simulate", "--help"],
                         capture_output=True, text=True, check=True).stdout
    assert "d_s" in out and "[mm]" in out and "[GPa]" in out and "[deg]" in out
    assert "return_limit" in out and "backlash | cone" in out


def test_save_params_then_run_them_again(capsys, tmp_path):
    path = tmp_path / "p.json"
    code, first, _ = run(capsys, "simulate", "bending-bent", "--set", "f_t=2", "--json",
                         "--save-params", str(path))
    assert code == 0
    code, again, _ = run(capsys, "simulate", "--params", str(path), "--json")
    assert code == 0 and json.loads(again) == json.loads(first)
    code, _, err = run(capsys, "simulate")
    assert code == 2 and "PRESET or --params" in err
    path.write_text("{}")
    code, _, err = run(capsys, "simulate", "--params", str(path))
    assert code == 2 and "missing key" in err


def test_serve_with_a_token_prints_only_the_url_that_answers():
    """Issue 20.12: viser's own boxed banner showed the bare URL, which answers 403."""
    import os
    import time

    env = {**os.environ, "SCALEJAM_TOKEN": "a-test-token"}
    proc = subprocess.Popen([sys.executable, "-m", "scalejam_app", "--port", "0", "--fast-render"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    lines = []
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            lines.append(line)
            if line.startswith("scalejam explorer: ") or (not line and proc.poll() is not None):
                break
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
    assert lines[-1].startswith("scalejam explorer: http://127.0.0.1:"), lines
    assert "/t/a-test-token/" in lines[-1]
    assert not any("http" in ln or "viser" in ln for ln in lines[:-1]), lines


@pytest.mark.parametrize("kind", ["sparse file", "device"])
def test_a_parameter_file_over_the_limit_is_refused_after_at_most_the_limit_plus_one_byte(
        capsys, tmp_path, reads_at_most, kind):
    # catches Path.read_bytes() before the size check: a 1 GB file was read whole first
    from scalejam_core.paramfile import MAX_PARAMETER_FILE_BYTES as cap

    path = tmp_path / "big.json" if kind == "sparse file" else Path("/dev/zero")
    if kind == "sparse file":
        with path.open("wb") as fh:  # a sparse file: nothing written to disk
            fh.truncate(cap + 2**20)
    opened = reads_at_most(path, cap + 1)
    code, _, err = run(capsys, "simulate", "--params", str(path))
    size = f"{cap + 2**20:,} bytes" if kind == "sparse file" else f"over {cap:,} bytes"
    assert code == 2 and len(opened) == 1
    assert f"--params {path}: parameter file is {size}; the limit is {cap:,} bytes" in err


def test_export_mesh_takes_set_and_params(tmp_path, capsys):
    """Issue 20.10: the scale's shape depends on the design, so a changed design exports."""
    base, changed, from_file = (tmp_path / n for n in ("a.stl", "b.stl", "c.stl"))
    assert run(capsys, "export-mesh", "--preset", "bending-bent", "--out", str(base))[0] == 0
    code, out, err = run(capsys, "export-mesh", "--preset", "bending-bent", "--set", "r_o=3",
                         "--out", str(changed))
    assert code == 0, err
    assert "bending-bent" in out and changed.read_bytes() != base.read_bytes()
    params = tmp_path / "p.json"
    assert run(capsys, "simulate", "bending-bent", "--set", "r_o=3", "--steps", "64",
               "--save-params", str(params))[0] == 0
    assert run(capsys, "export-mesh", "--params", str(params), "--out", str(from_file))[0] == 0
    assert from_file.read_bytes() == changed.read_bytes()
    code, _, err = run(capsys, "export-mesh", "--set", "r_o=-1", "--out", str(base))
    assert code == 2 and "r_o" in err


def test_a_radians_looking_angle_is_one_warning_line_of_the_cli():
    """Issue 21.7: --set alpha=0.8727 warns as the CLI's own line, not as a Python warning."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "scalejam_core", "simulate", "tension", "--set",
                        "alpha=0.8727", "--steps", "200"], capture_output=True, text=True,
                       check=False)
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if "radians" in ln]
    assert lines == [lines[0]] and lines[0].startswith(
        "scalejam: warning: alpha = 0.8727 deg looks like an angle in radians"), r.stderr
    assert "AngleUnitWarning" not in r.stderr
