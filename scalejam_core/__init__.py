"""scalejam_core: the scale-jamming model of a STIFF-FLOP module's scaled helical sheath.

Pipeline: parameters (``Design``) -> protocol (``SinusoidProtocol`` / ``SampledProtocol``) ->
simulation (``simulate``, ``compare``, ``compare_auto``, ``simulate_batch``) -> results
(``SimulationResult``, ``Comparison``, ``BatchMetrics``). A ``Scenario`` bundles one run's
preset, reading, design, protocol and steps, and is what files, links and the CLI read and
write. No part of this package imports the viewer.
"""

from .batch import ColumnResult, run_columns
from .loadcases import compare, compare_auto, simulate, simulate_batch, wire_tensions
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
    "Derived",
    "Design",
    "FrictionParams",
    "LoadCase",
    "Metrics",
    "ModelOptions",
    "ModuleParams",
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
    "get_preset",
    "list_presets",
    "options_for_reading",
    "run_columns",
    "simulate",
    "simulate_batch",
    "wire_tensions",
]
