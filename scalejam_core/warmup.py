"""The model's compiled kernel on a cold cache: say so, and compile it once.

numba compiles the kernel the first time it runs after an install or upgrade and caches it
(``__pycache__`` beside the sources, or ``NUMBA_CACHE_DIR``); later runs load it in about a
second. The first compile takes tens of seconds (measured: README, "Quick start"), and without
a word it looks like a hang, so the command line calls :func:`announce_and_compile` before a
command that runs the model: on a cold cache it prints what is happening, compiles every
kernel (one run of each load case, and one array run), and prints how long it took.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any, TextIO

__all__ = ["announce_and_compile", "compile_kernels", "kernels_cached"]


def _dispatchers() -> list[Any]:
    """The compiled functions the model calls from Python (every kernel entry point, through
    the engine, the one module that imports the kernel)."""
    from ._engine import compiled_functions  # noqa: PLC0415

    return [v for v in compiled_functions()
            if getattr(getattr(v, "_cache", None), "_cache_file", None) is not None]


def kernels_cached() -> bool:
    """Whether every entry point of the kernel has a cache on disk (a warm start)."""
    return all(os.path.exists(d._cache._cache_file._index_path) for d in _entry_points())


def _entry_points() -> list[Any]:
    # the functions Python calls directly; the helpers they call are compiled into them
    names = {"run_serial", "run_parallel", "run_rows", "kinematics_table", "stroke_limits",
             "start_rows", "run_window", "finish_rows", "kinematics_window"}
    return [d for d in _dispatchers() if d.__name__ in names]


def compile_kernels() -> None:
    """Run each load case once at a few steps, a two-design array run and a two-design band:
    every kernel the commands and the explorer use is then compiled and cached."""
    import numpy as np  # noqa: PLC0415

    from ._engine import run_band  # noqa: PLC0415
    from .batch import pack_columns, run_columns  # noqa: PLC0415
    from .scenario import Scenario  # noqa: PLC0415

    for preset in ("tension", "bending-bent"):
        s = Scenario.from_preset(preset).with_steps(64)
        s.run()
        f_t = np.array([s.design.load.f_t, 0.5 * s.design.load.f_t])
        for threads in (None, 1):  # numba's threads, and the calling thread alone
            run_columns(s, {"f_t": f_t}, threads=threads)
        packed = pack_columns(s, {"f_t": f_t})  # the robustness band's windows
        run_band(packed.coef, packed.tensions, s.protocol, (5.0, 95.0))


def announce_and_compile(stream: TextIO | None = sys.stderr) -> float | None:
    """On a cold cache: say that the kernel compiles, compile it, say how long it took (the
    seconds, or None when the cache was warm and nothing was done)."""
    if kernels_cached():
        return None
    if stream is not None:
        stream.write("scalejam: compiling the model's kernel (once after an install or upgrade, "
                     "then cached; this takes a while) ...\n")
        stream.flush()
    t0 = time.perf_counter()
    compile_kernels()
    seconds = time.perf_counter() - t0
    if stream is not None:
        stream.write(f"scalejam: kernel compiled and cached in {seconds:.0f} s\n")
        stream.flush()
    return seconds
