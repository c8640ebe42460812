"""Standard errors and the other regression diagnostics against independent computations.

The SVD solver (engine/regression/solve.py) reports coefficient standard errors from
sigma_hat^2 V S^-2 V^T (column-scaled, then unscaled) with sigma_hat^2 = RSS / (n - k).  For a full-rank,
well-conditioned problem that must equal the textbook OLS result

    x_hat = (A^T A)^-1 A^T b,   sigma_hat^2 = RSS / (n - k),   Cov(x_hat) = sigma_hat^2 (A^T A)^-1

computed here directly with numpy (normal equations, no SVD).  And the textbook result must describe
reality: over many noise draws the estimates scatter with the covariance sigma^2 (A^T A)^-1, and the
reported variances average to it (sigma_hat^2 is unbiased with n - k; with n it is biased low by
(n - k)/n).
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from shipid.engine import columns as C
from shipid.engine.regression import FitSettings, TermSet, fit, solve_equation
from shipid.engine.ship import load_ship


def _problem(n, k, seed, sigma=0.3):
    """A well-conditioned design (columns of different scale, cond(A) < ~100) and b = A x + noise."""
    rng = np.random.default_rng(seed)
    scales = np.array([1.0, 7.0, 0.2, 30.0, 0.05, 3.0])[:k]
    A = rng.normal(size=(n, k)) * scales + 0.3 * scales   # non-zero mean: not orthogonal columns
    x = rng.normal(size=k) / scales
    b = A @ x + sigma * rng.normal(size=n)
    return A, b, x


def _textbook(A, b):
    n, k = A.shape
    AtA = A.T @ A
    x = np.linalg.solve(AtA, A.T @ b)
    res = b - A @ x
    rss = float(res @ res)
    s2 = rss / (n - k)
    cov = s2 * np.linalg.inv(AtA)
    return x, cov, rss


@pytest.mark.parametrize("n,k", [(6, 4), (12, 4), (40, 3), (200, 6)])
def test_standard_errors_equal_textbook_ols(n, k):
    """Coefficients, standard errors, correlations, residual RMS, R^2 and both condition numbers
    against the normal-equation formulas.  cond(A^T A) <= ~1e4 here, so the textbook inverse is
    accurate to ~1e-12; tolerance 1e-9 relative.  With n = 6, k = 4 a dof of n instead of n - k would
    make the standard errors sqrt(6/2) = 1.73x too small, sigma^2 = RSS instead of RSS/(n-k) sqrt(2)x
    too large (and sqrt(194)x for n = 200)."""
    A, b, _ = _problem(n, k, seed=n + k)
    names = [f"X{'u' * (j + 1)}" for j in range(k)]
    res = solve_equation("X", A, b, names)
    x, cov, rss = _textbook(A, b)
    np.testing.assert_allclose(res.values, x, rtol=1e-9)
    se = np.sqrt(np.diag(cov))
    np.testing.assert_allclose(res.std_errors, se, rtol=1e-9)
    np.testing.assert_allclose(np.asarray(res.correlation), cov / np.outer(se, se), atol=1e-9)
    assert res.rank == k and res.n_rows == n
    assert res.residual_rms == pytest.approx(math.sqrt(rss / n), rel=1e-9)
    assert res.r2 == pytest.approx(1.0 - rss / float(((b - b.mean()) ** 2).sum()), rel=1e-9)
    assert res.condition_number_unscaled == pytest.approx(np.linalg.cond(A), rel=1e-9)
    assert res.condition_number == pytest.approx(np.linalg.cond(A / np.linalg.norm(A, axis=0)), rel=1e-9)


def test_standard_errors_match_the_scatter_of_estimates_monte_carlo():
    """R = 4000 noise draws (sigma = 1) on one design (n = 30, k = 3, dof 27).

    1. The reported variances se^2 average to sigma^2 diag((A^T A)^-1): E[sigma_hat^2] = sigma^2 exactly
       with dof n - k.  The mean of R independent sigma_hat^2 has relative standard deviation
       sqrt(2 / (dof R)) = 0.43 %; tolerance 4 of those, 1.7 %.  (dof = n gives -10 %, RSS instead of
       RSS/dof gives +2600 %.)
    2. The actual scatter of the estimates: their sample variance over the draws equals
       sigma^2 diag((A^T A)^-1) within 4 sqrt(2/(R-1)) = 8.9 % (the relative standard deviation of a
       sample variance of normal variables), and the sample correlation between two estimates equals
       the reported one within 4/sqrt(R) = 0.063.  This checks the covariance formula against what
       the noise really does, not against another formula.
    """
    n, k, R = 30, 3, 4000
    A, _, x_true = _problem(n, k, seed=7)
    rng = np.random.default_rng(2024)
    theory = np.diag(np.linalg.inv(A.T @ A))            # sigma = 1
    est = np.empty((R, k))
    var = np.empty((R, k))
    corr01 = np.empty(R)
    names = ["Xu", "Xuu", "Xuuu"]
    for i in range(R):
        res = solve_equation("X", A, A @ x_true + rng.normal(size=n), names)
        est[i] = res.values
        var[i] = np.square(res.std_errors)
        corr01[i] = res.correlation[0][1]
    dof = n - k
    np.testing.assert_allclose(var.mean(axis=0) / theory, 1.0, atol=4 * math.sqrt(2 / (dof * R)))
    np.testing.assert_allclose(est.var(axis=0, ddof=1) / theory, 1.0, atol=4 * math.sqrt(2 / (R - 1)))
    assert np.all(np.abs(est.mean(axis=0) - x_true) <= 4 * np.sqrt(theory / R))          # unbiased
    sample_corr = np.corrcoef(est[:, 0], est[:, 1])[0, 1]
    assert corr01.mean() == pytest.approx(sample_corr, abs=4 / math.sqrt(R))


def test_fit_standard_errors_are_weighted_least_squares_on_the_rows_that_count():
    """The same check through `fit` (regression rows -> rigid-body side -> known forces -> weights).

    Synthetic regression data for the surge equation only: Xudot, Xuu, Xvr on random u, v, r, udot;
    the known force is chosen so that b = m (udot - v r - x_G r^2) - X_known = A x_true + noise
    (DESIGN §6, x_G from the ship file), rows of two tracks with weights 1 and 4, plus 5 rows of
    weight 0 that must not count (neither in the solution nor in n - k).  Expected: weighted least
    squares x = (A^T W A)^-1 A^T W b, Cov = sigma_hat^2 (A^T W A)^-1, sigma_hat^2 = r^T W r / (n - k),
    n = rows with weight > 0; tolerance 1e-9 relative (cond <= ~1e3)."""
    ship = load_ship("kvlcc2")
    m, xG = ship.mass.m, ship.particulars.x_G
    rng = np.random.default_rng(5)
    n1, n2, n0 = 20, 15, 5
    N = n1 + n2 + n0
    u = rng.uniform(3.0, 8.0, N)
    v = rng.normal(0.0, 0.5, N)
    r = rng.normal(0.0, 0.005, N)
    ud = rng.normal(0.0, 0.01, N)
    true = {"Xudot": -2.0e7, "Xuu": -4.0e4, "Xvr": 4.0e8}
    A = np.column_stack([ud, u * u, v * r])
    noise = rng.normal(0.0, 2.0e5, N)
    rhs = m * (ud - v * r - xG * r * r)
    known_x = rhs - (A @ np.array(list(true.values())) + noise)
    w = np.r_[np.ones(n1), np.full(n2, 4.0), np.zeros(n0)]
    data = pd.DataFrame({C.T: np.arange(N, dtype=float), C.U: u, C.V: v, C.R: r, C.UDOT: ud,
                         C.VDOT: np.zeros(N), C.RDOT: np.zeros(N), "known_X_N": known_x,
                         "known_Y_N": np.zeros(N), "known_N_Nm": np.zeros(N),
                         "track": np.r_[np.zeros(n1), np.ones(n2), np.full(n0, 2)], "weight": w})
    res = fit([], ship, TermSet.from_names(list(true)), FitSettings(xg=True), data=data)
    keep = w > 0
    Aw, bw, ww = A[keep], (rhs - known_x)[keep], w[keep]
    AtWA = Aw.T @ (ww[:, None] * Aw)
    x = np.linalg.solve(AtWA, Aw.T @ (ww * bw))
    resid = bw - Aw @ x
    s2 = float(resid @ (ww * resid)) / (keep.sum() - 3)
    se = np.sqrt(np.diag(s2 * np.linalg.inv(AtWA)))
    eq = res.equation("X")
    assert eq.n_rows == keep.sum()
    np.testing.assert_allclose(eq.values, x, rtol=1e-9)
    np.testing.assert_allclose(eq.std_errors, se, rtol=1e-9)
    for name, s in zip(true, se):
        assert res.std_error(name) == pytest.approx(s, rel=1e-9)
    # the estimates are where the noise puts them: within 4 standard errors of the truth
    for name, s in zip(true, se):
        assert abs(res.coefficient_dict[name] - true[name]) <= 4 * s, name


@pytest.mark.parametrize("ridge", [1e-3, 0.1, 2.0])
def test_ridge_solution_is_tikhonov_on_the_column_scaled_matrix(ridge):
    """Ridge (DESIGN §6: scale the columns to unit norm, Tikhonov factor k on the scaled matrix, unscale):
    x = D^-1 (A_s^T A_s + k I)^-1 A_s^T b with A_s = A D^-1, D = diag(||a_j||), from the normal
    equations here (cond(A_s^T A_s + k I) <= ~1e2: tolerance 1e-9).  The fitted values must also
    shrink: ||x_s|| decreases with k."""
    A, b, _ = _problem(40, 4, seed=11)
    D = np.linalg.norm(A, axis=0)
    As = A / D
    x = np.linalg.solve(As.T @ As + ridge * np.eye(4), As.T @ b) / D
    res = solve_equation("X", A, b, ["Xu", "Xuu", "Xuuu", "Xuuuu"], ridge=ridge)
    np.testing.assert_allclose(res.values, x, rtol=1e-9)
    plain = solve_equation("X", A, b, ["Xu", "Xuu", "Xuuu", "Xuuuu"])
    assert np.linalg.norm(np.asarray(res.values) * D) < np.linalg.norm(np.asarray(plain.values) * D)
