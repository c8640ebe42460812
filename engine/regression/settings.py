"""The numerical settings of a fit (`FitSettings`): each field declared once, with its help,
choices and command-line spelling (engine/options.py); the CLI and the dashboard are built from it."""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError
from ..kinematics import parse_filter
from ..options import check_choice, option, option_of, parse_int, parse_number

EQUATIONS = ("X", "Y", "N")


def _parse_h(text: str) -> dict:
    return {"h": parse_number(text, "--h (differentiation step, s)", positive=True)}


def _parse_ridge(text: str):
    return None if text.strip().lower() == "auto" else parse_number(text, "--ridge", nonneg=True)


def _per_equation(spec: str, what: str, form: str, parse) -> tuple:
    """'X=a,Y=b' -> (('X', parse(a)), ('Y', parse(b))); InputError naming `what` otherwise."""
    out = []
    for part in spec.split(","):
        eq, _, val = part.partition("=")
        eq = eq.strip()
        if eq not in EQUATIONS:
            raise InputError(f"{what} '{spec}': expected {form}, got '{part}'")
        out.append((eq, parse(val, f"{what} {eq}")))
    return tuple(out)


def parse_rcond(text: str) -> dict:
    """'1e-6' -> rcond; 'X=1e-9,Y=1e-6' -> per-equation thresholds (rcond_eq)."""
    if "=" not in text:
        return {"rcond": parse_number(text, "--rcond")}
    return {"rcond_eq": _per_equation(text, "--rcond", "X=r,Y=r,N=r", parse_number)}


def parse_rank(spec: str | None) -> tuple:
    """'X=5,Y=10,N=10' -> (('X', 5), ('Y', 10), ('N', 10))."""
    return _per_equation(spec, "rank", "X=n,Y=n,N=n with n >= 0", parse_int) if spec else ()


@dataclass(frozen=True)
class FitSettings:
    """Numerical settings of a fit (thesis ch. 6; docs/identification.md).  Every field's help,
    choices and command-line flag are declared with it (`option`)."""
    h: float | None = option(
        None, cli="--h", metavar="S", parse=_parse_h,
        help="differentiation step in s (default 1 s at full scale, Froude-scaled to the ship's scale, "
             "not finer than the tracks' sampling; on uniform tracks a multiple of the sampling interval)")
    filter: str = option(
        "auto", cli="--filter",
        examples=("auto", "none", "ma:3", "ma:5", "ma:9", "savgol:7,3", "savgol:11,3", "savgol:21,3", "savgol:41,3",
                  "rts"),
        help="smoothing before differentiation: auto (rts for measured tracks, none for clean ones: "
             "docs/identification.md#measured-tracks) | none | ma:N (moving average of N samples) | savgol:N,P "
             "(Savitzky-Golay window N, order P) on x, y, psi on the h-grid | rts (Kalman/RTS smoother of the "
             "kinematic states, for measured noisy tracks)")
    rcond: float = option(
        1e-9, cli="--rcond", metavar="R", parse=parse_rcond,
        help="relative singular-value threshold of the column-scaled matrix (default 1e-9), or per "
             "equation X=r,Y=r,N=r")
    rank: tuple = option(
        (), cli="--rank", metavar="X=n,Y=n,N=n", parse=lambda s: {"rank": parse_rank(s)},
        help="number of singular values kept per equation (instead of a threshold)")
    rcond_eq: tuple = option(
        (), help="per-equation thresholds ((eq, r), ...) overriding rcond (on the CLI: --rcond X=r,...)")
    ridge: float | None = option(
        None, cli="--ridge", metavar="K|auto", parse=lambda s: {"ridge": _parse_ridge(s)},
        help="Tikhonov (ridge) factor k on the column-scaled matrix (dimensionless, compare with the "
             "squared singular values); 0 = off; auto (default): chosen by cross-validation for measured "
             "tracks (docs/identification.md#measured-tracks), 0 for clean ones")
    solver: str = option(
        "svd", cli="--solver", choices=("svd", "lstsq"), labels=("SVD (truncated)", "least squares (numpy lstsq)"),
        help="svd: column-scaled truncated SVD with diagnostics; lstsq: numpy least squares as a "
             "cross-check (no truncation)")
    xg: bool = option(
        True, cli="--xg",
        help="rigid-body x_G terms about midship (default); --no-xg: origin at the CG (x_G = 0), as the thesis")
    known: str = option(
        "auto", cli="--known", choices=("auto", "model", "thrust", "columns"),
        help="known forces: model (propeller/rudder models of the ship file on the measured kinematics), "
             "thrust (measured thrust_N for X_P, rudder from the model), columns (X_N, Y_N, N_Nm of the "
             "track), auto (columns if present, else model)")
    added_mass: str = option(
        "auto", cli="--added-mass", choices=("auto", "fit", "prior", "ridge", "file"),
        help="added masses Xudot, Yvdot, Nrdot: fit (from the data) | prior (fixed at the empirical estimates "
             "from the main particulars: Clarke et al. 1983, Soeding 1982) | ridge (fitted with a Tikhonov "
             "penalty centred on those estimates, weight --added-mass-weight or chosen by leave-one-track-out "
             "replay error) | file (fixed from --added-mass-file) | auto (ridge for measured tracks, fit for "
             "clean ones)")
    added_mass_weight: float | None = option(
        None, cli="--added-mass-weight", metavar="W",
        parse=lambda s: {"added_mass_weight": parse_number(s, "--added-mass-weight", nonneg=True)},
        help="weight of the added-mass prior with --added-mass ridge, relative to the data (the columns are "
             "scaled to unit norm: 1 = as much as the data along the coefficient); default: chosen by "
             "cross-validation over the tracks")
    added_mass_file: str | None = option(
        None, cli="--added-mass-file", metavar="COEFFS.json", parse=lambda s: {"added_mass_file": s},
        help="coefficient file (an earlier fit) whose Xudot, Yvdot, Nrdot are fixed (with --added-mass file)")
    trim_edges: int = option(
        0, cli="--trim-edges", metavar="K", parse=lambda s: {"trim_edges": parse_int(s, "--trim-edges")},
        help="drop K rows at each end of every track (the rows of the one-sided difference formulas "
             "6.29/6.30, whose truncation error is far larger than the interior one)")

    def rank_for(self, eq: str) -> int | None:
        return dict(self.rank).get(eq)

    def rcond_for(self, eq: str) -> float:
        return dict(self.rcond_eq).get(eq, self.rcond)

    def validated(self) -> "FitSettings":
        if self.h is not None and not (isinstance(self.h, (int, float)) and math.isfinite(self.h) and self.h > 0):
            raise InputError(f"h (differentiation step) must be > 0 s, got {self.h}")
        if self.filter not in ("rts", "auto"):
            parse_filter(self.filter)
        check_choice(FitSettings, "added_mass", self.added_mass)
        w = self.added_mass_weight
        if w is not None and not (isinstance(w, (int, float)) and math.isfinite(w) and w >= 0):
            raise InputError(f"added_mass_weight must be a number >= 0, got {w!r}")
        if self.added_mass == "file" and not self.added_mass_file:
            raise InputError("added_mass 'file' needs added_mass_file (--added-mass-file COEFFS.json)")
        if self.added_mass_file and self.added_mass not in ("file", "auto"):
            raise InputError(f"added_mass_file is only used with added_mass 'file', not {self.added_mass!r}")
        if not (math.isfinite(self.rcond) and 0 <= self.rcond < 1):
            raise InputError(f"rcond must lie in [0, 1), got {self.rcond}")
        if self.ridge is not None and not (isinstance(self.ridge, (int, float)) and math.isfinite(self.ridge)
                                           and self.ridge >= 0):
            raise InputError(f"ridge factor k must be >= 0 (or None: auto), got {self.ridge}")
        check_choice(FitSettings, "solver", self.solver)
        check_choice(FitSettings, "known", self.known)
        if isinstance(self.trim_edges, bool) or not isinstance(self.trim_edges, int) or self.trim_edges < 0:
            raise InputError(f"trim_edges must be a whole number >= 0, got {self.trim_edges!r}")
        for eq, r in self.rcond_eq:
            if eq not in EQUATIONS or not (isinstance(r, (int, float)) and math.isfinite(r) and 0 <= r < 1):
                raise InputError(f"rcond per equation must be given as X=r,Y=r,N=r with 0 <= r < 1, got {eq}={r}")
        for eq, n in self.rank:
            if eq not in EQUATIONS or isinstance(n, bool) or not isinstance(n, int) or n < 0:
                raise InputError(f"rank must be given as X=n,Y=n,N=n with n >= 0, got {eq}={n}")
        return self


#: where the known forces come from (the choices of FitSettings.known)
KNOWN_MODES = option_of(FitSettings, "known").choices
