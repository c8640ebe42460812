"""Identification: tracks -> regression matrices -> coefficients with SVD diagnostics (thesis ch. 6).

Per equation (thesis eqs. 6.1-6.8, with the rigid-body terms about midship of DESIGN §6):

    sum X_i phi_i + X_P + X_R = m (udot - v r - x_G r^2)
    sum Y_i phi_i + Y_R       = m (vdot + u r + x_G rdot)
    sum N_i phi_i + N_R       = I_z rdot + m x_G (vdot + u r),     I_z = I_zG + m x_G^2

i.e. A x = b with A the regressors and b the rigid-body side minus the known forces.  With
``xg=False`` the origin is taken at the CG (x_G = 0, I_z = I_zG), as the thesis effectively does.

Solving: the columns of A are scaled to unit norm, A_s = U S V^T, and x_s = V S^+ U^T b with the
singular values below ``rcond * s_max`` (or beyond a chosen rank) discarded, optionally with ridge
filter factors s^2 / (s^2 + k); then x = x_s / ||a_j||.  The discarded right singular vectors are the
*unresolved directions*: coefficient combinations the data cannot determine.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from . import columns as C
from .errors import InputError
from .kinematics import FilterSpec, parse_filter, track_kinematics
from .mmg import ARRAY, MMGModel
from .ship import Ship
from .terms import Term, TermSet, nondimensional_factor, parse_term, regressor
from .track import Track

KNOWN_MODES = ("auto", "model", "thrust", "columns")
KX, KY, KN = "known_X_N", "known_Y_N", "known_N_Nm"
TRACK_COL = "track"


@dataclass(frozen=True)
class FitSettings:
    """Numerical settings of a fit.

    h: differentiation step in s (None: 1 s at full scale, Froude-scaled: 1/sqrt(scale) s);
    filter: 'none' | 'ma:N' | 'savgol:N,P' (applied to x, y, psi on the h-grid before Richardson
    differentiation) | 'rts' (Kalman/RTS smoother of the kinematic states, engine/smoothing.py:
    for measured, noisy tracks);
    rcond: relative singular-value threshold (of the column-scaled matrix); rcond_eq: per equation;
    rank: optional {'X': n, 'Y': n, 'N': n} chosen rank per equation (overrides rcond);
    ridge: Tikhonov factor k on the column-scaled matrix (dimensionless, compare with s_i^2);
    solver: 'svd' or 'lstsq' (numpy least squares, as a cross-check; no truncation);
    xg: include the x_G rigid-body terms (origin midship) or take x_G = 0;
    known: where the known forces come from: 'model' (propeller/rudder models of the ship file on
    the measured kinematics), 'thrust' (measured thrust_N for X_P, rudder from the model),
    'columns' (X_N, Y_N, N_Nm columns of the track), 'auto' (columns if present, else model);
    trim_edges: drop this many rows at each end of every track: the first/last two rows come from
    the one-sided formulas 6.29/6.30 whose truncation error is ~1e4 x the interior one on turning
    tracks (tests/test_verification_thesis.py); the thesis keeps them (default 0).
    """
    h: float | None = None
    filter: str = "none"
    rcond: float = 1e-9
    rank: tuple = ()          # (("X", 5), ("Y", 10)) -- hashable form of a dict
    rcond_eq: tuple = ()      # (("Y", 1e-6),) per-equation thresholds overriding rcond
    ridge: float = 0.0
    solver: str = "svd"
    xg: bool = True
    known: str = "auto"
    trim_edges: int = 0       # rows dropped at each end of each track (the one-sided eqs. 6.29/6.30 rows)

    def rank_for(self, eq: str) -> int | None:
        return dict(self.rank).get(eq)

    def rcond_for(self, eq: str) -> float:
        return dict(self.rcond_eq).get(eq, self.rcond)

    def validated(self) -> "FitSettings":
        if self.h is not None and not (math.isfinite(self.h) and self.h > 0):
            raise InputError(f"h (differentiation step) must be > 0 s, got {self.h}")
        if self.filter != "rts":
            parse_filter(self.filter)
        if not (math.isfinite(self.rcond) and 0 <= self.rcond < 1):
            raise InputError(f"rcond must lie in [0, 1), got {self.rcond}")
        if not (math.isfinite(self.ridge) and self.ridge >= 0):
            raise InputError(f"ridge factor k must be >= 0, got {self.ridge}")
        if self.solver not in ("svd", "lstsq"):
            raise InputError(f"solver must be 'svd' or 'lstsq', got {self.solver!r}")
        if self.known not in KNOWN_MODES:
            raise InputError(f"known must be one of {', '.join(KNOWN_MODES)}, got {self.known!r}")
        if not isinstance(self.trim_edges, int) or self.trim_edges < 0:
            raise InputError(f"trim_edges must be a whole number >= 0, got {self.trim_edges!r}")
        for eq, r in self.rcond_eq:
            if eq not in ("X", "Y", "N") or not (isinstance(r, (int, float)) and math.isfinite(r) and 0 <= r < 1):
                raise InputError(f"rcond per equation must be given as X=r,Y=r,N=r with 0 <= r < 1, got {eq}={r}")
        for eq, n in self.rank:
            if eq not in ("X", "Y", "N") or not isinstance(n, int) or n < 0:
                raise InputError(f"rank must be given as X=n,Y=n,N=n with n >= 0, got {eq}={n}")
        return self


def parse_rank(spec: str | None) -> tuple:
    """'X=5,Y=10,N=10' -> (('X', 5), ('Y', 10), ('N', 10))."""
    if not spec:
        return ()
    out = []
    for part in spec.split(","):
        eq, _, n = part.partition("=")
        eq = eq.strip()
        try:
            val = int(n)
        except ValueError:
            raise InputError(f"rank '{spec}': expected X=n,Y=n,N=n, got '{part}'") from None
        if eq not in ("X", "Y", "N") or val < 0:
            raise InputError(f"rank '{spec}': expected X=n,Y=n,N=n with n >= 0, got '{part}'")
        out.append((eq, val))
    return tuple(out)


def default_h(ship: Ship, tracks: Sequence[Track] = ()) -> float:
    """1 s at full scale (thesis ch. 7), Froude-scaled to the ship's scale; not finer than the
    coarsest sampling interval of the tracks (e.g. a 2 s simulated track is differentiated at 2 s)."""
    h = 1.0 / math.sqrt(ship.scale)
    for tr in tracks:
        t = tr.data[C.T].to_numpy() if C.T in tr.data else np.zeros(0)
        if t.size > 1:
            h = max(h, float(np.median(np.diff(t))))
    return h


# ----------------------------------------------------------------------------- regression data

def known_forces(kin: pd.DataFrame, ship: Ship, mode: str, where: str = "track") -> pd.DataFrame:
    """Known force columns (KX, KY, KN) on a kinematics table."""
    have_cols = all(c in kin.columns for c in (C.FX, C.FY, C.FN))
    if mode == "auto":
        mode = "columns" if have_cols else "model"
    if mode == "columns":
        if not have_cols:
            raise InputError(f"{where}: known='columns' needs columns X_N, Y_N, N_Nm")
        return pd.DataFrame({KX: kin[C.FX], KY: kin[C.FY], KN: kin[C.FN]}, index=kin.index)
    for col in (C.DELTA, C.N_PROP):
        if col not in kin.columns:
            raise InputError(f"{where}: known forces from the propeller/rudder models need column {col}")
    n = kin[C.N_PROP].to_numpy()
    if np.any(n < 0):
        i = int(np.flatnonzero(n < 0)[0])
        raise InputError(f"{where}: column n_rps is negative ({n[i]:g} rps at t = {kin[C.T].iloc[i]:g} s): the "
                         f"MMG K_T polynomial is for forward thrust only (no four-quadrant propeller model); "
                         f"cut the astern part of the track or supply known forces (X_N, Y_N, N_Nm)")
    X_P, X_R, Y_R, N_R, _ = MMGModel(ship).propeller_rudder(
        kin[C.U].to_numpy(), kin[C.V].to_numpy(), kin[C.R].to_numpy(), kin[C.DELTA].to_numpy(),
        kin[C.N_PROP].to_numpy(), ARRAY)
    if mode == "thrust":
        if C.THRUST not in kin.columns:
            raise InputError(f"{where}: known='thrust' needs a measured thrust_N column")
        X_P = (1.0 - ship.propeller.t_P) * kin[C.THRUST].to_numpy()
    return pd.DataFrame({KX: X_P + X_R, KY: Y_R, KN: N_R}, index=kin.index)


def _kinematics(track: Track, h: float, filt: str) -> pd.DataFrame:
    """Kinematics of one track on the h-grid: Richardson differentiation after an optional
    moving-average / Savitzky-Golay filter, or the RTS smoother of engine/smoothing.py ('rts')."""
    if filt == "rts":
        from .smoothing import smoothed_track_kinematics

        return smoothed_track_kinematics(track, h, "rts")
    return track_kinematics(track, h, filt)


def regression_data(tracks: Sequence[Track], ship: Ship, settings: FitSettings = FitSettings(),
                    weights: Sequence[float] | None = None, kinematics=None) -> pd.DataFrame:
    """Differentiate each track separately, add known forces, stack the rows (thesis §7.7.2).

    Never differentiates across a join.  Returns a DataFrame with the kinematics columns, delta,
    n, the known forces, a 'track' column (track index) and a 'weight' column.  kinematics:
    optional callable (track, h) -> kinematics DataFrame replacing the settings' filter.
    """
    settings = settings.validated()
    if not tracks:
        raise InputError("no tracks selected for the fit")
    if weights is not None and len(weights) != len(tracks):
        raise InputError(f"{len(weights)} weights given for {len(tracks)} tracks")
    h = settings.h if settings.h is not None else default_h(ship, tracks)
    parts = []
    for i, tr in enumerate(tracks):
        kin = kinematics(tr, h) if kinematics is not None else _kinematics(tr, h, settings.filter)
        if settings.trim_edges:
            k = settings.trim_edges
            if len(kin) <= 2 * k + 1:
                raise InputError(f"track '{tr.name}': {len(kin)} rows at h = {h:g} s, too few to trim {k} at each end")
            kin = kin.iloc[k:-k].reset_index(drop=True)
        kf = known_forces(kin, ship, settings.known, where=f"track '{tr.name}'")
        df = pd.concat([kin, kf], axis=1)
        df[TRACK_COL] = i
        w = 1.0 if weights is None else float(weights[i])
        if not (math.isfinite(w) and w >= 0):
            raise InputError(f"weight of track '{tr.name}' must be >= 0, got {w}")
        df["weight"] = w
        parts.append(df)
    out = pd.concat(parts, ignore_index=True)
    out.attrs.update(h_s=h, filter=settings.filter, tracks=tuple(t.name for t in tracks))
    return out


def rigid_body_side(data: Mapping, ship: Ship, xg: bool) -> dict[str, np.ndarray]:
    """Right-hand sides m(udot - v r - x_G r^2), m(vdot + u r + x_G rdot), I_z rdot + m x_G (vdot + u r)."""
    m = ship.mass.m
    xG = ship.particulars.x_G if xg else 0.0
    Iz = ship.mass.I_zG + m * xG ** 2
    u, v, r = (np.asarray(data[c], float) for c in (C.U, C.V, C.R))
    ud, vd, rd = (np.asarray(data[c], float) for c in (C.UDOT, C.VDOT, C.RDOT))
    return {"X": m * (ud - v * r - xG * r * r),
            "Y": m * (vd + u * r + xG * rd),
            "N": Iz * rd + m * xG * (vd + u * r)}


# ----------------------------------------------------------------------------- solving

@dataclass(frozen=True)
class Unresolved:
    combination: str            # e.g. "Y'|r|v + 1.000 Y'|v|r" (primed coefficients)
    singular_value: float       # of the column-scaled matrix
    weights: tuple              # ((name, weight), ...) primed, largest |weight| = 1
    words: str                  # plain-language explanation


@dataclass(frozen=True)
class EquationFit:
    equation: str
    names: tuple
    values: tuple                # dimensional SI values
    std_errors: tuple
    singular_values: tuple       # of the column-scaled matrix, descending
    condition_number: float      # scaled matrix, s_max / s_min (inf if rank deficient)
    condition_number_unscaled: float
    rank: int
    threshold: float             # singular-value threshold used (absolute, scaled matrix)
    residual_rms: float          # N or N m
    r2: float | None
    correlation: tuple           # rows of the coefficient correlation matrix
    unresolved: tuple            # of Unresolved
    n_rows: int
    fixed: tuple = ()            # ((name, value), ...) subtracted before solving
    warnings: tuple = ()


def _signed(weights) -> str:
    """'Y|r|v + 0.5·Yuv - 0.107·Yrrv' (primed), at most four terms."""
    out = ""
    for k, (n, w) in enumerate(weights[:4]):
        sign = ("-" if w < 0 else "") if k == 0 else (" - " if w < 0 else " + ")
        out += f"{sign}{abs(w):.3g}·{n}'"
    return out + (" ..." if len(weights) > 4 else "")


def _describe(weights: list[tuple[str, float]], s: float, zero_cols: set, by_rank: bool = False,
              rel: float = 0.0) -> str:
    """Plain words for a discarded direction; rel = s / s_max."""
    names = [n for n, _ in weights]
    if by_rank:
        return (f"discarded by the chosen rank (singular value {s:.2e}, not negligible): the fit sets the "
                f"direction {_signed(weights)} to zero rather than estimating it")
    if len(weights) == 1 and names[0] in zero_cols:
        return f"{names[0]} cannot be determined: its regressor is identically zero in these data"
    if rel > 1e-8:   # below the user's threshold but not negligible
        return (f"weakly determined: the direction {_signed(weights)} has singular value {s:.2e} "
                f"({rel:.1e} of the largest), below the threshold; the fit sets it to zero")
    if len(weights) == 1:
        return f"{names[0]} is not determined by these data (singular value {s:.2e})"
    if len(weights) == 2:
        (a, wa), (b, wb) = weights
        # x -> x + t d leaves A x unchanged; the determined combination is orthogonal: wb*a - wa*b
        k = -wa / wb if wb else 0.0
        sign = "+" if k >= 0 else "-"
        return (f"{a} and {b} are not separable: only {a} {sign} {abs(k):.3g}·{b} (primed) is determined; "
                f"the data cannot tell them apart")
    return f"the direction {_signed(weights)} is not determined (nearly collinear regressors)"


def solve_equation(eq: str, A: np.ndarray, b: np.ndarray, names: Sequence[str], *,
                   rcond: float = 1e-9, rank: int | None = None, ridge: float = 0.0,
                   solver: str = "svd", primed_factors: Sequence[float] | None = None,
                   fixed: tuple = ()) -> EquationFit:
    """Solve A x = b for one equation with column scaling and truncated SVD (+ ridge); diagnostics."""
    n_rows, n_cols = A.shape
    names = tuple(names)
    if n_rows == 0:
        raise InputError(f"equation {eq}: no regression rows")
    pf = np.ones(n_cols) if primed_factors is None else np.asarray(primed_factors, float)
    if n_cols == 0:
        return EquationFit(eq, (), (), (), (), float("nan"), float("nan"), 0, 0.0,
                           float(np.sqrt(np.mean(b ** 2))) if n_rows else float("nan"), None, (), (),
                           n_rows, fixed, ("no coefficients in this equation",))
    warnings = []
    if n_rows < n_cols:
        warnings.append(f"{n_rows} rows for {n_cols} coefficients: under-determined")
    norms = np.linalg.norm(A, axis=0)
    zero = norms <= 1e-300 * max(1.0, float(norms.max(initial=0.0)))
    zero_cols = {names[j] for j in np.flatnonzero(zero)}
    scale = np.where(zero, 1.0, norms)
    As = A / scale
    U, s, Vt = np.linalg.svd(As, full_matrices=False)
    s_max = float(s[0]) if s.size else 0.0
    if rank is not None:
        if rank > len(s):
            raise InputError(f"rank {eq}={rank} exceeds the {len(s)} coefficients of equation {eq}")
        keep = np.zeros(len(s), bool)
        keep[:rank] = True
        keep &= s > 0
        threshold = float(s[rank - 1]) if rank > 0 else s_max
    else:
        threshold = rcond * s_max
        keep = s > threshold
        if rcond == 0:
            keep = s > np.finfo(float).eps * max(A.shape) * s_max
    k = int(keep.sum())
    if solver == "lstsq":
        xs = np.linalg.lstsq(As, b, rcond=None)[0]
        filt = np.where(s > np.finfo(float).eps * max(A.shape) * s_max, 1.0 / np.where(s > 0, s, 1), 0.0)
    else:
        f = s ** 2 / (s ** 2 + ridge) if ridge > 0 else np.ones_like(s)
        filt = np.where(keep, f / np.where(s > 0, s, 1.0), 0.0)
        xs = Vt.T @ (filt * (U.T @ b))
    x = xs / scale
    resid = b - A @ x
    dof = max(n_rows - k, 1)
    rss = float(resid @ resid)
    sigma2 = rss / dof
    cov_s = (Vt.T * filt ** 2) @ Vt * sigma2
    se = np.sqrt(np.maximum(np.diag(cov_s), 0.0)) / scale
    d = np.sqrt(np.maximum(np.diag(cov_s), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_s / np.outer(d, d)
    corr = np.where(np.outer(d, d) > 0, corr, 0.0)
    sst = float(((b - b.mean()) ** 2).sum()) if n_rows else 0.0
    r2 = 1.0 - rss / sst if sst > 0 else None
    s_min = float(s[-1]) if s.size else 0.0
    cond = s_max / s_min if s_min > 0 else float("inf")
    su = np.linalg.svd(A, compute_uv=False)
    cond_u = float(su[0] / su[-1]) if su[-1] > 0 else float("inf")
    unresolved = []
    for i in np.flatnonzero(~keep) if solver == "svd" else np.flatnonzero(s <= np.finfo(float).eps * max(A.shape) * s_max):
        vs = Vt[i]
        d_dim = vs / scale                 # x -> x + t d_dim leaves A x unchanged
        d_pr = d_dim * pf                  # the same direction in primed coefficients
        if not np.any(d_pr):
            continue
        d_pr = d_pr / np.max(np.abs(d_pr))
        order = np.argsort(-np.abs(d_pr))
        sig = [(names[j], float(d_pr[j])) for j in order if abs(d_pr[j]) >= 0.05]
        comb = " ".join(f"{'+' if w >= 0 else '-'} {abs(w):.3f}·{n}'" for n, w in sig).lstrip("+ ")
        by_rank = rank is not None and s[i] > max(rcond, np.finfo(float).eps * max(A.shape)) * s_max
        unresolved.append(Unresolved(combination=comb, singular_value=float(s[i]), weights=tuple(sig),
                                     words=_describe(sig, float(s[i]), zero_cols, by_rank,
                                                     float(s[i]) / s_max if s_max > 0 else 0.0)))
    if zero_cols:
        warnings.append("regressor identically zero: " + ", ".join(sorted(zero_cols)))
    return EquationFit(eq, names, tuple(float(a) for a in x), tuple(float(a) for a in se),
                       tuple(float(a) for a in s), cond, cond_u, k, float(threshold),
                       float(math.sqrt(rss / n_rows)) if n_rows else float("nan"), r2,
                       tuple(tuple(float(c) for c in row) for row in corr), tuple(unresolved), n_rows,
                       fixed, tuple(warnings))


# ----------------------------------------------------------------------------- fit result

@dataclass(frozen=True)
class FitResult:
    ship: str
    set_name: str
    names: tuple                         # all fitted + fixed coefficient names, in set order
    coefficients: tuple                  # ((name, SI value), ...)
    nondimensional: tuple                # ((name, primed value), ...)
    equations: tuple                     # EquationFit for X, Y, N
    settings: FitSettings
    provenance: tuple                    # ((key, value), ...)
    xg: bool = True

    @property
    def coefficient_dict(self) -> dict:
        return dict(self.coefficients)

    @property
    def primed_dict(self) -> dict:
        return dict(self.nondimensional)

    def equation(self, eq: str) -> EquationFit:
        return next(e for e in self.equations if e.equation == eq)

    def std_error(self, name: str) -> float | None:
        for e in self.equations:
            if name in e.names:
                return e.std_errors[e.names.index(name)]
        return None


def nondim_scales(ship: Ship) -> tuple[float, float, float, float]:
    p = ship.particulars
    return p.rho, p.L_pp, p.d, ship.approach_speed


def fit(tracks: Sequence[Track], ship: Ship, terms: TermSet, settings: FitSettings = FitSettings(), *,
        fixed: Mapping[str, float] | None = None, weights: Sequence[float] | None = None,
        data: pd.DataFrame | None = None) -> FitResult:
    """Fit the coefficients of `terms` to the merged tracks (thesis §6.1, §7.7).

    fixed: coefficients known from an earlier fit (sequential use, thesis §7.7.1): their forces are
    subtracted and they are not refitted.  data: precomputed `regression_data` (the dashboard caches
    it per track selection and h/filter).
    """
    settings = settings.validated()
    if len(terms) == 0:
        raise InputError("the coefficient set is empty: switch on at least one coefficient")
    if data is None:
        data = regression_data(tracks, ship, settings, weights)
    if "weight" in data and np.any(data["weight"].to_numpy() == 0):   # rows that do not count
        attrs = dict(data.attrs)
        data = data.loc[data["weight"].to_numpy() > 0].reset_index(drop=True)
        data.attrs.update(attrs)
    if len(data) == 0:
        raise InputError("no regression rows: every selected track has weight 0 or no samples")
    fixed = dict(fixed or {})
    fixed_terms = {}
    spelling = {t.key: t.name for t in terms}
    for name, val in fixed.items():
        t = parse_term(name)
        if not isinstance(val, (int, float)) or not math.isfinite(float(val)):
            raise InputError(f"fixed coefficient {name} is not finite")
        name = spelling.get(t.key, name)        # Xvur fixed in a set that spells it Xrvu
        fixed_terms[name] = (parse_term(name), float(val))
    fixed_keys = {t.key for t, _ in fixed_terms.values()}
    rhs = rigid_body_side(data, ship, settings.xg)
    known = {"X": data[KX].to_numpy(), "Y": data[KY].to_numpy(), "N": data[KN].to_numpy()}
    sw = np.sqrt(data["weight"].to_numpy()) if "weight" in data else np.ones(len(data))
    rho, L, d, U = nondim_scales(ship)
    eqs = []
    coeffs, primed = {}, {}
    for eq in ("X", "Y", "N"):
        b = rhs[eq] - known[eq]
        fx = []
        for name, (t, val) in fixed_terms.items():
            if t.equation == eq:
                b = b - val * regressor(t, data)
                fx.append((name, val))
        eq_terms = [t for t in terms.by_equation(eq) if t.key not in fixed_keys]
        A = (np.column_stack([regressor(t, data) for t in eq_terms]) if eq_terms
             else np.zeros((len(data), 0)))
        if not np.all(np.isfinite(A)) or not np.all(np.isfinite(b)):
            raise InputError(f"equation {eq}: non-finite values in the regression data")
        pf = [nondimensional_factor(t, rho, L, d, U) for t in eq_terms]
        extra_warn = []
        if not np.any(known[eq]) and np.any(rhs[eq]):
            extra_warn.append(f"no known force acts in {eq}: the equation is homogeneous, so the fit can only "
                              f"return the trivial balance (added masses ~ -m or +m); add a manoeuvre with "
                              f"propeller/rudder or external forces")
        ef = solve_equation(eq, A * sw[:, None], b * sw, [t.name for t in eq_terms],
                            rcond=settings.rcond_for(eq), rank=settings.rank_for(eq), ridge=settings.ridge,
                            solver=settings.solver, primed_factors=pf, fixed=tuple(fx))
        if np.any(sw != 1.0) and len(ef.values):   # report the residual in N (N m), not weighted
            res_u = b - A @ np.asarray(ef.values)
            ef = replace(ef, residual_rms=float(np.sqrt(np.mean(res_u ** 2))))
        m = ship.mass.m
        for n_, v_ in zip(ef.names, ef.values):
            if parse_term(n_).acceleration is not None and n_[1:] in ("udot", "vdot") and abs(abs(v_) / m - 1) < 0.02:
                extra_warn.append(f"{n_} = {v_:.4g} kg is within 2 % of +-m: suspicious (homogeneous equation?)")
        if extra_warn:
            ef = replace(ef, warnings=ef.warnings + tuple(extra_warn))
        eqs.append(ef)
        for n, v in zip(ef.names, ef.values):
            coeffs[n] = v
        for n, v in fx:
            coeffs[n] = v
    names = tuple(n for n in list(terms.names) + list(fixed_terms) if n in coeffs)
    names = tuple(dict.fromkeys(names))
    for n in names:
        primed[n] = coeffs[n] * nondimensional_factor(parse_term(n), rho, L, d, U)
    prov = (("tracks", tuple(t.name for t in tracks) if tracks else data.attrs.get("tracks", ())),
            ("h_s", float(data.attrs.get("h_s", settings.h or default_h(ship, tracks)))),
            ("filter", settings.filter), ("solver", settings.solver), ("rcond", settings.rcond),
            ("rank", dict(settings.rank)), ("rcond_eq", dict(settings.rcond_eq)), ("ridge", settings.ridge), ("xg", settings.xg),
            ("known", settings.known), ("trim_edges", settings.trim_edges), ("ship", ship.name),
            ("rows", int(len(data))),
            ("weights", tuple(weights) if weights is not None else None),
            ("fixed", tuple(sorted(fixed.items()))))
    return FitResult(ship=ship.name, set_name=terms.name, names=names,
                     coefficients=tuple((n, coeffs[n]) for n in names),
                     nondimensional=tuple((n, primed[n]) for n in names),
                     equations=tuple(eqs), settings=settings, provenance=prov, xg=settings.xg)


# ----------------------------------------------------------------------------- reference values

def mmg_equivalent(ship: Ship) -> dict[str, float]:
    """Primed coefficients of the polynomial terms that the MMG model of the ship implies.

    At small drift u ~ U, so Yuv' ~ Y'v etc.; the added-mass terms of the MMG equations that the
    regression moves to the hull side give Xvr' = X'vr + m'_y and Yur' = Y'r - m'_x (DESIGN §6),
    Xudot' = -m'_x, Yvdot' = -m'_y, Nrdot' = -J'_z, Xuu' = -R0', Xvv' = X'vv - R0' (from U^2 = u^2 + v^2).
    These are first-order equivalents for comparison tables, not exact identities.
    """
    h = ship.hull
    if h is None:
        return {}
    q = ship.half_rho_L2_d
    mx, my, Jz = ship.mass.m_x / q, ship.mass.m_y / q, ship.mass.J_z / (q * ship.L ** 2)
    ref = {"Xudot": -mx, "Xuu": -h.R0, "Xvv": h.X_vv - h.R0, "Xvr": h.X_vr + my, "Xrr": h.X_rr,
           "Yvdot": -my, "Yuv": h.Y_v, "Yv": h.Y_v, "Yur": h.Y_r - mx, "Yr": h.Y_r - mx,
           "Yvvv": h.Y_vvv, "Yvvr": h.Y_vvr, "Yrrv": h.Y_vrr, "Yrrr": h.Y_rrr,
           "Nrdot": -Jz, "Nuv": h.N_v, "Nv": h.N_v, "Nur": h.N_r, "Nr": h.N_r,
           "Nvvv": h.N_vvv, "Nvvr": h.N_vvr, "Nrrv": h.N_vrr, "Nrrr": h.N_rrr}
    return ref


def reference_primed(ship: Ship, names: Iterable[str]) -> dict[str, float | None]:
    """Reference primed value per name (by product, so Xrvu == Xvur), None where the MMG has none."""
    ref = {parse_term(k).key: v for k, v in mmg_equivalent(ship).items()}
    return {n: ref.get(parse_term(n).key) for n in names}
