"""The added masses Xudot, Yvdot, Nrdot as an explicit choice (`FitSettings.added_mass`).

On measured tracks the differentiated accelerations carry noise that also sits in the right-hand
side m udot, m vdot, I_z rdot, so least squares pulls the added-mass coefficients towards the
trivial balance (Xudot ~ +m: "errors in variables"), and the fitted model diverges.  The remedy is
outside information, here the empirical estimates from the main particulars
(engine/ship/priors.py: Clarke et al. 1983, Soeding 1982):

* ``fit``   -- from the data alone;
* ``prior`` -- fixed at the estimates;
* ``file``  -- fixed from an earlier fit or any coefficient file;
* ``ridge`` -- fitted with a Tikhonov penalty w (x_s - x_s,prior)^2 on the column-scaled
  coefficients (centred on the estimates, not on zero).  The weight w is given, or chosen by
  leave-one-track-out cross-validation of the *simulation* error: for each w of a grid (0 = free
  ... fixed at the prior), fit on all tracks but one, replay the held-out track's measured rudder
  and rps from its first state, and score the normalised RMS error of psi, r, u, v (a diverged
  replay scores 10); the weight with the lowest mean score is taken (ties: the larger weight).  A
  residual criterion (GCV, L-curve) cannot be used: the errors-in-variables bias *lowers* the
  equation residual, so it would always choose the free fit.  With one track the replay is
  in-sample.
* ``auto``  -- ``ridge`` when any track is measured (engine/kinematics/measured.py), else ``fit``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import columns as C
from ..errors import InputError
from .data import TRACK_COL
from .terms import parse_term

#: the penalty weights tried by the cross-validation (inf = fixed at the prior)
WEIGHTS = (0.0, 1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0, math.inf)
DIVERGED_SCORE = 10.0
ADDED_MASS_TERMS = ("Xudot", "Yvdot", "Nrdot")


@dataclass(frozen=True)
class AddedMassChoice:
    mode: str                           # fit | prior | ridge | file
    words: str = ""                     # what was done, in words (summary, provenance)
    fixed: dict = field(default_factory=dict)   # name -> SI value fixed
    prior: dict | None = None           # name -> (SI value, weight) penalised
    values: dict = field(default_factory=dict)  # the prior / file values used, SI
    weight: float | None = None
    scores: tuple = ()                  # ((weight, score), ...) of the cross-validation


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


def resolve(settings, ship, terms, data, fixed: dict, *, tracks=(), progress=None) -> AddedMassChoice:
    """What the fit does with the added masses (module docstring); `fixed` are the user's own."""
    mode = settings.added_mass
    measured = dict(data.attrs.get("measured", ()))
    if mode == "auto":
        mode = "file" if settings.added_mass_file else ("ridge" if measured else "fit")
    members = {k: v for k, v in _members(terms).items() if v not in fixed}
    if mode == "fit" or not members:
        why = "fitted from the data" + ("" if settings.added_mass != "auto" else
                                        " (auto: the tracks are clean)" if not measured else "")
        return AddedMassChoice("fit", why if members else "none in the set (or all fixed)")
    if mode == "file":
        vals = _from_file(settings.added_mass_file)
        use = {members[k]: v for k, v in vals.items() if k in members}
        return AddedMassChoice("file", f"fixed from {Path(settings.added_mass_file).name}: "
                               + ", ".join(f"{k} = {v:.4g}" for k, v in use.items()), fixed=use, values=use)
    from ..ship.priors import added_mass_priors

    pri = {members[k]: v for k, v in added_mass_priors(ship).items() if k in members}
    source = "empirical estimates from the main particulars (Clarke et al. 1983, Soeding 1982)"
    if mode == "prior":
        return AddedMassChoice("prior", f"fixed at the {source}: " + ", ".join(f"{k} = {v:.4g}" for k, v in pri.items()),
                               fixed=pri, values=pri)
    why_auto = "auto: measured tracks; " if settings.added_mass == "auto" else ""
    if settings.added_mass_weight is not None:
        w = float(settings.added_mass_weight)
        return AddedMassChoice("ridge", f"{why_auto}penalised toward the {source} with weight {w:g} (given)",
                               prior={k: (v, w) for k, v in pri.items()}, values=pri, weight=w)
    scores = cross_validate(settings, ship, terms, data, fixed, pri, tracks, progress)
    best = min(scores, key=lambda ws: (ws[1], -ws[0]))
    w = best[0]
    n_tr = len(set(data[TRACK_COL])) if TRACK_COL in data else 1
    how = (f"leave-one-track-out replay error over {n_tr} tracks" if n_tr > 1 else "in-sample replay error (1 track)")
    shown = ", ".join(f"{_wstr(a)}: {b:.3g}" for a, b in scores)
    if math.isinf(w):
        return AddedMassChoice("prior", f"{why_auto}weight chosen by {how} [{shown}]: fixed at the {source}",
                               fixed=pri, values=pri, weight=w, scores=tuple(scores))
    return AddedMassChoice("ridge", f"{why_auto}penalised toward the {source}; weight {_wstr(w)} chosen by {how} "
                           f"[{shown}]", prior={k: (v, w) for k, v in pri.items()}, values=pri, weight=w,
                           scores=tuple(scores))


def _wstr(w: float) -> str:
    return "fixed" if math.isinf(w) else f"{w:g}"


def cross_validate(settings, ship, terms, data, fixed, pri, tracks, progress=None) -> list:
    """[(weight, mean normalised replay error)] over `WEIGHTS` (module docstring)."""
    from .fit import equation_systems, solve_systems

    track_ids = sorted(set(data[TRACK_COL])) if TRACK_COL in data else [0]
    by_id = {i: tr for i, tr in enumerate(tracks)} if tracks else {}
    folds = [i for i in track_ids if i in by_id]
    if not folds:
        raise InputError("the added-mass weight is chosen by replaying the tracks: pass the tracks with the data, "
                         "or give added_mass_weight")
    systems_free = equation_systems(data, ship, terms, settings, fixed)
    systems_fixed = equation_systems(data, ship, terms, settings, {**fixed, **pri})
    tid = data[TRACK_COL].to_numpy() if TRACK_COL in data else np.zeros(len(data), int)
    out = []
    n_jobs, done = len(WEIGHTS) * len(folds), 0
    for w in WEIGHTS:
        errs = []
        for i in folds:
            rows = None if len(folds) == 1 else tid != i
            if math.isinf(w):
                eqs = solve_systems(systems_fixed, settings, rows)
                co = {**pri}
            else:
                eqs = solve_systems(systems_free, settings, rows, prior={k: (v, w) for k, v in pri.items()} if w else None)
                co = {}
            for e in eqs:
                co.update(zip(e.names, e.values))
                co.update(e.fixed)
            errs.append(replay_error(co, by_id[i], data.loc[tid == i], ship, settings.xg))
            done += 1
            if progress is not None:
                progress(done / n_jobs, f"added-mass weight {_wstr(w)}: replayed track {by_id[i].name}")
        out.append((w, float(np.mean(errs))))
    return out


def replay_error(coefficients: dict, track, rows, ship, xg: bool) -> float:
    """Normalised RMS error of psi, r, u, v of a replay of the track's rudder and rps with the set,
    against the track's (smoothed) kinematics `rows`; DIVERGED_SCORE if the set is unphysical or
    the replay diverges."""
    from ..sim import FittedModel, replay_schedule, simulate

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
    inner = (ts > start + 1e-9) & (ts < end - 1e-9)
    if end - start <= 0 or ts[0] > start + 1e-9 or ts[-1] < end - 1e-9:
        return DIVERGED_SCORE
    grid = np.concatenate([[start], ts[inner], [end]])          # the schedule from the first compared row
    from ..sim import Schedule

    sched = Schedule(tuple(grid), tuple(np.interp(grid, ts, ds)), tuple(np.interp(grid, ts, ns)))
    try:
        res = simulate(ship, sched, model=model, initial=init, dt=dt, duration=end - start)
    except InputError:
        return DIVERGED_SCORE
    if res.diverged:
        return DIVERGED_SCORE
    sim = res.track.data
    tt = sim[C.T].to_numpy()
    score = []
    for col in (C.PSI, C.R, C.U, C.V):
        meas = rows[col].to_numpy()
        pred = np.interp(t, tt, sim[col].to_numpy())
        if col == C.PSI:
            scale = max(float(np.ptp(meas)), math.radians(1.0))
        elif col == C.U:
            scale = max(float(np.mean(np.abs(meas))), 1e-6)
        else:
            scale = max(float(np.max(np.abs(meas))), 1e-6 if col == C.R else 0.05 * float(np.mean(np.abs(rows[C.U]))))
        score.append(math.sqrt(float(np.mean((pred - meas) ** 2))) / scale)
    return min(float(np.mean(score)), DIVERGED_SCORE)
