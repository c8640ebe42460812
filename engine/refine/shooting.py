"""The compiled multiple-shooting simulation of the refinement: every segment from its measured
state, with the one kernel of engine/sim/kernel.py (RK4 at the data step)."""
from __future__ import annotations

import numpy as np

from ..sim._jit import jit
from ..sim.kernel import accelerations, advance, divergence, factor_values, propeller_rudder, term_value

#: residual of each signal after a segment diverged (in spreads: far beyond any fitted error)
PENALTY = 10.0


@jit(nogil=True)
def shoot(m, t, psi, u, v, r, delta, n, seg_a, seg_b, scales, U_ref, res, fail_t):
    """Simulate every segment [seg_a[k], seg_b[k]] (sample indices) from its measured start state
    with the measured rudder (linear between samples) and rps (held over each step), RK4 at the
    data step; res[i, :] = (psi, r, v, u) errors / scales at the segment's samples after its start
    (PENALTY after a divergence); fail_t[k] = time of divergence (NaN: none)."""
    s = np.zeros(6)
    new = np.empty(6)
    w = np.empty((5, 6))
    tmp = np.empty(6)
    for k in range(seg_a.shape[0]):
        a, b = seg_a[k], seg_b[k]
        s[0], s[1], s[2], s[3], s[4], s[5] = 0.0, 0.0, psi[a], u[a], v[a], r[a]
        fail_t[k] = np.nan
        ts = t[a:b + 1]
        ds = delta[a:b + 1]
        dead = False
        for i in range(a, b):
            if not dead:
                advance(m, False, t[i], s, t[i + 1] - t[i], 1, 0.0, 0.0, 0.0, 0.0, ts, ds, n[i], new, w, tmp)
                code, _ = divergence(new, U_ref)
                if code != 0:
                    dead = True
                    fail_t[k] = t[i + 1]
                else:
                    s[:] = new
            if dead:
                for j in range(4):
                    res[i + 1, j] = PENALTY
            else:
                res[i + 1, 0] = (s[2] - psi[i + 1]) / scales[0]
                res[i + 1, 1] = (s[5] - r[i + 1]) / scales[1]
                res[i + 1, 2] = (s[4] - v[i + 1]) / scales[2]
                res[i + 1, 3] = (s[3] - u[i + 1]) / scales[3]


@jit(inline=True)
def _stage(m, tt, x, S, d, nn, cols, rud, c_rud, hx, Jx, G, dx, dS):
    """Derivatives of (psi, u, v, r) and of their sensitivities S (4, P) at one RK4 stage:
    dS = [S_r; J_x S_uvr + G] with J_x = d(accelerations)/d(u, v, r) by forward differences and
    G[:, p] = d(accelerations)/d(parameter p): minv[:, eq] * regressor for a hull coefficient
    (the forces are linear in it), minv (X_R, Y_R, N_R) / c for the rudder-force factor c
    (F_N is proportional to f_alpha)."""
    g0 = accelerations(m, tt, x[0], x[1], x[2], d, nn)
    for i in range(3):
        x[i] += hx[i]
        gi = accelerations(m, tt, x[0], x[1], x[2], d, nn)
        x[i] -= hx[i]
        for j in range(3):
            Jx[j, i] = (gi[j] - g0[j]) / hx[i]
    vals = factor_values(x[0], x[1], x[2])
    a = m.minv
    P = S.shape[1]
    for p in range(cols.shape[0]):
        k = cols[p]
        phi = term_value(m, k, vals)
        e = m.eq[k]
        for j in range(3):
            G[j, p] = a[j, e] * phi
    if rud:
        _, X_R, Y_R, N_R, _ = propeller_rudder(m.ship, x[0], x[1], x[2], d, nn)
        for j in range(3):
            G[j, P - 1] = (a[j, 0] * X_R + a[j, 1] * Y_R + a[j, 2] * N_R) / c_rud
    dx[0] = x[2]
    dx[1], dx[2], dx[3] = g0[0], g0[1], g0[2]
    for p in range(P):
        dS[0, p] = S[3, p]
        for j in range(3):
            dS[1 + j, p] = Jx[j, 0] * S[1, p] + Jx[j, 1] * S[2, p] + Jx[j, 2] * S[3, p] + G[j, p]


@jit(nogil=True)
def shoot_sensitivity(m, t, psi, u, v, r, delta, n, seg_a, seg_b, scales, U_ref, L, cols, rud, c_rud, res,
                      fail_t, sens):
    """`shoot` with forward sensitivities: also sens[i, j, p] = d res[i, j] / d parameter p, the
    parameters being the coefficients m.coef[cols] (SI) and, when rud, the rudder-force factor (last).
    The sensitivities ride along the same RK4 steps (the variational equations), so one pass gives
    the whole Jacobian: about 4x the work of one simulation instead of (parameters + 1)x."""
    P = cols.shape[0] + (1 if rud else 0)
    z = np.empty(4)
    S = np.zeros((4, P))
    zt = np.empty(4)
    St = np.empty((4, P))
    kz = np.empty((4, 4))
    kS = np.empty((4, 4, P))
    Jx = np.empty((3, 3))
    G = np.zeros((3, P))
    s6 = np.zeros(6)
    hx = np.array([1e-6 * U_ref, 1e-6 * U_ref, 1e-6 * U_ref / L])
    for k in range(seg_a.shape[0]):
        a, b = seg_a[k], seg_b[k]
        z[0], z[1], z[2], z[3] = psi[a], u[a], v[a], r[a]
        S[:, :] = 0.0
        fail_t[k] = np.nan
        ts = t[a:b + 1]
        ds = delta[a:b + 1]
        dead = False
        for i in range(a, b):
            if not dead:
                h = t[i + 1] - t[i]
                for st in range(4):
                    c = 0.0 if st == 0 else (0.5 * h if st < 3 else h)
                    if st == 0:
                        zt[:] = z
                        St[:, :] = S
                    else:
                        for q in range(4):
                            zt[q] = z[q] + c * kz[st - 1, q]
                            for p in range(P):
                                St[q, p] = S[q, p] + c * kS[st - 1, q, p]
                    d = np.interp(t[i] + c, ts, ds)
                    _stage(m, t[i] + c, zt[1:], St, d, n[i], cols, rud, c_rud, hx, Jx, G, kz[st], kS[st])
                for q in range(4):
                    z[q] = z[q] + h / 6.0 * (kz[0, q] + 2.0 * kz[1, q] + 2.0 * kz[2, q] + kz[3, q])
                    for p in range(P):
                        S[q, p] = S[q, p] + h / 6.0 * (kS[0, q, p] + 2.0 * kS[1, q, p] + 2.0 * kS[2, q, p]
                                                       + kS[3, q, p])
                s6[2], s6[3], s6[4], s6[5] = z[0], z[1], z[2], z[3]
                code, _ = divergence(s6, U_ref)
                if code != 0:
                    dead = True
                    fail_t[k] = t[i + 1]
            if dead:
                for j in range(4):
                    res[i + 1, j] = PENALTY
                    for p in range(P):
                        sens[i + 1, j, p] = 0.0
            else:
                # residual order psi, r, v, u; z order psi, u, v, r
                res[i + 1, 0] = (z[0] - psi[i + 1]) / scales[0]
                res[i + 1, 1] = (z[3] - r[i + 1]) / scales[1]
                res[i + 1, 2] = (z[2] - v[i + 1]) / scales[2]
                res[i + 1, 3] = (z[1] - u[i + 1]) / scales[3]
                for p in range(P):
                    sens[i + 1, 0, p] = S[0, p] / scales[0]
                    sens[i + 1, 1, p] = S[3, p] / scales[1]
                    sens[i + 1, 2, p] = S[2, p] / scales[2]
                    sens[i + 1, 3, p] = S[1, p] / scales[3]
