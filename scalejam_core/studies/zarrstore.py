"""A zarr store with a sweep's layout, written piece by piece as :class:`.netcdf3.Netcdf3File`
is: the sweep's ``--out RESULT.zarr`` streams into it natively (the ``zarr`` extra alone).

Created with every variable at its full shape (zarr format 2, consolidated metadata: what every
zarr reader opens), floats filled with NaN (their ``_FillValue``), integers with their
``fill`` (``invalid_reason``: "not run yet"); zarr stores no chunk that holds only its fill.
A chunk of designs is flat indices [a, b) in row-major order, which is a few boxes of the
grid: each box is written with xarray's ``to_zarr(region=...)``. The coordinates, known from
the start, are written into their arrays directly.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .netcdf3 import NcVariable

__all__ = ["ZarrResult", "boxes"]


def boxes(start: int, stop: int, shape: tuple[int, ...]) -> Iterator[tuple[slice, ...]]:
    """The boxes (one slice per dimension) covering flat indices [start, stop) of ``shape``,
    row-major, in order: at most two partial rows per dimension and one block between."""
    if start >= stop:
        return
    if len(shape) == 1:
        yield (slice(start, stop),)
        return
    inner = math.prod(shape[1:])
    full = tuple(slice(0, n) for n in shape[1:])
    i0, r0 = divmod(start, inner)
    i1, r1 = divmod(stop, inner)
    if i0 == i1:
        for sub in boxes(r0, r1, shape[1:]):
            yield (slice(i0, i0 + 1), *sub)
        return
    if r0:
        for sub in boxes(r0, inner, shape[1:]):
            yield (slice(i0, i0 + 1), *sub)
        i0 += 1
    if i1 > i0:
        yield (slice(i0, i1), *full)
    if r1:
        for sub in boxes(0, r1, shape[1:]):
            yield (slice(i1, i1 + 1), *sub)


def _json(value: Any) -> Any:
    """An attribute value as zarr's JSON metadata holds it."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


class ZarrResult:
    """A zarr store of fixed layout: create it or reopen it (same layout), write pieces of its
    variables at flat (row-major) indices, ``sync`` to put them on disk."""

    def __init__(self, path: str | os.PathLike, sizes: Mapping[str, int],
                 variables: Sequence[NcVariable], attrs: Mapping[str, Any], *,
                 create: bool) -> None:
        import zarr  # noqa: PLC0415  (the zarr extra)

        self.path = Path(path)
        self.sizes = dict(sizes)
        self.variables = {v.name: v for v in variables}
        self._pending: list[tuple[str, int, np.ndarray]] = []
        meta = {k: _json(v) for k, v in attrs.items()}
        if create:
            root = zarr.open_group(self.path, mode="w", zarr_format=2)
            root.attrs.update(meta)
            for v in variables:
                shape = self._shape(v)
                floating = np.dtype(v.dtype).kind == "f"
                a = root.create_array(
                    v.name, shape=shape, dtype=v.dtype,
                    fill_value=np.nan if floating else None,
                    attributes={"_ARRAY_DIMENSIONS": list(v.dims),
                                **{k: _json(x) for k, x in v.attrs.items()
                                   if k != "_FillValue"}})
                if not floating and v.fill != 0:
                    a[...] = np.full(shape, v.fill, dtype=v.dtype)
            zarr.consolidate_metadata(self.path)
        self._root = zarr.open_group(self.path, mode="r+", zarr_format=2)
        if not create:
            same = json.dumps(dict(self._root.attrs), sort_keys=True) == json.dumps(
                meta, sort_keys=True)
            if not same or any(n not in self._root or self._array(n).shape != self._shape(v)
                               for n, v in self.variables.items()):
                raise ValueError(f"{str(self.path)!r} does not have this sweep's layout")

    def _array(self, name: str) -> Any:
        return self._root[name]

    def _shape(self, v: NcVariable) -> tuple[int, ...]:
        return tuple(self.sizes[d] for d in v.dims)

    def write(self, name: str, start: int, values: np.ndarray) -> None:
        """Queue ``values`` for flat index ``start`` of variable ``name`` (see :meth:`sync`)."""
        v = self.variables[name]
        a = np.asarray(values).ravel()
        count = math.prod(self._shape(v))
        if start < 0 or start + a.size > count:
            raise ValueError(f"variable {name}: [{start}, {start + a.size}) is outside its "
                             f"{count} values")
        self._pending.append((name, start, a))

    def sync(self) -> None:
        """Write what was queued: the designs' variables a box at a time with xarray's region
        writes (all variables of one piece together), the coordinates directly."""
        import xarray as xr  # noqa: PLC0415

        pieces: dict[tuple[int, int, tuple[str, ...]], dict[str, np.ndarray]] = {}
        for name, start, a in self._pending:
            v = self.variables[name]
            if name in v.dims or v.dims != self._data_dims():  # a coordinate
                self._array(name)[start:start + a.size] = a.astype(v.dtype)
                continue
            pieces.setdefault((start, a.size, v.dims), {})[name] = a
        self._pending.clear()
        for (start, n, dims), arrays in pieces.items():
            shape = tuple(self.sizes[d] for d in dims)
            offset = 0
            for box in boxes(start, start + n, shape):
                box_shape = tuple(s.stop - s.start for s in box)
                size = math.prod(box_shape)
                data = {}
                for name, a in arrays.items():
                    v = self.variables[name]
                    piece = a[offset:offset + size].reshape(box_shape)
                    bool_var = v.attrs.get("dtype") == "bool"
                    data[name] = (dims, piece.astype(bool if bool_var else v.dtype))
                offset += size
                xr.Dataset(data).to_zarr(self.path, region=dict(zip(dims, box, strict=True)),
                                         mode="r+", zarr_format=2, consolidated=True)

    def _data_dims(self) -> tuple[str, ...]:
        return max((v.dims for v in self.variables.values()), key=len)

    def close(self) -> None:
        """Drop what was queued and not synced (a chunk not journaled is run again)."""
        self._pending.clear()

    def __enter__(self) -> ZarrResult:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
