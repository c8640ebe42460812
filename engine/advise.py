"""Manoeuvre-design advice: which trial to run next so that the fit learns the most (issue 10).

The thesis (ch. 9) concludes that a set is only as good as the information in the manoeuvres it
is fitted on -- a turning circle cannot separate the ``|v|v``, ``|r|v`` ... terms because v and r
keep their sign, a zig-zag leaves the surge terms undetermined because u hardly varies -- and
recommends research on "the manoeuvres that are needed to provide enough information".  This
module answers that question for the fit at hand (docs/advise.md):

1. **Current information.**  The regression matrices of the fit's tracks are rebuilt with the
   fit's own settings (differentiation step h, filter, trimmed edges, row weights, the fitted
   columns of each equation -- fixed coefficients and fixed added masses are not columns).  Only
   the regressor matrix A matters for what the data determine, not the right-hand side, so the
   known-force mode and the values of the fixed coefficients do not enter.  Each column is scaled
   to unit norm, as the solver does (`solve.solve_equation`), and those scales are then **held
   fixed** for every candidate, so that all candidates are measured in the same units (re-scaling
   after adding rows would change the metric with the candidate).
2. **Candidates.**  A standard list of trials (`candidate_trials`): turning circles 15/25/35 deg
   to both sides, zig-zags 10/10, 20/20 and 35/5, a pull-out, spiral points (rudder steps held
   until the turn is steady) and a straight acceleration.  Each is *predicted with the current
   fit* -- the trial has not been run, so the fit is the best guess of the motion it would show --
   and its regression rows are computed from the predicted track with the same settings.  A
   candidate whose prediction diverges (or cannot be simulated) is reported with the reason and
   ranked last: the fit cannot say what it would teach, and running it on the real ship needs care.
3. **What a candidate adds.**  Its scaled rows are stacked under the current ones:

   * the smallest scaled singular value per equation, after / before (the weakest determined
     direction; a coefficient's standard error along it scales with 1 / s_min; values below
     1e-12 of the current largest are floored there, as in the log-det, so that a direction that
     stays numerically singular counts as no gain);
   * D-optimality: the gain in log det(A_s^T A_s) = 2 sum log s_i per equation and in total
     (singular values below 1e-12 of the largest are floored there, so a rank-deficient start has
     a finite gain);
   * the weakest directions of the current fit -- the right singular vectors of the smallest
     singular values: every direction below the fit's threshold (its *unresolved* directions)
     and at least the two smallest per equation -- and the singular value each has after adding
     the trial, ``sqrt(v^T A_new^T A_new v)``, in words with the coefficient names (primed), as the
     fit's own diagnostics write them: a direction that was below the threshold and is above it
     afterwards "becomes resolved"; otherwise the growth factor is given.

4. **Ranking** (``by``): ``"min_sv"`` (default) -- the geometric mean over the equations of the
   ratio of the smallest scaled singular value after / before; ``"d_opt"`` -- the total log-det
   gain.  Adding rows never removes information, so a longer trial has an advantage; the table
   therefore also gives both figures per minute of trial time (``min_sv_gain_per_min`` as a
   factor per minute, ``d_opt_per_min``), and ``by="min_sv_per_min"`` / ``"d_opt_per_min"`` rank by
   them.  Repeating a trial the data already hold raises every singular value by about the same
   factor (sqrt 2 for an identical repeat), while a trial that excites a new direction raises the
   smallest one by orders of magnitude, so the ``min_sv`` ranking is not dominated by length.

The advice assumes the current fit predicts the candidates' motion well enough for their
*regressors*; a fit from one small zig-zag extrapolates to a turning circle, so the figures are
estimates.  tests/test_advise.py checks the advice on MMG truth for two ships: the top-ranked
trial, run with the true model and added to the fit, predicts a held-out manoeuvre better than
the lowest-ranked one.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
import pandas as pd

from .errors import InputError, ShipidWarning

__all__ = ["Candidate", "Advice", "candidate_trials", "advise", "parse_target", "RANKINGS"]

#: ranking criteria of `advise` (``by``), in words
RANKINGS = {
    "min_sv": "geometric mean over the equations of the smallest scaled singular value after / before",
    "d_opt": "D-optimality: total gain of log det(A_s^T A_s) over the equations (column scaling of the current data)",
    "min_sv_per_min": "the min_sv gain per minute of trial time (gain ** (60 s / duration))",
    "d_opt_per_min": "the D-optimality gain per minute of trial time",
    "target": "c-optimality: the linearised standard deviation of the target figure (e.g. the tactical diameter "
              "of a 35 deg turn) after / before; smaller is better",
}
#: the figure a target manoeuvre is judged by, per kind (advise(target=...))
TARGET_FIGURES = {"turning": "tactical_diameter_L", "zigzag": "overshoot_1_deg"}
#: relative step of the central differences of the target figure (of |coefficient|, floor: its std error)
TARGET_STEP = 1e-2
#: singular values below this fraction of the current largest are floored in the log-det
LOGDET_FLOOR = 1e-12
#: the weakest directions followed per equation (at least; every unresolved one besides)
N_WEAK = 2
#: a growth factor below this is "little change" in the words
NOTABLE = 1.5


@dataclass(frozen=True)
class Candidate:
    """A candidate trial: its label, the manoeuvre object (`sim.TurningCircle`, `ZigZag`,
    `Acceleration` or `Schedule`) and the duration in s (None: the manoeuvre's own stop rule)."""
    label: str
    manoeuvre: object
    duration: float | None = None


def _steps(levels_deg: Sequence[float], hold: float, rps: float, ramp: float = 1e-3) -> tuple:
    """A schedule of rudder *commands* (rate-limited by the steering gear) held `hold` s each."""
    t, d = [0.0], [0.0]
    now = 0.0
    for lev in levels_deg:
        t += [now + ramp]
        d += [math.radians(lev)]
        now += hold
        t += [now]
        d += [math.radians(lev)]
    return tuple(t), tuple(d), tuple(rps for _ in t)


def candidate_trials(ship, *, speed: float | None = None, rps: float | None = None) -> list[Candidate]:
    """The standard list of candidate trials for `ship` (docs/advise.md#candidates).

    Turning circles 15, 25, 35 deg to starboard and port (to 720 deg heading change); zig-zags
    10/10, 20/20 and 35/5 (first rudder to starboard, 5 reversals); a pull-out (20 deg starboard
    held 15 L/U until the turn is steady, then amidships for 20 L/U: the yaw-rate decay); spiral
    points (rudder steps 10, 5, 2, -2, -5, -10 deg, each held 12 L/U until the turn is steady:
    the steady r-delta points a reverse spiral measures, here reached by holding the rudder, which
    is equivalent for a directionally stable ship); a straight acceleration from half the approach
    speed.  rps: the propeller rate of the pull-out and spiral schedules (default: trimmed for a
    steady straight run at `speed` with the ship's MMG model, as the other manoeuvres use).
    """
    from .sim import Acceleration, Schedule, TurningCircle, ZigZag, trim_rps

    U = ship.approach_speed if speed is None else float(speed)
    if rps is None:
        rps = trim_rps(ship, U)
    T = ship.L / U                                   # the ship's time scale, s
    out = [Candidate(f"turning {a:g} deg {side}", TurningCircle(float(a), side))
           for a in (15, 25, 35) for side in ("starboard", "port")]
    out += [Candidate("zig-zag 10/10", ZigZag(10.0)), Candidate("zig-zag 20/20", ZigZag(20.0)),
            Candidate("zig-zag 35/5", ZigZag(35.0, 5.0))]
    hold_turn, hold_free = 15.0 * T, 20.0 * T
    t = (0.0, 1e-3, hold_turn, hold_turn + 1e-3, hold_turn + hold_free)
    d = (0.0, math.radians(20.0), math.radians(20.0), 0.0, 0.0)
    out.append(Candidate("pull-out 20 deg", Schedule(t, d, tuple(rps for _ in t), rate_limited=True)))
    ts, ds, ns = _steps((10, 5, 2, -2, -5, -10), 12.0 * T, rps)
    out.append(Candidate("spiral points +-2/5/10 deg", Schedule(ts, ds, ns, rate_limited=True)))
    out.append(Candidate("acceleration from half speed", Acceleration()))
    return out


# ----------------------------------------------------------------------------- the information

@dataclass(frozen=True)
class _Eq:
    """One equation's current information: scaled matrix in R form, fixed scales, SVD."""
    eq: str
    names: tuple
    scale: np.ndarray      # column norms of the current weighted A (held fixed)
    primed: np.ndarray     # primed factor per column
    R: np.ndarray          # R of the QR of the current scaled A (same Gram matrix, n x n)
    s: np.ndarray          # current scaled singular values, descending
    Vt: np.ndarray
    threshold: float       # the fit's singular-value threshold (absolute, scaled)


def _columns(data: pd.DataFrame, names: Sequence[str]) -> np.ndarray:
    from .regression.terms import parse_term, regressor

    sw = np.sqrt(data["weight"].to_numpy(float)) if "weight" in data else np.ones(len(data))
    if not names:
        return np.zeros((len(data), 0))
    A = np.column_stack([regressor(parse_term(n), data) for n in names]) * sw[:, None]
    if not np.all(np.isfinite(A)):
        raise InputError("non-finite values in the regression data")
    return A


def _rows(data: pd.DataFrame) -> pd.DataFrame:
    if "weight" in data and np.any(data["weight"].to_numpy() == 0):
        attrs = dict(data.attrs)
        data = data.loc[data["weight"].to_numpy() > 0].reset_index(drop=True)
        data.attrs.update(attrs)
    return data


def _r_factor(As: np.ndarray) -> np.ndarray:
    if As.shape[0] >= As.shape[1]:
        return np.linalg.qr(As, mode="r")
    return As


def _current(fit, data: pd.DataFrame, ship, settings) -> list[_Eq]:
    from .regression.fit import nondim_scales
    from .regression.terms import nondimensional_factor, parse_term

    rho, L, d, U = nondim_scales(ship)
    out = []
    for ef in fit.equations:
        names = tuple(ef.names)
        if not names:
            continue
        A = _columns(data, names)
        norms = np.linalg.norm(A, axis=0)
        zero = norms <= 1e-300 * max(1.0, float(norms.max(initial=0.0)))
        scale = np.where(zero, 1.0, norms)
        As = A / scale
        _, s, Vt = np.linalg.svd(As, full_matrices=False)
        s_max = float(s[0]) if s.size else 0.0
        rank = settings.rank_for(ef.equation)
        if rank is not None and 0 < rank <= len(s):
            thr = float(s[rank - 1])
        else:
            thr = settings.rcond_for(ef.equation) * s_max
        pf = np.array([nondimensional_factor(parse_term(n), rho, L, d, U) for n in names])
        out.append(_Eq(ef.equation, names, scale, pf, _r_factor(As), s, Vt, thr))
    return out


def _logdet(s: np.ndarray, s_max0: float) -> float:
    floor = LOGDET_FLOOR * s_max0 if s_max0 > 0 else 1e-300
    return float(2.0 * np.sum(np.log(np.maximum(s, floor))))


@dataclass(frozen=True)
class Direction:
    """A weak direction of the current fit: equation, primed combination, singular value, whether
    it is below the fit's threshold (unresolved)."""
    label: str             # "X1": the weakest of equation X, "X2" the next ...
    equation: str
    combination: str       # primed coefficients, largest |weight| = 1 (as the fit's diagnostics)
    singular_value: float
    unresolved: bool
    vector: tuple          # the right singular vector (scaled coordinates)


def _weak(e: _Eq) -> list[Direction]:
    from .regression.solve import _signed

    n = len(e.s)
    below = int(np.sum(e.s <= e.threshold))
    k = min(n, max(N_WEAK, below))
    out = []
    for i in range(n - 1, n - 1 - k, -1):
        v = e.Vt[i]
        d_pr = v / e.scale * e.primed
        big = float(np.max(np.abs(d_pr))) if d_pr.size else 0.0
        if big > 0:
            d_pr = d_pr / big
        order = np.argsort(-np.abs(d_pr))
        sig = [(e.names[j], float(d_pr[j])) for j in order if abs(d_pr[j]) >= 0.05]
        out.append(Direction(f"{e.eq}{n - i}", e.eq, _signed(sig), float(e.s[i]), bool(e.s[i] <= e.threshold),
                             tuple(float(a) for a in v)))
    return out


def _growth_words(dirs: Sequence[Direction], after: Sequence[float], thresholds: dict) -> str:
    """In words: which weak directions become resolved, and the largest growths."""
    resolved, grown, stays = [], [], []
    for d, s_new in zip(dirs, after):
        g = s_new / d.singular_value if d.singular_value > 0 else math.inf
        if d.unresolved:
            if s_new > thresholds[d.equation]:
                resolved.append(f"{d.label} (s {d.singular_value:.1e} -> {s_new:.1e})")
            else:
                stays.append(d.label)
        elif g >= NOTABLE:
            grown.append((g, f"{d.label} x{g:.3g}"))
    parts = []
    if resolved:
        parts.append("resolves " + ", ".join(resolved))
    if stays:
        parts.append("leaves " + ", ".join(stays) + " unresolved")
    if grown:
        grown.sort(key=lambda x: -x[0])
        parts.append("strengthens " + ", ".join(w for _, w in grown))
    if not resolved and not grown:
        best = max((s / d.singular_value for d, s in zip(dirs, after) if d.singular_value > 0 and not d.unresolved),
                   default=1.0)
        parts.append(f"little change to the weakest directions (at most x{best:.3g})")
    return "; ".join(parts)


# ----------------------------------------------------------------------------- the advice

@dataclass(frozen=True, eq=False, repr=False)
class Advice:
    """The ranked candidate trials of `advise`.

    ``table``: one row per candidate, best first (rank, trial, duration_s, rows, diverged, reason;
    per equation ``min_sv_<eq>`` after, ``ratio_<eq>`` after / before, ``d_opt_<eq>``; the totals
    ``min_sv_gain``, ``min_sv_gain_per_min``, ``d_opt``, ``d_opt_per_min``; ``resolves`` in words).
    ``before``: {equation: (smallest scaled singular value, log det)} of the current data;
    ``weak``: the followed weak directions; ``candidates``: the Candidate per table row.
    """
    table: pd.DataFrame
    by: str
    before: dict
    weak: tuple
    candidates: tuple
    set_name: str = ""
    ship: str = ""
    tracks: tuple = ()
    target: dict | None = None   # {'label', 'value', 'sd', 'outside_envelope'}: the target figure, its
    #                              prediction and sd now, the share (0..1) of that prediction outside the envelope

    @property
    def criterion(self) -> str:
        return RANKINGS[self.by]

    @property
    def best(self) -> Candidate:
        """The top-ranked candidate."""
        return self.candidates[0]

    def candidate(self, label: str) -> Candidate:
        for c in self.candidates:
            if c.label == label:
                return c
        raise InputError(f"no candidate trial {label!r}")

    def words(self, top: int | None = None) -> str:
        """The advice in words: the criterion, the current weak directions, and per ranked trial
        what it adds."""
        lines = [f"ranked by {self.by}: {self.criterion}"]
        lines.append("current data (" + ", ".join(self.tracks) + "): smallest scaled singular value "
                     + ", ".join(f"{eq} {mn:.2e}" for eq, (mn, _) in self.before.items())
                     + "; the weakest directions (primed coefficients):")
        for d in self.weak:
            lines.append(f"  {d.label}: {d.combination} (s {d.singular_value:.2e}"
                         + (", unresolved: below the fit's threshold)" if d.unresolved else ")"))
        if self.target is not None:
            out = self.target.get("outside_envelope", 0.0)
            ext = (f" ({100 * out:.0f} % of that prediction outside the fitted envelope: an extrapolation, which "
                   "the linearised sd does not cover)" if out > 0 else "")
            lines.append(f"target: {self.target['label']} = {self.target['value']:.4g} predicted now{ext}, linearised "
                         f"standard deviation {self.target['sd']:.3g} (from the fit's residuals; a trial's "
                         "target_ratio is that sd with the trial added, over the current one)")
        rows = self.table if top is None else self.table.head(top)
        for _, r in rows.iterrows():
            if r["diverged"]:
                lines.append(f"{r['rank']}. {r['trial']}: not rated: {r['reason']} (what it would add is unknown, "
                             f"possibly much: an unstable fit cannot predict the trial that would correct it)")
                continue
            per = ", ".join(f"{eq} x{r[f'ratio_{eq}']:.3g}" for eq in self.before)
            tgt = (f"target sd x{r['target_ratio']:.3g}; " if self.target is not None else "")
            lines.append(f"{r['rank']}. {r['trial']} ({r['duration_s']:.0f} s): {tgt}smallest singular value "
                         f"x{r['min_sv_gain']:.3g} ({per}), log det +{r['d_opt']:.3g}; {r['resolves']}")
        return "\n".join(lines)

    def summary(self, top: int | None = None) -> str:
        """The ranked table (with units) and the words, as ``shipid advise`` prints them."""
        cols = ["rank", "trial", "duration_s", "min_sv_gain", "min_sv_gain_per_min", "d_opt", "d_opt_per_min"]
        cols += [f"ratio_{eq}" for eq in self.before]
        if self.target is not None:
            cols += ["target_sd", "target_ratio"]
        t = (self.table if top is None else self.table.head(top))[cols]
        head = (f"manoeuvre-design advice for set '{self.set_name}' of ship '{self.ship}' "
                f"({len(self.table)} candidate trials)\n"
                "  duration_s: s; min_sv_gain, ratio_*: smallest scaled singular value after / before (factor); "
                "*_per_min: per minute of trial; d_opt: gain of log det(A_s^T A_s) (nepers)"
                + ("; target_sd: linearised standard deviation of the target figure with the trial (its unit), "
                   "target_ratio: after / before" if self.target is not None else ""))
        return head + "\n" + t.to_string(index=False, float_format=lambda x: f"{x:.4g}") + "\n\n" + self.words(top)

    def to_dict(self, top: int | None = None) -> dict:
        """JSON-ready: criterion, before, weak directions, and the table rows."""
        rows = self.table if top is None else self.table.head(top)
        return {"by": self.by, "criterion": self.criterion, "set": self.set_name, "ship": self.ship,
                "target": self.target,
                "tracks": list(self.tracks),
                "before": {eq: {"min_sv": mn, "log_det": ld} for eq, (mn, ld) in self.before.items()},
                "weak": [{"label": d.label, "equation": d.equation, "combination": d.combination,
                          "singular_value": d.singular_value, "unresolved": d.unresolved} for d in self.weak],
                "trials": [{k: (v.item() if isinstance(v, np.generic) else v) for k, v in r.items()}
                           for r in rows.to_dict(orient="records")]}

    def __repr__(self) -> str:
        return (f"Advice({len(self.table)} candidates ranked by {self.by}; best: "
                f"{self.table['trial'].iloc[0] if len(self.table) else 'none'})")

    def _repr_html_(self) -> str:
        return f"<p>{self.__repr__()}</p>" + self.table.to_html(float_format=lambda x: f"{x:.4g}")


def parse_target(spec) -> tuple:
    """(manoeuvre, figure, label) of a target: ``"turning[:RUDDER[:SIDE]]"`` (tactical diameter) or
    ``"zigzag[:RUDDER[:SWITCH[:SIDE]]]"`` (first overshoot), optionally ``"@figure"`` (e.g.
    ``"turning:35:port@advance_L"``); or a (manoeuvre, figure) pair."""
    from .sim import TurningCircle, ZigZag

    if isinstance(spec, tuple) and len(spec) == 2:
        man, fig = spec
        kind = "turning" if isinstance(man, TurningCircle) else "zigzag" if isinstance(man, ZigZag) else None
        if kind is None:
            raise InputError("advise: a target is a turning circle or a zig-zag")
        return man, str(fig), f"{fig} of {_target_label(man)}"
    if not isinstance(spec, str) or not spec.strip():
        raise InputError(f"advise: target must be like 'turning:35:starboard' or 'zigzag:20:20', got {spec!r}")
    body, _, fig = spec.strip().partition("@")
    parts = body.split(":")
    kind, args = parts[0], parts[1:]
    sides = ("starboard", "port")

    def num(text, what):
        try:
            v = float(text)
        except ValueError:
            raise InputError(f"advise: target {spec!r}: {what} must be a number of degrees, got {text!r}") from None
        if not (math.isfinite(v) and 0 < v <= 45):
            raise InputError(f"advise: target {spec!r}: {what} must be in (0, 45] deg, got {text}")
        return v
    side = args[-1] if args and args[-1] in sides else "starboard"
    nums = [a for a in args if a not in sides]
    if kind == "turning" and len(nums) <= 1:
        man = TurningCircle(num(nums[0], "the rudder angle") if nums else 35.0, side)
    elif kind == "zigzag" and len(nums) <= 2:
        rud = num(nums[0], "the rudder angle") if nums else 20.0
        man = ZigZag(rud, num(nums[1], "the switching heading") if len(nums) > 1 else None, first=side)
    else:
        raise InputError(f"advise: target must be like 'turning:35:starboard' or 'zigzag:20:20:port', got {spec!r}")
    fig = fig or TARGET_FIGURES[kind]
    known = ("advance_L", "transfer_L", "tactical_diameter_L") if kind == "turning" else ("overshoot_1_deg",
                                                                                          "overshoot_2_deg")
    if fig not in known:
        raise InputError(f"advise: target {spec!r}: figure must be one of {', '.join(known)}")
    return man, fig, f"{fig} of {_target_label(man)}"


def _target_label(man) -> str:
    from .uncertainty import _label

    return _label(man)


def _target_point(fit, ship, man, fig, dt) -> tuple[float, float]:
    """(predicted target figure, share 0..1 of that prediction outside the fitted envelope); NaN
    figure when it diverges."""
    from .envelope import outside_fraction
    from .sim import predict
    from .uncertainty import _figures

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = predict(fit, ship, man, dt=dt)
    if run.diverged:
        return math.nan, math.nan
    return float(_figures(run.track, ship.L).get(fig, math.nan)), outside_fraction(run.track)


def _target_value(fit, ship, man, fig, dt) -> float:
    return _target_point(fit, ship, man, fig, dt)[0]


def _target_gradient(fit, ship, man, fig, dt, eqs) -> dict:
    """{equation: d figure / d x_s} (scaled coordinates of each equation, as in `_current`), by
    central differences of the predicted figure; a coefficient whose perturbed prediction
    diverges gets NaN (reported)."""
    coeffs = dict(fit.coefficients)
    out = {}
    for e in eqs:
        g = np.zeros(len(e.names))
        # a coefficient at (or near) zero is stepped by 1e-3 of the equation's largest contribution
        big = max((abs(coeffs[n]) * e.scale[k] for k, n in enumerate(e.names)), default=0.0)
        for j, n in enumerate(e.names):
            x = coeffs[n]
            step = TARGET_STEP * max(abs(x), 1e-3 * big / e.scale[j], 1e-300)
            vals = []
            for sgn in (1.0, -1.0):
                c = dict(coeffs)
                c[n] = x + sgn * step
                vals.append(_target_value(replace(fit, coefficients=tuple(c.items())), ship, man, fig, dt))
            g[j] = (vals[0] - vals[1]) / (2 * step) / e.scale[j]      # per unit of the scaled coefficient
        out[e.eq] = g
    return out


def _target_sd(eqs, grads, sigma, svals_vts) -> float:
    """Linearised standard deviation of the target figure: sqrt(sum_e sigma_e^2 g_e^T (A_s^T A_s)^+ g_e)
    with singular values floored at LOGDET_FLOOR of the current largest (a singular direction then
    carries a huge, finite variance rather than none)."""
    var = 0.0
    for e, (sv, vt) in zip(eqs, svals_vts):
        g = grads[e.eq]
        if not np.all(np.isfinite(g)):
            return math.nan
        floor = max(LOGDET_FLOOR * float(e.s[0]), 1e-300)
        var += sigma[e.eq] ** 2 * float(np.sum((vt @ g / np.maximum(sv, floor)) ** 2))
    return math.sqrt(var)


def _candidate_dt(ship, h: float, dt: float | None) -> float:
    """The simulation step of the candidates: given, or the largest h / k not above the default
    step, so that the fit's h is a whole number of samples."""
    if dt is not None:
        return float(dt)
    from .sim import default_dt

    d0 = default_dt(ship)
    k = max(1, math.ceil(h / d0 - 1e-9))
    return h / k


def advise(fit, tracks, ship=None, candidates: Sequence[Candidate] | None = None, by: str | None = None,
           dt: float | None = None, speed: float | None = None, rps: float | None = None, target=None) -> Advice:
    """Rank candidate trials by what they would add to the fit's information (module docstring).

    fit: a FitResult; tracks: the tracks it was fitted on (their regression rows are the current
    information); ship: default the ship the set was fitted for; candidates: default
    `candidate_trials(ship)`; by: one of RANKINGS; dt: the candidates' simulation step (default
    the largest h / k not above the ship's default step); speed, rps: the approach condition of the
    candidates (default the ship file's approach speed and the rps trimmed with its MMG model; for a
    ship file without a hull section, the median rps of the tracks); target: a manoeuvre whose
    figure the next trial should make more certain (`parse_target`: ``"turning:35:port"``,
    ``"zigzag:20:20"``, ``"...@advance_L"``): the table gains ``target_sd`` (linearised standard
    deviation of that figure with the trial added) and ``target_ratio`` (after / before), and the
    default ranking becomes ``by="target"`` (c-optimality).
    """
    from .regression.data import regression_data
    from .ship import resolve_ship
    from .sim import predict
    from .track import Track

    tgt = parse_target(target) if target is not None else None
    if by is None:
        by = "target" if tgt is not None else "min_sv"
    if by == "target" and tgt is None:
        raise InputError("advise: by='target' needs a target manoeuvre (e.g. target='turning:35:starboard')")
    if by not in RANKINGS:
        raise InputError(f"advise: by must be one of {', '.join(RANKINGS)}, got {by!r}")
    if not hasattr(fit, "equations") or not hasattr(fit, "settings"):
        raise InputError("advise: expected a fitted coefficient set (FitResult)")
    tracks = [tracks] if isinstance(tracks, Track) else list(tracks)
    if not tracks:
        raise InputError("advise: give the tracks the set was fitted on (their rows are the current information)")
    prov = dict(fit.provenance)
    ship = resolve_ship(ship, tracks, fitted_for=fit.ship, definition=prov.get("ship_definition"), check=False)
    fitted = tuple(prov.get("tracks") or ())
    given = tuple(t.name for t in tracks)
    if fitted and sorted(fitted) != sorted(given):
        from .errors import warn

        warn(f"advise: the set was fitted on {', '.join(fitted)}, the tracks given are {', '.join(given)}: the "
             f"current information is that of the tracks given")
    h = prov.get("h_s") or fit.settings.h
    settings = replace(fit.settings, h=float(h)) if h else fit.settings
    data = _rows(regression_data(tracks, ship, settings, prov.get("weights")))
    eqs = _current(fit, data, ship, settings)
    if not eqs:
        raise InputError("advise: the set has no fitted coefficients")
    before = {e.eq: (float(e.s[-1]), _logdet(e.s, float(e.s[0]))) for e in eqs}
    weak = [d for e in eqs for d in _weak(e)]
    thresholds = {e.eq: e.threshold for e in eqs}
    if rps is None and ship.hull is None:    # no MMG hull to trim the rps: the tracks' propeller rate
        n = data["n_rps"].to_numpy(float) if "n_rps" in data else np.zeros(0)
        if not n.size or not np.all(np.isfinite(n)):
            raise InputError(f"advise: ship '{ship.name}' has no [hull] section to trim the candidates' rps and the "
                             f"tracks hold no n_rps: give rps")
        rps = float(np.median(n))
    cands = list(candidate_trials(ship, speed=speed, rps=rps) if candidates is None else candidates)
    if not cands:
        raise InputError("advise: no candidate trials")
    step = _candidate_dt(ship, settings.h if settings.h else 1.0, dt)
    target_info = None
    if tgt is not None:
        t_man, t_fig, t_label = tgt
        t_point, t_outside = _target_point(fit, ship, t_man, t_fig, step)
        if not math.isfinite(t_point):
            raise InputError(f"advise: the current fit's prediction of the target ({t_label}) diverges or has no such "
                             "figure: no linearised variance to reduce")
        grads = _target_gradient(fit, ship, t_man, t_fig, step, eqs)
        sigma = {ef.equation: float(ef.residual_rms) for ef in fit.equations if ef.names}
        sd0 = _target_sd(eqs, grads, sigma, [(e.s, e.Vt) for e in eqs])
        if not math.isfinite(sd0):
            raise InputError(f"advise: a perturbed prediction of the target ({t_label}) diverges: its sensitivity to "
                             "the coefficients is not defined")
        target_info = {"label": t_label, "value": t_point, "sd": sd0, "outside_envelope": t_outside}
    rows = []
    for c in cands:
        row = {"trial": c.label, "diverged": False, "reason": ""}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ShipidWarning)     # a candidate is an extrapolation
                run = predict(fit, ship, c.manoeuvre, duration=c.duration, dt=step, speed=speed, rps=rps,
                              name=c.label.replace(" ", "_"))
        except InputError as exc:
            run, row["diverged"], row["reason"] = None, True, f"cannot be simulated: {exc}"
        if run is not None and run.diverged:
            row["diverged"], row["reason"] = True, f"the current fit's prediction {run.reason}"
        row["duration_s"] = (float(run.track.data["t_s"].iloc[-1] - run.track.data["t_s"].iloc[0])
                             if run is not None and len(run.track) else math.nan)
        if not row["diverged"]:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ShipidWarning)
                    cdata = _rows(regression_data([run.track], ship, settings))
            except InputError as exc:
                row["diverged"], row["reason"] = True, f"no regression rows: {exc}"
        if row["diverged"]:
            row.update(rows=0, resolves="")
            rows.append(row)
            continue
        row["rows"] = int(len(cdata))
        after_weak, d_tot, logs, svt = [], 0.0, [], []
        for e in eqs:
            Ac = _columns(cdata, e.names) / e.scale
            _, s_new, vt_new = np.linalg.svd(np.vstack([e.R, Ac]), full_matrices=False)
            svt.append((s_new, vt_new))
            mn0, ld0 = before[e.eq]
            floor = max(LOGDET_FLOOR * float(e.s[0]), 1e-300)
            ratio = float(max(s_new[-1], floor) / max(mn0, floor))
            d_eq = _logdet(s_new, float(e.s[0])) - ld0
            row[f"min_sv_{e.eq}"] = float(s_new[-1])
            row[f"ratio_{e.eq}"] = ratio
            row[f"d_opt_{e.eq}"] = d_eq
            d_tot += d_eq
            logs.append(math.log(ratio) if ratio > 0 else -math.inf)
            for d in (w for w in weak if w.equation == e.eq):
                v = np.asarray(d.vector)
                after_weak.append(float(math.sqrt(d.singular_value ** 2 + float(np.sum((Ac @ v) ** 2)))))
        gain = math.exp(sum(logs) / len(logs))
        minutes = row["duration_s"] / 60.0 if row["duration_s"] > 0 else math.nan
        row.update(min_sv_gain=gain, d_opt=d_tot,
                   min_sv_gain_per_min=gain ** (1.0 / minutes) if minutes > 0 else math.nan,
                   d_opt_per_min=d_tot / minutes if minutes > 0 else math.nan,
                   resolves=_growth_words(weak, after_weak, thresholds))
        if target_info is not None:
            sd = _target_sd(eqs, grads, sigma, svt)
            row.update(target_sd=sd, target_ratio=sd / target_info["sd"] if target_info["sd"] > 0 else math.nan)
        rows.append(row)
    key = {"min_sv": "min_sv_gain", "d_opt": "d_opt", "min_sv_per_min": "min_sv_gain_per_min",
           "d_opt_per_min": "d_opt_per_min", "target": "target_ratio"}[by]
    sign = 1.0 if by == "target" else -1.0        # the target's sd: smaller is better

    def score(i):
        v = rows[i].get(key)
        return sign * v if v is not None and math.isfinite(v) else math.inf
    order = sorted(range(len(rows)), key=lambda i: (rows[i]["diverged"], score(i), i))
    cols = ["rank", "trial", "duration_s", "rows", "diverged", "reason"]
    for e in eqs:
        cols += [f"min_sv_{e.eq}", f"ratio_{e.eq}", f"d_opt_{e.eq}"]
    cols += ["min_sv_gain", "min_sv_gain_per_min", "d_opt", "d_opt_per_min", "resolves"]
    if target_info is not None:
        cols += ["target_sd", "target_ratio"]
    table = pd.DataFrame([{**{k: math.nan for k in cols}, **rows[i], "rank": r + 1} for r, i in enumerate(order)],
                         columns=cols)
    table["rows"] = table["rows"].astype(int)
    table["diverged"] = table["diverged"].astype(bool)
    return Advice(table=table, by=by, before=before, weak=tuple(weak), candidates=tuple(cands[i] for i in order),
                  set_name=fit.set_name, ship=ship.name, tracks=given, target=target_info)
