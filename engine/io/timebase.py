"""Time stamps of measured tracks: monotonicity and gap checks, resampling onto a uniform grid."""
from __future__ import annotations

import math

import numpy as np

from .location import fail as _fail


def check_times(path, t, line_nos, colname, max_gap_s):
    """Strictly increasing time with no gap above max_gap_s (errors name both lines)."""
    dt = np.diff(t)
    dup = np.flatnonzero(dt == 0)
    if dup.size:
        i = int(dup[0])
        n_dup = int(dup.size)
        _fail(path, f"duplicate time stamp {t[i]:g} s (same as line {line_nos[i]}); "
              f"{n_dup} duplicate stamp(s) in the file", line=line_nos[i + 1], col=colname)
    back = np.flatnonzero(dt < 0)
    if back.size:
        i = int(back[0])
        _fail(path, f"time goes backwards: {t[i + 1]:g} s after {t[i]:g} s on line {line_nos[i]}",
              line=line_nos[i + 1], col=colname)
    if max_gap_s is not None:
        gaps = np.flatnonzero(dt > max_gap_s)
        if gaps.size:
            i = int(gaps[0])
            _fail(path, f"gap of {dt[i]:.6g} s in the time stamps (from t = {t[i]:.6g} s on line "
                  f"{line_nos[i]} to t = {t[i + 1]:.6g} s) exceeds the limit max_gap_s = "
                  f"{max_gap_s:.6g} s; {gaps.size} such gap(s)", line=line_nos[i + 1], col=colname)


def uniform_or_resample(t, cols: dict, step: float, unwrap=()):
    """Data on the uniform grid t0 + k step: as given if already uniform, else interpolated."""
    if t.size >= 2 and np.all(np.abs(np.diff(t) - step) <= 1e-6 * step):
        return t0_grid(t[0], step, t.size), cols, False
    n = int(math.floor((t[-1] - t[0]) / step + 1e-9)) + 1
    tg = t0_grid(t[0], step, n)
    out = {}
    for k, v in cols.items():
        vv = np.unwrap(v) if k in unwrap else v
        out[k] = np.interp(tg, t, vv)
    return tg, out, True


def t0_grid(t0, step, n):
    return t0 + step * np.arange(n)


