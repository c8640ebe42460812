"""Kinematics from positions: resampling, filtering, Richardson differentiation, body-frame transform.

Thesis §6.2. A track gives earth-fixed positions x (north), y (east) and heading psi (clockwise
from north) against time.  The body-fixed velocities and accelerations that the regression needs
follow from their first and second time derivatives (eqs. 6.17-6.22)::

    u    =  x' cos psi + y' sin psi                                       (6.17)
    v    = -x' sin psi + y' cos psi                                       (6.18)
    r    =  psi'                                                          (6.19)
    u'   =  x'' cos psi - x' r sin psi + y'' sin psi + y' r cos psi      (6.20)
    v'   = -x'' sin psi - x' r cos psi + y'' cos psi - y' r sin psi      (6.21)
    r'   =  psi''                                                         (6.22)

The derivatives are taken on a uniform grid of step h (the "differentiation step" of the thesis,
1 s at full scale in chapter 7) by Richardson extrapolation of the central difference in the
interior (eqs. 6.27, 6.28, O(h^4)) and of the forward/backward differences on the first/last two
samples (eqs. 6.29, 6.30).  Truncation orders (our Taylor expansion, checked numerically in
tests/test_kinematics.py and benchmarks/richardson_orders.py)::

    6.27  f'  interior   error -h^4 f^(5) / 30     exact for polynomials of degree <= 4
    6.28  f'' interior   error -h^4 f^(6) / 90     exact for degree <= 5
    6.29  f'  edge       error +h^3 f^(4) / 3      exact for degree <= 3     (O(h^3), as the thesis says)
    6.30  f'' edge       error -7 h^2 f^(4) / 6    exact for degree <= 3     (O(h^2), NOT O(h^3))

The nodes of 6.29/6.30 are x, x+h, x+2h, x+4h (no x+3h), so the first/last two samples need the
sample four steps away: the formulas need at least ``MIN_SAMPLES = 6`` samples in total.

numpy / scipy / pandas only; SI units and radians (engine/columns.py).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import columns as C
from ..errors import InputError
from ..io.limits import check_grid, grid_size
from ..track import Track

__all__ = [
    "MIN_SAMPLES",
    "richardson_first",
    "richardson_second",
    "resample_uniform",
    "moving_average",
    "savgol",
    "FilterSpec",
    "parse_filter",
    "apply_filter",
    "body_kinematics",
    "track_kinematics",
    "order_estimate",
]

#: Fewest samples the Richardson scheme can differentiate: the interior formula needs 5 points,
#: but the edge formulas 6.29/6.30 at the second sample (index 1) reach index 5 (x + 4h).
MIN_SAMPLES = 6

_COMPUTED = (C.T, C.X, C.Y, C.PSI, C.U, C.V, C.R, C.UDOT, C.VDOT, C.RDOT)


# ------------------------------------------------------------------------------------------------
# Richardson differentiation
# ------------------------------------------------------------------------------------------------
def _check_step(h, name="h") -> float:
    try:
        h = float(h)
    except (TypeError, ValueError):
        raise InputError(f"differentiation step {name} must be a number, got {h!r}") from None
    if not math.isfinite(h) or h <= 0:
        raise InputError(f"differentiation step {name} must be positive and finite, got {h!r}")
    return h


def _as_samples(f, what="f") -> np.ndarray:
    f = np.asarray(f, dtype=float)
    if f.ndim == 0:
        raise InputError(f"{what}: expected an array of samples, got a scalar")
    if f.shape[0] < MIN_SAMPLES:
        raise InputError(
            f"{what}: {f.shape[0]} samples, Richardson differentiation needs at least {MIN_SAMPLES} "
            f"(the edge formulas 6.29/6.30 reach 4 steps ahead)")
    return f


def richardson_first(f, h):
    """First derivative of samples ``f`` (uniform step ``h``, along axis 0), O(h^4) inside.

    Interior samples (index 2 .. N-3), Richardson extrapolation of the central difference, thesis
    eq. 6.27 *corrected*::

        f'(x) ~ (-f(x+2h) + 8 f(x+h) - 8 f(x-h) + f(x-2h)) / 12h

    The thesis prints the last term as ``- f(x-2h)``; that is a misprint (the weights would not sum
    to zero, so even a constant would get a non-zero derivative); the correct ``+ f(x-2h)`` is used.
    Error -h^4 f^(5)/30.

    First two samples, forward formula eq. 6.29 (error +h^3 f^(4)/3)::

        f'(x) ~ (f(x+4h) - 12 f(x+2h) + 32 f(x+h) - 21 f(x)) / 12h

    Last two samples, its mirror image (h -> -h, thesis eq. I.12)::

        f'(x) ~ (21 f(x) - 32 f(x-h) + 12 f(x-2h) - f(x-4h)) / 12h

    Raises InputError for fewer than ``MIN_SAMPLES`` (6) samples or a non-positive step.
    """
    h = _check_step(h)
    f = _as_samples(f)
    n = f.shape[0]
    d = np.empty_like(f)
    d[2:n - 2] = (-f[4:] + 8.0 * f[3:n - 1] - 8.0 * f[1:n - 3] + f[:n - 4]) / (12.0 * h)
    # forward (eq. 6.29) at indices 0, 1
    d[0:2] = (f[4:6] - 12.0 * f[2:4] + 32.0 * f[1:3] - 21.0 * f[0:2]) / (12.0 * h)
    # backward (mirror of 6.29, eq. I.12) at indices n-2, n-1
    d[n - 2:] = (21.0 * f[n - 2:] - 32.0 * f[n - 3:n - 1] + 12.0 * f[n - 4:n - 2]
                 - f[n - 6:n - 4]) / (12.0 * h)
    return d


def richardson_second(f, h):
    """Second derivative of samples ``f`` (uniform step ``h``, along axis 0), O(h^4) inside.

    Interior samples, thesis eq. 6.28 (error -h^4 f^(6)/90, exact up to degree 5)::

        f''(x) ~ (-f(x+2h) + 16 f(x+h) - 30 f(x) + 16 f(x-h) - f(x-2h)) / 12h^2

    First two samples, forward formula eq. 6.30::

        f''(x) ~ (-f(x+4h) + 10 f(x+2h) - 16 f(x+h) + 7 f(x)) / 4h^2

    and its mirror image (h -> -h; h^2 keeps its sign) on the last two samples.  Note: the thesis
    states O(h^3) for 6.30, but a Taylor expansion gives the error ``-7/6 h^2 f^(4)``: it is only
    O(h^2) (exact for cubics, not quartics).  Four nodes cannot do better for f''.

    Raises InputError for fewer than ``MIN_SAMPLES`` (6) samples or a non-positive step.
    """
    h = _check_step(h)
    f = _as_samples(f)
    n = f.shape[0]
    d = np.empty_like(f)
    h2 = h * h
    d[2:n - 2] = (-f[4:] + 16.0 * f[3:n - 1] - 30.0 * f[2:n - 2] + 16.0 * f[1:n - 3]
                  - f[:n - 4]) / (12.0 * h2)
    d[0:2] = (-f[4:6] + 10.0 * f[2:4] - 16.0 * f[1:3] + 7.0 * f[0:2]) / (4.0 * h2)
    d[n - 2:] = (-f[n - 6:n - 4] + 10.0 * f[n - 4:n - 2] - 16.0 * f[n - 3:n - 1]
                 + 7.0 * f[n - 2:]) / (4.0 * h2)
    return d


def order_estimate(q_h, q_2h, q_4h):
    """Observed order p of a numerical approximation Q, thesis eq. 7.1 (Vuik et al.)::

        (Q(2h) - Q(4h)) / (Q(h) - Q(2h)) = 2^p   ->   p = log2(ratio)

    Uses ``numpy.emath.log2`` so a negative ratio (aliasing, or rounding noise) gives a complex
    p = log2|ratio| + i pi/ln 2 (i 4.532), as in thesis Table 7.2 (which prints the conjugate,
    ``- 4.532 i``).  Scalars give a scalar; arrays an array.
    """
    q_h, q_2h, q_4h = (np.asarray(q, dtype=float) for q in (q_h, q_2h, q_4h))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = (q_2h - q_4h) / (q_h - q_2h)
        p = np.emath.log2(ratio)
    return p[()] if np.ndim(p) == 0 else p


# ------------------------------------------------------------------------------------------------
# Resampling
# ------------------------------------------------------------------------------------------------
def _check_time(t, what=C.T) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise InputError(f"{what}: time must be one-dimensional")
    if not np.all(np.isfinite(t)):
        i = int(np.flatnonzero(~np.isfinite(t))[0])
        raise InputError(f"{what}: non-finite time at row {i}")
    if t.size >= 2:
        dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.flatnonzero(dt <= 0)[0])
            raise InputError(
                f"{what}: time is not strictly increasing at row {i + 1} "
                f"({t[i]!r} -> {t[i + 1]!r})")
    return t


def _grid(t: np.ndarray, h: float) -> np.ndarray:
    """Uniform grid t0, t0 + h, ... <= t_end (with a tolerance of 1e-9 h at the end)."""
    duration = t[-1] - t[0]
    if t.size < 2 or duration <= 0:
        raise InputError(f"{C.T}: the track has no duration ({t.size} sample(s))")
    if h > duration / 4.0:
        raise InputError(
            f"step h = {h:g} s is larger than a quarter of the track duration ({duration:g} s)")
    n = check_grid(grid_size(duration, h), C.T, h, duration)      # bounded memory (io.limits)
    if n < MIN_SAMPLES:
        raise InputError(
            f"{C.T}: only {n} samples at step h = {h:g} s over {duration:g} s; at least "
            f"{MIN_SAMPLES} are needed")
    return t[0] + h * np.arange(n)


def _is_uniform(t: np.ndarray, h: float) -> bool:
    if t.size < 2:
        return False
    return bool(np.all(np.abs(np.diff(t) - h) <= 1e-9 * max(h, 1.0)))


def resample_uniform(df: pd.DataFrame, h, columns=None) -> pd.DataFrame:
    """Resample a track table onto the uniform grid ``t0 + k h`` (k = 0, 1, ... while <= t_end).

    Linear interpolation (``numpy.interp``) of every requested column (default: every numeric
    column except ``t_s``).  The heading ``psi_rad`` is unwrapped before interpolating (so a step
    from +179 deg to -179 deg is a 2 deg turn, not a 358 deg one) and is returned unwrapped.
    Input sampled finer than h on a grid that contains the new one (e.g. 0.1 s data, h = 1 s) is
    thereby simply decimated; otherwise linear interpolation adds an O(dt^2) error between samples,
    which the second derivative amplifies by ~1/h^2: prefer h a multiple of the sample step.

    Raises InputError (naming the column) for a missing ``t_s`` or column, non-finite or not strictly
    increasing time, h <= 0, h larger than a quarter of the duration, or fewer than
    ``MIN_SAMPLES`` grid points.
    """
    h = _check_step(h)
    if C.T not in df.columns:
        raise InputError(f"track has no time column '{C.T}'")
    t = _check_time(df[C.T].to_numpy(dtype=float))
    if columns is None:
        columns = [c for c in df.columns if c != C.T and pd.api.types.is_numeric_dtype(df[c])]
    else:
        columns = [c for c in columns if c != C.T]
        for c in columns:
            if c not in df.columns:
                raise InputError(f"track has no column '{c}' to resample")
            if not pd.api.types.is_numeric_dtype(df[c]):
                raise InputError(f"column '{c}' is not numeric and cannot be resampled")
    tg = _grid(t, h)
    out = {C.T: tg}
    for c in columns:
        vals = df[c].to_numpy(dtype=float)
        if c == C.PSI:
            vals = _unwrap(vals, c)
        out[c] = np.interp(tg, t, vals)
    return pd.DataFrame(out)


def _unwrap(psi, what=C.PSI) -> np.ndarray:
    psi = np.asarray(psi, dtype=float)
    if not np.all(np.isfinite(psi)):
        i = int(np.flatnonzero(~np.isfinite(psi))[0])
        raise InputError(f"{what}: non-finite heading at row {i}")
    return np.unwrap(psi)


# ------------------------------------------------------------------------------------------------
# Filters (thesis §6.2.2 and better)
# ------------------------------------------------------------------------------------------------
def _check_window(window, n, what="window") -> int:
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)):
        raise InputError(f"filter {what} must be an odd positive integer, got {window!r}")
    window = int(window)
    if window < 1 or window % 2 == 0:
        raise InputError(f"filter {what} must be an odd positive integer, got {window}")
    if window > n:
        raise InputError(f"filter {what} {window} is longer than the data ({n} samples)")
    return window


def moving_average(a, window):
    """Centred moving average, thesis eq. 6.31 (window 5: g(x) = (f(x-2) + ... + f(x+2)) / 5).

    ``window`` is an odd number of samples.  Near the ends the window shrinks *symmetrically*
    (sample i uses half-width min(k, i, N-1-i)), so the filter never shifts the signal in time:
    the first and last samples are kept, the second is a 3-point mean, and so on.  A linear ramp
    passes unchanged.  Interior by ``numpy.convolve`` (direct sums, no running-sum drift).
    """
    a = np.asarray(a, dtype=float)
    if a.ndim != 1:
        raise InputError("moving_average: expected a one-dimensional array")
    n = a.size
    window = _check_window(window, n)
    k = window // 2
    if k == 0:
        return a.copy()
    out = np.empty_like(a)
    out[k:n - k] = np.convolve(a, np.full(window, 1.0 / window), mode="valid")
    # edges: sample i < k averages a[0 : 2i+1]; short prefix sums, so rounding stays small
    i = np.arange(k)
    head = np.cumsum(a[:2 * k])
    out[:k] = head[2 * i] / (2 * i + 1)
    tail = np.cumsum(a[::-1][:2 * k])
    out[n - k:] = (tail[2 * i] / (2 * i + 1))[::-1]
    return out


def savgol(a, window, polyorder):
    """Savitzky-Golay smoothing: ``scipy.signal.savgol_filter(a, window, polyorder, mode='interp')``.

    Fits a polynomial of degree ``polyorder`` over each odd ``window`` of samples; polynomials up to
    that degree pass unchanged (also at the ends, where mode='interp' fits the end window).
    """
    a = np.asarray(a, dtype=float)
    if a.ndim != 1:
        raise InputError("savgol: expected a one-dimensional array")
    window = _check_window(window, a.size)
    if isinstance(polyorder, bool) or not isinstance(polyorder, (int, np.integer)) or polyorder < 0:
        raise InputError(f"savgol polyorder must be a non-negative integer, got {polyorder!r}")
    if polyorder >= window:
        raise InputError(f"savgol polyorder {polyorder} must be smaller than the window {window}")
    from scipy.signal import savgol_filter  # lazy: scipy.signal costs ~0.4 s to import

    return savgol_filter(a, window, int(polyorder), mode="interp")


@dataclass(frozen=True)
class FilterSpec:
    """Smoothing applied to x, y, psi before differentiation.

    kind: 'none' | 'ma' (moving average, thesis eq. 6.31) | 'savgol' (Savitzky-Golay).
    window: odd number of samples *on the differentiation grid* (so it spans window * h seconds).
    polyorder: savgol polynomial degree.  ``str(spec)`` gives the parseable form ('ma:5').
    """

    kind: str = "none"
    window: int | None = None
    polyorder: int | None = None

    def __post_init__(self):
        if self.kind == "none":
            if self.window is not None or self.polyorder is not None:
                raise InputError(f"filter '{self}': 'none' takes no window or polyorder")
        elif self.kind == "ma":
            _check_window(self.window, 10 ** 12, what=f"window of '{self}'")
            if self.polyorder is not None:
                raise InputError(f"filter '{self}': a moving average takes no polyorder")
        elif self.kind == "savgol":
            _check_window(self.window, 10 ** 12, what=f"window of '{self}'")
            p = self.polyorder
            if isinstance(p, bool) or not isinstance(p, (int, np.integer)) or p < 0:
                raise InputError(f"filter '{self}': polyorder must be a non-negative integer")
            if p >= self.window:
                raise InputError(f"filter '{self}': polyorder must be smaller than the window")
        else:
            raise InputError(f"filter kind {self.kind!r} unknown (use none, ma:N or savgol:N,P)")

    def __str__(self) -> str:
        if self.kind == "ma":
            return f"ma:{self.window}"
        if self.kind == "savgol":
            return f"savgol:{self.window},{self.polyorder}"
        return str(self.kind)

    def apply(self, a):
        """Filter a one-dimensional array with this spec."""
        if self.kind == "none":
            return np.asarray(a, dtype=float).copy()
        if self.kind == "ma":
            return moving_average(a, self.window)
        return savgol(a, self.window, self.polyorder)


_MA_RE = re.compile(r"^ma:(\d+)$")
_SG_RE = re.compile(r"^savgol:(\d+),(\d+)$")


def parse_filter(spec) -> FilterSpec:
    """Parse 'none', 'ma:N' (odd N) or 'savgol:N,P' (odd N > P >= 0) into a FilterSpec.

    Case and blanks are ignored; a FilterSpec passes through; None means 'none'.  Anything else
    raises InputError naming the spec.
    """
    if isinstance(spec, FilterSpec):
        return spec
    if spec is None:
        return FilterSpec("none")
    if not isinstance(spec, str):
        raise InputError(f"filter spec {spec!r} must be a string: none, ma:N or savgol:N,P")
    s = re.sub(r"\s+", "", spec).lower()
    if s == "none":
        return FilterSpec("none")
    m = _MA_RE.match(s)
    if m:
        fs = _spec_or_error(spec, "ma", int(m.group(1)), None)
        return fs
    m = _SG_RE.match(s)
    if m:
        return _spec_or_error(spec, "savgol", int(m.group(1)), int(m.group(2)))
    raise InputError(
        f"filter spec {spec!r} not understood: use none, ma:N (odd N) or savgol:N,P (odd N > P)")


def _spec_or_error(spec, kind, window, polyorder) -> FilterSpec:
    try:
        return FilterSpec(kind, window, polyorder)
    except InputError as e:
        raise InputError(f"filter spec {spec!r}: {e}") from None


def apply_filter(a, filter) -> np.ndarray:
    """Apply a FilterSpec or spec string to a one-dimensional array."""
    return parse_filter(filter).apply(a)


# ------------------------------------------------------------------------------------------------
# Body-frame kinematics
# ------------------------------------------------------------------------------------------------
def body_kinematics(t, x, y, psi, h, filter=FilterSpec("none")) -> pd.DataFrame:
    """Body-fixed velocities and accelerations from earth-fixed positions (thesis §6.2).

    1. Check the input (equal lengths, finite values, strictly increasing time) and unwrap psi.
    2. If t is not already uniform with step h, resample onto ``t0 + k h`` (``resample_uniform``;
       finer input is decimated).  The thesis' "differentiation step" is this h.
    3. Filter x, y, psi (``filter``: FilterSpec or 'none' / 'ma:N' / 'savgol:N,P'; the window is
       counted in samples of the h-grid).
    4. Differentiate by Richardson extrapolation (eqs. 6.27-6.30) with step h and transform:
       u, v, r by eqs. 6.17-6.19; u', v' by eqs. 6.20, 6.21 (with r = psi'); r' = psi'' (6.22).

    Returns a DataFrame with columns t_s, x_m, y_m, psi_rad (resampled, filtered, psi unwrapped),
    u_mps, v_mps, r_radps, udot_mps2, vdot_mps2, rdot_radps2; ``attrs`` holds 'h_s' and 'filter'.
    Raises InputError for mismatched lengths, non-finite values, a track that does not move at all
    (x, y and psi all constant; a pure yaw with fixed x, y is allowed), or fewer than
    ``MIN_SAMPLES`` points on the grid.
    """
    h = _check_step(h)
    spec = parse_filter(filter)
    arrays = {}
    for name, a in ((C.T, t), (C.X, x), (C.Y, y), (C.PSI, psi)):
        a = np.asarray(a, dtype=float)
        if a.ndim != 1:
            raise InputError(f"{name}: expected a one-dimensional array")
        if not np.all(np.isfinite(a)):
            i = int(np.flatnonzero(~np.isfinite(a))[0])
            raise InputError(f"{name}: non-finite value at row {i}")
        arrays[name] = a
    lengths = {k: v.size for k, v in arrays.items()}
    if len(set(lengths.values())) != 1:
        raise InputError(f"t_s, x_m, y_m, psi_rad must have equal lengths, got {lengths}")
    tt = _check_time(arrays[C.T])
    if tt.size < MIN_SAMPLES:
        raise InputError(f"track has {tt.size} samples; at least {MIN_SAMPLES} are needed")
    ps = np.unwrap(arrays[C.PSI])
    xs, ys = arrays[C.X], arrays[C.Y]
    if np.ptp(xs) == 0 and np.ptp(ys) == 0 and np.ptp(ps) == 0:
        raise InputError("x_m, y_m and psi_rad are all constant: the track does not move")

    if not _is_uniform(tt, h):
        dt_med = float(np.median(np.diff(tt)))
        if h < dt_med * (1 - 1e-9):
            # linear up-sampling puts kinks between samples that the second derivative turns into
            # spikes (KVLCC2 at h = 0.5 s on 1 s data: Xudot' comes out +0.29 instead of -0.022)
            raise InputError(f"differentiation step h = {h:g} s is finer than the track's sampling "
                             f"interval ({dt_med:g} s): choose h >= {dt_med:g} s")
        d = np.diff(tt)
        k = h / dt_med
        if np.all(np.abs(d - dt_med) <= 1e-6 * dt_med) and abs(k - round(k)) > 1e-6:
            # uniform input and h not a multiple of its step: linear interpolation between samples
            # would put kinks into x, y, psi that the second derivative amplifies by 1/h^2
            # (zig-zag sample, h = 1.5 s on 1 s data: vdot error 43 % of the signal)
            lo, hi = math.floor(k) * dt_med, math.ceil(k) * dt_med
            raise InputError(f"differentiation step h = {h:g} s is not a multiple of the track's uniform "
                             f"sampling interval ({dt_med:g} s): choose e.g. h = {lo:g} s or {hi:g} s")
        tg = _grid(tt, h)
        xs, ys, ps = (np.interp(tg, tt, a) for a in (xs, ys, ps))
        tt = tg
    if tt.size < MIN_SAMPLES:
        raise InputError(f"only {tt.size} samples at step h = {h:g} s; at least {MIN_SAMPLES} needed")

    try:
        xs, ys, ps = spec.apply(xs), spec.apply(ys), spec.apply(ps)
    except InputError as e:
        raise InputError(f"filter '{spec}' on the h = {h:g} s grid: {e}") from None

    xd, yd, r = richardson_first(xs, h), richardson_first(ys, h), richardson_first(ps, h)
    xdd, ydd, rdot = richardson_second(xs, h), richardson_second(ys, h), richardson_second(ps, h)
    c, s = np.cos(ps), np.sin(ps)
    u = xd * c + yd * s                                        # eq. 6.17
    v = -xd * s + yd * c                                       # eq. 6.18
    udot = xdd * c - xd * r * s + ydd * s + yd * r * c         # eq. 6.20
    vdot = -xdd * s - xd * r * c + ydd * c - yd * r * s        # eq. 6.21
    out = pd.DataFrame({C.T: tt, C.X: xs, C.Y: ys, C.PSI: ps, C.U: u, C.V: v, C.R: r,
                        C.UDOT: udot, C.VDOT: vdot, C.RDOT: rdot})
    out.attrs["h_s"] = h
    out.attrs["filter"] = str(spec)
    return out


def track_kinematics(track: Track, h, filter=FilterSpec("none"), *, kinematics=None) -> pd.DataFrame:
    """``body_kinematics`` on ``track.data`` plus its other numeric columns on the new grid.

    Columns such as delta_rad, n_rps, X_N, Y_N, N_Nm, thrust_N (and any other numeric column) are
    linearly interpolated onto the h-grid, unfiltered.  Velocity/acceleration columns already in the
    track (e.g. a simulator's u_mps) are replaced by the differentiated ones.  Non-numeric columns
    are dropped.  ``attrs`` also carries the track name.  kinematics: optional replacement for
    ``body_kinematics`` with the signature (t, x, y, psi, h) (e.g. the RTS smoother).
    """
    df = track.data
    for col in (C.T, C.X, C.Y, C.PSI):
        if col not in df.columns:
            raise InputError(f"track '{track.name}' has no column '{col}'")
    t_in = df[C.T].to_numpy(float)
    if t_in.size >= 2 and isinstance(h, (int, float)) and math.isfinite(h) and h > 0 and np.isfinite(t_in[[0, -1]]).all():
        # any grid at step h over the track's span (Richardson or RTS output) stays within the limit
        span = float(t_in[-1] - t_in[0])
        check_grid(grid_size(span, h), f"track '{track.name}'", h, span)
    if kinematics is None:
        kinematics = lambda t, x, y, psi, h_: body_kinematics(t, x, y, psi, h_, filter)  # noqa: E731
    try:
        kin = kinematics(df[C.T].to_numpy(float), df[C.X].to_numpy(float),
                         df[C.Y].to_numpy(float), df[C.PSI].to_numpy(float), h)
    except InputError as e:
        raise InputError(f"track '{track.name}': {e}") from None
    t = df[C.T].to_numpy(float)
    tg = kin[C.T].to_numpy()
    extra = {}
    for col in df.columns:
        if col in _COMPUTED or not pd.api.types.is_numeric_dtype(df[col]):
            continue
        vals = df[col].to_numpy(dtype=float)
        if not np.all(np.isfinite(vals)):
            i = int(np.flatnonzero(~np.isfinite(vals))[0])
            raise InputError(f"track '{track.name}': column '{col}' non-finite at row {i}")
        extra[col] = np.interp(tg, t, vals)
    attrs = dict(kin.attrs)
    if extra:
        kin = pd.concat([kin, pd.DataFrame(extra, index=kin.index)], axis=1)
    kin.attrs.update(attrs)
    kin.attrs["track"] = track.name
    return kin
