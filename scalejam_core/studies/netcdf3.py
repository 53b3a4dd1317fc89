"""A netCDF-3 file (64-bit offset format) whose size is fixed up front and whose data is written
in place, piece by piece, so that a sweep streams its chunks into the file as they finish.

scipy's netCDF writer (xarray's ``engine="scipy"``) holds every variable in memory until it
closes; this writer holds one piece. The layout is the classic format's (Unidata, "The NetCDF
Classic Format Specification", CDF-2): a header naming the dimensions, attributes and
variables, each variable's ``begin`` offset, then each variable's data, contiguous, row-major,
big-endian, padded to 4 bytes. Because every offset is known once the header is written, a
piece of variable ``v`` covering flat indices [a, b) goes to ``begin(v) + a * itemsize``, in
any order. xarray, scipy and the netCDF library read the result as any netCDF-3 file.
"""

from __future__ import annotations

import math
import os
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

__all__ = ["NcVariable", "Netcdf3File"]

_MAGIC = b"CDF\x02"  # 64-bit offset format
_DIMENSION, _VARIABLE, _ATTRIBUTE = 0x0A, 0x0B, 0x0C
# nc_type codes and the big-endian dtype each stores
_TYPES = {np.dtype("int8"): (1, ">i1"), np.dtype("int16"): (3, ">i2"),
          np.dtype("int32"): (4, ">i4"), np.dtype("float32"): (5, ">f4"),
          np.dtype("float64"): (6, ">f8")}
_CHAR = 2
# A non-record variable's vsize field is 32-bit; this format keeps each variable below it.
_MAX_VSIZE = 2**32 - 4
_FILL_PIECE = 1 << 17  # values per write while filling a new file (1 MiB of float64)


@dataclass(frozen=True)
class NcVariable:
    """A variable: its dimensions (names), numpy dtype (int8/16/32, float32/64), attributes,
    and ``fill``: what its values hold until written (its ``_FillValue`` if it has one)."""

    name: str
    dims: tuple[str, ...]
    dtype: np.dtype
    attrs: Mapping[str, Any] = field(default_factory=dict)
    fill: float | int = 0

    def __post_init__(self) -> None:
        if "_FillValue" in self.attrs:
            object.__setattr__(self, "fill", self.attrs["_FillValue"])


def _pad4(n: int) -> int:
    return (n + 3) & ~3


def _name(text: str) -> bytes:
    raw = text.encode("utf-8")
    return struct.pack(">i", len(raw)) + raw + b"\0" * (_pad4(len(raw)) - len(raw))


def _attr_values(value: Any) -> tuple[int, int, bytes]:
    """(nc_type, nelems, padded bytes) of an attribute value: text, or numbers."""
    if isinstance(value, str):
        raw = value.encode("utf-8")
        return _CHAR, len(raw), raw + b"\0" * (_pad4(len(raw)) - len(raw))
    a = np.atleast_1d(np.asarray(value))
    if a.dtype == np.bool_:
        a = a.astype(np.int8)
    if a.dtype.kind in "iu" and a.dtype != np.int8:
        a = a.astype(np.int32)
    if a.dtype not in _TYPES:
        a = a.astype(np.float64)
    code, be = _TYPES[a.dtype]
    raw = a.astype(be).tobytes()
    return code, a.size, raw + b"\0" * (_pad4(len(raw)) - len(raw))


def _attrs(attrs: Mapping[str, Any]) -> bytes:
    if not attrs:
        return struct.pack(">ii", 0, 0)
    out = struct.pack(">ii", _ATTRIBUTE, len(attrs))
    for key, value in attrs.items():
        code, n, raw = _attr_values(value)
        out += _name(key) + struct.pack(">ii", code, n) + raw
    return out


class Netcdf3File:
    """A fixed-size netCDF-3 file: create it (header, every value its variable's ``fill``) or
    reopen it (same header), then write pieces of its variables in place. ``sizes`` gives every
    dimension's length. What is not written yet reads as missing (``_FillValue``), not 0."""

    def __init__(self, path: str | os.PathLike, sizes: Mapping[str, int],
                 variables: Sequence[NcVariable], attrs: Mapping[str, Any], *,
                 create: bool) -> None:
        self.path = Path(path)
        self.sizes = dict(sizes)
        self.variables = {v.name: v for v in variables}
        header, self._begin, self.total_size = self._layout(variables, attrs)
        self.header = header
        if create:
            with open(self.path, "wb") as fh:
                fh.write(header)
                fh.truncate(self.total_size)  # zeros, then each variable's fill if not 0
        elif self.path.stat().st_size != self.total_size:
            raise ValueError(f"{str(self.path)!r} is {self.path.stat().st_size:,} bytes, not the "
                             f"{self.total_size:,} of this sweep's layout")
        self._fh: BinaryIO | None = open(self.path, "r+b")  # closed in close()
        if not create and self._fh.read(len(header)) != header:
            self.close()
            raise ValueError(f"{str(self.path)!r} does not have this sweep's header")
        if create:
            for v in variables:
                if v.fill != 0:
                    self._fill(v)

    def _fill(self, v: NcVariable) -> None:
        count = math.prod(self.sizes[d] for d in v.dims)
        piece = np.full(min(count, _FILL_PIECE), v.fill, dtype=v.dtype)
        for start in range(0, count, piece.size):
            self.write(v.name, start, piece[:count - start])

    def _layout(self, variables: Sequence[NcVariable], attrs: Mapping[str, Any]
                ) -> tuple[bytes, dict[str, int], int]:
        dims = list(self.sizes)
        head = _MAGIC + struct.pack(">i", 0)
        head += struct.pack(">ii", _DIMENSION, len(dims)) if dims else struct.pack(">ii", 0, 0)
        for d in dims:
            head += _name(d) + struct.pack(">i", self.sizes[d])
        head += _attrs(attrs)
        # the variable list: begin offsets depend on the header's own length, which the
        # offsets (int64 each) do not change, so lay it out with zeros first
        var_parts = []
        vsizes = []
        for v in variables:
            if np.dtype(v.dtype) not in _TYPES:
                raise ValueError(f"variable {v.name}: dtype {v.dtype} has no netCDF-3 type")
            count = math.prod(self.sizes[d] for d in v.dims)
            vsize = _pad4(count * np.dtype(v.dtype).itemsize)
            if vsize > _MAX_VSIZE:
                raise ValueError(f"variable {v.name} needs {vsize:,} bytes; the netCDF-3 "
                                 f"64-bit offset format holds at most {_MAX_VSIZE:,}")
            vsizes.append(vsize)
            dimids = b"".join(struct.pack(">i", dims.index(d)) for d in v.dims)
            code = _TYPES[np.dtype(v.dtype)][0]
            var_parts.append(_name(v.name) + struct.pack(">i", len(v.dims)) + dimids
                             + _attrs(v.attrs) + struct.pack(">ii", code, vsize))
        var_list = (struct.pack(">ii", _VARIABLE, len(variables)) if variables
                    else struct.pack(">ii", 0, 0))
        header_len = len(head) + len(var_list) + sum(len(p) + 8 for p in var_parts)
        begin: dict[str, int] = {}
        offset = header_len
        for v, p, vsize in zip(variables, var_parts, vsizes, strict=True):
            begin[v.name] = offset
            var_list += p + struct.pack(">q", offset)
            offset += vsize
        header = head + var_list
        assert len(header) == header_len
        return header, begin, offset

    def write(self, name: str, start: int, values: np.ndarray) -> None:
        """Write ``values`` at flat (row-major) index ``start`` of variable ``name``."""
        if self._fh is None:
            raise ValueError(f"{str(self.path)!r} is closed")
        v = self.variables[name]
        a = np.asarray(values)
        count = math.prod(self.sizes[d] for d in v.dims)
        if start < 0 or start + a.size > count:
            raise ValueError(f"variable {name}: [{start}, {start + a.size}) is outside its "
                             f"{count} values")
        be = _TYPES[np.dtype(v.dtype)][1]
        self._fh.seek(self._begin[name] + start * np.dtype(v.dtype).itemsize)
        self._fh.write(a.astype(be, copy=False).tobytes())

    def sync(self) -> None:
        """Flush what was written to the disk (before a journal records it as done)."""
        if self._fh is not None:
            self._fh.flush()
            os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> Netcdf3File:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
