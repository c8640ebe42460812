"""Time stamps of measured tracks: monotonicity and gap checks, resampling onto a uniform grid."""
from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from .limits import check_grid, grid_size, limit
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
        _check_gap(path, t, dt, line_nos, colname, max_gap_s)


def _check_gap(path, t, dt, line_nos, colname, max_gap_s, why="", row=lambda i: None):
    gaps = np.flatnonzero(dt > max_gap_s)
    if gaps.size:
        i = int(gaps[0])
        _fail(path, f"gap of {dt[i]:.6g} s in the time stamps (from t = {t[i]:.6g} s on line "
              f"{line_nos[i]} to t = {t[i + 1]:.6g} s) exceeds the limit max_gap_s = "
              f"{max_gap_s:.6g} s{why}; {gaps.size} such gap(s)", line=line_nos[i + 1], row=row(i + 1), col=colname)


def check_interval(path, step: float, col=None, what="the median sampling interval") -> None:
    """InputError unless ``step`` is at least ``limits.FILE_LIMITS['min_interval_us']``."""
    lim = limit("min_interval_us") * 1e-6
    if not step >= lim:
        _fail(path, f"{what} is {step:.6g} s, shorter than the limit of {lim:g} s (10 kHz): the time "
              "stamps are not in seconds, or not a ship's track", col=col)


def lower_median(d) -> float:
    """The lower median (an element of ``d``): one long interval among two cannot hide in it."""
    d = np.sort(np.asarray(d, float))
    return float(d[(d.size - 1) // 2]) if d.size else 0.0


def check_gaps(path, t, line_nos, col, *, max_gap_s=None):
    """The gap rule of a shipid CSV (stamps already strictly increasing): no interval above
    ``max_gap_s``, by default ``limits.FILE_LIMITS['gap_steps']`` (10) x the lower median interval
    -- a longer one is an outage or two recordings joined, which the differentiation would bridge
    with a straight line -- and none below 1e-9 of the median (a duplicate but for rounding).
    Errors name both lines, the data row and the column."""
    t = np.asarray(t, float)
    if t.size < 3:
        if t.size == 2:
            check_interval(path, float(t[1] - t[0]), col)
        return
    dt = np.diff(t)
    med = lower_median(dt)
    check_interval(path, med, col)
    k = limit("gap_steps")
    gap = k * med if max_gap_s is None else float(max_gap_s)
    why = f" ({k} x the median interval {med:.6g} s)" if max_gap_s is None else ""
    _check_gap(path, t, dt, line_nos, col, gap, why + ": the track has missing data there (split it into "
               "separate files)" if max_gap_s is None else "", row=lambda i: i + 1)
    small = np.flatnonzero(dt < 1e-9 * med)
    if small.size:
        i = int(small[0])
        _fail(path, f"time stamp {t[i + 1]!r} s is only {dt[i]:.3g} s after line {line_nos[i]} "
              f"(the median interval is {med:.6g} s): a duplicate stamp", line=line_nos[i + 1],
              row=i + 2, col=col)


def uniform_or_resample(t, cols: dict, step: float, unwrap=(), what="track"):
    """Data on the uniform grid t0 + k step: as given if already uniform, else interpolated.  A grid
    of more than ``limits.FILE_LIMITS['grid_samples']`` samples is an InputError naming ``what``."""
    if not (math.isfinite(step) and step > 0):
        raise InputError(f"{what}: the resampling step must be > 0 s, got {step!r}")
    check_interval(what, step, what="the sampling step")
    if t.size >= 2 and np.all(np.abs(np.diff(t) - step) <= 1e-6 * step):
        return t0_grid(t[0], step, t.size), cols, False
    span = float(t[-1] - t[0])
    n = check_grid(grid_size(span, step), str(what), step, span)
    if n < 2:
        raise InputError(f"{what}: the resampling step {step:.6g} s is longer than the time span "
                         f"({span:.6g} s): the track would have {n} sample")
    tg = t0_grid(t[0], step, n)
    out = {}
    for k, v in cols.items():
        vv = np.unwrap(v) if k in unwrap else v
        out[k] = np.interp(tg, t, vv)
    return tg, out, True


def t0_grid(t0, step, n):
    return t0 + step * np.arange(n)


