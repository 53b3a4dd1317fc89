"""Parameter groups of the scale-jamming model, in SI, each field with its unit and source.

Every field carries a :class:`Quantity` in its dataclass metadata: symbol, SI unit, the unit it is
shown in (and the factor to get there), the valid range and its provenance (a Table 1 row of the
paper, or "assumption" with the reason). Building a group with an invalid value raises
``ValueError`` naming the field, the value and the valid range. The app builds its controls and
the CLI its ``--set`` names from the same metadata.

Every check is written once, over floats or arrays alike: a field's range is
:meth:`Quantity.not_finite` and :meth:`Quantity.outside`, and each check across fields is a
:class:`Relation` in :data:`RELATIONS`. A group or a Design applies them to its values and
raises; :mod:`scalejam_core.batch` applies the same predicates to columns for its reason codes.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from .options import ModelOptions

__all__ = [
    "RELATIONS",
    "AngleUnitWarning",
    "Design",
    "FrictionParams",
    "LoadCase",
    "LoadCaseKind",
    "ModuleParams",
    "Quantity",
    "Relation",
    "ScaleParams",
    "SpringParams",
    "initial_bend",
    "iter_quantities",
    "warn_if_radians",
]

LoadCaseKind = Literal["tension", "bending"]


@dataclass(frozen=True)
class Quantity:
    """Metadata of one physical parameter.

    ``lo``/``hi`` bound the SI value; ``lo_open``/``hi_open`` make a bound exclusive.
    ``scale`` converts a display value to SI: ``si = display * scale``.
    """

    symbol: str
    description: str
    unit: str
    source: str
    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    display_unit: str = ""
    scale: float = 1.0
    step: float = 0.0  # a sensible UI step, in display units (0: let the UI choose)
    allow_inf: bool = False  # +inf is a meaningful value (a straight module, r_0 = inf)
    ui: tuple[float, float] | tuple[()] = ()  # slider range, display units (() = none)
    short: str = ""  # a few words for a control's label (default: the description)

    def __post_init__(self) -> None:
        if not self.display_unit:
            object.__setattr__(self, "display_unit", self.unit)
        if not self.short:
            object.__setattr__(self, "short", self.description)

    def range_text(self, display: bool = False) -> str:
        s = self.scale if display else 1.0
        unit = self.display_unit if display else self.unit
        lo = f"{self.lo / s:g}"
        hi = "inf" if math.isinf(self.hi) else f"{self.hi / s:g}"
        left = "(" if self.lo_open else "["
        right = ")" if self.hi_open or (math.isinf(self.hi) and not self.allow_inf) else "]"
        return f"{left}{lo}, {hi}{right} {unit}".rstrip()

    def check(self, where: str, value: Any) -> float:
        """Return ``value`` as a float, or raise ``ValueError`` naming ``where``.

        Only real numbers are accepted (Python or NumPy ints and floats): a bool, a string or
        an array is refused, so ``f_t=True`` or ``f_t="10"`` cannot slip through as 1.0 or 10.0.
        Text is parsed once, at the edge (:mod:`scalejam_core.scenario`).
        """
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                         np.floating)):
            raise ValueError(
                f"{where} = {value!r} is not a number ({type(value).__name__}); "
                f"valid range {self.range_text()}"
            )
        v = float(value)
        if self.not_finite(v):
            raise ValueError(f"{where} = {v} is not finite; valid range {self.range_text()}")
        if self.outside(v):
            shown = f"{v:g} {self.unit}".rstrip()
            allowed = self.range_text()
            if self.display_unit != self.unit:
                shown += f" ({v / self.scale:g} {self.display_unit})"
                allowed += f" ({self.range_text(display=True)})"
            raise ValueError(
                f"{where} = {shown} is out of range; "
                f"{self.symbol} ({self.description}) must be in {allowed}"
            )
        return v

    def not_finite(self, a: Any) -> Any:
        """True where ``a`` (a float or an array) is NaN or infinite; +inf passes if
        ``allow_inf``."""
        return ~(np.isfinite(a) | (self.allow_inf & (a == math.inf)))

    def outside(self, a: Any) -> Any:
        """True where ``a`` (a float or an array) is beyond ``lo``/``hi`` (open bounds
        exclusive)."""
        return ((a < self.lo) | (self.lo_open & (a == self.lo))
                | (a > self.hi) | (self.hi_open & (a == self.hi)))

    def looks_like_radians(self, display: float) -> bool:
        """An angle in degrees no larger than the range's top in radians (pi/2 for alpha):
        most likely radians typed where degrees are asked (0.8727 for 50 deg)."""
        return self.display_unit == "deg" and self.unit == "rad" and 0.0 < display <= self.hi


class AngleUnitWarning(UserWarning):
    """An angle given in degrees whose value looks like radians."""


def warn_if_radians(where: str, q: Quantity, display: float) -> None:
    """Warn (:class:`AngleUnitWarning`) when an angle in degrees looks like radians.

    The value is used as given: 0.8727 deg is a valid, if odd, angle. Every surface that reads
    degrees (``--set``, a link, a parameter file) calls this, so they all warn alike.
    """
    if q.looks_like_radians(display):
        warnings.warn(
            f"{where} = {display:g} deg looks like an angle in radians; it is used as "
            f"{display:g} deg (if {display:g} rad was meant, give "
            f"{math.degrees(display):.4g}: {where} is in degrees)",
            AngleUnitWarning, stacklevel=3)


def _q(default: Any = dataclasses.MISSING, **kw: Any) -> Any:
    return field(default=default, metadata={"q": Quantity(**kw)})


T1 = "Table 1"
MM = {"display_unit": "mm", "scale": 1e-3}
GPA = {"display_unit": "GPa", "scale": 1e9}
DEG = {"display_unit": "deg", "scale": math.pi / 180.0}
KPA = {"display_unit": "kPa", "scale": 1e3}


def initial_bend(l_s0: Any, r_0: Any) -> Any:
    """theta_0 [rad], the module's initial bend, of floats or arrays (0 when r_0 = inf)."""
    return l_s0 / r_0  # Table 1: theta_0 = l_s0/r_0


@dataclass(frozen=True)
class Relation:
    """A check across parameters: one predicate for a Design's floats and for batch's columns.

    ``bad`` takes the values of ``names`` (flat parameter names, SI), floats or arrays that
    broadcast, and is True where they break the relation; ``message`` is the ``ValueError`` text
    for floats. ``owner`` is the group whose construction checks it, or "design".
    """

    owner: str
    names: tuple[str, ...]
    kind: LoadCaseKind | None  # the only load case it applies to (None: both)
    reason: str  # the code's text in batch.INVALID_REASONS
    bad: Callable[..., Any]
    message: Callable[..., str]

    def enforce(self, *values: float) -> None:
        """Raise ``ValueError`` when the values break the relation."""
        if self.bad(*values):
            raise ValueError(self.message(*values))


# In the order a Design is checked: its groups first, then the Design.
RELATIONS: tuple[Relation, ...] = (
    Relation("scales", ("r_i", "r_o"), None, "r_i >= r_o", lambda r_i, r_o: r_i >= r_o,
             lambda r_i, r_o: f"scales.r_i = {r_i:g} m must be smaller than scales.r_o = "
                              f"{r_o:g} m (valid range [0, {r_o:g}) m)"),
    Relation("friction", ("mu_c", "mu_s"), None, "mu_c > mu_s",
             lambda mu_c, mu_s: mu_c > mu_s,
             lambda mu_c, mu_s: f"friction.mu_c = {mu_c:g} must not exceed friction.mu_s = "
                                f"{mu_s:g} (valid range [0, {mu_s:g}])"),
    Relation("design", ("r_o", "d_s"), None, "r_o >= d_s/2", lambda r_o, d_s: r_o >= d_s / 2.0,
             lambda r_o, d_s: f"scales.r_o = {r_o:g} m must be smaller than the coil radius "
                              f"spring.d_s/2 = {d_s / 2.0:g} m (valid range (0, {d_s / 2:g}) m)"),
    Relation("design", ("l_s0", "r_0"), "bending", "theta_0 = l_s0/r_0 >= pi",
             lambda l_s0, r_0: initial_bend(l_s0, r_0) >= math.pi,
             lambda l_s0, r_0: f"module.r_0 = {r_0:g} m bends the spring past pi: "
                               f"theta_0 = l_s0/r_0 = {initial_bend(l_s0, r_0):.4g} rad; r_0 "
                               f"must exceed l_s0/pi = {l_s0 / math.pi:.4g} m"),
    Relation("design", ("pressure",), "tension", "pressure in the tension case",
             lambda p: p > 0.0,
             lambda p: f"load.pressure = {p:g} Pa applies only to the bending case (it "
                       "pressurises the STIFF-FLOP module, which the tension case has not); "
                       "valid range [0, 0] Pa in tension"),
    Relation("design", ("pressure", "p_max"), None, "pressure > p_max",
             lambda p, p_max: p > p_max,
             lambda p, p_max: f"load.pressure = {p:g} Pa exceeds module.p_max = {p_max:g} Pa "
                              f"(valid range [0, {p_max:g}] Pa)"),
)


class _Group:
    """Validation shared by the parameter groups: every field against its Quantity, then the
    group's :data:`RELATIONS`."""

    def __post_init__(self) -> None:
        prefix = type(self).GROUP  # type: ignore[attr-defined]
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            q: Quantity | None = f.metadata.get("q")
            if q is None:
                continue
            v = q.check(f"{prefix}.{f.name}", getattr(self, f.name))
            object.__setattr__(self, f.name, v)
        for rel in RELATIONS:
            if rel.owner == prefix:
                rel.enforce(*(getattr(self, name) for name in rel.names))
        self._check_relations()

    def _check_relations(self) -> None:
        """Checks that are not a :class:`Relation` of values; overridden where a group has
        them."""


@dataclass(frozen=True)
class SpringParams(_Group):
    """The soft helical backbone spring: flat wire w x h, mean diameter d_s, n_c turns."""

    GROUP = "spring"
    E_s: float = _q(
        symbol="E_s", description="spring wire Young modulus", unit="Pa",
        short="wire Young modulus",
        source=f"{T1}: 'Es: Spring wire Young modulus, 60.7 [GPa]'",
        lo=1e3, hi=1e12, step=0.1, **GPA)
    G_s: float = _q(
        symbol="G_s", description="spring wire shear modulus", unit="Pa",
        short="wire shear modulus",
        source=f"{T1}: 'Gs: Spring wire Shear modulus, 23.8 [GPa]'",
        lo=1e3, hi=1e12, step=0.1, **GPA)
    w: float = _q(
        symbol="w", short="wire width", description="wire cross-section width", unit="m",
        source=f"{T1}: 'w: Cross section width, 1.2 [mm]'",
        lo=1e-6, hi=0.05, step=0.01, **MM, ui=(0.3, 3.0))
    h: float = _q(
        symbol="h", short="wire height", description="wire cross-section height", unit="m",
        source=f"{T1}: 'h: Cross section height, 0.2 [mm]'",
        lo=1e-6, hi=0.05, step=0.01, **MM, ui=(0.05, 1.0))
    d_s: float = _q(
        symbol="d_s", description="mean coil diameter", unit="m",
        source=f"{T1}: 'd_so: initial mean diameter, 38.2 [mm]'",
        lo=1e-4, hi=1.0, step=0.1, **MM, ui=(20.0, 60.0))
    n_c: float = _q(
        symbol="n_c", description="coil turns", unit="",
        source=f"{T1}: 'n_c: Coil turns, tension: 3, bending: 5'",
        lo=0.1, hi=100.0, step=0.5, ui=(1.0, 10.0))
    l_s0: float = _q(
        symbol="l_s0", short="spring length", description="spring initial length", unit="m",
        source=f"{T1}: 'ls0: Spring initial length in tension, 17.1 [mm]; in torsion, 35 [mm]'",
        lo=1e-4, hi=1.0, step=0.1, **MM, ui=(10.0, 80.0))


@dataclass(frozen=True)
class ScaleParams(_Group):
    """The rigid jagged scales threaded on the spring wire."""

    GROUP = "scales"
    E_sc: float = _q(
        symbol="E_sc", short="scale Young modulus", description="scale Young modulus", unit="Pa",
        source=f"{T1}: 'Esc: for simulation, tension: 5.39, bending: 0.15x5.39; experiments 1.28'",
        lo=1e3, hi=1e12, step=0.01, **GPA)
    G_sc: float = _q(
        symbol="G_sc", short="scale shear modulus", description="scale shear modulus", unit="Pa",
        source=f"{T1}: 'Gsc: for simulation, tension: 1.33, bending: 0.15x1.33; experiments 0.32'",
        lo=1e3, hi=1e12, step=0.01, **GPA)
    r_o: float = _q(
        symbol="r_o", description="scale end-face outer radius", unit="m",
        short="face outer radius",
        source=f"{T1}: 'ro: Scale end surface outer radius, 2.35 [mm]'",
        lo=1e-6, hi=0.05, step=0.05, **MM, ui=(1.0, 6.0))
    r_i: float = _q(
        symbol="r_i", description="scale end-face inner radius", unit="m",
        short="face inner radius",
        source=f"{T1}: 'ri: Scale end surface inner radius, 0.8 [mm]'",
        lo=0.0, hi=0.05, hi_open=True, step=0.05, **MM, ui=(0.0, 4.0))
    phi_sc: float = _q(
        symbol="phi_sc", description="helix angle spanned by one scale", unit="rad",
        short="scale span",
        source=f"{T1}: 'phi_sc: Scale curvature angle, 30 [deg]'",
        lo=math.pi / 180.0, hi=2.0 * math.pi, step=1.0, **DEG, ui=(10.0, 90.0))
    alpha: float = _q(
        symbol="alpha", short="flank slope", description="jagged face flank slope", unit="rad",
        source=f"{T1}: 'alpha: Jagged surface slope angle, 50 [deg]'",
        lo=0.1 * math.pi / 180.0, hi=math.pi / 2.0, step=0.5, **DEG, ui=(10.0, 90.0))


@dataclass(frozen=True)
class FrictionParams(_Group):
    """Stribeck/LuGre steady-state friction of the scale faces (Eq. 6/15)."""

    GROUP = "friction"
    mu_s: float = _q(
        symbol="mu_s", short="static friction", description="static friction coefficient", unit="",
        source=f"{T1}: 'mu_s: Static friction coefficient, 0.03'",
        lo=0.0, hi=2.0, step=0.001, ui=(0.0, 0.3))
    mu_c: float = _q(
        symbol="mu_c", description="Coulomb friction coefficient", unit="",
        short="Coulomb friction",
        source=f"{T1}: 'mu_c: Coulomb friction coefficient, 0.01'",
        lo=0.0, hi=2.0, step=0.001, ui=(0.0, 0.3))
    v_0: float = _q(
        symbol="v_0", description="Stribeck velocity", unit="m/s",
        source=f"{T1}: 'v_0: Stribeck velocity, 1e-4' (no unit given; read as m/s)",
        lo=1e-9, hi=10.0, step=1e-5, ui=(1e-06, 0.001))
    sigma_s: float = _q(
        symbol="sigma_s", description="viscous friction coefficient", unit="s/m",
        short="viscous friction",
        source=f"{T1}: 'sigma_s: Viscosity coefficient, -2e-3'",
        lo=-100.0, hi=100.0, step=1e-4, ui=(-0.01, 0.01))


@dataclass(frozen=True)
class ModuleParams(_Group):
    """The STIFF-FLOP module (Eq. 20) and the illustrative pressure extension (section 7)."""

    GROUP = "module"
    k_B: float = _q(
        symbol="k_B", description="STIFF-FLOP module stiffness", unit="N/m",
        short="module stiffness",
        source=f"{T1}: 'k_B: STIFF-FLOP module stiffness constant, 33.8 [N/m]'",
        lo=0.0, hi=1e4, step=0.1)
    sigma_B: float = _q(
        symbol="sigma_B", description="STIFF-FLOP module viscosity", unit="N m s/rad",
        short="module viscosity",
        source=f"{T1}: 'sigma_B: STIFF-FLOP module viscosity coefficient, -2e-2'",
        lo=-10.0, hi=10.0, step=1e-3)
    r_0: float = _q(
        symbol="r_0", description="initial bend radius of the module (inf: straight)", unit="m",
        short="initial bend radius",
        source=f"{T1}: 'r_0: for initially straight 1000, initially bent 30 [mm]'",
        lo=0.0, hi=math.inf, lo_open=True, allow_inf=True, step=1.0, **MM, ui=(10.0, 2000.0))
    r_e: float = _q(
        symbol="r_e", description="external force action radius in bending", unit="m",
        short="force radius",
        source=f"{T1}: 'r_e: External force action radius in bending, 50 [mm]'",
        lo=1e-4, hi=1.0, step=1.0, **MM)
    p_max: float = _q(
        symbol="p_max", description="chamber pressure that normalises p_hat", unit="Pa",
        short="pressure scale",
        source="assumption: illustrative extension (MODEL.md section 7); the paper gives none",
        lo=1.0, hi=1e6, step=1.0, **KPA)
    a_k: float = _q(
        symbol="a_k", description="module stiffness gain at p_max (extension)", unit="",
        short="stiffness gain",
        source="assumption: illustrative extension (MODEL.md section 7); 0 = the paper",
        lo=0.0, hi=100.0, step=0.1)
    a_s: float = _q(
        symbol="a_s", description="module viscosity gain at p_max (extension)", unit="",
        short="viscosity gain",
        source="assumption: illustrative extension (MODEL.md section 7); 0 = the paper",
        lo=0.0, hi=100.0, step=0.1)
    c_int: float = _q(
        symbol="c_int", description="scale normal force added at p_max (extension)", unit="N",
        short="added normal force",
        source="assumption: illustrative extension (MODEL.md section 7); 0 = the paper",
        lo=0.0, hi=1000.0, step=0.1)


@dataclass(frozen=True)
class LoadCase(_Group):
    """What is applied: the load case, the wire tensions and the chamber pressure."""

    GROUP = "load"
    kind: LoadCaseKind = "tension"
    f_t: float = _q(
        default=0.0, symbol="f_t", description="jammed wire tension", unit="N",
        short="wire tension",
        source=f"{T1}/Figs. 4-7: 10 N in tension, 1.5 N in bending",
        lo=0.0, hi=1000.0, step=0.1, ui=(0.0, 30.0))
    f_t_unjammed: float = _q(
        default=0.0, symbol="f_t,u", description="unjammed wire tension", unit="N",
        short="unjammed tension",
        source="MODEL.md section 8: 'unjammed' means 0 N by default",
        lo=0.0, hi=1000.0, step=0.1, ui=(0.0, 30.0))
    pressure: float = _q(
        default=0.0, symbol="p", description="chamber pressure (illustrative extension)",
        short="chamber pressure",
        unit="Pa", source="assumption: illustrative extension (MODEL.md section 7)",
        lo=0.0, hi=1e6, step=1.0, **KPA, ui=(0.0, 100.0))

    def _check_relations(self) -> None:
        if self.kind not in ("tension", "bending"):
            raise ValueError(f"load.kind = {self.kind!r} is not one of: tension, bending")


@dataclass(frozen=True)
class Design:
    """Everything that defines one simulated device, apart from the displacement protocol."""

    spring: SpringParams
    scales: ScaleParams
    friction: FrictionParams
    module: ModuleParams
    load: LoadCase
    options: ModelOptions = field(default_factory=ModelOptions)

    def __post_init__(self) -> None:
        index = parameter_index()
        for rel in RELATIONS:
            if rel.owner == "design" and rel.kind in (None, self.load.kind):
                rel.enforce(*(getattr(getattr(self, index[name][0]), name)
                              for name in rel.names))

    def replace(self, **changes: Any) -> Design:
        """A copy with flat parameter names changed (``d_s=0.04``, ``f_t=5``), in SI."""
        groups: dict[str, dict[str, Any]] = {}
        index = parameter_index()
        for name, value in changes.items():
            if name not in index:
                raise ValueError(f"unknown parameter {name!r}; known: {', '.join(index)}")
            group, _ = index[name]
            groups.setdefault(group, {})[name] = value
        new = {g: dataclasses.replace(getattr(self, g), **kv) for g, kv in groups.items()}
        return dataclasses.replace(self, **new)


_GROUPS: dict[str, type] = {
    "spring": SpringParams,
    "scales": ScaleParams,
    "friction": FrictionParams,
    "module": ModuleParams,
    "load": LoadCase,
}


def iter_quantities() -> Iterator[tuple[str, str, Quantity]]:
    """Every (group, field, Quantity) of a Design, in declaration order."""
    for group, cls in _GROUPS.items():
        for f in dataclasses.fields(cls):
            q = f.metadata.get("q")
            if q is not None:
                yield group, f.name, q


@functools.cache
def parameter_index() -> Mapping[str, tuple[str, Quantity]]:
    """Flat parameter name -> (group, Quantity). Names are unique across groups.

    Built once (the groups are fixed at import) and read-only, so it is safe to share.
    """
    return MappingProxyType({name: (group, q) for group, name, q in iter_quantities()})
