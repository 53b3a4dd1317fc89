"""The explorer's limits, each defined once (the server, the CLI, the tab and the gate read them).

The core's own limits (for the CLI and the library) are larger; these bound what one browser tab
may make a shared server do.
"""

from __future__ import annotations

from scalejam_core.paramfile import MAX_PARAMETER_FILE_BYTES

__all__ = ["DEFAULT_MAX_SAMPLES", "DEFAULT_MAX_SESSIONS", "DEFAULT_TAB_BUDGET", "MAX_FIT_CURVES",
           "MAX_FIT_EVALUATIONS", "MAX_FIT_ROWS", "MAX_UPLOAD_BYTES"]

# The most samples (cycles x steps per cycle + 1) one explorer run may hold: 200,000 is 40 full
# cycles at the finest slider step (5,000) and about 10 MB of results; the core's own budget
# (for the CLI) is larger. ``scalejam serve --max-samples`` changes it.
DEFAULT_MAX_SAMPLES = 200_000
# Every upload (a parameter file or a measurement CSV): the parameter file's own cap, 1 MiB.
MAX_UPLOAD_BYTES = MAX_PARAMETER_FILE_BYTES
DEFAULT_MAX_SESSIONS = 16  # websocket connections at once (``scalejam serve --max-sessions``)
# What one tab's computations may take together, in samples x designs (each design is run jammed
# and unjammed): the run (and its antagonistic baseline), its pins, the design map (625 designs)
# and the robustness band (256). The tension preset's full set (run, four pins, map and band at
# its automatic 8,000 steps) takes about 3.3 million. The budget bounds their time: the band holds
# one window of its runs at a time (``scalejam_core._engine.BAND_CELLS``, about 12 MB).
DEFAULT_TAB_BUDGET = 4_000_000
MAX_FIT_CURVES = 16  # curves of a measurement the explorer fits (the CLI takes more)
MAX_FIT_ROWS = 20_000  # measured points the explorer fits
MAX_FIT_EVALUATIONS = 600  # model evaluations per start of an explorer fit (core: 100 per name)
