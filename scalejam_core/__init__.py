"""scalejam_core: the scale-jamming model of a STIFF-FLOP module's scaled helical sheath.

Pipeline: parameters (``Design``) -> protocol (``SinusoidProtocol`` / ``SampledProtocol``) ->
simulation (``simulate``, ``compare``, ``compare_auto``, ``simulate_batch``) -> results
(``SimulationResult``, ``Comparison``, ``BatchMetrics``). A ``Scenario`` bundles one run's
preset, reading, design, protocol and steps, and is what files, links and the CLI read and
write. No part of this package imports the viewer.

The names below load on first use (PEP 562), so ``import scalejam_core`` and the command line's
``--help`` do not import the compiled kernel (numba) until a simulation needs it.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

__version__ = "0.4.5"  # the one place the version is declared (pyproject.toml reads it)

# name -> the submodule defining it
_LAZY: dict[str, str] = {
    "BatchMetrics": "results",
    "ColumnResult": "batch",
    "Comparison": "results",
    "CurveFit": "fit",
    "CurveOverlay": "measurements",
    "CurveView": "measurements",
    "Derived": "spring",
    "Design": "parameters",
    "FitBound": "fit",
    "FitResult": "fit",
    "FrictionParams": "parameters",
    "IntervalMethod": "fit",
    "LoadCase": "parameters",
    "Loss": "fit",
    "MeasuredCurve": "measurements",
    "Measurement": "measurements",
    "Metrics": "results",
    "ModelOptions": "options",
    "ModuleParams": "parameters",
    "PHYSICS_CORRECTED": "options",
    "PRESET_NAMES": "presets",
    "ParameterEstimate": "fit",
    "Preset": "presets",
    "Quantity": "parameters",
    "Ratios": "results",
    "Resolution": "results",
    "SampledProtocol": "protocols",
    "ScaleParams": "parameters",
    "ScaleState": "results",
    "Scenario": "scenario",
    "SimulationResult": "results",
    "SinusoidProtocol": "protocols",
    "SpringParams": "parameters",
    "compare": "loadcases",
    "compare_auto": "loadcases",
    "derive": "spring",
    "fit": "fit",
    "get_preset": "presets",
    "list_presets": "presets",
    "options_for_reading": "options",
    "overlay_curves": "measurements",
    "parse_measurements": "measurements",
    "read_measurements": "measurements",
    "run_columns": "batch",
    "simulate": "loadcases",
    "simulate_batch": "loadcases",
    "wire_tensions": "loadcases",
}

if TYPE_CHECKING:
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


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


class _Package(types.ModuleType):
    """``fit`` names both a submodule and its function: importing the submodule binds the
    package's attribute to the module, which this ignores, so ``scalejam_core.fit`` stays the
    function (as ``from .fit import fit`` at import time made it)."""

    def __setattr__(self, name: str, value: Any) -> None:
        if not (name == "fit" and isinstance(value, types.ModuleType)):
            super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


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
