"""scalejam_core: the scale-jamming model of a STIFF-FLOP module's scaled helical sheath.

Pipeline: parameters (``Design``) -> protocol (``SinusoidProtocol`` / ``SampledProtocol``) ->
simulation (``simulate``, ``compare``, ``simulate_batch``) -> results (``SimulationResult``,
``Comparison``, ``BatchMetrics``). No part of this package imports the viewer.
"""

from .loadcases import compare, simulate, simulate_batch, wire_tensions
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
from .results import BatchMetrics, Comparison, Metrics, Ratios, ScaleState, SimulationResult
from .spring import Derived, derive

__version__ = "0.1.0"

__all__ = [
    "PHYSICS_CORRECTED",
    "PRESET_NAMES",
    "BatchMetrics",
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
    "SampledProtocol",
    "ScaleParams",
    "ScaleState",
    "SimulationResult",
    "SinusoidProtocol",
    "SpringParams",
    "compare",
    "derive",
    "get_preset",
    "list_presets",
    "options_for_reading",
    "simulate",
    "simulate_batch",
    "wire_tensions",
]
