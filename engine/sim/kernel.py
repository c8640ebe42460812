"""The one implementation of the simulator: MMG forces, fitted polynomial hulls, rigid-body
equations, the fixed-step integrator and the manoeuvre logic (rudder ramp, zig-zag reversal,
divergence limits).  Compiled by numba when present (engine/sim/_jit.py), plain Python otherwise;
everything else in the package calls these functions (docs/mmg_model.md, docs/manoeuvres.md).

Inputs are namedtuples: `params.SHIP_PARAMS` (the ship's fields by name) and `KernelModel`, which
says which hull acts and holds the mass matrix:

    (m + m_x) udot - m_vr v r - x_G m r^2                      = X
    M_yy vdot + M_yr rdot + m_ur u r                           = Y     (general 3x3 mass matrix M)
    M_rv vdot + M_rr rdot + x_G m u r                          = N

with m_vr = m + m_y, m_ur = m + m_x for the MMG model (Yasukawa & Yoshimura 2015 eqs. 4-6) and
m_vr = m_ur = m for a fitted polynomial set, whose added-mass terms m_y v r, -m_x u r are absorbed
in the fitted Xvr, Yur (docs/identification.md#re-simulation); a set in the MMG form (speed
factors U, the mmg preset) has m_vr = m - Yvdot, m_ur = m - Xudot, as the MMG model.  X, Y, N
are hull + propeller + rudder + an optional harmonic external force F0 + FA sin(omega t) per DOF
(thesis §5.3 verification cases).

The MMG formulas are written in dimensional form (v'^2 U^2 = v^2 ...) so no division by U is
needed where the polynomial allows it (the cubic terms still go as 1/U: the model is not meant for
a ship at rest), and the rudder inflow so that J -> 0 is exact:

    u_P sqrt(1 + 8 K_T / (pi J^2)) = sqrt(u_P^2 + 8 K_T n^2 D^2 / pi)

(a known peer gets the bollard limit J = 0 dimensionally wrong).  Limits of validity: the K_T
polynomial is for forward thrust; astern motion (u < 0) is clamped to u_P = 0, K_T to >= 0, and
negative rps are rejected by the callers (a four-quadrant propeller model would be needed).
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from ._jit import jit

#: hull models
MMG_HULL, POLY_HULL = 0, 1

KernelModel = namedtuple("KernelModel", (
    "hull_kind",          # MMG_HULL | POLY_HULL
    "ship",               # params.SHIP_PARAMS
    "coef",               # (k,) polynomial coefficients (SI), POLY_HULL
    "eq",                 # (k,) int64: equation of each term, 0 X, 1 Y, 2 N
    "factors",            # (k, w) int64: factor indices into (u, |u|, v, |v|, r, |r|, U, 1/U), padded with -1
    "minv",               # (3, 3) inverse mass matrix (rigid body + added masses)
    "m_vr",               # kg: mass of the v r term in the surge equation
    "m_ur",               # kg: mass of the u r term in the sway equation
    "x_G",                # m: CG forward of midship in the rigid-body terms (0 for a fit made at the CG)
    "propeller_rudder",   # bool: add the MMG propeller and rudder forces
    "external",           # (7,) X0, Y0, N0 (N, N, N m), XA, YA, NA, omega (rad/s)
    "has_external",       # bool
), module=__name__)

#: columns of `evaluate`'s output
OUTPUTS = ("udot", "vdot", "rdot", "X_H", "X_P", "X_R", "Y_H", "Y_R", "N_H", "N_R", "thrust")

#: SHIP_PARAMS fields the forces do not read, and why (tests/test_kernel_parity.py checks the rest
#: are all read here, so a new ship field cannot be silently ignored)
NOT_FORCE_INPUTS = {
    "B": "hull contours and the added-mass priors only",
    "displacement": "the mass m is given or derived from it when the ship file is read",
    "C_b": "added-mass priors only",
    "I_zG": "enters through I_z (derived) and the mass matrix minv",
    "I_z": "enters through the mass matrix minv (models.py)",
    "x_G": "enters through KernelModel.x_G (0 for a set fitted at the CG) and minv",
    "m_x": "enters through minv and m_ur", "m_y": "enters through minv and m_vr", "J_z": "enters through minv",
    "rate": "steering-gear rate: passed to `run` by the controller",
    "max_angle": "rudder limit: checked by the controller",
}

_TINY_U = 1e-9   # m/s, guards divisions by U when the ship is at rest (= regression.terms.TINY_U)
_TINY_N = 1e-12  # rps


# ------------------------------------------------------------------------------------- forces
@jit(inline=True)
def mmg_hull(p, u, v, r):
    """MMG hull forces (X_H, Y_H, N_H) in N, N, N m: Yasukawa & Yoshimura (2015) eqs. 9-11."""
    L = p.L_pp
    q = 0.5 * p.rho * L * p.d
    U2 = u * u + v * v
    U = max(math.sqrt(U2), _TINY_U)
    rL = r * L
    X = q * (-p.R0 * U2 + p.X_vv * v * v + p.X_vr * v * rL + p.X_rr * rL * rL + p.X_vvvv * v ** 4 / (U * U))
    v2, r2 = v * v, rL * rL
    Y = q * ((p.Y_v * v + p.Y_r * rL) * U
             + (p.Y_vvv * v2 * v + p.Y_vvr * v2 * rL + p.Y_vrr * v * r2 + p.Y_rrr * r2 * rL) / U)
    N = q * L * ((p.N_v * v + p.N_r * rL) * U
                 + (p.N_vvv * v2 * v + p.N_vvr * v2 * rL + p.N_vrr * v * r2 + p.N_rrr * r2 * rL) / U)
    return X, Y, N


@jit(inline=True)
def propeller_rudder(p, u, v, r, delta, n):
    """Propeller and rudder forces (X_P, X_R, Y_R, N_R, thrust) in N / N m.

    Yasukawa & Yoshimura (2015) eqs. 13-16 (propeller, with the C1/C2 wake correction) and
    17-28 (rudder); docs/mmg_model.md.
    """
    L, rho, D = p.L_pp, p.rho, p.D_P
    U = max(math.sqrt(u * u + v * v), _TINY_U)
    beta = math.atan2(-v, u)
    r_p = r * L / U
    beta_P = beta - p.x_P * r_p
    C2 = p.C2_pos if beta_P > 0 else p.C2_neg
    one_minus_wP = (1.0 - p.w_P0) * (1.0 + (1.0 - math.exp(-p.C1 * abs(beta_P))) * (C2 - 1.0))
    u_P = max(u, 0.0) * one_minus_wP                   # astern motion clamped (module doc)
    J = u_P / (max(n, _TINY_N) * D)
    # beyond K_T = 0 the forward-thrust polynomial would brake the ship: clamp at 0 (no thrust),
    # which is also the continuous n -> 0 limit
    K_T = max(p.k0 + p.k1 * J + p.k2 * J * J, 0.0)
    thrust = rho * n * n * D ** 4 * K_T
    X_P = (1.0 - p.t_P) * thrust
    eta = D / p.H_R
    slip = math.sqrt(max(u_P * u_P + 8.0 * K_T * n * n * D ** 2 / math.pi, 0.0))   # exact at J = 0
    u_R = p.epsilon * math.sqrt(eta * (u_P + p.kappa * (slip - u_P)) ** 2 + (1.0 - eta) * u_P * u_P)
    beta_R = beta - p.l_R * r_p
    gamma_R = p.gamma_R_neg if beta_R < 0 else p.gamma_R_pos
    v_R = U * gamma_R * beta_R
    alpha_R = delta - math.atan2(v_R, u_R)
    F_N = 0.5 * rho * p.A_R * (u_R * u_R + v_R * v_R) * p.f_alpha * math.sin(alpha_R)
    cd = math.cos(delta)
    return (X_P, -(1.0 - p.t_R) * F_N * math.sin(delta), -(1.0 + p.a_H) * F_N * cd,
            -(p.x_R + p.a_H * p.x_H) * L * F_N * cd, thrust)


@jit(inline=True)
def factor_values(u, v, r):
    """Values of the factor indices of `poly_hull` (KernelModel.factors) at (u, v, r)."""
    U = math.sqrt(u * u + v * v)
    return (u, abs(u), v, abs(v), r, abs(r), U, 1.0 / max(U, _TINY_U))


@jit(inline=True)
def term_value(m, k, vals):
    """The regressor of term k (its coefficient excluded) from `factor_values`."""
    term = 1.0
    for j in range(m.factors.shape[1]):
        f = m.factors[k, j]
        if f < 0:
            break
        term = term * vals[f]
    return term


@jit(inline=True)
def poly_hull(m, u, v, r):
    """Hull forces of a fitted polynomial set: sum of coef * product of its factors, per equation.

    Factor indices (KernelModel.factors): 0 u, 1 |u|, 2 v, 3 |v|, 4 r, 5 |r|, 6 U = sqrt(u^2 + v^2),
    7 1/U (guarded at rest by _TINY_U like the MMG hull: the terms of the mmg set are v^3/U, v^4/U^2,
    ... which vanish with U, except r^k/U, which is not meant for a ship at rest either)."""
    vals = factor_values(u, v, r)
    F0, F1, F2 = 0.0, 0.0, 0.0
    for k in range(m.coef.shape[0]):
        term = m.coef[k]
        for j in range(m.factors.shape[1]):
            f = m.factors[k, j]
            if f < 0:
                break
            term = term * vals[f]
        e = m.eq[k]
        if e == 0:
            F0 = F0 + term
        elif e == 1:
            F1 = F1 + term
        else:
            F2 = F2 + term
    return F0, F1, F2


@jit(inline=True)
def hull(m, u, v, r):
    if m.hull_kind == MMG_HULL:
        return mmg_hull(m.ship, u, v, r)
    return poly_hull(m, u, v, r)


@jit(inline=True)
def solve(m, t, u, v, r, X, Y, N):
    """Accelerations (udot, vdot, rdot) from total forces X, Y, N (module docstring)."""
    if m.has_external:
        e = m.external
        s = math.sin(e[6] * t)
        X, Y, N = X + e[0] + e[3] * s, Y + e[1] + e[4] * s, N + e[2] + e[5] * s
    mass, xG = m.ship.m, m.x_G
    FX = X + m.m_vr * v * r + xG * mass * r * r
    FY = Y - m.m_ur * u * r
    FN = N - xG * mass * u * r
    a = m.minv
    return (a[0, 0] * FX + a[0, 1] * FY + a[0, 2] * FN,
            a[1, 0] * FX + a[1, 1] * FY + a[1, 2] * FN,
            a[2, 0] * FX + a[2, 1] * FY + a[2, 2] * FN)


@jit(inline=True)
def accelerations(m, t, u, v, r, delta, n):
    X, Y, N = hull(m, u, v, r)
    if m.propeller_rudder:
        X_P, X_R, Y_R, N_R, _ = propeller_rudder(m.ship, u, v, r, delta, n)
        X, Y, N = X + X_P + X_R, Y + Y_R, N + N_R
    return solve(m, t, u, v, r, X, Y, N)


@jit
def evaluate(m, t, u, v, r, delta, n, out):
    """Accelerations and force components at every sample of 1-d arrays into out[:, OUTPUTS]."""
    for i in range(u.shape[0]):
        X_H, Y_H, N_H = hull(m, u[i], v[i], r[i])
        X_P, X_R, Y_R, N_R, T = 0.0, 0.0, 0.0, 0.0, 0.0
        if m.propeller_rudder:
            X_P, X_R, Y_R, N_R, T = propeller_rudder(m.ship, u[i], v[i], r[i], delta[i], n[i])
        ud, vd, rd = solve(m, t[i], u[i], v[i], r[i], X_H + X_P + X_R, Y_H + Y_R, N_H + N_R)
        out[i, 0], out[i, 1], out[i, 2] = ud, vd, rd
        out[i, 3], out[i, 4], out[i, 5], out[i, 6] = X_H, X_P, X_R, Y_H
        out[i, 7], out[i, 8], out[i, 9], out[i, 10] = Y_R, N_H, N_R, T


@jit
def propeller_rudder_on(p, u, v, r, delta, n, out):
    """`propeller_rudder` at every sample of 1-d arrays into out[:, (X_P, X_R, Y_R, N_R, thrust)]."""
    for i in range(u.shape[0]):
        X_P, X_R, Y_R, N_R, T = propeller_rudder(p, u[i], v[i], r[i], delta[i], n[i])
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4] = X_P, X_R, Y_R, N_R, T


# ---------------------------------------------------------------------------- integration
@jit(inline=True)
def rudder_angle(mode, d0, cmd, rate, tau, ts, ds):
    """Rudder angle (rad): mode 0 = the steering gear moving from d0 towards cmd at `rate` for
    tau s (exact rate-limited ramp); mode 1 = the schedule (ts, ds) at absolute time tau."""
    if mode == 1:
        return np.interp(tau, ts, ds)
    step = rate * tau
    diff = cmd - d0
    if abs(diff) <= step:
        return cmd
    return d0 + step if diff > 0 else d0 - step


@jit(inline=True)
def _deriv(m, t, s, delta, n, out):
    ud, vd, rd = accelerations(m, t, s[3], s[4], s[5], delta, n)
    c, sn = math.cos(s[2]), math.sin(s[2])
    out[0] = s[3] * c - s[4] * sn
    out[1] = s[3] * sn + s[4] * c
    out[2] = s[5]
    out[3], out[4], out[5] = ud, vd, rd


@jit
def step(m, euler, t, s, dt, mode, d0, cmd, rate, t_r0, ts, ds, n, out, w):
    """One RK4 (or Euler) step of length dt from time t into `out`; the rudder at t + tau is
    rudder_angle(mode, d0, cmd, rate, t + tau - t_r0 | absolute time for a schedule).  w: (5, 6)."""
    k1, k2, k3, k4, tmp = w[0], w[1], w[2], w[3], w[4]
    off = t - t_r0 if mode == 0 else t
    _deriv(m, t, s, rudder_angle(mode, d0, cmd, rate, off, ts, ds), n, k1)
    if euler:
        for i in range(6):
            out[i] = s[i] + dt * k1[i]
        return
    h2 = 0.5 * dt
    for i in range(6):
        tmp[i] = s[i] + h2 * k1[i]
    dh = rudder_angle(mode, d0, cmd, rate, off + h2, ts, ds)
    _deriv(m, t + h2, tmp, dh, n, k2)
    for i in range(6):
        tmp[i] = s[i] + h2 * k2[i]
    _deriv(m, t + h2, tmp, dh, n, k3)
    for i in range(6):
        tmp[i] = s[i] + dt * k3[i]
    _deriv(m, t + dt, tmp, rudder_angle(mode, d0, cmd, rate, off + dt, ts, ds), n, k4)
    for i in range(6):
        out[i] = s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@jit
def advance(m, euler, t, s, dt, mode, d0, cmd, rate, t_r0, ts, ds, n, out, w, tmp):
    """`step` over [t, t + dt], split where the steering gear reaches its command inside the step:
    the rudder angle has a kink there, and an RK4 step across it would be only 2nd-order accurate.
    tmp: (6,) work array."""
    if mode == 0 and rate > 0:
        t_end = abs(cmd - d0) / rate - (t - t_r0)      # time after t at which the ramp ends
        if 1e-12 * dt < t_end < dt * (1.0 - 1e-12):
            step(m, euler, t, s, t_end, mode, d0, cmd, rate, t_r0, ts, ds, n, tmp, w)
            step(m, euler, t + t_end, tmp, dt - t_end, 0, cmd, cmd, rate, t + t_end, ts, ds, n, out, w)
            return
    step(m, euler, t, s, dt, mode, d0, cmd, rate, t_r0, ts, ds, n, out, w)


@jit
def hermite_root(g0, g1, dg0, dg1, dt):
    """Root in [0, dt] of the cubic Hermite interpolant of g (values and slopes at both ends);
    bisection: robust, and cheap since it runs once per zig-zag reversal."""
    lo, hi = 0.0, dt
    for _ in range(60):
        tau = 0.5 * (lo + hi)
        x = tau / dt
        g = ((2 * x**3 - 3 * x**2 + 1) * g0 + (x**3 - 2 * x**2 + x) * dt * dg0 + (-2 * x**3 + 3 * x**2) * g1
             + (x**3 - x**2) * dt * dg1)
        if (g < 0) == (g0 < 0):
            lo = tau
        else:
            hi = tau
    return 0.5 * (lo + hi)


@jit
def divergence(s, U_ref):
    """(code, value): 0 plausible; 1 non-finite; 2 speed > 3 U_ref; 3 |v| > 1.5 U_ref."""
    for i in range(6):
        if not math.isfinite(s[i]):
            return 1, 0.0
    U = math.sqrt(s[3] * s[3] + s[4] * s[4])
    if U > 3.0 * U_ref:
        return 2, U
    if abs(s[4]) > 1.5 * U_ref:
        return 3, s[4]
    return 0, 0.0


@jit
def run(m, euler, state0, delta0, delta_cmd, rps, sign, amp, switch, late, stop_heading, max_rev, ts, ds, ns,
        sched, rate_limited, rate, dt, n_steps, t0_s, U_ref):
    """Integrate a manoeuvre; returns (states, deltas, n_values, rows, reversal_times, n_rev, code, value).

    Controls: a rudder command `delta_cmd` reached at the steering-gear `rate` (turning circle,
    acceleration), reversed to -sign * amp whenever the heading change sign * (psi - psi0) reaches
    `switch` (zig-zag; the crossing is located inside the step on the cubic Hermite of the heading,
    and a step is split where the rudder ramp ends, so the result converges with the integrator's
    order); or a schedule (ts, ds, ns) of rudder and
    rps (sched = 1; rate_limited: ds is a command passed through the steering gear).
    late[k] (rad, >= 0): reversal k happens when the heading change reaches switch + late[k] (a
    measured steering execution; the last value holds for later reversals; zeros: nominal).
    switch <= 0: no zig-zag; stop_heading <= 0: no heading stop; max_rev <= 0: no reversal stop.
    code: 0 ok, 1 non-finite, 2 speed, 3 sway (`divergence`; value = the offending number).
    """
    states = np.empty((n_steps + 1, 6))
    deltas = np.empty(n_steps + 1)
    nvals = np.empty(n_steps + 1)
    rev = np.empty(n_steps + 1)   # at most one reversal per step
    n_rev = 0
    s = state0.copy()
    states[0] = s
    delta = delta0
    n_now = rps
    deltas[0] = delta
    nvals[0] = n_now
    psi0 = s[2]
    new = np.empty(6)
    mid = np.empty(6)
    w = np.empty((5, 6))
    tmp = np.empty(6)
    rows = 1
    code = 0
    value = 0.0
    for k in range(n_steps):
        t = k * dt
        if sched == 1:
            n_now = np.interp(t0_s + t, ts, ns)
            if rate_limited:
                mode, d0, cmd = 0, delta, np.interp(t0_s + t + dt, ts, ds)
            else:
                mode, d0, cmd = 1, 0.0, 0.0
        else:
            mode, d0, cmd = 0, delta, delta_cmd
        tr0 = t0_s + t
        advance(m, euler, t0_s + t, s, dt, mode, d0, cmd, rate, tr0, ts, ds, n_now, new, w, tmp)
        new_delta = rudder_angle(mode, d0, cmd, rate, dt if mode == 0 else t0_s + t + dt, ts, ds)
        if switch > 0:
            sw = switch + late[min(n_rev, late.shape[0] - 1)]
            g0 = sign * (s[2] - psi0) - sw
            g1 = sign * (new[2] - psi0) - sw
            if g0 < 0 <= g1:
                # reversal inside this step: integrate to the crossing, reverse the command, go on
                tau = hermite_root(g0, g1, sign * s[5], sign * new[5], dt)
                if tau > 0:
                    advance(m, euler, t0_s + t, s, tau, mode, d0, cmd, rate, tr0, ts, ds, n_now, mid, w, tmp)
                else:
                    mid[:] = s
                d_mid = rudder_angle(mode, d0, cmd, rate, tau, ts, ds)
                sign = -sign
                delta_cmd = sign * amp
                if dt - tau > 0:
                    advance(m, euler, t0_s + t + tau, mid, dt - tau, 0, d_mid, delta_cmd, rate, t0_s + t + tau,
                            ts, ds, n_now, new, w, tmp)
                else:
                    new[:] = mid
                new_delta = rudder_angle(0, d_mid, delta_cmd, rate, dt - tau, ts, ds)
                if n_rev < rev.shape[0]:
                    rev[n_rev] = t + tau
                n_rev += 1
        code, value = divergence(new, U_ref)
        if code != 0:
            break
        s[:] = new
        delta = new_delta
        states[rows] = s
        deltas[rows] = delta
        nvals[rows] = n_now
        rows += 1
        if stop_heading > 0 and abs(s[2] - psi0) >= stop_heading:
            break
        if switch > 0 and max_rev > 0 and n_rev >= max_rev:
            break
    return states, deltas, nvals, rows, rev, min(n_rev, rev.shape[0]), code, value
