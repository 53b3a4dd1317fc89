"""The compiled time-stepping kernel: scale element, bending kinematics, forces and metrics.

Private: :mod:`scalejam_core._engine` is its only importer. It packs designs into coefficient
rows (the ``C_*`` indices below), checks every input, and calls :func:`run_serial`,
:func:`run_parallel`, :func:`run_rows` or, a window of samples at a time, :func:`run_window`
(each run's state carried between windows in an ``N_CARRY`` row); state codes and metric
slots are in :mod:`scalejam_core._layout`. The plain-Python baseline of the benchmark is
``run_design.py_func``: the same per-step loop, interpreted.

The scale element (MODEL.md section 5) is a Jenkins element in the generalized coordinate q
(tension: q = dl [m], force Q [N]; bending: q = dtheta [rad], Q [N m]): an elastic rate k_e in
series with a jagged slider. Its state is the slider's offset s from the seat and the direction m
of its last slip. Each step, with the trial force Q_tr = k_e (q - s) on the worked flank
d = sgn(s) (or sgn(Q_tr) when seated) and the flank force F = d Q_tr:

* ride up when F exceeds the static limit K f_j(mu_s) (the kinetic limit K f_j(|C|) while
  already riding up that flank), carrying the kinetic limit, but never more than F: where the
  kinetic limit is above F (|C(v)| > mu_s, possible with sigma_s > 0) the element sticks, so
  a ride-up never raises the force above its trial value (MODEL.md section 5);
* slide down, only off the seat, when F drops below the return limit;
* otherwise stick; the teeth cannot pass below their seat, so a slide that would carry s across
  zero reseats (s = 0) and the step is resolved again on the seat.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._layout import (
    ELASTIC_SUMS,
    FREE,
    M_BREAK_F,
    M_BREAK_INDEX,
    M_BREAK_NEXT_STEP,
    M_BREAK_STEP,
    M_BREAK_X,
    M_END_F,
    M_K_EL,
    M_K_PL,
    M_K_SEC,
    M_LOOP,
    M_PEAK_F,
    M_PEAK_X,
    M_START_F,
    N_METRICS,
    N_SUMS,
    PLASTIC_SUMS,
    RIDE_UP,
    S_COUNT,
    S_F,
    S_X,
    S_XF,
    S_XX,
    SLIDE_DOWN,
    STICK,
)
from ._special import sine_integral
from .friction import flank_ratio, slip_indicator, stribeck

# Coefficient row layout --------------------------------------------------------------------------
C_CASE = 0  # 0 tension, 1 bending
C_LEVER = 1  # K: face force -> generalized force
C_K_E = 2  # element elastic rate
C_K_SPRING = 3  # spring rate in the generalized coordinate
C_SIN_A = 4
C_COS_A = 5
C_MU_S = 6
C_MU_C = 7
C_V0 = 8  # Stribeck velocity [m/s]
C_SIGMA_S = 9
C_V_SCALE = 10  # slip speed per unit dq/dt
C_CB = 11  # base Coulomb force per newton of wire tension, generalized (f_Cb / f_t)
C_RETURN = 12  # 0 backlash, 1 cone
C_LAW = 13  # 0 seated, 1 literal
C_L = 14  # l_s0 [m]
C_THETA0 = 15
C_KIN = 16  # 0 paper, 1 arc-tip, 2 lever, 3 arc-tip path
C_R_E = 17
C_ARM = 18  # 0 work-conjugate, 1 r, 2 r_e
C_K_B = 19  # module stiffness (pressure applied) [N/m]
C_SIGMA_B = 20  # module viscosity (sign per option, pressure applied) [N m s/rad]
C_THETA_MAX = 21  # |theta| bound of the kinematics
N_COEF = 22

TENSION, BENDING = 0, 1
KIN_PAPER, KIN_ARC_TIP, KIN_LEVER, KIN_ARC_PATH = 0, 1, 2, 3
ARM_WORK, ARM_R, ARM_R_E = 0, 1, 2
RETURN_BACKLASH, RETURN_CONE = 0, 1
LAW_SEATED, LAW_LITERAL = 0, 1

# Below this |theta| [rad] the kinematic ratios use their series limits: the truncated terms are
# O(theta^2) < 1e-16 relative, so the closed forms and the limits agree to machine precision.
_SMALL_ANGLE = 1e-8
# Newton on the kinematics accepts its iterate once a step is below this (relative): the error
# left is then about the step squared times |X''/2X'| (< 10 for |theta| <= 3.13), under 1e-15.
_NEWTON_STEP_TOL = 1e-8
_NEWTON_MAXITER = 80
# A loading branch whose displacement variance is below this fraction of its mean square has
# (to rounding) one x value: it defines no least-squares slope.
_DEGENERATE_SPREAD = 1e-12
# Arc-tip kinematics: the transverse tip offset l (1 - cos t)/t peaks where tan(t/2) = t.
ARC_TIP_THETA_MAX = 2.331122370414423

# Arc-tip path: the tip of a constant-curvature arc of length l bent by theta sits at
# (l/theta)(1 - cos theta, sin theta); its speed is |dP/dtheta| = (l/theta^2) sqrt(f(theta)) with
# f = theta^2 + 2 - 2 cos theta - 2 theta sin theta = theta^4 g(theta^2), and
# g(u) = sum_{n>=2} 2 (-1)^n (2n - 1) / (2n)! u^(n-2), an entire series with no cancellation
# (16 terms: the first left out is below 1e-19 of g at theta = pi). So |dP/dtheta| = l sqrt(g).
_PATH_COEF = np.array(
    [2.0 * (-1.0) ** n * (2 * n - 1) / math.factorial(2 * n) for n in range(2, 18)]
)
# Gauss-Legendre nodes and weights on [-1, 1] for the path length integral of the smooth
# (entire, positive) speed above: 24 nodes integrate it over |theta| <= pi to round-off.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)


@njit(cache=True, nogil=True, error_model="numpy")
def arc_tip_speed(theta: float) -> float:
    """|dP/dtheta| / l of the arc's tip (see ``_PATH_COEF``): 1/2 at theta = 0."""
    u = theta * theta
    acc = 0.0
    for n in range(_PATH_COEF.size - 1, -1, -1):
        acc = acc * u + _PATH_COEF[n]
    return math.sqrt(acc)


@njit(cache=True, nogil=True, error_model="numpy")
def arc_tip_path_length(theta: float) -> float:
    """Signed length / l of the path the arc's tip travels as the bend goes 0 -> theta."""
    half = 0.5 * theta
    acc = 0.0
    for k in range(_GL_X.size):
        acc += _GL_W[k] * arc_tip_speed(half * (_GL_X[k] + 1.0))
    return acc * half


@njit(cache=True, nogil=True, error_model="numpy")
def tip_path(theta: float, kin: int, length: float, r_e: float) -> float:
    """X(theta) [m]: the tip coordinate whose increments are the protocol's x_e."""
    if kin == KIN_ARC_PATH:
        return length * arc_tip_path_length(theta)
    if kin == KIN_PAPER:
        # Eq. (10): dtheta/dx_e = 1/(r sin theta), r = l/theta  =>  x_e = l Si(theta) + const.
        return length * sine_integral(theta)
    if kin == KIN_ARC_TIP:
        if abs(theta) < _SMALL_ANGLE:
            return length * 0.5 * theta
        h = math.sin(0.5 * theta)
        return length * 2.0 * h * h / theta  # l (1 - cos theta) / theta
    return r_e * theta


@njit(cache=True, nogil=True, error_model="numpy")
def tip_rate(theta: float, kin: int, length: float, r_e: float) -> float:
    """dX/dtheta [m/rad]: r sin(theta) for the paper's kinematics."""
    if kin == KIN_ARC_PATH:
        return length * arc_tip_speed(theta)
    if kin == KIN_PAPER:
        if abs(theta) < _SMALL_ANGLE:
            return length
        return length * math.sin(theta) / theta  # Eq. (10): r sin(theta), r = l/theta
    if kin == KIN_ARC_TIP:
        if abs(theta) < _SMALL_ANGLE:
            return length * 0.5
        h = math.sin(0.5 * theta)
        return length * (theta * math.sin(theta) - 2.0 * h * h) / (theta * theta)
    return r_e


@njit(cache=True, nogil=True, error_model="numpy")
def solve_angle(target: float, guess: float, kin: int, length: float, r_e: float,
                theta_max: float) -> float:
    """theta with X(theta) = target, by Newton's method safeguarded with bisection."""
    if kin == KIN_LEVER:
        return target / r_e
    lo, hi = -theta_max, theta_max
    th = min(max(guess, lo), hi)
    for _ in range(_NEWTON_MAXITER):
        f = tip_path(th, kin, length, r_e) - target
        if f == 0.0:
            return th
        if f > 0.0:
            hi = th
        else:
            lo = th
        new = th - f / tip_rate(th, kin, length, r_e)
        if not (lo <= new <= hi):
            new = 0.5 * (lo + hi)
        if abs(new - th) <= _NEWTON_STEP_TOL * (1.0 + abs(th)):
            return new
        th = new
    return th


@njit(cache=True, nogil=True, error_model="numpy")
def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@njit(cache=True, nogil=True, error_model="numpy")
def seated_step(q: float, s: float, m: float, k_e: float, l_kin: float, l_static: float,
                l_return: float):
    """One step of the seated scale element. Returns (Q, s, m, state, flank)."""
    q_tr = k_e * (q - s)
    d = _sign(s) if s != 0.0 else _sign(q_tr)
    if d == 0.0:
        return 0.0, s, 0.0, STICK, 0.0
    f = d * q_tr
    up = l_kin if m == d else l_static
    if f > up and not math.isinf(l_kin):  # ride up the flank (Eq. 4: i > 0)
        if l_kin >= f:  # |C(v)| > mu_s: the kinetic limit is above the trial force, so stick
            return q_tr, s, 0.0, STICK, d
        big_q = d * l_kin
        return big_q, q - big_q / k_e, d, RIDE_UP, d
    if s != 0.0 and f < l_return:  # slide back toward the seat
        big_q = d * l_return
        s_new = q - big_q / k_e
        if s_new * d > 0.0:
            return big_q, s_new, -d, SLIDE_DOWN, d
        # The teeth cannot pass below their seat: reseat, then resolve the step on the seat,
        # still moving in -d (so the opposite flank, if it is loaded, is already slipping).
        m = -d
        q_tr = k_e * q
        d = _sign(q_tr)
        if d == 0.0:
            return 0.0, 0.0, 0.0, STICK, 0.0
        f = d * q_tr
        up = l_kin if m == d else l_static
        if f > up and not math.isinf(l_kin) and l_kin < f:
            big_q = d * l_kin
            return big_q, q - big_q / k_e, d, RIDE_UP, d
        return q_tr, 0.0, 0.0, STICK, d
    return q_tr, s, 0.0, STICK, d


# The bending kinematics' state between windows of samples: theta at the last four samples.
N_KIN_CARRY = 4


@njit(cache=True, nogil=True, error_model="numpy")
def bending_kinematics(c, x, theta, rate):
    """theta(x_e) [rad] and dx_e/dtheta [m/rad] over the protocol (Eq. 10, exact inverse).

    A pass of its own: each step's Newton solve starts from the last ones, a serial chain that
    depends only on the geometry and the protocol, so callers can cache it across wire
    tensions, friction and stiffness changes.
    """
    carry = np.full(N_KIN_CARRY, c[C_THETA0])
    kinematics_steps(c, x, 0, carry, theta, rate)


@njit(cache=True, nogil=True, error_model="numpy")
def kinematics_steps(c, x, n0, carry, theta, rate):
    """:func:`bending_kinematics` over samples n0 .. n0 + theta.size - 1 of the protocol ``x``,
    written from index 0 of ``theta`` and ``rate``; ``carry`` (theta at the four samples
    before n0, all theta_0 at the start) is updated, so windows in turn give the whole pass."""
    kin, length, r_e = int(c[C_KIN]), c[C_L], c[C_R_E]
    theta_0, theta_max = c[C_THETA0], c[C_THETA_MAX]
    x0_path = tip_path(theta_0, kin, length, r_e)
    th, th_1, th_2, th_3 = carry[0], carry[1], carry[2], carry[3]  # theta 0 to 3 steps back
    for k in range(theta.size):
        n = n0 + k
        # Cubic extrapolation of theta: on a smooth protocol Newton then needs one step.
        guess = 4.0 * (th + th_2) - 6.0 * th_1 - th_3 if n >= 4 else th
        th_3 = th_2
        th_2 = th_1
        th_1 = th
        th = solve_angle(x0_path + x[n], guess, kin, length, r_e, theta_max)
        theta[k] = th
    for k in range(theta.size):
        rate[k] = tip_rate(theta[k], kin, length, r_e)
    carry[0], carry[1], carry[2], carry[3] = th, th_1, th_2, th_3


# A run's state between windows of samples (:func:`run_steps`): the slider's offset s and its
# last slip m, the previous sample's state, whether the loading branch broke, the forces one and
# two samples back, the largest |force| so far, and the loading branch's least-squares sums.
R_S, R_M, R_STATE, R_BROKE, R_F_PREV, R_F_PREV2, R_PEAK = 0, 1, 2, 3, 4, 5, 6
R_SUMS = 7
N_CARRY = R_SUMS + N_SUMS


@njit(cache=True, nogil=True, error_model="numpy")
def run_design(c, tensions, x, xdot, theta_arr, rate_arr, turn, store, out_sc, out_state,
               out_ind, out_offset, out_spring, out_module, metrics):
    """Integrate one design over the protocol for each wire tension in ``tensions``.

    ``c``: coefficient row; ``tensions[r]``: effective wire tension of run r [N];
    ``x``, ``xdot``: protocol displacement [m] and rate [m/s]; ``theta_arr``, ``rate_arr``: the
    bending kinematics from :func:`bending_kinematics` (unused in tension); ``turn``: last index
    of the first loading branch. With ``store`` the per-step outputs are written (scale force
    [N], state, Eq. (4) indicator [N] and slider offset s per run; spring and module force
    [N] shared);
    ``metrics[r, :]`` is always written.
    """
    carry = np.empty((tensions.size, N_CARRY))
    start_runs(carry, metrics)
    run_steps(c, tensions, x, xdot, theta_arr, rate_arr, turn, store, out_sc, out_state,
              out_ind, out_offset, out_spring, out_module, metrics, carry, 0, x.size)
    finish_runs(carry, x, metrics)


@njit(cache=True, nogil=True, error_model="numpy")
def start_runs(carry, metrics):
    """The state and metrics (one row per run) before the protocol's first sample."""
    for r in range(carry.shape[0]):
        for j in range(N_CARRY):
            carry[r, j] = 0.0
        carry[r, R_PEAK] = -1.0
        for j in range(N_METRICS):
            metrics[r, j] = math.nan
        metrics[r, M_LOOP] = 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def run_steps(c, tensions, x, xdot, theta_arr, rate_arr, turn, store, out_sc, out_state,
              out_ind, out_offset, out_spring, out_module, metrics, carry, n0, n1):
    """:func:`run_design`'s samples n0 .. n1 - 1 of the protocol ``x``, ``xdot``, from the state
    ``carry`` (updated); the kinematics and the stored outputs are the window's, from index 0.
    """
    n_runs = tensions.size
    case = int(c[C_CASE])
    lever, k_e, k_spring = c[C_LEVER], c[C_K_E], c[C_K_SPRING]
    sin_a, cos_a = c[C_SIN_A], c[C_COS_A]
    mu_s, mu_c, v_0, sigma_s = c[C_MU_S], c[C_MU_C], c[C_V0], c[C_SIGMA_S]
    v_scale, cb = c[C_V_SCALE], c[C_CB]
    ret_mode, law = int(c[C_RETURN]), int(c[C_LAW])
    length, theta_0 = c[C_L], c[C_THETA0]
    r_e, arm_mode, k_b, sigma_b = c[C_R_E], int(c[C_ARM]), c[C_K_B], c[C_SIGMA_B]

    g_static = flank_ratio(mu_s, sin_a, cos_a)  # Eq. (7) at C = mu_s

    for n in range(n0, n1):
        k = n - n0  # the window's index
        xn, vn = x[n], xdot[n]
        # --- kinematics -------------------------------------------------------------------------
        if case == TENSION:
            q, qd, arm_inv = xn, vn, 1.0
        else:
            theta = theta_arr[k]
            rate = rate_arr[k]  # dx_e/dtheta
            qd = vn / rate  # Eq. (10): dtheta/dt = (dx_e/dt) / (r sin theta)
            q = theta - theta_0
            if arm_mode == ARM_WORK:
                arm_inv = 1.0 / rate
            elif arm_mode == ARM_R:
                arm_inv = theta / length  # Eq. (18) as printed: f_e = tau_e / r, r = l/theta
            else:
                arm_inv = 1.0 / r_e
        # --- friction (shared by the runs) -----------------------------------------------------
        c_mag = stribeck(abs(v_scale * qd), mu_s, mu_c, v_0, sigma_s)  # Eq. (6)/(15)
        g_kin = flank_ratio(c_mag, sin_a, cos_a)  # Eq. (7), riding up
        g_cone = flank_ratio(-c_mag, sin_a, cos_a)  # Eq. (7) with C reversed
        # --- spring and module -----------------------------------------------------------------
        tau_spring = k_spring * q  # Eq. (9) f_s = k_s dl, or Eq. (17) tau_s = k dtheta
        f_spring = tau_spring * arm_inv
        if case == TENSION:
            f_module = 0.0
            tau_module = 0.0
        else:
            # Eq. (20): tau_B = arm k_B x_e + sigma_B dtheta/dt, so f_B = k_B x_e + sigma_B qd/arm
            f_module = k_b * xn + sigma_b * qd * arm_inv
            tau_module = f_module / arm_inv if arm_inv != 0.0 else 0.0
        if store:
            out_spring[k] = f_spring
            out_module[k] = f_module
        loading = n <= turn
        for r in range(n_runs):
            f_t = tensions[r]
            if f_t <= 0.0:  # unjammed: the element carries nothing, s follows q
                big_q, state, ind = 0.0, FREE, 0.0
                carry[r, R_S] = q
                carry[r, R_M] = 0.0
            elif law == LAW_SEATED:
                # an infinite ratio (a face locked at that coefficient) is an infinite limit
                # even when K f_t underflows to 0 (0 x inf would be NaN)
                l_kin = math.inf if math.isinf(g_kin) else lever * f_t * g_kin
                l_static = math.inf if math.isinf(g_static) else lever * f_t * g_static
                if ret_mode == RETURN_BACKLASH:
                    # the ride-up limit minus 2 f_Cb; where |C| > mu_s (sigma_s > 0) the
                    # static limit is the lower one, and a slide back starts from rest
                    # (docs/model.md, "The return limit when kinetic friction exceeds static")
                    l_return = min(l_kin, l_static) - 2.0 * cb * f_t
                else:
                    l_return = lever * f_t * g_cone
                q_tr = k_e * (q - carry[r, R_S])  # trial force before the step, for Eq. (4)
                big_q, s_new, m_new, state, _flank = seated_step(
                    q, carry[r, R_S], carry[r, R_M], k_e, l_kin, l_static, l_return)
                carry[r, R_S] = s_new
                carry[r, R_M] = m_new
                ind = slip_indicator(abs(q_tr) / lever, f_t, 1.0, mu_s, sin_a, cos_a)
            else:  # LAW_LITERAL: Eqs. (4), (5), (8)/(14), (16) as printed
                q_tr = k_e * (q - carry[r, R_S])
                d = _sign(qd)
                ind = slip_indicator(q_tr / lever, f_t, d, mu_s, sin_a, cos_a)  # Eq. (4)
                f_e_trial = q_tr + tau_spring + tau_module
                # the static limit: f_s = 2 r_eff f_t mu_s / d_s; tau_s = r_eff f_t mu_s
                f_s_limit = lever * f_t * mu_s
                stick = d * ind <= 0.0 or abs(f_e_trial) <= f_s_limit - 2.0 * cb * f_t
                g = g_kin if d > 0.0 else g_cone  # Eq. (7) with C = sgn(dq/dt) |C|
                if stick or math.isinf(g):
                    big_q, state = q_tr, STICK
                else:
                    big_q = lever * f_t * g  # Eq. (8): f_sc = 2 f_j r_eff / d_s
                    carry[r, R_S] = q - big_q / k_e  # Eq. (5): l_c0 = l_s - f_sc / k
                    state = RIDE_UP if d * big_q > 0.0 else SLIDE_DOWN
            f_sc = big_q * arm_inv
            f_total = f_sc + f_spring + f_module
            if store:
                out_sc[r, k] = f_sc
                out_state[r, k] = state
                out_ind[r, k] = ind
                out_offset[r, k] = carry[r, R_S]
            # --- metrics (MODEL.md section 8) --------------------------------------------------
            a = abs(f_total)
            if a > carry[r, R_PEAK]:
                carry[r, R_PEAK] = a
                metrics[r, M_PEAK_F] = f_total
                metrics[r, M_PEAK_X] = xn
            if n == 0:
                metrics[r, M_START_F] = f_total
            else:
                metrics[r, M_LOOP] += 0.5 * (f_total + carry[r, R_F_PREV]) * (xn - x[n - 1])
                if metrics[r, M_BREAK_INDEX] == n - 1:  # (False while NaN: no break yet)
                    metrics[r, M_BREAK_NEXT_STEP] = f_total - carry[r, R_F_PREV]
            if loading:
                slipping = state not in (STICK, FREE)
                was_slipping = carry[r, R_STATE] not in (STICK, FREE)
                if slipping and not was_slipping and carry[r, R_BROKE] == 0.0 and n > 0:
                    carry[r, R_BROKE] = 1.0
                    metrics[r, M_BREAK_F] = f_total
                    metrics[r, M_BREAK_X] = xn
                    metrics[r, M_BREAK_INDEX] = n
                    metrics[r, M_BREAK_STEP] = (carry[r, R_F_PREV] - carry[r, R_F_PREV2]
                                                if n > 1 else 0.0)
                off = R_SUMS + (PLASTIC_SUMS if carry[r, R_BROKE] != 0.0 else ELASTIC_SUMS)
                dx = xn - x[0]
                df = f_total - metrics[r, M_START_F]
                carry[r, off + S_COUNT] += 1.0
                carry[r, off + S_X] += dx
                carry[r, off + S_F] += df
                carry[r, off + S_XX] += dx * dx
                carry[r, off + S_XF] += dx * df
            carry[r, R_STATE] = state
            carry[r, R_F_PREV2] = carry[r, R_F_PREV]
            carry[r, R_F_PREV] = f_total


@njit(cache=True, nogil=True, error_model="numpy")
def finish_runs(carry, x, metrics):
    """The metrics that need the whole protocol (end force, slopes, secant), once it has run."""
    for r in range(carry.shape[0]):
        metrics[r, M_END_F] = carry[r, R_F_PREV]
        sums = carry[r, R_SUMS:]
        metrics[r, M_K_EL] = _branch_slope(sums, ELASTIC_SUMS)
        metrics[r, M_K_PL] = _branch_slope(sums, PLASTIC_SUMS)
        dx_peak = metrics[r, M_PEAK_X] - x[0]
        if dx_peak != 0.0:
            k_sec = (metrics[r, M_PEAK_F] - metrics[r, M_START_F]) / dx_peak
            # a subnormal stroke can overflow the quotient: then no secant exists
            metrics[r, M_K_SEC] = k_sec if math.isfinite(k_sec) else math.nan


@njit(cache=True, nogil=True, error_model="numpy")
def _branch_slope(sums, off):
    """The least-squares slope of the branch whose sums start at ``sums[off]``."""
    return _slope(sums[off + S_COUNT], sums[off + S_X], sums[off + S_F], sums[off + S_XX],
                  sums[off + S_XF])


@njit(cache=True, nogil=True, error_model="numpy")
def _slope(n, sx, sy, sxx, sxy):
    """Least-squares slope from running sums; NaN with fewer than 2 distinct points."""
    if n < 2.0:
        return math.nan
    den = n * sxx - sx * sx
    if not den > _DEGENERATE_SPREAD * n * sxx:  # all x (nearly) equal: no slope exists
        return math.nan
    slope = (n * sxy - sx * sy) / den
    return slope if math.isfinite(slope) else math.nan  # overflow from a subnormal stroke


@njit(cache=True, nogil=True, error_model="numpy")
def run_serial(coef, tensions, x, xdot, theta, rate, turn, store, out_sc, out_state, out_ind,
               out_offset, out_spring, out_module, metrics):
    """All designs, one after another; ``theta``/``rate`` rows are the designs' kinematics."""
    for i in range(coef.shape[0]):
        run_design(coef[i], tensions[i], x, xdot, theta[i], rate[i], turn, store, out_sc[i],
                   out_state[i], out_ind[i], out_offset[i], out_spring[i], out_module[i],
                   metrics[i])


# Windows of samples (scalejam_core._engine.run_band): every design advances through the
# protocol a window at a time, its state carried between windows, so that what one window
# stores is bounded by the window, not by the protocol.


@njit(cache=True, nogil=True, error_model="numpy")
def start_rows(carry, metrics):
    """:func:`start_runs` of each design: ``carry`` (m, r, N_CARRY), ``metrics`` (m, r, ...)."""
    for i in range(carry.shape[0]):
        start_runs(carry[i], metrics[i])


@njit(cache=True, nogil=True, error_model="numpy")
def run_window(coef, tensions, x, xdot, theta, rate, turn, out_sc, out_state, out_ind,
               out_offset, out_spring, out_module, metrics, carry, n0, n1):
    """:func:`run_serial` over samples n0 .. n1 - 1 alone, from each design's state in ``carry``;
    ``theta``/``rate`` rows and the outputs are the window's."""
    for i in range(coef.shape[0]):
        run_steps(coef[i], tensions[i], x, xdot, theta[i], rate[i], turn, True, out_sc[i],
                  out_state[i], out_ind[i], out_offset[i], out_spring[i], out_module[i],
                  metrics[i], carry[i], n0, n1)


@njit(cache=True, nogil=True, error_model="numpy")
def finish_rows(carry, x, metrics):
    """:func:`finish_runs` of each design, after the last window."""
    for i in range(carry.shape[0]):
        finish_runs(carry[i], x, metrics[i])


@njit(cache=True, nogil=True, error_model="numpy")
def kinematics_window(coef, x, n0, carry, theta, rate):
    """:func:`kinematics_steps` of each coefficient row over the window starting at n0."""
    for j in range(coef.shape[0]):
        kinematics_steps(coef[j], x, n0, carry[j], theta[j], rate[j])


@njit(cache=True, nogil=True, error_model="numpy")
def _metrics_row(i, coef, tensions, x, xdot, theta_table, rate_table, kin_row, turn, metrics):
    """Metrics of design ``i``: its kinematics from row ``kin_row[i]`` of the tables, or
    computed here when ``kin_row[i] < 0`` (tension designs never read them)."""
    n_runs = tensions.shape[1]
    e2 = np.empty((n_runs, 0))
    e2i = np.empty((n_runs, 0), dtype=np.int8)
    e1 = np.empty(0)
    if coef[i, C_CASE] == BENDING and kin_row[i] < 0:
        theta = np.empty(x.size)
        rate = np.empty(x.size)
        bending_kinematics(coef[i], x, theta, rate)
        run_design(coef[i], tensions[i], x, xdot, theta, rate, turn, False, e2, e2i, e2, e2, e1,
                   e1, metrics[i])
    else:
        row = max(kin_row[i], 0)
        run_design(coef[i], tensions[i], x, xdot, theta_table[row], rate_table[row], turn,
                   False, e2, e2i, e2, e2, e1, e1, metrics[i])


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def run_parallel(coef, tensions, x, xdot, theta_table, rate_table, kin_row, turn, metrics):
    """Metrics only, designs spread over the cores (see :func:`_metrics_row`)."""
    for i in prange(coef.shape[0]):
        _metrics_row(i, coef, tensions, x, xdot, theta_table, rate_table, kin_row, turn, metrics)


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def kinematics_table(coef, x, theta_table, rate_table):
    """Row j of the tables: the bending kinematics of coefficient row j, rows in parallel."""
    for j in prange(coef.shape[0]):
        bending_kinematics(coef[j], x, theta_table[j], rate_table[j])


# Entry points of the array path (scalejam_core._engine, for scalejam_core.batch) ------------------


@njit(cache=True, nogil=True, error_model="numpy")
def run_rows(coef, tensions, x, xdot, theta_table, rate_table, kin_row, turn, metrics):
    """:func:`run_parallel` on the calling thread alone, outside numba's threading layer.

    For a Dask worker whose share of the cores is one thread: several of them may run at once
    in one process (``nogil``), whatever threading layer numba has.
    """
    for i in range(coef.shape[0]):
        _metrics_row(i, coef, tensions, x, xdot, theta_table, rate_table, kin_row, turn, metrics)


@njit(cache=True, nogil=True, error_model="numpy")
def stroke_limits(coef, x_lo, x_hi):
    """Row i: the open range (x_lo, x_hi) [m] of protocol displacement that keeps the bending
    angle of coefficient row i inside its kinematics' domain (``_engine.check_stroke``)."""
    for i in range(coef.shape[0]):
        kin, length, r_e = int(coef[i, C_KIN]), coef[i, C_L], coef[i, C_R_E]
        x0 = tip_path(coef[i, C_THETA0], kin, length, r_e)
        reach = tip_path(coef[i, C_THETA_MAX], kin, length, r_e)
        x_lo[i] = -reach - x0
        x_hi[i] = reach - x0
