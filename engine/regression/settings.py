"""The numerical settings of a fit (`FitSettings`)."""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError
from ..kinematics import parse_filter

KNOWN_MODES = ("auto", "model", "thrust", "columns")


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
