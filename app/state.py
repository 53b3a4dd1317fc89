"""The explorer's state: a preset, a reading, a design and a protocol, changed by name.

Pure values: every change builds a new, fully validated state or raises ``ValueError`` naming
the parameter, its value and its range, so the last good state is never lost.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from scalejam_core import Design, SinusoidProtocol, get_preset
from scalejam_core.options import ModelOptions, Reading
from scalejam_core.parameters import Quantity, parameter_index
from scalejam_core.protocols import PROTOCOL_QUANTITIES

__all__ = ["CONTROL_GROUPS", "ExplorerState", "quantity"]

# What the panel exposes, grouped as the issue asks; names are the core's flat names.
CONTROL_GROUPS: dict[str, tuple[str, ...]] = {
    "Actuation": ("f_t", "f_t_unjammed", "pressure"),
    "Geometry": ("d_s", "n_c", "w", "h", "r_o", "r_i", "alpha", "phi_sc", "l_s0", "r_0"),
    "Friction": ("mu_s", "mu_c", "v_0", "sigma_s"),
    "Protocol": ("amplitude", "period", "steps_per_cycle"),
}
_PROTOCOL = ("amplitude", "period", "steps_per_cycle")


def quantity(name: str) -> Quantity:
    if name in _PROTOCOL:
        return PROTOCOL_QUANTITIES[name]
    return parameter_index()[name][1]


@dataclass(frozen=True)
class ExplorerState:
    preset: str
    reading: Reading
    design: Design
    protocol: SinusoidProtocol

    @classmethod
    def from_preset(cls, name: str, reading: Reading = "as-published") -> ExplorerState:
        p = get_preset(name, reading)
        return cls(name, reading, p.design, p.protocol)

    def value(self, name: str) -> float:
        """The current value of ``name`` in its display unit (r_0 = inf for a straight module)."""
        if name in _PROTOCOL:
            v = getattr(self.protocol, name)
        else:
            group = parameter_index()[name][0]
            v = getattr(getattr(self.design, group), name)
        return v if name == "steps_per_cycle" or math.isinf(v) else v / quantity(name).scale

    def with_value(self, name: str, display_value: Any) -> ExplorerState:
        """A new state with ``name`` set from a display-unit value; ValueError if invalid."""
        q = quantity(name)
        if isinstance(display_value, bool) or not isinstance(display_value, (int, float)):
            raise ValueError(f"{name} = {display_value!r} is not a number; valid range "
                             f"{q.range_text(display=True)}")
        v = float(display_value)
        if not math.isfinite(v) and not (name == "r_0" and v == math.inf):
            raise ValueError(f"{name} = {v} is not finite; valid range "
                             f"{q.range_text(display=True)}")
        if name in _PROTOCOL:
            si: Any = round(v) if name == "steps_per_cycle" else v * q.scale
            if name == "steps_per_cycle" and si != v:
                raise ValueError(f"steps_per_cycle = {v:g} must be a whole number")
            return dataclasses.replace(self, protocol=dataclasses.replace(
                self.protocol, **{name: si}))
        return dataclasses.replace(self, design=self.design.replace(**{name: v * q.scale}))

    def with_option(self, name: str, value: str) -> ExplorerState:
        if name not in ModelOptions.names():
            raise ValueError(f"unknown option {name!r}")
        opts = dataclasses.replace(self.design.options, **{name: value})
        return dataclasses.replace(self, design=dataclasses.replace(self.design, options=opts))

    def geometry_key(self) -> tuple[Any, ...]:
        """What the meshes depend on: a change of anything else only moves them."""
        d = self.design
        sc = d.scales
        return (dataclasses.astuple(d.spring), sc.r_o, sc.r_i, sc.phi_sc, sc.alpha, d.load.kind)
