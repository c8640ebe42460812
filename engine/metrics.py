"""Manoeuvre characteristics (IMO MSC.137(76), MSC/Circ.1053) from any track.

Works on a track DataFrame with the SI columns ``t_s, x_m, y_m, psi_rad, delta_rad``
(engine/columns.py), simulated or measured and noisy.  Computation is SI; results carry their unit in
the name (``_m``, ``_s``, ``_deg``, ``_L`` = in ship lengths).  Frames and signs:
docs/conventions.md#earth-and-body-frames (x north, y east, psi clockwise from north; positive rudder
and positive heading change = to starboard).

Definitions (docs/manoeuvres.md#how-the-figures-are-measured), shared by every figure below:

* **Rudder execute** (:func:`rudder_execute_time`).  ``thr = max(threshold_deg, 4 sigma_delta)``
  where ``sigma_delta`` is a robust (MAD) estimate of the rudder signal's sample noise.  The initial
  rudder ``delta_0`` is the median of the samples before the first sample that departs from it by
  more than ``thr`` (two passes; the departure must persist for two samples).  The departure is
  followed to the level the rudder settles at (its largest deviation before it returns or reverses),
  and the execute time is where the rudder *began* to move: a straight line is fitted to the ramp
  samples between ``max(thr/A, 5 %)`` and 80 % of the step ``A`` and extrapolated back to
  ``delta_0`` (a rate-limited ramp is linear, so this is exact for it even with coarse sampling as
  long as two samples lie on the ramp; a ramp seen by fewer samples starts at the last still
  sample, i.e. up to one sample interval early).  The result is kept between the sample before
  the last still one and the mid-ramp sample.  If the rudder is already at >= half its largest
  magnitude at the first sample (the track starts with the rudder applied) the execute time is
  the first time stamp (the rudder before it is taken as 0).
* **Heading reference**: the heading *at execute*, ``psi_e`` = the value at the execute time of a
  straight line fitted to the (unwrapped) heading over the last <= 100 samples up to the execute
  (noise-robust, follows a slow yaw drift of the approach); the first heading if the track starts
  at execute.  Heading change = ``unwrap(psi) - psi_e``.  Checked against the SIMMAN 2008 KVLCC2
  zig-zags (HSVA and MARIN): it reproduces their reference overshoots within 0.07 deg; the
  alternatives "mean heading before execute" / "first heading" are within 0.1 / 0.2 deg.
* **Turning circle** (:func:`turning_metrics`): origin = position at execute, "original course" =
  ``psi_e``.  Advance = distance along the original course from the origin to the position where
  |heading change| = 90 deg; transfer = lateral distance (towards the turning side) there;
  tactical diameter = lateral distance at 180 deg.  The crossing time is found on a local cubic
  through the four samples around it and the position interpolated with the same local cubic
  (not the nearest sample).  Steady turning diameter = 2 x radius of an algebraic (Kasa)
  least-squares circle through the positions of the last full 360 deg of the track beyond
  |heading change| 540 deg, falling back to beyond 180 deg; it needs at least 90 deg of heading in
  the fitted part.  A figure not reached is ``None`` and ``notes`` says why.
* **Zig-zag** (:func:`zigzag_metrics`): the rudder's plateau levels are the medians of the samples
  beyond half the largest deviation from ``delta_0`` on either side; a *reversal* is a passage from
  one plateau to the opposite one (hysteresis at half the deviation, the crossing of the mid value
  between the plateaus locates it; a median filter of 5 samples protects the detection from spikes).
  Its time (``reversal_times_s``) is the start of the reversal, found like the execute by
  extrapolating the ramp back to the old plateau; that is the instant the heading change reached the
  switching heading. Rudder amplitude = half the plateau-to-plateau distance rounded to an integer
  degree (robust to a trim rudder on the approach); switching heading = the |heading change| at the
  first reversal start, snapped *down* to a standard switching heading (1, 5, 10, 15, ... deg or the
  rudder amplitude; ``_infer_switch``), because a measured rudder reverses up to ~1.3 deg late
  (SIMMAN 2008 data) and plain rounding then gives 11 for a 10/10. Overshoot k = the extreme of the
  heading change (in the direction of the turn before reversal k) between reversal k and reversal
  k+1 (or the end of the track), minus the switching heading. The extreme is located at the largest
  sample and refined with a least-squares parabola over the contiguous samples within ``8
  sigma_psi`` of it (``sigma_psi`` a robust noise estimate from 4th differences), i.e. the parabola
  through the 3 samples around the extreme for clean data; an extreme is complete when the heading
  has turned back before the next reversal / track end. ``overshoot_time_s`` (time of each extreme,
  where r changes sign) and ``reversal_times_s`` are track times (t_s).
* **Initial turning** (:func:`initial_turning_distance`): distance travelled along the track
  (summed chords) from execute to |heading change| = 10 deg.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from . import columns as C
from .errors import InputError

_DEG = 180.0 / math.pi
_RAD = math.pi / 180.0
_N_REF = 100  # samples (at most) for the heading-reference line fit before execute


# --------------------------------------------------------------------------------------------
# input handling and small numerical helpers
# --------------------------------------------------------------------------------------------
def _frame(obj) -> pd.DataFrame:
    data = getattr(obj, "data", obj)
    if not isinstance(data, pd.DataFrame):
        raise InputError(f"metrics need a track DataFrame or Track, got {type(obj).__name__}")
    return data


def _columns(obj, names):
    df = _frame(obj)
    missing = [c for c in names if c not in df.columns]
    if missing:
        raise InputError(f"track is missing column(s) {', '.join(missing)} needed for manoeuvre metrics")
    if len(df) < 4:
        raise InputError(f"track has {len(df)} rows; manoeuvre metrics need at least 4")
    out = []
    for c in names:
        a = pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise InputError(f"track column {c}: non-numeric or missing value at row {int(bad[0])}")
        out.append(a)
    t = out[0]
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0]) + 1
        raise InputError(f"track column {C.T}: time must be strictly increasing (row {i})")
    return out


def _noise_sigma(y: np.ndarray, order: int) -> float:
    """Robust (MAD) estimate of white sample noise from the ``order``-th differences."""
    if len(y) < order + 3:
        return 0.0
    d = np.diff(y, order)
    mad = np.median(np.abs(d - np.median(d)))
    return float(1.4826 * mad / math.sqrt(math.comb(2 * order, order)))


def _stencil(n: int, i: int, width: int = 4) -> np.ndarray:
    """Indices of a ``width``-sample stencil around the bracket [i-1, i]."""
    width = min(width, n)
    lo = min(max(i - width // 2, 0), n - width)
    return np.arange(lo, lo + width)


def _local_coef(t, y, i):
    """Local cubic through the 4 samples around bracket [i-1, i]: (coefficients in s = (t - t0) / h, t0, h)."""
    idx = _stencil(len(t), i)
    t0, h = t[i - 1], t[i] - t[i - 1]
    return np.polyfit((t[idx] - t0) / h, y[idx], len(idx) - 1), t0, h


def _local_poly(t, y, i):
    """Local cubic through the 4 samples around bracket [i-1, i], as a function of time."""
    coef, t0, h = _local_coef(t, y, i)
    return lambda tq: np.polyval(coef, (np.asarray(tq) - t0) / h)


def _interp_at(t, y, tq):
    """Local-cubic interpolation of y at the time tq (inside [t0, t_end])."""
    i = int(np.searchsorted(t, tq))
    i = min(max(i, 1), len(t) - 1)
    return float(_local_poly(t, y, i)(tq))


def _crossing(t, h, target, i_start=0):
    """First time (at or after sample i_start) the signal h reaches target, via a local cubic."""
    idx = np.flatnonzero(h[i_start:] >= target)
    if not idx.size:
        return None
    i = int(idx[0]) + i_start
    if i == 0:
        return float(t[0])
    coef, t0, dt = _local_coef(t, h, i)
    g0, g1 = float(np.polyval(coef, 0.0)) - target, float(np.polyval(coef, 1.0)) - target
    if g0 < 0.0 <= g1:
        # the cubic's roots (numpy's companion-matrix eigenvalues); the one in the bracket s in [0, 1]
        c = coef.copy()
        c[-1] -= target
        roots = np.roots(c)
        real = roots[(np.abs(roots.imag) <= 1e-9) & (roots.real >= -1e-9) & (roots.real <= 1 + 1e-9)].real
        if real.size:
            return float(t0 + dt * min(max(float(real.min()), 0.0), 1.0))
    # numerically degenerate: linear interpolation between the bracketing samples
    return float(t[i - 1] + (t[i] - t[i - 1]) * (target - h[i - 1]) / (h[i] - h[i - 1]))


def _ramp_start(t, d, i_mid, old, new, f_lo, f_hi=0.8, f_still=1e-9):
    """Time a ramp from level ``old`` to ``new`` (passing f=0.5 at sample i_mid) left ``old``.

    f_still: fraction of the step below which the rudder counts as still at ``old`` (noise level);
    the result is not allowed earlier than the sample before the last still one."""
    f = (d - old) / (new - old)
    n = len(t)
    j0 = i_mid
    while j0 > 0 and f[j0] > f_lo:
        j0 -= 1
    j1 = i_mid
    while j1 < n - 1 and f[j1] < f_hi:
        j1 += 1
    sel = np.arange(j0, j1 + 1)
    sel = sel[(f[sel] >= f_lo) & (f[sel] <= f_hi)]
    if sel.size >= 2 and np.ptp(f[sel]) > 0:
        slope, ts = np.polyfit(f[sel], t[sel], 1)
    else:
        a, b = j0, min(j0 + 1, n - 1)
        ts = t[a] if f[b] == f[a] else t[a] + (t[b] - t[a]) * (0.0 - f[a]) / (f[b] - f[a])
    jl = j0
    while jl > 0 and f[jl] > f_still:
        jl -= 1
    return float(np.clip(ts, t[max(jl - 1, 0)], t[i_mid]))


# --------------------------------------------------------------------------------------------
# rudder execute and heading reference
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Execute:
    time_s: float
    index: int          # first sample at or after the execute
    delta0: float       # rudder before the execute (rad)
    at_start: bool      # rudder already applied at the first sample


def _execute(t, d, threshold_deg=0.5) -> _Execute:
    sig = _noise_sigma(d, 1)
    thr = max(threshold_deg * _RAD, 4.0 * sig)
    dmax = float(np.max(np.abs(d)))
    if abs(d[0]) > thr and abs(d[0]) >= 0.5 * dmax:
        return _Execute(float(t[0]), 0, 0.0, True)   # applied from a (presumed) neutral rudder
    ref = float(d[0])
    i1 = None
    for _ in range(2):
        dev = np.abs(d - ref) > thr
        persistent = dev & np.r_[dev[1:], True]
        idx = np.flatnonzero(persistent)
        if not idx.size:
            i1 = None
            break
        i1 = max(int(idx[0]), 1)
        # samples just before i1 that already left ref (a ramp below the threshold) are not "still"
        small = max(4.0 * sig, 1e-9)
        i0 = i1
        while i0 > 1 and abs(d[i0 - 1] - ref) > small:
            i0 -= 1
        ref = float(np.median(d[:i0]))
    if i1 is None:
        if abs(d[0]) > thr:  # constant, non-zero rudder for the whole track
            return _Execute(float(t[0]), 0, 0.0, True)
        raise InputError("no rudder execute found: the rudder never departs from its initial angle "
                         f"by more than {max(threshold_deg, thr * _DEG):.2f} deg")
    s = 1.0 if d[i1] > ref else -1.0
    dev = s * (d - ref)
    j = i1
    while j < len(d) - 1 and dev[j + 1] > thr:
        j += 1
    A = float(np.max(dev[i1:j + 1]))
    new = ref + s * A
    f = dev / A
    i_mid = i1 + int(np.flatnonzero(f[i1:j + 1] >= 0.5)[0])
    f_lo = min(max(thr / A, 0.05), 0.3)
    te = _ramp_start(t, d, i_mid, ref, new, f_lo, f_still=1e-9 + 4.0 * sig / A)
    ie = int(np.searchsorted(t, te))
    return _Execute(te, ie, ref, False)


def rudder_execute_time(df, threshold_deg: float = 0.5) -> float:
    """Time (s, track time base) at which the rudder starts moving for the manoeuvre.

    Rule: the first sample whose rudder angle departs from the initial angle by more than
    ``max(threshold_deg, 4 x rudder noise)`` (for two samples in a row) marks the execute; the time
    the motion began is found by extrapolating a straight line through the rudder ramp back to the
    initial angle (see the module docstring).  If the track starts with the rudder already applied
    (>= half its largest magnitude at the first sample) the first time stamp is returned.
    Raises InputError if the rudder never moves and is zero.
    """
    t, d = _columns(df, (C.T, C.DELTA))
    return _execute(t, d, threshold_deg).time_s


def _heading_ref(t, psi_u, ex: _Execute, mode: str = "execute") -> float:
    pre = np.flatnonzero(t <= ex.time_s)
    if mode == "initial" or pre.size == 0:
        return float(psi_u[0])
    if mode == "mean":
        return float(np.mean(psi_u[pre]))
    if mode != "execute":
        raise InputError(f"heading_ref must be 'execute', 'mean' or 'initial', got {mode!r}")
    sel = pre[-_N_REF:]
    if sel.size >= 3 and np.ptp(t[sel]) > 0:
        a, b = np.polyfit(t[sel] - ex.time_s, psi_u[sel], 1)
        return float(b)
    return float(psi_u[sel[-1]])


def heading_change(df, heading_ref: str = "execute") -> np.ndarray:
    """Heading change (rad) from the heading at rudder execute, unwrapped, one value per row."""
    t, psi, d = _columns(df, (C.T, C.PSI, C.DELTA))
    ex = _execute(t, d)
    psi_u = np.unwrap(psi)
    return psi_u - _heading_ref(t, psi_u, ex, heading_ref)


def approach_speed(df) -> float:
    """Approach speed (m/s): ``u_mps`` at execute if present, else the ground speed over the
    approach (last <= 20 samples before execute, or the first samples if there are none)."""
    data = _frame(df)
    t, x, y, d = _columns(data, (C.T, C.X, C.Y, C.DELTA))
    ex = _execute(t, d)
    if C.U in data.columns:
        u = pd.to_numeric(data[C.U], errors="coerce").to_numpy(dtype=float)
        if np.all(np.isfinite(u)):
            return abs(float(np.interp(ex.time_s, t, u)))
    pre = np.flatnonzero(t <= ex.time_s)
    sel = pre[-_N_REF:] if pre.size >= 2 else np.arange(min(len(t), 5))
    if sel.size < 2:
        sel = np.arange(2)
    dist = float(np.hypot(x[sel[-1]] - x[sel[0]], y[sel[-1]] - y[sel[0]]))
    return dist / float(t[sel[-1]] - t[sel[0]])


def _f(v):
    return None if v is None else float(v)


# --------------------------------------------------------------------------------------------
# turning circle
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TurningMetrics:
    advance_m: float | None
    transfer_m: float | None
    tactical_diameter_m: float | None
    steady_turning_diameter_m: float | None
    time_to_90_s: float | None       # from rudder execute
    time_to_180_s: float | None
    side: str                        # 'starboard' or 'port'
    L_m: float
    execute_time_s: float
    notes: tuple = ()

    @property
    def advance_L(self):
        return None if self.advance_m is None else self.advance_m / self.L_m

    @property
    def transfer_L(self):
        return None if self.transfer_m is None else self.transfer_m / self.L_m

    @property
    def tactical_diameter_L(self):
        return None if self.tactical_diameter_m is None else self.tactical_diameter_m / self.L_m

    @property
    def steady_turning_diameter_L(self):
        d = self.steady_turning_diameter_m
        return None if d is None else d / self.L_m

    def to_dict(self) -> dict:
        out = asdict(self)
        out["notes"] = list(self.notes)
        for k in ("advance_L", "transfer_L", "tactical_diameter_L", "steady_turning_diameter_L"):
            out[k] = _f(getattr(self, k))
        return out


def fit_circle(x, y):
    """Algebraic (Kasa) least-squares circle: returns (xc, yc, radius)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    mx, my = x.mean(), y.mean()
    u, v = x - mx, y - my
    A = np.column_stack([u, v, np.ones_like(u)])
    b = -(u * u + v * v)
    (D, E, F), *_ = np.linalg.lstsq(A, b, rcond=None)
    xc, yc = -D / 2, -E / 2
    r2 = xc * xc + yc * yc - F
    return float(xc + mx), float(yc + my), float(math.sqrt(max(r2, 0.0)))


def rudder_held_until(d, delta0, i_ex) -> int:
    """Last index of the rudder's turning plateau that starts after index i_ex (the last sample
    when the rudder is never taken off again): the last sample at >= 98 % of the plateau before
    |delta - delta0| falls below half its maximum again (`_despiked` against spikes)."""
    dev = np.abs(_despiked(d) - delta0)
    on = dev >= 0.5 * float(np.max(dev[i_ex:], initial=0.0))
    first = np.flatnonzero(on[i_ex:])
    if not first.size:
        return len(d) - 1
    i_on = i_ex + int(first[0])
    off = np.flatnonzero(~on[i_on:])
    if not off.size:
        return len(d) - 1
    i_off = i_on + int(off[0])
    # back to where the rudder started to move off its plateau (the ship turns less from there)
    plateau = float(np.median(dev[i_on:i_off]))
    still = np.flatnonzero(dev[i_on:i_off] >= 0.98 * plateau)
    return i_on + int(still[-1]) if still.size else i_off - 1


def turning_metrics(df, L: float) -> TurningMetrics:
    """Advance, transfer, tactical and steady turning diameter, times to 90/180 deg (module doc)."""
    if not (L and L > 0):
        raise InputError(f"ship length L must be positive, got {L!r}")
    t, x, y, psi, d = _columns(df, (C.T, C.X, C.Y, C.PSI, C.DELTA))
    ex = _execute(t, d)
    psi_u = np.unwrap(psi)
    psi_e = _heading_ref(t, psi_u, ex)
    hc = psi_u - psi_e
    after = t >= ex.time_s
    k = int(np.argmax(np.where(after, np.abs(hc), -1.0)))
    s = 1.0 if hc[k] >= 0 else -1.0
    side = "starboard" if s > 0 else "port"
    h = s * hc
    i_ex = int(np.flatnonzero(after)[0])  # never count a crossing before the execute
    xe, ye = _interp_at(t, x, ex.time_s), _interp_at(t, y, ex.time_s)
    e1 = np.array([math.cos(psi_e), math.sin(psi_e)])   # along the original course
    e2 = np.array([-math.sin(psi_e), math.cos(psi_e)])  # to starboard of it
    notes = []
    hmax_deg = float(np.max(h[i_ex:])) * _DEG

    def at(angle_deg):
        tc = _crossing(t, h, angle_deg * _RAD, i_ex)
        if tc is None:
            notes.append(f"heading change {angle_deg:g} deg not reached (max {hmax_deg:.1f} deg)")
            return None, None, None
        p = np.array([_interp_at(t, x, tc) - xe, _interp_at(t, y, tc) - ye])
        return tc - ex.time_s, float(p @ e1), float(s * (p @ e2))

    t90, adv, tr = at(90.0)
    t180, _, tac = at(180.0)

    # steady turning diameter, from the part with the rudder still held: a turning circle that
    # ends in a pull-out (rudder back to midships) straightens out, which is no longer the circle
    held = rudder_held_until(d, ex.delta0, i_ex)
    if held < len(t) - 1:
        notes.append(f"rudder returned at {t[held] - ex.time_s:.1f} s after the execute (pull-out): "
                     "the steady turning diameter is fitted on the part before it")
    after = after & (np.arange(len(t)) <= held)
    hend = float(np.max(h[i_ex:held + 1]))
    steady = None
    start = None
    for lim in (540.0, 180.0):
        if hend - lim * _RAD >= 90.0 * _RAD:
            start = lim * _RAD
            break
    if start is None:
        notes.append(f"steady turning diameter needs >= 270 deg of heading change (max {hmax_deg:.1f} deg)")
    else:
        sel = (h >= max(start, hend - 2 * math.pi)) & after
        _, _, r = fit_circle(x[sel], y[sel])
        steady = 2.0 * r
    return TurningMetrics(advance_m=_f(adv), transfer_m=_f(tr), tactical_diameter_m=_f(tac),
                          steady_turning_diameter_m=_f(steady), time_to_90_s=_f(t90),
                          time_to_180_s=_f(t180), side=side, L_m=float(L),
                          execute_time_s=float(ex.time_s), notes=tuple(notes))


# --------------------------------------------------------------------------------------------
# initial turning
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class InitialTurning:
    distance_m: float | None
    distance_L: float | None
    time_s: float | None            # from rudder execute
    heading_change_deg: float
    notes: tuple = ()

    def to_dict(self) -> dict:
        out = asdict(self)
        out["notes"] = list(self.notes)
        return out


def initial_turning_distance(df, L: float, heading_change_deg: float = 10.0) -> InitialTurning:
    """Distance travelled along the track from execute to |heading change| = heading_change_deg."""
    if not (L and L > 0):
        raise InputError(f"ship length L must be positive, got {L!r}")
    t, x, y, psi, d = _columns(df, (C.T, C.X, C.Y, C.PSI, C.DELTA))
    ex = _execute(t, d)
    psi_u = np.unwrap(psi)
    hc = np.abs(psi_u - _heading_ref(t, psi_u, ex))
    tc = _crossing(t, hc, heading_change_deg * _RAD, int(np.searchsorted(t, ex.time_s)))
    if tc is None:
        return InitialTurning(None, None, None, float(heading_change_deg),
                              (f"heading change {heading_change_deg:g} deg not reached",))
    s = np.r_[0.0, np.cumsum(np.hypot(np.diff(x), np.diff(y)))]
    dist = float(np.interp(tc, t, s) - np.interp(ex.time_s, t, s))
    return InitialTurning(dist, dist / L, float(tc - ex.time_s), float(heading_change_deg))


# --------------------------------------------------------------------------------------------
# zig-zag
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ZigzagMetrics:
    overshoot_deg: list              # complete overshoots in order (deg)
    overshoot_time_s: list           # track time of each heading extreme
    reversal_times_s: list           # track time each rudder reversal started
    switch_deg: float                # psi of delta/psi
    rudder_deg: float                # delta of delta/psi
    first_direction: str             # 'starboard' or 'port'
    execute_time_s: float
    heading_ref_deg: float           # heading at execute (the zero of the heading change)
    notes: tuple = ()

    @property
    def first_overshoot_deg(self):
        return self.overshoot_deg[0] if self.overshoot_deg else None

    @property
    def second_overshoot_deg(self):
        return self.overshoot_deg[1] if len(self.overshoot_deg) > 1 else None

    def to_dict(self) -> dict:
        out = asdict(self)
        out["notes"] = list(self.notes)
        return out


@dataclass(frozen=True)
class _Rudder:
    signs: list          # sign of each plateau segment, in order
    reversal_mid: list   # index of the first sample past mid value, per reversal
    hi: float
    lo: float


def _despiked(d) -> np.ndarray:
    """5-sample running median of the rudder signal against spikes (edges: the window shrinks,
    pandas' rolling median)."""
    return pd.Series(d).rolling(5, center=True, min_periods=1).median().to_numpy() if len(d) >= 5 else np.asarray(d)


def _rudder_plateaus(d, delta0) -> _Rudder:
    dm = _despiked(d)
    dev = dm - delta0
    A = float(np.max(np.abs(dev)))
    if A <= 0:
        return _Rudder([], [], delta0, delta0)
    raw = np.where(dev > 0.5 * A, 1, np.where(dev < -0.5 * A, -1, 0))
    nz = np.flatnonzero(raw)
    signs, last, first = [], [], []
    for i in nz:
        if not signs or raw[i] != signs[-1]:
            signs.append(int(raw[i]))
            first.append(int(i))
            last.append(int(i))
        else:
            last[-1] = int(i)
    hi = float(np.median(d[raw == 1])) if np.any(raw == 1) else delta0
    lo = float(np.median(d[raw == -1])) if np.any(raw == -1) else delta0
    mid = 0.5 * (hi + lo)
    mids = []
    for k in range(1, len(signs)):
        seg = np.arange(last[k - 1], first[k] + 1)
        past = np.flatnonzero(signs[k] * (dm[seg] - mid) >= 0)
        mids.append(int(seg[past[0]]) if past.size else int(first[k]))
    return _Rudder(signs, mids, hi, lo)


def _extreme(t, h, i0, i1, delta):
    """Maximum of h on samples [i0, i1]; returns (time, value) or None if not complete."""
    seg = np.arange(i0, i1 + 1)
    if seg.size < 3:
        return None
    j = int(seg[np.argmax(h[seg])])
    if j <= i0 or j >= i1:
        return None
    peak = h[j]
    a = j
    while a - 1 >= i0 and h[a - 1] >= peak - delta:
        a -= 1
    b = j
    while b + 1 <= i1 and h[b + 1] >= peak - delta:
        b += 1
    if b >= i1 or a <= i0 and h[i0] >= peak - delta:
        return None  # heading has not turned back inside the interval
    a, b = min(a, j - 1), max(b, j + 1)
    tt = t[a:b + 1] - t[j]
    c2, c1, c0 = np.polyfit(tt, h[a:b + 1], 2)
    if c2 < 0:
        tv = -c1 / (2 * c2)
        if tt[0] <= tv <= tt[-1]:
            return float(t[j] + tv), float(c0 - c1 * c1 / (4 * c2))
    return float(t[j]), float(peak)


#: switching headings used in practice (deg); the inferred switch is snapped to one of these
SWITCH_CANDIDATES_DEG = (1.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)


def _infer_switch(heading_at_reversal_deg: float, rudder_deg: float) -> float:
    """Nominal switching heading from the |heading change| at the first reversal start.

    A measured rudder reverses *after* the heading has reached the switch (reaction lag; on the
    SIMMAN 2008 KVLCC2 tests by 0.0-1.3 deg, e.g. 10.99 deg for a 20/10 and 6.33 deg for a 35/5),
    so plain rounding fails.  The switch is the largest of SWITCH_CANDIDATES_DEG and the rudder
    amplitude that is <= the measured value + 1 deg (an early reversal of up to 1 deg is allowed).
    Pass ``switch_deg`` explicitly for other switching headings.
    """
    cands = sorted(set(SWITCH_CANDIDATES_DEG) | {float(rudder_deg)})
    ok = [c for c in cands if c <= heading_at_reversal_deg + 1.0]
    return float(ok[-1]) if ok else float(round(heading_at_reversal_deg, 1))


def zigzag_metrics(df, switch_deg: float | None = None, rudder_deg: float | None = None, *,
                   heading_ref: str = "execute") -> ZigzagMetrics:
    """Overshoot angles of a delta/psi zig-zag (definitions in the module docstring).

    ``switch_deg`` / ``rudder_deg`` default to values inferred from the track.  ``heading_ref``
    selects the zero of the heading change: 'execute' (default, docs/manoeuvres.md#heading-reference), 'mean' (mean heading
    before execute) or 'initial' (first sample).
    """
    t, psi, d = _columns(df, (C.T, C.PSI, C.DELTA))
    ex = _execute(t, d)
    rud = _rudder_plateaus(d, ex.delta0)
    if len(rud.signs) < 2:
        raise InputError("no rudder reversal found: the track is not a zig-zag")
    notes = []
    sig_d = _noise_sigma(d, 1)
    levels = {1: rud.hi, -1: rud.lo}
    starts = []
    for k, im in enumerate(rud.reversal_mid, start=1):
        old, new = levels[rud.signs[k - 1]], levels[rud.signs[k]]
        f_lo = min(max(0.05, 4 * sig_d / abs(new - old)), 0.3)
        starts.append(_ramp_start(t, d, im, old, new, f_lo))
    psi_u = np.unwrap(psi)
    psi0 = _heading_ref(t, psi_u, ex, heading_ref)
    hc = (psi_u - psi0) * _DEG
    amp = 0.5 * (rud.hi - rud.lo) * _DEG
    if rudder_deg is None:
        rudder_deg = float(round(amp))
    if switch_deg is None:
        switch_deg = _infer_switch(abs(float(np.interp(starts[0], t, hc))), rudder_deg)
    delta = 8.0 * _noise_sigma(hc, 4)
    overs, times = [], []
    for k, ts in enumerate(starts):
        s = rud.signs[k]
        i0 = int(np.searchsorted(t, ts))
        i1 = int(np.searchsorted(t, starts[k + 1])) if k + 1 < len(starts) else len(t) - 1
        i1 = min(i1, len(t) - 1)
        ext = _extreme(t, s * hc, i0, i1, delta)
        if ext is None:
            notes.append(f"overshoot {k + 1}: heading extreme not complete before "
                         + ("the next reversal" if k + 1 < len(starts) else "the end of the track"))
            if k + 1 < len(starts):
                continue
            break
        overs.append(ext[1] - switch_deg)
        times.append(ext[0])
    return ZigzagMetrics(overshoot_deg=[float(v) for v in overs], overshoot_time_s=[float(v) for v in times],
                         reversal_times_s=[float(v) for v in starts], switch_deg=float(switch_deg),
                         rudder_deg=float(rudder_deg),
                         first_direction="starboard" if rud.signs[0] > 0 else "port",
                         execute_time_s=float(ex.time_s), heading_ref_deg=float(psi0 * _DEG),
                         notes=tuple(notes))


# --------------------------------------------------------------------------------------------
# IMO criteria
# --------------------------------------------------------------------------------------------
def zigzag_10_limits(L: float, speed: float) -> tuple[float, float]:
    """IMO limits (deg) of the 10/10 zig-zag's first and second overshoot for L/V (s)."""
    if not (L and L > 0 and speed and speed > 0):
        raise InputError(f"L/V needs positive L and speed, got L={L!r}, speed={speed!r}")
    lv = L / speed
    if lv < 10.0:
        return 10.0, 25.0
    if lv >= 30.0:
        return 20.0, 40.0
    return 5.0 + 0.5 * lv, 17.5 + 0.75 * lv


def _crit(value, limit, unit):
    value = _f(value)
    return {"value": value, "limit": float(limit), "pass": None if value is None else bool(value <= limit),
            "unit": unit}


def imo_check(turning: TurningMetrics | None = None, zigzag_10: ZigzagMetrics | None = None,
              zigzag_20: ZigzagMetrics | None = None, initial: InitialTurning | float | None = None,
              L: float | None = None, speed: float | None = None) -> dict:
    """IMO MSC.137(76) criteria: {criterion: {value, limit, pass, unit}} for the figures given.

    ``initial`` may be an InitialTurning or a distance in ship lengths.  ``speed`` is the approach
    speed in m/s (needed for the 10/10 limits, which depend on L/V).
    """
    out = {}
    if turning is not None:
        out["advance"] = _crit(turning.advance_L, 4.5, "L")
        out["tactical_diameter"] = _crit(turning.tactical_diameter_L, 5.0, "L")
    if initial is not None:
        v = initial.distance_L if isinstance(initial, InitialTurning) else initial
        out["initial_turning"] = _crit(v, 2.5, "L")
    if zigzag_10 is not None:
        if L is None or speed is None:
            raise InputError("the 10/10 zig-zag limits need the ship length L and the approach speed")
        lim1, lim2 = zigzag_10_limits(L, speed)
        out["zigzag_10_first_overshoot"] = _crit(zigzag_10.first_overshoot_deg, lim1, "deg")
        out["zigzag_10_second_overshoot"] = _crit(zigzag_10.second_overshoot_deg, lim2, "deg")
    if zigzag_20 is not None:
        out["zigzag_20_first_overshoot"] = _crit(zigzag_20.first_overshoot_deg, 25.0, "deg")
    return out


# --------------------------------------------------------------------------------------------
# one call for any track
# --------------------------------------------------------------------------------------------
def detect_manoeuvre(df) -> str:
    """'turning' (one reversal-free rudder step), 'zigzag' (alternating rudder) or 'none'."""
    t, d = _columns(df, (C.T, C.DELTA))
    try:
        ex = _execute(t, d)
    except InputError:
        return "none"
    rud = _rudder_plateaus(d, ex.delta0)
    if len(rud.signs) >= 2:
        return "zigzag"
    return "turning" if rud.signs else "none"


def track_metrics(track_or_df, L: float, speed: float | None = None) -> dict:
    """Flat, JSON-ready dict of the manoeuvre's characteristics and its IMO check.

    The manoeuvre is ``track.meta.manoeuvre`` for a Track saying 'turning' or 'zigzag', else it is
    detected from the rudder signal.  ``speed`` (approach speed, m/s) defaults to
    :func:`approach_speed`.  Keys that do not apply are absent; figures not reached are None.
    IMO criteria included: advance / tactical diameter (turning), initial turning (10 deg turning
    or 10/10 zig-zag), 10/10 and 20/20 overshoots.  L/V is formed from the L and speed used here,
    so for model-scale data pass full-scale L and speed (or Froude-scale) to get the ship's limits.
    """
    meta = getattr(track_or_df, "meta", None)
    df = _frame(track_or_df)
    if not (L and L > 0):
        raise InputError(f"ship length L must be positive, got {L!r}")
    kind = (getattr(meta, "manoeuvre", "") or "").lower().replace("-", "").replace("_", "")
    kind = {"turning": "turning", "turningcircle": "turning", "zigzag": "zigzag"}.get(kind)
    if kind is None:
        kind = detect_manoeuvre(df)
    out: dict = {"manoeuvre": kind, "L_m": float(L)}
    if kind == "none":
        out["notes"] = ["no rudder manoeuvre found in the track"]
        return out
    if speed is None and all(c in df.columns for c in (C.X, C.Y)):
        speed = approach_speed(df)
    out["speed_mps"] = _f(speed)
    # IMO L/V limits refer to the full-scale ship: for a model-scale track (meta.scale = lambda)
    # L/V_full = (L/V)_model * sqrt(lambda), i.e. use V / sqrt(lambda) with the model L.
    scale = float(getattr(meta, "scale", 1.0) or 1.0)
    v_imo = None if speed is None else speed / math.sqrt(scale)
    init = None
    if all(c in df.columns for c in (C.X, C.Y)):
        init = initial_turning_distance(df, L)
        out["initial_turning_distance_m"] = init.distance_m
        out["initial_turning_distance_L"] = init.distance_L
    notes: list = []
    if kind == "turning":
        tm = turning_metrics(df, L)
        out.update(execute_time_s=tm.execute_time_s, side=tm.side, advance_m=tm.advance_m,
                   transfer_m=tm.transfer_m, tactical_diameter_m=tm.tactical_diameter_m,
                   advance_L=_f(tm.advance_L), transfer_L=_f(tm.transfer_L),
                   tactical_diameter_L=_f(tm.tactical_diameter_L),
                   steady_turning_diameter_m=tm.steady_turning_diameter_m,
                   steady_turning_diameter_L=_f(tm.steady_turning_diameter_L),
                   time_to_90_s=tm.time_to_90_s, time_to_180_s=tm.time_to_180_s)
        notes += list(tm.notes)
        t, d = _columns(df, (C.T, C.DELTA))
        rudder = (meta.get("rudder_deg") if meta is not None else None)
        if rudder is None:
            rudder = round(float(np.max(np.abs(d - _execute(t, d).delta0))) * _DEG)
        out["rudder_deg"] = float(rudder)
        imo = imo_check(turning=tm, initial=init if round(float(rudder)) == 10 else None, L=L, speed=v_imo)
    else:
        sw = meta.get("switch_deg") if meta is not None else None
        rd = meta.get("rudder_deg") if meta is not None else None
        zz = zigzag_metrics(df, switch_deg=sw, rudder_deg=rd)
        out.update(execute_time_s=zz.execute_time_s, first_direction=zz.first_direction,
                   rudder_deg=zz.rudder_deg, switch_deg=zz.switch_deg,
                   overshoot_deg=list(zz.overshoot_deg), overshoot_time_s=list(zz.overshoot_time_s),
                   reversal_times_s=list(zz.reversal_times_s))
        notes += list(zz.notes)
        pair = (round(zz.rudder_deg), round(zz.switch_deg))
        kw = {}
        if pair == (10, 10) and speed:
            kw["zigzag_10"] = zz
        elif pair == (20, 20):
            kw["zigzag_20"] = zz
        if pair == (10, 10):  # IMO allows the initial turning figure from the 10/10 zig-zag
            kw["initial"] = init
        imo = imo_check(L=L, speed=v_imo, **kw)
    out["imo"] = imo
    out["notes"] = notes + (list(init.notes) if init is not None else [])
    return out


_UNIT_SUFFIXES = (("_deg", "deg"), ("_mps", "m/s"), ("_m", "m"), ("_s", "s"), ("_L", "L"))


@dataclass(frozen=True, repr=False)
class Metrics:
    """The IMO figures of one track (what `track_metrics` returns), for notebooks and scripts:
    ``m["tactical_diameter_L"]``, ``m.to_dict()`` (JSON-ready), ``m.to_frame()`` (one row per figure
    with its unit), ``m.imo`` (criterion -> value, limit, pass)."""
    figures: dict

    def __getitem__(self, key):
        return self.figures[key]

    def get(self, key, default=None):
        return self.figures.get(key, default)

    @property
    def imo(self) -> dict:
        return self.figures.get("imo", {})

    def to_dict(self) -> dict:
        return dict(self.figures)

    def to_frame(self) -> pd.DataFrame:
        """One row per figure (index: name): value, unit; list figures (overshoots) one row per item."""
        rows = []
        for k, v in self.figures.items():
            if k in ("imo", "notes") or isinstance(v, (str, bool)) or v is None and not k.endswith(("_L", "_m", "_s")):
                continue
            unit = next((u for suf, u in _UNIT_SUFFIXES if k.endswith(suf)), "")
            if isinstance(v, (list, tuple)):
                rows += [{"name": f"{k}[{i}]", "value": x, "unit": unit} for i, x in enumerate(v)]
            else:
                rows.append({"name": k, "value": v, "unit": unit})
        return pd.DataFrame(rows, columns=["name", "value", "unit"]).set_index("name")

    def __repr__(self) -> str:
        f = self.figures
        kind = f.get("manoeuvre", "?")
        if kind == "turning":
            body = ", ".join(f"{n} {f[k]:.3f} L" for n, k in (("advance", "advance_L"), ("transfer", "transfer_L"),
                                                             ("tactical diameter", "tactical_diameter_L"))
                             if f.get(k) is not None)
        elif kind == "zigzag":
            body = f"{f.get('rudder_deg', 0):g}/{f.get('switch_deg', 0):g}, overshoots " + ", ".join(
                f"{x:.2f}" for x in f.get("overshoot_deg", [])) + " deg"
        else:
            body = "; ".join(f.get("notes", []))
        imo = self.imo
        verdict = "" if not imo else ("; IMO pass" if all(c.get("pass") for c in imo.values()) else "; IMO FAIL")
        return f"Metrics({kind}: {body}{verdict})"

    def _repr_html_(self) -> str:
        return f"<p>{self.__repr__()}</p>" + self.to_frame().to_html()
