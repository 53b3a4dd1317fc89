"""Closed forms of one Eq. (19) cycle, written from MODEL.md afresh (tests only).

Nothing here calls ``scalejam_core``'s code path: the constants are Table 1's formulas typed
out again (Eqs. 1, 3, 12, 13, 17, with the reading's variant), the friction law is Eq. (6)/(7)
in NumPy, the paper's kinematics are inverted with SciPy's sine integral and ``brentq``, and the
scale element is not integrated step by step but written as the closed-form history a Jenkins
element with a seat follows over one loading and one unloading branch (MODEL.md section 5):

* loading, on the seat: elastic, Q = k_e q, up to the first sample whose elastic force exceeds
  the static limit U_s = K f_t f_j(mu_s)/f_t (Eq. 7 at C = mu_s) - the break;
* from the break to the turn: the Eq. (16) plateau at the sample's own slip speed,
  Q = K f_t g(|C(v)|), with v = v_scale |dq/dt| (Eq. 1 / Eq. 10);
* unloading: elastic from the force at the turn until it meets the backlash return limit
  D = K f_t (g(|C(v)|) - 2 mu_c), then on that limit until the slider is back on its seat, where
  the elastic force from the seat, k_e q, takes over: Q = min(k_e q, max(Q_top - k_e (q_top - q), D)).

This holds for a design whose slip speed on the plateau never makes the kinetic limit rise faster
than the elastic force (true for every preset: the whole curve is compared with the model's). It
covers the options the presets use (both readings); it is a reference, not a second model.
The metrics are then taken from the curve with NumPy: least-squares slopes by ``numpy.polyfit``,
the loop energy by the trapezoid rule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.special

MM = 1e-3


def flank_ratio(c, alpha):
    """Eq. (7): f_j / f_t = (cos a + C sin a) / (sin a - C cos a)."""
    return (np.cos(alpha) + c * np.sin(alpha)) / (np.sin(alpha) - c * np.cos(alpha))


def stribeck(v, mu_s, mu_c, v_0, sigma_s):
    """Eq. (6)/(15) magnitude, |C(v)| = mu_c + (mu_s - mu_c) exp(-(v/v_0)^2) + sigma_s |v|."""
    v = np.abs(v)
    return np.maximum(mu_c + (mu_s - mu_c) * np.exp(-((v / v_0) ** 2)) + sigma_s * v, 0.0)


@dataclass(frozen=True)
class Constants:
    K: float  # face force -> generalized force
    k_e: float  # scale element rate
    k_spring: float  # spring rate in the load case's coordinate
    v_scale: float  # slip speed per unit dq/dt
    r_eff: float
    theta_0: float
    f_cb: float  # base Coulomb force per newton of wire tension (f_Cb / f_t)
    v_0: float  # Stribeck velocity [m/s]


def constants(design) -> Constants:
    """Derived constants from the raw parameters, by the formulas of MODEL.md section 3."""
    sp, sc, opt = design.spring, design.scales, design.options
    published = opt.r_eff.value == "as-published"
    # Only the two named readings are covered: every option is either all-default or all
    # physics-corrected (MODEL.md section 9).
    assert {opt.r_eff.value, opt.wire_torsion.value, opt.scale_section.value,
            opt.spring_bending_rate.value} in ({"as-published", "as-printed"},
                                               {"uniform-pressure", "saint-venant", "corrected",
                                                "series"})
    ro, ri, w, h, ds, nc = sc.r_o, sc.r_i, sp.w, sp.h, sp.d_s, sp.n_c
    if published:
        # Eq. (1) in millimetres: r_i + (r_o^2 + r_i^2)/4 [mm]
        r_eff = (ri / MM + ((ro / MM) ** 2 + (ri / MM) ** 2) / 4.0) * MM
        j_s = w * h * (w * w + h * h) / 3.0
        j_sc = math.pi * (ro**4 - ri**4) / 4.0
    else:
        r_eff = 2.0 / 3.0 * (ro**3 - ri**3) / (ro**2 - ri**2)
        t, b = min(w, h), max(w, h)
        j_s = b * t**3 * (1.0 / 3.0 - 0.21 * (t / b) * (1.0 - (t / b) ** 4 / 12.0))
        j_sc = math.pi * (ro**4 - ri**4) / 2.0
    # slip speed per contact: divided by the scales per turn, 2 pi / phi_sc
    per_turn = 2.0 * math.pi / sc.phi_sc if opt.slip_speed.value == "per-contact" else 1.0
    v_0 = design.friction.v_0 * (1e-3 if opt.stribeck_velocity_unit.value == "mm/s" else 1.0)
    if design.load.kind == "tension":
        k_s = 4.0 * sp.G_s * j_s / (nc * math.pi * ds**3)  # Eq. (3)
        k_sc = 4.0 * sc.G_sc * j_sc / (nc * math.pi * ds**3)
        # f_Cb = 2 r_eff f_t mu_c / d_s (doubled) or r_eff f_t mu_c / d_s (as printed)
        f_cb = (1.0 if opt.coulomb_base.value == "doubled" else 0.5) * 2.0 * r_eff / ds
        return Constants(K=2.0 * r_eff / ds, k_e=k_sc, k_spring=k_s,
                         v_scale=2.0 * r_eff / (nc * ds) / per_turn, r_eff=r_eff, theta_0=0.0,
                         f_cb=f_cb * design.friction.mu_c, v_0=v_0)
    k_t = 2.0 * sp.G_s * j_s / (nc * math.pi * ds)  # Eq. (12)
    k_b = 2.0 * sp.E_s * (w * h**3 / 12.0) / (nc * math.pi * ds)  # Eq. (13)
    k_spring = k_t + 2.0 * k_b if published else 1.0 / (1.0 / k_t + 1.0 / k_b)  # Eq. (17)
    k_e = 2.0 * sc.G_sc * j_sc / (nc * math.pi * ds)  # Eq. (12) for the scales
    return Constants(K=r_eff, k_e=k_e, k_spring=k_spring, v_scale=r_eff / per_turn,
                     r_eff=r_eff, theta_0=sp.l_s0 / design.module.r_0,
                     f_cb=r_eff * design.friction.mu_c, v_0=v_0)


def paper_angle(x, length, theta_0):
    """theta(x_e) of Eq. (10), dtheta/dx_e = theta / (l sin theta): l (Si(theta) - Si(theta_0)) = x."""
    si0 = scipy.special.sici(theta_0)[0]

    def solve(xi):
        return scipy.optimize.brentq(lambda t: length * (scipy.special.sici(t)[0] - si0) - xi,
                                     -3.14, 3.14, xtol=1e-16, rtol=1e-15, maxiter=200)

    return np.array([solve(float(xi)) for xi in x])


@dataclass(frozen=True)
class Cycle:
    force: np.ndarray  # total tip force [N]
    scale: np.ndarray  # generalized scale force Q [N or N m]
    spring: np.ndarray  # spring force at the tip [N]
    module: np.ndarray  # module force at the tip [N]
    q: np.ndarray  # generalized coordinate (dl or theta - theta_0)
    arm_inv: np.ndarray  # 1 / (dx_e/dtheta) in bending, 1 in tension
    break_index: int | None
    turn: int


def one_cycle(design, protocol, jammed: bool = True) -> Cycle:
    """The closed-form force history over one cycle of ``protocol`` (see the module docstring)."""
    assert protocol.cycles == 1
    c = constants(design)
    fr, sc, mod, ld = design.friction, design.scales, design.module, design.load
    x, xd = np.asarray(protocol.x), np.asarray(protocol.xdot)
    n, turn = x.size, protocol.steps_per_cycle // 2
    bending = ld.kind == "bending"
    p_hat = ld.pressure / mod.p_max if bending else 0.0
    f_t = ld.f_t if jammed else ld.f_t_unjammed
    if f_t > 0.0 or design.options.pressure_coupling.value == "additive":
        f_t = f_t + mod.c_int * p_hat  # MODEL.md section 7
    if bending:
        theta = paper_angle(x, design.spring.l_s0, c.theta_0)
        rate = design.spring.l_s0 * np.sin(theta) / theta  # dx_e/dtheta = r sin theta
        q, qd, arm_inv = theta - c.theta_0, xd / rate, 1.0 / rate
        k_b = mod.k_B * (1.0 + mod.a_k * p_hat)
        sigma_b = abs(mod.sigma_B) * (1.0 + mod.a_s * p_hat)  # dissipative module
        module = k_b * x + sigma_b * qd * arm_inv  # Eq. (20) over the work-conjugate arm
    else:
        q, qd, arm_inv, module = x.copy(), xd.copy(), np.ones(n), np.zeros(n)
    big_q = np.zeros(n)
    b = None
    if f_t > 0.0:
        k_e, a = c.k_e, sc.alpha
        u_s = c.K * f_t * flank_ratio(fr.mu_s, a)  # static ride-up limit
        cv = stribeck(c.v_scale * qd, fr.mu_s, fr.mu_c, c.v_0, fr.sigma_s)
        u = c.K * f_t * flank_ratio(cv, a)  # Eq. (16) plateau at each sample's slip speed
        if design.options.return_limit.value == "backlash":
            d = u - 2.0 * c.f_cb * f_t  # the backlash return limit, 2 f_Cb below
        else:
            d = c.K * f_t * flank_ratio(-cv, a)  # cone: Eq. (7) with C reversed
        over = np.flatnonzero(k_e * q[: turn + 1] > u_s)
        b = int(over[0]) if over.size else None
        if b is None:
            big_q[: turn + 1] = k_e * q[: turn + 1]
        else:
            big_q[:b] = k_e * q[:b]
            big_q[b : turn + 1] = u[b : turn + 1]
        un = np.arange(turn + 1, n)
        top = big_q[turn]
        big_q[un] = np.minimum(k_e * q[un], np.maximum(top - k_e * (q[turn] - q[un]), d[un]))
    spring = c.k_spring * q * arm_inv
    force = big_q * arm_inv + spring + module
    return Cycle(force=force, scale=big_q, spring=spring, module=module, q=q, arm_inv=arm_inv,
                 break_index=b, turn=turn)


def metrics(cycle: Cycle, x) -> dict[str, float | None]:
    """MODEL.md section 8 from a closed-form curve, with NumPy's own slope and trapezoid."""
    x = np.asarray(x)
    f, b, turn = cycle.force, cycle.break_index, cycle.turn
    i = int(np.argmax(np.abs(f)))
    elastic_end = turn + 1 if b is None else b
    k_el = np.polyfit(x[:elastic_end], f[:elastic_end], 1)[0] if elastic_end >= 2 else None
    k_pl = np.polyfit(x[b : turn + 1], f[b : turn + 1], 1)[0] if b is not None else None
    loop = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)))
    return {
        "peak": float(f[i]), "peak_x": float(x[i]),
        "break_f": None if b is None else float(f[b]),
        "break_x": None if b is None else float(x[b]),
        "k_el": None if k_el is None else float(k_el),
        "k_pl": None if k_pl is None else float(k_pl),
        "k_sec": float((f[i] - f[0]) / (x[i] - x[0])),
        "loop": loop,
    }
