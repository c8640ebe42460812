"""MMG standard method (Yasukawa & Yoshimura 2015), DESIGN §4: hull, propeller, rudder, rigid body.

One formula serves two back ends: `_MathOps` (Python floats, fast inside the fixed-step integrator)
and `_ArrayOps` (numpy arrays, to evaluate the known propeller/rudder forces on a whole measured
track).  The formulas are written in dimensional form (v'^2 U^2 = v^2 ...) so that no division by
U is needed where the MMG polynomial allows it (the cubic terms still go as 1/U: the model is not
meant for a ship at rest), and the rudder inflow is written so that J -> 0 is exact:

    u_P sqrt(1 + 8 K_T / (pi J^2)) = sqrt(u_P^2 + 8 K_T n^2 D^2 / pi)

(a known peer gets the bollard limit J = 0 dimensionally wrong).  Limits of validity: the K_T
polynomial is for forward thrust; astern motion (u < 0) is clamped to u_P = 0, K_T to >= 0, and
negative rps are rejected by the simulator and the identification (a four-quadrant propeller model
would be needed).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..ship import Ship

_TINY_U = 1e-9   # m/s, guards divisions by U when the ship is at rest
_TINY_N = 1e-12  # rps


class _MathOps:
    sqrt = staticmethod(math.sqrt)
    exp = staticmethod(math.exp)
    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    atan2 = staticmethod(math.atan2)
    abs = staticmethod(abs)
    maximum = staticmethod(max)

    @staticmethod
    def where(c, a, b):
        return a if c else b


class _ArrayOps:
    sqrt = staticmethod(np.sqrt)
    exp = staticmethod(np.exp)
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    atan2 = staticmethod(np.arctan2)
    abs = staticmethod(np.abs)
    maximum = staticmethod(np.maximum)
    where = staticmethod(np.where)


MATH, ARRAY = _MathOps, _ArrayOps

COMPONENTS = ("X_H", "X_P", "X_R", "Y_H", "Y_R", "N_H", "N_R", "thrust")


@dataclass(frozen=True)
class MMGModel:
    """The MMG model of one ship: forces and rigid-body accelerations about midship."""
    ship: Ship

    # --- forces ------------------------------------------------------------------------
    def propeller_rudder(self, u, v, r, delta, n, ops=MATH):
        """Propeller thrust and rudder forces: (X_P, X_R, Y_R, N_R, thrust) in N / N m.

        Yasukawa & Yoshimura (2015) eqs. 13-16 (propeller) and 17-28 (rudder); DESIGN §4.
        """
        s = self.ship
        p, pr, rd = s.particulars, s.propeller, s.rudder
        L, rho = p.L_pp, p.rho
        U = ops.maximum(ops.sqrt(u * u + v * v), _TINY_U)
        beta = ops.atan2(-v, u)
        r_p = r * L / U
        # wake fraction with the C1/C2 drift correction (eq. 16)
        beta_P = beta - pr.x_P * r_p
        C2 = ops.where(beta_P > 0, pr.C2_pos, pr.C2_neg)
        one_minus_wP = (1.0 - pr.w_P0) * (1.0 + (1.0 - ops.exp(-pr.C1 * ops.abs(beta_P))) * (C2 - 1.0))
        u_P = ops.maximum(u, 0.0) * one_minus_wP          # astern motion clamped (see module doc)
        nD = ops.maximum(n, _TINY_N) * pr.D_P
        J = u_P / nD
        # beyond K_T = 0 (J > ~0.77 for KVLCC2) the forward-thrust polynomial would brake the ship:
        # clamp at 0 (no thrust), which is also the continuous n -> 0 limit (DESIGN §5)
        K_T = ops.maximum(pr.k0 + pr.k1 * J + pr.k2 * J * J, 0.0)
        thrust = rho * n * n * pr.D_P ** 4 * K_T
        X_P = (1.0 - pr.t_P) * thrust
        # rudder inflow (eqs. 22-26), exact at J = 0
        eta = pr.D_P / rd.H_R
        slip = ops.sqrt(ops.maximum(u_P * u_P + 8.0 * K_T * n * n * pr.D_P ** 2 / math.pi, 0.0))
        u_R = rd.epsilon * ops.sqrt(eta * (u_P + rd.kappa * (slip - u_P)) ** 2 + (1.0 - eta) * u_P * u_P)
        beta_R = beta - rd.l_R * r_p
        gamma_R = ops.where(beta_R < 0, rd.gamma_R_neg, rd.gamma_R_pos)
        v_R = U * gamma_R * beta_R
        alpha_R = delta - ops.atan2(v_R, u_R)
        F_N = 0.5 * rho * rd.A_R * (u_R * u_R + v_R * v_R) * rd.f_alpha * ops.sin(alpha_R)
        cd = ops.cos(delta)
        X_R = -(1.0 - rd.t_R) * F_N * ops.sin(delta)
        Y_R = -(1.0 + rd.a_H) * F_N * cd
        N_R = -(rd.x_R + rd.a_H * rd.x_H) * L * F_N * cd
        return X_P, X_R, Y_R, N_R, thrust

    def hull(self, u, v, r, ops=MATH):
        """MMG hull forces (X_H, Y_H, N_H), Yasukawa & Yoshimura (2015) eqs. 9-11, dimensional form."""
        h, p = self.ship.hull, self.ship.particulars
        if h is None:
            raise InputError(f"ship '{self.ship.name}' has no MMG hull derivatives (section [hull] of its "
                             f"ship file): it cannot be simulated with the MMG reference model")
        L = p.L_pp
        q = 0.5 * p.rho * L * p.d
        U2 = u * u + v * v
        U = ops.maximum(ops.sqrt(U2), _TINY_U)
        rL = r * L
        X_H = q * (-h.R0 * U2 + h.X_vv * v * v + h.X_vr * v * rL + h.X_rr * rL * rL
                   + h.X_vvvv * v ** 4 / (U * U))
        Y_lin = h.Y_v * v + h.Y_r * rL
        N_lin = h.N_v * v + h.N_r * rL
        v2, r2 = v * v, rL * rL
        Y_H = q * (Y_lin * U + (h.Y_vvv * v2 * v + h.Y_vvr * v2 * rL + h.Y_vrr * v * r2 + h.Y_rrr * r2 * rL) / U)
        N_H = q * L * (N_lin * U + (h.N_vvv * v2 * v + h.N_vvr * v2 * rL + h.N_vrr * v * r2 + h.N_rrr * r2 * rL) / U)
        return X_H, Y_H, N_H

    # --- rigid body ----------------------------------------------------------------------
    def accelerations(self, u, v, r, delta, n, ops=MATH, t=0.0):
        """(udot, vdot, rdot) from the MMG equations of motion about midship (DESIGN §4).

        (m + m_x) udot - (m + m_y) v r - x_G m r^2 = X
        (m + m_y) vdot + x_G m rdot + (m + m_x) u r = Y
        (I_zG + x_G^2 m + J_z) rdot + x_G m (vdot + u r) = N
        Floats with ops=MATH (integrator), numpy arrays with ops=ARRAY; t (s) is unused here.
        """
        X_H, Y_H, N_H = self.hull(u, v, r, ops)
        X_P, X_R, Y_R, N_R, _ = self.propeller_rudder(u, v, r, delta, n, ops)
        return self._solve(u, v, r, X_H + X_P + X_R, Y_H + Y_R, N_H + N_R)

    def _solve(self, u, v, r, X, Y, N):
        s = self.ship
        m, mx, my, xG = s.mass.m, s.mass.m_x, s.mass.m_y, s.particulars.x_G
        FX = X + (m + my) * v * r + xG * m * r * r
        FY = Y - (m + mx) * u * r
        FN = N - xG * m * u * r
        a11, a12, a22 = m + my, xG * m, s.I_z + s.mass.J_z
        det = a11 * a22 - a12 * a12
        return FX / (m + mx), (a22 * FY - a12 * FN) / det, (a11 * FN - a12 * FY) / det

    def components(self, u, v, r, delta, n):
        """Vectorised force components over arrays: dict name -> array (N or N m)."""
        u, v, r, delta, n = (np.asarray(a, dtype=float) for a in (u, v, r, delta, n))
        X_H, Y_H, N_H = self.hull(u, v, r, ARRAY)
        X_P, X_R, Y_R, N_R, T = self.propeller_rudder(u, v, r, delta, n, ARRAY)
        return dict(X_H=X_H, X_P=X_P, X_R=X_R, Y_H=Y_H, Y_R=Y_R, N_H=N_H, N_R=N_R, thrust=T)

    def evaluate(self, u, v, r, delta, n, t=0.0):
        """Arrays: (accelerations, components) with each force evaluated once."""
        c = self.components(u, v, r, delta, n)
        acc = self._solve(np.asarray(u, float), np.asarray(v, float), np.asarray(r, float),
                          c["X_H"] + c["X_P"] + c["X_R"], c["Y_H"] + c["Y_R"], c["N_H"] + c["N_R"])
        return acc, c


@functools.lru_cache(maxsize=256)
def trim_rps(ship: Ship, speed: float | None = None) -> float:
    """Propeller rps giving X = 0 on a steady straight run at `speed` (m/s), rudder amidships."""
    from scipy.optimize import brentq

    U = ship.approach_speed if speed is None else float(speed)
    if not U > 0:
        raise InputError(f"speed must be > 0 m/s, got {U}")
    model = MMGModel(ship)
    X_H = model.hull(U, 0.0, 0.0)[0]

    def surplus(n):
        return X_H + model.propeller_rudder(U, 0.0, 0.0, 0.0, n)[0]

    hi = 1.0
    while surplus(hi) < 0:
        hi *= 2.0
        if hi > 1e4:
            raise InputError(f"ship '{ship.name}': cannot trim rps for {U} m/s: the propeller [propeller] "
                             f"cannot overcome the hull resistance [hull] R0 at any rps")
    return brentq(surplus, 1e-6, hi, xtol=1e-14, rtol=1e-14)
