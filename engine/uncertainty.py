"""Bootstrap and Monte-Carlo uncertainty of a fitted set and of its predictions (issue 10).

An ensemble of refits is made by one of three resampling schemes (``method``; ``"auto"``, the
default, takes ``"tracks"`` with 3 or more tracks, else ``"blocks"``):

``"tracks"``
    Bootstrap over tracks: each member refits a draw, with replacement, of as many tracks as were
    fitted (a track drawn twice counts twice).  Needs >= 2 tracks.
``"blocks"``
    Moving-block bootstrap over time: the regression rows of each track (the differentiated
    kinematics, computed once) are rebuilt from blocks of `block_length` consecutive rows drawn
    with replacement, to the track's own length, and the set is refitted on them.
    Block length rule (when not given): the residuals ``b - A x`` of the point fit are taken per
    track and equation; for each, the first lag k0 at which their autocorrelation falls below
    1/e is found; the block length is ``2 * k0`` for the largest such k0 over the X, Y, N
    equations (median over tracks), clipped to [2, rows of the shortest track / 5].  Blocks then
    span about twice the correlation time of the residuals, so neighbouring blocks are nearly
    independent while each keeps the correlation the differentiation and filters introduce.
``"noise"``
    Monte-Carlo over measurement noise (a parametric bootstrap): each track's measured rudder and
    rps are replayed with the point fit (`sim.replay`), and the replayed track is passed through
    the noise model (`engine/noise.py`) with a fresh seed per member and track, then refitted.
    The noise levels are given (``noise=NoiseModel(...)``) or estimated from each track: the
    position and heading noise from the second differences of the logged x, y, psi (for white
    noise on a smooth signal their standard deviation is sqrt(6) sigma; a robust MAD estimate is
    used), the rate from the median sampling interval.

Every member is fitted with the regularisation chosen for the point fit held fixed (its
added-mass treatment and weight and its ridge factor: the cross-validation that chose them is not
repeated per member), so member fits take a fraction of a second.  Each member predicts the
standard manoeuvres (35 deg turns both sides, 10/10 and 20/20 zig-zags by default); the bands of
their IMO figures (advance, transfer, tactical diameter; first and second overshoots) are taken
over the members that did not diverge, and the fraction that diverged is reported beside every
band.  When more than half of the members diverge no band is given (NaN) and the summary says so.

Interval rule: basic (reverse-percentile) bootstrap intervals
    For a coefficient or figure with point value t (the point fit's) and members' quantiles
    q_a (a = (1 - level) / 2: the 5 % and 95 % points at level 0.9), the interval is
    ``[2 t - q_(1-a), 2 t - q_a]`` (Davison & Hinkley 1997, eq. 5.6; Efron & Tibshirani 1993
    sec. 13.4 "hybrid").  It rests on the bootstrap principle itself: the members' deviation
    t* - t from the point estimates the point estimate's deviation t - theta from the truth, and
    the interval inverts that pivot.  When a resample holds less of the information a prediction
    rests on (a track drawn zero times, blocks of the turn left out) its prediction moves away from
    the point, by the same mechanism -- the terms' misfit and the data mix -- that moves the point
    fit away from the truth; the spread of t* - t then says how far t is from theta, *on the other
    side*.  The percentile interval ``[q_a, q_(1-a)]`` instead assumes that some monotone transform
    makes t* - t symmetric and median-unbiased; when the members' distribution is skewed (it is: a
    long tail towards smaller tactical diameters, from resamples with less turning data) the two
    differ, and the percentile interval puts its long side where the basic puts its short one
    (Hall 1988, "looking up the wrong tables backwards").  Both are first-order accurate; BC and
    BCa correct the *median* offset of the members from the point and, for BCa, a skewness from
    the jackknife; they assume a smooth function of many independent units, not 5 tracks or a
    mixture of resamples with and without the turn, and on the study below the median offset
    pointed the wrong way (they covered least).  The rule is the same for every ship, figure and
    coefficient; the record keeps it (``EnsembleRecord.interval_rule``) with the members, so other
    intervals can be formed from them, and coefficient files written before the change
    (percentile) are read and banded as such.  A band needs the point fit's own figure: where the
    point prediction diverges, no band is given.
    Measured (benchmarks/uncertainty_study.py, DGPS KVLCC2, 20 seeds, nominal 90 % TD band): basic
    intervals cover the truth in 19/20 ('tracks', 40 members), 16/20 ('blocks', 50) and 0/20
    ('noise', 30); the percentile intervals of the same members in 15/20, 9/20 and 2/20.  No
    member contains the term set's bias as such: a clean (noise-free) fit of the same tracks and
    regularisation predicts 3.05 L against the MMG truth 3.11 L, 4.6 times the seed-to-seed spread
    (0.010 L) of the noisy point fits; 'tracks' and 'blocks' cover it through the members'
    sensitivity to the data mix.  'noise' members are fitted on tracks replayed by the point fit,
    a world without that bias: its band (0.02 L wide) is the measurement noise's share only, about
    the noise-free fit (it sits 0.02 L above the point, as the noise shifts the real fits by
    +0.014 L), not a band for the truth.

The members are independent tasks run through `engine.batch.run_batch` (local processes, or
Dask); each member's random stream is ``numpy.random.default_rng([seed, member])``, so the result
does not depend on the executor or the number of workers.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np
import pandas as pd

from .ensemble import INTERVALS, METHODS, EnsembleRecord
from .errors import InputError

__all__ = ["bootstrap", "Ensemble", "prediction_bands", "member_fits", "block_length_rule",
           "estimate_noise", "DEFAULT_MANOEUVRES", "FIGURES", "INTERVAL", "interval"]

#: IMO figures banded, per manoeuvre kind
FIGURES = {"turning": ("advance_L", "transfer_L", "tactical_diameter_L"),
           "zigzag": ("overshoot_1_deg", "overshoot_2_deg")}
#: most members that may diverge before no band is given
MAX_DIVERGED = 0.5
#: the interval rule of new ensembles (module docstring; `INTERVALS` names the rules a file may hold)
INTERVAL = "basic"


def DEFAULT_MANOEUVRES():
    from .sim import TurningCircle, ZigZag

    return (TurningCircle(35, "starboard"), TurningCircle(35, "port"), ZigZag(10, first="starboard"),
            ZigZag(20, first="starboard"))


def _label(man) -> str:
    from .sim import TurningCircle, ZigZag

    if isinstance(man, TurningCircle):
        return f"turning {man.rudder_deg:g} {man.side}"
    if isinstance(man, ZigZag):
        sw = man.switch_deg if man.switch_deg is not None else man.rudder_deg
        return f"zigzag {man.rudder_deg:g}/{sw:g} {man.first}"
    return type(man).__name__


def _figures(track, L) -> dict:
    from .metrics import track_metrics

    m = track_metrics(track, L)
    if m.get("manoeuvre") == "turning":
        return {k: float(m.get(k, math.nan)) for k in FIGURES["turning"]}
    if m.get("manoeuvre") == "zigzag":
        os_ = list(m.get("overshoot_deg") or [])
        return {"overshoot_1_deg": float(os_[0]) if len(os_) > 0 else math.nan,
                "overshoot_2_deg": float(os_[1]) if len(os_) > 1 else math.nan}
    return {}


def _predict_figures(fit, ship, manoeuvres, dt=None, **kw) -> list:
    """Per manoeuvre: (figures dict, diverged) for one set (kw: speed, rps, rudder_rate ... of predict)."""
    from .sim import predict

    out = []
    for man in manoeuvres:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = predict(fit, ship, man, dt=dt, **kw)
        except InputError:
            out.append(({}, True))
            continue
        out.append(({} if res.diverged else _figures(res.track, ship.L), bool(res.diverged)))
    return out


# ---------------------------------------------------------------------------- noise levels, blocks
def estimate_noise(track, seed: int = 0):
    """A NoiseModel with the position / heading noise levels and the rate estimated from a logged
    track (module docstring): sigma = 1.4826 MAD(second differences) / sqrt(6)."""
    from .noise import NoiseModel

    d = track.data
    t = d["t_s"].to_numpy(float)
    dtm = float(np.median(np.diff(t)))

    def sig(a):
        dd = np.diff(a, 2)
        return float(1.4826 * np.median(np.abs(dd - np.median(dd))) / math.sqrt(6.0))

    sp = 0.5 * (sig(d["x_m"].to_numpy(float)) + sig(d["y_m"].to_numpy(float)))
    sh = math.degrees(sig(np.unwrap(d["psi_rad"].to_numpy(float))))
    return NoiseModel(sigma_pos_m=sp, sigma_psi_deg=sh, rate_hz=1.0 / dtm, seed=int(seed), label="est")


def _residuals(fit, data, ship):
    """Residual b - A x per equation (rows of `data`) of a fitted set, with its fixed terms."""
    from .regression.fit import equation_systems
    from .regression.terms import TermSet

    coeffs = dict(fit.coefficients)
    names = [n for n in fit.names]
    systems = equation_systems(data, ship, TermSet.from_names(names, name=fit.set_name), fit.settings, {})
    out = {}
    for sy in systems:
        x = np.array([coeffs[n] for n in sy.names])
        out[sy.eq] = sy.b - (sy.A @ x if len(x) else 0.0)
    return out


def block_length_rule(fit, data, ship) -> int:
    """Block length (rows) for the moving-block bootstrap from the residual autocorrelation (module
    docstring): 2 k0, k0 the first lag with autocorrelation < 1/e, largest over equations, median
    over tracks, clipped to [2, shortest track / 5]."""
    res = _residuals(fit, data, ship)
    tr = data["track"].to_numpy()
    ks, lens = [], []
    for name in dict.fromkeys(tr):
        idx = np.flatnonzero(tr == name)
        lens.append(len(idx))
        k_eq = []
        for r in res.values():
            e = r[idx] - r[idx].mean()
            den = float(e @ e)
            if den <= 0 or len(e) < 4:
                continue
            k0 = len(e) // 2
            for k in range(1, len(e) // 2):
                if float(e[:-k] @ e[k:]) / den < 1 / math.e:
                    k0 = k
                    break
            k_eq.append(k0)
        if k_eq:
            ks.append(max(k_eq))
    k = int(np.median(ks)) if ks else 1
    return int(max(2, min(2 * k, max(2, min(lens) // 5))))


# ---------------------------------------------------------------------------- member tasks
def _with_velocities(tracks, data) -> list:
    """The tracks with u, v, r from the fit's differentiated (smoothed) kinematics, so a replay
    starts from the smoothed state and not from differences of noisy positions."""
    from . import columns as C
    from .track import Track

    out = []
    for k, t in enumerate(tracks):
        rows = data.loc[data["track"] == k] if "track" in data else data.iloc[:0]
        if len(rows) < 2:
            out.append(t)
            continue
        df = t.data.copy()
        tt = df[C.T].to_numpy(float)
        for col in (C.U, C.V, C.R):
            df[col] = np.interp(tt, rows[C.T].to_numpy(float), rows[col].to_numpy(float))
        out.append(Track(df, t.meta))
    return out


def _member_settings(base):
    """The point fit's settings with its chosen regularisation held fixed."""
    prov = dict(base.provenance)
    st = base.settings
    ridge = prov.get("ridge_used")
    ridge = float(ridge) if isinstance(ridge, (int, float)) and math.isfinite(ridge) else st.ridge
    am, w = st.added_mass, st.added_mass_weight
    used_w = prov.get("added_mass_weight")
    if am in ("auto", "ridge") and not st.added_mass_file:
        if isinstance(used_w, (int, float)) and math.isinf(used_w):
            am, w = "prior", None
        elif isinstance(used_w, (int, float)) and used_w > 0:
            am, w = "ridge", float(used_w)
        else:
            am, w = "fit", None
    return replace(st, added_mass=am, added_mass_weight=w, ridge=ridge).validated()


def _member_values(res, names) -> tuple:
    c = dict(res.coefficients)
    return tuple(float(c[n]) for n in names)


def _fit_member(ctx, tracks=None, data=None):
    from .regression import fit

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fit(tracks if tracks is not None else ctx["tracks"], ctx["ship"], ctx["terms"], ctx["settings"],
                   fixed=ctx["fixed"], data=data, weights=ctx.get("weights_for"))


def _resample_blocks(data, L, rng):
    tr = data["track"].to_numpy()
    parts = []
    for name in dict.fromkeys(tr):
        idx = np.flatnonzero(tr == name)
        n = len(idx)
        b = min(L, n)
        starts = rng.integers(0, n - b + 1, size=int(math.ceil(n / b)))
        rows = np.concatenate([idx[s:s + b] for s in starts])[:n]
        parts.append(rows)
    out = data.iloc[np.concatenate(parts)].reset_index(drop=True)
    out.attrs.update(data.attrs)
    return out


def _run_members(task) -> list:
    """One batch task: a chunk of member indices -> [(values or None, [(figures, diverged), ...])]."""
    ctx, members = task
    from .regression.fit import FitResult  # noqa: F401  (unpickled context needs the engine loaded)

    out = []
    for k in members:
        rng = np.random.default_rng([int(ctx["seed"]), int(k)])
        try:
            if ctx["method"] == "tracks":
                tracks = ctx["tracks"]
                pick = rng.integers(0, len(tracks), size=len(tracks))
                res = _fit_member({**ctx, "weights_for": None}, tracks=[tracks[i] for i in pick])
            elif ctx["method"] == "blocks":
                res = _fit_member(ctx, data=_resample_blocks(ctx["data"], ctx["block_length"], rng))
            else:
                noisy = []
                for base_tr, nm in zip(ctx["replayed"], ctx["noise"]):
                    s = int(rng.integers(0, 2 ** 31 - 1))
                    noisy.append(replace(nm, seed=s).apply(base_tr))
                res = _fit_member(ctx, tracks=noisy)
            vals = _member_values(res, ctx["names"])
            if not all(math.isfinite(v) for v in vals):
                raise InputError("non-finite member")
        except InputError:
            out.append((None, []))
            continue
        member = _as_member(ctx["base"], vals, ctx["ship"])
        out.append((vals, _predict_figures(member, ctx["ship"], ctx["manoeuvres"], ctx["dt"])))
    return out


def _as_member(base, values, ship):
    """The base set with the coefficient values of one member (same diagnostics and factors)."""
    from .regression.fit import nondim_scales
    from .regression.terms import nondimensional_factor, parse_term

    rho, L, d, U = nondim_scales(ship)
    names = base.names
    return replace(base, coefficients=tuple(zip(names, values)),
                   nondimensional=tuple((n, v * nondimensional_factor(parse_term(n), rho, L, d, U))
                                        for n, v in zip(names, values)), ensemble=None)


def member_fits(fit, ship=None) -> list:
    """The member sets of a fit that holds an ensemble (``fit.ensemble``), as FitResults."""
    if fit.ensemble is None:
        raise InputError("the coefficient set holds no bootstrap ensemble (fit it with --bootstrap N)")
    from .ship import resolve_ship

    ship = ship or resolve_ship(None, fitted_for=fit.ship, definition=dict(fit.provenance).get("ship_definition"))
    order = [fit.ensemble.names.index(n) for n in fit.names]
    return [_as_member(fit, tuple(m[i] for i in order), ship) for m in fit.ensemble.members]


# ---------------------------------------------------------------------------- result
def _pct(a, level):
    a = np.asarray([v for v in a if math.isfinite(v)], float)
    if a.size == 0:
        return math.nan, math.nan, math.nan
    q = 100 * (1 - level) / 2
    lo, med, hi = np.percentile(a, [q, 50, 100 - q])
    return float(lo), float(med), float(hi)


def interval(members, point, level: float, rule: str = INTERVAL) -> tuple:
    """(lo, median, hi) of the members' values at `level` by `rule` (module docstring):
    'percentile' the members' (1-level)/2 and (1+level)/2 quantiles, 'basic' those reflected about
    the point value (2 point - q_hi, 2 point - q_lo; NaN when the point value is not finite).  The
    median is the members' in both."""
    if rule not in INTERVALS:
        raise InputError(f"interval rule must be one of {', '.join(INTERVALS)}, got {rule!r}")
    lo, med, hi = _pct(members, level)
    if rule == "percentile":
        return lo, med, hi
    point = float(point) if isinstance(point, (int, float, np.floating)) else math.nan
    if not math.isfinite(point):
        return math.nan, med, math.nan
    return 2.0 * point - hi, med, 2.0 * point - lo


def _bands(labels, per_member, base_figs, level, rule: str = INTERVAL) -> pd.DataFrame:
    rows = []
    n = len(per_member)
    for j, lab in enumerate(labels):
        div = sum(1 for figs in per_member if figs[j][1])
        frac = div / n if n else math.nan
        keys = list(base_figs[j][0]) or sorted({k for figs in per_member for k in figs[j][0]})
        for key in keys:
            vals = [figs[j][0].get(key, math.nan) for figs in per_member if not figs[j][1]]
            point = base_figs[j][0].get(key, math.nan)
            lo, med, hi = interval(vals, point, level, rule) if frac <= MAX_DIVERGED else (math.nan,) * 3
            rows.append({"manoeuvre": lab, "figure": key, "point": point,
                         "lo": lo, "median": med, "hi": hi, "diverged": frac, "members": n})
    return pd.DataFrame(rows, columns=["manoeuvre", "figure", "point", "lo", "median", "hi", "diverged", "members"])


@dataclass(frozen=True, repr=False)
class Ensemble:
    """A bootstrap / Monte-Carlo ensemble of a fitted set.

    ``.fit`` is the point fit carrying the ensemble (``fit.ensemble``, written by
    `write_coefficients`), ``.intervals()`` the coefficient intervals, ``.correlation()`` the
    members' correlation matrix, ``.bands`` the IMO figures' prediction bands (with the fraction of
    members that diverged), ``.summary()`` the text the CLI prints.
    """
    fit: object
    bands: pd.DataFrame = field(compare=False)
    manoeuvres: tuple = ()

    @property
    def record(self) -> EnsembleRecord:
        return self.fit.ensemble

    @property
    def members(self) -> np.ndarray:
        return np.array(self.record.members, float).reshape(-1, len(self.record.names))

    def intervals(self) -> pd.DataFrame:
        """Per coefficient (index): point value, lo, hi (SI, by the record's interval rule), and the
        members' standard deviation."""
        c = dict(self.fit.coefficients)
        m = self.members
        rows = []
        for j, (n, lo, hi) in enumerate(self.record.intervals):
            rows.append({"name": n, "value_SI": c[n], "lo": lo, "hi": hi,
                         "std": float(np.std(m[:, j], ddof=1)) if len(m) > 1 else math.nan})
        return pd.DataFrame(rows).set_index("name")

    def correlation(self) -> pd.DataFrame:
        m = self.members
        with np.errstate(invalid="ignore", divide="ignore"):
            cc = np.corrcoef(m.T) if len(m) > 1 else np.full((m.shape[1],) * 2, np.nan)
        return pd.DataFrame(cc, index=self.record.names, columns=self.record.names)

    def summary(self) -> str:
        r = self.record
        lines = [f"bootstrap ({r.method}, {len(r.members)} of {r.n} members fitted"
                 + (f", {r.failed} failed" if r.failed else "")
                 + (f", blocks of {r.block_length} rows" if r.block_length else "")
                 + f", seed {r.seed}): {100 * r.level:g} % {r.interval_rule} intervals", f"  {r.rule}"]
        iv = self.intervals()
        for n, row in iv.iterrows():
            lines.append(f"  {n:10s} {row.value_SI: .5g}  [{row.lo: .5g}, {row.hi: .5g}]")
        lines.append(bands_text(self.bands, r.level, r.interval_rule))
        return "\n".join(lines)

    def __repr__(self) -> str:
        r = self.record
        return f"Ensemble({r.method}, {len(r.members)}/{r.n} members, level {r.level:g})"


def bands_text(bands: pd.DataFrame, level: float, rule: str | None = None) -> str:
    lines = [f"prediction bands ({100 * level:g} %{', ' + rule if rule else ''}) of the IMO figures:"]
    for lab, g in bands.groupby("manoeuvre", sort=False):
        frac = float(g["diverged"].iloc[0])
        n = int(g["members"].iloc[0])
        head = f"  {lab}: {round(frac * n)} of {n} members diverge ({100 * frac:.0f} %)"
        if frac > MAX_DIVERGED:
            lines.append(head + " -- most members diverge: no band drawn")
            continue
        lines.append(head + ("; band from the members that did not" if frac > 0 else ""))
        for _, row in g.iterrows():
            if not math.isfinite(row.point):
                lines.append(f"    {row.figure:22s} the point fit gives no value: no band")
                continue
            lines.append(f"    {row.figure:22s} {row.point:9.4g}  [{row.lo:9.4g}, {row.hi:9.4g}]")
    return "\n".join(lines)


def prediction_bands(fit, manoeuvres=None, ship=None, *, level: float | None = None, dt=None, **kw) -> pd.DataFrame:
    """Bands of the IMO figures of manoeuvres over the members of a fit that holds an ensemble
    (columns manoeuvre, figure, point, lo, median, hi, diverged, members), by the ensemble's
    interval rule (``fit.ensemble.interval_rule``: basic for new ensembles, percentile for older files)."""
    from .ship import resolve_ship

    ship = ship or resolve_ship(None, fitted_for=fit.ship, definition=dict(fit.provenance).get("ship_definition"))
    mans = tuple(manoeuvres or DEFAULT_MANOEUVRES())
    level = fit.ensemble.level if level is None and fit.ensemble is not None else (level or 0.9)
    kw = {k: v for k, v in kw.items() if v is not None}
    per = [_predict_figures(m, ship, mans, dt, **kw) for m in member_fits(fit, ship)]
    rule = fit.ensemble.interval_rule if fit.ensemble is not None else INTERVAL
    return _bands([_label(m) for m in mans], per, _predict_figures(fit, ship, mans, dt, **kw), level, rule)


def bootstrap(source, tracks=None, *, ship=None, terms="lar35", n: int = 100, method: str = "auto",
              level: float = 0.9, seed: int = 0, noise=None, block_length: int | None = None,
              manoeuvres: Sequence | None = None, dt: float | None = None, workers: int | None = 1,
              scheduler: str | None = None, progress=None, **options) -> Ensemble:
    """Bootstrap / Monte-Carlo ensemble of a fit: coefficient intervals and prediction bands.

    Parameters
    ----------
    source : FitResult or Track or sequence of Track
        The point fit (then `tracks` are the tracks it was fitted on), or the tracks themselves
        (then they are fitted first with `terms` and `options`, as `shipid.fit`).
    tracks : sequence of Track, optional
        With a FitResult: its tracks.
    ship : str or Ship, optional
        Default: the ship of the fit / the tracks.
    terms : str or TermSet
        With tracks as source: the term set.
    n : int
        Members (>= 2).
    method : {"auto", "tracks", "blocks", "noise"}
        Resampling scheme (module docstring: engine/uncertainty.py); ``auto``: ``tracks`` with 3 or
        more tracks, else ``blocks`` (on the DGPS KVLCC2 study the track bootstrap covered the truth
        more often: benchmarks/uncertainty_study.py).
    level : float
        Nominal coverage of the intervals and bands (0 < level < 1); basic bootstrap intervals
        (module docstring: 2 x point - the members' quantiles).
    seed : int
        Seed of the whole ensemble; member k uses ``default_rng([seed, k])``.
    noise : NoiseModel or sequence of NoiseModel, optional
        Method "noise": the noise model (one, or one per track); default estimated per track.
    block_length : int, optional
        Method "blocks": rows per block; default from the residual autocorrelation.
    manoeuvres : sequence, optional
        Manoeuvres predicted by every member (default 35 deg turns both sides, 10/10 and 20/20 zig-zags).
    dt : float, optional
        Integration step of the predictions (default L/U/20 rounded).
    workers, scheduler
        Executor (`engine.batch.run_batch`): 1 serial; N local processes; ``scheduler="local"``
        a Dask LocalCluster of `workers` processes, or ``"tcp://host:port"``.
    progress : callable(done, total), optional
    **options
        FitSettings fields for the point fit when `source` is tracks.

    Returns
    -------
    Ensemble
        ``.fit`` (the point fit with ``.ensemble``), ``.intervals()``, ``.correlation()``,
        ``.bands``, ``.summary()``.

    Raises
    ------
    InputError
        n < 2, unknown method, level outside (0, 1), bad executor, tracks missing.

    Examples
    --------
    >>> import shipid
    >>> tracks = [t for t in shipid.read_tracks(shipid.sample_tracks_dir()) if "zigzag" in t.name]
    >>> ens = shipid.bootstrap(tracks, terms="linear", n=4, method="blocks", h=1.0,
    ...                        manoeuvres=[shipid.ZigZag(10)])
    >>> ens.intervals().loc["Yv", "lo"] <= ens.intervals().loc["Yv", "hi"]
    True
    """
    from .batch import check_executor, chunks, run_batch
    from .regression import FitResult, FitSettings, term_set
    from .regression import fit as _fit
    from .regression.terms import TermSet
    from .ship import resolve_ship
    from .track import Track

    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise InputError(f"bootstrap: the number of members must be a whole number >= 2, got {n!r}")
    if method not in METHODS + ("auto",):
        raise InputError(f"bootstrap: method must be one of {', '.join(METHODS)}, got {method!r}")
    if not (isinstance(level, (int, float)) and 0 < level < 1):
        raise InputError(f"bootstrap: level must be between 0 and 1, got {level!r}")
    check_executor(workers, scheduler)
    if isinstance(source, FitResult):
        base = source
        if "refine" in dict(base.provenance) or base.factors:
            # members are SVD refits: they cannot carry the refinement's coefficients and factors, so
            # their spread would not be the refined set's (its point values fall outside their bands)
            raise InputError("bootstrap of a refined set (or one with rudder/propeller factors) is not "
                             "supported: the members would be SVD refits without the refinement; "
                             "bootstrap the SVD fit (shipid.fit without refine)")
        if tracks is None:
            raise InputError("bootstrap of a FitResult needs the tracks it was fitted on (tracks=...)")
        tracks = [tracks] if isinstance(tracks, Track) else list(tracks)
        ship = resolve_ship(ship, tracks, fitted_for=base.ship,
                            definition=dict(base.provenance).get("ship_definition"), check=False)
    else:
        tracks = [source] if isinstance(source, Track) else list(source)
        ship = resolve_ship(ship, tracks, check=False)
        st = replace(FitSettings(), **options).validated()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            base = _fit(tracks, ship, term_set(terms), st)
    if not tracks:
        raise InputError("bootstrap: no tracks")
    if method == "auto":                 # whole tracks when there are enough of them, else time blocks
        method = "tracks" if len(tracks) >= 3 else "blocks"
    if method == "tracks" and len(tracks) < 2:
        raise InputError("bootstrap over tracks needs at least 2 tracks (use method 'blocks' or 'noise')")
    prov = dict(base.provenance)
    fixed = dict(prov.get("fixed") or ())
    weights = prov.get("weights")
    names = tuple(base.names)
    fit_terms = TermSet.from_names([nm for nm in names if nm not in fixed], name=base.set_name)
    settings = _member_settings(base)
    mans = tuple(manoeuvres or DEFAULT_MANOEUVRES())
    ctx = {"method": method, "seed": int(seed), "ship": ship, "terms": fit_terms, "settings": settings,
           "fixed": fixed, "weights_for": list(weights) if weights else None, "names": names, "base": base,
           "manoeuvres": mans, "dt": dt, "tracks": tracks}
    bl = None
    if method == "blocks":
        from .regression.data import regression_data

        data = regression_data(tracks, ship, settings, weights)
        bl = int(block_length) if block_length else block_length_rule(base, data, ship)
        if bl < 1:
            raise InputError("bootstrap: block_length must be >= 1")
        ctx.update(data=data, block_length=bl, tracks=tracks)
    elif method == "noise":
        from .noise import NoiseModel
        from .sim import replay

        if noise is None:
            models = [estimate_noise(t) for t in tracks]
        elif isinstance(noise, NoiseModel):
            models = [noise] * len(tracks)
        else:
            models = list(noise)
            if len(models) != len(tracks):
                raise InputError("bootstrap: give one noise model, or one per track")
        from .regression.data import regression_data

        data = regression_data(tracks, ship, settings, weights)
        replayed = []
        for t in _with_velocities(tracks, data):
            with warnings.catch_warnings():            # envelope advice: the point fit's, not news here
                warnings.simplefilter("ignore")
                r = replay(base, t, ship, dt=dt or 0.5)
            if r.diverged:
                raise InputError(f"bootstrap: the point fit diverges replaying track '{t.name}' ({r.reason}); "
                                 "use method 'tracks' or 'blocks'")
            replayed.append(r.track)
        ctx.update(replayed=replayed, noise=models)
    if method != "tracks":
        ctx["tracks"] = tracks
    nw = workers or 1
    tasks = [(ctx, c) for c in chunks(list(range(n)), 1 if (nw == 1 and scheduler is None) else 4 * nw)]
    if nw == 1 and scheduler is None:
        tasks = [(ctx, [k]) for k in range(n)]
    out = [m for part in run_batch(_run_members, tasks, workers=workers, scheduler=scheduler,
                                   desc=f"bootstrap ({method})", progress=progress) for m in part]
    ok = [(v, f) for v, f in out if v is not None]
    vals = np.array([v for v, _ in ok], float).reshape(-1, len(names))
    point_c = dict(base.coefficients)
    intervals = tuple((nm, *interval(vals[:, j], point_c[nm], level, INTERVAL)[::2]) for j, nm in enumerate(names)) \
        if len(ok) else tuple((nm, math.nan, math.nan) for nm in names)
    rule = (f"members refitted with the point fit's regularisation held fixed (added mass {settings.added_mass}"
            + (f", weight {settings.added_mass_weight:g}" if settings.added_mass_weight is not None else "")
            + (f", ridge {settings.ridge:g})" if settings.ridge is not None else ")"))
    if method == "noise":
        nm0 = ctx["noise"][0]
        rule += (f"; noise on the replayed tracks: {'given' if noise is not None else 'estimated'}, "
                 f"sigma_pos {nm0.sigma_pos_m:.3g} m, sigma_psi {nm0.sigma_psi_deg:.3g} deg, {nm0.rate_hz:.3g} Hz"
                 + (" (first track)" if len(tracks) > 1 else ""))
    if any(not (math.isfinite(lo) and math.isfinite(hi)) for _, lo, hi in intervals):
        raise InputError(f"bootstrap: {len(out) - len(ok)} of {n} member fits failed; no intervals")
    rec = EnsembleRecord(method=method, n=int(n), level=float(level), seed=int(seed), names=names,
                         members=tuple(tuple(map(float, v)) for v, _ in ok), intervals=intervals,
                         failed=len(out) - len(ok), block_length=bl, rule=rule, interval_rule=INTERVAL)
    point = replace(base, ensemble=rec)
    bands = _bands([_label(m) for m in mans], [f for _, f in ok], _predict_figures(base, ship, mans, dt), level,
                   INTERVAL)
    return Ensemble(fit=point, bands=bands, manoeuvres=mans)
