"""The added masses as an explicit choice, and the regularisation of fits to measured tracks.

On measured tracks the differentiated accelerations carry noise that also sits in the right-hand
side m udot, m vdot, I_z rdot, so least squares pulls the added-mass coefficients towards the
trivial balance (Xudot ~ +m: "errors in variables") and the fitted model diverges; and the cubic
hull terms, fitted inside the small envelope of a few zig-zags, may be weakly determined.  The
added masses (`FitSettings.added_mass`):

* ``fit``   -- from the data alone;
* ``prior`` -- fixed at the empirical estimates from the main particulars (engine/ship/priors.py:
  Clarke et al. 1983, Soeding 1982);
* ``file``  -- fixed from an earlier fit or any coefficient file;
* ``ridge`` -- fitted with a Tikhonov penalty w (x_s - x_s,prior)^2 on the column-scaled
  coefficients, centred on the estimates (not on zero), weight w given or chosen (below);
* ``auto``  -- ``ridge`` when a track is measured (engine/kinematics/measured.py), else ``fit``.

The ridge factor of the whole hull (`FitSettings.ridge`, None = auto) is chosen for measured
tracks the same way, jointly with w.

Choice by cross-validation of the *simulation* error. For each candidate (w, k) of a grid: fit on
all tracks but one, predict the held-out track -- its manoeuvre at its measured condition, closed
loop, aligned at the execute (engine/condition.py; a track that is no turning circle or zig-zag is
replayed with its measured rudder and rps instead) -- and score the normalised RMS error of psi, r,
u, v (a diverged simulation scores 10); the mean over the held-out tracks is the candidate's score
(one track: in-sample). A candidate whose fit on all tracks diverges on a standard manoeuvre (35 deg
turns, 10/10 and 20/20 zig-zags, both sides, as `predict` runs them, at the tracks' measured
condition and at the ship file's; a turn must also reach 180 deg towards its rudder with a positive
tactical diameter) or on a track's own manoeuvre at its measured condition is not eligible. The
eligible candidate with the lowest score is the reference; of the candidates within one standard
error of it (over the held-out tracks) the least regularised is taken (smallest k, then smallest w):
the regularisation biases what the cross-validation cannot see -- the extrapolation to large drift,
e.g. a turning circle from zig-zags -- so it is used only as far as it measurably helps.  A residual
criterion (GCV, L-curve) cannot be used: the errors-in-variables bias *lowers* the equation
residual, so it would always choose the free fit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import columns as C
from ..errors import InputError, warn
from .data import TRACK_COL
from .terms import parse_term

#: added-mass penalty weights tried (0 = free, inf = fixed at the prior)
WEIGHTS = (0.0, 1e-2, 0.1, 1.0, 10.0, math.inf)
#: hull ridge factors tried for measured tracks
RIDGES = (0.0, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1)
DIVERGED_SCORE = 10.0
ADDED_MASS_TERMS = ("Xudot", "Yvdot", "Nrdot")
SOURCE = "empirical estimates from the main particulars (Clarke et al. 1983, Soeding 1982)"


@dataclass(frozen=True)
class Regularisation:
    mode: str                           # added masses: fit | prior | ridge | file
    ridge: float                        # hull ridge factor used
    words: str = ""                     # added masses, in words (summary, provenance)
    ridge_words: str = ""
    fixed: dict = field(default_factory=dict)   # name -> SI value fixed
    prior: dict | None = None           # name -> (SI value, weight) penalised
    values: dict = field(default_factory=dict)  # the prior / file values used, SI
    weight: float | None = None
    scores: tuple = ()                  # ((weight, ridge, score), ...) of the cross-validation


def _members(terms) -> dict:
    """{canonical name: the set's spelling} of the added-mass terms in the set."""
    out = {}
    for t in terms:
        if t.acceleration is not None and t.equation + t.acceleration in ADDED_MASS_TERMS:
            out[t.equation + t.acceleration] = t.name
    return out


def _from_file(path) -> dict:
    from ..io.coeffile import load_fit

    co = {parse_term(n).key: v for n, v in load_fit(path).coefficients}
    out = {n: co[parse_term(n).key] for n in ADDED_MASS_TERMS if parse_term(n).key in co}
    if not out:
        raise InputError(f"{path}: no added-mass coefficients (Xudot, Yvdot, Nrdot) in this coefficient file")
    return out


def _w(w: float) -> str:
    return "fixed" if math.isinf(w) else f"{w:g}"


def resolve(settings, ship, terms, data, fixed: dict, *, tracks=(), progress=None) -> Regularisation:
    """The added-mass treatment and the hull ridge factor of a fit (module docstring)."""
    measured = dict(data.attrs.get("measured", ()))
    mode = settings.added_mass
    auto_words = ""
    if mode == "auto":
        mode = "file" if settings.added_mass_file else ("ridge" if measured else "fit")
        auto_words = "auto: measured tracks; " if measured else "auto: clean tracks; "
    members = {k: v for k, v in _members(terms).items() if v not in fixed}
    if not members:
        mode = "fit"
    ridges = ((float(settings.ridge),) if settings.ridge is not None else (RIDGES if measured else (0.0,)))
    # the added-mass candidates: {weight: (fixed values, prior dict)}
    pri, values, words = {}, {}, ""
    if mode in ("prior", "ridge"):
        from ..ship.priors import added_mass_priors

        pri = {members[k]: v for k, v in added_mass_priors(ship).items() if k in members}
        values = pri
    if mode == "fit":
        weights = (0.0,)
        words = "fitted from the data" if members else "none in the set (or all fixed)"
    elif mode == "file":
        values = {members[k]: v for k, v in _from_file(settings.added_mass_file).items() if k in members}
        weights = (math.inf,)
        words = f"fixed from {Path(settings.added_mass_file).name}"
    elif mode == "prior":
        weights = (math.inf,)
        words = f"fixed at the {SOURCE}"
    else:
        weights = (float(settings.added_mass_weight),) if settings.added_mass_weight is not None else WEIGHTS
    candidates = [(w, k) for w in weights for k in ridges]
    scores = ()
    if len(candidates) > 1:
        scores = tuple(cross_validate(settings, ship, terms, data, fixed, values, candidates, tracks, progress))
        eligible = [s for s in scores if math.isfinite(s[2])]
        if not eligible:
            warn("every regularisation tried gives a set that diverges on a standard manoeuvre or on a track's own "
                 "manoeuvre: the strongest is used; add tracks with larger rudder angles or drift, or reduce the term set")
            w, k = max(candidates, key=lambda c: (c[0], c[1]))
        else:
            best = min(eligible, key=lambda s: (s[2], -s[0], -s[1]))
            # the least regularised candidate within one standard error of the best: the
            # regularisation biases what the cross-validation cannot see (the extrapolation to
            # large drift, e.g. a turning circle from zig-zags), so it is used only where it helps
            near = [c for c in eligible if c[2] <= best[2] + best[3]]
            w, k = min(near, key=lambda c: (c[1], c[0]))[:2]
    else:
        w, k = candidates[0]
    n_tr = len(set(data[TRACK_COL])) if TRACK_COL in data else 1
    how = (f"leave-one-track-out prediction error over {n_tr} tracks" if n_tr > 1 else "in-sample prediction error (1 track)")
    shown = "; ".join(f"w {_w(a)}, k {b:g}: {'diverges' if not math.isfinite(c) else format(c, '.3g')}"
                      for a, b, c, _ in scores)
    chosen = f" chosen by {how}, among sets stable on the standard manoeuvres [{shown}]" if scores else ""
    ridge_words = (f"{k:g} (given)" if settings.ridge is not None else
                   f"{k:g}{' (auto: clean tracks)' if not measured else ''}") + (chosen if len(ridges) > 1 else "")
    out_fixed, prior = {}, None
    if mode == "file" or math.isinf(w):
        out_fixed = dict(values)
        if mode == "ridge":
            mode = "prior"
            words = f"fixed at the {SOURCE} (weight chosen: fixed)"
    elif mode == "ridge":
        if w > 0:
            prior = {n: (v, w) for n, v in values.items()}
            words = f"penalised toward the {SOURCE} with weight {w:g}" + (" (given)" if len(weights) == 1 else "")
        else:
            words = "fitted from the data (penalty weight chosen: 0)"
            mode = "fit"
    if values and mode != "fit":
        words += ": " + ", ".join(f"{n} = {v:.4g}" for n, v in values.items())
    if len(weights) > 1:
        words += chosen
    return Regularisation(mode, float(k), auto_words + words, ridge_words, out_fixed, prior, values, w,
                          scores)


def _coefficients(eqs, extra: dict) -> dict:
    co = dict(extra)
    for e in eqs:
        co.update(zip(e.names, e.values))
        co.update(e.fixed)
    return co


def cross_validate(settings, ship, terms, data, fixed, values, candidates, tracks, progress=None) -> list:
    """[(weight, ridge, mean normalised replay error or inf if not eligible)] (module docstring)."""
    from .fit import equation_systems, reduced_systems, solve_systems

    track_ids = sorted(set(data[TRACK_COL])) if TRACK_COL in data else [0]
    by_id = {i: tr for i, tr in enumerate(tracks)} if tracks else {}
    folds = [i for i in track_ids if i in by_id]
    if not folds:
        raise InputError("the regularisation is chosen by replaying the tracks: pass the tracks with the data, "
                         "or give added_mass_weight and ridge")
    tid = data[TRACK_COL].to_numpy() if TRACK_COL in data else np.zeros(len(data), int)
    # every solve below is on whole tracks: each track's rows compressed once (QR) to a few rows
    # with the same least-squares solution (`reduced_systems`)
    free = equation_systems(data, ship, terms, settings, fixed)
    both = free + (equation_systems(data, ship, terms, settings, {**fixed, **values}) if values else [])
    reduced, tid_red = reduced_systems(both, tid)        # one call: one block size, one row mask
    systems_free, systems_fixed = reduced[:len(free)], (reduced[len(free):] or reduced[:len(free)])
    # a column of a frame with attrs deep-copies them on every lookup: the replays read a plain frame
    plain = data.copy(deep=False)
    plain.attrs = {}
    conditions = _conditions([by_id[i] for i in folds], ship)
    conditions_of = {i: _condition(by_id[i], ship) for i in folds}
    out = []
    n_jobs, done = len(candidates) * (len(folds) + 1), 0

    def solve(w, k, rows):
        st = replace(settings, ridge=k)
        if math.isinf(w):
            return _coefficients(solve_systems(systems_fixed, st, rows), values)
        prior = {n: (v, w) for n, v in values.items()} if w > 0 else None
        return _coefficients(solve_systems(systems_free, st, rows, prior=prior), {})

    for w, k in candidates:
        full = solve(w, k, None)
        done += 1
        bad = diverging_manoeuvres(full, ship, settings.xg, conditions, first=True)
        if bad:
            out.append((w, k, math.inf, math.inf))
            done += len(folds)
            if progress is not None:
                progress(done / n_jobs, f"w {_w(w)}, k {k:g}: diverges ({bad[0]})")
            continue
        errs = []
        for i in folds:
            co = full if len(folds) == 1 else solve(w, k, tid_red != i)
            errs.append(prediction_error(co, by_id[i], plain.loc[tid == i], ship, settings.xg, conditions_of.get(i)))
            done += 1
            if progress is not None:
                progress(done / n_jobs, f"w {_w(w)}, k {k:g}: replayed {by_id[i].name}")
        se = float(np.std(errs, ddof=1) / math.sqrt(len(errs))) if len(errs) > 1 else 0.0
        out.append((w, k, float(np.mean(errs)), se))
    return out


def _condition(track, ship):
    from ..condition import measured_condition

    try:
        return measured_condition(track, ship)
    except InputError:
        return None


def _conditions(tracks, ship) -> list:
    """(label, manoeuvre, speed, rps, rudder rate) to check a candidate on: the standard manoeuvres at
    the tracks' median measured speed and rps, and each track's own manoeuvre at its condition."""
    from ..condition import measured_condition
    from ..sim import TurningCircle, ZigZag

    own, speeds, rpss = [], [], []
    for tr in tracks:
        try:
            c = measured_condition(tr, ship)
        except InputError:
            continue
        own.append((f"{tr.name} at its measured condition", c.manoeuvre, c.speed, c.rps, c.rudder_rate))
        speeds.append(c.speed)
        rpss.append(c.rps)
    speed = float(np.median(speeds)) if speeds else ship.approach_speed
    rps = float(np.median(rpss)) if rpss else None
    # as `predict` runs them by default (turns to 720 deg, zig-zags to the 5th reversal), at the
    # tracks' measured condition and at the ship file's (its approach speed, rps trimmed for it)
    mans = (("35 deg turn to starboard", TurningCircle(35, "starboard")), ("35 deg turn to port", TurningCircle(35, "port")),
            ("10/10 zig-zag to starboard", ZigZag(10, first="starboard")), ("10/10 zig-zag to port", ZigZag(10, first="port")),
            ("20/20 zig-zag to starboard", ZigZag(20, first="starboard")), ("20/20 zig-zag to port", ZigZag(20, first="port")))
    std = [(f"{lab} at the tracks' condition", man, speed, rps, None) for lab, man in mans]
    if ship.hull is not None:
        std += [(f"{lab} at the ship file's condition", man, None, None, None) for lab, man in mans]
    return std + own


def diverging_manoeuvres(coefficients: dict, ship, xg: bool, conditions, first: bool = False) -> list:
    """Labels of the conditions (`_conditions`) on which the set diverges (or is unphysical); with
    first=True only the first one (what eligibility needs: the remaining simulations are skipped)."""
    from ..sim import FittedModel, TurningCircle, simulate

    try:
        model = FittedModel(ship, tuple(coefficients.items()), xg=xg)
    except InputError as e:
        return [f"unphysical: {e}"]
    bad = []
    for label, man, speed, rps, rate in conditions:
        try:
            res = simulate(ship, man, model=model, speed=speed, rps=rps, rudder_rate=rate)
        except InputError as e:
            bad.append(f"{label}: {e}")
            if first:
                break
            continue
        if res.diverged:
            bad.append(label)
        elif isinstance(man, TurningCircle) and not _turns_the_right_way(res.track, ship):
            bad.append(f"{label}: does not turn through 180 deg to its rudder side")
        if first and bad:
            break
    return bad


def _turns_the_right_way(track, ship) -> bool:
    """A turning circle must reach 180 deg of heading change towards its rudder, with a positive
    tactical diameter (a set may stay bounded and still turn the wrong way or spiral in)."""
    from ..metrics import turning_metrics

    try:
        td = turning_metrics(track.data, ship.L).tactical_diameter_L
    except (InputError, ValueError, IndexError):
        return False
    return td is not None and td > 0


def prediction_error(coefficients: dict, track, rows, ship, xg: bool, cond=None) -> float:
    """Normalised RMS error of psi, r, u, v of the held-out track predicted by the set: its manoeuvre at
    its measured condition (closed loop, aligned at the execute: what the IMO figures measure), or a
    replay of its rudder and rps when it is no turning circle or zig-zag; DIVERGED_SCORE when the
    set is unphysical or the simulation diverges."""
    if cond is None:
        return replay_error(coefficients, track, rows, ship, xg)
    from ..sim import FittedModel, default_dt, simulate

    try:
        model = FittedModel(ship, tuple(coefficients.items()), xg=xg)
        t = rows[C.T].to_numpy()
        # a turn ending in a pull-out is the manoeuvre only up to the rudder release
        t_end = float(t[-1]) if cond.end_time is None else min(float(t[-1]), cond.end_time)
        res = simulate(ship, cond.manoeuvre, model=model, speed=cond.speed, rps=cond.rps, rudder_rate=cond.rudder_rate,
                       duration=max(t_end - cond.execute_time, 1e-3), dt=default_dt(ship, cond.speed))
    except InputError:
        return DIVERGED_SCORE
    if res.diverged:
        return DIVERGED_SCORE
    sim = res.track.data
    sel = (t >= cond.execute_time) & (t <= t_end + 1e-9)
    psi_e = float(np.interp(cond.execute_time, t, np.unwrap(rows[C.PSI].to_numpy())))
    return _score(rows.loc[sel], sim[C.T].to_numpy() + cond.execute_time, sim, psi_offset=psi_e)


def _score(rows, tt, sim, psi_offset=0.0) -> float:
    """Mean over psi, r, u, v of RMS(simulated - measured) / a scale of the measured signal."""
    t = rows[C.T].to_numpy()
    score = []
    for col in (C.PSI, C.R, C.U, C.V):
        meas = np.unwrap(rows[col].to_numpy()) if col == C.PSI else rows[col].to_numpy()
        pred = np.interp(t, tt, sim[col].to_numpy() + (psi_offset if col == C.PSI else 0.0))
        if col == C.PSI:
            scale = max(float(np.ptp(meas)), math.radians(1.0))
        elif col == C.U:
            scale = max(float(np.mean(np.abs(meas))), 1e-6)
        else:
            scale = max(float(np.max(np.abs(meas))), 1e-6 if col == C.R else 0.05 * float(np.mean(np.abs(rows[C.U]))))
        score.append(math.sqrt(float(np.mean((pred - meas) ** 2))) / scale)
    return min(float(np.mean(score)), DIVERGED_SCORE)


def replay_error(coefficients: dict, track, rows, ship, xg: bool) -> float:
    """Normalised RMS error of psi, r, u, v of a replay of the track's rudder and rps with the set,
    against the track's (smoothed) kinematics `rows`; DIVERGED_SCORE if the set is unphysical or
    the replay diverges."""
    from ..sim import FittedModel, Schedule, replay_schedule, simulate

    try:
        model = FittedModel(ship, tuple(coefficients.items()), xg=xg)
        sched, _ = replay_schedule(track)
    except InputError:
        return DIVERGED_SCORE
    t = rows[C.T].to_numpy()
    d0 = rows.iloc[0]
    init = (float(d0[C.X]), float(d0[C.Y]), float(d0[C.PSI]), float(d0[C.U]), float(d0[C.V]), float(d0[C.R]))
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    start, end = float(t[0]), float(t[-1])
    ts, ds, ns = (np.asarray(a, float) for a in (sched.t, sched.delta, sched.n))
    if end - start <= 0 or ts[0] > start + 1e-9 or ts[-1] < end - 1e-9:
        return DIVERGED_SCORE
    inner = (ts > start + 1e-9) & (ts < end - 1e-9)
    grid = np.concatenate([[start], ts[inner], [end]])          # the schedule from the first compared row
    sched = Schedule(tuple(grid), tuple(np.interp(grid, ts, ds)), tuple(np.interp(grid, ts, ns)))
    try:
        res = simulate(ship, sched, model=model, initial=init, dt=dt, duration=end - start)
    except InputError:
        return DIVERGED_SCORE
    if res.diverged:
        return DIVERGED_SCORE
    return _score(rows, res.track.data[C.T].to_numpy(), res.track.data)
