"""Noise model statistics and the RTS smoother against Richardson differentiation."""
import math

import numpy as np
import pandas as pd
import pytest

from shipid.engine import columns as C
from shipid.engine.errors import InputError
from shipid.engine.kinematics import body_kinematics
from shipid.engine.kinematics.smoothing import (
    diff_noise_sigma,
    rts_smooth,
    smoothed_kinematics,
    smoothed_regression_data,
    smoothed_track_kinematics,
)
from shipid.engine.noise import DGPS, RTK, NoiseModel
from shipid.engine.regression import FitSettings, regression_data
from shipid.engine.ship import load_ship
from shipid.engine.sim import ZigZag, simulate

KIN = (C.U, C.V, C.R, C.UDOT, C.VDOT, C.RDOT)


@pytest.fixture(scope="module")
def ship():
    return load_ship("kvlcc2")


@pytest.fixture(scope="module")
def zigzag(ship):
    return simulate(ship, ZigZag(10, first="starboard"), dt=0.5).track


def test_presets():
    assert (RTK.sigma_pos_m, RTK.sigma_psi_deg) == (0.02, 0.05)
    assert (DGPS.sigma_pos_m, DGPS.sigma_psi_deg) == (1.0, 0.3)
    nm = NoiseModel.preset("dgps", rate_hz=10, seed=4)
    assert nm.rate_hz == 10 and nm.seed == 4 and nm.sigma_pos_m == 1.0
    with pytest.raises(InputError, match="unknown noise preset"):
        NoiseModel.preset("gnss")
    with pytest.raises(InputError, match="dropout_prob"):
        NoiseModel(1.0, 0.3, dropout_prob=1.0)


def test_noise_statistics_seeded(zigzag):
    clean = NoiseModel(0.0, 0.0, rate_hz=2.0).apply(zigzag)
    nm = NoiseModel(sigma_pos_m=1.0, sigma_psi_deg=0.3, rate_hz=2.0, seed=11)
    a, b = nm.apply(zigzag), nm.apply(zigzag)
    pd.testing.assert_frame_equal(a.data, b.data)                     # seeded: reproducible
    c = NoiseModel(1.0, 0.3, rate_hz=2.0, seed=12).apply(zigzag)
    assert not np.allclose(a.data[C.X], c.data[C.X])
    assert np.allclose(np.diff(a.data[C.T]), 0.5)
    assert set(a.data.columns) == {C.T, C.X, C.Y, C.PSI, C.DELTA, C.N_PROP, C.THRUST}   # no u, v, r, forces
    n = len(a.data)
    for col, sigma in ((C.X, 1.0), (C.Y, 1.0), (C.PSI, math.radians(0.3))):
        e = a.data[col].to_numpy() - clean.data[col].to_numpy()
        se = sigma / math.sqrt(2 * n)                                 # std error of a std estimate
        assert abs(e.std() - sigma) < 4 * se, (col, e.std(), sigma)
        assert abs(e.mean()) < 4 * sigma / math.sqrt(n)
    # the difference estimator recovers the noise level from the noisy track alone
    assert diff_noise_sigma(a.data[C.X]) == pytest.approx(1.0, rel=0.1)


def test_quantisation_and_dropouts(zigzag):
    nm = NoiseModel(0.0, 0.0, rate_hz=1.0, quantisation_m=0.5, quantisation_deg=0.1, dropout_prob=0.2, seed=3)
    tr = nm.apply(zigzag)
    x = tr.data[C.X].to_numpy()
    assert np.allclose(x / 0.5, np.round(x / 0.5))
    psi = np.degrees(tr.data[C.PSI].to_numpy())
    assert np.allclose(psi / 0.1, np.round(psi / 0.1), atol=1e-6)
    n_full = int(math.floor(zigzag.data[C.T].iloc[-1])) + 1
    kept = len(tr.data) - 2
    frac = 1 - kept / (n_full - 2)
    assert abs(frac - 0.2) < 4 * math.sqrt(0.2 * 0.8 / n_full)
    assert tr.data[C.T].iloc[0] == 0 and tr.data[C.T].iloc[-1] == n_full - 1


def test_rts_exact_on_quadratic_and_irregular_times():
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0, 100, 300))
    f = 3.0 + 2.0 * t - 0.01 * t ** 2
    to = np.linspace(5, 95, 7)
    res = rts_smooth(t, f + rng.normal(0, 1e-6, t.size), t_out=to)
    assert np.allclose(res.value, 3.0 + 2.0 * to - 0.01 * to ** 2, atol=1e-5)
    assert np.allclose(res.d1, 2.0 - 0.02 * to, atol=1e-5)
    assert np.allclose(res.d2, -0.02, atol=2e-5)


def test_rts_noise_estimate():
    rng = np.random.default_rng(5)
    t = np.arange(0, 600.0, 0.5)
    f = 50 * np.sin(t / 60.0)
    z = f + rng.normal(0, 0.3, t.size)
    for noise in ("ml", "diff"):
        res = rts_smooth(t, z, noise=noise)
        assert res.sigma == pytest.approx(0.3, rel=0.1)
        assert np.sqrt(np.mean((res.d1 - 50 / 60 * np.cos(t / 60)) ** 2)) < 0.02
    with pytest.raises(InputError, match="strictly increasing"):
        rts_smooth(t[::-1], z)
    with pytest.raises(InputError, match="order"):
        rts_smooth(t, z, order=5)


def _rms_errors(kin, truth, trim=10):
    tt = truth.set_index(C.T)
    common = np.intersect1d(np.round(kin[C.T].to_numpy(), 6), np.round(tt.index.to_numpy(), 6))
    k = kin.set_index(np.round(kin[C.T].to_numpy(), 6)).loc[common]
    g = tt.set_index(np.round(tt.index.to_numpy(), 6)).loc[common]
    sl = slice(trim, -trim)
    return {c: float(np.sqrt(np.mean((k[c].to_numpy()[sl] - g[c].to_numpy()[sl]) ** 2))) for c in KIN}


def test_rts_beats_richardson_on_dgps_track(zigzag):
    """Synthetic MMG KVLCC2 10/10 zig-zag, DGPS noise (1 m, 0.3 deg) at 1 Hz, h = 1 s.

    Measured (seed 1): Richardson on the raw samples u 0.97 m/s, udot 3.2 m/s^2, r 4.8e-3 rad/s,
    rdot 1.6e-2 rad/s^2; RTS u ~0.01 m/s, udot ~1e-3 m/s^2, r ~1e-4 rad/s, rdot ~2e-5 rad/s^2:
    ~50-100x smaller velocity errors and ~1000x smaller acceleration errors."""
    noisy = NoiseModel.preset("dgps", rate_hz=1.0, seed=1).apply(zigzag)
    d = noisy.data
    args = (d[C.T].to_numpy(), d[C.X].to_numpy(), d[C.Y].to_numpy(), d[C.PSI].to_numpy(), 1.0)
    raw = _rms_errors(body_kinematics(*args), zigzag.data)
    rts = _rms_errors(smoothed_kinematics(*args, method="rts"), zigzag.data)
    ma = _rms_errors(smoothed_kinematics(*args, method="ma"), zigzag.data)
    for c in (C.U, C.V, C.R):
        assert rts[c] < raw[c] / 30, (c, rts[c], raw[c])
        assert rts[c] < ma[c] / 5
    for c in (C.UDOT, C.VDOT, C.RDOT):
        assert rts[c] < raw[c] / 300, (c, rts[c], raw[c])
    assert rts[C.U] < 0.03 and rts[C.R] < 3e-4 and rts[C.RDOT] < 1e-4


def test_rts_handles_dropouts_and_track_api(ship, zigzag):
    noisy = NoiseModel.preset("rtk", rate_hz=1.0, seed=2, dropout_prob=0.1).apply(zigzag)
    kin = smoothed_track_kinematics(noisy, 1.0, "rts")
    assert np.allclose(np.diff(kin[C.T]), 1.0)                         # uniform output grid
    assert kin[C.T].iloc[-1] == pytest.approx(noisy.data[C.T].iloc[-1])
    err = _rms_errors(kin, zigzag.data)
    assert err[C.U] < 0.01 and err[C.R] < 1e-4
    assert {C.DELTA, C.N_PROP}.issubset(kin.columns) and kin.attrs["filter"].startswith("rts")
    data = smoothed_regression_data([noisy], ship, FitSettings(h=1.0, known="model"))
    ref = regression_data([zigzag], ship, FitSettings(h=1.0, known="model"))
    assert set(ref.columns) <= set(data.columns) | {C.X_H, C.X_P, C.X_R, C.Y_H, C.Y_R, C.N_H, C.N_R,
                                                     "X_N", "Y_N", "N_Nm", "thrust_N"}
    assert {"known_X_N", "known_Y_N", "known_N_Nm", "track", "weight"} <= set(data.columns)


def test_smoothed_kinematics_other_methods_match_body_kinematics(zigzag):
    d = zigzag.data
    args = (d[C.T].to_numpy(), d[C.X].to_numpy(), d[C.Y].to_numpy(), d[C.PSI].to_numpy(), 1.0)
    a = smoothed_kinematics(*args, method="savgol", filter="savgol:9,3")
    b = body_kinematics(*args, filter="savgol:9,3")
    pd.testing.assert_frame_equal(a, b)
    r = smoothed_kinematics(*args, method="rts")
    assert list(r.columns) == list(b.columns)
    with pytest.raises(InputError, match="smoothing method"):
        smoothed_kinematics(*args, method="kalman")


def test_output_grid_nearly_coinciding_with_samples():
    """20 Hz samples, output step 1/sqrt(45.714) s: some grid times fall within 2e-5 s of a sample
    (a node pair that close would make the banded system singular; the grid is evaluated by the
    exact conditional mean between samples instead)."""
    t = np.arange(0, 190.0, 0.05)
    f = 3.0 * np.sin(t / 9.0) + 0.2 * t
    rng = np.random.default_rng(3)
    h = 1 / math.sqrt(45.714)
    tg = np.arange(0, t[-1], h)
    assert np.min(np.abs(tg[:, None] - t[None, :]).min(axis=1)) < 3e-5
    res = rts_smooth(t, f + rng.normal(0, 1e-4, t.size), t_out=tg)
    assert np.abs(res.value - (3.0 * np.sin(tg / 9.0) + 0.2 * tg)).max() < 2e-4
    assert np.abs(res.d1 - (3.0 / 9.0 * np.cos(tg / 9.0) + 0.2)).max() < 2e-3
    assert np.abs(res.d2 + 3.0 / 81.0 * np.sin(tg / 9.0)).max() < 2e-3
