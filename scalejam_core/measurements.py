"""Measured force-displacement cycles: the CSV a bench test writes, read strictly.

A measurement file is comma-separated text (by default) with one header row; lines starting
with ``#`` are comments and blank lines are skipped. Column names carry their unit as a
suffix, as in ``scalejam simulate --csv``:

* ``displacement_m`` or ``displacement_mm`` (required): the spring extension in tension, the tip
  displacement x_e in bending;
* ``force_N`` or ``force_mN`` (required);
* ``t_s`` (optional): without it the samples of a curve are taken as evenly spaced over the
  scenario's protocol duration (cycles x period);
* ``wire_tension_N`` (optional, per row) and ``curve`` (optional, any label): rows that differ
  in either belong to different curves of one joint fit.

Other shapes are read too: units in brackets (``position [mm]``, ``force [mN]``; ``position``
is displacement and ``time`` is t), a ``;``-separated file (its header has semicolons and no
commas) with decimal commas, the columns a caller names (``columns=``, ``--columns``; the rest
are ignored), and a ``scalejam simulate --csv`` file, read as its jammed run's cycle (the
:attr:`Measurement.note` says so).

Every refusal is one ``ValueError`` naming the row (the line number of the file, header and
comments counted, so that an editor finds it), the column, the value and what is allowed. A
file over :data:`MAX_MEASUREMENT_BYTES` is refused before it is parsed. Values are SI inside
(m, N, s); :class:`CurveOverlay` gives the plot units (mm, mN) at the edge.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .fileio import read_capped
from .loadcases import wire_tensions
from .protocols import MAX_SAMPLES, SampledProtocol

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["MAX_MEASUREMENT_BYTES", "MAX_MEASUREMENT_ROWS", "MIN_CURVE_ROWS", "CurveOverlay",
           "CurveView", "MeasuredCurve", "Measurement", "overlay_curves", "parse_measurements",
           "read_measurements"]

# 20 MiB: about a million rows of three numbers, fifty 2,000-point cycles at every tension of a
# test campaign many times over; the explorer may cap its uploads lower.
MAX_MEASUREMENT_BYTES = 20 * 1024 * 1024
# A curve drives one model run, so no file may hold more rows than a run may have samples.
MAX_MEASUREMENT_ROWS = MAX_SAMPLES
# Fewer points than this cannot show a loading and an unloading branch.
MIN_CURVE_ROWS = 10
_WHAT = "measurement file"
_ODD_BREAKS = "\x0b\x0c\x1c\x1d\x1e"  # and, beyond ASCII, the three below
_ODD_BREAKS_RE = re.compile("[\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]")

# column base name -> {unit suffix: factor to SI}
_UNITS: dict[str, dict[str, float]] = {
    "displacement": {"m": 1.0, "mm": 1e-3},
    "force": {"N": 1.0, "mN": 1e-3},
    "t": {"s": 1.0},
    "wire_tension": {"N": 1.0},
}
_REQUIRED = ("displacement", "force")
# other names a bench file (or --columns) may give a base: position [mm] is displacement_mm
_ALIASES = {"position": "displacement", "time": "t", "tension": "wire_tension"}
# ``scalejam simulate --csv`` writes one force per run: the jammed one is fitted by default
_SIMULATED_RUNS = ("jammed", "unjammed")
_LABEL = "curve"
# SampledProtocol accepts |x| <= 1 m; the wire tension's range is LoadCase.f_t's.
_DISPLACEMENT_LIMIT = 1.0  # [m]
_TENSION_RANGE = (0.0, 1000.0)  # [N]


class CurveView(str, Enum):
    """Which of the explorer's runs a measured curve belongs beside."""

    JAMMED = "jammed"
    UNJAMMED = "unjammed"


def _columns_text() -> str:
    return ("displacement_m or displacement_mm, force_N or force_mN, and optionally t_s, "
            "wire_tension_N, curve")


@dataclass(frozen=True, eq=False)
class MeasuredCurve:
    """One measured cycle (or several): samples in file order, SI units.

    ``wire_tension_N`` is None when the file has no ``wire_tension_N`` column: the curve was
    measured at the scenario's jammed wire tension. ``t_s`` is None when the file has no time
    column. ``rows`` are the file's line numbers of the samples (for messages).
    """

    label: str | None
    wire_tension_N: float | None
    displacement_m: np.ndarray = field(repr=False)
    force_N: np.ndarray = field(repr=False)
    t_s: np.ndarray | None = field(repr=False)
    rows: np.ndarray = field(repr=False)

    @property
    def n_points(self) -> int:
        return int(self.displacement_m.size)

    @property
    def name(self) -> str:
        """A short name for tables and legends: the label, the tension, or both."""
        tension = None if self.wire_tension_N is None else f"{self.wire_tension_N:g} N"
        if self.label is not None and tension is not None:
            return f"{self.label} ({tension})"
        return self.label or (f"f_t = {tension}" if tension else "measured")

    def times(self, duration: float) -> np.ndarray:
        """The sample times [s]: measured, or evenly spaced over ``duration`` [s]."""
        if self.t_s is not None:
            return self.t_s
        return np.linspace(0.0, duration, self.n_points)

    def protocol(self, duration: float) -> SampledProtocol:
        """The measured displacement history as a protocol the model runs over."""
        return SampledProtocol(self.times(duration), self.displacement_m)


@dataclass(frozen=True, eq=False)
class Measurement:
    """The curves of one measurement file, in the order they first appear."""

    curves: tuple[MeasuredCurve, ...]
    columns: tuple[str, ...] = ()  # the header as given
    source: str = _WHAT
    note: str = ""  # how the file was read, when it is not plain (a simulated cycle)

    @property
    def n_points(self) -> int:
        return sum(c.n_points for c in self.curves)

    @property
    def has_time(self) -> bool:
        return all(c.t_s is not None for c in self.curves)

    @classmethod
    def from_arrays(cls, displacement_m: Sequence[float] | np.ndarray,
                    force_N: Sequence[float] | np.ndarray, *,
                    t_s: Sequence[float] | np.ndarray | None = None,
                    wire_tension_N: float | Sequence[float] | np.ndarray | None = None,
                    curve: str | Sequence[str] | None = None,
                    source: str = "measurement") -> Measurement:
        """A measurement from arrays in SI, checked as a file is (row N is sample N, from 1).

        ``wire_tension_N`` and ``curve`` may be one value for every sample or one per sample.
        """
        x = np.asarray(displacement_m, dtype=np.float64).ravel()
        n = x.size
        cols: dict[str, list[float] | list[str]] = {
            "displacement_m": x.tolist(),
            "force_N": np.asarray(force_N, dtype=np.float64).ravel().tolist()}
        if t_s is not None:
            cols["t_s"] = np.asarray(t_s, dtype=np.float64).ravel().tolist()
        if wire_tension_N is not None:
            w = np.broadcast_to(np.asarray(wire_tension_N, dtype=np.float64), (n,))
            cols["wire_tension_N"] = w.tolist()
        if curve is not None:
            labels = [curve] * n if isinstance(curve, str) else [str(c) for c in curve]
            cols["curve"] = labels
        for name, values in cols.items():
            if len(values) != n:
                raise ValueError(f"{source}: {name} has {len(values)} samples but "
                                 f"displacement_m has {n}")
        rows = [[cols[k][i] for k in cols] for i in range(n)]
        return _build(list(cols), rows, list(range(1, n + 1)), source, numeric=True)


def read_measurements(path: str | Path, columns: Mapping[str, str] | None = None
                      ) -> Measurement:
    """Read a measurement file; no more than the size limit plus one byte is read.

    ``columns`` maps a base (displacement or position, force, t or time, wire_tension, curve)
    to the file's column that holds it; see :func:`parse_measurements`.
    """
    p = Path(path)
    try:
        data = read_capped(p, MAX_MEASUREMENT_BYTES, f"{p}: {_WHAT}")
    except IsADirectoryError:
        raise ValueError(f"{p}: is a directory; give a {_WHAT} (CSV)") from None
    except OSError as e:
        raise ValueError(f"{p}: {e.strerror or e}") from None
    return parse_measurements(data, source=str(p), columns=columns)


def parse_measurements(data: bytes | str, source: str = _WHAT,
                       columns: Mapping[str, str] | None = None) -> Measurement:
    """Parse a measurement CSV (bytes or text); see the module docstring for the format.

    A header without commas but with semicolons makes a ``;``-separated file, whose numbers
    may have decimal commas (``1,5``). ``columns`` maps bases to the file's column names
    (``{"position": "displacement_mm", "force": "Kraft [mN]"}``); the file's other columns are
    then ignored. A ``scalejam simulate --csv`` file is read as its jammed run's cycle.
    """
    raw = data.encode() if isinstance(data, str) else bytes(data)
    if len(raw) > MAX_MEASUREMENT_BYTES:
        raise ValueError(f"{source} is {len(raw):,} bytes; the limit is "
                         f"{MAX_MEASUREMENT_BYTES:,} bytes")
    try:
        text = raw.decode("utf-8-sig")  # a spreadsheet's byte-order mark is allowed
    except UnicodeDecodeError as e:
        bad_row = raw[:e.start].count(b"\n") + 1
        raise ValueError(f"{source}: row {bad_row} is not UTF-8 text") from None
    lines, numbers = _data_lines(text)
    if not lines:
        raise ValueError(f"{source}: no header row; the columns are {_columns_text()}")
    if len(lines) - 1 > MAX_MEASUREMENT_ROWS:
        raise ValueError(f"{source} has {len(lines) - 1:,} data rows; the limit is "
                         f"{MAX_MEASUREMENT_ROWS:,}")
    head = lines.head()
    semicolons = "," not in head and ";" in head
    delimiter = ";" if semicolons else ","
    try:
        first = next(csv.reader([head], strict=True, delimiter=delimiter))
    except csv.Error:
        first = None  # the full reader below names the row
    if first is not None and len(lines) > 1:
        header = [h.strip() for h in first]
        names, note = _select(header, columns, source, int(numbers[0]))
        fast = _read_columns(lines, names, delimiter, semicolons)
        if fast is not None:
            return _build(names, [], numbers[1:], source, header_row=int(numbers[0]),
                          shown=header, note=note, cells=fast)
    # the strict reader, row by row: every refusal names its row and column
    rows = list(lines)
    reader = csv.reader(rows, strict=True, delimiter=delimiter)
    try:
        parsed = list(reader)
    except csv.Error as e:
        bad_row = numbers[min(reader.line_num, len(numbers)) - 1]
        raise ValueError(f"{source}: row {bad_row} is not valid CSV: {e}") from None
    if len(parsed) != len(lines):  # a quoted cell spans lines: rows no longer match lines
        raise ValueError(f"{source}: a quoted cell spans several lines; each row must be "
                         "one line")
    header = [h.strip() for h in parsed[0]]
    names, note = _select(header, columns, source, int(numbers[0]))
    return _build(names, parsed[1:], numbers[1:], source, header_row=int(numbers[0]),
                  comma=semicolons, shown=header, note=note)


class _Lines(Sequence[str]):
    """The header and data lines of a file (no comments, no blank lines), kept as one text."""

    def __init__(self, data: bytes, count: int) -> None:
        self.data, self.n = data, count  # UTF-8, each line ending in a line break
        self._split: list[str] | None = None

    def head(self) -> str:
        """The first line (the header)."""
        return self.data[:self.data.index(b"\n")].decode()

    def body(self) -> bytes:
        """The data lines (the header's dropped) as one text."""
        return self.data[self.data.index(b"\n") + 1:]

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i: Any) -> Any:
        if self._split is None:
            self._split = self.data.decode().split("\n")[:self.n]
        return self._split[i]


def _data_lines(text: str) -> tuple[_Lines, np.ndarray]:
    """The lines that are neither blank nor comments, and their line numbers (from 1).

    Vectorised: only lines whose first byte is blank, ``#`` or beyond ASCII are looked at.
    """
    odd = (any(c in text for c in _ODD_BREAKS) if text.isascii()
           else _ODD_BREAKS_RE.search(text) is not None)
    if odd:  # line breaks str.splitlines knows and a bench file does not
        text = "\n".join(text.splitlines())
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    data = text.encode()
    arr = np.frombuffer(data, dtype=np.uint8)
    breaks = np.flatnonzero(arr == 10)
    starts = np.concatenate(([0], breaks + 1))
    ends = np.concatenate((breaks, [len(data)]))
    first = np.full(starts.size, 10, dtype=np.uint8)  # an empty last line reads as a break
    inside = starts < len(data)
    first[inside] = arr[starts[inside]]
    maybe = np.flatnonzero(np.isin(first, np.frombuffer(b" \t\n\x0b\x0c#", np.uint8))
                           | (first >= 0x80))
    skipped = [int(i) for i in maybe
               if not (line := data[starts[i]:ends[i]].decode().strip()) or line[0] == "#"]
    pieces, last = [], 0
    for i in skipped:
        pieces.append(data[last:starts[i]])
        last = int(starts[i + 1]) if i + 1 < starts.size else len(data)
    pieces.append(data[last:])
    body = b"".join(pieces)
    if body and not body.endswith(b"\n"):
        body += b"\n"
    keep = np.ones(starts.size, dtype=bool)
    keep[np.asarray(skipped, dtype=np.int64)] = False
    numbers = np.flatnonzero(keep) + 1
    return _Lines(body, int(numbers.size)), numbers


def _read_columns(lines: _Lines, names: Sequence[str | None], delimiter: str,
                  comma: bool) -> dict[int, np.ndarray] | None:
    """The read columns of the data lines, parsed at once by pandas (its C reader).

    None when anything is off (a cell that is not a finite number, a short or long row, an
    empty cell, a quoted line break, an unknown column): then the strict reader runs and names
    the row. Numbers parse to the same doubles as ``float()`` (tests/test_measurements.py).
    """
    import pandas as pd  # noqa: PLC0415 (a large import; only measurement files need it)

    width = len(names)
    used = [j for j, n in enumerate(names) if n is not None]
    if any(not names[j] or _column_base(str(names[j])) is None for j in used):
        return None
    label = [j for j in used if names[j] == _LABEL]
    dtype: dict[int, Any] = {j: (str if j in label else np.float64) for j in used}
    try:
        frame = pd.read_csv(io.BytesIO(lines.body()), sep=delimiter, header=None,
                            names=list(range(width)), dtype=dtype, engine="c",
                            decimal="," if comma else ".",
                            skip_blank_lines=False, comment=None, quotechar='"',
                            doublequote=True, na_filter=True, keep_default_na=True)
    except (ValueError, pd.errors.ParserError):
        return None
    numeric = [j for j in used if j not in label]
    others = [j for j in range(width) if j not in numeric]  # a short row leaves them empty
    if len(frame) != len(lines) - 1 or bool(frame[others].isna().to_numpy().any()):
        return None
    out: dict[int, np.ndarray] = {}
    for j in used:
        col = frame[j].to_numpy()
        if j in label:
            out[j] = np.array([str(v).strip() for v in col], dtype=object)
        else:
            if col.dtype != np.float64 or not bool(np.isfinite(col).all()):
                return None
            out[j] = col
    return out


def _column_base(name: str) -> str | None:
    """The base of a canonical column name, or None when it is not a measurement column."""
    if name == _LABEL:
        return _LABEL
    base, _, unit = name.rpartition("_")
    return base if base in _UNITS and unit in _UNITS[base] else None


def _canonical(name: str) -> str:
    """``position [mm]`` -> ``displacement_mm``: units in brackets, and the aliases."""
    base, unit = name, ""
    if name.endswith("]") and "[" in name:
        base, _, unit = name[:-1].partition("[")
        base, unit = base.strip(), unit.strip()
    elif "_" in name:
        head, _, tail = name.rpartition("_")
        if _ALIASES.get(head, head) in _UNITS:
            base, unit = head, tail
    base = _ALIASES.get(base, base)
    return f"{base}_{unit}" if unit else base


def _select(header: list[str], columns: Mapping[str, str] | None, source: str, row: int
            ) -> tuple[list[str | None], str]:
    """The canonical name of each header cell (None: ignored), and a note on the choice."""
    if columns:
        where = {h: j for j, h in enumerate(header)}
        out: list[str | None] = [None] * len(header)
        for base, name in columns.items():
            key = _ALIASES.get(base.strip(), base.strip())
            if key not in (*_UNITS, _LABEL):
                raise ValueError(f"columns: {base!r} is not a measurement column; map one of "
                                 f"{', '.join([*_UNITS, *_ALIASES, _LABEL])}")
            if name not in where:
                raise ValueError(f"columns: {base}={name!r}: {source} has no column {name!r} "
                                 f"(row {row} has {', '.join(header)})")
            unit = _canonical(name).rpartition("_")[2] if key != _LABEL else ""
            if key != _LABEL and ("_" not in _canonical(name) or unit not in _UNITS[key]):
                raise ValueError(f"columns: {base}={name!r} carries no unit of {key} "
                                 f"({', '.join(_UNITS[key])}); name a column such as "
                                 f"{key}_{next(iter(_UNITS[key]))} or '{key} [unit]'")
            out[where[name]] = key if key == _LABEL else f"{key}_{unit}"
        return out, ""
    for run in _SIMULATED_RUNS:
        if f"{run}_force_N" in header and "force_N" not in header:
            keep = {"t_s", "displacement_m", f"{_SIMULATED_RUNS[0]}_force_N"}
            return ([("force_N" if h == f"{_SIMULATED_RUNS[0]}_force_N" else h)
                     if h in keep else None for h in header],
                    "a scalejam simulate cycle: the jammed run's force (jammed_force_N) is "
                    "fitted, at the scenario's jammed tension; to fit another column, map it "
                    "with --columns force=NAME")
    return [_canonical(h) if h else h for h in header], ""


def _column_kind(name: str, source: str, row: int) -> tuple[str, float]:
    """(base name, factor to SI) of a header cell, or a ValueError naming it."""
    if name == _LABEL:
        return _LABEL, 1.0
    if name in _UNITS:
        units = " or ".join(f"{name}_{u}" for u in _UNITS[name])
        raise ValueError(f"{source}: row {row}, column {name!r} has no unit suffix; "
                         f"use {units}")
    base, _, unit = name.rpartition("_")
    if base in _UNITS:
        if unit not in _UNITS[base]:
            raise ValueError(f"{source}: row {row}, column {name!r}: unknown unit {unit!r} "
                             f"for {base}; known: {', '.join(_UNITS[base])}")
        return base, _UNITS[base][unit]
    hint = (" (the file must be comma- or semicolon-separated)" if (";" in name or "\t" in name)
            else "")
    raise ValueError(f"{source}: row {row}, column {name!r} is not a measurement column"
                     f"{hint}; the columns are {_columns_text()}")


def _build(header: Sequence[str | None], rows: Sequence[Sequence[object]],
           numbers: Sequence[int] | np.ndarray, source: str, header_row: int = 0,
           numeric: bool = False, comma: bool = False, shown: Sequence[str] | None = None,
           note: str = "", cells: Mapping[int, np.ndarray] | None = None) -> Measurement:
    """The curves of the rows; ``header``: canonical names (None: a column not read).

    ``cells``: the columns already parsed (column index -> values), instead of ``rows``.
    """
    shown = [str(h) for h in header] if shown is None else shown
    where = f"row {header_row}, " if header_row else ""
    kinds: dict[str, tuple[int, float, str]] = {}  # base -> (column index, factor, name)
    for j, name in enumerate(header):
        if name is None:
            continue
        if not name:
            raise ValueError(f"{source}: {where}column {j + 1} of the header is empty")
        base, factor = _column_kind(name, source, header_row)
        if base in kinds:
            first = kinds[base][2]
            what = (f"column {name!r} appears twice in the header" if first == name else
                    f"columns {first!r} and {name!r} both give {base}; keep one")
            raise ValueError(f"{source}: {where}{what} (columns {kinds[base][0] + 1} "
                             f"and {j + 1})")
        kinds[base] = (j, factor, name)
    for base in _REQUIRED:
        if base not in kinds:
            units = " or ".join(f"{base}_{u}" for u in _UNITS[base])
            raise ValueError(f"{source}: {where}the header has no {units} column; the "
                             f"columns are {_columns_text()}")
    n = len(numbers)
    if not n:
        raise ValueError(f"{source}: no data rows after the header")
    if cells is not None:
        values = {b: cells[j] * factor for b, (j, factor, _) in kinds.items() if b != _LABEL}
        labels = cells[kinds[_LABEL][0]] if _LABEL in kinds else None
    else:
        values, labels = _parse_rows(rows, numbers, kinds, shown, source, numeric, comma)
    return _curves(values, labels, kinds, numbers, source, shown, note)


def _parse_rows(rows: Sequence[Sequence[object]], numbers: Sequence[int] | np.ndarray,
                kinds: Mapping[str, tuple[int, float, str]], shown: Sequence[str], source: str,
                numeric: bool, comma: bool) -> tuple[dict[str, np.ndarray], np.ndarray | None]:
    """The read columns, cell by cell: the first bad cell raises, naming its row and column."""
    width = len(shown)
    values: dict[str, np.ndarray] = {b: np.empty(len(rows)) for b in kinds if b != _LABEL}
    labels: list[str] | None = [] if _LABEL in kinds else None
    for i, (cells, line) in enumerate(zip(rows, numbers, strict=True)):
        if len(cells) != width:
            raise ValueError(f"{source}: row {line} has {len(cells)} cells; the header has "
                             f"{width} columns ({', '.join(shown)})")
        for base, (j, factor, _) in kinds.items():
            cell = cells[j]
            if base == _LABEL:
                assert labels is not None
                labels.append(str(cell).strip())
                continue
            values[base][i] = _number(cell, source, line, shown[j], numeric, comma) * factor
    return values, None if labels is None else np.array(labels, dtype=object)


def _curves(values: dict[str, np.ndarray], labels: np.ndarray | None,
            kinds: Mapping[str, tuple[int, float, str]], numbers: Sequence[int] | np.ndarray,
            source: str, shown: Sequence[str], note: str) -> Measurement:
    """The curves of the parsed columns: ranges checked, rows grouped by label and tension."""
    x = values["displacement"]
    _check_range(x, -_DISPLACEMENT_LIMIT, _DISPLACEMENT_LIMIT, kinds["displacement"], numbers,
                 source)
    if "wire_tension" in values:
        _check_range(values["wire_tension"], *_TENSION_RANGE, kinds["wire_tension"], numbers,
                     source)
    tension = values.get("wire_tension")
    lines = np.asarray(numbers, dtype=np.int64)
    curves = []
    for index in _groups(labels, tension, x.size):
        label = None if labels is None else str(labels[index[0]])
        ft = None if tension is None else float(tension[index[0]])
        curve = MeasuredCurve(
            label=label, wire_tension_N=ft, displacement_m=_ro(x[index]),
            force_N=_ro(values["force"][index]),
            t_s=_ro(values["t"][index]) if "t" in values else None, rows=_ro(lines[index]))
        if curve.n_points < MIN_CURVE_ROWS:
            raise ValueError(f"{source}: curve {curve.name!r} has {curve.n_points} rows (rows "
                             f"{_row_list(curve.rows)}); at least {MIN_CURVE_ROWS} are needed")
        if curve.t_s is not None:
            dt = np.diff(curve.t_s)
            bad = np.flatnonzero(dt <= 0.0)
            if bad.size:
                k = int(bad[0])
                raise ValueError(
                    f"{source}: row {curve.rows[k + 1]}, column {kinds['t'][2]!r} = "
                    f"{curve.t_s[k + 1]:g} s does not increase from row {curve.rows[k]} "
                    f"({curve.t_s[k]:g} s) in curve {curve.name!r}; time must increase "
                    "strictly within a curve")
        curves.append(curve)
    return Measurement(curves=tuple(curves), columns=tuple(shown), source=source, note=note)


def _first_seen(a: np.ndarray) -> np.ndarray:
    """A code per element: 0 for the first distinct value to appear, 1 for the next, ..."""
    import pandas as pd  # noqa: PLC0415 (a large import; only measurement files need it)

    # + 0.0: -0.0 and 0.0 are one tension
    return np.asarray(pd.factorize(a + 0.0 if a.dtype.kind == "f" else a)[0], dtype=np.int64)


def _groups(labels: np.ndarray | None, tension: np.ndarray | None, n: int
            ) -> list[np.ndarray]:
    """The row indices of each (label, tension) pair, pairs in the order they first appear."""
    keys = [_first_seen(k) for k in (labels, tension) if k is not None]
    if not keys:
        return [np.arange(n)]
    code = keys[0]
    if len(keys) == 2:
        code = _first_seen(code * (int(keys[1].max()) + 1) + keys[1])
    order = np.argsort(code, kind="stable")
    edges = np.searchsorted(code[order], np.arange(int(code.max()) + 2))
    return [order[a:b] for a, b in itertools.pairwise(edges)]


def _number(cell: object, source: str, line: int, name: str, numeric: bool,
            comma: bool = False) -> float:
    if numeric and isinstance(cell, float):
        v = cell
    else:
        text = str(cell).strip()
        try:
            v = float(text.replace(",", ".", 1) if comma and "." not in text else text)
        except ValueError:
            raise ValueError(f"{source}: row {line}, column {name!r} = {text!r} is not a "
                             "number") from None
        if "_" in text:  # float() takes 1_000; a measurement file should not
            raise ValueError(f"{source}: row {line}, column {name!r} = {text!r} is not a "
                             "number")
    if not math.isfinite(v):
        raise ValueError(f"{source}: row {line}, column {name!r} = {cell!r} is not a finite "
                         "number (NaN or infinite)")
    return v


def _check_range(a: np.ndarray, lo: float, hi: float, kind: tuple[int, float, str],
                 numbers: Sequence[int] | np.ndarray, source: str) -> None:
    bad = np.flatnonzero((a < lo) | (a > hi))
    if bad.size:
        i = int(bad[0])
        _, factor, name = kind
        unit = name.rpartition("_")[2]
        raise ValueError(f"{source}: row {numbers[i]}, column {name!r} = {a[i] / factor:g} "
                         f"{unit} is out of range; valid [{lo / factor:g}, {hi / factor:g}] "
                         f"{unit}")


def _row_list(rows: np.ndarray) -> str:
    shown = ", ".join(str(r) for r in rows[:5])
    return shown + (", ..." if rows.size > 5 else "")


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class CurveOverlay:
    """A measured curve ready to draw over the model: plot units, and the run it goes with."""

    name: str
    wire_tension_N: float  # the tension it was measured at (the scenario's when not given)
    view: CurveView
    t_s: np.ndarray = field(repr=False)
    displacement_mm: np.ndarray = field(repr=False)
    force_mN: np.ndarray = field(repr=False)


def overlay_curves(measurement: Measurement, scenario: Scenario) -> tuple[CurveOverlay, ...]:
    """Every curve as plot-ready arrays [s, mm, mN], each with the view it belongs in.

    A curve at the scenario's unjammed tension (0 N by default) goes with the unjammed run
    unless that is also the jammed tension; every other curve goes with the jammed run. A curve
    without a tension column was measured at the scenario's jammed tension.
    """
    jammed, unjammed = wire_tensions(scenario.design)
    duration = scenario.protocol.period * scenario.protocol.cycles
    out = []
    for c in measurement.curves:
        ft = jammed if c.wire_tension_N is None else c.wire_tension_N
        view = (CurveView.UNJAMMED if ft in (unjammed, 0.0) and ft != jammed
                else CurveView.JAMMED)
        out.append(CurveOverlay(name=c.name, wire_tension_N=float(ft), view=view,
                                t_s=_ro(np.array(c.times(duration))),
                                displacement_mm=_ro(c.displacement_m * 1e3),
                                force_mN=_ro(c.force_N * 1e3)))
    return tuple(out)
