"""The measurement file: units from the column names, curves, and one clear error per bad file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from scalejam_core import CurveView, Measurement, Scenario, overlay_curves, parse_measurements
from scalejam_core import measurements as M
from scalejam_core.measurements import read_measurements


def rows(n: int, start: int = 0, tension: float | None = None, label: str | None = None,
         time: bool = True) -> list[str]:
    out = []
    for i in range(start, start + n):
        cells = [f"{0.5 * i:g}"] if time else []
        cells += [f"{0.1 * i:g}", f"{2.0 * i:g}"]
        if tension is not None:
            cells.append(f"{tension:g}")
        if label is not None:
            cells.append(label)
        out.append(",".join(cells))
    return out


def test_a_good_file_is_read_in_si_with_comments_and_a_bom():
    text = "\n".join(["# bench test, 2026-12-01", "", "t_s,displacement_mm,force_mN",
                      "# the first cycle", *rows(12)])
    m = parse_measurements(("\ufeff" + text).encode())
    assert m.columns == ("t_s", "displacement_mm", "force_mN")
    (c,) = m.curves
    assert c.n_points == 12 and c.wire_tension_N is None and c.label is None
    np.testing.assert_allclose(c.displacement_m, 0.1e-3 * np.arange(12))
    np.testing.assert_allclose(c.force_N, 2e-3 * np.arange(12))
    np.testing.assert_allclose(c.t_s, 0.5 * np.arange(12))
    assert c.rows[0] == 5 and c.rows[-1] == 16  # file lines: comments and blanks counted
    assert not c.displacement_m.flags.writeable


def test_tensions_and_labels_make_separate_curves_in_file_order():
    text = "\n".join(["t_s,displacement_mm,force_N,wire_tension_N,curve",
                      *rows(10, tension=5, label="A"), *rows(10, tension=0, label="A"),
                      *rows(10, 10, tension=5, label="A"), *rows(10, tension=5, label="B")])
    m = parse_measurements(text)
    assert [(c.label, c.wire_tension_N, c.n_points) for c in m.curves] == [
        ("A", 5.0, 20), ("A", 0.0, 10), ("B", 5.0, 10)]
    assert [c.name for c in m.curves] == ["A (5 N)", "A (0 N)", "B (5 N)"]
    assert m.n_points == 40


def test_overlay_arrays_per_tension_in_plot_units():
    sc = Scenario.from_preset("tension")  # jammed at 10 N, unjammed at 0 N, t_f = 120 s
    text = "\n".join(["displacement_mm,force_N,wire_tension_N", *rows(11, tension=10, time=False),
                      *rows(11, tension=0, time=False), *rows(11, tension=4, time=False)])
    overlays = overlay_curves(parse_measurements(text), sc)
    assert [o.view for o in overlays] == [CurveView.JAMMED, CurveView.UNJAMMED, CurveView.JAMMED]
    assert [o.wire_tension_N for o in overlays] == [10.0, 0.0, 4.0]
    o = overlays[0]
    np.testing.assert_allclose(o.displacement_mm, 0.1 * np.arange(11))
    np.testing.assert_allclose(o.force_mN, 2000.0 * np.arange(11))
    # without t_s the samples are evenly spaced over the scenario's cycle time
    np.testing.assert_allclose(o.t_s, np.linspace(0.0, 120.0, 11))
    # a file without tensions was measured at the scenario's jammed tension
    plain = overlay_curves(parse_measurements("\n".join(["displacement_m,force_N",
                                                         *rows(10, time=False)])), sc)
    assert plain[0].view is CurveView.JAMMED and plain[0].wire_tension_N == 10.0


def test_from_arrays_checks_as_a_file_does():
    m = Measurement.from_arrays(np.linspace(0, 0.01, 20), np.zeros(20), wire_tension_N=2.0)
    assert m.curves[0].wire_tension_N == 2.0
    x = np.linspace(0, 0.01, 20)
    f = np.zeros(20)
    f[7] = np.nan
    with pytest.raises(ValueError, match=r"row 8, column 'force_N' = nan is not a finite"):
        Measurement.from_arrays(x, f)


HEADER = "t_s,displacement_mm,force_N"


@pytest.mark.parametrize(("text", "message"), [
    # missing columns
    ("t_s,force_N\n" + "\n".join(r.split(",", 1)[1] for r in rows(12)),
     "row 1, the header has no displacement_m or displacement_mm column"),
    ("t_s,displacement_mm\n1,2\n", "row 1, the header has no force_N or force_mN column"),
    # unknown unit suffixes, and a column without one
    ("t_s,displacement_in,force_N\n", "row 1, column 'displacement_in': unknown unit 'in' for "
                                      "displacement; known: m, mm"),
    ("t_ms,displacement_mm,force_N\n", "row 1, column 't_ms': unknown unit 'ms' for t"),
    ("t_s,displacement_mm,force_kN\n", "row 1, column 'force_kN': unknown unit 'kN' for force; "
                                       "known: N, mN"),
    ("t_s,displacement,force_N\n", "row 1, column 'displacement' has no unit suffix; use "
                                   "displacement_m or displacement_mm"),
    ("t_s,displacement_mm,force_N,temperature_C\n", "row 1, column 'temperature_C' is not a "
                                                    "measurement column"),
    ("t_s\tdisplacement_mm\tforce_N\n", "(the file must be comma- or semicolon-separated)"),
    # duplicate headers
    ("t_s,displacement_mm,force_N,force_N\n", "row 1, column 'force_N' appears twice in the "
                                              "header (columns 3 and 4)"),
    ("t_s,displacement_mm,displacement_m,force_N\n", "row 1, columns 'displacement_mm' and "
                                                     "'displacement_m' both give displacement"),
    # non-numeric cells, NaN, infinity
    (HEADER + "\n" + "\n".join(rows(5)) + "\n3,abc,4\n", "row 7, column 'displacement_mm' = "
                                                        "'abc' is not a number"),
    (HEADER + "\n" + "\n".join(rows(5)) + "\n3,1,\n", "row 7, column 'force_N' = '' is not a "
                                                      "number"),
    (HEADER + "\n" + "\n".join(rows(3)) + "\n3,1,NaN\n", "row 5, column 'force_N' = 'NaN' is not "
                                                        "a finite number"),
    (HEADER + "\n" + "\n".join(rows(3)) + "\n3,-inf,1\n", "row 5, column 'displacement_mm' = "
                                                         "'-inf' is not a finite number"),
    # fewer than 10 rows per curve
    (HEADER + "\n" + "\n".join(rows(9)), "curve 'measured' has 9 rows (rows 2, 3, 4, 5, 6, "
                                         "...); at least 10 are needed"),
    ("t_s,displacement_mm,force_N,wire_tension_N\n" + "\n".join(rows(12, tension=5) +
                                                                rows(4, tension=2)),
     "curve 'f_t = 2 N' has 4 rows (rows 14, 15, 16, 17); at least 10 are needed"),
    # time that does not increase within a curve
    (HEADER + "\n" + "\n".join([*rows(6), "2,1,1", *rows(6, 7)]),
     "row 8, column 't_s' = 2 s does not increase from row 7 (2.5 s) in curve 'measured'"),
    # ragged rows, out-of-range values, an empty file
    (HEADER + "\n" + "\n".join(rows(4)) + "\n1,2\n", "row 6 has 2 cells; the header has 3 "
                                                     "columns"),
    (HEADER + "\n" + "\n".join(rows(12)) + "\n99,2000,1\n", "row 14, column 'displacement_mm' ="
                                                            " 2000 mm is out of range; valid "
                                                            "[-1000, 1000] mm"),
    ("t_s,displacement_mm,force_N,wire_tension_N\n" + "\n".join(rows(12, tension=-1)),
     "row 2, column 'wire_tension_N' = -1 N is out of range; valid [0, 1000] N"),
    ("# only a comment\n\n", "no header row"),
    (HEADER + "\n# nothing else\n", "no data rows after the header"),
    ("t_s,displacement_mm,force_N\n1,\"2\n3\",4\n", "a quoted cell spans several lines"),
    (HEADER + "\n1,1_000,2\n", "row 2, column 'displacement_mm' = '1_000' is not a number"),
])
def test_each_bad_file_gives_one_clear_error(text, message):
    with pytest.raises(ValueError) as e:
        parse_measurements(text, source="bench.csv")
    assert str(e.value).startswith("bench.csv: ")
    assert message in str(e.value), str(e.value)
    assert "\n" not in str(e.value)


def test_a_file_over_the_size_limit_is_refused_before_it_is_parsed(tmp_path, monkeypatch):
    path = tmp_path / "huge.csv"
    with path.open("wb") as fh:  # sparse: no 20 MiB written
        fh.truncate(M.MAX_MEASUREMENT_BYTES + 1)

    def never(*a, **k):
        raise AssertionError("the file was read")

    with monkeypatch.context() as mp:
        mp.setattr(M, "parse_measurements", never)
        mp.setattr(type(path), "read_bytes", never)
        with pytest.raises(ValueError, match=r"is 20,971,521 bytes; the limit is 20,971,520"):
            M.read_measurements(path)
    # bytes handed over directly (an upload) are measured before they are decoded
    with pytest.raises(ValueError, match=r"is 20,971,521 bytes; the limit is 20,971,520"):
        M.parse_measurements(b"\xff" * (M.MAX_MEASUREMENT_BYTES + 1))


def test_a_file_whose_size_stat_does_not_know_is_read_to_the_limit_plus_one_byte(
        reads_at_most):
    # catches a stat-then-read_bytes() reader: a pipe or device (size 0) was read whole
    opened = reads_at_most("/dev/zero", M.MAX_MEASUREMENT_BYTES + 1)
    with pytest.raises(ValueError, match=r"^/dev/zero: measurement file is over 20,971,520 "
                                         r"bytes; the limit is 20,971,520 bytes$"):
        M.read_measurements("/dev/zero")
    assert len(opened) == 1


def test_a_missing_file_and_a_directory_are_named(tmp_path):
    with pytest.raises(ValueError, match="No such file"):
        M.read_measurements(tmp_path / "nope.csv")
    with pytest.raises(ValueError, match="is a directory"):
        M.read_measurements(tmp_path)


def test_non_utf8_is_refused_with_its_row():
    with pytest.raises(ValueError, match="row 3 is not UTF-8 text"):
        parse_measurements(HEADER.encode() + b"\n1,2,3\n\xff,1,1\n")


# --- other shapes of file (issue 21.5) --------------------------------------------------------

def _plain(n: int = 12) -> str:
    rows = [f"{0.1 * i!r},{0.5 * i!r},{0.01 * i * i!r}" for i in range(n)]
    return "t_s,displacement_mm,force_N\n" + "\n".join(rows) + "\n"


def test_semicolons_and_decimal_commas_read_as_the_comma_file():
    plain = parse_measurements(_plain())
    semi = parse_measurements(_plain().replace(",", ";").replace(".", ","))
    for a, b in zip(plain.curves, semi.curves, strict=True):
        np.testing.assert_array_equal(a.displacement_m, b.displacement_m)
        np.testing.assert_array_equal(a.force_N, b.force_N)
        np.testing.assert_array_equal(a.t_s, b.t_s)
    lines = _plain().replace(",", ";").replace(".", ",").splitlines()
    with pytest.raises(ValueError, match=r"row 3 has 4 cells; the header has 3 columns"):
        parse_measurements("\n".join([*lines[:2], lines[2] + ";7", *lines[3:]]))
    with pytest.raises(ValueError, match=r"row 2, column 'force_N' = '0,0,1' is not a number"):
        parse_measurements("\n".join([lines[0], "0;0;0,0,1", *lines[2:]]))


def test_units_in_brackets_and_aliases():
    text = _plain().replace("t_s,displacement_mm,force_N", "time [s],position [mm],force [mN]")
    m = parse_measurements(text)
    plain = parse_measurements(_plain())
    np.testing.assert_array_equal(m.curves[0].displacement_m, plain.curves[0].displacement_m)
    np.testing.assert_allclose(m.curves[0].force_N, plain.curves[0].force_N * 1e-3, rtol=1e-15)
    with pytest.raises(ValueError, match=r"column 'force_kN': unknown unit 'kN' for force"):
        parse_measurements(_plain().replace("force_N", "force [kN]"))


def test_columns_map_names_and_ignore_the_rest():
    text = _plain().replace("t_s,displacement_mm,force_N", "zeit,weg_mm,kraft [N]")
    with pytest.raises(ValueError, match="column 'zeit' is not a measurement column"):
        parse_measurements(text)
    m = parse_measurements(text, columns={"position": "weg_mm", "force": "kraft [N]"})
    plain = parse_measurements(_plain())
    np.testing.assert_array_equal(m.curves[0].force_N, plain.curves[0].force_N)
    assert m.curves[0].t_s is None and m.columns == ("zeit", "weg_mm", "kraft [N]")
    for columns, words in (({"position": "way_mm", "force": "kraft [N]"},
                            "has no column 'way_mm'"),
                           ({"position": "zeit", "force": "kraft [N]"},
                            "position='zeit' carries no unit of displacement"),
                           ({"speed": "zeit"}, "'speed' is not a measurement column")):
        with pytest.raises(ValueError, match=words):
            parse_measurements(text, columns=columns)


def test_a_simulated_cycle_can_be_fitted(tmp_path, capsys):
    from scalejam_core.cli import main

    sim = tmp_path / "sim.csv"
    assert main(["simulate", "tension", "--set", "mu_s=0.036", "--csv", str(sim)]) == 0
    capsys.readouterr()
    m = read_measurements(sim)
    assert "jammed run's force (jammed_force_N)" in m.note
    assert len(m.curves) == 1 and m.curves[0].wire_tension_N is None
    assert main(["fit", str(sim), "tension", "--free", "mu_s", "--starts", "1", "--json"]) == 0
    out, err = capsys.readouterr()
    assert "jammed_force_N" in err  # said which run's force is fitted
    doc = json.loads(out)
    assert doc["parameters"]["mu_s"]["value"] == pytest.approx(0.036, rel=1e-3)
    # another run by --columns (its tension is the jammed one: the map names only columns)
    m2 = read_measurements(sim, columns={"displacement": "displacement_m",
                                         "force": "unjammed_force_N"})
    assert not np.array_equal(m2.curves[0].force_N, m.curves[0].force_N)


def test_the_vectorised_reader_agrees_with_the_strict_one():
    """A valid file goes through pandas; from_arrays cell by cell: the same curves, bit for bit."""
    rng = np.random.default_rng(3)
    n = 60
    x = rng.normal(0.0, 1e-3, n)
    f = rng.normal(0.0, 1.0, n) * 10.0 ** rng.integers(-9, 3, n)
    w = np.repeat([2.0, 0.0, 2.0], n // 3)
    label = np.repeat(["b", "a", "a"], n // 3)
    lines = ["# comment", "", "curve,displacement_m,force_N,wire_tension_N"]
    for k in range(n):
        lines.append(f"{label[k]},{float(x[k])!r},{float(f[k])!r},{float(w[k])!r}")
        if k == 7:
            lines += ["   ", "  # an indented comment"]
    fast = parse_measurements("\r\n".join(lines) + "\r\n")
    strict = Measurement.from_arrays(x, f, wire_tension_N=w, curve=list(label))
    assert [c.name for c in fast.curves] == [c.name for c in strict.curves] == \
        ["b (2 N)", "a (0 N)", "a (2 N)"]
    for a, b in zip(fast.curves, strict.curves, strict=True):
        np.testing.assert_array_equal(a.displacement_m, b.displacement_m)
        np.testing.assert_array_equal(a.force_N, b.force_N)
    # file line numbers: the header is line 3, two skipped lines after the eighth data row
    assert fast.curves[0].rows[:3].tolist() == [4, 5, 6]
    assert fast.curves[0].rows[-1] == 3 + 20 + 2
    bad = [*lines[:12], "a,0.001,oops,2.0", *lines[13:]]
    with pytest.raises(ValueError, match=r"row 13, column 'force_N' = 'oops' is not a number"):
        parse_measurements("\n".join(bad))
