"""The recompute pipeline of one dashboard session: settings -> fit -> prediction -> metrics/forces.

Pure engine calls (the dashboard adds no physics).  `Settings` is the frozen snapshot of one
user's choices; `Pipeline.run(settings, tracks)` returns a frozen `Results`.  Expensive steps are
memoised on their inputs: the regression data (differentiation) per (tracks, h, filter, known),
the fit per (data, terms, numerics), the prediction per (fit, manoeuvre), and the MMG reference of
a standard manoeuvre in a cache shared by all sessions (it depends on the ship only).
"""
from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, replace

import pandas as pd

from shipid.engine import columns as C
from shipid.engine.errors import InputError
from shipid.engine.factors import apply_factors
from shipid.engine.kinematics import track_kinematics
from shipid.engine.metrics import track_metrics
from shipid.engine.regression import FitSettings, default_h, fit, regression_data
from shipid.engine.regression.data import KN, KX, KY, known_forces, known_source
from shipid.engine.regression.decompose import decompose
from shipid.engine.regression.terms import TermSet, parse_term, preset
from shipid.engine.ship import Ship
from shipid.engine.sim import Acceleration, FittedModel, TurningCircle, ZigZag, replay_schedule, simulate
from shipid.engine.track import Track

EQS = ("X", "Y", "N")
_FIT = FitSettings()
PREVIEW_DT = 1.0  # s at full scale (Froude-scaled below); converged to < 0.01 % for KVLCC2

#: standard manoeuvres offered for prediction: key -> (label, manoeuvre)
STANDARD = OrderedDict([
    ("turning_35_starboard", ("Turning circle 35° starboard", TurningCircle(35, "starboard"))),
    ("turning_35_port", ("Turning circle 35° port", TurningCircle(35, "port"))),
    ("zigzag_10_10_starboard", ("Zig-zag 10°/10° starboard", ZigZag(10, first="starboard"))),
    ("zigzag_10_10_port", ("Zig-zag 10°/10° port", ZigZag(10, first="port"))),
    ("zigzag_20_20_starboard", ("Zig-zag 20°/20° starboard", ZigZag(20, first="starboard"))),
    ("zigzag_20_20_port", ("Zig-zag 20°/20° port", ZigZag(20, first="port"))),
    ("acceleration", ("Straight acceleration", Acceleration())),
])
DEFAULT_TRACKS = ("acceleration", "zigzag_10_10_starboard", "zigzag_20_20_starboard",
                  "turning_35_starboard")
PREDICTION = "prediction"   # forces_on value: the kinematics of the predicted manoeuvre


@dataclass(frozen=True)
class Settings:
    """Everything one user chose; hashable, so it keys the caches."""
    tracks: tuple = ()                 # selected track names (merged into the fit)
    preset: str = "lar35"
    terms: tuple = ()                  # enabled coefficient names, in preset order
    # the fit options and their defaults: FitSettings (engine/regression/settings.py), defined once
    xg: bool = _FIT.xg
    h: float = 1.0
    filter: str = _FIT.filter
    known: str = _FIT.known
    added_mass: str = _FIT.added_mass
    solver: str = _FIT.solver          # 'svd' | 'lstsq'
    truncation: str = "threshold"      # 'threshold' | 'rank'
    log_rcond: tuple = tuple((eq, math.log10(_FIT.rcond)) for eq in EQS)   # log10 relative threshold per eq
    rank: tuple = ()                   # (("X", n), ...) used when truncation == 'rank'
    ridge: float | None = _FIT.ridge  # None: auto (chosen for measured tracks, 0 for clean ones)
    manoeuvre: str = "std:turning_35_starboard"   # 'std:<key>' or 'track:<name>'
    forces_on: str = ""                # a selected track name or PREDICTION ('' = automatic)
    scales: tuple = ()                 # ((name, factor), ...) hand tuning of the fitted values (not the fit)

    def rcond_for(self, eq: str) -> float:
        return 10.0 ** float(dict(self.log_rcond).get(eq, math.log10(_FIT.rcond)))


def default_settings(tracks: list[Track], ship: Ship) -> Settings:
    names = [t.name for t in tracks]
    sel = tuple(n for n in names if n in DEFAULT_TRACKS) or tuple(names[:1])
    man = "std:turning_35_starboard" if ship.hull is not None else f"track:{names[0]}"
    chosen = [t for t in tracks if t.name in sel]
    return Settings(tracks=sel, preset="lar35", terms=preset("lar35").names, h=default_h(ship, chosen),
                    manoeuvre=man)


def manoeuvre_options(tracks: list[Track], ship: Ship) -> "OrderedDict[str, str]":
    """label -> manoeuvre key, standard manoeuvres first (only with a reference MMG model)."""
    out = OrderedDict()
    if ship.hull is not None:
        for key, (label, _) in STANDARD.items():
            out[label] = f"std:{key}"
    for t in tracks:
        out[f"Track: {t.name}"] = f"track:{t.name}"
    return out


@dataclass(frozen=True)
class Results:
    settings: Settings
    fit: object = None                 # FitResult or None
    data: pd.DataFrame | None = None   # regression data of the selected tracks
    thresholds: tuple = ()             # ((eq, absolute threshold on the scaled singular values), ...)
    reference: Track | None = None     # reference track of the predicted manoeuvre
    reference_label: str = ""
    prediction: object = None          # SimResult or None
    metrics_ref: dict | None = None
    metrics_pred: dict | None = None
    forces: dict | None = None         # {'X'|'Y'|'N': DataFrame} from engine.decompose
    forces_label: str = ""
    weak: tuple = ()                   # Direction: the weakest directions of every equation
    excursions: tuple = ()             # engine.envelope.Excursion of the prediction outside the fit's envelope
    reference_forces: tuple = ()       # ((eq, rms difference, rms reference), ...) when not comparable 1:1
    svd_fit: object = None             # the SVD fit of the settings (`fit` may be refined and/or hand-tuned)
    refine: object = None              # refinement.RefinedSet applied to this fit, or None
    ensemble: object = None            # uncertainty.EnsembleSet of this fit, or None
    bands: object = None               # engine.bands.TrackBands of the prediction (with an ensemble)
    bands_note: str = ""               # why there are no bands although an ensemble exists
    errors: tuple = ()                 # (stage, message) of the steps that failed
    notes: tuple = ()
    timings: tuple = ()                # ((stage, seconds), ...)

    @property
    def ok(self) -> bool:
        return self.fit is not None


class _LRU:
    def __init__(self, size: int):
        self.size, self.d, self.lock = size, OrderedDict(), threading.Lock()

    def get(self, key, make):
        with self.lock:
            if key in self.d:
                self.d.move_to_end(key)
                return self.d[key]
        val = make()
        with self.lock:
            self.d[key] = val
            while len(self.d) > self.size:
                self.d.popitem(last=False)
        return val

    def clear(self) -> None:
        with self.lock:
            self.d.clear()


class ReferenceCache:
    """MMG reference runs of the standard manoeuvres, shared by every session (ship-only input)."""

    def __init__(self, ship: Ship):
        self.ship, self._lru = ship, _LRU(32)

    def get(self, key: str, dt: float) -> Track:
        _, man = STANDARD[key]
        return self._lru.get((key, dt), lambda: simulate(self.ship, man, dt=dt, name=f"{key} (MMG)").track)


def preview_dt(ship: Ship) -> float:
    return PREVIEW_DT / math.sqrt(ship.scale)


def _decimate(df: pd.DataFrame, n: int = 900) -> pd.DataFrame:
    step = max(1, int(math.ceil(len(df) / n)))
    return df.iloc[::step] if step > 1 else df


class Pipeline:
    """Per-session recompute with memoised stages (see module docstring)."""

    def __init__(self, ship: Ship, references: ReferenceCache | None = None):
        self.ship = ship
        self.references = references or ReferenceCache(ship)
        self._data = _LRU(6)
        self._fits = _LRU(24)
        self._pred = _LRU(8)
        self._kin = _LRU(16)
        self._metrics = _LRU(16)
        self._forces = _LRU(8)
        self._weak = _LRU(8)
        self._sets = _LRU(16)

    def clear(self) -> None:
        """Drop every memoised result of this session (the shared reference runs stay)."""
        for c in (self._data, self._fits, self._pred, self._kin, self._metrics, self._forces, self._weak,
                  self._sets):
            c.clear()

    # -- stages ------------------------------------------------------------------------------
    def regression(self, sel: list[Track], s: Settings) -> tuple[tuple, pd.DataFrame]:
        """(key, regression data); the cache entry keeps the tracks alive, so their ids stay unique."""
        key = (tuple((t.name, id(t)) for t in sel), float(s.h), s.filter, s.known)
        fs = FitSettings(h=s.h, filter=s.filter, known=s.known)
        _, df = self._data.get(key, lambda: (tuple(sel), regression_data(sel, self.ship, fs)))
        return key, df

    def fit_settings(self, s: Settings, n_terms: dict) -> FitSettings:
        base = dict(h=s.h, filter=s.filter, known=s.known, ridge=None if s.ridge is None else float(s.ridge), xg=s.xg,
                    added_mass=s.added_mass, solver=s.solver, rcond_eq=tuple((eq, s.rcond_for(eq)) for eq in EQS))
        if s.truncation == "rank" and s.solver == "svd":
            rk = dict(s.rank)
            base["rank"] = tuple((eq, int(min(max(0, rk.get(eq, n_terms[eq])), n_terms[eq])))
                                 for eq in EQS if n_terms[eq] > 0)
        return FitSettings(**base)

    def fit(self, sel: list[Track], s: Settings, data_key: tuple, data: pd.DataFrame):
        """(key, FitResult) for the enabled terms and numerics on the cached regression data."""
        terms = TermSet.from_names(list(s.terms), name=s.preset) if s.terms else None
        if terms is None:
            raise InputError("the coefficient set is empty: switch on at least one coefficient")
        n_terms = {eq: len(terms.by_equation(eq)) for eq in EQS}
        fs = self.fit_settings(s, n_terms)
        key = (data_key, s.terms, s.preset, fs, s.log_rcond if s.truncation == "threshold" else ())

        def make():
            return fit(sel, self.ship, terms, fs, data=data)
        return key, self._fits.get(key, make)

    def reference(self, s: Settings, tracks: dict) -> tuple[Track, str]:
        kind, _, name = s.manoeuvre.partition(":")
        if kind == "std":
            if name not in STANDARD:
                raise InputError(f"unknown standard manoeuvre '{name}'")
            if self.ship.hull is None:
                raise InputError(f"ship '{self.ship.name}' has no reference MMG model: predict a loaded track")
            return self.references.get(name, preview_dt(self.ship)), f"{STANDARD[name][0]} — MMG reference"
        if name not in tracks:
            raise InputError(f"track '{name}' is not loaded")
        return tracks[name], f"track '{name}'"

    def predict(self, s: Settings, fit_key: tuple, result, tracks: dict):
        kind, _, name = s.manoeuvre.partition(":")
        dt = preview_dt(self.ship)

        def make():
            model = FittedModel.from_fit(result, self.ship)
            if kind == "std":
                return simulate(self.ship, STANDARD[name][1], model=model, dt=dt, name=f"{name} (fitted)")
            tr = tracks[name]
            sched, (u0, v0, r0) = replay_schedule(tr)
            d0 = tr.data.iloc[0]
            init = (float(d0[C.X]), float(d0[C.Y]), float(d0[C.PSI]), u0, v0, r0)
            return simulate(self.ship, sched, model=model, initial=init, dt=dt, name=f"{name} (fitted)")
        return self._pred.get((fit_key, s.manoeuvre), make)

    def bands(self, s: Settings, fit_key: tuple, result) -> tuple:
        """(TrackBands or None, note): the bands of the predicted standard manoeuvre over the
        ensemble the set carries; none for a refined / hand-tuned set or a replayed track."""
        if getattr(result, "ensemble", None) is None:
            return None, ("the ensemble belongs to the SVD fit: no bands for the refined or hand-tuned set "
                          "(clear the tuning, or bootstrap again)")
        kind, _, name = s.manoeuvre.partition(":")
        if kind != "std":
            return None, "bands are drawn for the standard manoeuvres (a replay follows the measured rudder)"
        from shipid.engine.bands import track_bands

        return self._pred.get((fit_key, s.manoeuvre, "bands"), lambda: track_bands(
            result, STANDARD[name][1], self.ship, dt=preview_dt(self.ship))), ""

    def kinematics(self, track: Track, h: float) -> pd.DataFrame:
        """A track with u, v, r (for plotting a loaded track that lacks them)."""
        if all(c in track.data.columns for c in (C.U, C.V, C.R)):
            return track.data
        return self._kin.get((id(track), h), lambda: track_kinematics(track, h))

    def metrics(self, track: Track) -> dict | None:
        return self._metrics.get(id(track), lambda: (track, _metrics(track, self.ship)))[1]

    def forces(self, s: Settings, fit_key: tuple, result, data: pd.DataFrame, prediction) -> tuple[dict, str]:
        target = s.forces_on
        if not target:
            mk, _, mname = s.manoeuvre.partition(":")
            target = mname if mname in s.tracks else (s.tracks[0] if s.tracks else PREDICTION)
        if target == PREDICTION or target not in s.tracks:
            key = (fit_key, PREDICTION, s.manoeuvre)
        else:
            key = (fit_key, target)
        return self._forces.get(key, lambda: self._forces_on(s, target, result, data, prediction))

    def _forces_on(self, s: Settings, target: str, result, data: pd.DataFrame, prediction) -> tuple[dict, str]:
        coeffs = dict(result.coefficients)
        if target == PREDICTION or target not in s.tracks:
            if prediction is None:
                raise InputError("no prediction to decompose")
            kin = _decimate(prediction.track.data).reset_index(drop=True)
            known = {"X": (kin[C.X_P] + kin[C.X_R]).to_numpy(), "Y": kin[C.Y_R].to_numpy(),
                     "N": kin[C.N_R].to_numpy()}
            return decompose(coeffs, kin, self.ship, xg=s.xg, known=known), "predicted manoeuvre (fitted set)"
        idx = s.tracks.index(target)
        rows = _decimate(data[data["track"] == idx]).reset_index(drop=True)
        known = None
        factors = dict(getattr(result, "factors", ()) or ())
        if factors and known_source(rows, result.settings.known) != "columns":
            # the regression data's known forces are the plain ship's: a refined set's rudder and
            # propeller factors change them, as they do in every prediction with the set
            k = known_forces(rows, apply_factors(self.ship, factors), result.settings.known, where=target)
            known = {"X": k[KX].to_numpy(), "Y": k[KY].to_numpy(), "N": k[KN].to_numpy()}
        return decompose(coeffs, rows, self.ship, xg=s.xg, known=known), f"fitted data of track '{target}'"

    # -- all ---------------------------------------------------------------------------------
    def current_set(self, s: Settings, fit_key: tuple, result, refined=None, ensemble=None):
        """(key, set, refined applied or None): the SVD fit `result`, replaced by the refined set
        of `refined` (a refinement.RefinedSet) when that refined this very fit, then hand-tuned by
        ``s.scales`` (memoised, so an unchanged set stays the same object).  Without refinement the
        point fit of `ensemble` (an uncertainty.EnsembleSet of this very fit) replaces it: the same
        coefficients, carrying the ensemble.  A refined or tuned set carries none."""
        from .refinement import tune_fit
        applied = refined if refined is not None and refined.svd is result else None
        key, cur = fit_key, result
        if applied is not None:
            key, cur = (fit_key, "refined", applied.serial), applied.result.fit
        elif ensemble is not None and ensemble.svd is result:
            key, cur = (fit_key, "ensemble", ensemble.serial), ensemble.ensemble.fit
        scales = tuple((n, k) for n, k in s.scales if n in dict(cur.coefficients) and k != 1.0)
        if scales:
            base, key = cur, (key, "tuned", scales)
            cur = self._sets.get(key, lambda: (base, replace(tune_fit(base, scales, self.ship), ensemble=None)))[1]
        return key, cur, applied

    def run(self, s: Settings, tracks: dict, on_fit=None, refined=None, ensemble=None) -> Results:
        """All stages; ``on_fit(partial Results)`` is called as soon as the fit is known, so the
        caller can show the coefficients and singular values before the (slower) prediction.
        refined: the session's refinement.RefinedSet (used when it refined this fit)."""
        timings, errors, notes = [], [], []
        out = dict(settings=s)
        t0 = time.perf_counter()

        def lap(stage):
            nonlocal t0
            t1 = time.perf_counter()
            timings.append((stage, t1 - t0))
            t0 = t1

        sel = [tracks[n] for n in s.tracks if n in tracks]
        result = data = svd = None
        try:
            if not sel:
                raise InputError("no track selected: tick at least one track to merge into the fit")
            data_key, data = self.regression(sel, s)
            lap("regression data")
            fit_key, svd = self.fit(sel, s, data_key, data)
            fit_key, result, applied = self.current_set(s, fit_key, svd, refined, ensemble)
            lap("fit")
            ens = ensemble if ensemble is not None and ensemble.svd is svd else None
            out.update(fit=result, data=data, svd_fit=svd, refine=applied, ensemble=ens,
                       thresholds=tuple((e.equation, e.threshold) for e in result.equations))
            if s.truncation == "threshold" and s.solver == "svd":
                out["thresholds"] = tuple((e.equation, s.rcond_for(e.equation) * e.singular_values[0])
                                          for e in result.equations if e.singular_values)
        except InputError as e:
            errors.append(("fit", str(e)))
        if on_fit is not None:
            on_fit(Results(**out, errors=tuple(errors), timings=tuple(timings)))
        try:
            ref, label = self.reference(s, tracks)
            out.update(reference=ref, reference_label=label)
            lap("reference")
            out["metrics_ref"] = self.metrics(ref)
        except InputError as e:
            errors.append(("reference", str(e)))
        pred = None
        if result is not None:
            try:
                pred = self.predict(s, fit_key, result, tracks)
                out["prediction"] = pred
                lap("prediction")
                if pred.diverged:
                    notes.append(f"prediction {pred.reason}")
                out["metrics_pred"] = self.metrics(pred.track)
            except InputError as e:
                errors.append(("prediction", str(e)))
            try:
                f, lbl = self.forces(s, fit_key, result, data, pred)
                out.update(forces=f, forces_label=lbl)
                lap("forces")
            except InputError as e:
                errors.append(("forces", str(e)))
            try:
                names = tuple(dict.fromkeys(preset(s.preset).names + tuple(s.terms)))
                _, gram = self._weak.get(("gram", id(data), names, s.xg), lambda: (data, gram_matrices(
                    data, self.ship, TermSet.from_names(list(names), name=s.preset), svd.settings)))
                out["weak"] = weak_directions(svd, gram)
                names = tuple(dict.fromkeys(names + tuple(result.names)))    # + terms a refinement added
                if self.ship.hull is not None and not comparable_one_to_one(result.names, self.ship):
                    _, regs, ref = self._weak.get(("mmg", id(data), names),
                                                  lambda: (data, *_reference_rows(data, names, self.ship)))
                    out["reference_forces"] = reference_force_difference(result, None, self.ship, ref=ref,
                                                                         regressors=regs)
                lap("weak directions")
            except InputError as e:
                errors.append(("weak directions", str(e)))
            if pred is not None:
                out["excursions"] = prediction_excursions(result, pred, self.ship)
            if out.get("ensemble") is not None:
                try:
                    out["bands"], out["bands_note"] = self.bands(s, fit_key, result)
                    lap("bands")
                except InputError as e:
                    errors.append(("prediction bands", str(e)))
        return Results(**out, errors=tuple(errors), notes=tuple(notes), timings=tuple(timings))


def _metrics(track: Track, ship: Ship) -> dict | None:
    try:
        return track_metrics(track, ship.L, ship.approach_speed)
    except (InputError, ValueError, IndexError, ZeroDivisionError) as e:   # short or diverged runs
        return {"manoeuvre": "none", "notes": [f"figures not available: {e}"]}


# ---------------------------------------------------------------------------------- weakest directions

WEAK_K = 3      # weakest directions shown per equation, whatever the threshold


@dataclass(frozen=True)
class Direction:
    """One right singular vector of an equation's column-scaled regression matrix (data rows)."""
    equation: str
    index: int               # 1-based index of its singular value (descending order)
    n: int                   # number of singular values of the equation
    rel: float               # sigma_i / sigma_max
    weights: tuple           # ((name, weight), ...) in primed coefficients, largest |weight| = 1, |w| >= 0.05
    discarded: bool          # below the fit's threshold / beyond its rank: set to zero by the fit
    by_rank: bool            # discarded by a chosen rank (not by the threshold)


def gram_matrices(data: pd.DataFrame, ship: Ship, terms: TermSet, settings: FitSettings) -> dict:
    """{eq: (names, Gram matrix (A_w^T A_w) of the weighted regressors, primed factors)} for every
    term of `terms` (engine `equation_systems`, the systems the fit solves).  A subset's column-
    scaled spectrum follows from a sub-matrix, so this is computed once per data and preset and
    every coefficient toggle or truncation change costs a few microseconds."""
    import numpy as np

    from shipid.engine.regression.fit import equation_systems

    lean = data.copy(deep=False)
    lean.attrs = {}                       # (pandas deep-copies attrs on every column access)
    out = {}
    for sy in equation_systems(lean, ship, terms, settings, {}):
        A = sy.A * sy.sw[:, None]
        out[sy.eq] = (sy.names, A.T @ A, np.asarray(sy.primed, float))
    return out


def weak_directions(result, gram: dict, k: int = WEAK_K) -> tuple:
    """The k weakest directions of every equation (smallest singular values of the column-scaled
    regression matrix; at least all the fit discarded), flagged by the fit's rank.  `gram`:
    `gram_matrices` of a term set holding the fitted ones."""
    import numpy as np

    out = []
    for e in result.equations:
        if not e.names or e.equation not in gram:
            continue
        all_names, G, pf_all = gram[e.equation]
        pos = {n: j for j, n in enumerate(all_names)}
        if any(n not in pos for n in e.names):
            raise InputError(f"equation {e.equation}: a coefficient outside the preset")
        idx = [pos[n] for n in e.names]
        Gs = G[np.ix_(idx, idx)]
        norms = np.sqrt(np.maximum(np.diag(Gs), 0.0))
        scale = np.where(norms > 0, norms, 1.0)
        # eigen-decomposition of the scaled Gram matrix: the squared singular values and the right
        # singular vectors (relative accuracy ~1e-8 of sigma_max, enough to show and rank them)
        lam, V = np.linalg.eigh(Gs / np.outer(scale, scale))
        s = np.sqrt(np.maximum(lam[::-1], 0.0))
        vt = V[:, ::-1].T
        pf = pf_all[idx]
        if not s.size or s[0] <= 0:
            continue
        n = len(s)
        rank = int(e.rank)
        by_rank = result.settings.rank_for(e.equation) is not None
        for i in range(max(0, n - max(k, n - rank)), n):
            d = vt[i] / scale * pf
            if not np.any(d):
                continue
            d = d / d[np.argmax(np.abs(d))]          # largest weight +1: one sign convention
            order = np.argsort(-np.abs(d))
            w = tuple((e.names[j], float(d[j])) for j in order if abs(d[j]) >= 0.05)
            out.append(Direction(e.equation, i + 1, n, float(s[i] / s[0]), w, i >= rank, by_rank and i >= rank))
    return tuple(out)


# ---------------------------------------------------------------------------------- reference, envelope

def comparable_one_to_one(names, ship: Ship) -> bool:
    """Every coefficient of the set has a counterpart among the ship file's MMG derivatives
    (engine `reference_primed`): then the coefficients can be compared one by one."""
    if ship.hull is None:
        return False
    from shipid.engine.regression import reference_primed
    ref = reference_primed(ship, names)
    return bool(ref) and all(v is not None for v in ref.values())


def reference_hull_forces(data: pd.DataFrame, ship: Ship) -> dict:
    """The hull side of the regression equations as the ship file's MMG model gives it, on the
    fitted data: X_H - m_x udot + m_y v r, Y_H - m_y vdot - m_x u r, N_H - J_z rdot (the added-mass
    terms the regression keeps on the hull side, docs/identification.md)."""
    import numpy as np

    from shipid.engine.sim import MMGModel
    u, v, r = (data[c].to_numpy(float) for c in (C.U, C.V, C.R))
    ud, vd, rd = (data[c].to_numpy(float) for c in (C.UDOT, C.VDOT, C.RDOT))
    X, Y, N = (np.asarray(a, float) for a in MMGModel(ship).hull(u, v, r))
    mx, my, Jz = ship.mass.m_x, ship.mass.m_y, ship.mass.J_z
    return {"X": X - mx * ud + my * v * r, "Y": Y - my * vd - mx * u * r, "N": N - Jz * rd}


def _reference_rows(data: pd.DataFrame, names, ship: Ship) -> tuple[dict, dict]:
    """({name: regressor} and `reference_hull_forces`) on at most 1500 evenly spaced fitted rows."""
    from shipid.engine.regression.terms import regressor
    rows = _decimate(data, 1500)
    cols = {c: rows[c].to_numpy() for c in rows.columns if c != "track"}
    return {n: regressor(n, cols) for n in names}, reference_hull_forces(rows, ship)


def reference_force_difference(result, data: pd.DataFrame | None, ship: Ship, ref: dict | None = None,
                               regressors: dict | None = None) -> tuple:
    """((eq, RMS of fitted minus reference hull force, RMS of the reference hull force), ...) over
    the fitted data, when the set does not map 1:1 onto the MMG derivatives; () otherwise.  The
    fitted hull force is the sum of every coefficient's contribution c_i·φ_i (engine
    `decompose`'s hull total), from `regressors` {name: φ_i} on the rows of `ref` if given."""
    import numpy as np

    if ship.hull is None or comparable_one_to_one(result.names, ship):
        return ()
    if regressors is None or ref is None or any(n not in regressors for n, _ in result.coefficients):
        rows = _decimate(data, 1500)
        regressors, ref = _reference_rows(rows, [n for n, _ in result.coefficients], ship)
    totals = {eq: 0.0 for eq in EQS}
    for name, val in result.coefficients:
        totals[parse_term(name).equation] = totals[parse_term(name).equation] + float(val) * regressors[name]
    out = []
    for eq in EQS:
        fitted = np.asarray(totals[eq], float) * np.ones_like(ref[eq])
        out.append((eq, float(np.sqrt(np.mean((fitted - ref[eq]) ** 2))), float(np.sqrt(np.mean(ref[eq] ** 2)))))
    return tuple(out)


def prediction_excursions(result, prediction, ship: Ship) -> tuple:
    """Segments of the prediction outside the state envelope of the fit's data (engine
    `envelope.excursions`; the envelope is in the fit's provenance)."""
    from shipid.engine.envelope import excursions
    env = dict(result.provenance).get("envelope")
    if not env or prediction is None:
        return ()
    env = dict(env) if not isinstance(env, dict) else env
    env = {k: tuple(v) for k, v in env.items()}
    try:
        return tuple(excursions(prediction.track, ship, env))
    except (ValueError, KeyError, IndexError):
        return ()
