"""MMG model (docs/mmg_model.md) checked against independent evaluations of Yasukawa & Yoshimura (2015)."""
import math

import numpy as np
import pytest

from shipid.engine.ship import load_ship
from shipid.engine.sim import MMGModel, trim_rps


@pytest.fixture(scope="module")
def ship():
    return load_ship("kvlcc2")


def yasukawa_rudder(ship, u, v, r, delta, n):
    """The published formulas, written out literally (valid for J > 0 only)."""
    p, pr, rd = ship.particulars, ship.propeller, ship.rudder
    L, rho = p.L_pp, p.rho
    U = math.hypot(u, v)
    beta = math.atan2(-v, u)
    r_p = r * L / U
    beta_P = beta - pr.x_P * r_p
    C2 = pr.C2_pos if beta_P > 0 else pr.C2_neg
    wP = 1 - (1 - pr.w_P0) * (1 + (1 - math.exp(-pr.C1 * abs(beta_P))) * (C2 - 1))
    J = u * (1 - wP) / (n * pr.D_P)
    KT = pr.k0 + pr.k1 * J + pr.k2 * J ** 2
    X_P = (1 - pr.t_P) * rho * n ** 2 * pr.D_P ** 4 * KT
    eta = pr.D_P / rd.H_R
    uR = rd.epsilon * u * (1 - wP) * math.sqrt(
        eta * (1 + rd.kappa * (math.sqrt(1 + 8 * KT / (math.pi * J ** 2)) - 1)) ** 2 + (1 - eta))
    beta_R = beta - rd.l_R * r_p
    gR = rd.gamma_R_neg if beta_R < 0 else rd.gamma_R_pos
    vR = U * gR * beta_R
    aR = delta - math.atan2(vR, uR)
    FN = 0.5 * rho * rd.A_R * (uR ** 2 + vR ** 2) * rd.f_alpha * math.sin(aR)
    return (X_P, -(1 - rd.t_R) * FN * math.sin(delta), -(1 + rd.a_H) * FN * math.cos(delta),
            -(rd.x_R + rd.a_H * rd.x_H) * L * FN * math.cos(delta))


@pytest.mark.parametrize("state", [(7.9, 0.0, 0.0, 0.0, 1.75), (7.0, -0.6, 0.003, 0.6, 1.75),
                                   (5.0, 0.8, -0.01, -0.3, 1.2), (3.0, -1.0, 0.02, 0.61, 1.75)])
def test_propeller_rudder_match_published_formulas(ship, state):
    ours = MMGModel(ship).propeller_rudder(*state)[:4]
    ref = yasukawa_rudder(ship, *state)
    np.testing.assert_allclose(ours, ref, rtol=1e-12, atol=1e-6)


def test_bollard_limit_J_to_zero_is_continuous_and_exact(ship):
    """At u = 0 the slipstream alone feeds the rudder: u_R = eps sqrt(eta) kappa n D sqrt(8 K_T(0)/pi)
    (the limit of the u_R formula for J -> 0).  The rudder normal force at u -> 0+ must tend to it."""
    m = MMGModel(ship)
    rd, pr, rho = ship.rudder, ship.propeller, ship.particulars.rho
    n, delta = 1.0, math.radians(20)
    eta = pr.D_P / rd.H_R
    uR0 = rd.epsilon * math.sqrt(eta) * rd.kappa * n * pr.D_P * math.sqrt(8 * pr.k0 / math.pi)
    FN0 = 0.5 * rho * rd.A_R * uR0 ** 2 * rd.f_alpha * math.sin(delta)
    Y_R0 = -(1 + rd.a_H) * FN0 * math.cos(delta)
    assert m.propeller_rudder(0.0, 0.0, 0.0, delta, n)[2] == pytest.approx(Y_R0, rel=1e-12)
    # continuity from the published formula at small J
    Y_small = yasukawa_rudder(ship, 1e-4, 0.0, 0.0, delta, n)[2]
    assert Y_small == pytest.approx(Y_R0, rel=1e-3)
    # and no thrust, no rudder force without propeller and speed
    assert m.propeller_rudder(0.0, 0.0, 0.0, delta, 0.0)[:4] == (0.0, -0.0, -0.0, -0.0) or \
        np.allclose(m.propeller_rudder(0.0, 0.0, 0.0, delta, 0.0)[:4], 0.0)


def test_hull_forces_match_nondimensional_polynomials(ship):
    m, h, p = MMGModel(ship), ship.hull, ship.particulars
    u, v, r = 7.2, -0.9, 0.004
    U = math.hypot(u, v)
    vp, rp = v / U, r * p.L_pp / U
    q = 0.5 * p.rho * p.L_pp * p.d * U ** 2
    X = q * (-h.R0 + h.X_vv * vp**2 + h.X_vr * vp * rp + h.X_rr * rp**2 + h.X_vvvv * vp**4)
    Y = q * (h.Y_v * vp + h.Y_r * rp + h.Y_vvv * vp**3 + h.Y_vvr * vp**2 * rp + h.Y_vrr * vp * rp**2 + h.Y_rrr * rp**3)
    N = q * p.L_pp * (h.N_v * vp + h.N_r * rp + h.N_vvv * vp**3 + h.N_vvr * vp**2 * rp + h.N_vrr * vp * rp**2
                      + h.N_rrr * rp**3)
    np.testing.assert_allclose(m.hull(u, v, r), (X, Y, N), rtol=1e-12)


def test_scalar_and_array_paths_agree(ship):
    m = MMGModel(ship)
    rng = np.random.default_rng(1)
    u, v, r = rng.uniform(2, 8, 50), rng.uniform(-1, 1, 50), rng.uniform(-0.02, 0.02, 50)
    d, n = rng.uniform(-0.6, 0.6, 50), rng.uniform(0.5, 2, 50)
    arr = m.accelerations(u, v, r, d, n)
    for i in range(0, 50, 7):
        np.testing.assert_allclose([a[i] for a in arr], m.accelerations(u[i], v[i], r[i], d[i], n[i]), rtol=1e-12)


def test_trim_rps_gives_zero_surge_force(ship):
    n = trim_rps(ship)
    assert n == pytest.approx(1.75, abs=0.01)  # docs/mmg_model.md#trim-rps: about 1.75 rps
    ud, vd, rd = MMGModel(ship).accelerations(ship.approach_speed, 0.0, 0.0, 0.0, n)
    assert abs(ud) < 1e-12 and vd == 0 and rd == 0


def test_rudder_to_starboard_turns_to_starboard(ship):
    ud, vd, rd = MMGModel(ship).accelerations(7.97, 0.0, 0.0, math.radians(35), 1.75)
    assert rd > 0 and vd < 0   # yaw to starboard; rudder lift pushes the stern to port
