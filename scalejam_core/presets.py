"""Named presets, each with its source: the paper's Table 1 cases and the illustrative extension.

Every preset exists under both readings: "as-published" (MODEL.md's defaults) and
"physics-corrected" (MODEL.md section 9). Values are Table 1's, converted to SI here, once.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .options import PressureCoupling, Reading, options_for_reading
from .parameters import Design, FrictionParams, LoadCase, ModuleParams, ScaleParams, SpringParams
from .protocols import SinusoidProtocol
from .references import PAPER as _PAPER

__all__ = ["PRESET_NAMES", "Preset", "get_preset", "list_presets"]

PAPER = f"\u201c{_PAPER.title}\u201d"  # references.PAPER: the one place the paper is cited
MM, GPA, DEG, KPA = 1e-3, 1e9, math.pi / 180.0, 1e3

# Table 1 'E_sc/G_sc ... for simulation, bending: 0.15x5.39 / 0.15x1.33 [GPa]'.
_BENDING_MODULUS_FACTOR = 0.15

# Section 7 extension, chosen so the antagonistic preset's jammed, pressurized peak force is 4.5x
# the unjammed, unpressurized one (the paper's "up to 350% increase"). The split between the
# module gain a_k and the interaction c_int is arbitrary until measured: see docs/model.md.
ANTAGONISTIC_P_MAX = 100.0 * KPA  # assumption: a typical STIFF-FLOP chamber pressure
ANTAGONISTIC_A_K = 4.5  # assumption: the pressurized module is 5.5x as stiff at p_max
ANTAGONISTIC_A_S = 1.0  # assumption: and its viscosity
ANTAGONISTIC_C_INT = 1.394  # [N] solved for the 4.5x target; tests/test_presets.py checks it


@dataclass(frozen=True)
class Preset:
    """A design and protocol that cannot exist without the source they come from."""

    name: str
    reading: Reading
    source: str
    description: str
    design: Design
    protocol: SinusoidProtocol

    def __post_init__(self) -> None:
        if not self.source.strip():
            raise ValueError(f"preset {self.name!r} needs a source")


def _spring(l_s0: float, n_c: float) -> SpringParams:
    return SpringParams(E_s=60.7 * GPA, G_s=23.8 * GPA, w=1.2 * MM, h=0.2 * MM, d_s=38.2 * MM,
                        n_c=n_c, l_s0=l_s0)


def _scales(factor: float) -> ScaleParams:
    return ScaleParams(E_sc=factor * 5.39 * GPA, G_sc=factor * 1.33 * GPA, r_o=2.35 * MM,
                       r_i=0.8 * MM, phi_sc=30.0 * DEG, alpha=50.0 * DEG)


_FRICTION = FrictionParams(mu_s=0.03, mu_c=0.01, v_0=1e-4, sigma_s=-2e-3)


def _module(r_0: float) -> ModuleParams:
    return ModuleParams(k_B=33.8, sigma_B=-2e-2, r_0=r_0, r_e=50.0 * MM,
                        p_max=ANTAGONISTIC_P_MAX, a_k=0.0, a_s=0.0, c_int=0.0)


def _build(name: str, reading: Reading) -> Preset:
    opts = options_for_reading(reading)
    if name == "tension":
        design = Design(_spring(17.1 * MM, 3), _scales(1.0), _FRICTION, _module(math.inf),
                        LoadCase(kind="tension", f_t=10.0), opts)
        return Preset(name, reading,
                      f"{PAPER}: Table 1 (tension rows), Fig. 4 (10 N wire tension), "
                      "section 3 (a = 1 cm)",
                      "Pure tension of the scaled spring, jammed at 10 N.",
                      design, SinusoidProtocol(amplitude=10.0 * MM, period=120.0))
    if name in ("bending-straight", "bending-bent", "antagonistic"):
        straight = name == "bending-straight"
        r_0 = 1000.0 * MM if straight else 30.0 * MM
        a = 7.5 * MM if straight else 5.0 * MM
        design = Design(_spring(35.0 * MM, 5), _scales(_BENDING_MODULUS_FACTOR), _FRICTION,
                        _module(r_0), LoadCase(kind="bending", f_t=1.5), opts)
        fig = "Fig. 5" if straight else "Fig. 6"
        src = (f"{PAPER}: Table 1 (bending rows, r_0 = {r_0 / MM:g} mm), {fig} "
               f"(1.5 N wire tension), section 3 (a = {a / MM:g} mm)")
        desc = ("Pure bending of a straight STIFF-FLOP module in the jammed sheath." if straight
                else "Pure bending of a module bent to r_0 = 30 mm in the jammed sheath.")
        if name == "antagonistic":
            module = dataclasses.replace(design.module, a_k=ANTAGONISTIC_A_K,
                                         a_s=ANTAGONISTIC_A_S, c_int=ANTAGONISTIC_C_INT)
            load = dataclasses.replace(design.load, pressure=ANTAGONISTIC_P_MAX)
            options = dataclasses.replace(opts, pressure_coupling=PressureCoupling.JAMMED_ONLY)
            design = dataclasses.replace(design, module=module, load=load, options=options)
            src = (f"ILLUSTRATIVE, not in the paper's model: MODEL.md section 7 pressure extension "
                   f"on the bending-bent case; coefficients chosen to match the 350% increase of "
                   f"{PAPER}, Fig. 7 / section 4")
            desc = ("Jammed scales plus a pressurized chamber (illustrative extension: the split "
                    "between module gain a_k and interaction c_int is arbitrary until measured).")
        return Preset(name, reading, src, desc, design,
                      SinusoidProtocol(amplitude=a, period=120.0))
    raise ValueError(f"preset = {name!r} is not one of: {', '.join(PRESET_NAMES)}")


PRESET_NAMES: tuple[str, ...] = ("tension", "bending-straight", "bending-bent", "antagonistic")


def get_preset(name: str, reading: Reading = "as-published") -> Preset:
    """The preset ``name`` under ``reading`` ("as-published" or "physics-corrected")."""
    options_for_reading(reading)  # validates the reading
    return _build(name, reading)


def list_presets(reading: Reading = "as-published") -> list[Preset]:
    return [get_preset(n, reading) for n in PRESET_NAMES]
