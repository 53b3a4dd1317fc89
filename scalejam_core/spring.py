"""Spring and scale mechanics: section constants and the Castigliano rates (Eqs. 1-3, 12-13, 17).

Every rate here is the paper's formula with the reading selected in :class:`ModelOptions`; the
numbers for Table 1 are pinned in ``tests/test_spring.py`` beside their hand calculation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .options import EffectiveRadius, ScaleSection, SpringBendingRate, WireTorsion
from .parameters import Design, ScaleParams, SpringParams, initial_bend

__all__ = [
    "Derived",
    "annulus_area",
    "axial_rate",
    "bending_rate",
    "derive",
    "effective_radius",
    "saint_venant_torsion_constant",
    "scale_section_moments",
    "torsion_rate",
    "wire_torsion_constant",
]

# Eq. (1) as published evaluates r_i + j_sc/a_sc with every length in millimetres; the quotient
# j_sc/a_sc then has units of mm^2 and is added to a length in mm. This is that reference length.
_PUBLISHED_LENGTH_UNIT = 1e-3  # [m]


def annulus_area(r_o: float, r_i: float) -> float:
    """Scale end-face area a_sc = pi (r_o^2 - r_i^2) [m^2]."""
    return math.pi * (r_o**2 - r_i**2)


def scale_section_moments(scales: ScaleParams, reading: ScaleSection) -> tuple[float, float]:
    """(j_sc, I_sc) [m^4] of the scale annulus.

    As published the paper calls pi(r_o^4 - r_i^4)/4 the polar moment and /2 the bending one,
    swapped with respect to textbook mechanics; the fitted scale moduli of Table 1 go with it.
    """
    m = math.pi * (scales.r_o**4 - scales.r_i**4)
    if reading is ScaleSection.AS_PUBLISHED:
        return m / 4.0, m / 2.0
    return m / 2.0, m / 4.0


def effective_radius(scales: ScaleParams, reading: EffectiveRadius) -> float:
    """Eq. (1): effective friction radius r_eff of a scale end face [m]."""
    r_o, r_i = scales.r_o, scales.r_i
    if reading is EffectiveRadius.AS_PUBLISHED:
        # r_i + j_sc/a_sc in mm, with the printed j_sc = pi (r_o^4 - r_i^4)/4:
        # j_sc/a_sc = (r_o^2 + r_i^2)/4, a length squared, divided by the 1 mm unit.
        return r_i + (r_o**2 + r_i**2) / 4.0 / _PUBLISHED_LENGTH_UNIT
    if reading is EffectiveRadius.SI_LITERAL:
        return r_i + (r_o**2 + r_i**2) / 4.0  # Eq. (1) in metres: the m^2 term is negligible
    if reading is EffectiveRadius.UNIFORM_PRESSURE:
        return 2.0 / 3.0 * (r_o**3 - r_i**3) / (r_o**2 - r_i**2)
    if reading is EffectiveRadius.UNIFORM_WEAR:
        return 0.5 * (r_o + r_i)
    return math.sqrt(0.5 * (r_o**2 + r_i**2))  # radius of gyration of the annulus


def saint_venant_torsion_constant(b: float, t: float) -> float:
    """Torsion constant of a solid b x t rectangle [m^4], b >= t.

    J = b t^3 (1/3 - 0.21 (t/b) (1 - (t/b)^4 / 12)): Young & Budynas, Roark's Formulas for Stress
    and Strain, 7th ed., Table 10.7, solid rectangular section (written with full side lengths).
    """
    b, t = max(b, t), min(b, t)
    r = t / b
    return b * t**3 * (1.0 / 3.0 - 0.21 * r * (1.0 - r**4 / 12.0))


def wire_torsion_constant(spring: SpringParams, reading: WireTorsion) -> float:
    """Torsion constant j_s of the w x h spring wire [m^4]."""
    w, h = spring.w, spring.h
    if reading is WireTorsion.AS_PUBLISHED:
        return w * h * (w**2 + h**2) / 3.0  # polar moment about a corner, as printed
    if reading is WireTorsion.CENTROIDAL:
        return w * h * (w**2 + h**2) / 12.0
    return saint_venant_torsion_constant(w, h)


def axial_rate(j: float, G: float, spring: SpringParams) -> float:
    """Eq. (3): k(j, G) = 4 G j / (n_c pi d_s^3) [N/m]."""
    return 4.0 * G * j / (spring.n_c * math.pi * spring.d_s**3)


def torsion_rate(j: float, G: float, spring: SpringParams) -> float:
    """Eq. (12): k_t(j, G) = 2 G j / (n_c pi d_s) [N m/rad]."""
    return 2.0 * G * j / (spring.n_c * math.pi * spring.d_s)


def bending_rate(inertia: float, E: float, spring: SpringParams) -> float:
    """Eq. (13): k_b(I, E) = 2 E I / (n_c pi d_s) [N m/rad]."""
    return 2.0 * E * inertia / (spring.n_c * math.pi * spring.d_s)


@dataclass(frozen=True)
class Derived:
    """Constants derived from a Design under its options. SI throughout."""

    r_eff: float  # effective friction radius [m], Eq. (1)
    a_sc: float  # scale end-face area [m^2]
    j_s: float  # wire torsion constant [m^4]
    I_s: float  # wire bending moment w h^3/12 [m^4]
    j_sc: float  # scale polar moment [m^4]
    I_sc: float  # scale bending moment [m^4]
    k_s: float  # spring axial rate k(j_s, G_s) [N/m], Eq. (3)
    k_sc: float  # scale chain axial rate k(j_sc, G_sc) [N/m], Eq. (3)
    k_t_s: float  # spring torsion rate k_t(j_s, G_s) [N m/rad], Eq. (12)
    k_b_s: float  # spring bending rate k_b(I_s, E_s) [N m/rad], Eq. (13)
    k_t_sc: float  # scale torsion rate k_t(j_sc, G_sc) [N m/rad]
    k_b_sc: float  # scale bending rate k_b(I_sc, E_sc) [N m/rad]
    k_spring_bending: float  # spring bending stiffness about its axis [N m/rad], Eq. (17)
    lever: float  # K: face force -> generalized scale force (tension 2 r_eff/d_s, bending r_eff)
    k_element: float  # k_e: elastic rate of the scale element (k_sc or k_t_sc)
    k_spring: float  # the spring's rate in the load case's coordinate (k_s or k_spring_bending)
    theta_0: float  # initial bending angle l_s0/r_0 [rad] (0 for a straight module)


def spring_bending_stiffness(
    k_t_s: float, k_b_s: float, k_b_sc: float, reading: SpringBendingRate
) -> float:
    """Eq. (17): bending stiffness of the bare spring about its axis [N m/rad]."""
    if reading is SpringBendingRate.AS_PRINTED:
        return k_t_s + k_b_s + k_b_s  # Eq. (17) as printed, with its repeated term
    if reading is SpringBendingRate.DEDUPLICATED:
        return k_t_s + k_b_s
    if reading is SpringBendingRate.SERIES:
        return 1.0 / (1.0 / k_t_s + 1.0 / k_b_s)  # Eqs. (12)-(13): u = u_t + u_b, compliances add
    return k_t_s + k_b_s + k_b_s + k_b_sc


def derive(design: Design) -> Derived:
    """All derived constants of ``design`` under ``design.options``."""
    sp, sc, opt = design.spring, design.scales, design.options
    r_eff = effective_radius(sc, opt.r_eff)
    j_s = wire_torsion_constant(sp, opt.wire_torsion)
    I_s = sp.w * sp.h**3 / 12.0  # Eq. (13) text: I_s = w h^3/12
    j_sc, I_sc = scale_section_moments(sc, opt.scale_section)
    k_s = axial_rate(j_s, sp.G_s, sp)  # Eq. (3)
    k_sc = axial_rate(j_sc, sc.G_sc, sp)  # Eq. (3)
    k_t_s = torsion_rate(j_s, sp.G_s, sp)  # Eq. (12)
    k_b_s = bending_rate(I_s, sp.E_s, sp)  # Eq. (13)
    k_t_sc = torsion_rate(j_sc, sc.G_sc, sp)
    k_b_sc = bending_rate(I_sc, sc.E_sc, sp)
    k_bend = spring_bending_stiffness(k_t_s, k_b_s, k_b_sc, opt.spring_bending_rate)
    if design.load.kind == "tension":
        lever, k_element, k_spring, theta_0 = 2.0 * r_eff / sp.d_s, k_sc, k_s, 0.0  # Eq. (8)
    else:
        lever, k_element, k_spring = r_eff, k_t_sc, k_bend  # Eq. (16): tau_sc = f_j r_eff
        theta_0 = initial_bend(sp.l_s0, design.module.r_0)
    return Derived(
        r_eff=r_eff, a_sc=annulus_area(sc.r_o, sc.r_i), j_s=j_s, I_s=I_s, j_sc=j_sc, I_sc=I_sc,
        k_s=k_s, k_sc=k_sc, k_t_s=k_t_s, k_b_s=k_b_s, k_t_sc=k_t_sc, k_b_sc=k_b_sc,
        k_spring_bending=k_bend, lever=lever, k_element=k_element, k_spring=k_spring,
        theta_0=theta_0,
    )
