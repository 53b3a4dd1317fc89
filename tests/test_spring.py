"""Pinned derived constants for Table 1, with their hand calculations beside them."""

from __future__ import annotations

import math

import pytest

from scalejam_core import derive, get_preset
from scalejam_core.options import EffectiveRadius, WireTorsion
from scalejam_core.spring import (
    axial_rate,
    effective_radius,
    saint_venant_torsion_constant,
    wire_torsion_constant,
)

MM = 1e-3


@pytest.fixture
def tension():
    return get_preset("tension").design


@pytest.fixture
def bending():
    return get_preset("bending-straight").design


def test_effective_radius_readings(tension):
    sc = tension.scales
    # Eq. (1) in mm: 0.8 + (2.35^2 + 0.8^2)/4 = 0.8 + 1.540625 = 2.340625 mm (MODEL.md: 2.341 mm)
    assert effective_radius(sc, EffectiveRadius.AS_PUBLISHED) == pytest.approx(2.340625 * MM, rel=1e-12)
    # In metres: 0.8e-3 + (2.35e-3^2 + 0.8e-3^2)/4 = 0.80154 mm (MODEL.md: 0.80 mm)
    assert effective_radius(sc, EffectiveRadius.SI_LITERAL) == pytest.approx(0.801540625 * MM, rel=1e-9)
    # 2/3 (2.35^3 - 0.8^3)/(2.35^2 - 0.8^2) = 2/3 * 12.465875/4.8825 = 1.702116 mm (MODEL.md: 1.70 mm)
    assert effective_radius(sc, EffectiveRadius.UNIFORM_PRESSURE) == pytest.approx(1.702116 * MM, rel=1e-6)
    assert effective_radius(sc, EffectiveRadius.UNIFORM_WEAR) == pytest.approx(1.575 * MM, rel=1e-12)
    # sqrt((2.35^2 + 0.8^2)/2) = sqrt(3.08125) = 1.75535 mm
    assert effective_radius(sc, EffectiveRadius.GYRATION) == pytest.approx(1.755349 * MM, rel=1e-6)


def test_section_constants_table1(tension):
    d = derive(tension)
    # j_s = w h (w^2 + h^2)/3 = 1.2 * 0.2 * 1.48 / 3 = 0.1184 mm^4
    assert d.j_s == pytest.approx(0.1184e-12, rel=1e-12)
    # I_s = w h^3 / 12 = 1.2 * 0.008 / 12 = 8e-4 mm^4
    assert d.I_s == pytest.approx(8e-16, rel=1e-12)
    # j_sc = pi (2.35^4 - 0.8^4)/4 = pi * 30.08840625 / 4 = 23.6307 mm^4 (as published)
    assert d.j_sc == pytest.approx(math.pi * 30.08840625 / 4 * 1e-12, rel=1e-12)
    assert d.I_sc == pytest.approx(2 * d.j_sc, rel=1e-12)


def test_spring_rate_as_published(tension):
    d = derive(tension)
    # k_s = 4 G j_s / (n_c pi d_s^3) = 4 * 23.8e9 * 0.1184e-12 / (3 pi 0.0382^3) = 21.455 N/m
    # (MODEL.md section 11: "the as-published j_s gives about 21.5 N/m")
    assert d.k_s == pytest.approx(21.45495, rel=1e-5)
    # k_sc = 4 * 1.33e9 * 23.6307e-12 / (3 pi 0.0382^3) = 239.298 N/m
    assert d.k_sc == pytest.approx(239.2982, rel=1e-6)
    # K = 2 r_eff / d_s = 2 * 2.340625 / 38.2 = 0.122546
    assert d.lever == pytest.approx(2 * 2.340625 / 38.2, rel=1e-12)


def test_bending_rates_table1(bending):
    d = derive(bending)
    # k_t(j_s, G_s) = 2 * 23.8e9 * 0.1184e-12 / (5 pi 0.0382) = 5.63584e-3 / 0.600044
    #                = 9.39237e-3 N m/rad
    assert d.k_t_s == pytest.approx(9.39237e-3, rel=1e-5)
    # k_b(I_s, E_s) = 2 * 60.7e9 * 8e-16 / (5 pi 0.0382) = 1.61855e-4 N m/rad
    assert d.k_b_s == pytest.approx(1.61855e-4, rel=1e-5)
    # Eq. (17) as printed: k_t + 2 k_b = 9.71608e-3 N m/rad
    assert d.k_spring_bending == pytest.approx(d.k_t_s + 2 * d.k_b_s, rel=1e-15)
    assert d.k_spring_bending == pytest.approx(9.716084e-3, rel=1e-5)
    # scale element: k_t(j_sc, 0.15 * 1.33e9) = 2 * 1.995e8 * 23.6307e-12 / 0.600044
    #                = 1.571371e-2 N m/rad
    assert d.k_t_sc == pytest.approx(1.571371e-2, rel=1e-6)
    assert d.lever == pytest.approx(2.340625 * MM, rel=1e-12)
    # theta_0 = l_s0 / r_0 = 35 / 1000
    assert d.theta_0 == pytest.approx(0.035, rel=1e-12)


def wahl_rectangular_rate(G: float, b: float, t: float, D: float, n: float) -> float:
    """Roark / Wahl rectangular-wire helical spring: delta = 2.45 P D^3 n / (G t^3 (b - 0.56 t)).

    Young & Budynas, Roark's Formulas for Stress and Strain, 7th ed., Table 13.4 (written there
    with the mean radius R: delta = 19.6 P R^3 n / (G t^3 (b - 0.56 t))); A. M. Wahl, Mechanical
    Springs, 2nd ed., 1963. Valid for b > t and a small pitch angle.
    """
    return G * t**3 * (b - 0.56 * t) / (2.45 * D**3 * n)


def test_saint_venant_rate_matches_textbook_rectangular_wire(tension):
    sp = tension.spring
    j = wire_torsion_constant(sp, WireTorsion.SAINT_VENANT)
    k_sv = axial_rate(j, sp.G_s, sp)
    k_wahl = wahl_rectangular_rate(sp.G_s, sp.w, sp.h, sp.d_s, sp.n_c)
    assert k_sv == pytest.approx(k_wahl, rel=0.05)
    # MODEL.md section 11: "about 0.52 N/m"; about 40x softer than the as-published 21.5 N/m
    assert k_sv == pytest.approx(0.52, abs=0.01)
    assert derive(tension).k_s / k_sv == pytest.approx(41.3, rel=0.02)


def test_saint_venant_constant_limits():
    # a very thin strip: J -> b t^3 / 3
    assert saint_venant_torsion_constant(1.0, 1e-4) == pytest.approx(1e-12 / 3, rel=1e-3)
    # a square: Roark gives 0.1406 a^4 (side a); the series form gives 0.1408
    assert saint_venant_torsion_constant(1.0, 1.0) == pytest.approx(0.1406, rel=0.005)
    # order of the sides does not matter
    assert saint_venant_torsion_constant(2.0, 0.3) == saint_venant_torsion_constant(0.3, 2.0)


def test_physics_corrected_reading_changes_constants():
    a = derive(get_preset("bending-straight", "as-published").design)
    c = derive(get_preset("bending-straight", "physics-corrected").design)
    assert c.j_sc == pytest.approx(2 * a.j_sc)  # corrected polar moment pi(...)/2
    assert c.r_eff == pytest.approx(1.702116 * MM, rel=1e-6)
    assert c.k_spring_bending == pytest.approx(1 / (1 / c.k_t_s + 1 / c.k_b_s))
    assert c.k_spring_bending < a.k_spring_bending
