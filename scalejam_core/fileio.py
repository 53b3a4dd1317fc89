"""Files in general: atomic writes, strict JSON, and the time-series CSV.

:func:`loads_strict` is the one JSON reader for everything a user hands the tool (parameter
files, sweep specs): a size cap before parsing, no duplicate keys, no NaN or Infinity, a bounded
nesting depth, and every error a ``ValueError`` that names the key.
"""

from __future__ import annotations

import csv
import io
import json
import os
import secrets
import stat
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .results import Comparison

__all__ = ["MAX_JSON_DEPTH", "atomic_write", "check_output_path", "comparison_csv",
           "csv_text_cell", "loads_strict", "read_capped"]

# Parameter files nest 3 deep, sweep specs 4; anything past this is not one of ours.
MAX_JSON_DEPTH = 32


def check_output_path(path: str | os.PathLike) -> Path:
    """The path to write, or ``ValueError`` when it names a directory or a missing folder."""
    text = os.fspath(path)
    p = Path(text)
    if text.endswith(("/", os.sep)) or p.is_dir():
        raise ValueError(f"{text!r} is a directory; give a file name, such as "
                         f"{str(p / 'out.ext')!r}")
    if not p.parent.is_dir():
        raise ValueError(f"{text!r}: directory {str(p.parent)!r} does not exist")
    return p


def _create_temp(path: Path) -> tuple[int, Path]:
    """A new file beside ``path``, created as ``open(path, "w")`` would create ``path``.

    ``os.open`` with mode 0o666 lets the kernel apply the umask (0644 under umask 022), where
    ``tempfile.mkstemp`` would make it owner-only; a file being replaced keeps its mode.
    """
    for _ in range(100):
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        try:
            os.chmod(fd, stat.S_IMODE(path.stat().st_mode))
        except FileNotFoundError:
            pass
        except OSError:
            os.close(fd)
            tmp.unlink(missing_ok=True)
            raise
        return fd, tmp
    raise FileExistsError(f"no free temporary name beside {str(path)!r}")


def atomic_write(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same directory, fsync, rename.

    A reader (or a crash, even kill -9) sees the old file or the new one, never a part. The
    file gets the permissions a plain write would give it: those of the file it replaces, or
    0o666 less the umask for a new one.
    """
    path = check_output_path(path)
    try:
        fd, tmp = _create_temp(path)
    except OSError as e:
        raise ValueError(f"{str(path)!r}: {e.strerror or e}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise ValueError(f"{str(path)!r}: {e.strerror or e}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


class _NonFinite(float):
    """Marks a NaN/Infinity literal while parsing, so the error can name its key."""


def _mark_constant(name: str) -> float:
    return _NonFinite(float(name.replace("Infinity", "inf")))


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise _Duplicate(k)
        out[k] = v
    return out


class _Duplicate(ValueError):
    def __init__(self, key: str) -> None:
        super().__init__(key)
        self.key = key


def _walk(node: Any, path: str, depth: int, what: str) -> None:
    if depth > MAX_JSON_DEPTH:
        raise ValueError(f"{what}: nested more than {MAX_JSON_DEPTH} levels deep at "
                         f"{path or '(top level)'}")
    if isinstance(node, _NonFinite):
        raise ValueError(f"{what}: {path or '(top level)'} is not a finite number "
                         "(NaN or Infinity)")
    if isinstance(node, dict):
        for k, v in node.items():
            _walk(v, f"{path}.{k}" if path else str(k), depth + 1, what)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            _walk(v, f"{path}[{i}]", depth + 1, what)


def read_capped(path: str | os.PathLike, max_bytes: int, what: str) -> bytes:
    """A user's file, read whole only when it holds at most ``max_bytes``.

    A regular file over the limit is refused from its size alone; anything else (a pipe, a
    device, a file still growing) is read to ``max_bytes + 1`` bytes at most. The ``ValueError``
    names ``what``, the size and the limit; an ``OSError`` passes through.
    """
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        data = b"" if size > max_bytes else fh.read(max_bytes + 1)
    if size > max_bytes or len(data) > max_bytes:
        shown = f"{size:,} bytes" if size > max_bytes else f"over {max_bytes:,} bytes"
        raise ValueError(f"{what} is {shown}; the limit is {max_bytes:,} bytes")
    return data


def loads_strict(data: bytes | str, what: str, max_bytes: int) -> Any:
    """Parse a user's JSON document strictly; ``what`` names it in errors ("parameter file")."""
    raw = data.encode() if isinstance(data, str) else bytes(data)
    if len(raw) > max_bytes:
        raise ValueError(f"{what} is {len(raw):,} bytes; the limit is {max_bytes:,} bytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{what} is not UTF-8 text") from None
    try:
        doc = json.loads(text, parse_constant=_mark_constant, object_pairs_hook=_no_duplicates)
    except _Duplicate as e:
        raise ValueError(f"{what}: key {e.key!r} appears more than once") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{what} is not valid JSON: {e.msg} at line {e.lineno}") from None
    except RecursionError:
        raise ValueError(f"{what}: nested more than {MAX_JSON_DEPTH} levels deep") from None
    _walk(doc, "", 0, what)
    return doc


_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def csv_text_cell(text: str) -> str:
    """A text cell a spreadsheet will not run as a formula (OWASP CSV injection guidance)."""
    return "'" + text if text.startswith(_FORMULA_START) else text


def comparison_csv(cmp: Comparison) -> bytes:
    """Both runs' time series as CSV: a header row with units, numbers, and named states.

    The ``*_state`` columns hold the scale chain's state as words: ``stick`` (jammed, elastic),
    ``ride-up`` (slipping up a flank: the plateau), ``slide-down`` (sliding back toward the
    seat) and ``free`` (unjammed: no wire tension).
    """
    from .results import ScaleState  # noqa: PLC0415  (the kernel's codes: numba)

    state_names = {int(s): s.name.lower().replace("_", "-") for s in ScaleState}
    runs = (("jammed", cmp.jammed), ("unjammed", cmp.unjammed))
    bending = cmp.jammed.bending_angle is not None
    header = ["t_s", "displacement_m"] + (["bending_angle_rad"] if bending else [])
    cols: list[Any] = [cmp.jammed.t.tolist(), cmp.jammed.displacement.tolist()]
    if bending:
        assert cmp.jammed.bending_angle is not None
        cols.append(cmp.jammed.bending_angle.tolist())
    for tag, r in runs:
        header += [f"{tag}_force_N", f"{tag}_force_spring_N", f"{tag}_force_scales_N",
                   f"{tag}_force_module_N", f"{tag}_state", f"{tag}_slip_indicator_N"]
        cols += [r.force.tolist(), r.force_spring.tolist(), r.force_scales.tolist(),
                 r.force_module.tolist(), [state_names[int(v)] for v in r.state],
                 r.slip_indicator.tolist()]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([csv_text_cell(h) for h in header])
    for row in zip(*cols, strict=True):
        w.writerow([repr(v) if isinstance(v, float) else v for v in row])
    return buf.getvalue().encode()
