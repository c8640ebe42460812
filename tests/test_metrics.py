"""Manoeuvre metrics on synthetic tracks whose answers are known analytically."""
import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import brentq

from shipid.engine import columns as C
from shipid.engine.errors import InputError
from shipid.engine.metrics import (
    InitialTurning,
    fit_circle,
    imo_check,
    initial_turning_distance,
    rudder_execute_time,
    track_metrics,
    turning_metrics,
    zigzag_10_limits,
    zigzag_metrics,
)
from shipid.engine.track import Track, TrackMeta

D2R = math.pi / 180.0
RATE = 2.32  # deg/s, rudder rate (full scale)


def wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def ramp_rudder(t, events, rate=RATE):
    """Rudder (deg): 0, then from each event time moving at `rate` towards its target."""
    out = np.zeros_like(t)
    level = 0.0
    for k, (te, target) in enumerate(events):
        t_next = events[k + 1][0] if k + 1 < len(events) else np.inf

        def seg(tt, level=level, te=te, target=target):
            return level + np.sign(target - level) * np.minimum(rate * (tt - te), abs(target - level))
        m = (t >= te) & (t < t_next)
        out[m] = seg(t[m])
        if np.isfinite(t_next):
            level = float(seg(t_next))
    return out


# --------------------------------------------------------------------------------------------
# turning circle: straight approach, execute, straight for t_s seconds, then an exact circle
# --------------------------------------------------------------------------------------------
R, U, L = 800.0, 8.0, 320.0
T_EXEC, T_STRAIGHT = 20.3, 12.0      # execute off the sample grid; heading starts 12 s later
PSI0 = math.radians(170.0)           # so the heading wraps through +-180 deg


def turning_df(side=1, dt=1.0, end_deg=900.0, rudder=35.0):
    tc = T_EXEC + T_STRAIGHT
    t_end = tc + math.radians(end_deg) * R / U
    t = np.arange(0.0, t_end + 1e-9, dt)
    e1 = np.array([math.cos(PSI0), math.sin(PSI0)])
    e2 = np.array([-math.sin(PSI0), math.cos(PSI0)])
    th = np.clip(U * (t - tc) / R, 0.0, None)
    straight = U * np.minimum(t - tc, 0.0)          # <= 0 before the circle starts
    p = (np.outer(straight + R * np.sin(th), e1) + np.outer(side * R * (1 - np.cos(th)), e2)
         + np.array([100.0, -50.0]))
    delta = ramp_rudder(t, [(T_EXEC, side * rudder)])
    return pd.DataFrame({C.T: t, C.X: p[:, 0], C.Y: p[:, 1], C.PSI: wrap(PSI0 + side * th),
                         C.DELTA: np.radians(delta), C.N_PROP: 1.75, C.U: U})


@pytest.mark.parametrize("side", [1, -1])
@pytest.mark.parametrize("dt,tol", [(1.0, 1e-3), (5.0, 1e-2)])
def test_turning_circle_exact(side, dt, tol):
    # Error budget: the execute is exact (linear rudder ramp, >= 2 samples on it even at 5 s);
    # heading is linear in t on the circle, so the local cubic finds the crossing time exactly;
    # positions by the 4-point cubic err by <= (9/16) h^4 / 4! * R (U/R)^4 = 1.2e-4 m at h = 5 s;
    # the Kasa fit of exact circle points is exact.  Tolerances are ~10-100x these bounds.
    m = turning_metrics(turning_df(side, dt), L)
    assert m.side == ("starboard" if side > 0 else "port")
    assert m.execute_time_s == pytest.approx(T_EXEC, abs=1e-9)
    assert m.advance_m == pytest.approx(U * T_STRAIGHT + R, abs=tol)
    assert m.transfer_m == pytest.approx(R, abs=tol)
    assert m.tactical_diameter_m == pytest.approx(2 * R, abs=tol)
    assert m.steady_turning_diameter_m == pytest.approx(2 * R, abs=tol)
    assert m.time_to_90_s == pytest.approx(T_STRAIGHT + 0.5 * math.pi * R / U, abs=tol / U)
    assert m.time_to_180_s == pytest.approx(T_STRAIGHT + math.pi * R / U, abs=tol / U)
    assert m.advance_L == pytest.approx((U * T_STRAIGHT + R) / L, abs=tol / L)
    assert m.transfer_L == pytest.approx(R / L, abs=tol / L)
    assert m.tactical_diameter_L == pytest.approx(2 * R / L, abs=tol / L)
    assert m.notes == ()


def test_turning_with_rudder_applied_from_the_start():
    t = np.arange(0.0, 1200.0, 2.0)
    th = U * t / R
    df = pd.DataFrame({C.T: t, C.X: R * np.sin(th), C.Y: -R * (1 - np.cos(th)), C.PSI: wrap(-th),
                       C.DELTA: np.radians(np.full(t.size, -35.0))})
    assert rudder_execute_time(df) == 0.0
    m = turning_metrics(df, L)
    assert m.side == "port"
    assert (m.advance_m, m.transfer_m, m.tactical_diameter_m) == pytest.approx((R, R, 2 * R), abs=1e-3)
    assert track_metrics(df, L)["manoeuvre"] == "turning"


def test_steady_diameter_falls_back_to_beyond_180():
    m = turning_metrics(turning_df(end_deg=400.0), L)   # < 540 + 90 deg: use the part beyond 180
    assert m.steady_turning_diameter_m == pytest.approx(2 * R, abs=1e-6)


@pytest.mark.parametrize("side", [1, -1])
def test_steady_diameter_of_a_turn_ending_in_a_pull_out(side):
    # A turning circle followed by a pull-out (the MARIN turning files): the circle of 900 deg,
    # then the rudder back to midships and a straight run along the tangent for 600 s.  The
    # steady diameter must come from the circle alone (exact here: the Kasa fit of exact circle
    # points); fitting the last 360 deg of heading of the whole track would take in the straight.
    df = turning_df(side, dt=1.0, end_deg=900.0)
    t_rel = float(df[C.T].iloc[-1])
    last = df.iloc[-1]
    t2 = t_rel + np.arange(1.0, 601.0)
    psi = float(last[C.PSI])
    ext = pd.DataFrame({C.T: t2, C.X: last[C.X] + U * (t2 - t_rel) * math.cos(psi),
                        C.Y: last[C.Y] + U * (t2 - t_rel) * math.sin(psi), C.PSI: psi,
                        C.DELTA: np.radians(side * np.maximum(35.0 - RATE * (t2 - t_rel), 0.0)),
                        C.N_PROP: 1.75, C.U: U})
    m = turning_metrics(pd.concat([df, ext], ignore_index=True), L)
    assert m.tactical_diameter_m == pytest.approx(2 * R, abs=1e-3)
    assert m.steady_turning_diameter_m == pytest.approx(2 * R, abs=1e-3)
    assert any("pull-out" in n for n in m.notes)


def test_track_without_180_gives_none():
    m = turning_metrics(turning_df(end_deg=150.0), L)
    assert m.advance_m == pytest.approx(U * T_STRAIGHT + R, abs=1e-3)
    assert m.tactical_diameter_m is None and m.tactical_diameter_L is None
    assert m.time_to_180_s is None and m.steady_turning_diameter_m is None
    assert any("180" in n for n in m.notes)
    m = turning_metrics(turning_df(end_deg=60.0), L)
    assert m.advance_m is None and m.transfer_m is None and m.time_to_90_s is None
    assert any("90" in n for n in m.notes)


@pytest.mark.parametrize("dt", [1.0, 5.0])
def test_initial_turning_distance(dt):
    # straight part after execute plus the arc to 10 deg; chords shorten the arc by R th^3/24 per
    # step (th = U dt / R), < 0.02 m here
    # step, < 0.02 m here.  A 10 deg ramp lasts 4.3 s: at dt = 5 s no sample lies on it, so the
    # execute is the last still sample (documented: error < one sample interval, here 0.3 s),
    # and the distance grows by U * (T_EXEC - execute).
    df = turning_df(1, dt, end_deg=30.0, rudder=10.0)
    te = rudder_execute_time(df)
    assert T_EXEC - dt <= te <= T_EXEC + 1e-9
    if dt == 1.0:
        assert te == pytest.approx(T_EXEC, abs=1e-9)
    it = initial_turning_distance(df, L)
    exact = U * T_STRAIGHT + R * math.radians(10.0) + U * (T_EXEC - te)
    assert isinstance(it, InitialTurning)
    assert it.distance_m == pytest.approx(exact, abs=0.02)
    assert it.distance_L == pytest.approx(exact / L, abs=0.02 / L)
    assert it.time_s == pytest.approx(T_STRAIGHT + math.radians(10.0) * R / U + T_EXEC - te, abs=1e-3)


def test_fit_circle():
    a = np.linspace(0.3, 2.0, 40)
    xc, yc, r = fit_circle(5e5 + 123.0 * np.cos(a), -7e4 + 123.0 * np.sin(a))
    assert (xc, yc, r) == pytest.approx((5e5, -7e4, 123.0), abs=1e-6)


# --------------------------------------------------------------------------------------------
# rudder execute
# --------------------------------------------------------------------------------------------
def test_execute_time_rules():
    t = np.arange(0.0, 60.0, 0.5)
    df = pd.DataFrame({C.T: t, C.DELTA: np.radians(ramp_rudder(t, [(7.3, -20.0)]))})
    assert rudder_execute_time(df) == pytest.approx(7.3, abs=1e-9)
    # noisy rudder with a trim angle on the approach: still at the start of the ramp
    rng = np.random.default_rng(1)
    noisy = df.copy()
    noisy[C.DELTA] = np.radians(0.8 + ramp_rudder(t, [(7.3, -20.0)]) + rng.normal(0, 0.05, t.size))
    assert rudder_execute_time(noisy) == pytest.approx(7.3, abs=0.1)
    # rudder already applied at the first sample
    on = pd.DataFrame({C.T: t, C.DELTA: np.radians(np.full(t.size, 35.0))})
    assert rudder_execute_time(on) == 0.0
    # rudder never moves
    with pytest.raises(InputError, match="no rudder execute"):
        rudder_execute_time(pd.DataFrame({C.T: t, C.DELTA: 0.0 * t}))
    with pytest.raises(InputError, match="delta_rad"):
        rudder_execute_time(pd.DataFrame({C.T: t}))


# --------------------------------------------------------------------------------------------
# zig-zag: heading change = A0 (1 + g tau) sin(w tau) after execute; rudder reverses when it
# crosses +-switch; extremes and crossings solved from the analytic function
# --------------------------------------------------------------------------------------------
A0, G, W, SW, RUD, T_EX = 16.0, 0.002, 2 * math.pi / 200.0, 10.0, 10.0, 30.0
PSI_Z0 = math.radians(352.0)


def hc_fun(tau):
    return A0 * (1 + G * tau) * np.sin(W * tau)


def hc_dot(tau):
    return A0 * (G * np.sin(W * tau) + (1 + G * tau) * W * np.cos(W * tau))


def zigzag_truth():
    """Reversal times (rel. to execute), extreme times and overshoots for 4 reversals."""
    rev, ext = [], []
    for k in range(4):
        base = k * math.pi / W
        sign = 1 if k % 2 == 0 else -1
        rev.append(brentq(lambda tau: sign * hc_fun(tau) - SW, base, base + 0.5 * math.pi / W))
        ext.append(brentq(hc_dot, base + 0.3 * math.pi / W, base + 0.7 * math.pi / W))
    over = [abs(hc_fun(e)) - SW for e in ext]
    return rev, ext, over


def zigzag_df(first=1, dt=0.5, noise_deg=0.0, rudder_noise_deg=0.0, seed=0):
    rev, ext, _ = zigzag_truth()
    t = np.arange(0.0, T_EX + 3.5 * math.pi / W + 30.0, dt)
    tau = t - T_EX
    hc = np.where(tau > 0, hc_fun(np.clip(tau, 0, None)), 0.0)
    events = [(T_EX, first * RUD)] + [(T_EX + r, first * RUD * (-1) ** (k + 1)) for k, r in enumerate(rev)]
    delta = ramp_rudder(t, events)
    rng = np.random.default_rng(seed)
    psi = PSI_Z0 + first * np.radians(hc + rng.normal(0, noise_deg, t.size) * (noise_deg > 0))
    delta = delta + rng.normal(0, rudder_noise_deg, t.size) * (rudder_noise_deg > 0)
    x = np.cumsum(U * np.cos(psi)) * dt
    y = np.cumsum(U * np.sin(psi)) * dt
    return pd.DataFrame({C.T: t, C.X: x, C.Y: y, C.PSI: wrap(psi), C.DELTA: np.radians(delta),
                         C.N_PROP: 1.75})


@pytest.mark.parametrize("first", [1, -1])
@pytest.mark.parametrize("dt,tol", [(0.5, 1e-4), (5.0, 1e-2)])
def test_zigzag_overshoots_exact(first, dt, tol):
    # The 3-point parabola through the samples around an extreme errs by O(A w^4 h^4) deg:
    # 16 (0.0314 * 5)^4 = 0.0097 deg at h = 5 s, 6e-7 deg at 0.5 s.
    rev, ext, over = zigzag_truth()
    z = zigzag_metrics(zigzag_df(first, dt))
    assert z.first_direction == ("starboard" if first > 0 else "port")
    assert z.switch_deg == SW and z.rudder_deg == RUD
    assert z.execute_time_s == pytest.approx(T_EX, abs=1e-9)
    assert z.heading_ref_deg == pytest.approx(math.degrees(wrap(PSI_Z0)), abs=1e-9)
    assert len(z.overshoot_deg) == 4 and len(z.reversal_times_s) == 4
    # a 20 deg reversal lasts 8.6 s: resolved by >= 2 samples at 0.5 s (exact), by at most one
    # at 5 s, where the start is the last still sample (< one sample interval early)
    for got, r in zip(z.reversal_times_s, rev):
        if dt < 1.0:
            assert got == pytest.approx(T_EX + r, abs=1e-6)
        else:
            assert T_EX + r - dt <= got <= T_EX + r + 1e-9
    assert z.overshoot_deg == pytest.approx(over, abs=tol)
    assert z.overshoot_time_s == pytest.approx([T_EX + e for e in ext], abs=max(2 * dt * dt, 0.05))
    assert all(o > 0 for o in z.overshoot_deg)
    assert over[0] < over[1] < over[2]   # growing amplitude: the list keeps the order


@pytest.mark.parametrize("first", [1, -1])
def test_zigzag_noisy(first):
    _, _, over = zigzag_truth()
    z = zigzag_metrics(zigzag_df(first, 0.5, noise_deg=0.05, rudder_noise_deg=0.05, seed=3))
    assert z.switch_deg == SW and z.rudder_deg == RUD
    assert z.first_direction == ("starboard" if first > 0 else "port")
    assert len(z.overshoot_deg) == 4
    assert z.overshoot_deg == pytest.approx(over, abs=0.1)


def test_zigzag_given_switch_and_incomplete_last():
    df = zigzag_df(1, 0.5)
    df = df[df[C.T] < T_EX + 3.5 * math.pi / W - 20.0]     # cut before the 4th extreme
    _, _, over = zigzag_truth()
    z = zigzag_metrics(df, switch_deg=10.0, rudder_deg=10.0)
    assert z.overshoot_deg == pytest.approx(over[:3], abs=1e-4)
    assert any("overshoot 4" in n for n in z.notes)


def test_zigzag_rejects_turning():
    with pytest.raises(InputError, match="reversal"):
        zigzag_metrics(turning_df())


# --------------------------------------------------------------------------------------------
# IMO criteria
# --------------------------------------------------------------------------------------------
def test_zigzag_10_limits_three_regimes():
    assert zigzag_10_limits(50.0, 10.0) == (10.0, 25.0)                     # L/V = 5 s
    assert zigzag_10_limits(200.0, 10.0) == pytest.approx((15.0, 32.5))     # L/V = 20 s
    assert zigzag_10_limits(400.0, 10.0) == (20.0, 40.0)                    # L/V = 40 s
    assert zigzag_10_limits(100.0, 10.0) == pytest.approx((10.0, 25.0))     # continuous at 10 s
    assert zigzag_10_limits(300.0, 10.0) == pytest.approx((20.0, 40.0))     # and at 30 s
    with pytest.raises(InputError):
        zigzag_10_limits(100.0, 0.0)


def test_imo_check():
    tm = turning_metrics(turning_df(), L)
    z = zigzag_metrics(zigzag_df())
    res = imo_check(turning=tm, zigzag_10=z, zigzag_20=z, initial=1.0, L=L, speed=U)   # L/V = 40 s
    assert res["advance"] == {"value": pytest.approx((U * T_STRAIGHT + R) / L, abs=1e-5),
                              "limit": 4.5, "pass": True, "unit": "L"}
    assert res["tactical_diameter"]["limit"] == 5.0 and res["tactical_diameter"]["pass"] is True
    assert res["initial_turning"] == {"value": 1.0, "limit": 2.5, "pass": True, "unit": "L"}
    assert res["zigzag_10_first_overshoot"]["limit"] == 20.0
    assert res["zigzag_10_second_overshoot"]["limit"] == 40.0
    assert res["zigzag_20_first_overshoot"]["limit"] == 25.0
    small = imo_check(turning=turning_metrics(turning_df(), 200.0), L=200.0, speed=U)
    assert small["advance"]["value"] == pytest.approx(4.48, abs=1e-5)      # (96 + 800) / 200
    assert small["advance"]["pass"] is True
    assert small["tactical_diameter"]["value"] == pytest.approx(8.0, abs=1e-5)
    assert small["tactical_diameter"]["pass"] is False


def test_imo_check_missing_values():
    tm = turning_metrics(turning_df(end_deg=150.0), L)
    res = imo_check(turning=tm)
    assert res["tactical_diameter"]["value"] is None and res["tactical_diameter"]["pass"] is None
    with pytest.raises(InputError):
        imo_check(zigzag_10=zigzag_metrics(zigzag_df()))


# --------------------------------------------------------------------------------------------
# one call for any track
# --------------------------------------------------------------------------------------------
def test_track_metrics_turning_detected_and_json():
    out = track_metrics(turning_df(), L)
    json.dumps(out)
    assert out["manoeuvre"] == "turning"
    assert out["advance_m"] == pytest.approx(U * T_STRAIGHT + R, abs=1e-3)
    assert out["tactical_diameter_L"] == pytest.approx(2 * R / L, abs=1e-5)
    assert out["steady_turning_diameter_m"] == pytest.approx(2 * R, abs=1e-3)
    assert out["speed_mps"] == pytest.approx(U)
    assert set(out["imo"]) == {"advance", "tactical_diameter"}
    assert type(out["advance_m"]) is float


def test_track_metrics_zigzag_from_track_meta():
    meta = TrackMeta(name="zz", manoeuvre="zigzag", extra=(("rudder_deg", 10), ("switch_deg", 10)))
    df = zigzag_df(-1)
    out = track_metrics(Track(df, meta), L)
    json.dumps(out)
    _, _, over = zigzag_truth()
    assert out["manoeuvre"] == "zigzag" and out["first_direction"] == "port"
    assert out["overshoot_deg"] == pytest.approx(over, abs=1e-4)
    assert len(out["overshoot_time_s"]) == 4
    assert out["initial_turning_distance_L"] is not None
    assert {"zigzag_10_first_overshoot", "zigzag_10_second_overshoot", "initial_turning"} <= set(out["imo"])
    assert out["imo"]["zigzag_10_first_overshoot"]["value"] == pytest.approx(over[0], abs=1e-4)
    # detection from the rudder signal gives the same
    assert track_metrics(df, L)["overshoot_deg"] == pytest.approx(out["overshoot_deg"])


def test_track_metrics_no_manoeuvre():
    t = np.arange(0.0, 50.0, 1.0)
    df = pd.DataFrame({C.T: t, C.X: U * t, C.Y: 0 * t, C.PSI: 0 * t, C.DELTA: 0 * t})
    assert track_metrics(df, L)["manoeuvre"] == "none"
