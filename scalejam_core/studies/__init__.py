"""Design studies: sweeps, sensitivity, design maps and robustness, over the array path.

Sweep spec (:mod:`.spec`) -> plan of chunks (:mod:`.sweep`) -> executor (in-process or
``dask.distributed``) -> a netCDF Dataset streamed chunk by chunk (:mod:`.dataset`,
:mod:`.netcdf3`) -> sensitivity indices (:mod:`.sensitivity`), plots (:mod:`.plots`). The
explorer's live studies around one design are :func:`design_map` and :func:`robustness`
(:mod:`.maps`). Dask and SALib are imported only where they are used.
"""

from .maps import DesignMap, Robustness, design_map, map_range, robustness
from .sensitivity import SensitivityResult, run_sensitivity
from .spec import SweepSpec, load_spec, parse_spec
from .sweep import DaskExecutor, InProcess, SweepPlan, SweepSummary, run_sweep

__all__ = ["DaskExecutor", "DesignMap", "InProcess", "Robustness", "SensitivityResult",
           "SweepPlan", "SweepSpec", "SweepSummary", "design_map", "load_spec", "map_range",
           "parse_spec", "robustness", "run_sensitivity", "run_sweep"]
