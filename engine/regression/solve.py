"""Solving one equation: column scaling, truncated SVD (+ ridge), and the diagnostics that say
what the data determine (singular values, condition numbers, standard errors, unresolved
directions in words)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..errors import InputError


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
                   fixed: tuple = (), prior: Mapping[int, tuple[float, float]] | None = None) -> EquationFit:
    """Solve A x = b for one equation with column scaling and truncated SVD (+ ridge); diagnostics.

    prior: {column index: (value in SI, weight w)} -- a Tikhonov penalty w (x_s - x_s,prior)^2 on the
    column-scaled coefficient x_s = x ||a_j|| (rows sqrt(w) e_j appended to the scaled system): with
    unit-norm columns, w = 1 weighs the prior as much as the data along that coefficient.  The
    residual, R^2 and the standard errors' sigma^2 refer to the data rows only.
    """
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
    As_fit, b_fit = As, b
    if prior:
        pen = np.zeros((len(prior), n_cols))
        tgt = np.zeros(len(prior))
        for r, (j, (value, w)) in enumerate(sorted(prior.items())):
            pen[r, j] = math.sqrt(w)
            tgt[r] = math.sqrt(w) * value * scale[j]
        As_fit, b_fit = np.vstack([As, pen]), np.concatenate([b, tgt])
    U, s, Vt = np.linalg.svd(As_fit, full_matrices=False)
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
        xs = np.linalg.lstsq(As_fit, b_fit, rcond=None)[0]
        filt = np.where(s > np.finfo(float).eps * max(A.shape) * s_max, 1.0 / np.where(s > 0, s, 1), 0.0)
    else:
        f = s ** 2 / (s ** 2 + ridge) if ridge > 0 else np.ones_like(s)
        filt = np.where(keep, f / np.where(s > 0, s, 1.0), 0.0)
        xs = Vt.T @ (filt * (U.T @ b_fit))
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
