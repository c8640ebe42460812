"""Verification of the kinematics chain (thesis §6.2 and §7.2) and of the analytic case (§5.3, App. H).

Each test says what is differentiated, what should come back, and how close, and why that close.
Truncation errors used below come from a Taylor expansion of the formulas (see engine/kinematics.py):

    eq. 6.27 f'  interior: -h^4 f^(5)/30      eq. 6.29 f'  edge: +h^3 f^(4)/3
    eq. 6.28 f'' interior: -h^4 f^(6)/90      eq. 6.30 f'' edge: -7/6 h^2 f^(4)   (O(h^2), not O(h^3))
"""
import numpy as np
import pandas as pd
import pytest
from scipy.integrate import solve_ivp

from shipid.engine import columns as C
from shipid.engine.analytic import THESIS_CASES, StraightLineCase
from shipid.engine.errors import InputError
from shipid.engine.kinematics import (
    MIN_SAMPLES,
    FilterSpec,
    body_kinematics,
    moving_average,
    order_estimate,
    parse_filter,
    resample_uniform,
    richardson_first,
    richardson_second,
    savgol,
    track_kinematics,
)
from shipid.engine.track import Track, TrackMeta

EPS = np.finfo(float).eps


# ------------------------------------------------------------------------------------------------
# Analytic straight-line solution (thesis eq. 5.46, Appendix H)
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case_no", [1, 2, 3, 4])
def test_analytic_solution_matches_tight_ode_integration(case_no):
    """u(t), x(t) of eq. 5.46/H.18 against DOP853 at rtol = atol = 1e-12 over 4000 s.

    The integrator's own error is ~1e-11 m/s in u and ~1e-7 m in x (x grows to ~1e5 m), so
    tolerances of 1e-9 m/s and 1e-6 m test the formula, not the integrator.  u'(t) (eq. H.17) is
    checked by putting it back into the equation of motion (5.45): residual / force < 1e-12.
    """
    case = THESIS_CASES[case_no]
    t = np.linspace(0.0, 4000.0, 201)
    rhs = lambda tt, s: [(case.force(tt) + case.Xu * s[0]) / case.M, s[0]]
    sol = solve_ivp(rhs, (0.0, 4000.0), [case.u0, 0.0], t_eval=t, method="DOP853",
                    rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(sol.y[0] - case.u(t))) < 1e-9
    assert np.max(np.abs(sol.y[1] - case.x(t))) < 1e-6
    residual = case.M * case.udot(t) - case.Xu * case.u(t) - case.force(t)
    assert np.max(np.abs(residual)) < 1e-12 * (abs(case.F0) + abs(case.FA)) + 1e-3
    assert case.u(0.0) == pytest.approx(case.u0, abs=1e-12) and case.x(0.0) == 0.0


def test_thesis_cases_table_5_1():
    """Table 5.1: F0 = 1e6, 1e6, 1e7, 1e7 N; FA = 0, 7e5, 0, 7e6 N; steady speed -F0/Xu."""
    assert [THESIS_CASES[i].F0 for i in (1, 2, 3, 4)] == [1e6, 1e6, 1e7, 1e7]
    assert [THESIS_CASES[i].FA for i in (1, 2, 3, 4)] == [0, 7e5, 0, 7e6]
    # case 1 decelerates from 7.9739 towards 5 m/s, case 3 accelerates towards 50 m/s
    assert THESIS_CASES[1].u(1e6) == pytest.approx(5.0)
    assert THESIS_CASES[3].u(1e6) == pytest.approx(50.0)
    with pytest.raises(InputError, match="Xu"):
        StraightLineCase(m=1.0, Xudot=0.0, Xu=0.0, F0=1.0, FA=0.0, omega=0.0, u0=0.0)


# ------------------------------------------------------------------------------------------------
# Richardson formulas on polynomials: exact up to the degree the Taylor expansion says
# ------------------------------------------------------------------------------------------------
H = 0.7
T_POLY = 3.0 + H * np.arange(12)          # 12 samples: indices 0,1 and 10,11 use the edge formulas


def _poly(deg):
    coef = np.array([0.3, -1.1, 0.6, 0.25, -0.05, 0.01, 0.002][: deg + 1])
    p = np.polynomial.Polynomial(coef)
    return p, p.deriv(1), p.deriv(2)


@pytest.mark.parametrize("deg", [0, 1, 2, 3, 4])
def test_first_derivative_interior_exact_to_degree_4(deg):
    """eq. 6.27 (corrected) on a polynomial of degree <= 4: exact up to rounding (~1e-12)."""
    p, d1, _ = _poly(deg)
    d = richardson_first(p(T_POLY), H)
    np.testing.assert_allclose(d[2:-2], d1(T_POLY)[2:-2], rtol=0, atol=1e-11)


@pytest.mark.parametrize("deg", [0, 1, 2, 3, 4, 5])
def test_second_derivative_interior_exact_to_degree_5(deg):
    """eq. 6.28 is symmetric, so its error starts at h^4 f^(6): exact for degree <= 5."""
    p, _, d2 = _poly(deg)
    d = richardson_second(p(T_POLY), H)
    np.testing.assert_allclose(d[2:-2], d2(T_POLY)[2:-2], rtol=0, atol=1e-10)


@pytest.mark.parametrize("deg", [0, 1, 2, 3])
def test_edge_formulas_exact_to_degree_3(deg):
    """eqs. 6.29 (f') and 6.30 (f'') and their right-end mirrors: exact for cubics."""
    p, d1, d2 = _poly(deg)
    f = p(T_POLY)
    edge = np.r_[0, 1, -2, -1]
    np.testing.assert_allclose(richardson_first(f, H)[edge], d1(T_POLY)[edge], rtol=0, atol=1e-11)
    np.testing.assert_allclose(richardson_second(f, H)[edge], d2(T_POLY)[edge], rtol=0, atol=1e-10)


@pytest.mark.parametrize("h", [0.5, 1.0, 2.0])
def test_edge_formulas_error_on_quartic_gives_their_order(h):
    """f = (t - t0)^4 sampled from t0: exact f'(t0) = f''(t0) = 0, so the result *is* the error.

    Taylor: 6.29 gives +h^3 f''''/3 = 8 h^3 (order 3); 6.30 gives -7/6 h^2 f'''' = -28 h^2, i.e.
    order 2 -- the thesis' claim "O(h^3)" for 6.30 does not hold.  At the right end (h -> -h) the
    f' error flips sign (-8 h^3), the f'' error does not.
    """
    s = h * np.arange(10)
    f = s ** 4
    assert richardson_first(f, h)[0] == pytest.approx(8 * h ** 3, rel=1e-12)
    assert richardson_second(f, h)[0] == pytest.approx(-28 * h ** 2, rel=1e-12)
    g = (s - s[-1]) ** 4          # zero and flat at the right end
    assert richardson_first(g, h)[-1] == pytest.approx(-8 * h ** 3, rel=1e-12)
    assert richardson_second(g, h)[-1] == pytest.approx(-28 * h ** 2, rel=1e-12)


def test_eq_6_27_as_printed_is_a_misprint():
    """As printed, (-f(x+2h) + 8f(x+h) - 8f(x-h) - f(x-2h))/12h gives -f/6h for a constant: the
    weights do not sum to zero.  Our implementation (last term +f(x-2h)) returns 0."""
    f = np.full(8, 5.0)
    printed = (-f[4:] + 8 * f[3:-1] - 8 * f[1:-3] - f[:-4]) / 12.0
    assert np.allclose(printed, -5.0 / 6.0)
    assert np.all(richardson_first(f, 1.0) == 0.0)


def test_richardson_rejects_short_or_bad_input():
    """6 samples is the minimum (edge formula at index 1 reaches index 5)."""
    richardson_first(np.arange(MIN_SAMPLES, dtype=float), 1.0)
    with pytest.raises(InputError, match="samples"):
        richardson_first(np.arange(5.0), 1.0)
    with pytest.raises(InputError, match="samples"):
        richardson_second(np.arange(5.0), 1.0)
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(InputError, match="step"):
            richardson_first(np.arange(10.0), bad)


def test_richardson_works_along_axis_0():
    f = np.c_[np.arange(10.0) ** 2, np.arange(10.0) ** 3]
    d = richardson_first(f, 1.0)
    np.testing.assert_allclose(d[:, 0], 2 * np.arange(10.0), atol=1e-12)
    np.testing.assert_allclose(d[:, 1], 3 * np.arange(10.0) ** 2, atol=1e-11)


# ------------------------------------------------------------------------------------------------
# Thesis Tables 7.2 / 7.3: observed order p (eq. 7.1) on the analytic position of cases 1-4
# ------------------------------------------------------------------------------------------------
STEPS = [125.0 / 2 ** k for k in range(9)]          # 125 ... 0.4883 s, as in the thesis tables


def _q(case, h, where, deriv):
    """Numerical u (deriv 1) or u' (deriv 2) at t = 0 (edge) or t = 2000 s (middle) from x(t)
    sampled on [0, 4000 s] with step h."""
    t = h * np.arange(int(round(4000.0 / h)) + 1)
    f = (richardson_first if deriv == 1 else richardson_second)(case.x(t), h)
    return f[0] if where == "edge" else f[int(round(2000.0 / h))]


def _orders(case_no, where, deriv):
    case = THESIS_CASES[case_no]
    return np.array([order_estimate(_q(case, h, where, deriv), _q(case, 2 * h, where, deriv),
                                    _q(case, 4 * h, where, deriv)) for h in STEPS])


THESIS_7_3 = {  # thesis Table 7.3, p in the middle (t = 2000 s), eq. 6.27
    1: [4.013, 4.003, 4.001, 4.000, 4.000, 3.993, 4.703, 1.059, -1.876],
    2: [0.163, 3.131, 3.787, 3.947, 3.987, 3.997, 3.999, 3.997, 4.083],
    3: [4.013, 4.003, 4.001, 4.000, 4.000, 3.993, 4.703, 1.059, -1.876],
    4: [0.185, 3.132, 3.787, 3.947, 3.987, 3.997, 3.999, 4.002, 3.977],
}


@pytest.mark.parametrize("case_no", [1, 2, 3, 4])
def test_table_7_3_middle_first_derivative(case_no):
    """f' in the middle (eq. 6.27): the thesis' p to within 0.01 while truncation dominates
    (h = 125 ... 7.8 s), and for cases 1/3 p = 4 +- 0.05 down to 3.9 s.  Below ~2 s rounding of
    x (~1e5 m, eps*x/h ~ 1e-11 m/s) is as large as the truncation error and p is noise (the
    thesis' values there are noise too, and ours need not equal them)."""
    p = _orders(case_no, "middle", 1)
    print(f"\ncase {case_no} middle f' p:", np.round(np.real(p), 3))
    assert np.all(np.isreal(p[:5]))
    np.testing.assert_allclose(np.real(p[:5]), THESIS_7_3[case_no][:5], atol=0.01)
    if case_no in (1, 3):
        np.testing.assert_allclose(np.real(p[:6]), 4.0, atol=0.05)


@pytest.mark.parametrize("case_no", [1, 3])
def test_table_7_2_edge_first_derivative_is_third_order(case_no):
    """f' at t = 0 (eq. 6.29) on cases 1/3 (x = exponential + linear): p -> 3.

    The leading error is h^3/3 f'''' (1 + 1.4 k h) with k = Xu/(m - Xudot) = -6.2e-4 1/s, so p
    approaches 3 from below with a deviation that halves with h: 2.68 at 125 s, 2.98 at 7.8 s,
    within 0.002 of 3 at 0.49 s.  NOTE: the thesis' Table 7.2 gets closer to 3 at large h (2.936 at
    125 s); its middle Table 7.3 agrees with ours to 3 decimals, so the data are the same and the
    thesis' edge implementation must have differed from eq. 6.29 as printed.
    """
    p = _orders(case_no, "edge", 1)
    print(f"\ncase {case_no} edge f' p:", np.round(np.real(p), 3))
    assert np.all(np.isreal(p))
    p = np.real(p)
    assert np.all(np.diff(p) > 0) and np.all(p < 3.0 + 1e-3)      # monotone approach from below
    assert abs(p[0] - 3) < 0.35 and np.all(np.abs(p[4:] - 3) < 0.025)
    dev = 3 - p[:6]
    np.testing.assert_allclose(dev[1:] / dev[:-1], 0.5, atol=0.05)  # deviation ~ h: the h^4 term


def test_table_7_2_aliasing_gives_complex_order():
    """Case 2 at h = 62.5 s: the sinusoid (period 628 s) is under-resolved at 4h = 250 s and the
    ratio in eq. 7.1 is negative, so p is complex with imaginary part pi/ln 2 = 4.532 (thesis Table
    7.2 prints 0.943 - 4.532i; numpy's principal branch gives +4.532i)."""
    p = _orders(2, "edge", 1)
    assert np.iscomplexobj(p) and abs(p[1].imag) == pytest.approx(np.pi / np.log(2), rel=1e-12)
    assert abs(p[-1].real - 3.24) < 0.02          # thesis 3.239 at 0.4883 s


@pytest.mark.parametrize("case_no", [1, 3])
def test_edge_second_derivative_is_only_second_order(case_no):
    """f'' at t = 0 (eq. 6.30): measured p -> 2 (1.68 at 125 s, 1.999 at 0.49 s), confirming the
    Taylor expansion (error -7/6 h^2 f''''); the thesis' "O(h^3)" is not what the formula does.
    In the middle (eq. 6.28) p = 4 +- 0.02 while truncation dominates (h >= 31 s; f'' amplifies
    rounding by 1/h^2 so the usable range is shorter than for f')."""
    p_edge = np.real(_orders(case_no, "edge", 2))
    p_mid = np.real(_orders(case_no, "middle", 2))
    print(f"\ncase {case_no} edge f'' p:", np.round(p_edge, 3))
    print(f"case {case_no} middle f'' p:", np.round(p_mid, 3))
    assert np.all(np.abs(p_edge[4:] - 2.0) < 0.025) and abs(p_edge[-1] - 2.0) < 0.002
    np.testing.assert_allclose(p_mid[:3], 4.0, atol=0.02)


def test_order_estimate_real_and_complex():
    assert order_estimate(1.0 + 1 / 16, 1.0 + 1 / 8, 1.0 + 1 / 4) == pytest.approx(1.0)
    e = lambda h: 1 + 0.3 * h ** 4
    assert order_estimate(e(0.1), e(0.2), e(0.4)) == pytest.approx(4.0)
    p = order_estimate(1.0, 2.0, 0.0)             # ratio (2 - 0)/(1 - 2) = -2
    assert np.iscomplex(p) and p == pytest.approx(1.0 + 1j * np.pi / np.log(2))


# ------------------------------------------------------------------------------------------------
# Body-frame transform (eqs. 6.17-6.22)
# ------------------------------------------------------------------------------------------------
U0, RAD = 8.0, 500.0
W = U0 / RAD                                      # yaw rate 0.016 rad/s


def _circle(t, beta=0.0, psi0=1.0):
    """Steady turn to starboard: heading psi = psi0 + W t (clockwise), course psi + beta.
    Body velocities are then u = U cos(beta), v = U sin(beta), r = W, all constant."""
    psi = psi0 + W * t
    x = (U0 / W) * np.sin(psi + beta)
    y = -(U0 / W) * np.cos(psi + beta)
    return x, y, np.angle(np.exp(1j * psi))        # heading given wrapped to (-pi, pi]


def _bounds(h):
    """Truncation bounds for the circle: |x^(n)|, |y^(n)| <= U W^(n-1).  u mixes two derivatives."""
    fd = lambda n: U0 * W ** (n - 1)
    interior = dict(vel=2 * h ** 4 / 30 * fd(5),
                    acc=2 * h ** 4 / 90 * fd(6) + W * 2 * h ** 4 / 30 * fd(5))
    edge = dict(vel=2 * h ** 3 / 3 * fd(4), acc=2 * 7 / 6 * h ** 2 * fd(4) + W * 2 * h ** 3 / 3 * fd(4))
    return interior, edge


@pytest.mark.parametrize("beta_deg", [0.0, -6.0])
def test_circle_gives_constant_body_velocities(beta_deg):
    """A circle at constant speed (the heading passes +-180 deg several times; unwrapping must
    handle it).  beta = 0: u = U, v = 0; beta = -6 deg (bow turned into the turn, as a ship drifts
    in a starboard turn): v = U sin(beta) = -0.836 m/s.  r = W, u' = v' = r' = 0.

    Tolerance: 1.5 x the truncation bound from the Taylor terms (interior: h^4 U W^4 / 15 = 3.5e-8
    m/s for u at h = 1 s; edges: 2/3 h^3 U W^3 = 2.2e-5 m/s) plus a rounding allowance
    (eps * R / h^2 * 64/12 ~ 1e-12).  r and r' come from a linear psi, so they are exact.
    """
    h, beta = 1.0, np.deg2rad(beta_deg)
    t = h * np.arange(601)
    df = body_kinematics(t, *_circle(t, beta), h)
    interior, edge = _bounds(h)
    rnd = 1e3 * EPS * RAD / h ** 2
    ref = {C.U: U0 * np.cos(beta), C.V: U0 * np.sin(beta), C.UDOT: 0.0, C.VDOT: 0.0}
    for col, exact in ref.items():
        kind = "vel" if col in (C.U, C.V) else "acc"
        err = np.abs(df[col].to_numpy() - exact)
        assert err[2:-2].max() < 1.5 * interior[kind] + rnd, col
        assert err.max() < 1.5 * edge[kind] + rnd, col
    np.testing.assert_allclose(df[C.R], W, rtol=1e-12)
    np.testing.assert_allclose(df[C.RDOT], 0.0, atol=1e-13)
    assert np.all(np.diff(df[C.PSI]) > 0)                          # unwrapped heading


def test_straight_acceleration_along_x_and_y():
    """Straight line at heading 30 deg, x along the course = analytic case 3: u = u(t), v = 0,
    u' = du/dt to the interior truncation error (~1e-10 at h = 1 s)."""
    case, h, chi = THESIS_CASES[3], 1.0, np.deg2rad(30.0)
    t = h * np.arange(2001)
    s = case.x(t)
    df = body_kinematics(t, s * np.cos(chi), s * np.sin(chi), np.full_like(t, chi), h)
    np.testing.assert_allclose(df[C.U][2:-2], case.u(t)[2:-2], atol=1e-10)
    np.testing.assert_allclose(df[C.V], 0.0, atol=1e-9)
    np.testing.assert_allclose(df[C.UDOT][2:-2], case.udot(t)[2:-2], atol=1e-10)
    np.testing.assert_allclose(df[C.R], 0.0, atol=1e-14)


def test_finer_input_is_decimated_to_the_differentiation_step():
    """A 0.1 s track differentiated with h = 1 s equals the 1 s track differentiated with h = 1 s
    (the thesis' "differentiation step"): the grid hits the samples, so nothing is interpolated."""
    t_fine = 0.1 * np.arange(6001)
    t_coarse = 1.0 * np.arange(601)
    a = body_kinematics(t_fine, *_circle(t_fine, -0.1), 1.0)
    b = body_kinematics(t_coarse, *_circle(t_coarse, -0.1), 1.0)
    assert len(a) == len(b) == 601
    for col in (C.T, C.U, C.V, C.UDOT, C.VDOT, C.R):
        np.testing.assert_allclose(a[col], b[col], rtol=0, atol=1e-9)


def test_body_kinematics_rejects_degenerate_input():
    t = np.arange(20.0)
    x, y, psi = _circle(t)
    with pytest.raises(InputError, match="constant"):
        body_kinematics(t, np.ones(20), np.ones(20), np.zeros(20), 1.0)
    with pytest.raises(InputError, match="x_m"):
        body_kinematics(t, np.r_[x[:5], np.nan, x[6:]], y, psi, 1.0)
    with pytest.raises(InputError, match="psi_rad"):
        body_kinematics(t, x, y, np.r_[psi[:3], np.inf, psi[4:]], 1.0)
    with pytest.raises(InputError, match="samples"):
        body_kinematics(t[:5], x[:5], y[:5], psi[:5], 1.0)
    with pytest.raises(InputError, match="lengths"):
        body_kinematics(t, x[:-1], y, psi, 1.0)
    with pytest.raises(InputError, match="quarter"):
        body_kinematics(t, x, y, psi, 6.0)
    with pytest.raises(InputError, match="strictly increasing"):
        body_kinematics(t[::-1], x, y, psi, 1.0)
    # pure yaw on the spot is a legitimate motion (thesis App. J): x, y constant, psi turning
    df = body_kinematics(t, np.zeros(20), np.zeros(20), 0.01 * t, 1.0)
    np.testing.assert_allclose(df[C.R], 0.01)
    np.testing.assert_allclose(df[C.U], 0.0, atol=1e-12)


def test_track_kinematics_carries_other_columns():
    """delta, n, known forces ride along, interpolated onto the h-grid; a simulator's u_mps is
    replaced by the differentiated one."""
    t = 0.5 * np.arange(401)
    x, y, psi = _circle(t)
    data = pd.DataFrame({C.T: t, C.X: x, C.Y: y, C.PSI: psi, C.DELTA: 0.01 * t,
                         C.N_PROP: np.full_like(t, 1.75), C.FX: 3.0 * t, C.U: np.full_like(t, -99.0),
                         "note": ["a"] * t.size})
    kin = track_kinematics(Track(data, TrackMeta(name="circle")), 2.0, "ma:3")
    assert len(kin) == 101 and kin.attrs["filter"] == "ma:3" and kin.attrs["h_s"] == 2.0
    np.testing.assert_allclose(kin[C.DELTA], 0.01 * kin[C.T], atol=1e-12)
    np.testing.assert_allclose(kin[C.FX], 3.0 * kin[C.T], atol=1e-9)
    np.testing.assert_allclose(kin[C.N_PROP], 1.75)
    assert "note" not in kin
    # a 3-point mean scales a sampled sinusoid by (1 + 2 cos(W h)) / 3: the circle shrinks a little
    # (u = 7.99727 instead of 8 at h = 2 s) -- the price of the thesis' moving-average filter
    # (tolerance: the h^4 truncation of eq. 6.27 at h = 2 s, U (W h)^4 / 15 = 5.6e-7 m/s)
    np.testing.assert_allclose(kin[C.U][3:-3], U0 * (1 + 2 * np.cos(W * 2.0)) / 3, atol=6e-7)
    with pytest.raises(InputError, match="circle.*y_m"):
        track_kinematics(Track(data.drop(columns=[C.Y]), TrackMeta(name="circle")), 1.0)


# ------------------------------------------------------------------------------------------------
# Resampling
# ------------------------------------------------------------------------------------------------
def test_resample_uniform_linear_and_unwrapped():
    """Irregular time stamps; a linear signal is reproduced exactly, and a heading that crosses
    +-180 deg is interpolated along the short way round (unwrapped first)."""
    t = np.array([0.0, 0.3, 1.1, 1.9, 2.0, 3.7, 4.2, 5.0, 6.1, 7.0, 8.0])
    psi = np.angle(np.exp(1j * (np.pi - 0.1 + 0.05 * t)))        # wraps from +pi to -pi
    df = pd.DataFrame({C.T: t, "lin": 2.0 * t - 1.0, C.PSI: psi})
    out = resample_uniform(df, 1.0)
    np.testing.assert_allclose(out[C.T], np.arange(9.0))
    np.testing.assert_allclose(out["lin"], 2.0 * np.arange(9.0) - 1.0, atol=1e-12)
    np.testing.assert_allclose(out[C.PSI], np.pi - 0.1 + 0.05 * np.arange(9.0), atol=1e-12)
    assert list(resample_uniform(df, 1.0, columns=["lin"]).columns) == [C.T, "lin"]


def test_resample_uniform_errors():
    df = pd.DataFrame({C.T: np.arange(40.0), "a": np.arange(40.0)})
    with pytest.raises(InputError, match="positive"):
        resample_uniform(df, 0.0)
    with pytest.raises(InputError, match="positive"):
        resample_uniform(df, -1.0)
    with pytest.raises(InputError, match="quarter"):
        resample_uniform(df, 10.0)
    with pytest.raises(InputError, match="samples"):
        resample_uniform(df, 8.0)                                 # 5 points < 6
    with pytest.raises(InputError, match="strictly increasing"):
        resample_uniform(df.assign(t_s=np.r_[0.0, 2.0, 1.0, np.arange(3.0, 40.0)]), 1.0)
    with pytest.raises(InputError, match="'b'"):
        resample_uniform(df, 1.0, columns=["b"])
    with pytest.raises(InputError, match="t_s"):
        resample_uniform(df.drop(columns=[C.T]), 1.0)


# ------------------------------------------------------------------------------------------------
# Filters (thesis §6.2.2) and the filter spec
# ------------------------------------------------------------------------------------------------
def test_moving_average_eq_6_31_and_ramp():
    """eq. 6.31 for window 5 in the interior; a ramp passes unchanged everywhere (the window
    shrinks symmetrically at the ends, so no phase shift), also with a large offset (no running-sum
    drift: error < 1e-9 m on 1e5 m)."""
    a = np.array([0.0, 3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0])
    g = moving_average(a, 5)
    assert g[4] == pytest.approx((a[2] + a[3] + a[4] + a[5] + a[6]) / 5)
    assert g[2] == pytest.approx(a[:5].mean()) and g[1] == pytest.approx(a[:3].mean())
    assert g[0] == a[0] and g[-1] == a[-1] and g[-2] == pytest.approx(a[-3:].mean())
    ramp = 1e5 + 7.3 * np.arange(2000.0)
    np.testing.assert_allclose(moving_average(ramp, 21), ramp, rtol=0, atol=1e-9)
    for bad in (4, 0, -3, 2.0, 11):
        with pytest.raises(InputError, match="window"):
            moving_average(a, bad)


def test_savgol_preserves_a_cubic():
    t = np.linspace(-3, 5, 101)
    cubic = 0.2 * t ** 3 - t ** 2 + 4 * t + 7
    np.testing.assert_allclose(savgol(cubic, 11, 3), cubic, atol=1e-10)
    with pytest.raises(InputError, match="polyorder"):
        savgol(cubic, 5, 5)


def test_parse_filter():
    assert parse_filter("none") == FilterSpec("none")
    assert parse_filter(" MA:5 ") == FilterSpec("ma", 5)
    assert parse_filter("savgol:11,3") == FilterSpec("savgol", 11, 3)
    assert str(parse_filter("savgol:11, 3")) == "savgol:11,3"
    assert parse_filter(FilterSpec("ma", 3)) == FilterSpec("ma", 3) and parse_filter(None).kind == "none"
    for bad in ("ma", "ma:4", "ma:x", "ma:0", "savgol:5", "savgol:5,5", "savgol:6,2", "kalman", "",
                "ma:5,2"):
        with pytest.raises(InputError, match=repr(bad).replace("\\", "\\\\")[1:-1] or "spec"):
            parse_filter(bad)
    with pytest.raises(InputError):
        parse_filter(5)


def test_filter_before_differentiation_keeps_a_straight_line():
    """ma / savgol on a constant-speed straight line change nothing: u = U, v = 0."""
    t = np.arange(200.0)
    x, y = 3.0 * t + 10.0, 4.0 * t
    psi = np.full_like(t, np.arctan2(4.0, 3.0))
    for spec in ("ma:7", "savgol:9,2"):
        df = body_kinematics(t, x, y, psi, 1.0, spec)
        np.testing.assert_allclose(df[C.U], 5.0, atol=1e-9)
        np.testing.assert_allclose(df[C.V], 0.0, atol=1e-9)
        assert df.attrs["filter"] == spec
