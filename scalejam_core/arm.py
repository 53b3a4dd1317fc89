"""An arm of STIFF-FLOP modules in series, each jammed or not (MODEL.md section 12, an extension).

Not in the paper, which tests one module. N planar modules from a clamped base, proximal first,
each section 6's bending case with its own design (default: the bending preset), wire tension,
initial radius and length, loaded by a lateral tip force under tip displacement control
(Eq. 19). :func:`run_arm` returns the tip's force-displacement cycle, section 8's metrics on the
tip loop and, per module, its angle history, whether it slipped, and its friction and damping
energy; :func:`compare_patterns` compares jamming patterns (none, proximal, distal, all, any
subset) at one tension, with ratios against "none". The per-step problem and its solution are
in :mod:`scalejam_core._arm_kernel`; the reading, its options and the drift of the default
Jacobian are in docs/model.md, "An arm of modules".

A run that curls the arm past the load line (some J_i <= 0) or turns a module to |theta| >= pi/2
stops and raises :class:`ArmRunError` (a ``ValueError``) naming the module, the step, the time
and the tip displacement at which it happened; no partial result is returned.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from types import MappingProxyType

import numpy as np

from ._engine import compiled_arm as AK  # the compiled code, through the one engine
from ._special import sine_integral
from .loadcases import AUTO_TOLERANCE
from .options import (
    ForceArm,
    Kinematics,
    ModelOptions,
    ModuleDamping,
    ReturnLimit,
    ScaleLaw,
    SlipSpeed,
    StribeckVelocityUnit,
)
from .parameters import Design, initial_bend
from .presets import get_preset
from .protocols import (
    MAX_SAMPLES,
    PROTOCOL_QUANTITIES,
    Protocol,
    SinusoidProtocol,
    check_sample_budget,
)
from .results import Metrics, Ratios, Resolution
from .spring import derive

__all__ = ["ARM_OVERRIDES", "MAX_MODULES", "PATTERN_NAMES", "Arm", "ArmJacobian",
           "ArmKinematics", "ArmModule", "ArmModuleResult", "ArmResult", "ArmRunError",
           "PatternComparison", "compare_patterns", "default_protocol", "pattern_modules",
           "run_arm", "run_arm_auto"]

MAX_MODULES = 8
# Table 1's bending entries a module may override (SI, by their flat names); its length,
# initial radius and wire tension are fields of ArmModule.
ARM_OVERRIDES: tuple[str, ...] = (
    "E_s", "G_s", "w", "h", "d_s", "n_c", "E_sc", "G_sc", "r_o", "r_i", "phi_sc", "alpha",
    "mu_s", "mu_c", "v_0", "sigma_s", "k_B", "sigma_B",
)
PATTERN_NAMES: tuple[str, ...] = ("none", "proximal", "distal", "all")
# The bending row's spring length: the default stroke keeps the paper's ratio 2a/l = 0.428.
_REFERENCE_LENGTH = 0.035  # [m]
_REFERENCE_AMPLITUDE = 0.0075  # [m]
_BASE_PRESET = "bending-straight"  # the bending preset whose design every module starts from


class ArmJacobian(str, Enum):
    """How the generalised torques tau_i = J_i F are taken (MODEL.md section 12)."""

    CONFIGURATION = "configuration"  # J of the current configuration (predicted each step)
    LEVER = "lever"  # J frozen at theta_0: the small-deflection analytic check


class ArmKinematics(str, Enum):
    """Which configuration J_i = dx_tip/dtheta_i is taken from."""

    CHORD = "chord"  # module i's chord and everything distal turn about its base
    OWN_ARC = "own-arc"  # the exact constant-curvature gradient (integrable)


def _number(where: str, v: object, lo: float, hi: float, *, lo_open: bool = False,
            allow_inf: bool = False, unit: str = "") -> float:
    """``v`` as a float in [lo, hi] ((lo, hi] with ``lo_open``), or ValueError naming ``where``."""
    left = "(" if lo_open else "["
    right = "]" if allow_inf or math.isfinite(hi) else ")"
    allowed = f"{left}{lo:g}, {hi:g}{right} {unit}".rstrip()
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer,
                                                             np.floating)):
        raise ValueError(f"{where} = {v!r} is not a number; valid range {allowed}")
    f = float(v)
    if math.isnan(f) or (math.isinf(f) and not (allow_inf and f > 0)):
        raise ValueError(f"{where} = {f} is not finite; valid range {allowed}")
    if f < lo or f > hi or (lo_open and f == lo):
        raise ValueError(f"{where} = {f:g} {unit} is out of range; valid range {allowed}"
                         .replace("  ", " "))
    return f


@dataclass(frozen=True)
class ArmModule:
    """One module of an arm: wire tension f_t [N] (0 = unjammed), initial bend radius r_0 [m]
    (inf: straight), length l [m], and overrides of Table 1's bending entries (SI, by name,
    one of :data:`ARM_OVERRIDES`). The defaults are the straight bending preset's."""

    f_t: float = 1.5
    r_0: float = 1.0
    length: float = _REFERENCE_LENGTH
    overrides: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "f_t", _number("f_t", self.f_t, 0.0, 1000.0, unit="N"))
        object.__setattr__(self, "r_0", _number("r_0", self.r_0, 0.0, math.inf, lo_open=True,
                                                allow_inf=True, unit="m"))
        object.__setattr__(self, "length", _number("length", self.length, 0.0, 1.0,
                                                   lo_open=True, unit="m"))
        theta_0 = initial_bend(self.length, self.r_0)
        if abs(theta_0) >= 0.5 * math.pi:
            raise ValueError(
                f"r_0 = {self.r_0:g} m gives theta_0 = length/r_0 = {theta_0:.4g} rad; an arm "
                f"module needs |theta_0| < pi/2, so r_0 must exceed "
                f"{self.length / (0.5 * math.pi):.4g} m"
            )
        if not isinstance(self.overrides, Mapping):
            raise ValueError(f"overrides = {self.overrides!r} must be a mapping of names to "
                             f"values; names: {', '.join(ARM_OVERRIDES)}")
        for name in self.overrides:
            if name not in ARM_OVERRIDES:
                raise ValueError(f"unknown module parameter {name!r}; known: "
                                 f"{', '.join(ARM_OVERRIDES)} (length, r_0 and f_t are "
                                 "fields of the module)")
        object.__setattr__(self, "overrides", MappingProxyType(dict(self.overrides)))

    def __hash__(self) -> int:
        return hash((self.f_t, self.r_0, self.length, tuple(sorted(self.overrides.items()))))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ArmModule):
            return NotImplemented
        return (self.f_t, self.r_0, self.length, dict(self.overrides)) == (
            other.f_t, other.r_0, other.length, dict(other.overrides))


def _rho(row: np.ndarray) -> float:
    """rho_i = a_i / c_i of MODEL.md section 12, from module i's kernel row (:func:`_row`):
    a_i = K f_j'(mu_s) v_scale max|dC/dv|.

    f_j(C) = f_t (cos a + C sin a)/(sin a - C cos a) has f_j' = f_t / (sin a - C cos a)^2;
    dC/dv = sigma_s - h(v) with h = 2 (mu_s - mu_c) (v/v_0^2) exp(-(v/v_0)^2) in [0, h_max],
    h_max = sqrt(2) exp(-1/2) (mu_s - mu_c) / v_0 at v = v_0/sqrt(2) (v_0 in m/s).
    """
    r = row.tolist()
    den = r[AK.A_SIN_A] - r[AK.A_MU_S] * r[AK.A_COS_A]
    if den <= 0.0:
        return 0.0  # self-locking: the element never slips, the friction law never acts
    h_max = math.sqrt(2.0) * math.exp(-0.5) * (r[AK.A_MU_S] - r[AK.A_MU_C]) / r[AK.A_V0]
    dc_max = max(abs(r[AK.A_SIGMA_S]), abs(r[AK.A_SIGMA_S] - h_max))
    a_i = r[AK.A_LEVER] * r[AK.A_F_T] / den**2 * r[AK.A_V_SCALE] * dc_max
    return math.inf if r[AK.A_C] == 0.0 else a_i / r[AK.A_C]


@dataclass(frozen=True)
class Arm:
    """N modules in series, proximal first, with the options they share.

    ``options`` are the single module's readings (sections 3-6); the arm uses Eq. (10)'s
    module coordinate with the work-conjugate arm, so ``kinematics`` and ``force_arm`` there
    must keep their defaults. ``jacobian`` and ``kinematics`` are the arm's own (section 12).
    Refusals are ``ValueError`` naming the parameter, its value and the allowed range.
    """

    modules: tuple[ArmModule, ...]
    options: ModelOptions = field(default_factory=ModelOptions)
    jacobian: ArmJacobian = ArmJacobian.CONFIGURATION
    kinematics: ArmKinematics = ArmKinematics.CHORD

    def __post_init__(self) -> None:
        mods = tuple(self.modules) if isinstance(self.modules, Iterable) else None
        if mods is None or not 1 <= len(mods) <= MAX_MODULES:
            n = len(mods) if mods is not None else self.modules
            raise ValueError(f"modules: {n} modules; an arm has 1 to {MAX_MODULES}")
        for i, m in enumerate(mods):
            if not isinstance(m, ArmModule):
                raise ValueError(f"modules[{i}] is a {type(m).__name__}, not an ArmModule")
        object.__setattr__(self, "modules", mods)
        if not isinstance(self.options, ModelOptions):
            raise ValueError(f"options is a {type(self.options).__name__}, not ModelOptions")
        for name, enum in (("jacobian", ArmJacobian), ("kinematics", ArmKinematics)):
            value = getattr(self, name)
            try:
                object.__setattr__(self, name, enum(value))
            except ValueError:
                raise ValueError(f"{name} = {value!r} is not one of: "
                                 f"{', '.join(e.value for e in enum)}") from None
        opt = self.options
        if opt.scale_law is ScaleLaw.LITERAL:
            raise ValueError("option scale_law = 'literal' leaves a residual torque in every "
                             "module; an arm allows only: seated")
        if opt.kinematics is not Kinematics.PAPER or opt.force_arm is not ForceArm.WORK_CONJUGATE:
            raise ValueError(
                f"options kinematics = {opt.kinematics.value!r}, force_arm = "
                f"{opt.force_arm.value!r}: an arm module uses Eq. (10)'s coordinate with the "
                "work-conjugate arm (allowed: kinematics=paper, force_arm=work-conjugate); "
                "the tip's kinematics are the arm's own 'kinematics' (chord, own-arc)")
        for i in range(len(mods)):
            self._check_module(i)

    def _check_module(self, i: int) -> None:
        design = self.design(i)
        sigma_b = design.module.sigma_B
        if self.options.module_damping is ModuleDamping.AS_PRINTED and sigma_b < 0.0:
            raise ValueError(
                f"modules[{i}].sigma_B = {sigma_b:g} N m s/rad with module_damping = "
                "'as-printed' gives c < 0 (the module generates energy); an arm needs "
                "c = sigma_B >= 0, or module_damping = 'dissipative'")
        if len(self.modules) < 2:
            return
        c = abs(sigma_b)
        if c == 0.0:
            raise ValueError(
                f"modules[{i}].sigma_B = 0 N m s/rad: an arm of {len(self.modules)} modules "
                "needs module damping (without it the answer depends on the step count); "
                "valid |sigma_B| in (0, 10] N m s/rad")
        f_t = self.modules[i].f_t
        if f_t > 0.0:
            rho = _rho(_row(self.modules[i], self.options))
            if rho >= 1.0:
                raise ValueError(
                    f"modules[{i}]: rho = a/c = {rho:.4g} >= 1 (friction weakening with rate "
                    f"outpaces the damping c = {c:g} N m s/rad at f_t = {f_t:g} N): the lagged "
                    "friction step is not well posed; valid rho in [0, 1): raise sigma_B or "
                    "v_0, or lower f_t or mu_s - mu_c")

    @classmethod
    def stack(cls, n: int, *, jam: Iterable[int] | str = "all", tension: float = 1.5,
              r_0: float = 1.0, length: float = _REFERENCE_LENGTH,
              options: ModelOptions | None = None, **kw: object) -> Arm:
        """``n`` identical modules, those of the pattern ``jam`` at ``tension`` [N], the rest 0."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not (
                1 <= n <= MAX_MODULES):
            raise ValueError(f"modules = {n!r}; an arm has 1 to {MAX_MODULES} (a whole number)")
        jammed = pattern_modules(jam, int(n))
        mods = tuple(ArmModule(f_t=tension if i + 1 in jammed else 0.0, r_0=r_0, length=length)
                     for i in range(n))
        return cls(mods, options if options is not None else ModelOptions(), **kw)  # type: ignore[arg-type]

    def with_pattern(self, jam: Iterable[int] | str, tension: float) -> Arm:
        """The same arm with the modules of ``jam`` at ``tension`` [N] and the rest at 0 N."""
        _number("tension", tension, 0.0, 1000.0, unit="N")
        jammed = pattern_modules(jam, len(self.modules))
        mods = tuple(dataclasses.replace(m, f_t=tension if i + 1 in jammed else 0.0)
                     for i, m in enumerate(self.modules))
        return dataclasses.replace(self, modules=mods)

    def design(self, i: int) -> Design:
        """Module i's Design: the bending preset with its length, r_0, f_t and overrides."""
        try:
            return _design(self.modules[i], self.options)
        except ValueError as e:
            raise ValueError(f"modules[{i}]: {e}") from None

    @property
    def total_length(self) -> float:
        return float(sum(m.length for m in self.modules))

    @functools.cached_property
    def _coefficients(self) -> np.ndarray:
        """The modules' kernel rows (:func:`_row`), stacked once per arm (an arm is a value)."""
        return np.stack([_row(m, self.options) for m in self.modules])

    @functools.cached_property
    def _tip_stiffness(self) -> float:
        """1 / sum(J_i^2 / k_i) at theta_0 (MODEL.md section 12), once per arm."""
        rows = self._coefficients
        th0 = rows[:, AK.A_THETA0].copy()
        j, work_y, work_e = np.empty(th0.size), np.empty(th0.size), np.empty(th0.size)
        kin = AK.KIN_OWN_ARC if self.kinematics is ArmKinematics.OWN_ARC else AK.KIN_CHORD
        AK.jacobian(th0, rows[:, AK.A_L].copy(), kin, j, work_y, work_e)
        xp = rows[:, AK.A_L] * np.array([AK._sinc(t) for t in th0])
        k = rows[:, AK.A_K_SPRING] + rows[:, AK.A_K_B] * xp**2
        k = k + np.where(rows[:, AK.A_F_T] > 0.0, rows[:, AK.A_K_E], 0.0)
        return float(1.0 / np.sum(j**2 / k))


@functools.lru_cache(maxsize=256)
def _design(m: ArmModule, options: ModelOptions) -> Design:
    base = dataclasses.replace(get_preset(_BASE_PRESET).design, options=options)
    return base.replace(l_s0=m.length, r_0=m.r_0, f_t=m.f_t, **m.overrides)


def _v_scale(design: Design, r_eff: float) -> float:
    """Slip speed per unit dtheta/dt: Eq. (10) v = -r_eff dtheta/dt (or per contact)."""
    if design.options.slip_speed is SlipSpeed.PER_CONTACT:
        return r_eff / (2.0 * math.pi / design.scales.phi_sc)
    return r_eff


def _rows(arm: Arm) -> np.ndarray:
    """The kernel's rows of ``arm``'s modules, (n_mod, N_ACOEF): not to be written to."""
    return arm._coefficients


@functools.lru_cache(maxsize=256)
def _row(m: ArmModule, options: ModelOptions) -> np.ndarray:
    """The kernel's coefficient row of one module (cached: a pattern changes only f_t)."""
    design = _design(m, options)
    d = derive(design)
    fr, sc = design.friction, design.scales
    r = np.zeros(AK.N_ACOEF)
    r[AK.A_L], r[AK.A_THETA0] = m.length, d.theta_0
    r[AK.A_LEVER], r[AK.A_K_E], r[AK.A_K_SPRING] = d.lever, d.k_element, d.k_spring
    r[AK.A_K_B] = design.module.k_B
    r[AK.A_C] = abs(design.module.sigma_B)  # dissipative (as-printed: sigma_B >= 0 here)
    r[AK.A_SIN_A], r[AK.A_COS_A] = math.sin(sc.alpha), math.cos(sc.alpha)
    r[AK.A_MU_S], r[AK.A_MU_C], r[AK.A_SIGMA_S] = fr.mu_s, fr.mu_c, fr.sigma_s
    r[AK.A_V0] = fr.v_0 * (1e-3 if design.options.stribeck_velocity_unit
                           is StribeckVelocityUnit.MM_PER_S else 1.0)
    r[AK.A_V_SCALE] = _v_scale(design, d.r_eff)
    r[AK.A_CB] = d.lever * fr.mu_c  # bending: tau_Cb = r_eff f_t mu_c
    r[AK.A_F_T] = m.f_t
    return _readonly(r)


def default_protocol(arm: Arm, *, steps_per_cycle: int = 2000, cycles: int = 1,
                     period: float = 120.0) -> SinusoidProtocol:
    """Eq. (19) with a = 7.5 mm x sum(l_i) / 35 mm: the paper's stroke ratio 2a/l = 0.428."""
    return SinusoidProtocol(amplitude=_REFERENCE_AMPLITUDE * arm.total_length / _REFERENCE_LENGTH,
                            period=period, cycles=cycles, steps_per_cycle=steps_per_cycle)


def pattern_modules(jam: Iterable[int] | str, n: int) -> frozenset[int]:
    """The module numbers (1 = proximal) a pattern jams: a name, "1,3", or numbers."""
    if isinstance(jam, str):
        text = jam.strip().lower()
        named = {"none": (), "proximal": (1,), "distal": (n,), "all": tuple(range(1, n + 1))}
        if text in named:
            return frozenset(named[text])
        try:
            nums = [int(p) for p in text.replace("+", ",").split(",") if p.strip()]
        except ValueError:
            raise ValueError(f"jam = {jam!r} is not one of {', '.join(PATTERN_NAMES)} nor a "
                             f"list of module numbers 1 to {n} (such as 1,3)") from None
    else:
        nums = list(jam)
    for k in nums:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= n:
            raise ValueError(f"jam: module {k!r} is not a module number of this arm; valid "
                             f"1 to {n} (1 = proximal)")
    return frozenset(int(k) for k in nums)


def _pattern_name(jammed: frozenset[int], n: int) -> str:
    for name in PATTERN_NAMES:
        if pattern_modules(name, n) == jammed:
            return name
    return "+".join(str(k) for k in sorted(jammed))


class ArmRunError(ValueError):
    """The run left section 12's domain at a step: the arm curled past the load line
    (J_i <= 0) or a module turned to |theta| >= pi/2. Nothing from the run is returned."""

    def __init__(self, message: str, step: int, module: int) -> None:
        super().__init__(message)
        self.step = step
        self.module = module


@dataclass(frozen=True, eq=False)
class ArmModuleResult:
    """One module over the run (index 0 = proximal). Angles in rad, torques N m, energies J.

    ``friction_energy_J`` is the closed integral of the scale torque over q_i (positive =
    dissipated, with the wire's ride-up storage returned); ``damping_energy_J`` the module
    damping's dissipation, sum c dtheta^2/dt; ``stored_energy_J`` the elastic energy left at
    the end (spring, module and scale element), which the drift of the default Jacobian leaves
    non-zero.
    """

    f_t_N: float
    angle: np.ndarray = field(repr=False)
    scale_torque: np.ndarray = field(repr=False)
    state: np.ndarray = field(repr=False)  # int8 ScaleState codes
    slipped: bool
    self_locking: bool
    friction_energy_J: float
    damping_energy_J: float
    stored_energy_J: float


@dataclass(frozen=True, eq=False)
class ArmResult:
    """The tip's force-displacement cycle, section 8's metrics on it, and each module.

    ``tip_stiffness_N_per_m`` is the small-deflection tip stiffness 1 / sum(J_i^2 / k_i) at
    theta_0, with k_i = k_spring + k_B X'(theta_0)^2 (+ k_e for a jammed module before it
    breaks). ``metrics.wire_tension_N`` is the largest module tension.
    """

    t: np.ndarray = field(repr=False)
    displacement: np.ndarray = field(repr=False)
    force: np.ndarray = field(repr=False)
    metrics: Metrics
    modules: tuple[ArmModuleResult, ...]
    tip_stiffness_N_per_m: float
    resolution: Resolution

    @property
    def end_drift(self) -> float:
        """End force over peak force: with the default Jacobian and N >= 2, the drift of a
        non-integrable J (about 1e-5 per cycle, docs/model.md); else backward Euler's lag."""
        peak = self.metrics.peak_force_N
        return self.metrics.end_force_N / peak if peak != 0.0 else 0.0

    @property
    def jammed(self) -> tuple[int, ...]:
        """The numbers (1 = proximal) of the modules with a tensioned wire."""
        return tuple(i + 1 for i, m in enumerate(self.modules) if m.f_t_N > 0.0)


def _slope(x: np.ndarray, y: np.ndarray) -> float | None:
    """Least-squares slope, None with fewer than 2 distinct x (the kernel's rule)."""
    n = x.size
    if n < 2:
        return None
    sx, sxx = x.sum(), (x * x).sum()
    den = n * sxx - sx * sx
    if not den > 1e-12 * n * sxx:
        return None
    return float((n * (x * y).sum() - sx * y.sum()) / den)


def _metrics(x: np.ndarray, f: np.ndarray, slipping: np.ndarray, turn: int, tension: float,
             locking: bool) -> Metrics:
    """Section 8 on the tip loop, as the single-module kernel computes them."""
    i_peak = int(np.argmax(np.abs(f)))
    start = float(f[0])
    load = slice(0, turn + 1)
    onset = np.flatnonzero(slipping[1:turn + 1] & ~slipping[:turn]) + 1
    brk = int(onset[0]) if onset.size else None
    dx, df = x[load] - x[0], f[load] - start
    cut = brk if brk is not None else turn + 1
    k_el = _slope(dx[:cut], df[:cut])
    k_pl = _slope(dx[cut:], df[cut:]) if brk is not None else None
    dxp = float(x[i_peak] - x[0])
    loop = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)))
    peak = float(f[i_peak])
    end = float(f[-1])
    stroke = float(np.ptp(x))
    if abs(loop) <= 1e-12 * abs(peak) * stroke:
        loop = 0.0
    if abs(end) <= 1e-12 * abs(peak):
        end = 0.0
    return Metrics(
        wire_tension_N=tension, peak_force_N=peak, peak_displacement_m=float(x[i_peak]),
        break_force_N=None if brk is None else float(f[brk]),
        break_displacement_m=None if brk is None else float(x[brk]),
        elastic_stiffness_N_per_m=k_el, plastic_stiffness_N_per_m=k_pl,
        secant_stiffness_N_per_m=(peak - start) / dxp if dxp != 0.0 else None,
        loop_energy_J=loop, end_force_N=end, start_force_N=start, self_locking=locking,
        break_index=brk,
        break_step_N=None if brk is None else (float(f[brk - 1] - f[brk - 2]) if brk > 1
                                                else 0.0),
    )


def _check_protocol(protocol: Protocol) -> None:
    if isinstance(protocol, SinusoidProtocol) and not protocol.amplitude > 0.0:
        q = PROTOCOL_QUANTITIES["amplitude"]
        raise ValueError(f"amplitude = {protocol.amplitude * 1e3:g} mm: an arm's tip is pushed "
                         f"toward +x; valid range (0, {q.hi / q.scale:g}] mm")


def _run_error(arm: Arm, protocol: Protocol, err: np.ndarray, value: float) -> ArmRunError:
    code, step, i = int(err[0]), int(err[1]), int(err[2])
    where = (f"at step {step} of {protocol.n_samples - 1} (t = {protocol.t[step]:.4g} s, tip "
             f"displacement {protocol.x[step] * 1e3:.4g} mm)")
    if code == AK.ERR_CURLED:
        msg = (f"module {i + 1}'s Jacobian J_{i + 1} = {value:.4g} m/rad {where}: the arm "
               "curled past the load line (J must stay > 0); lower the amplitude")
    elif code == AK.ERR_ANGLE:
        msg = (f"module {i + 1}'s angle theta_{i + 1} reached {value:.4g} rad {where}: |theta| "
               "must stay below pi/2 (1.571 rad); lower the amplitude")
    else:
        msg = (f"the step's force did not converge {where} (last F = {value:.6g} N); "
               "please report this")
    return ArmRunError(msg, step, i)


def run_arm(arm: Arm, protocol: Protocol | None = None) -> ArmResult:
    """Run ``arm`` over ``protocol`` (default: :func:`default_protocol`), at fixed steps."""
    if not isinstance(arm, Arm):
        raise ValueError(f"arm is a {type(arm).__name__}, not an Arm")
    protocol = default_protocol(arm) if protocol is None else protocol
    _check_protocol(protocol)
    rows = _rows(arm)
    n_mod, n = rows.shape[0], protocol.n_samples
    force = np.empty(n)
    theta = np.empty((n_mod, n))
    torque = np.empty((n_mod, n))
    state = np.empty((n_mod, n), dtype=np.int8)
    err = np.zeros(3, dtype=np.int64)
    err_value = np.zeros(1)
    jac = AK.JAC_LEVER if arm.jacobian is ArmJacobian.LEVER else AK.JAC_CONFIGURATION
    kin = AK.KIN_OWN_ARC if arm.kinematics is ArmKinematics.OWN_ARC else AK.KIN_CHORD
    ret = AK.RETURN_CONE if arm.options.return_limit is ReturnLimit.CONE else AK.RETURN_BACKLASH
    AK.run_arm_kernel(rows, jac, kin, ret, protocol.t, protocol.x, force, theta, torque, state,
                      err, err_value)
    if err[0] != AK.OK:
        raise _run_error(arm, protocol, err, float(err_value[0]))
    if not (np.isfinite(force).all() and np.isfinite(theta).all()):
        raise FloatingPointError("the arm kernel produced a non-finite value; please report this")
    slip = (state == AK.RIDE_UP) | (state == AK.SLIDE_DOWN)
    modules = _module_results(rows, theta, torque, state, slip, protocol.t)
    metrics = _metrics(protocol.x, force, slip.any(axis=0), protocol.turn_index,
                       float(rows[:, AK.A_F_T].max()), any(m.self_locking for m in modules))
    steps = protocol.steps_per_cycle if isinstance(protocol, SinusoidProtocol) else None
    return ArmResult(t=protocol.t, displacement=protocol.x, force=_readonly(force),
                     metrics=metrics, modules=tuple(modules),
                     tip_stiffness_N_per_m=arm._tip_stiffness,
                     resolution=Resolution(steps_per_cycle=steps))


def _module_results(rows: np.ndarray, theta: np.ndarray, torque: np.ndarray, state: np.ndarray,
                    slip: np.ndarray, t: np.ndarray) -> list[ArmModuleResult]:
    """Each module's result from the kernel's (n_mod, n) outputs, the sums over all modules
    at once (row by row, numpy's sums are those of each row alone: the same figures)."""
    th0, c = rows[:, AK.A_THETA0], rows[:, AK.A_C]
    q = theta - th0[:, None]
    friction = np.sum(0.5 * (torque[:, 1:] + torque[:, :-1]) * np.diff(q, axis=1), axis=1)
    damping = c * np.sum(np.diff(theta, axis=1) ** 2 / np.diff(t), axis=1)
    slipped = np.asarray(slip.any(axis=1))
    for a in (theta, torque, state):
        a.setflags(write=False)  # each module's row below is a read-only view
    out = []
    for i, r in enumerate(rows.tolist()):
        x_end = r[AK.A_L] * (sine_integral(theta[i, -1]) - sine_integral(r[AK.A_THETA0]))
        stored = 0.5 * r[AK.A_K_SPRING] * q[i, -1] ** 2 + 0.5 * r[AK.A_K_B] * x_end**2
        if r[AK.A_F_T] > 0.0:
            stored += 0.5 * torque[i, -1] ** 2 / r[AK.A_K_E]
        out.append(ArmModuleResult(
            f_t_N=r[AK.A_F_T], angle=theta[i], scale_torque=torque[i], state=state[i],
            slipped=bool(slipped[i]),
            self_locking=r[AK.A_SIN_A] - r[AK.A_MU_S] * r[AK.A_COS_A] <= 0.0,
            friction_energy_J=float(friction[i]), damping_energy_J=float(damping[i]),
            stored_energy_J=float(stored)))
    return out


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _change(a: ArmResult, b: ArmResult) -> float:
    """The largest relative change of peak force, break force and loop energy from a to b."""
    ma, mb = a.metrics, b.metrics
    floor = 1e-12 + 1e-9 * abs(mb.peak_force_N)
    rel = [abs(ma.peak_force_N - mb.peak_force_N) / max(abs(mb.peak_force_N), floor)]
    if (ma.break_force_N is None) != (mb.break_force_N is None):
        return math.inf
    if ma.break_force_N is not None and mb.break_force_N is not None:
        rel.append(abs(ma.break_force_N - mb.break_force_N) / max(abs(mb.break_force_N), floor))
    work = abs(mb.peak_force_N) * float(np.ptp(b.displacement))
    e_floor = 1e-18 + 1e-3 * work  # a loop of zero area converges (as compare_auto)
    rel.append(abs(ma.loop_energy_J - mb.loop_energy_J)
               / max(abs(ma.loop_energy_J), abs(mb.loop_energy_J), e_floor))
    return max(rel)


def run_arm_auto(arms: Sequence[Arm], protocol: SinusoidProtocol, *,
                 tolerance: float = AUTO_TOLERANCE, max_samples: int = MAX_SAMPLES
                 ) -> list[ArmResult]:
    """Every arm at the same steps per cycle, doubled from ``protocol``'s until the peak force,
    the break force and the loop energy of each change by less than ``tolerance`` (the rule of
    :func:`~scalejam_core.loadcases.compare_auto`); not settling within ``max_samples`` is
    recorded in each result's ``resolution``, not refused."""
    check_sample_budget(protocol.n_samples, max_samples, cycles=protocol.cycles,
                        steps_per_cycle=protocol.steps_per_cycle)
    prev = [run_arm(a, protocol) for a in arms]
    steps, change = protocol.steps_per_cycle, math.inf
    while (protocol.cycles * 2 * steps + 1 <= max_samples
           and 2 * steps <= PROTOCOL_QUANTITIES["steps_per_cycle"].hi):
        steps *= 2
        proto = dataclasses.replace(protocol, steps_per_cycle=steps)
        cur = [run_arm(a, proto) for a in arms]
        change = max(_change(p, c) for p, c in zip(prev, cur, strict=True))
        prev = cur
        if change <= tolerance:
            break
    res = Resolution(steps_per_cycle=steps, auto=True, converged=change <= tolerance,
                     change=None if math.isinf(change) else change, tolerance=tolerance)
    return [dataclasses.replace(r, resolution=res) for r in prev]


@dataclass(frozen=True, eq=False)
class PatternComparison:
    """Jamming patterns of one arm at one tension: each run, and its ratios against "none"."""

    tension_N: float
    patterns: Mapping[str, tuple[int, ...]]  # name -> jammed module numbers (1 = proximal)
    results: Mapping[str, ArmResult]
    ratios: Mapping[str, Ratios]


def compare_patterns(arm: Arm, patterns: Sequence[Iterable[int] | str] = PATTERN_NAMES, *,
                     tension: float = 1.5, protocol: SinusoidProtocol | None = None,
                     auto_steps: bool = False, max_samples: int = MAX_SAMPLES
                     ) -> PatternComparison:
    """Each pattern (a name of :data:`PATTERN_NAMES`, "1,3", or module numbers) of ``arm`` at
    ``tension`` [N], the others at 0 N; "none" is always run, as the reference of the ratios."""
    n = len(arm.modules)
    named: dict[str, frozenset[int]] = {"none": frozenset()}
    for p in patterns:
        jammed = pattern_modules(p, n)
        named.setdefault(_pattern_name(jammed, n), jammed)
    arms = [arm.with_pattern(sorted(j), tension) for j in named.values()]
    protocol = default_protocol(arm) if protocol is None else protocol
    if auto_steps:
        runs = run_arm_auto(arms, protocol, max_samples=max_samples)
    else:
        check_sample_budget(protocol.n_samples, max_samples, cycles=protocol.cycles,
                            steps_per_cycle=protocol.steps_per_cycle)
        runs = [run_arm(a, protocol) for a in arms]
    results = dict(zip(named, runs, strict=True))
    none = results["none"].metrics
    return PatternComparison(
        tension_N=float(tension),
        patterns=MappingProxyType({k: tuple(sorted(v)) for k, v in named.items()}),
        results=MappingProxyType(results),
        ratios=MappingProxyType({k: Ratios.of(r.metrics, none) for k, r in results.items()}))

