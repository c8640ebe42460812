"""Output-error refinement of a fitted coefficient set: after the SVD fit (equation error: forces
from differentiated kinematics), minimise the error of the *simulated* motion against the measured
tracks, replaying the measured rudder and rps (docs/identification.md#output-error-refinement).

Multiple shooting: every track is cut into segments of ``segment`` seconds (default ``lengths`` = 7
L/U, the time to sail seven ship lengths at the data's median speed; several lengths cut every track
once per length, all segments in one objective); each segment is simulated from the measured state
(psi, u, v, r) at its start with the measured rudder angle and rps, so an error early in a track
does not carry into the rest of it and a model that would drift away on a whole-track replay can
still be corrected.  The objective is

    J(p) = mean over the samples of every segment set and (psi, r, v, u) of
           (simulated - measured)^2 / scale^2  +  mu * mean(p^2)

with scale = the spread of each signal over the data (standard deviation, with floors: 0.5 deg,
1 % of the approach speed, 1 % of U/L), p_j = (c_j - c_j,SVD) / s_j the change of coefficient j
relative to its SVD value (s_j = max(|c_j,SVD|, 1e-3 in primed units)) or factor - 1 for the
rudder/propeller factors (engine/factors.py), and mu (``weight``) the Tikhonov weight that keeps
the solution near the SVD one: mu = 1e-2 (the default) means a 100 % change of every parameter
costs as much as an RMS simulation error of 10 % of each signal's spread.  The added masses (the
mass matrix) are kept.

Numerics: the segment simulation is compiled (numba, GIL released) and uses the one kernel of
engine/sim/kernel.py (RK4 at the data step, the rudder interpolated between samples).  The
Jacobian comes from the forward sensitivities integrated along the same RK4 steps
(engine/refine/shooting.py: the hull forces are linear in the coefficients, F_N in the rudder
factor), the segments shared among threads; other factors get forward-difference columns.
scipy's MINPACK Levenberg-Marquardt (least_squares, method 'lm') solves: its QR of the tall
Jacobian is cheaper than the trust-region solvers' SVD or LSMR (measured: 6.8 s against 18 and
11.6 s on the 10 HSVA zig-zags under load).  A segment that diverges (the kernel's divergence
limits) contributes a fixed penalty for its remaining samples and is reported with its time.
Terms added: Yuu, Nuu (asymmetry) unless the set has them or is in the MMG form.

Acceptance: the refined set is returned only if it lowers J and none of the standard manoeuvres
(35 deg turns, 10/10 and 20/20 zig-zags, both sides, at the first track's measured condition and
at the ship file's) diverges with it; otherwise the SVD set is returned with the reason (a warning).
The same manoeuvres with the SVD set give the shifts (`RefineResult.shifts`, provenance 'shifts'):
how far the refinement moved each tactical diameter and overshoot, and how much of that manoeuvre
lies outside the fitted envelope; a large move there (SHIFT_TD, SHIFT_OVERSHOOT_DEG) is a warning.
"""
from __future__ import annotations

import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from .. import columns as C
from ..errors import InputError, warn
from ..factors import FACTORS, apply_factors, check_factors
from .settings import SIGNALS, RefineSettings
from .shooting import PENALTY, shoot, shoot_sensitivity


@dataclass(frozen=True)
class TrackError:
    """Multiple-shooting error of one track: RMS per signal (SIGNALS units) before and after."""
    track: str
    segments: int
    before: dict
    after: dict
    diverged_before: tuple = ()     # ((segment start, time of divergence) s, ...) of segments that diverged
    diverged_after: tuple = ()


@dataclass(frozen=True, repr=False)
class RefineResult:
    """What the refinement did: `fit` is the refined set if accepted, else the SVD set."""
    fit: object                     # FitResult
    accepted: bool
    status: str                     # 'accepted' | 'rejected' | 'no improvement' | 'not converged' | 'skipped'
    reason: str
    tracks: tuple                   # TrackError
    cost_before: float
    cost_after: float
    evaluations: int
    seconds: float
    changes: tuple                  # ((name, SVD value, refined value), ...) SI / factor
    checks: tuple = ()              # ((manoeuvre, diverged: bool, note), ...)
    shifts: tuple = ()              # Shift: standard-manoeuvre figures, SVD set -> refined set

    def to_frame(self):
        import pandas as pd

        rows = []
        for te in self.tracks:
            for (sig, unit) in SIGNALS:
                rows.append({"track": te.track, "signal": f"{sig} ({unit})", "before": te.before[sig],
                             "after": te.after[sig]})
        return pd.DataFrame(rows)

    def summary(self) -> str:
        lines = [f"refinement {self.status}" + (f": {self.reason}" if self.reason else "") +
                 f" (objective {self.cost_before:.4g} -> {self.cost_after:.4g}, {self.evaluations} evaluations, "
                 f"{self.seconds:.1f} s)"]
        lines.append("  multiple-shooting RMS per track, before -> after: " +
                     ", ".join(f"{s} {u}" for s, u in SIGNALS))
        for te in self.tracks:
            cells = "  ".join(f"{te.before[s]:.3g}->{te.after[s]:.3g}" for s, _ in SIGNALS)
            div = ""
            if te.diverged_before or te.diverged_after:
                def when(ts):
                    return ", ".join(f"{a:.4g} s (diverged at {b:.4g} s)" for a, b in ts[:3]) + (
                        " ..." if len(ts) > 3 else "")
                div = (f"  diverged segments {len(te.diverged_before)} -> {len(te.diverged_after)} of {te.segments}"
                       + (f"; before: segments starting at {when(te.diverged_before)}" if te.diverged_before else "")
                       + (f"; after: {when(te.diverged_after)}" if te.diverged_after else "")
                       + "; RMS over the samples before divergence")
            lines.append(f"  {te.track:<32} {cells}{div}")
        fac = [c for c in self.changes if c[0] in FACTORS]
        if fac:
            lines.append("  factors: " + ", ".join(f"{n} {a:.4g}" for n, _, a in fac))
        if self.shifts:
            lines.append("  standard manoeuvres, SVD set -> refined set (* = moved where the data do not reach):")
            lines += [f"  {'*' if sh.large else ' '} {sh.words()}" for sh in self.shifts]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (f"RefineResult({self.status}; objective {self.cost_before:.4g} -> {self.cost_after:.4g}; "
                f"{len(self.tracks)} tracks)")


# --------------------------------------------------------------------------- the problem
@dataclass(frozen=True)
class _Problem:
    ship: object
    result: object                 # the SVD FitResult
    names: tuple                   # refined coefficient names, then factor names
    base: np.ndarray               # SVD values (SI; factors 1)
    scale: np.ndarray              # s_j
    arrays: tuple                  # t, psi, u, v, r, delta, n (concatenated tracks)
    seg_a: np.ndarray
    seg_b: np.ndarray
    seg_track: np.ndarray
    track_names: tuple
    starts: np.ndarray             # first sample of each track
    scales: np.ndarray             # (4,) spreads: psi rad, r rad/s, v m/s, u m/s
    sqrt_w: np.ndarray             # (4,) square roots of the signal weights
    U_ref: float
    weight: float
    n_coef: int
    kernel_index: tuple = ()       # index of each refined coefficient among the kernel's terms

    def model(self, p):
        from ..sim.models import FittedModel

        vals = self.base + self.scale * p
        coeffs = dict(self.result.coefficients)
        coeffs.update(zip(self.names[:self.n_coef], vals[:self.n_coef]))
        factors = dict(self.result.factors)
        factors.update(zip(self.names[self.n_coef:], vals[self.n_coef:]))
        factors = {k: min(max(v, 0.2), 5.0) for k, v in factors.items()}
        ship = apply_factors(self.ship, factors)
        return FittedModel(ship, tuple(coeffs.items()), xg=self.result.xg), vals, factors

    def simulate(self, p):
        """(residual matrix (N, 4), divergence time per segment)."""
        try:
            km = self.model(p)[0].kernel_model()
        except InputError:                   # an unphysical step (e.g. non-finite): all penalty
            N = self.arrays[0].size
            return np.full((N, 4), PENALTY), np.full(self.seg_a.size, np.nan)
        N = self.arrays[0].size
        res = np.zeros((N, 4))
        fail = np.empty(self.seg_a.size)
        shoot(km, *self.arrays, self.seg_a, self.seg_b, self.scales, self.U_ref, res, fail)
        return res, fail

    def sensitivities(self, p, pool):
        """(residual matrix, divergence times, d residual / d p (N, 4, P) or None) with the forward
        sensitivities of the compiled shooting for the coefficients and the rudder-force factor; the
        columns of other factors are left NaN (forward differences fill them).  The segments are
        shared among the pool's threads (disjoint rows)."""
        try:
            km = self.model(p)[0].kernel_model()
        except InputError:
            N = self.arrays[0].size
            return np.full((N, 4), PENALTY), np.full(self.seg_a.size, np.nan), None
        N = self.arrays[0].size
        P = len(self.names)
        kernel_index = self.kernel_index
        cols = np.array(kernel_index, np.int64)
        fac = list(self.names[self.n_coef:])
        rud = "rudder_force" in fac
        c_rud = self.model(p)[2].get("rudder_force", 1.0) if rud else 1.0
        res = np.zeros((N, 4))
        fail = np.empty(self.seg_a.size)
        width = cols.size + (1 if rud else 0)
        sens = np.zeros((N, 4, width))
        L = float(self.ship.L)
        parts = np.array_split(np.arange(self.seg_a.size), max(1, min(pool._max_workers, self.seg_a.size)))

        def run(idx):
            if idx.size:
                f = np.empty(idx.size)
                shoot_sensitivity(km, *self.arrays, self.seg_a[idx], self.seg_b[idx], self.scales, self.U_ref, L,
                                  cols, rud, c_rud, res, f, sens)
                fail[idx] = f

        list(pool.map(run, parts))
        full = np.full((N, 4, P), np.nan)
        full[:, :, :cols.size] = sens[:, :, :cols.size] * self.scale[:cols.size]
        if rud:
            j = self.n_coef + fac.index("rudder_force")
            full[:, :, j] = sens[:, :, -1] * self.scale[j]
        return res, fail, full

    def vector(self, p, res):
        nr = res.size
        reg = math.sqrt(self.weight / max(p.size, 1)) * p
        return np.concatenate([(res * self.sqrt_w).ravel() / math.sqrt(nr), reg])


def _segments(t, track, seg_s):
    """Segment index pairs (a, b) per track: cut every seg_s seconds; a last piece shorter than half a
    segment joins the one before."""
    a_list, b_list, k_list, starts = [], [], [], []
    for k in np.unique(track):
        idx = np.flatnonzero(track == k)
        lo, hi = int(idx[0]), int(idx[-1])
        starts.append(lo)
        dt = float(np.median(np.diff(t[idx]))) if idx.size > 1 else 1.0
        step = max(int(round(seg_s / dt)), 2)
        cuts = list(range(lo, hi, step)) + [hi]
        if len(cuts) > 2 and cuts[-1] - cuts[-2] < step // 2:
            cuts.pop(-2)
        for a, b in zip(cuts[:-1], cuts[1:]):
            if b > a:
                a_list.append(a)
                b_list.append(b)
                k_list.append(int(k))
    return np.array(a_list, np.int64), np.array(b_list, np.int64), np.array(k_list, np.int64), np.array(starts)


def segment_lengths(settings, L: float, U: float) -> tuple:
    """The multiple-shooting segment lengths (s): the settings' `segment` (one or several), else its
    `lengths` (ship lengths, default 7) sailed at speed U (m/s)."""
    seg = settings.segment
    if seg is None:
        return tuple(k * L / U for k in settings.lengths)
    return tuple(float(x) for x in seg) if isinstance(seg, (tuple, list)) else (float(seg),)


def _spread(x, floor):
    return max(float(np.std(x)), floor)


def _problem(result, tracks, ship, data, settings: RefineSettings) -> _Problem:
    from ..regression.data import TRACK_COL
    from ..regression.terms import is_mmg_form, nondimensional_factor, parse_term

    rho, L, d = ship.particulars.rho, ship.L, ship.particulars.d
    U0 = float(np.median(np.hypot(data[C.U].to_numpy(), data[C.V].to_numpy())))
    if not U0 > 0:
        raise InputError("refinement: the tracks have no forward speed")
    user_fixed = {k for k, _ in (dict(result.provenance).get("fixed") or ())}
    names, base, scale = [], [], []
    present = {parse_term(n).key: n for n, _ in result.coefficients}
    chosen = None
    if settings.terms is not None:
        chosen = set()
        for n in settings.terms:
            key = parse_term(n).key
            if key not in present or parse_term(n).acceleration is not None:
                raise InputError(f"refine terms: {n} is not a velocity coefficient of the set "
                                 f"'{result.set_name}'")
            chosen.add(present[key])
    for name, val in result.coefficients:
        term = parse_term(name)
        if term.acceleration is not None or name in user_fixed or (chosen is not None and name not in chosen):
            continue
        f = nondimensional_factor(term, rho, L, d, ship.approach_speed)
        names.append(name)
        base.append(float(val))
        scale.append(max(abs(float(val)), 1e-3 / abs(f)))
    # an MMG-form set stays one (its ship file has no asymmetry fields: --ship-out must still work)
    if settings.asymmetry and not is_mmg_form(result.names):
        for name in ("Yuu", "Nuu"):                      # start at 0: the SVD set without them
            if parse_term(name).key not in present:
                f = nondimensional_factor(parse_term(name), rho, L, d, ship.approach_speed)
                names.append(name)
                base.append(0.0)
                scale.append(1e-3 / abs(f))
    n_coef = len(names)
    prior = dict(result.factors)
    for fac in settings.factors:
        names.append(fac)
        base.append(prior.get(fac, 1.0))
        scale.append(1.0)
    if not names:
        raise InputError("refinement: the set has no velocity coefficient or factor to refine")
    t = data[C.T].to_numpy(float)
    trk = data[TRACK_COL].to_numpy()
    lengths = segment_lengths(settings, L, U0)
    dt_max = max((float(np.median(np.diff(t[trk == k]))) for k in np.unique(trk) if np.sum(trk == k) > 1),
                 default=0.0)
    if min(lengths) < 2.0 * dt_max:
        warn(f"refine segment {min(lengths):.4g} s is shorter than two samples of the data (step up to "
             f"{dt_max:.4g} s): segments of two samples are used")
    # one copy of the samples per segment length: each copy is cut with its own length, and the
    # shooting (which writes the residual of a sample once per copy) needs no other change
    N = t.size
    cut = [_segments(t, trk, seg_s) for seg_s in lengths]
    seg_a = np.concatenate([c[0] + i * N for i, c in enumerate(cut)])
    seg_b = np.concatenate([c[1] + i * N for i, c in enumerate(cut)])
    seg_k = np.concatenate([c[2] for c in cut])
    starts = cut[0][3]
    if seg_a.size == 0:
        raise InputError("refinement: the tracks are too short for one segment")
    psi = data[C.PSI].to_numpy(float)
    rel_psi = np.concatenate([psi[trk == k] - np.mean(psi[trk == k]) for k in np.unique(trk)])
    r_ = data[C.R].to_numpy(float)
    v_ = data[C.V].to_numpy(float)
    u_ = data[C.U].to_numpy(float)
    spreads = np.array([_spread(rel_psi, math.radians(0.5)), _spread(r_, 0.01 * U0 / L),
                        _spread(v_, 0.01 * U0), _spread(u_, 0.01 * U0)])
    weights = np.array([dict(settings.signals)[n] for n, _ in SIGNALS])
    arrays = tuple(np.ascontiguousarray(np.tile(a, len(lengths)), float) for a in
                   (t, psi, u_, v_, r_, data[C.DELTA].to_numpy(float), data[C.N_PROP].to_numpy(float)))
    names_t = tuple(data.attrs.get("tracks") or (tr.name for tr in tracks))
    velocity = [n for n, _ in result.coefficients if parse_term(n).acceleration is None]
    velocity += [n for n in names[:n_coef] if n not in velocity]           # terms the refinement adds
    kernel_index = tuple(velocity.index(n) for n in names[:n_coef])
    return _Problem(ship, result, tuple(names), np.array(base), np.array(scale), arrays, seg_a, seg_b, seg_k,
                    names_t, starts, spreads, np.sqrt(weights), U0, float(settings.weight), n_coef, kernel_index)


def _with_values(e, coeffs, added):
    """The SVD diagnostics of one equation with the refined values; terms the refinement added go
    with the fixed ones (the regression did not estimate them; provenance 'refine' names them)."""
    from ..regression.terms import parse_term

    extra = tuple((n, coeffs[n]) for n in added if parse_term(n).equation == e.equation)
    return replace(e, values=tuple(coeffs[n] for n in e.names),
                   fixed=tuple((n, coeffs.get(n, v)) for n, v in e.fixed) + extra)


def _jacobian(prob: _Problem, p, pool, eps=1e-4):
    """(objective vector, its Jacobian d/dp): the compiled forward sensitivities for the
    coefficients and the rudder-force factor, forward differences (threads) for other factors."""
    res, _, sens = prob.sensitivities(p, pool)
    f0 = prob.vector(p, res)
    nr = res.size
    P = p.size
    cols = np.empty((f0.size, P))
    reg = math.sqrt(prob.weight / max(P, 1))
    fd = list(range(P)) if sens is None else [j for j in range(P) if np.isnan(sens[0, 0, j])]
    if sens is not None:
        for j in range(P):
            if j not in fd:
                cols[:nr, j] = (sens[:, :, j] * prob.sqrt_w).ravel() / math.sqrt(nr)
                cols[nr:, j] = 0.0
                cols[nr + j, j] = reg

    def column(j):
        q = p.copy()
        hstep = eps * max(1.0, abs(q[j]))
        q[j] += hstep
        r2, _ = prob.simulate(q)
        cols[:, j] = (prob.vector(q, r2) - f0) / hstep

    list(pool.map(column, fd))
    return f0, cols


def _track_errors(prob: _Problem, res, fail) -> list:
    """Physical RMS per track and signal over the samples before any divergence (the penalty rows
    would only measure the penalty), and (start, divergence time) of each diverged segment."""
    out = []
    unit = (math.degrees(1.0), math.degrees(1.0), 1.0, 1.0)
    t = prob.arrays[0]
    for k, name in enumerate(prob.track_names):
        segs = np.flatnonzero(prob.seg_track == k)
        if segs.size == 0:
            continue
        rows = np.concatenate([np.arange(prob.seg_a[s] + 1, prob.seg_b[s] + 1) for s in segs])
        rows = rows[res[rows, 0] != PENALTY]
        rms = {sig: float(np.sqrt(np.mean(res[rows, j] ** 2)) * prob.scales[j] * unit[j]) if rows.size else math.nan
               for j, (sig, _) in enumerate(SIGNALS)}
        div = tuple((float(t[prob.seg_a[s]]), float(fail[s])) for s in segs if math.isfinite(fail[s]))
        out.append((name, int(segs.size), rms, div))
    return out


#: a refinement that moves a standard manoeuvre by more than this, where that manoeuvre is mostly
#: outside the fitted envelope, is warned about: half the 6 % asked of a turning prediction, and
#: the 1 deg asked of a zig-zag's first overshoot (docs/identification.md#output-error-refinement)
SHIFT_TD = 0.03
SHIFT_OVERSHOOT_DEG = 1.0
#: "mostly outside": more than this fraction of the manoeuvre's time outside the fitted envelope
SHIFT_OUTSIDE = 0.5


@dataclass(frozen=True)
class Shift:
    """How the refinement moved one figure of a standard manoeuvre (SVD set -> refined set)."""
    manoeuvre: str
    figure: str                     # 'tactical_diameter_L' | 'overshoot_1_deg' | 'overshoot_2_deg'
    svd: float
    refined: float
    outside: float                  # fraction of the refined prediction's time outside the envelope

    @property
    def change(self) -> float:
        """Relative change for a diameter, degrees for an overshoot."""
        return self.refined / self.svd - 1.0 if self.figure.endswith("_L") else self.refined - self.svd

    @property
    def large(self) -> bool:
        lim = SHIFT_TD if self.figure.endswith("_L") else SHIFT_OVERSHOOT_DEG
        return abs(self.change) > lim and self.outside > SHIFT_OUTSIDE

    def words(self) -> str:
        unit, ch = ("L", f"{100 * self.change:+.1f} %") if self.figure.endswith("_L") else ("deg", f"{self.change:+.2f} deg")
        name = {"tactical_diameter_L": "tactical diameter", "overshoot_1_deg": "first overshoot",
                "overshoot_2_deg": "second overshoot"}[self.figure]
        return (f"{self.manoeuvre}: {name} {self.svd:.3g} -> {self.refined:.3g} {unit} ({ch}; "
                f"{100 * self.outside:.0f} % of it outside the fitted envelope)")


def _standard_runs(fit_result, ship, tracks) -> dict:
    """label -> (diverged, note, figures, fraction outside the envelope) of the 35 deg turns and
    10/10, 20/20 zig-zags both sides with the set, at the condition of the first track whose condition
    can be measured (speed, rps) and at the ship file's (its approach speed, rps trimmed): the two a
    user predicts at.  Empty when neither exists (no measurable condition and no hull model to trim
    rps with)."""
    import warnings

    from ..condition import measured_condition
    from ..envelope import outside_fraction
    from ..metrics import track_metrics
    from ..sim import TurningCircle, ZigZag, predict

    conditions = []
    for tr in tracks:
        try:
            c = measured_condition(tr, ship)
        except InputError:
            continue
        conditions.append((c.speed, c.rps, f"at {c.speed:.4g} m/s, {c.rps:.4g} rps (measured)"))
        break
    if ship.hull is not None:       # without a hull model the file's rps cannot be trimmed
        conditions.append((None, None, "at the ship file's approach speed"))
    mans = [(f"35 deg turn to {s}", TurningCircle(35.0, s)) for s in ("starboard", "port")]
    mans += [(f"zig-zag {a}/{a} first to {s}", ZigZag(float(a), float(a), s)) for a in (10, 20)
             for s in ("starboard", "port")]
    out = {}
    for speed, rps, where in conditions:
        for label, man in mans:
            key = f"{label} {where}"
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    res = predict(fit_result, ship, man, speed=speed, rps=rps)
                except InputError as e:
                    out[key] = (True, str(e), {}, float("nan"))
                    continue
            if res.diverged:
                out[key] = (True, getattr(res, "reason", ""), {}, float("nan"))
                continue
            m = track_metrics(res.track, ship.L)
            figs = {}
            if m.get("tactical_diameter_L") is not None:
                figs["tactical_diameter_L"] = float(m["tactical_diameter_L"])
            for i, o in enumerate((m.get("overshoot_deg") or [])[:2]):
                figs[f"overshoot_{i + 1}_deg"] = float(o)
            out[key] = (False, "", figs, outside_fraction(res.track))
    return out


def _shifts(svd_runs: dict, refined_runs: dict) -> tuple:
    """Shift per figure of every standard manoeuvre that neither set diverges on."""
    out = []
    for key, (div, _, figs, outside) in refined_runs.items():
        b = svd_runs.get(key)
        if div or b is None or b[0]:
            continue
        for fig, val in figs.items():
            if fig in b[2] and (not fig.endswith("_L") or b[2][fig] > 0):
                out.append(Shift(key, fig, b[2][fig], val, outside))
    return tuple(out)


def refine(result, tracks: Sequence, ship, settings: RefineSettings = RefineSettings(), *, data=None,
           progress=None) -> RefineResult:
    """Output-error refinement of the SVD fit `result` on `tracks` (module docstring).

    data: the regression data of the fit (`regression_data` with the fit's settings; recomputed when
    None).  progress: optional callable(fraction, text).  Returns a RefineResult whose `fit` is the
    refined FitResult (coefficients and factors replaced, provenance 'refine') if accepted, else
    `result` with the attempt recorded under provenance 'refine_attempt' (coefficients and factors
    unchanged); a warning says why a refinement was not accepted.
    """
    from scipy.optimize import least_squares

    from ..regression.data import regression_data
    from ..regression.terms import nondimensional_factor, parse_term

    settings = settings.validated()
    t0 = time.perf_counter()
    if data is None:
        prov = dict(result.provenance)
        st = replace(result.settings, h=prov.get("h_s", result.settings.h))
        data = regression_data(list(tracks), ship, st)
    if "weight" in data and np.any(data["weight"].to_numpy() == 0):
        attrs = dict(data.attrs)
        keep = data["weight"].to_numpy() > 0
        data = data.loc[keep].reset_index(drop=True)
        data.attrs.update(attrs)
    prob = _problem(result, tracks, ship, data, settings)
    p0 = np.zeros(len(prob.names))
    try:
        prob.model(p0)[0].kernel_model()
    except InputError as e:            # e.g. a mass matrix that is not positive: no start to refine from
        reason = f"the SVD set cannot be simulated ({e}), so there is nothing to refine from"
        warn(f"refinement skipped: {reason}; the SVD set is kept")
        info = {"status": "skipped", "reason": reason}
        out_fit = replace(result, provenance=tuple(result.provenance) + (("refine_attempt", info),))
        if progress is not None:
            progress(1.0, "refinement skipped")
        return RefineResult(out_fit, False, "skipped", reason, (), math.nan, math.nan, 0,
                            time.perf_counter() - t0, ())
    res0, fail0 = prob.simulate(p0)
    f0 = prob.vector(p0, res0)
    cost0 = float(f0 @ f0)
    threads = settings.threads or os.cpu_count() or 1
    n_eval = [0]
    with ThreadPoolExecutor(max_workers=threads) as pool:
        def fun(p):
            res, _ = prob.simulate(p)
            n_eval[0] += 1
            if progress is not None:
                progress(min(n_eval[0] / settings.max_iter, 0.99), f"refining: evaluation {n_eval[0]}")
            return prob.vector(p, res)

        def jac(p):
            n_eval[0] += 1
            if progress is not None:
                progress(min(n_eval[0] / settings.max_iter, 0.99), f"refining: sensitivities {n_eval[0]}")
            return _jacobian(prob, p, pool)[1]

        sol = least_squares(fun, p0, jac=jac, method="lm", max_nfev=settings.max_iter, xtol=1e-6, ftol=1e-4,
                            gtol=1e-8)
    p1 = sol.x
    res1, fail1 = prob.simulate(p1)
    f1 = prob.vector(p1, res1)
    cost1 = float(f1 @ f1)
    before = _track_errors(prob, res0, fail0)
    after = _track_errors(prob, res1, fail1)
    tracks_err = tuple(TrackError(b[0], b[1], b[2], a[2], b[3], a[3]) for b, a in zip(before, after))
    _, vals, factors = prob.model(p1)
    changes = tuple((n, float(b), float(v)) for n, b, v in zip(prob.names, prob.base, vals))
    rho, L, d, U = ship.particulars.rho, ship.L, ship.particulars.d, ship.approach_speed
    new_coeffs = dict(result.coefficients)
    new_coeffs.update({n: float(v) for n, v in zip(prob.names[:prob.n_coef], vals[:prob.n_coef])})
    added = tuple(n for n in prob.names[:prob.n_coef] if n not in dict(result.coefficients))
    all_names = tuple(result.names) + added
    eqs = tuple(_with_values(e, new_coeffs, added) for e in result.equations)
    primed = tuple((n, new_coeffs[n] * nondimensional_factor(parse_term(n), rho, L, d, U)) for n in all_names)
    info = {"segment_s": segment_lengths(settings, ship.L, prob.U_ref),
            "segments": int(prob.seg_a.size), "weight": settings.weight, "factors_refined": tuple(settings.factors),
            "objective_before": cost0, "objective_after": cost1, "evaluations": n_eval[0],
            "solver": str(sol.message)[:200], "added_terms": added,
            "rms_before": {te.track: te.before for te in tracks_err},
            "rms_after": {te.track: te.after for te in tracks_err}}
    refined = replace(result, names=all_names, coefficients=tuple((n, new_coeffs[n]) for n in all_names),
                      nondimensional=primed, set_name=result.set_name + ("+" + ",".join(added) if added else ""),
                      equations=eqs, factors=check_factors({k: round(v, 12) for k, v in factors.items()}))
    checks: list = []
    shifts: tuple = ()
    status, reason = "accepted", ""
    if sol.status < 0:
        status, reason = "not converged", f"the solver failed: {sol.message}"
    elif sol.status == 0:           # MINPACK stopped at max_nfev: the result is not a minimum
        status, reason = "not converged", (f"the solver stopped at the evaluation limit ({settings.max_iter}, "
                                           "--refine-iterations) before converging; raise it to refine further")
    elif not cost1 < cost0:
        status, reason = "no improvement", f"the objective did not decrease ({cost0:.4g} -> {cost1:.4g})"
        if fail0.size and np.isfinite(fail0).all():
            reason += (f" -- every one of the {fail0.size} segments diverges with the SVD set, where the "
                       "objective is flat: the SVD set itself does not reproduce these tracks")
    elif settings.check:
        if progress is not None:
            progress(0.99, "refining: checking the standard manoeuvres")
        runs = _standard_runs(refined, ship, tracks)
        checks = [(k, v[0], v[1]) for k, v in runs.items()]
        bad = [c for c in checks if c[1]]
        if not runs:
            warn("the refined set's standard manoeuvres were not checked: no track has a measurable condition "
                 "(approach speed, rps) and the ship file has no hull model to trim rps with")
        if bad:
            status, reason = "rejected", "standard manoeuvre(s) diverge with the refined set: " + "; ".join(
                f"{c[0]}{' (' + c[2] + ')' if c[2] else ''}" for c in bad)
            bad_keys = {c[0] for c in bad}
            svd_bad = [k for k, v in _standard_runs(result, ship, tracks).items() if v[0] and k in bad_keys]
            if svd_bad:           # the fallback is no safer there: say so rather than imply it is
                reason += f"; the SVD set diverges on {len(svd_bad)} of them too ({'; '.join(svd_bad)})"
        else:
            shifts = _shifts(_standard_runs(result, ship, tracks), runs)
    accepted = status == "accepted"
    info.update(status=status, reason=reason, checks=tuple((c[0], c[1]) for c in checks),
                shifts=tuple((sh.manoeuvre, sh.figure, sh.svd, sh.refined, sh.outside) for sh in shifts))
    if accepted:
        out_fit = replace(refined, provenance=tuple(result.provenance) + (("refine", info),))
        large = [sh for sh in shifts if sh.large]
        if large:
            warn("the refinement moved predictions that lie mostly outside the fitted data, where nothing "
                 "in the fit says whether the refined or the SVD set is right: " + "; ".join(
                     sh.words() for sh in large[:4]) + (f" (and {len(large) - 4} more)" if len(large) > 4 else "")
                 + ". A trial there decides it (shipid advise --target turning:35:port|starboard ranks "
                 "the candidates); the SVD set is in the fit without --refine.")
    else:
        warn(f"refinement {status}: {reason}; the SVD set is kept")
        # the SVD set, with the attempt on record (its coefficients and factors are untouched)
        out_fit = replace(result, provenance=tuple(result.provenance) + (("refine_attempt", info),))
    if progress is not None:
        progress(1.0, f"refinement {status}")
    return RefineResult(out_fit, accepted, status, reason, tracks_err, cost0, cost1, n_eval[0],
                        time.perf_counter() - t0, changes, tuple(checks), shifts)
