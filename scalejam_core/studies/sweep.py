"""Sweeps: a spec -> chunks of designs -> an executor (in-process or Dask) -> a result file.

The designs of a sweep are the points of its grid times its sample, numbered row-major
(the last grid dimension, then the sample, varies fastest). Chunk k is designs
[k * chunk, (k + 1) * chunk); :func:`compute_chunk` turns one into metric arrays with the
array path, a pure function of the plan and k, so it runs the same anywhere. An executor
maps it over the chunks left to do: :class:`InProcess` one after another with the kernel's
own threads, :class:`DaskExecutor` on a ``dask.distributed`` cluster.

**The result file streams.** The netCDF file's size is known before the first chunk runs, so
it is created at once under ``RESULT.nc.partial``, coordinates written, and each chunk's values
are written in place as it finishes (:mod:`.netcdf3`); a journal beside it
(``RESULT.nc.journal``) records the spec's digest and, after each chunk is on disk, its number.
Memory is one chunk per worker in flight, whatever the sweep's size. When every chunk is in,
the file is renamed to ``RESULT.nc`` and the journal removed. **Resume**: with ``resume`` the
journal's chunks are skipped (a chunk written but not yet journaled is simply run again);
Ctrl-C or a crash leaves the pair, which the same command with ``--resume`` finishes. A
``.zarr`` result streams the same way into a zarr store (:mod:`.zarrstore`, the zarr extra).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, TextIO

import numpy as np

from .. import __version__
from ..batch import INVALID_REASONS, run_columns
from ..fileio import check_output_path
from ..scenario import Scenario, quantity
from .dataset import Layout, layout, utc_now
from .netcdf3 import Netcdf3File
from .spec import SweepSpec

__all__ = ["CHUNK_RANGE", "DEFAULT_CHUNK", "DaskExecutor", "InProcess", "SweepPlan",
           "SweepSummary", "compute_chunk", "dask_client", "run_sweep", "sweep_layout"]

# Designs per chunk: enough that a task's overhead (packing, a Dask round trip, a disk write)
# is small against its kernel time, few enough that progress and resume are fine-grained.
CHUNK_RANGE = (10_000, 100_000)
DEFAULT_CHUNK = 20_000
_INSTALL_CLUSTER = "pip install 'scalejam[cluster]'"


@dataclass(frozen=True, eq=False)
class SweepPlan:
    """What a worker needs to compute any chunk: the scenario, the grid, the sample, the steps.

    ``grid`` and ``sample`` are in display units (the coordinates of the result); a chunk's
    columns are their SI values, ``display * quantity(name).scale``, as ``--set`` computes them.
    """

    scenario: Scenario
    grid: tuple[tuple[str, np.ndarray], ...]
    sample_names: tuple[str, ...]
    sample: np.ndarray | None  # (n, len(sample_names)), display units
    steps: int | None  # None: automatic
    chunk: int

    @classmethod
    def from_spec(cls, spec: SweepSpec, chunk: int = DEFAULT_CHUNK,
                  chunk_range: tuple[int, int] = CHUNK_RANGE) -> SweepPlan:
        lo, hi = chunk_range
        if isinstance(chunk, bool) or not isinstance(chunk, int) or not lo <= chunk <= hi:
            raise ValueError(f"chunk = {chunk!r} designs is out of range; valid [{lo:,}, {hi:,}]")
        sample = spec.sample.draw() if spec.sample else None
        names = spec.sample.names if spec.sample else ()
        return cls(scenario=spec.scenario, grid=spec.grid, sample_names=names, sample=sample,
                   steps=spec.steps, chunk=chunk)

    @property
    def shape(self) -> tuple[int, ...]:
        n = () if self.sample is None else (self.sample.shape[0],)
        return tuple(v.size for _, v in self.grid) + n

    @property
    def n_designs(self) -> int:
        return math.prod(self.shape)

    @property
    def n_chunks(self) -> int:
        return -(-self.n_designs // self.chunk)

    def bounds(self, k: int) -> tuple[int, int]:
        return k * self.chunk, min((k + 1) * self.chunk, self.n_designs)

    def display_columns(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """Each varied setting's value (display units) for designs [start, stop)."""
        idx = np.unravel_index(np.arange(start, stop), self.shape)
        cols = {name: values[idx[j]] for j, (name, values) in enumerate(self.grid)}
        if self.sample is not None:
            rows = idx[-1]
            for j, name in enumerate(self.sample_names):
                cols[name] = self.sample[rows, j]
        return cols

    def columns(self, start: int, stop: int) -> dict[str, np.ndarray]:
        """The SI columns of designs [start, stop), for :func:`~scalejam_core.batch.run_columns`."""
        return {name: v * quantity(name).scale
                for name, v in self.display_columns(start, stop).items()}


def compute_chunk(plan: SweepPlan, k: int, threads: int | None = None) -> dict[str, np.ndarray]:
    """The flat per-design arrays of chunk ``k``: every metric, validity and steps used."""
    start, stop = plan.bounds(k)
    steps = "auto" if plan.steps is None else plan.steps
    res = run_columns(plan.scenario, plan.columns(start, stop), steps=steps, invalid="mask",
                      threads=threads)
    out = res.flat()
    out["valid"] = res.valid
    out["invalid_reason"] = res.reason
    out["steps_per_cycle"] = res.steps_per_cycle.astype(np.int32)
    if res.converged is not None:
        out["converged"] = res.converged
    return out


# --- executors -------------------------------------------------------------------------------


class Executor(Protocol):
    description: str

    def map_unordered(self, plan: SweepPlan, chunks: Iterable[int]
                      ) -> Iterator[tuple[int, dict[str, np.ndarray]]]: ...

    def close(self) -> None: ...


class InProcess:
    """Chunk after chunk in this process, the kernel spreading each over numba's threads."""

    def __init__(self, threads: int | None = None) -> None:
        import numba  # noqa: PLC0415

        self.threads = threads
        self.description = f"in-process, {threads or numba.get_num_threads()} numba thread(s)"

    def map_unordered(self, plan: SweepPlan, chunks: Iterable[int]
                      ) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        for k in chunks:
            yield k, compute_chunk(plan, k, self.threads)

    def close(self) -> None:
        pass


def dask_client(address: str) -> Any:
    """A ``dask.distributed.Client`` connected to ``address`` (``tcp://HOST:PORT``)."""
    try:
        from distributed import Client  # noqa: PLC0415  (an optional extra)
    except ImportError:
        raise ValueError(f"--scheduler needs Dask distributed: {_INSTALL_CLUSTER}") from None
    if not address.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
        raise ValueError(f"scheduler = {address!r} must be an address such as "
                         "tcp://127.0.0.1:8786")
    try:
        return Client(address, timeout="20s")
    except (OSError, TimeoutError) as e:
        raise ValueError(f"cannot reach the Dask scheduler at {address}: {e}") from None


def _usable_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _worker_chunk(plan: SweepPlan, k: int, shares: dict[str, int]
                  ) -> dict[str, np.ndarray]:
    """compute_chunk on a Dask worker, with numba's threads set to the worker's share."""
    from distributed import get_worker  # noqa: PLC0415

    return compute_chunk(plan, k, threads=shares.get(get_worker().address, 1))


def numba_shares(client: Any) -> dict[str, int]:
    """Numba threads per task for each worker: its host's cores over the tasks run at once.

    A host with 2 cores and two 1-thread workers gives each task 1 (run on the task's own
    thread); one worker with 1 thread on 16 cores gives 16; 4 threads on 16 cores give 4.
    """
    info = client.scheduler_info(n_workers=-1)["workers"]
    cpus = client.run(_usable_cpus)
    per_host: dict[str, int] = {}
    for w in info.values():
        per_host[w["host"]] = per_host.get(w["host"], 0) + int(w["nthreads"])
    return {addr: max(1, int(cpus.get(addr, 1)) // per_host[w["host"]])
            for addr, w in info.items()}


class DaskExecutor:
    """Chunks submitted to a ``dask.distributed`` cluster, a bounded number in flight.

    Give a connected ``Client`` (kept open) or a scheduler address (a client is made and
    closed with :meth:`close`). The plan is scattered to the workers once; each task is one
    chunk, never one design.
    """

    def __init__(self, client: Any) -> None:
        self._own = isinstance(client, str)
        self.client = dask_client(client) if isinstance(client, str) else client
        info = self.client.scheduler_info(n_workers=-1)["workers"]
        self.threads = sum(int(w["nthreads"]) for w in info.values())
        if not self.threads:
            raise ValueError(f"the Dask scheduler at {self.client.scheduler.address} has no "
                             "workers; start some with `dask worker ADDRESS`")
        self.description = (f"Dask at {self.client.scheduler.address}: {len(info)} worker(s), "
                            f"{self.threads} thread(s)")

    def map_unordered(self, plan: SweepPlan, chunks: Iterable[int]
                      ) -> Iterator[tuple[int, dict[str, np.ndarray]]]:
        from distributed import as_completed  # noqa: PLC0415

        shares = numba_shares(self.client)
        [plan_f] = self.client.scatter([plan], broadcast=True, hash=False)
        todo = iter(chunks)
        window = 2 * self.threads  # a task queued behind each running one
        futures: dict[Any, int] = {}

        def submit() -> Any:
            k = next(todo, None)
            if k is None:
                return None
            f = self.client.submit(_worker_chunk, plan_f, k, shares, pure=False,
                                   key=f"scalejam-chunk-{k}-{os.urandom(4).hex()}")
            futures[f] = k
            return f

        first = [f for f in (submit() for _ in range(window)) if f is not None]
        ac = as_completed(first)
        try:
            for f in ac:
                k = futures.pop(f)
                result = f.result()
                f.release()
                nxt = submit()
                if nxt is not None:
                    ac.add(nxt)
                yield k, result
        finally:
            if futures:
                self.client.cancel(list(futures))
            plan_f.release()

    def close(self) -> None:
        if self._own:
            self.client.close()


# --- progress --------------------------------------------------------------------------------


class Progress:
    """The sweep's bar on a stream (tqdm): share done, designs/s (s/designs when a design takes
    longer than a second, never "0 designs/s") and the time left. A terminal redraws in
    place; a log gets a line at most every 5 s."""

    FORMAT = "{desc} {percentage:3.0f}% |{bar:24}| {n_fmt}/{total_fmt} designs, {rate_fmt}, " \
             "{remaining} left"

    def __init__(self, total: int, done: int, stream: TextIO | None) -> None:
        from tqdm import tqdm  # noqa: PLC0415

        tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())
        self._bar = None if stream is None else tqdm(
            total=total, initial=done, file=stream, desc="sweep", unit="designs",
            mininterval=0.2 if tty else 5.0, smoothing=0.1, bar_format=self.FORMAT)

    def update(self, n: int) -> None:
        if self._bar is not None:
            self._bar.update(n)
            if self._bar.n >= self._bar.total:
                self._bar.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


# --- the result file ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepSummary:
    path: Path
    n_designs: int
    n_valid: int
    invalid: dict[str, int]  # reason -> count
    chunks_run: int
    chunks_resumed: int
    seconds: float
    executor: str

    def text(self) -> str:
        lines = [f"{self.n_designs:,} designs ({self.chunks_run} chunk(s) run, "
                 f"{self.chunks_resumed} resumed) in {self.seconds:.1f} s on {self.executor}: "
                 f"{self.path}"]
        for reason, n in self.invalid.items():
            lines.append(f"  {n:,} design(s) invalid ({reason}): their metrics are NaN "
                         "(variable invalid_reason)")
        return "\n".join(lines)


def _digest(plan: SweepPlan, spec: SweepSpec) -> str:
    text = json.dumps({"spec": spec.canonical(), "chunk": plan.chunk, "version": __version__,
                       "designs": plan.n_designs}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def sidecars(out: Path) -> tuple[Path, Path]:
    """(the file being filled, its journal) of result ``out``."""
    return out.with_name(out.name + ".partial"), out.with_name(out.name + ".journal")


def sweep_layout(plan: SweepPlan, spec: SweepSpec, created: str) -> Layout:
    """The dataset layout of a sweep (or a sensitivity study) of ``plan``: variables and the
    CF attributes, ``created`` the UTC time stamp."""
    attrs = {"title": "scalejam design sweep", "Conventions": "CF-1.8",
             "source": f"scalejam {__version__} sweep", "scalejam_version": __version__,
             "created_utc": created, "spec": spec.canonical(),
             "preset": plan.scenario.preset, "reading": plan.scenario.reading,
             "steps": "auto" if plan.steps is None else plan.steps,
             "n_designs": plan.n_designs, "chunk": plan.chunk,
             "design_order": "row-major over the dimensions in order; chunk k holds designs "
                             "[k*chunk, (k+1)*chunk)"}
    return layout(plan.grid, plan.sample_names,
                  0 if plan.sample is None else plan.sample.shape[0], plan.steps is None, attrs)


def _read_journal(path: Path) -> tuple[dict[str, Any], set[int]]:
    # only lines ended by a newline count: a crash may cut the last one short
    lines = path.read_text().split("\n")[:-1]
    try:
        head = json.loads(lines[0])
    except (IndexError, json.JSONDecodeError):
        raise ValueError(f"{str(path)!r} is not a sweep journal; remove it and the .partial "
                         "file beside it to start again") from None
    done = set()
    for line in lines[1:]:
        if line.isdigit():
            done.add(int(line))
    return head, done


def _write_journal(path: Path, head: dict[str, Any], done: list[int]) -> None:
    text = json.dumps(head) + "\n" + "".join(f"{k}\n" for k in done)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def run_sweep(spec: SweepSpec, out: str | os.PathLike, *, executor: Executor | None = None,
              chunk: int = DEFAULT_CHUNK, resume: bool = False,
              progress: TextIO | None = sys.stderr,
              chunk_range: tuple[int, int] = CHUNK_RANGE) -> SweepSummary:
    """Run ``spec`` and write its result to ``out``, streaming chunk by chunk.

    ``out``: a netCDF file (``.nc``), or a zarr store (``.zarr``, the zarr extra), streamed
    the same way into ``out.partial`` and renamed when it is complete.

    ``executor``: :class:`InProcess` (the default) or :class:`DaskExecutor`: the same chunks,
    the same numbers. ``resume``: finish the unfinished sweep left at ``out`` (see the module's
    docstring); without it an unfinished one is an error, so no work is thrown away unasked.
    """
    out = _check_out(out)
    plan = SweepPlan.from_spec(spec, chunk, chunk_range)
    partial, journal = sidecars(out)
    digest = _digest(plan, spec)
    done: set[int] = set()
    if partial.exists() or journal.exists():
        if not resume:
            raise ValueError(f"{str(partial)!r} holds an unfinished sweep: pass --resume to "
                             "finish it, or remove it and its .journal to start again")
        if not (partial.exists() and journal.exists()):
            raise ValueError(f"{str(partial)!r} and {str(journal)!r} must both be there to "
                             "resume; remove the one left to start again")
        head, done = _read_journal(journal)
        if head.get("digest") != digest:
            raise ValueError(f"the unfinished sweep in {str(partial)!r} was started from another "
                             "spec, chunk size or scalejam version; rerun that, or remove it "
                             "and its .journal to start again")
        lay = sweep_layout(plan, spec, head["created_utc"])
        nc = _store(out)(partial, lay.sizes, lay.variables, lay.attrs, create=False)
        # rewritten whole, so that a line a crash cut short is not continued by the next one
        _write_journal(journal, head, sorted(done))
    else:
        created = utc_now()
        lay = sweep_layout(plan, spec, created)
        nc = _store(out)(partial, lay.sizes, lay.variables, lay.attrs, create=True)
        for name, values in plan.grid:
            nc.write(name, 0, values)
        if plan.sample is not None:
            for j, name in enumerate(plan.sample_names):
                nc.write(name, 0, plan.sample[:, j])
        nc.sync()
        _write_journal(journal, {"digest": digest, "created_utc": created,
                                 "n_chunks": plan.n_chunks}, [])
    own = executor is None
    ex: Executor = InProcess() if executor is None else executor
    todo = [k for k in range(plan.n_chunks) if k not in done]
    done_designs = sum(b - a for a, b in map(plan.bounds, done))
    bar = Progress(plan.n_designs, done_designs, progress)
    if progress is not None:
        progress.write(f"sweep: {plan.n_designs:,} designs in {plan.n_chunks} chunk(s) of "
                       f"{plan.chunk:,}, {len(done)} already written; {ex.description}\n")
    t0 = time.perf_counter()
    names = [v.name for v in lay.data]
    try:
        with open(journal, "a") as jf:
            for k, arrays in ex.map_unordered(plan, todo):
                start, stop = plan.bounds(k)
                for name in names:
                    nc.write(name, start, arrays[name])
                nc.sync()
                jf.write(f"{k}\n")
                jf.flush()
                os.fsync(jf.fileno())
                bar.update(stop - start)
    except KeyboardInterrupt:
        nc.close()
        if progress is not None:
            progress.write(f"\ninterrupted: the chunks written so far are kept in "
                           f"{partial}; run the same command with --resume to finish\n")
        raise
    finally:
        bar.close()
        nc.close()
        if own:
            ex.close()
    seconds = time.perf_counter() - t0
    reasons = _count_reasons(partial)
    if out.suffix.lower() == ".zarr" and out.exists():
        import shutil  # noqa: PLC0415

        shutil.rmtree(out)  # an earlier result of that name (a zarr store, _check_out says)
    os.replace(partial, out)
    journal.unlink()
    return SweepSummary(path=out, n_designs=plan.n_designs,
                        n_valid=reasons.pop(INVALID_REASONS[0], 0), invalid=reasons,
                        chunks_run=len(todo), chunks_resumed=len(done), seconds=seconds,
                        executor=ex.description)


def _check_out(out: str | os.PathLike) -> Path:
    """The result path: a netCDF file (.nc), or a zarr store (.zarr, needs the zarr extra)."""
    text = os.fspath(out)
    p = Path(text)
    suffix = p.suffix.lower()
    if suffix == ".nc":
        return check_output_path(p)
    if suffix != ".zarr":
        raise ValueError(f"{text!r}: give a file name ending in .nc (netCDF) or .zarr")
    try:
        import zarr  # noqa: PLC0415, F401  (an optional extra)
    except ImportError:
        raise ValueError(f"{text!r}: zarr output needs zarr: pip install 'scalejam[zarr]'; "
                         "or write .nc") from None
    if not p.parent.is_dir():
        raise ValueError(f"{text!r}: directory {str(p.parent)!r} does not exist")
    if p.exists() and not _is_zarr_store(p):
        raise ValueError(f"{text!r} exists and is not a zarr store; choose another name")
    return p


def _is_zarr_store(p: Path) -> bool:
    return p.is_dir() and any((p / m).exists() for m in ("zarr.json", ".zgroup", ".zattrs"))


def _store(out: Path) -> Any:
    """The writer of a result: netCDF-3 in place, or a zarr store (imported only for one)."""
    if out.suffix.lower() == ".zarr":
        from .zarrstore import ZarrResult  # noqa: PLC0415

        return ZarrResult
    return Netcdf3File


def _count_reasons(out: Path) -> dict[str, int]:
    """How many designs are valid, and how many fail each check (read back from the file)."""
    if out.is_dir():  # a zarr store
        import zarr  # noqa: PLC0415

        reason = zarr.open_array(out / "invalid_reason", mode="r")[...]
        codes = np.bincount(np.asarray(reason).ravel(), minlength=len(INVALID_REASONS))
    else:
        from scipy.io import netcdf_file  # noqa: PLC0415

        with netcdf_file(out, "r", mmap=True) as f:
            codes = np.bincount(np.asarray(f.variables["invalid_reason"].data).ravel(),
                                minlength=len(INVALID_REASONS))
    return {INVALID_REASONS[i]: int(n) for i, n in enumerate(codes) if n}
