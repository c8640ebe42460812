"""Compiled (numba) twin of the fixed-step integration loop in simulate.py.

The same algorithm as `simulate._loop_python` (RK4/Euler, rate-limited rudder ramp inside the step,
zig-zag reversal located on the cubic Hermite of the heading, divergence checks), for the two
models the product simulates all the time: the MMG reference (`mmg.MMGModel`) and a fitted
polynomial set (`model.FittedModel` without a Python `external` callable).  Other models run in
the Python loop.  tests/test_fastsim.py checks that both loops agree to rounding.

Why: benchmarks/simulator_vs_shipmmg.py and benchmarks/identification_speed.py showed the pure
Python loop (~6 us per force evaluation) 0.24x as fast as shipmmg's adaptive RK45 on the turning
circle and 2.8x over the 100 ms identification budget; compiled, a step costs well under 1 us.
Set SHIPID_NO_NUMBA=1 to force the Python loop.
"""
from __future__ import annotations

import functools
import math
import os

import numpy as np

try:
    if os.environ.get("SHIPID_NO_NUMBA"):
        raise ImportError("disabled by SHIPID_NO_NUMBA")
    from numba import njit
    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised when numba is missing
    AVAILABLE = False

    def njit(*a, **k):
        return (lambda f: f) if not (a and callable(a[0])) else a[0]

# ---- parameter vector layout (one float64 array) -------------------------------------------
_NAMES = ("L", "d", "rho", "m", "mx", "my", "IzJz", "xG", "D_P", "t_P", "w_P0", "x_P", "k0", "k1", "k2",
          "C1", "C2p", "C2n", "A_R", "H_R", "t_R", "a_H", "x_H", "x_R", "eps", "kappa", "l_R", "gRn", "gRp",
          "f_alpha", "R0", "X_vv", "X_vr", "X_rr", "X_vvvv", "Y_v", "Y_r", "Y_vvv", "Y_vvr", "Y_vrr", "Y_rrr",
          "N_v", "N_r", "N_vvv", "N_vvr", "N_vrr", "N_rrr")
IDX = {n: i for i, n in enumerate(_NAMES)}


@functools.lru_cache(maxsize=64)
def pack_ship(ship) -> np.ndarray:
    p, m, pr, rd, h = ship.particulars, ship.mass, ship.propeller, ship.rudder, ship.hull
    vals = dict(L=p.L_pp, d=p.d, rho=p.rho, m=m.m, mx=m.m_x, my=m.m_y, IzJz=ship.I_z + m.J_z, xG=p.x_G,
                D_P=pr.D_P, t_P=pr.t_P, w_P0=pr.w_P0, x_P=pr.x_P, k0=pr.k0, k1=pr.k1, k2=pr.k2, C1=pr.C1,
                C2p=pr.C2_pos, C2n=pr.C2_neg, A_R=rd.A_R, H_R=rd.H_R, t_R=rd.t_R, a_H=rd.a_H, x_H=rd.x_H,
                x_R=rd.x_R, eps=rd.epsilon, kappa=rd.kappa, l_R=rd.l_R, gRn=rd.gamma_R_neg,
                gRp=rd.gamma_R_pos, f_alpha=rd.f_alpha)
    for f in ("R0", "X_vv", "X_vr", "X_rr", "X_vvvv", "Y_v", "Y_r", "Y_vvv", "Y_vvr", "Y_vrr", "Y_rrr",
              "N_v", "N_r", "N_vvv", "N_vvr", "N_vrr", "N_rrr"):
        vals[f] = getattr(h, f) if h is not None else 0.0
    out = np.array([vals[n] for n in _NAMES], dtype=np.float64)
    out.setflags(write=False)
    return out


# ---- forces ---------------------------------------------------------------------------------
@njit(cache=True)
def _prop_rudder(P, u, v, r, delta, n):
    L, rho = P[0], P[2]
    U = max(math.sqrt(u * u + v * v), 1e-9)
    beta = math.atan2(-v, u)
    r_p = r * L / U
    beta_P = beta - P[11] * r_p
    C2 = P[16] if beta_P > 0 else P[17]
    omw = (1.0 - P[10]) * (1.0 + (1.0 - math.exp(-P[15] * abs(beta_P))) * (C2 - 1.0))
    u_P = max(u, 0.0) * omw
    D = P[8]
    nD = max(n, 1e-12) * D
    J = u_P / nD
    KT = max(P[12] + P[13] * J + P[14] * J * J, 0.0)   # as mmg.py: no braking beyond K_T = 0
    thrust = rho * n * n * D ** 4 * KT
    X_P = (1.0 - P[9]) * thrust
    eta = D / P[19]
    slip = math.sqrt(max(u_P * u_P + 8.0 * KT * n * n * D ** 2 / math.pi, 0.0))
    u_R = P[24] * math.sqrt(eta * (u_P + P[25] * (slip - u_P)) ** 2 + (1.0 - eta) * u_P * u_P)
    beta_R = beta - P[26] * r_p
    gR = P[27] if beta_R < 0 else P[28]
    v_R = U * gR * beta_R
    aR = delta - math.atan2(v_R, u_R)
    FN = 0.5 * rho * P[18] * (u_R * u_R + v_R * v_R) * P[29] * math.sin(aR)
    cd = math.cos(delta)
    return X_P, -(1.0 - P[20]) * FN * math.sin(delta), -(1.0 + P[21]) * FN * cd, -(P[23] + P[21] * P[22]) * L * FN * cd


@njit(cache=True)
def _hull_mmg(P, u, v, r):
    L = P[0]
    q = 0.5 * P[2] * L * P[1]
    U2 = u * u + v * v
    U = max(math.sqrt(U2), 1e-9)
    rL = r * L
    X = q * (-P[30] * U2 + P[31] * v * v + P[32] * v * rL + P[33] * rL * rL + P[34] * v ** 4 / (U * U))
    v2, r2 = v * v, rL * rL
    Y = q * ((P[35] * v + P[36] * rL) * U + (P[37] * v2 * v + P[38] * v2 * rL + P[39] * v * r2 + P[40] * r2 * rL) / U)
    N = q * L * ((P[41] * v + P[42] * rL) * U + (P[43] * v2 * v + P[44] * v2 * rL + P[45] * v * r2 + P[46] * r2 * rL) / U)
    return X, Y, N


@njit(cache=True)
def _acc(kind, P, pc, peq, pfac, minv, pr, ext, t, u, v, r, delta, n):
    m, xG = P[3], P[7]
    if kind == 0:
        X_H, Y_H, N_H = _hull_mmg(P, u, v, r)
        X_P, X_R, Y_R, N_R = _prop_rudder(P, u, v, r, delta, n)
        mx, my = P[4], P[5]
        FX = X_H + X_P + X_R + (m + my) * v * r + xG * m * r * r
        FY = Y_H + Y_R - (m + mx) * u * r
        FN = N_H + N_R - xG * m * u * r
        a11, a12, a22 = m + my, xG * m, P[6]
        det = a11 * a22 - a12 * a12
        return FX / (m + mx), (a22 * FY - a12 * FN) / det, (a11 * FN - a12 * FY) / det
    vals = (u, abs(u), v, abs(v), r, abs(r))
    F0, F1, F2 = 0.0, 0.0, 0.0
    for k in range(pc.shape[0]):
        p = pc[k]
        for j in range(pfac.shape[1]):
            f = pfac[k, j]
            if f < 0:
                break
            p = p * vals[f]
        e = peq[k]
        if e == 0:
            F0 = F0 + p
        elif e == 1:
            F1 = F1 + p
        else:
            F2 = F2 + p
    if pr:
        X_P, X_R, Y_R, N_R = _prop_rudder(P, u, v, r, delta, n)
        F0, F1, F2 = F0 + X_P + X_R, F1 + Y_R, F2 + N_R
    if ext[7] != 0.0:
        s = math.sin(ext[6] * t)
        F0, F1, F2 = F0 + ext[0] + ext[3] * s, F1 + ext[1] + ext[4] * s, F2 + ext[2] + ext[5] * s
    xGf = ext[8]
    FX = F0 + m * v * r + m * xGf * r * r
    FY = F1 - m * u * r
    FN = F2 - m * xGf * u * r
    return (minv[0, 0] * FX + minv[0, 1] * FY + minv[0, 2] * FN,
            minv[1, 0] * FX + minv[1, 1] * FY + minv[1, 2] * FN,
            minv[2, 0] * FX + minv[2, 1] * FY + minv[2, 2] * FN)


# ---- integration ----------------------------------------------------------------------------
@njit(cache=True)
def _rudder(mode, d0, cmd, rate, t_abs, ts, ds):
    if mode == 1:
        return np.interp(t_abs, ts, ds)
    step = rate * (t_abs)
    diff = cmd - d0
    if abs(diff) <= step:
        return cmd
    return d0 + step if diff > 0 else d0 - step


@njit(cache=True)
def _deriv(kind, P, pc, peq, pfac, minv, pr, ext, t, s, delta, n, out):
    ud, vd, rd = _acc(kind, P, pc, peq, pfac, minv, pr, ext, t, s[3], s[4], s[5], delta, n)
    c, sn = math.cos(s[2]), math.sin(s[2])
    out[0] = s[3] * c - s[4] * sn
    out[1] = s[3] * sn + s[4] * c
    out[2] = s[5]
    out[3], out[4], out[5] = ud, vd, rd


@njit(cache=True)
def _step(kind, P, pc, peq, pfac, minv, pr, ext, euler, t, s, dt, mode, d0, cmd, rate, t_r0, ts, ds, n, out, w):
    """One step of length dt from time t; the rudder at t + tau is _rudder(mode, d0, cmd, rate,
    (t + tau - t_r0) for the ramp | absolute time for a schedule).  w: (5, 6) work array."""
    k1, k2, k3, k4, tmp = w[0], w[1], w[2], w[3], w[4]
    off = t - t_r0 if mode == 0 else t
    _deriv(kind, P, pc, peq, pfac, minv, pr, ext, t, s, _rudder(mode, d0, cmd, rate, off, ts, ds), n, k1)
    if euler:
        for i in range(6):
            out[i] = s[i] + dt * k1[i]
        return
    h2 = 0.5 * dt
    for i in range(6):
        tmp[i] = s[i] + h2 * k1[i]
    dh = _rudder(mode, d0, cmd, rate, off + h2, ts, ds)
    _deriv(kind, P, pc, peq, pfac, minv, pr, ext, t + h2, tmp, dh, n, k2)
    for i in range(6):
        tmp[i] = s[i] + h2 * k2[i]
    _deriv(kind, P, pc, peq, pfac, minv, pr, ext, t + h2, tmp, dh, n, k3)
    for i in range(6):
        tmp[i] = s[i] + dt * k3[i]
    _deriv(kind, P, pc, peq, pfac, minv, pr, ext, t + dt, tmp, _rudder(mode, d0, cmd, rate, off + dt, ts, ds), n, k4)
    for i in range(6):
        out[i] = s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def _hermite_root(g0, g1, dg0, dg1, dt):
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


@njit(cache=True)
def run(kind, P, pc, peq, pfac, minv, pr, ext, euler, state0, delta0, delta_cmd, rps, sign, amp, switch,
        stop_heading, max_rev, ts, ds, ns, sched, rate_limited, rate, dt, n_steps, t0_s, U_ref):
    """Integrate; returns (states, deltas, n_values, rows, reversal_times, n_rev, code, value).

    sched: 0 none / 1 schedule; switch <= 0: no zig-zag; stop_heading <= 0: no heading stop;
    max_rev <= 0: no reversal stop.  code: 0 ok, 1 non-finite, 2 speed, 3 sway (value = the number).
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
        _step(kind, P, pc, peq, pfac, minv, pr, ext, euler, t0_s + t, s, dt, mode, d0, cmd, rate, tr0, ts, ds, n_now, new, w)
        new_delta = _rudder(mode, d0, cmd, rate, dt if mode == 0 else t0_s + t + dt, ts, ds)
        if switch > 0:
            g0 = sign * (s[2] - psi0) - switch
            g1 = sign * (new[2] - psi0) - switch
            if g0 < 0 <= g1:
                tau = _hermite_root(g0, g1, sign * s[5], sign * new[5], dt)
                if tau > 0:
                    _step(kind, P, pc, peq, pfac, minv, pr, ext, euler, t0_s + t, s, tau, mode, d0, cmd, rate, tr0,
                          ts, ds, n_now, mid, w)
                else:
                    mid[:] = s
                d_mid = _rudder(mode, d0, cmd, rate, tau, ts, ds)
                sign = -sign
                delta_cmd = sign * amp
                if dt - tau > 0:
                    _step(kind, P, pc, peq, pfac, minv, pr, ext, euler, t0_s + t + tau, mid, dt - tau, 0, d_mid,
                          delta_cmd, rate, t0_s + t + tau, ts, ds, n_now, new, w)
                else:
                    new[:] = mid
                new_delta = _rudder(0, d_mid, delta_cmd, rate, dt - tau, ts, ds)
                if n_rev < rev.shape[0]:
                    rev[n_rev] = t + tau
                n_rev += 1
        finite = True
        for i in range(6):
            if not math.isfinite(new[i]):
                finite = False
        if not finite:
            code = 1
        else:
            U = math.sqrt(new[3] * new[3] + new[4] * new[4])
            if U > 3.0 * U_ref:
                code, value = 2, U
            elif abs(new[4]) > 1.5 * U_ref:
                code, value = 3, new[4]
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
