"""Names vulture cannot see used, for tests/test_dead_code.py (a vulture whitelist: each line
"uses" a name). Every entry says why it is not dead; a name that is dead is deleted instead.
"""

# ruff: noqa: B018
# mypy: ignore-errors
from types import SimpleNamespace

_ = SimpleNamespace()

# Public result fields: part of the value a caller gets (documented in the dataclass), read by
# callers outside this repository; inside it they are filled by name.
_.break_step_N  # results.Metrics: the loading force's step before the break
_.secant_stiffness  # results.Ratios: read with getattr over RATIO_KEYS
_.a_sc  # spring.Derived: the scale end-face area
_.n_valid  # studies.sweep.SweepSummary: designs that passed every check
_.start_scenario  # fit.FitResult: where the fit started (fit.py, another area's file)
_.CAUCHY  # fit.Loss: a robust loss chosen by its value ("--loss cauchy")
# Written for tools that read them: argparse reads Action.help; a counter kept for debugging
# (fit.py, another area's file: its owner decides).
_.help
_.refusals
# The context-manager protocol: __exit__ receives the exception, and closes either way.
_.exc
# viser reads these attributes of its handles (set to update the scene): not dead.
_.batched_wxyzs
_.batched_colors
_.wxyz
_.up_direction
# Module-level __getattr__/__dir__ (PEP 562) load scalejam_core's names on first use; the
# module-class hook assigns __class__ so that scalejam_core.fit stays the function.
_.__getattr__
_.__dir__
_.__class__
# arm.PatternComparison: the tension the patterns were compared at, a public result field.
_.tension_N
# viser's broadcast buffer calls a message's redundancy_key() (app/page.py gives the shared
# tab's address and title scripts a fixed one, so a new viewer replays only the latest).
_.redundancy_key
