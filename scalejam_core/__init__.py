"""scalejam_core: the scale-jamming model of a STIFF-FLOP module's scaled helical sheath.

Pipeline: parameters (``Design``) -> protocol (``SinusoidProtocol`` / ``SampledProtocol``) ->
simulation (``simulate``, ``compare``, ``compare_auto``, ``simulate_batch``) -> results
(``SimulationResult``, ``Comparison``, ``BatchMetrics``). A ``Scenario`` bundles one run's
preset, reading, design, protocol and steps, and is what files, links and the CLI read and
write. No part of this package imports the viewer.
"""

from .batch import ColumnResult, run_columns
from .fit import CurveFit, FitBound, FitResult, IntervalMethod, Loss, ParameterEstimate, fit
from .loadcases import compare, compare_auto, simulate, simulate_batch, wire_tensions
from .measurements import (
    CurveOverlay,
    CurveView,
    MeasuredCurve,
    Measurement,
    overlay_curves,
    parse_measurements,
    read_measurements,
)
from .options import PHYSICS_CORRECTED, ModelOptions, options_for_reading
from .parameters import (
    Design,
    FrictionParams,
    LoadCase,
    ModuleParams,
    Quantity,
    ScaleParams,
    SpringParams,
)
from .presets import PRESET_NAMES, Preset, get_preset, list_presets
from .protocols import SampledProtocol, SinusoidProtocol
from .results import (
    BatchMetrics,
    Comparison,
    Metrics,
    Ratios,
    Resolution,
    ScaleState,
    SimulationResult,
)
from .scenario import Scenario
from .spring import Derived, derive

__version__ = "0.2.0"  # the one place the version is declared (pyproject.toml reads it)

__all__ = [
    "PHYSICS_CORRECTED",
    "PRESET_NAMES",
    "BatchMetrics",
    "ColumnResult",
    "Comparison",
    "CurveFit",
    "CurveOverlay",
    "CurveView",
    "Derived",
    "Design",
    "FitBound",
    "FitResult",
    "FrictionParams",
    "IntervalMethod",
    "LoadCase",
    "Loss",
    "MeasuredCurve",
    "Measurement",
    "Metrics",
    "ModelOptions",
    "ModuleParams",
    "ParameterEstimate",
    "Preset",
    "Quantity",
    "Ratios",
    "Resolution",
    "SampledProtocol",
    "ScaleParams",
    "ScaleState",
    "Scenario",
    "SimulationResult",
    "SinusoidProtocol",
    "SpringParams",
    "compare",
    "compare_auto",
    "derive",
    "fit",
    "get_preset",
    "list_presets",
    "options_for_reading",
    "overlay_curves",
    "parse_measurements",
    "read_measurements",
    "run_columns",
    "simulate",
    "simulate_batch",
    "wire_tensions",
]
