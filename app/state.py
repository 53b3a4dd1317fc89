"""What the explorer's panel exposes of a :class:`~scalejam_core.scenario.Scenario`.

The explorer's state is a ``Scenario`` (the core's one value for a run); this module only says
which settings the panel shows, grouped, and how a control's value maps onto it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from scalejam_core.parameters import Quantity
from scalejam_core.scenario import Scenario, quantity

__all__ = ["CONTROL_GROUPS", "geometry_key", "quantity", "value", "with_value"]

# What the panel exposes, grouped; names are the core's flat names ("steps_per_cycle" is the
# protocol's fixed step count, used when automatic steps are off).
CONTROL_GROUPS: dict[str, tuple[str, ...]] = {
    "Actuation": ("f_t", "f_t_unjammed", "pressure"),
    "Geometry": ("d_s", "n_c", "w", "h", "r_o", "r_i", "alpha", "phi_sc", "l_s0", "r_0"),
    "Friction": ("mu_s", "mu_c", "v_0", "sigma_s"),
    "Protocol": ("amplitude", "period", "steps_per_cycle"),
}


def control_quantity(name: str) -> Quantity:
    return quantity(name)


def value(s: Scenario, name: str) -> float:
    """A control's value in its display unit (r_0 = inf for a straight module)."""
    if name == "steps_per_cycle":
        return float(s.protocol.steps_per_cycle)
    return s.value(name)


def with_value(s: Scenario, name: str, display_value: Any) -> Scenario:
    """A new scenario with one control's value; ValueError naming it if invalid."""
    if name == "steps_per_cycle":
        if isinstance(display_value, bool) or not isinstance(display_value, (int, float)) or (
                not math.isfinite(display_value) or display_value != int(display_value)):
            raise ValueError(f"steps_per_cycle = {display_value!r} must be a whole number")
        return s.with_steps(int(display_value))
    return s.with_values({name: display_value})


def geometry_key(s: Scenario) -> tuple[Any, ...]:
    """What the meshes depend on: a change of anything else only moves them."""
    d = s.design
    sc = d.scales
    return (dataclasses.astuple(d.spring), sc.r_o, sc.r_i, sc.phi_sc, sc.alpha, d.load.kind)
