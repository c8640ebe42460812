"""Identification and simulation checked against an independent MMG simulator written here.

Nothing of shipid's physics is used for the truth: this file has its own KVLCC2 table (DESIGN §4),
its own hull, propeller, rudder and rigid-body equations (mass matrix solved with numpy), its own
rudder ramps and its own integrator (scipy `solve_ivp`, DOP853, rtol 1e-12).  shipid is only the
code under test: `simulate` (reference MMG), `fit` (the identification), `predict` (re-simulation).

Two hull models:

* ``hull_mmg``: the MMG hull of Yasukawa & Yoshimura (2015) as DESIGN §4 writes it (with U and β);
  used to check shipid's simulator (turning circle, 20/20 zig-zag).
* ``hull_poly``: the same table written as a polynomial in (u, v, r) that the regression can represent
  *exactly*: U -> u in the linear terms, U -> U0 (approach speed) in the cubic ones and in X'vvvv.
  With the MMG added masses moved to the hull side (DESIGN §6: Xvr absorbs m_y v r, Yur absorbs
  -m_x u r) the true coefficients of the term set TRUE_POLY are known in closed form.  Identification
  from this ship therefore has a truth that does not come from shipid, so every error left is
  rounding or differentiation error, and tolerances follow from those (see each test).

The rudder for the identification tracks moves on a C^5 smoothstep (max rate = the steering-gear
rate 2.32 deg/s) so that the trajectory is smooth enough for Richardson's O(h^4); the checks of the
simulator use the rate-limited linear ramp shipid's steering gear uses.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from shipid.engine import columns as C
from shipid.engine.regression import FitSettings, TermSet, fit, regression_data
from shipid.engine.ship import load_ship
from shipid.engine.sim import TurningCircle, ZigZag, predict, simulate
from shipid.engine.track import Track, TrackMeta

# ================================================================================================
# KVLCC2, full scale: DESIGN §4 table (not read from shipid's preset)
# ================================================================================================
L, d, DISP, XG, RHO = 320.0, 20.8, 312600.0, 11.2, 1025.0
M = RHO * DISP                                  # 3.20415e8 kg
IZG = M * (0.25 * L) ** 2                       # 2.0507e12 kg m^2
DP, HR, AR, XP_, XR_ = 9.86, 15.80, 112.5, -0.48, -0.5
TP, WP0, K0, K1, K2 = 0.220, 0.40, 0.2931, -0.2753, -0.1385
C1, C2_POS, C2_NEG = 2.0, 1.6, 1.1
TR, AH, XH_ = 0.387, 0.312, -0.464
EPS, KAPPA, LR_ = 1.09, 0.50, -0.710
GAMMA_NEG, GAMMA_POS, F_ALPHA = 0.395, 0.640, 2.747
Q2 = 0.5 * RHO * L ** 2 * d
MX, MY, JZ = 0.022 * Q2, 0.223 * Q2, 0.011 * Q2 * L ** 2
HULL = dict(R0=0.022, Xvv=-0.040, Xvr=0.002, Xrr=0.011, Xvvvv=0.771,
            Yv=-0.315, Yr=0.083, Yvvv=-1.607, Yvvr=0.379, Yvrr=-0.391, Yrrr=0.008,
            Nv=-0.137, Nr=-0.049, Nvvv=-0.030, Nvvr=-0.294, Nvrr=0.055, Nrrr=-0.013)
U0 = 7.9739                                     # m/s, 15.5 kn
RATE = math.radians(2.32)                       # rad/s, steering gear
IZ = IZG + M * XG ** 2                          # about midship
MASS = np.array([[M + MX, 0.0, 0.0], [0.0, M + MY, XG * M], [0.0, XG * M, IZ + JZ]])


def hull_mmg(u, v, r):
    """X_H, Y_H, N_H of DESIGN §4 (v' = v/U, r' = rL/U)."""
    U = math.hypot(u, v)
    vp, rp = v / U, r * L / U
    q = 0.5 * RHO * L * d * U * U
    h = HULL
    X = q * (-h["R0"] + h["Xvv"] * vp ** 2 + h["Xvr"] * vp * rp + h["Xrr"] * rp ** 2 + h["Xvvvv"] * vp ** 4)
    Y = q * (h["Yv"] * vp + h["Yr"] * rp + h["Yvvv"] * vp ** 3 + h["Yvvr"] * vp ** 2 * rp
             + h["Yvrr"] * vp * rp ** 2 + h["Yrrr"] * rp ** 3)
    N = q * L * (h["Nv"] * vp + h["Nr"] * rp + h["Nvvv"] * vp ** 3 + h["Nvvr"] * vp ** 2 * rp
                 + h["Nvrr"] * vp * rp ** 2 + h["Nrrr"] * rp ** 3)
    return X, Y, N


def hull_poly(u, v, r):
    """The table as a polynomial in u, v, r (module docstring); exactly the terms of TRUE_POLY."""
    q = 0.5 * RHO * L * d
    h = HULL
    rL = r * L
    X = q * (-h["R0"] * u * u + (h["Xvv"] - h["R0"]) * v * v + h["Xvr"] * v * rL + h["Xrr"] * rL * rL
             + h["Xvvvv"] * v ** 4 / U0 ** 2)
    cub_y = h["Yvvv"] * v ** 3 + h["Yvvr"] * v * v * rL + h["Yvrr"] * v * rL * rL + h["Yrrr"] * rL ** 3
    cub_n = h["Nvvv"] * v ** 3 + h["Nvvr"] * v * v * rL + h["Nvrr"] * v * rL * rL + h["Nrrr"] * rL ** 3
    Y = q * (h["Yv"] * v * u + h["Yr"] * rL * u + cub_y / U0)
    N = q * L * (h["Nv"] * v * u + h["Nr"] * rL * u + cub_n / U0)
    return X, Y, N


def _true_poly() -> dict:
    """SI coefficients of hull_poly plus the MMG added-mass terms the regression puts on the hull side:
    (m+m_x) u' - (m+m_y) v r - x_G m r^2 = X  <=>  X_H - m_x u' + m_y v r + X_P + X_R = m (u' - v r - x_G r^2)
    and likewise Y (-m_y v', -m_x u r) and N (-J_z r')."""
    q = 0.5 * RHO * L * d
    h = HULL
    return {"Xudot": -MX, "Xuu": -h["R0"] * q, "Xvv": (h["Xvv"] - h["R0"]) * q, "Xvr": h["Xvr"] * q * L + MY,
            "Xrr": h["Xrr"] * q * L ** 2, "Xvvvv": h["Xvvvv"] * q / U0 ** 2,
            "Yvdot": -MY, "Yuv": h["Yv"] * q, "Yur": h["Yr"] * q * L - MX, "Yvvv": h["Yvvv"] * q / U0,
            "Yvvr": h["Yvvr"] * q * L / U0, "Yrrv": h["Yvrr"] * q * L ** 2 / U0,
            "Yrrr": h["Yrrr"] * q * L ** 3 / U0,
            "Nrdot": -JZ, "Nuv": h["Nv"] * q * L, "Nur": h["Nr"] * q * L ** 2, "Nvvv": h["Nvvv"] * q * L / U0,
            "Nvvr": h["Nvvr"] * q * L ** 2 / U0, "Nrrv": h["Nvrr"] * q * L ** 3 / U0,
            "Nrrr": h["Nrrr"] * q * L ** 4 / U0}


TRUE_POLY = _true_poly()


def _propeller(u, v, r, n):
    """(1 - w_P, J, K_T, thrust T = rho n^2 D^4 K_T) of DESIGN §4."""
    U = np.hypot(u, v)
    beta_P = np.arctan2(-v, u) - XP_ * r * L / U
    C2 = np.where(beta_P > 0, C2_POS, C2_NEG)
    wake = (1 - WP0) * (1 + (1 - np.exp(-C1 * np.abs(beta_P))) * (C2 - 1))       # 1 - w_P
    J = u * wake / (n * DP)
    KT = K0 + K1 * J + K2 * J * J
    return wake, J, KT, RHO * n * n * DP ** 4 * KT


def prop_rudder(u, v, r, delta, n):
    """Known forces X_P + X_R, Y_R, N_R (DESIGN §4), numpy arrays or floats; forward motion only."""
    u, v, r, delta, n = (np.asarray(a, float) for a in (u, v, r, delta, n))
    U = np.hypot(u, v)
    beta = np.arctan2(-v, u)
    rp = r * L / U
    wake, J, KT, thrust = _propeller(u, v, r, n)
    X_P = (1 - TP) * thrust
    eta = DP / HR
    u_R = EPS * u * wake * np.sqrt(eta * (1 + KAPPA * (np.sqrt(1 + 8 * KT / (math.pi * J * J)) - 1)) ** 2 + (1 - eta))
    beta_R = beta - LR_ * rp
    v_R = U * np.where(beta_R < 0, GAMMA_NEG, GAMMA_POS) * beta_R
    alpha_R = delta - np.arctan2(v_R, u_R)
    F_N = 0.5 * RHO * AR * (u_R ** 2 + v_R ** 2) * F_ALPHA * np.sin(alpha_R)
    X_R = -(1 - TR) * F_N * np.sin(delta)
    Y_R = -(1 + AH) * F_N * np.cos(delta)
    N_R = -(XR_ * L + AH * XH_ * L) * F_N * np.cos(delta)
    return X_P + X_R, Y_R, N_R


def accelerations(u, v, r, delta, n, hull):
    """MMG equations of motion about midship (DESIGN §4), solved with numpy."""
    Xh, Yh, Nh = hull(u, v, r)
    Xk, Yk, Nk = (float(a) for a in prop_rudder(u, v, r, delta, n))
    rhs = [Xh + Xk + (M + MY) * v * r + XG * M * r * r, Yh + Yk - (M + MX) * u * r, Nh + Nk - XG * M * u * r]
    return np.linalg.solve(MASS, rhs)


@functools.lru_cache(maxsize=None)
def trim(hull) -> float:
    """rps for X = 0 straight ahead at U0."""
    return brentq(lambda n: hull(U0, 0.0, 0.0)[0] + float(prop_rudder(U0, 0, 0, 0, n)[0]), 0.1, 20.0,
                  xtol=1e-15, rtol=1e-15)


# --- rudder -------------------------------------------------------------------------------------
def _smoothstep(s):
    """C^5 smoothstep (degree 11): 0 -> 1 with derivatives 1..5 zero at both ends; max slope 2.70703125."""
    return s ** 6 * (462 - 1980 * s + 3465 * s ** 2 - 3080 * s ** 3 + 1386 * s ** 4 - 252 * s ** 5)


SMOOTH_MAX_SLOPE = 2.70703125   # = 11! / (5!^2 4^5)


class Ramp:
    """Rudder from d0 (at t0) to d1: linear at the steering-gear rate, or a smoothstep whose largest
    rate equals it."""

    def __init__(self, t0, d0, d1, smooth):
        self.t0, self.d0, self.d1, self.smooth = t0, d0, d1, smooth
        self.T = (SMOOTH_MAX_SLOPE if smooth else 1.0) * abs(d1 - d0) / RATE

    def __call__(self, t):
        s = min(max((t - self.t0) / self.T, 0.0), 1.0) if self.T > 0 else 1.0
        return self.d0 + (self.d1 - self.d0) * (_smoothstep(s) if self.smooth else s)

    @property
    def t_end(self):
        return self.t0 + self.T


@functools.lru_cache(maxsize=None)
def run(kind: str, rudder_deg: float, hull=hull_mmg, smooth=False, t_end=900.0, side=1):
    """Turning circle or zig-zag (switch heading = rudder angle) from a straight run at U0 and the
    trimmed rps, integrated piecewise (new piece at every ramp end and rudder reversal) by DOP853.

    Returns dict: n (rps), pieces [(ta, tb, dense solution, ramp)], reversals [t], extremes [(t, psi)]
    (zig-zag: r = 0), at90/at180 (turning: (t, state) at 90/180 deg heading change).
    """
    n = trim(hull)
    amp, sign = math.radians(rudder_deg), side

    def f(t, s, ramp):
        x, y, psi, u, v, r = s
        ud, vd, rd = accelerations(u, v, r, ramp(t), n, hull)
        return [u * math.cos(psi) - v * math.sin(psi), u * math.sin(psi) + v * math.cos(psi), r, ud, vd, rd]

    out = dict(n=n, pieces=[], reversals=[], extremes=[], at90=None, at180=None)
    t0, s0, ramp = 0.0, np.array([0.0, 0.0, 0.0, U0, 0.0, 0.0]), Ramp(0.0, 0.0, side * amp, smooth)
    while t0 < t_end - 1e-9:
        t1 = min(t_end, ramp.t_end) if t0 < ramp.t_end - 1e-9 else t_end
        if kind == "zigzag":
            rev = lambda t, s, rp, sg=sign: sg * s[2] - amp        # noqa: E731
            rev.terminal, rev.direction = True, 1
            extreme = lambda t, s, rp: s[5]                        # noqa: E731
            events = [rev, extreme]
        else:
            e90 = lambda t, s, rp: side * s[2] - math.pi / 2        # noqa: E731
            e180 = lambda t, s, rp: side * s[2] - math.pi          # noqa: E731
            e90.direction = e180.direction = 1
            events = [e90, e180]
        sol = solve_ivp(f, (t0, t1), s0, method="DOP853", rtol=1e-12, atol=1e-12, args=(ramp,),
                        dense_output=True, events=events)
        assert sol.status >= 0, sol.message
        out["pieces"].append((t0, float(sol.t[-1]), sol.sol, ramp))
        if kind == "zigzag":
            out["extremes"] += [(float(t), float(y[2])) for t, y in zip(sol.t_events[1], sol.y_events[1])
                                if t > 1e-6]
            if sol.status == 1:
                te = float(sol.t_events[0][0])
                assert te >= ramp.t_end, "the rudder ramp must be over before the next reversal"
                out["reversals"].append(te)
                sign = -sign
                t0, s0, ramp = te, sol.y_events[0][0], Ramp(te, ramp(te), sign * amp, smooth)
                continue
        else:
            for key, k in (("at90", 0), ("at180", 1)):
                if len(sol.t_events[k]) and out[key] is None:
                    out[key] = (float(sol.t_events[k][0]), sol.y_events[k][0])
        t0, s0 = float(sol.t[-1]), sol.y[:, -1]
    return out


def sample(res, dt):
    """(t, states (x, y, psi, u, v, r), rudder) at t = 0, dt, 2 dt, ... from the dense solutions."""
    pieces = res["pieces"]
    t = np.arange(0.0, pieces[-1][1] + 1e-9, dt)
    S, D = np.empty((t.size, 6)), np.empty(t.size)
    for k, (ta, tb, sol, ramp) in enumerate(pieces):
        m = (t >= ta) & ((t < tb) if k < len(pieces) - 1 else (t <= tb + 1e-9))
        S[m] = sol(t[m]).T
        D[m] = [ramp(x) for x in t[m]]
    return t, S, D


@functools.lru_cache(maxsize=None)
def poly_tracks(dt=1.0):
    """Tracks of the polynomial-hull ship (35 deg turn, 20/20 zig-zags both ways, 900 s, smooth rudder)
    as a user would have them (t, x, y, psi, delta, n) and with the exact kinematics and known forces."""
    out = []
    for kind, deg, side in (("turning", 35.0, 1), ("zigzag", 20.0, 1), ("zigzag", 20.0, -1)):
        res = run(kind, deg, hull=hull_poly, smooth=True, side=side)
        t, S, D = sample(res, dt)
        n = np.full(t.size, res["n"])
        df = pd.DataFrame({C.T: t, C.X: S[:, 0], C.Y: S[:, 1], C.PSI: S[:, 2], C.DELTA: D, C.N_PROP: n})
        acc = np.array([accelerations(*s[3:], dl, res["n"], hull_poly) for s, dl in zip(S, D)])
        exact = df.assign(**{C.U: S[:, 3], C.V: S[:, 4], C.R: S[:, 5], C.UDOT: acc[:, 0], C.VDOT: acc[:, 1],
                             C.RDOT: acc[:, 2]})
        exact[C.FX], exact[C.FY], exact[C.FN] = prop_rudder(S[:, 3], S[:, 4], S[:, 5], D, n)
        exact[C.THRUST] = _propeller(S[:, 3], S[:, 4], S[:, 5], n)[3]       # a measured thrust
        name = f"poly_{kind}_{deg:g}_{'stbd' if side > 0 else 'port'}"
        out.append((Track(df, TrackMeta(name=name, ship="kvlcc2", manoeuvre=kind)), exact))
    return tuple(out)


SHIP = load_ship("kvlcc2")
TERMS = TermSet.from_names(list(TRUE_POLY), name="mmg_poly")
_ACC_COL = {"udot": C.UDOT, "vdot": C.VDOT, "rdot": C.RDOT}
_VEL_COL = {"u": C.U, "v": C.V, "r": C.R}


def regressor(name, k):
    """Own regressor column: the product of the name's factors (only u, v, r and one acceleration here)."""
    if name.endswith("dot"):
        return k[_ACC_COL[name[1:]]].to_numpy()
    out = np.ones(len(k))
    for ch in name[1:]:
        out = out * k[_VEL_COL[ch]].to_numpy()
    return out


def own_rhs(k, eq):
    """DESIGN §6 right-hand side minus the known forces, from this file's formulas."""
    u, v, r, ud, vd, rd = (k[c].to_numpy() for c in (C.U, C.V, C.R, C.UDOT, C.VDOT, C.RDOT))
    known = prop_rudder(u, v, r, k[C.DELTA].to_numpy(), k[C.N_PROP].to_numpy())
    rigid = {"X": M * (ud - v * r - XG * r * r), "Y": M * (vd + u * r + XG * rd),
             "N": IZ * rd + M * XG * (vd + u * r)}[eq]
    return rigid - known["XYN".index(eq)]


def error_bound(k, eq, rounding=0.0):
    """Rigorous bound on |x_j - x_true_j| for the least-squares solution of the regression on the
    kinematics k (own regressors and right-hand side, numpy only).

    With full column rank, x = A^+ b and A^+ A = I, so x - x_true = A^+ (b - A x_true) exactly; with
    the columns scaled to unit norm (A_s = A D^-1, ||A_s^+|| = 1/s_min(A_s)):
        |x_j - x_true_j| ||a_j|| <= ||b - A x_true|| / s_min(A_s).
    b - A x_true is the equation error the kinematics errors (differentiation) leave in the data.
    `rounding` adds a floor rounding * ||b|| to it (exact kinematics)."""
    names = [nm for nm in TRUE_POLY if nm[0] == eq]
    A = np.column_stack([regressor(nm, k) for nm in names])
    b = own_rhs(k, eq)
    res = b - A @ np.array([TRUE_POLY[nm] for nm in names])
    norms = np.linalg.norm(A, axis=0)
    s_min = np.linalg.svd(A / norms, compute_uv=False)[-1]
    return dict(zip(names, (np.linalg.norm(res) + rounding * np.linalg.norm(b)) / (s_min * norms)))


def primed(name, value):
    """Own non-dimensionalisation (DESIGN §3) with U = U0."""
    if name.endswith("dot"):       # Xudot, Yvdot by 1/2 rho L^2 d, Nrdot by 1/2 rho L^4 d
        return value / (0.5 * RHO * L ** {"Xudot": 2, "Yvdot": 2, "Nrdot": 4}[name] * d)
    b = name[1:].count("r")
    a = len(name) - 1 - b
    k = 2 if name[0] == "N" else 1
    return value * U0 ** (a + b - 2) / (0.5 * RHO * L ** (k + b) * d)


# ================================================================================================
# The independent simulator itself
# ================================================================================================
def test_independent_simulator_reproduces_design_turning_figures():
    """35 deg starboard turn with the MMG hull: DESIGN §4 quotes "about 3.08 L and 3.11 L" (advance,
    tactical diameter) for an MMG implementation with this table.  Asserted to +-0.005 L, the rounding
    of the quoted two decimals (observed 3.0803, 3.1108); both within the SIMMAN free-running ranges
    3.02-3.10 / 3.07-3.33 L.  The trimmed rps must be 'about 1.75' (DESIGN §4): +-0.005."""
    res = run("turning", 35.0)
    (_, s90), (_, s180) = res["at90"], res["at180"]
    advance, tactical = s90[0] / L, s180[1] / L
    print(f"\nindependent MMG: advance {advance:.4f} L, TD {tactical:.4f} L, rps {res['n']:.5f}")
    assert advance == pytest.approx(3.08, abs=0.005)
    assert tactical == pytest.approx(3.11, abs=0.005)
    assert 3.02 <= advance <= 3.10 and 3.07 <= tactical <= 3.33
    assert res["n"] == pytest.approx(1.75, abs=0.005)


def test_polynomial_hull_is_the_mmg_hull_straight_ahead_and_close_in_the_turn():
    """Sanity of hull_poly: identical to the MMG hull at v = r = 0 (u = U), and it turns like a tanker:
    tactical diameter within 20 % of the MMG hull's (observed 2.67 L vs 3.11 L: the speed drops to
    ~0.6 U0 in the turn, and the cubic terms are divided by U0 instead of U)."""
    for u in (4.0, U0, 9.0):
        np.testing.assert_allclose(hull_poly(u, 0.0, 0.0), hull_mmg(u, 0.0, 0.0), rtol=1e-14)
    td_mmg = run("turning", 35.0)["at180"][1][1]
    td_poly = run("turning", 35.0, hull=hull_poly)["at180"][1][1]
    assert td_poly == pytest.approx(td_mmg, rel=0.20)


# ================================================================================================
# shipid's simulator against the independent one (MMG hull, rate-limited rudder)
# ================================================================================================
def test_simulate_turning_circle_matches_independent_mmg():
    """shipid `simulate` (RK4, dt = 1 s) vs this file's DOP853 solution, same model and controls
    (approach U0, trimmed rps, rudder 0 -> 35 deg at 2.32 deg/s from t = 0).

    Tolerances: the trimmed rps agree to 1e-9 relative (same equation, both solved to ~1e-14);
    position <= 1e-4 L over 800 s: shipid documents ~1e-4 L for its default dt = 2 s
    (default_dt docstring), at 1 s it must be below that; observed 4e-3 m (1.2e-5 L) - the step
    containing the end of the rudder ramp makes RK4 locally second order, see the report.  Heading
    1e-5 rad (observed 3.5e-6), rudder angle exact to rounding (both follow the same ramp)."""
    res = run("turning", 35.0, t_end=800.0)
    sim = simulate(SHIP, TurningCircle(35.0), dt=1.0, duration=800.0)
    assert not sim.diverged, sim.reason
    df = sim.track.data
    t, S, D = sample(res, 1.0)
    np.testing.assert_allclose(df[C.T].to_numpy(), t)
    assert float(df[C.N_PROP].iloc[0]) == pytest.approx(res["n"], rel=1e-9)
    pos = np.hypot(df[C.X].to_numpy() - S[:, 0], df[C.Y].to_numpy() - S[:, 1])
    print(f"\nmax position difference {pos.max():.2e} m, heading {np.abs(df[C.PSI] - S[:, 2]).max():.2e} rad")
    assert pos.max() <= 1e-4 * L
    assert np.abs(df[C.PSI].to_numpy() - S[:, 2]).max() <= 1e-5
    np.testing.assert_allclose(df[C.DELTA].to_numpy(), D, atol=1e-12)
    np.testing.assert_allclose(df[C.U].to_numpy(), S[:, 3], atol=1e-4)


def test_simulate_zigzag_matches_independent_mmg():
    """20/20 zig-zag (first to starboard), shipid RK4 at dt = 1 s vs the DOP853 solution whose
    reversals and heading extremes are located by event functions (to ~1e-10 s).

    Tolerances: reversal times 0.01 s and the heading extremes (overshoot = extreme - 20 deg)
    0.005 deg, from the same second-order step error as the turning circle (position 4e-3 m at
    ~5 m/s is ~1e-3 s, heading 3.5e-6 rad = 2e-4 deg; observed <= 1.4e-3 s and 3e-4 deg).  IMO
    figures are quoted to 0.1 deg, so this is 20x finer than anybody reads them."""
    res = run("zigzag", 20.0, t_end=800.0)
    sim = simulate(SHIP, ZigZag(20.0), dt=1.0, duration=800.0)
    assert not sim.diverged, sim.reason
    ours = np.asarray(sim.track.meta.get("reversal_times_s"))
    ref = np.asarray(res["reversals"])
    k = min(len(ours), len(ref))
    assert k >= 3
    print("\nreversal times shipid", ours[:k], "independent", ref[:k])
    np.testing.assert_allclose(ours[:k], ref[:k], atol=0.01)
    # heading extremes from shipid's track: the parabola through the 3 samples around each extreme
    df = sim.track.data
    t, psi = df[C.T].to_numpy(), df[C.PSI].to_numpy()
    for te, pe in res["extremes"][:3]:
        i = int(np.argmin(np.abs(t - te)))
        a, b, c = np.polyfit(t[i - 1:i + 2] - t[i], psi[i - 1:i + 2], 2)
        extreme = c - b * b / (4 * a)
        assert math.degrees(abs(extreme - pe)) <= 0.005, (te, math.degrees(extreme), math.degrees(pe))
    first_overshoot = math.degrees(res["extremes"][0][1]) - 20.0
    print(f"first overshoot (independent) {first_overshoot:.4f} deg")
    assert 5.0 < first_overshoot < 25.0        # IMO 20/20 first overshoot limit 25 deg


# ================================================================================================
# Identification against the polynomial-hull truth
# ================================================================================================
def _fit(known, h=1.0, exact=False, xg=True):
    pairs = poly_tracks()
    tracks = [tr for tr, _ in pairs]
    st = FitSettings(h=h, known=known, xg=xg, trim_edges=0 if exact else 2)
    if exact:   # the exact states and accelerations as the 'kinematics' of each track
        by_name = {tr.name: ex for tr, ex in pairs}
        data = regression_data(tracks, SHIP, st, kinematics=lambda tr, h_: by_name[tr.name])
    else:
        data = regression_data(tracks, SHIP, st)
    return fit(tracks, SHIP, TERMS, st, data=data), data


@pytest.mark.parametrize("known", ["columns", "model", "thrust"])
def test_fit_on_exact_kinematics_returns_the_true_coefficients(known):
    """Regression on the exact states/accelerations of the polynomial-hull ship (xg = True).

    The regression equations of DESIGN §6 then hold exactly with TRUE_POLY, so every coefficient
    must come back to rounding: |error| <= the rigorous least-squares bound (error_bound) with the
    equation error at rounding level, 1e-12 ||b|| (b is a difference of ~1e9 N terms computed to
    ~1e-16; s_min of the scaled matrix ~1e-3, so the bound is ~1e-9 relative for the weakest
    coefficient; observed <= 2e-12 relative).  known='columns': the known forces are this file's
    propeller/rudder; 'model': shipid's, evaluated on the same states - so this also checks
    shipid's propeller and rudder model against the independent one; 'thrust': a measured thrust
    column T (this file's rho n^2 D^4 K_T), from which X_P = (1 - t_P) T, rudder from shipid's model.
    A wrong rigid-body term (e.g. the sign of x_G r^2, which moves Xrr by 2 m x_G, 190 % of Xrr)
    is ~1e9 times the tolerance."""
    res, data = _fit(known, exact=True)
    c = res.coefficient_dict
    for eq in "XYN":
        bound = error_bound(data, eq, rounding=1e-12)
        for name, tol in bound.items():
            assert abs(c[name] - TRUE_POLY[name]) <= tol, (name, c[name], TRUE_POLY[name], tol)
    for name in TRUE_POLY:                   # shipid's primed values = DESIGN §3 rule applied here
        assert res.primed_dict[name] == pytest.approx(primed(name, c[name]), rel=1e-12), name
    assert res.primed_dict["Xrr"] == pytest.approx(HULL["Xrr"], rel=1e-8)
    assert res.primed_dict["Yur"] == pytest.approx(HULL["Yr"] - 0.022, rel=1e-8)
    assert res.primed_dict["Nrdot"] == pytest.approx(-0.011, rel=1e-8)


def test_fit_without_xg_shifts_xrr_by_exactly_m_xg():
    """The same exact data fitted with the origin taken at the CG (xg=False): the surge equation loses
    -m x_G r^2 from its right-hand side, and r^2 is a regressor, so Xrr must absorb exactly
    +m x_G (= 3.59e9 kg m, 0.0103 in primed units) and nothing else in X changes.  Tolerance: the
    same rounding bound as above.  This pins the x_G term's size and sign: a flipped sign in the
    xg=True equation would make the two fits differ by 0 (or 2 m x_G) instead."""
    with_xg, data = _fit("columns", exact=True)
    without, _ = _fit("columns", exact=True, xg=False)
    bound = error_bound(data, "X", rounding=1e-12)
    a, b = with_xg.coefficient_dict, without.coefficient_dict
    assert b["Xrr"] - a["Xrr"] == pytest.approx(M * XG, abs=2 * bound["Xrr"])
    for name in bound:
        if name != "Xrr":
            assert abs(b[name] - a[name]) <= 2 * bound[name], name


def _switch_times(ex):
    """Times where beta_P or beta_R change sign: there the MMG wake (C2) and flow-straightening (gamma_R)
    coefficients switch, so the true trajectory has a kink in a higher derivative."""
    u, v, r, t = (ex[c].to_numpy() for c in (C.U, C.V, C.R, C.T))
    beta, rp = np.arctan2(-v, u), r * L / np.hypot(u, v)
    out = [t[:1]]
    for g in (beta - XP_ * rp, beta - LR_ * rp):
        i = np.flatnonzero(np.sign(g[1:]) != np.sign(g[:-1]))
        out.append(0.5 * (t[i] + t[i + 1]))
    return np.concatenate(out)


def test_richardson_kinematics_are_fourth_order():
    """Kinematics differentiated from positions by shipid (h = 1, 2, 4 s) against the exact ones of the
    polynomial-hull tracks.

    The interior Richardson formulas have errors -h^4 f^(5)/30 and -h^4 f^(6)/90: the rms error must
    fall 2^4 = 16-fold from h = 2 to 1 s wherever the trajectory is smooth.  It is not smooth where
    beta_P or beta_R change sign (the MMG coefficients C2 and gamma_R switch there: a kink in
    the forces) - rows within 2 h_max + 1 s = 9 s of such a switch are left out, as are the two
    edge rows (lower-order formulas 6.29/6.30).  Asserted for u, v, r, udot, vdot, rdot of every
    track: ratio(2 s / 1 s) in [2^3.5, 2^4.5] (observed 14.8-16.1: sampling of the error over
    ~800 rows), ratio(4 s / 2 s) >= 2^3 (observed 10.8-14.5: h = 4 s is no longer fully asymptotic
    against the ~45 s rudder ramps), and at h = 1 s the rms error below 1e-5 of the signal's rms.
    An O(h^2) stencil (ratio 4) or a wrong coefficient (ratio ~1) fails."""
    cols = (C.U, C.V, C.R, C.UDOT, C.VDOT, C.RDOT)
    for tr, ex in poly_tracks():
        switches = _switch_times(ex)
        err = {}
        for h in (1.0, 2.0, 4.0):
            kin = regression_data([tr], SHIP, FitSettings(h=h, known="model", trim_edges=2))
            t = kin[C.T].to_numpy()
            idx = np.rint(t).astype(int)                # 1 s samples: row index = time
            smooth = np.all(np.abs(t[:, None] - switches[None, :]) > 9.0, axis=1)
            for col in cols:
                e = (kin[col].to_numpy() - ex[col].to_numpy()[idx])[smooth]
                err[(h, col)] = math.sqrt(float(np.mean(e ** 2)))
        for col in cols:
            e1, e2, e4 = err[(1.0, col)], err[(2.0, col)], err[(4.0, col)]
            print(f"{tr.name} {col}: rms error {e1:.2e} at 1 s, ratios {e2 / e1:.1f} {e4 / e2:.1f}")
            assert 2 ** 3.5 <= e2 / e1 <= 2 ** 4.5, (tr.name, col, e1, e2)
            assert e4 / e2 >= 2 ** 3, (tr.name, col, e2, e4)
            assert e1 <= 1e-5 * math.sqrt(float(np.mean(ex[col].to_numpy() ** 2))), (tr.name, col)


@pytest.mark.parametrize("h", [1.0, 2.0])
def test_fit_from_positions_within_the_differentiation_error_bound(h):
    """The whole pipeline as a user runs it: positions, heading, rudder and rps only; Richardson at
    step h; known forces from shipid's propeller/rudder model; x_G terms on; edge rows trimmed.

    Truth TRUE_POLY (independent); tolerance per coefficient = the rigorous least-squares bound
    error_bound(...) computed with numpy from the differentiated kinematics: it is the equation error
    that the differentiation error leaves, ||b - A x_true||, amplified by the scaled matrix's
    1/s_min.  At h = 1 s it is 3e-4 ... 0.17 of each coefficient (observed errors are 30-1000x
    smaller, 3e-7 ... 4e-4); the important ones (added masses, linear terms, Xrr) <= 1.3e-2.
    The x_G r^2 sign bug moves Xrr by 190 %, far outside.  The primed values are also checked
    against the DESIGN §4 table (e.g. Xrr' = X'rr = 0.011, Yuv' = Y'v, Yur' = Y'r - m'x) with the
    same bound converted to primed units."""
    res, data = _fit("model", h=h)
    c = res.coefficient_dict
    worst = 0.0
    for eq in "XYN":
        for name, tol in error_bound(data, eq).items():
            err = abs(c[name] - TRUE_POLY[name])
            worst = max(worst, err / tol)
            assert err <= tol, (name, c[name], TRUE_POLY[name], tol)
            if name in ("Xudot", "Yvdot", "Nrdot", "Xuu", "Yuv", "Yur", "Nuv", "Nur", "Xrr") and h == 1.0:
                assert tol <= 0.013 * abs(TRUE_POLY[name]), name
    print(f"\nh = {h}: largest error / bound {worst:.3f}")
    p = res.primed_dict
    tol_rr = error_bound(data, "X")["Xrr"]
    assert p["Xrr"] == pytest.approx(HULL["Xrr"], abs=primed("Xrr", tol_rr))
    assert p["Xvr"] == pytest.approx(HULL["Xvr"] + 0.223, abs=primed("Xvr", error_bound(data, "X")["Xvr"]))


def test_predict_with_the_recovered_set_reproduces_the_independent_turn():
    """Re-simulation (shipid `predict`, dt = 1 s) of a 35 deg turn with the set fitted from positions
    at h = 1 s, against this file's DOP853 run of the polynomial-hull ship with the same rate-limited
    rudder.  The fitted coefficients are within ~1e-5 relative of the truth (previous test), and TD
    moves by at most ~1 L per unit relative change of a coefficient; RK4 adds <= 1e-4 L (see the
    simulator test).  Tolerance 1e-3 L on advance, transfer and tactical diameter (observed
    ~1e-5 L).  The x_G r^2 sign bug moved TD by 0.08 L on the sample tracks."""
    res, _ = _fit("model", h=1.0)
    ref = run("turning", 35.0, hull=hull_poly, t_end=900.0)
    sim = predict(res, SHIP, TurningCircle(35.0), dt=1.0, rps=ref["n"])
    assert not sim.diverged, sim.reason
    df = sim.track.data
    psi, x, y, t = (df[c].to_numpy() for c in (C.PSI, C.X, C.Y, C.T))
    for key, target in (("at90", math.pi / 2), ("at180", math.pi)):
        i = int(np.argmax(psi >= target))
        assert i > 2, "the predicted turn did not reach the heading"
        sl = slice(i - 2, i + 2)                     # local cubic through 4 samples around the crossing
        tc = np.interp(target, psi[sl], t[sl])
        for _ in range(3):                            # Newton on the cubic psi(t)
            pc = np.polyfit(t[sl] - t[i], psi[sl], 3)
            tc -= (np.polyval(pc, tc - t[i]) - target) / np.polyval(np.polyder(pc), tc - t[i])
        xc = np.polyval(np.polyfit(t[sl] - t[i], x[sl], 3), tc - t[i])
        yc = np.polyval(np.polyfit(t[sl] - t[i], y[sl], 3), tc - t[i])
        s_ref = ref[key][1]
        print(f"\n{key}: predicted x {xc / L:.5f} L, y {yc / L:.5f} L; independent {s_ref[0] / L:.5f}, "
              f"{s_ref[1] / L:.5f}")
        assert abs(yc - s_ref[1]) <= 1e-3 * L and abs(xc - s_ref[0]) <= 1e-3 * L
