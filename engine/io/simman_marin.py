"""SIMMAN 2008 KVLCC2 free-running tests by MARIN (full-scale values).

MARIN (``MARIN_FREE_KVLCC2_zz_<first rudder>_m.dat`` zig-zags, ``..._tc_<rudder>_m.dat`` turning
circles followed by a pull-out; full-scale values)
    2 header lines, 11 columns: t, x, y, roll, psi, dx/dt, dy/dt (earth-fixed), roll rate, r, delta
    (positive to PORT -> negated), n (rpm -> rps).  Every number has 3 significant digits.

    *Time base.*  Stamps repeat (0.1 s resolution from 10 s, 1 s from 100 s), so the stamps are
    replaced by ``t_k = t_0 + k dt`` with the constant true interval estimated by a weighted least-
    squares line through (row index, stamp), each stamp weighted by 1 / its quantum (3 significant
    digits).  This is the "count of rows over the span" estimate made robust: the long span fixes
    dt, the finely resolved early stamps fix t_0.  Every stamp must then lie within one quantum of
    its line value, else rows are missing or duplicated and an InputError names the first bad line.
    On the four files dt = 0.1352644 +- 0.0000003 s (span estimate 0.13527-0.13531 s); this is
    0.02000 s at model scale (50 Hz) x sqrt(45.714) within 0.03 %.

    *Positions and heading* (complementary reconstruction).  x, y above 1000 m are quantised to
    10 m and psi above 10 deg to 0.1 deg, so they must not be differentiated as given.  The
    earth-fixed velocity columns (and the yaw rate) are quantised at 0.1 % but unbiased sample to
    sample: x_rec = X + S(x - X) with X the trapezoidal integral of dx/dt and S a weighted local-
    quadratic smoother (Hann window of ``recon_window_s`` = 60 s full scale, weights 1/quantum^2),
    i.e. the short-term shape comes from the velocities and the long-term level from the positions
    (the correction S(x - X) is slow: a drift of 1-3 m over the run on x, < 1 m on y).  psi uses the
    yaw-rate column the same way; r differs from d(psi)/dt by a bias of about -0.005 deg/s and a
    slow +-0.15 deg wander that the correction removes.  The residuals raw - reconstructed are
    quantisation noise (RMS ~ quantum / sqrt(12)); their RMS and the derivative check
    d(x_rec, y_rec)/dt - (velocity columns) are stored in ``meta.extra`` (on the four files: 99th
    percentile < 0.06 m/s, max 0.04-0.10 m/s at the ends of a run, mean <= 0.004 m/s, i.e.
    < 0.5 % of the speed).  The velocity columns themselves carry wiggles of ~0.1 m/s over ~1 s,
    so the reconstructed positions still need smoothing before a second derivative
    (engine.smoothing).  The track's u, v, r are the
    derivatives of the reconstructed x, y, psi (velocity columns + the slow correction), rotated
    into the body frame.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from .. import columns as C
from ..track import Track, TrackMeta
from .location import fail as _fail
from .simman import SIMMAN_SCALE, parse_simman_name, parse_whitespace_rows, quantum_3sig
from .text import read_lines
from .timebase import check_interval

_DEG = math.pi / 180.0
_MARIN_COLS = ("time", "x", "y", "roll", "psi", "dx/dt", "dy/dt", "roll rate", "r", "delta", "n")
# io.limits.MAGNITUDES key and factor to SI of each column (n in rpm)
_MARIN_UNITS = (("s", 1.0), ("m", 1.0), ("m", 1.0), ("rad", _DEG), ("rad", _DEG), ("mps", 1.0), ("mps", 1.0),
                ("radps", _DEG), ("radps", _DEG), ("rad", _DEG), ("rps", 1.0 / 60.0))


def _time_base(path, tq, line_nos):
    """(t0, dt, check) of the uniform base under 3-significant-digit stamps (module docstring)."""
    n = tq.size
    k = np.arange(n, dtype=float)
    q = quantum_3sig(tq)
    qmin = float(q[q > 0].min()) if np.any(q > 0) else 1e-3
    q = np.where(q > 0, q, qmin)
    if np.any(np.diff(tq) < 0):
        i = int(np.flatnonzero(np.diff(tq) < 0)[0])
        _fail(path, f"time goes backwards: {tq[i + 1]:g} s after {tq[i]:g} s on line {line_nos[i]}",
              line=line_nos[i + 1], col="1 (time)")
    span_dt = (tq[-1] - tq[0]) / (n - 1)
    if not span_dt > 0:
        _fail(path, "time stamps span no time", col="1 (time)")
    w = 1.0 / q
    A = np.column_stack([np.ones(n), k])
    (t0, dt), *_ = np.linalg.lstsq(A * w[:, None], tq * w, rcond=None)
    res = (tq - (t0 + k * dt)) / q
    bad = np.flatnonzero(np.abs(res) > 1.0)
    if bad.size:
        i = int(bad[0])
        _fail(path, f"time stamp {tq[i]:g} s is {res[i]:+.2f} quanta from the constant-interval "
              f"time base (t0 = {t0:.6g} s, dt = {dt:.7g} s): rows are missing or duplicated "
              "near here", line=line_nos[i], col="1 (time)")
    # the written first stamp (usually exactly 0) if it is consistent with the fit
    if abs(t0 - tq[0]) <= 0.5 * q[0]:
        kk = k[1:]
        dt = float(np.sum(w[1:] ** 2 * kk * (tq[1:] - tq[0])) / np.sum(w[1:] ** 2 * kk * kk))
        t0 = float(tq[0])
    return float(t0), float(dt), {"dt_span_s": float(span_dt), "max_stamp_residual_quanta": float(np.abs(res).max()),
                                  "distinct_stamps": int(np.unique(tq).size)}


def _hann_local_quadratic(y, w, half):
    """Weighted local-quadratic smoother on a uniform grid: at each sample the value at the centre
    of a weighted least-squares parabola over +-half samples (Hann kernel x weights w)."""
    n = y.size
    half = int(max(2, min(half, (n - 1) // 2)))
    m = np.arange(-half, half + 1, dtype=float)
    u = m / half
    kern = 0.5 * (1.0 + np.cos(np.pi * u))                 # Hann window, zero at the ends
    def corr(a, p):                                         # sum_m kern u^p a[i+m]
        return np.convolve(a, (kern * u ** p)[::-1], mode="same")
    S = [corr(w, p) for p in range(5)]
    T = [corr(w * y, p) for p in range(3)]
    M = np.stack([np.stack([S[0], S[1], S[2]], -1), np.stack([S[1], S[2], S[3]], -1),
                  np.stack([S[2], S[3], S[4]], -1)], -2)
    b = np.stack(T, -1)
    # a tiny ridge keeps the 3x3 systems regular at the ends
    M = M + np.eye(3) * (1e-12 * S[0])[:, None, None]
    coef = np.linalg.solve(M, b[..., None])[..., 0]
    return coef[:, 0]


def _complementary(t, rate, level, q, window_s, floor):
    """level-accurate, rate-shaped reconstruction: X + S(level - X), X = integral of rate."""
    X = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])
    dt = float(np.mean(np.diff(t)))
    half = int(round(0.5 * window_s / dt))
    w = 1.0 / (q ** 2 / 12.0 + floor ** 2)
    corr = _hann_local_quadratic(level - X, w, half)
    rec = X + corr
    resid = level - rec
    return rec, resid


def load_marin(path, *, recon_window_s: float = 60.0, name: str | None = None) -> Track:
    """Load a MARIN SIMMAN 2008 KVLCC2 zig-zag or turning-circle file (full-scale values; module
    docstring).  The manoeuvre comes from the name (``zz_<a>_m``, ``tc_<a>_m``), else the header.

    Reconstructs the uniform time base and the positions/heading from the 3-significant-digit
    columns.  Duplicate time stamps are expected (they are why the time base is reconstructed);
    a stamp more than one quantum off the constant-interval base (missing/extra rows), a wrong
    column count, non-ASCII data or a non-number raise InputError naming line and column."""
    path = Path(path)
    lines = read_lines(path, "latin-1")
    if len(lines) < 4:
        _fail(path, f"has {len(lines)} lines; a MARIN file has 2 header lines and data rows")
    header = [s.strip() for s in lines[:2]]
    a, line_nos = parse_whitespace_rows(path, lines, 2, _MARIN_COLS, units=_MARIN_UNITS)
    n = a.shape[0]
    if n < 20:
        _fail(path, f"has {n} data rows; too few to reconstruct the time base")
    t0, dt, tinfo = _time_base(path, a[:, 0], line_nos)
    check_interval(path, dt, "1 (time)", what="the reconstructed sampling interval")
    t = t0 + dt * np.arange(n)
    window = float(recon_window_s)
    x, y, psi_deg = a[:, 1], a[:, 2], a[:, 4]
    xd, yd, r_deg = a[:, 5], a[:, 6], a[:, 8]
    xr, ex = _complementary(t, xd, x, quantum_3sig(x), window, 1e-3)
    yr, ey = _complementary(t, yd, y, quantum_3sig(y), window, 1e-3)
    pr, ep = _complementary(t, r_deg, psi_deg, quantum_3sig(psi_deg), window, 1e-3)
    # derivatives of the reconstruction: velocity columns + the slow correction
    xdot = xd + np.gradient(xr - _cumtrapz(t, xd), t)
    ydot = yd + np.gradient(yr - _cumtrapz(t, yd), t)
    rdot_deg = r_deg + np.gradient(pr - _cumtrapz(t, r_deg), t)
    psi = pr * _DEG
    c, s = np.cos(psi), np.sin(psi)
    u = xdot * c + ydot * s
    v = -xdot * s + ydot * c
    df = pd.DataFrame({
        C.T: t, C.X: xr, C.Y: yr, C.PSI: psi,
        C.DELTA: -a[:, 9] * _DEG,                         # source: positive to port
        C.N_PROP: a[:, 10] / 60.0,                        # rpm -> rps
        C.U: u, C.V: v, C.R: rdot_deg * _DEG,
        "roll_rad": a[:, 3] * _DEG, "rollrate_radps": a[:, 7] * _DEG,
    })
    # check: d(x_rec, y_rec)/dt minus the velocity columns = the rate of the slow correction
    cx, cy = xdot - xd, ydot - yd
    vel_dev = float(max(np.abs(cx).max(), np.abs(cy).max()))
    vel_bias = (float(np.mean(cx)), float(np.mean(cy)))
    info = parse_simman_name(path)
    manoeuvre = info.pop("manoeuvre", None) or _manoeuvre_from_header(header)
    extra = dict(info, facility="MARIN", model_scale=SIMMAN_SCALE, dt_s=dt, t0_s=t0,
                 dt_model_scale_s=dt / math.sqrt(SIMMAN_SCALE), encoding="latin-1",
                 header=" | ".join(h for h in header if h), time_base="reconstructed: t0 + k dt",
                 reconstruction=f"complementary: integral of rate columns + local-quadratic "
                 f"correction to the quantised levels over {window:g} s",
                 recon_window_s=window,
                 x_resid_rms_m=float(np.sqrt(np.mean(ex ** 2))),
                 y_resid_rms_m=float(np.sqrt(np.mean(ey ** 2))),
                 psi_resid_rms_deg=float(np.sqrt(np.mean(ep ** 2))),
                 x_quant_rms_m=float(np.sqrt(np.mean(quantum_3sig(x) ** 2 / 12))),
                 psi_quant_rms_deg=float(np.sqrt(np.mean(quantum_3sig(psi_deg) ** 2 / 12))),
                 velocity_correction_max_mps=vel_dev,
                 velocity_correction_mean_mps=vel_bias, **tinfo)
    meta = TrackMeta(name=name or path.stem, ship="kvlcc2_simman_full", scale=1.0, manoeuvre=manoeuvre,
                     rudder_sign="port", source=str(path), extra=tuple(extra.items()))
    return Track(df, meta)


def _manoeuvre_from_header(header) -> str:
    """'turning' for 'Turning / Pull-out manoeuvring ...', 'zigzag' for 'Zig-zag ...', else ''
    (the metrics then detect the manoeuvre from the rudder signal)."""
    h = " ".join(header).lower()
    return "turning" if "turning" in h else "zigzag" if "zig" in h else ""


def _cumtrapz(t, f):
    return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])


