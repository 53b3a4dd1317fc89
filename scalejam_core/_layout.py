"""The layout the compiled kernel shares with the Python around it: state codes, metric slots.

Private, and plain constants only (no imports), so that :mod:`scalejam_core._kernel`,
:mod:`scalejam_core._engine` and :mod:`scalejam_core.results` can all read it without one
importing another.
"""

from __future__ import annotations

# Scale state codes (public as scalejam_core.results.ScaleState).
STICK, RIDE_UP, SLIDE_DOWN, FREE = 0, 1, -1, 2

# Metric slots of a run; NaN marks "does not exist" (results.py says how that is shown).
(M_PEAK_F, M_PEAK_X, M_BREAK_F, M_BREAK_X, M_K_EL, M_K_PL, M_K_SEC, M_LOOP, M_END_F,
 M_START_F) = range(10)
M_BREAK_INDEX = 10
# The force step between the two samples before the break: the loading branch's change over
# one sample, how far a sampled break can be from the true one (the step into the break itself
# can hold the stick-slip drop, which does not shrink with the step).
M_BREAK_STEP = 11
# The force step over the sample after the break: how fast the slipping force moves where the
# break sits, so how far a break one sample late can be from the true one (near the stroke's
# end, where the slip speed and with it |C(v)| change fast, this is the larger of the two).
M_BREAK_NEXT_STEP = 12
N_METRICS = 13

# The kernel's running least-squares sums of one loading branch (count, sum of dx, of dF, of
# dx^2, of dx dF), the elastic branch (before the break) first, the plastic branch after it.
S_COUNT, S_X, S_F, S_XX, S_XF = range(5)
N_BRANCH_SUMS = 5
ELASTIC_SUMS = 0
PLASTIC_SUMS = N_BRANCH_SUMS
N_SUMS = 2 * N_BRANCH_SUMS
