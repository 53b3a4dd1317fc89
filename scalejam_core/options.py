"""Named readings of the paper's ambiguous equations.

Every ambiguity listed in the project's reading of the paper (``shared/MODEL.md`` sections 3-7,
restated in ``docs/model.md``) is one enum here. The first member of each enum is the default
reading; ``ModelOptions()`` is the "as published" reading and :data:`PHYSICS_CORRECTED` the
textbook-mechanics reading of MODEL.md section 9.

The enums are ``str`` enums so that a CLI or a JSON file can name them by value.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import Enum
from typing import Literal

__all__ = [
    "OPTION_HELP",
    "PHYSICS_CORRECTED",
    "READINGS",
    "READING_HELP",
    "VALUE_HELP",
    "CoulombBase",
    "EffectiveRadius",
    "ForceArm",
    "Kinematics",
    "ModelOptions",
    "ModuleDamping",
    "PressureCoupling",
    "Reading",
    "ReturnLimit",
    "ScaleLaw",
    "ScaleSection",
    "SlipSpeed",
    "SpringBendingRate",
    "StribeckVelocityUnit",
    "WireTorsion",
    "options_for_reading",
]


class EffectiveRadius(str, Enum):
    """Eq. (1): effective friction radius r_eff of a scale's end face."""

    AS_PUBLISHED = "as-published"  # r_i + j_sc/a_sc with lengths in mm (2.341 mm for Table 1)
    SI_LITERAL = "si-literal"  # the same expression in metres: r_i + j_sc/a_sc (0.80 mm)
    UNIFORM_PRESSURE = "uniform-pressure"  # 2/3 (r_o^3 - r_i^3)/(r_o^2 - r_i^2)
    UNIFORM_WEAR = "uniform-wear"  # (r_o + r_i)/2
    GYRATION = "gyration"  # sqrt(j_polar / a_sc) = sqrt((r_o^2 + r_i^2)/2)


class WireTorsion(str, Enum):
    """Torsion constant j_s of the rectangular spring wire (w x h)."""

    AS_PUBLISHED = "as-published"  # w h (w^2 + h^2)/3: a polar moment about a corner
    CENTROIDAL = "centroidal"  # w h (w^2 + h^2)/12: centroidal polar moment
    SAINT_VENANT = "saint-venant"  # beta b t^3: the textbook torsion constant


class ScaleSection(str, Enum):
    """Annulus moments of a scale: j_sc (polar) and I_sc (bending)."""

    AS_PUBLISHED = "as-published"  # j_sc = pi(r_o^4-r_i^4)/4, I_sc = pi(...)/2 (fitted moduli)
    CORRECTED = "corrected"  # j_sc = pi(...)/2, I_sc = pi(...)/4


class SpringBendingRate(str, Enum):
    """Eq. (17): bending rate of the bare spring about its axis [N m/rad]."""

    AS_PRINTED = "as-printed"  # k_t(j_s,G_s) + k_b(I_s,E_s) + k_b(I_s,E_s): one term repeated
    DEDUPLICATED = "deduplicated"  # k_t + k_b
    SERIES = "series"  # 1/(1/k_t + 1/k_b): coil torsion and bending compliances add
    WITH_SCALE_BENDING = "with-scale-bending"  # as printed, plus the scales' k_b(I_sc, E_sc)


class CoulombBase(str, Enum):
    """The base Coulomb force f_Cb of the backlash correction (tension)."""

    DOUBLED = "doubled"  # 2 r_eff f_t mu_c / d_s, consistent with f_s and with tau_Cb
    AS_PRINTED = "as-printed"  # r_eff f_t mu_c / d_s


class SlipSpeed(str, Enum):
    """Eq. (1)/(10): the slip speed fed to the Stribeck curve."""

    SPRING = "spring"  # tension 2 r_eff dl/dt / (n_c d_s); bending r_eff dtheta/dt
    PER_CONTACT = "per-contact"  # the same divided by the scales per turn, 2 pi / phi_sc


class StribeckVelocityUnit(str, Enum):
    """The unit in which Table 1's v_0 is read."""

    M_PER_S = "m/s"
    MM_PER_S = "mm/s"


class ReturnLimit(str, Enum):
    """The flank force below which a ridden-up scale slides back toward its seat."""

    BACKLASH = "backlash"  # kinetic ride-up limit minus 2 f_Cb: the paper's correction
    CONE = "cone"  # K f_j(-|C|): Eq. (4) with the sign of the motion reversed


class ScaleLaw(str, Enum):
    """How the scale element is integrated."""

    SEATED = "seated"  # Jenkins element with a seat: teeth cannot pass below it; loops close
    LITERAL = "literal"  # Eqs. (4), (5), (8) as printed: no seat; a residual force remains


class Kinematics(str, Enum):
    """Eq. (10): how the tip displacement x_e maps to the bending angle theta."""

    PAPER = "paper"  # dtheta/dx_e = 1/(r sin theta), r = l_s0/theta, integrated exactly
    ARC_TIP = "arc-tip"  # x_e is the transverse tip offset of the arc, l_s0 (1 - cos theta)/theta
    LEVER = "lever"  # x_e = r_e dtheta
    ARC_TIP_PATH = "arc-tip-path"  # x_e is the length of the path the arc's tip travels


class ForceArm(str, Enum):
    """Eq. (18): the arm that turns the bending torque into the tip force, f_e = tau_e / arm."""

    WORK_CONJUGATE = "work-conjugate"  # dx_e/dtheta: f_e dx_e = tau_e dtheta
    R = "r"  # r = l_s0/theta, as printed in Eq. (18)
    R_E = "r_e"  # the external force radius r_e of Eq. (11)


class ModuleDamping(str, Enum):
    """Eq. (20): the sign of the STIFF-FLOP module's viscous term sigma_B."""

    DISSIPATIVE = "dissipative"  # |sigma_B|: the module dissipates
    AS_PRINTED = "as-printed"  # sigma_B as given (-2e-2 makes the module generate energy)


class PressureCoupling(str, Enum):
    """Section 7 (extension, not in the paper): how chamber pressure raises the scales' load."""

    ADDITIVE = "additive"  # f_t,eff = f_t + c_int p_hat, for any wire tension
    JAMMED_ONLY = "jammed-only"  # as additive, but only while the wire is tensioned (f_t > 0)


# What each option means, in words, with the equation it reads (for help texts and hints).
OPTION_HELP: dict[str, str] = {
    "r_eff": "effective friction radius of a scale's end face (Eq. 1)",
    "wire_torsion": "torsion constant j_s of the flat spring wire (Eq. 3)",
    "scale_section": "annulus moments j_sc, I_sc of a scale (Eqs. 3, 12-13)",
    "spring_bending_rate": "bending rate of the bare spring about its axis (Eq. 17)",
    "coulomb_base": "base Coulomb force f_Cb of the backlash correction (Eqs. 5, 8)",
    "slip_speed": "slip speed fed to the Stribeck curve (Eqs. 1, 10)",
    "stribeck_velocity_unit": "unit in which Table 1's v_0 = 1e-4 is read (Eq. 6)",
    "return_limit": "flank force below which a ridden-up scale slides back (Eqs. 4-5)",
    "scale_law": "how the scale element is integrated (Eqs. 4, 5, 8)",
    "kinematics": "how the tip displacement maps to the bending angle (Eq. 10)",
    "force_arm": "arm that turns the bending torque into the tip force (Eq. 18)",
    "module_damping": "sign of the STIFF-FLOP module's viscous term (Eq. 20)",
    "pressure_coupling": "how chamber pressure raises the scales' load (illustrative extension)",
}

VALUE_HELP: dict[Enum, str] = {
    EffectiveRadius.AS_PUBLISHED: "r_i + j_sc/a_sc with lengths in mm (2.341 mm)",
    EffectiveRadius.SI_LITERAL: "r_i + j_sc/a_sc in metres (0.80 mm)",
    EffectiveRadius.UNIFORM_PRESSURE: "2/3 (r_o^3 - r_i^3)/(r_o^2 - r_i^2), textbook (1.70 mm)",
    EffectiveRadius.UNIFORM_WEAR: "(r_o + r_i)/2 (1.575 mm)",
    EffectiveRadius.GYRATION: "radius of gyration of the annulus (1.755 mm)",
    WireTorsion.AS_PUBLISHED: "w h (w^2 + h^2)/3, a polar moment about a corner",
    WireTorsion.CENTROIDAL: "w h (w^2 + h^2)/12, the centroidal polar moment",
    WireTorsion.SAINT_VENANT: "beta b t^3, the textbook torsion constant (Roark)",
    ScaleSection.AS_PUBLISHED: "j_sc = pi(r_o^4 - r_i^4)/4 (the fitted moduli go with it)",
    ScaleSection.CORRECTED: "j_sc = pi(r_o^4 - r_i^4)/2, I_sc = /4 (textbook)",
    SpringBendingRate.AS_PRINTED: "k_t + k_b + k_b, one term repeated as printed",
    SpringBendingRate.DEDUPLICATED: "k_t + k_b",
    SpringBendingRate.SERIES: "1/(1/k_t + 1/k_b): torsion and bending compliances add",
    SpringBendingRate.WITH_SCALE_BENDING: "as printed, plus the scales' k_b(I_sc, E_sc)",
    CoulombBase.DOUBLED: "2 r_eff f_t mu_c / d_s, consistent with f_s",
    CoulombBase.AS_PRINTED: "r_eff f_t mu_c / d_s, as printed",
    SlipSpeed.SPRING: "the spring's rate through Eq. 1 / Eq. 10",
    SlipSpeed.PER_CONTACT: "divided by the scales per turn",
    StribeckVelocityUnit.M_PER_S: "m/s",
    StribeckVelocityUnit.MM_PER_S: "mm/s",
    ReturnLimit.BACKLASH: "ride-up limit minus 2 f_Cb, the paper's correction",
    ReturnLimit.CONE: "K f_j(-|C|): Eq. 4 with the motion reversed",
    ScaleLaw.SEATED: "a Jenkins element with a seat: loops close",
    ScaleLaw.LITERAL: "Eqs. 4, 5, 8 as printed: no seat, a residual force (demonstration)",
    Kinematics.PAPER: "dtheta/dx_e = 1/(r sin theta), integrated exactly",
    Kinematics.ARC_TIP: "x_e is the arc tip's sideways offset",
    Kinematics.LEVER: "x_e = r_e dtheta",
    Kinematics.ARC_TIP_PATH: "x_e is the length of the path the arc's tip travels",
    ForceArm.WORK_CONJUGATE: "dx_e/dtheta: tip work equals stored + dissipated energy",
    ForceArm.R: "r = l_s0/theta, Eq. 18 as printed",
    ForceArm.R_E: "the external force radius r_e of Eq. 11",
    ModuleDamping.DISSIPATIVE: "|sigma_B|: the module dissipates",
    ModuleDamping.AS_PRINTED: "sigma_B as printed (negative: the module generates energy)",
    PressureCoupling.ADDITIVE: "f_t,eff = f_t + c_int p_hat at any wire tension",
    PressureCoupling.JAMMED_ONLY: "as additive, only while the wire is tensioned",
}

Reading = Literal["as-published", "physics-corrected"]
READINGS: tuple[Reading, ...] = ("as-published", "physics-corrected")


@dataclass(frozen=True)
class ModelOptions:
    """One choice per ambiguous equation. The defaults are the "as published" reading."""

    r_eff: EffectiveRadius = EffectiveRadius.AS_PUBLISHED
    wire_torsion: WireTorsion = WireTorsion.AS_PUBLISHED
    scale_section: ScaleSection = ScaleSection.AS_PUBLISHED
    spring_bending_rate: SpringBendingRate = SpringBendingRate.AS_PRINTED
    coulomb_base: CoulombBase = CoulombBase.DOUBLED
    slip_speed: SlipSpeed = SlipSpeed.SPRING
    stribeck_velocity_unit: StribeckVelocityUnit = StribeckVelocityUnit.M_PER_S
    return_limit: ReturnLimit = ReturnLimit.BACKLASH
    scale_law: ScaleLaw = ScaleLaw.SEATED
    kinematics: Kinematics = Kinematics.PAPER
    force_arm: ForceArm = ForceArm.WORK_CONJUGATE
    module_damping: ModuleDamping = ModuleDamping.DISSIPATIVE
    pressure_coupling: PressureCoupling = PressureCoupling.ADDITIVE

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            enum_type: type[Enum] = type(ModelOptions.__dataclass_fields__[f.name].default)
            if isinstance(value, enum_type):
                continue
            try:  # accept the enum's value, e.g. "saint-venant"
                object.__setattr__(self, f.name, enum_type(value))
            except ValueError:
                allowed = ", ".join(m.value for m in enum_type)
                raise ValueError(
                    f"option {f.name} = {value!r} is not one of: {allowed}"
                ) from None

    @classmethod
    def names(cls) -> dict[str, type[Enum]]:
        """Each option's name and its enum type."""
        return {f.name: type(f.default) for f in dataclasses.fields(cls)}

    @classmethod
    def parse(cls, base: ModelOptions | None = None, /, **values: str) -> ModelOptions:
        """Options from their names and value strings (``return_limit="cone"``), over ``base``.

        The one place option text becomes enums: the CLI's ``--option``, the URL query, the
        parameter file and the explorer's dropdowns all come through here. An unknown name or
        value raises ``ValueError`` listing what is allowed.
        """
        names = cls.names()
        parsed: dict[str, Enum] = {}
        for name, text in values.items():
            if name not in names:
                raise ValueError(f"unknown option {name!r}; known: {', '.join(names)}")
            enum_type = names[name]
            if isinstance(text, enum_type):
                parsed[name] = text
                continue
            try:
                parsed[name] = enum_type(text)
            except ValueError:
                allowed = ", ".join(m.value for m in enum_type)
                raise ValueError(f"option {name} = {text!r} is not one of: {allowed}") from None
        return dataclasses.replace(base if base is not None else cls(),
                                   **parsed)  # type: ignore[arg-type]  # each is its own enum

    def as_strings(self) -> dict[str, str]:
        """Every option as name -> value string (what :meth:`parse` reads back)."""
        return {name: getattr(self, name).value for name in self.names()}


PHYSICS_CORRECTED = ModelOptions(
    r_eff=EffectiveRadius.UNIFORM_PRESSURE,
    wire_torsion=WireTorsion.SAINT_VENANT,
    scale_section=ScaleSection.CORRECTED,
    spring_bending_rate=SpringBendingRate.SERIES,
)


READING_HELP: dict[str, str] = {
    "as-published": "the paper's equations as printed, with MODEL.md's reading of each typo "
                    "(Table 1's fitted scale moduli go with these constants)",
    "physics-corrected": "textbook section constants: uniform-pressure friction radius, "
                         "Saint-Venant wire torsion, corrected annulus moments, series coil "
                         "compliance (MODEL.md section 9)",
}


def options_for_reading(reading: Reading) -> ModelOptions:
    """The options of a named reading (MODEL.md section 9)."""
    if reading == "as-published":
        return ModelOptions()
    if reading == "physics-corrected":
        return PHYSICS_CORRECTED
    raise ValueError(f"reading = {reading!r} is not one of: {', '.join(READINGS)}")
