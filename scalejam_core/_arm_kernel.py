"""The compiled per-step loop of the multi-module arm (MODEL.md section 12, an extension).

Private. :mod:`scalejam_core.arm` packs each module into one row of coefficients (the ``A_*``
indices below), checks every input, and calls :func:`run_arm_kernel`.

N planar modules in series from a clamped base, proximal first; module i's coordinate is its
bending angle theta_i. A lateral tip force F along the base normal x does virtual work
F dx_tip = sum tau_i dtheta_i, so tau_i = J_i F with J_i = dx_tip/dtheta_i. The module torque is
section 6's, unchanged (Eqs. 14-18 and 20):

    tau_i = Q_sc,i(q_i; history) + k_spring,i q_i + k_B X_i X_i' + c_i dtheta_i/dt,

q_i = theta_i - theta_0,i, X_i = l_i (Si(theta_i) - Si(theta_0,i)) (Eq. 10 integrated), c_i >= 0.
Each step is solved semi-implicitly: friction explicit (Stribeck coefficient and slider limits
from the previous step's rate; the step at which a module breaks is capped at the static
limit), damping and elasticity implicit (backward Euler), and J from a predictor:
J(theta^n + dtheta^(n-1)) in the equilibria, J(theta^n + dtheta^(n-1)/2) in the constraint
sum J_i dtheta_i = dx. With the limits frozen each module's torque is continuous and strictly
increasing in its angle, so the step has one root in F, found by Newton's method safeguarded
by bisection (and, per module, the angle for a torque the same way).

What this shares with the single-module kernel: the sine integral of Eq. (10)
(:mod:`scalejam_core._special`, imported by both); and it re-derives the seated scale element
of MODEL.md section 5 (:func:`element`, written as a pure function of the frozen limits so that
it can be evaluated inside the root search). The friction laws, Eq. (6)/(15) and Eq. (7), are
:mod:`scalejam_core.friction`'s, imported.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._special import sine_integral
from .friction import flank_ratio, stribeck

# Module coefficient row -----------------------------------------------------------------------
A_L = 0  # module length l_i [m]
A_THETA0 = 1  # initial angle theta_0,i = l_i / r_0,i [rad]
A_LEVER = 2  # K = r_eff: face force -> scale torque [m]
A_K_E = 3  # scale element rate k_t(j_sc, G_sc) [N m/rad]
A_K_SPRING = 4  # Eq. (17) spring rate [N m/rad]
A_K_B = 5  # module stiffness k_B [N/m]
A_C = 6  # module damping c_i = |sigma_B| [N m s/rad]
A_SIN_A = 7
A_COS_A = 8
A_MU_S = 9
A_MU_C = 10
A_V0 = 11  # Stribeck velocity [m/s]
A_SIGMA_S = 12
A_V_SCALE = 13  # slip speed per unit dtheta/dt (r_eff, or per contact)
A_CB = 14  # base Coulomb torque per newton of wire tension, r_eff mu_c
A_F_T = 15  # wire tension [N]
N_ACOEF = 16

JAC_CONFIGURATION, JAC_LEVER = 0, 1
KIN_CHORD, KIN_OWN_ARC = 0, 1
RETURN_BACKLASH, RETURN_CONE = 0, 1

# Scale state codes, the single module's (scalejam_core.results.ScaleState).
STICK, RIDE_UP, SLIDE_DOWN, FREE = 0, 1, -1, 2

# Error codes written to ``err[0]`` (``err[1]`` the step, ``err[2]`` the module, 0-based).
OK, ERR_CURLED, ERR_ANGLE, ERR_NO_ROOT = 0, 1, 2, 3

HALF_PI = 0.5 * math.pi
# Below this |angle| the kinematic ratios use their Taylor series (the first term left out is
# below 1e-16 relative there).
_SERIES_ANGLE = 1e-3
# The per-module angle search stops when Newton's step is below this [rad] (about 10 ulps of an
# angle of order one); the force search when the constraint's residual is below
# _X_TOL x (|dx| + l_total) [m].
_ANGLE_TOL = 2e-15
_X_TOL = 1e-13
_MAXITER = 100
# The joint Newton iteration accepts its iterate once no angle moves more than this [rad].
_JOINT_TOL = 1e-13
_JOINT_ITER = 12

# Taylor coefficients of the sine integral Si(t) = sum (-1)^n t^(2n+1) / ((2n+1) (2n+1)!)
# (Abramowitz & Stegun 5.2.14), enough terms for |t| <= pi to round-off: the same series the
# single-module kernel evaluates for Eq. (10).
@njit(cache=True, nogil=True, error_model="numpy")
def _sinc(t: float) -> float:
    """sin(t)/t, 1 at t = 0."""
    if abs(t) < _SERIES_ANGLE:
        t2 = t * t
        return 1.0 - t2 / 6.0 + t2 * t2 / 120.0
    return math.sin(t) / t


@njit(cache=True, nogil=True, error_model="numpy")
def _sinc_prime(t: float) -> float:
    """d/dt (sin t / t) = (t cos t - sin t) / t^2, 0 at t = 0."""
    if abs(t) < _SERIES_ANGLE:
        return -t / 3.0 + t * t * t / 30.0
    return (t * math.cos(t) - math.sin(t)) / (t * t)


@njit(cache=True, nogil=True, error_model="numpy")
def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(cache=True, nogil=True, error_model="numpy")
def jacobian(theta, length, kin, out, y, extra):
    """J_i = dx_tip/dtheta_i [m/rad] of the configuration ``theta`` (planar, base along y).

    Module k is an arc of length l_k turned by theta_k; its chord, of length
    c_k = l_k sin(theta_k/2)/(theta_k/2), points at psi_k = sum_(j<k) theta_j + theta_k/2 from
    the base axis and rises y_k = c_k cos(psi_k). ``KIN_CHORD`` (MODEL.md section 12's default):
    module i's chord and everything distal turn rigidly about its base, J_i = sum_(k>=i) y_k
    = Y_tip - Y_(i-1) (l sin(theta)/theta for one module, Eq. 10's arm). ``KIN_OWN_ARC``: the
    exact gradient of x_tip = sum c_k sin(psi_k), J_i = sum_(k>i) y_k + y_i/2 + c_i' sin(psi_i).
    ``y`` and ``extra`` are work arrays of the same length.
    """
    n = theta.size
    phi = 0.0
    for k in range(n):
        th = theta[k]
        c = length[k] * _sinc(0.5 * th)
        psi = phi + 0.5 * th
        y[k] = c * math.cos(psi)
        if kin == KIN_OWN_ARC:
            dc = 0.5 * length[k] * _sinc_prime(0.5 * th)  # d c_k / d theta_k
            extra[k] = dc * math.sin(psi) - 0.5 * y[k]
        else:
            extra[k] = 0.0
        phi += th
    acc = 0.0
    for k in range(n - 1, -1, -1):
        acc += y[k]
        out[k] = acc + extra[k]


@njit(cache=True, nogil=True, error_model="numpy")
def element(q, s, m, k_e, jammed, l_kin, l_static, l_return):
    """The seated scale element (MODEL.md section 5) with frozen limits.

    Returns (Q, s, m, state, dQ/dq). Q is continuous and non-decreasing in q for a given state
    (s, m): the trial torque k_e (q - s) clamped between the return limit and the ride-up
    limit on the worked flank d, and k_e q on the seat. The ride-up limit is the kinetic one
    only while already riding up that flank (m = d), else the static one: so the step at which
    a module breaks is capped at the static limit (MODEL.md section 12). An infinite kinetic
    limit (a face locked at that coefficient) never slips, as in the single module.
    """
    if not jammed:  # unjammed: the element carries nothing, s follows q
        return 0.0, q, 0.0, FREE, 0.0
    q_tr = k_e * (q - s)
    d = _sign(s) if s != 0.0 else _sign(q_tr)
    if d == 0.0:
        return 0.0, s, 0.0, STICK, k_e
    f = d * q_tr
    up = math.inf if math.isinf(l_kin) else (l_kin if m == d else l_static)
    if f > up:  # ride up the flank (Eq. 4: i > 0), carrying the limit
        big_q = d * up
        return big_q, q - big_q / k_e, d, RIDE_UP, 0.0
    if s != 0.0 and f < l_return:  # slide back toward the seat
        big_q = d * l_return
        s_new = q - big_q / k_e
        if s_new * d > 0.0:
            return big_q, s_new, -d, SLIDE_DOWN, 0.0
        # the teeth cannot pass below their seat: reseat and resolve on it, moving in -d
        q_tr = k_e * q
        d2 = _sign(q_tr)
        if d2 == 0.0:
            return 0.0, 0.0, 0.0, STICK, k_e
        up = math.inf if math.isinf(l_kin) else (l_kin if -d == d2 else l_static)
        if d2 * q_tr > up:
            big_q = d2 * up
            return big_q, q - big_q / k_e, d2, RIDE_UP, 0.0
        return q_tr, 0.0, 0.0, STICK, k_e
    return q_tr, s, 0.0, STICK, k_e


@njit(cache=True, nogil=True, error_model="numpy")
def module_torque(th, row, si0, th_n, inv_dt, s, m, jammed, l_kin, l_static, l_return):
    """tau_i(theta) [N m] and its slope at the new step, with the friction limits frozen."""
    length, th0 = row[A_L], row[A_THETA0]
    big_q, _s, _m, _state, dq = element(th - th0, s, m, row[A_K_E], jammed, l_kin, l_static,
                                        l_return)
    x_mod = length * (sine_integral(th) - si0)  # Eq. (10): X_i = l (Si(theta) - Si(theta_0))
    if abs(th) < _SERIES_ANGLE:
        t2 = th * th
        xp = length * (1.0 - t2 / 6.0 + t2 * t2 / 120.0)  # X_i' = l sin(theta)/theta
        xpp = length * (-th / 3.0 + th * t2 / 30.0)
    else:
        sin_t = math.sin(th)
        xp = length * sin_t / th
        xpp = length * (th * math.cos(th) - sin_t) / (th * th)
    k_b, c = row[A_K_B], row[A_C]
    tau = (big_q + row[A_K_SPRING] * (th - th0) + k_b * x_mod * xp  # Eq. (20): d(k_B X^2/2)
           + c * (th - th_n) * inv_dt)
    slope = dq + row[A_K_SPRING] + k_b * (xp * xp + x_mod * xpp) + c * inv_dt
    return tau, slope


@njit(cache=True, nogil=True, error_model="numpy")
def solve_angle(target, guess, row, si0, th_n, inv_dt, s, m, jammed, l_kin, l_static,
                l_return):
    """theta in (-pi/2, pi/2) with tau_i(theta) = target, and the slope there.

    Newton's method safeguarded by bisection on the bracket (-pi/2, pi/2); a root at the
    bracket's end means the module would leave the domain (the caller reports it).
    """
    lo, hi = -HALF_PI, HALF_PI
    th = min(max(guess, lo), hi)
    slope = 1.0
    for it in range(_MAXITER):
        tau, slope = module_torque(th, row, si0, th_n, inv_dt, s, m, jammed, l_kin, l_static,
                                   l_return)
        f = tau - target
        if f == 0.0:
            return th, slope
        if f > 0.0:
            hi = th
        else:
            lo = th
        new = th - f / slope if slope > 0.0 else 0.5 * (lo + hi)
        if not (lo < new < hi) or it > 30:
            new = 0.5 * (lo + hi)
        if abs(new - th) <= _ANGLE_TOL * (1.0 + abs(th)):
            return new, slope
        th = new
    return th, slope


@njit(cache=True, nogil=True, error_model="numpy")
def _joint_newton(rows, th, dth_prev, j_eq, j_c, si0, inv_dt, s, m, jammed, l_kin, l_stat, l_ret,
                  dx, th_new, resid, slopes, f):
    """The step's N + 1 equations (tau_i = J_eq,i F, sum J_c,i dtheta_i = dx) by Newton's
    method with the angles eliminated: the fast path (2-3 iterations). Returns (F, settled);
    not settled within ``_JOINT_ITER`` iterations (a slider limit crossed back and forth, or a
    torque slope <= 0), the caller falls back to :func:`_nested`."""
    n_mod = th.size
    for i in range(n_mod):
        th_new[i] = th[i] + dth_prev[i]  # the predictor
    for _it in range(_JOINT_ITER):
        num = dx
        den = 0.0
        for i in range(n_mod):
            tau, slope = module_torque(th_new[i], rows[i], si0[i], th[i], inv_dt, s[i], m[i],
                                       jammed[i], l_kin[i], l_stat[i], l_ret[i])
            if not slope > 0.0:
                return f, False
            slopes[i] = slope
            resid[i] = tau - j_eq[i] * f
            num -= j_c[i] * (th_new[i] - th[i] - resid[i] / slope)
            den += j_c[i] * j_eq[i] / slope
        df = num / den
        f += df
        worst = 0.0
        for i in range(n_mod):
            step = (j_eq[i] * df - resid[i]) / slopes[i]
            th_new[i] += step
            worst = max(worst, abs(step))
        if worst <= _JOINT_TOL:
            return f, True
    return f, False


@njit(cache=True, nogil=True, error_model="numpy")
def _nested(rows, th, dth_prev, j_eq, j_c, si0, inv_dt, s, m, jammed, l_kin, l_stat, l_ret, dx,
            th_new, f, tol):
    """The bracketed search: g(F) = sum J_c,i dtheta_i(F) - dx is strictly increasing (each
    angle from :func:`solve_angle`), so Newton's method on F with a bisection fallback finds
    its one root. Returns (F, converged)."""
    n_mod = th.size
    f_lo, f_hi = -math.inf, math.inf
    for i in range(n_mod):
        th_new[i] = th[i] + dth_prev[i]
    for it in range(_MAXITER):
        g = -dx
        gp = 0.0
        for i in range(n_mod):
            th_i, slope = solve_angle(j_eq[i] * f, th_new[i], rows[i], si0[i], th[i], inv_dt,
                                      s[i], m[i], jammed[i], l_kin[i], l_stat[i], l_ret[i])
            th_new[i] = th_i
            g += j_c[i] * (th_i - th[i])
            gp += j_c[i] * j_eq[i] / slope
        if abs(g) <= tol:
            return f, True
        if g > 0.0:
            f_hi = f
        else:
            f_lo = f
        cand = f - g / gp
        bracketed = not (math.isinf(f_lo) or math.isinf(f_hi))
        if bracketed and (not (f_lo < cand < f_hi) or it > 40):
            cand = 0.5 * (f_lo + f_hi)
        if cand == f:
            return f, True
        f = cand
    return f, False


@njit(cache=True, nogil=True, error_model="numpy")
def run_arm_kernel(rows, jac_mode, kin_mode, ret_mode, t, x, force, theta, torque_sc, state,
                   err, err_value):
    """Integrate the arm over the tip displacement history ``x`` [m] at times ``t`` [s].

    ``rows[i]``: module i's coefficients (``A_*``). Writes the tip force [N] per sample, and per
    module and sample the angle [rad], the scale torque [N m] and the scale state. On a
    refusal during the run it stops and writes ``err`` = (code, step, module) and the value
    that broke the rule in ``err_value[0]``; the samples from that step on are unwritten.
    """
    n_mod = rows.shape[0]
    n_steps = x.size
    length = rows[:, A_L].copy()
    l_total = length.sum()
    th = rows[:, A_THETA0].copy()
    si0 = np.empty(n_mod)
    g_static = np.empty(n_mod)
    for i in range(n_mod):
        si0[i] = sine_integral(th[i])
        g_static[i] = flank_ratio(rows[i, A_MU_S], rows[i, A_SIN_A], rows[i, A_COS_A])
    s = np.zeros(n_mod)  # slider offsets (0: seated)
    m = np.zeros(n_mod)
    dth_prev = np.zeros(n_mod)
    l_kin = np.empty(n_mod)
    l_stat = np.empty(n_mod)
    l_ret = np.empty(n_mod)
    jammed = rows[:, A_F_T] > 0.0
    j_eq = np.empty(n_mod)
    j_c = np.empty(n_mod)
    j_0 = np.empty(n_mod)
    work_y = np.empty(n_mod)
    work_e = np.empty(n_mod)
    jacobian(th, length, kin_mode, j_0, work_y, work_e)
    trial = np.empty(n_mod)
    th_new = np.empty(n_mod)
    slopes = np.empty(n_mod)
    resid = np.empty(n_mod)
    err[0], err[1], err[2] = OK, 0, 0
    err_value[0] = 0.0
    force[0] = 0.0
    for i in range(n_mod):
        theta[i, 0] = th[i]
        torque_sc[i, 0] = 0.0
        state[i, 0] = STICK if jammed[i] else FREE
    f_prev, f_prev2 = 0.0, 0.0
    dt_prev = 0.0
    for n in range(1, n_steps):
        dt = t[n] - t[n - 1]
        inv_dt = 1.0 / dt
        dx = x[n] - x[n - 1]
        # --- friction, explicit: the limits from the previous step's rate -------------------
        for i in range(n_mod):
            f_t = rows[i, A_F_T]
            rate = dth_prev[i] / dt_prev if dt_prev > 0.0 else 0.0
            c_mag = stribeck(abs(rows[i, A_V_SCALE] * rate), rows[i, A_MU_S], rows[i, A_MU_C],
                              rows[i, A_V0], rows[i, A_SIGMA_S])  # Eq. (6)/(15)
            g_kin = flank_ratio(c_mag, rows[i, A_SIN_A], rows[i, A_COS_A])  # Eq. (7)
            lever = rows[i, A_LEVER]
            l_kin[i] = math.inf if math.isinf(g_kin) else lever * f_t * g_kin
            l_stat[i] = math.inf if math.isinf(g_static[i]) else lever * f_t * g_static[i]
            if ret_mode == RETURN_BACKLASH:  # as the single module (docs/model.md)
                l_ret[i] = min(l_kin[i], l_stat[i]) - 2.0 * rows[i, A_CB] * f_t
            else:
                l_ret[i] = lever * f_t * flank_ratio(-c_mag, rows[i, A_SIN_A],
                                                      rows[i, A_COS_A])
        # --- the Jacobian from the predictor ------------------------------------------------
        if jac_mode == JAC_LEVER:
            for i in range(n_mod):
                j_eq[i] = j_0[i]
                j_c[i] = j_0[i]
        else:
            for i in range(n_mod):
                trial[i] = th[i] + dth_prev[i]
            jacobian(trial, length, kin_mode, j_eq, work_y, work_e)
            for i in range(n_mod):
                trial[i] = th[i] + 0.5 * dth_prev[i]
            jacobian(trial, length, kin_mode, j_c, work_y, work_e)
        for i in range(n_mod):
            bad = j_eq[i] if j_eq[i] <= j_c[i] else j_c[i]
            if not bad > 0.0:  # the arm curled past the load line
                err[0], err[1], err[2] = ERR_CURLED, n, i
                err_value[0] = bad
                return
        # --- the step: one root in F ----------------------------------------------------------
        if n_mod == 1:
            # the constraint alone fixes the angle; the equilibrium gives the force
            th_new[0] = th[0] + dx / j_c[0]
            if not abs(th_new[0]) < HALF_PI:
                err[0], err[1], err[2] = ERR_ANGLE, n, 0
                err_value[0] = th_new[0]
                return
            tau, _slope = module_torque(th_new[0], rows[0], si0[0], th[0], inv_dt, s[0], m[0],
                                        jammed[0], l_kin[0], l_stat[0], l_ret[0])
            f_new = tau / j_eq[0]
        else:
            f_new, ok = _joint_newton(rows, th, dth_prev, j_eq, j_c, si0, inv_dt, s, m, jammed,
                                      l_kin, l_stat, l_ret, dx, th_new, resid, slopes, f_prev)
            if not ok:  # a slider limit crossed back and forth: the bracketed search
                f_new, ok = _nested(rows, th, dth_prev, j_eq, j_c, si0, inv_dt, s, m, jammed,
                                    l_kin, l_stat, l_ret, dx, th_new,
                                    f_prev + (f_prev - f_prev2), _X_TOL * (abs(dx) + l_total))
            for i in range(n_mod):
                if not abs(th_new[i]) < HALF_PI * (1.0 - 1e-12):
                    err[0], err[1], err[2] = ERR_ANGLE, n, i
                    err_value[0] = th_new[i]
                    return
            if not ok:
                err[0], err[1], err[2] = ERR_NO_ROOT, n, 0
                err_value[0] = f_new
                return
        # --- commit the step -----------------------------------------------------------------
        for i in range(n_mod):
            q = th_new[i] - rows[i, A_THETA0]
            big_q, s_i, m_i, st, _dq = element(q, s[i], m[i], rows[i, A_K_E], jammed[i],
                                               l_kin[i], l_stat[i], l_ret[i])
            s[i] = s_i
            m[i] = m_i
            dth_prev[i] = th_new[i] - th[i]
            th[i] = th_new[i]
            theta[i, n] = th[i]
            torque_sc[i, n] = big_q
            state[i, n] = st
        force[n] = f_new
        f_prev2 = f_prev
        f_prev = f_new
        dt_prev = dt
