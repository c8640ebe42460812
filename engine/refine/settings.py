"""Settings of the output-error refinement (engine/refine/core.py), each declared once with its help
and command-line flag (engine/options.py).  No numba here: the CLI imports it to build its parser."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..factors import FACTORS, check_factors
from ..options import option, parse_int, parse_number

#: residual signals, in order, with the units of the physical RMS reported
SIGNALS = (("psi", "deg"), ("r", "deg/s"), ("v", "m/s"), ("u", "m/s"))


def _names(text: str, what: str) -> tuple:
    """NAME,NAME,... -> names; InputError for an empty list or a name given twice."""
    names = tuple(n.strip() for n in text.split(","))
    if not all(names):
        raise InputError(f"{what} '{text}': an empty name (write none for no names)")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"{what} '{text}': {', '.join(twice)} given twice")
    return names


def _parse_factors(text: str) -> dict:
    names = () if text.strip().lower() == "none" else _names(text, "--refine-factors")
    check_factors({n: 1.0 for n in names}, "--refine-factors")
    return {"factors": names}


def _parse_terms(text: str) -> dict:
    return {"terms": () if text.strip().lower() == "none" else _names(text, "--refine-terms")}


def _parse_segments(text: str):
    parts = _names(text, "--refine-segment")
    vals = tuple(parse_number(p, "--refine-segment (s)", positive=True) for p in parts)
    if len(set(vals)) < len(vals):
        raise InputError(f"--refine-segment '{text}': a length given twice")
    return vals[0] if len(vals) == 1 else vals


def _parse_lengths(text: str) -> tuple:
    parts = _names(text, "--refine-lengths")
    return tuple(parse_number(p, "--refine-lengths (ship lengths)", positive=True) for p in parts)


def _parse_iterations(text: str) -> dict:
    n = parse_int(text, "--refine-iterations")
    if not 1 <= n <= 10000:
        raise InputError(f"--refine-iterations: must be 1..10000, got {text}")
    return {"max_iter": n}


def _parse_signals(text: str) -> tuple:
    names = [n for n, _ in SIGNALS]
    out = dict.fromkeys(names, 0.0)
    seen = set()
    for part in text.split(","):
        key, _, val = part.partition("=")
        key = key.strip()
        if key not in names:
            raise InputError(f"--refine-signals '{text}': expected NAME=W with NAME one of {', '.join(names)}, "
                             f"got '{part}'")
        if key in seen:
            raise InputError(f"--refine-signals '{text}': {key} given twice")
        seen.add(key)
        out[key] = parse_number(val, f"--refine-signals {key}", nonneg=True)
    return tuple(out.items())


@dataclass(frozen=True)
class RefineSettings:
    """Settings of the output-error refinement (module docstring)."""
    segment: float | tuple | None = option(
        None, cli="--refine-segment", metavar="S[,S...]",
        parse=lambda s: {"segment": _parse_segments(s)},
        help="multiple-shooting segment length(s) in s; several: every track is cut with each, all in one "
             "objective (default: --refine-lengths)")
    lengths: tuple = option(
        (7.0,), cli="--refine-lengths", metavar="K[,K...]",
        parse=lambda s: {"lengths": _parse_lengths(s)},
        help="multiple-shooting segment length(s) in ship lengths sailed at the data's median speed, used "
             "unless --refine-segment gives seconds; several (e.g. 3.5,7): every track is cut with each, "
             "all in one objective (default 7; chosen by HSVA leave-one-out)")
    weight: float = option(
        1e-2, cli="--refine-weight", metavar="MU",
        parse=lambda s: {"weight": parse_number(s, "--refine-weight", nonneg=True)},
        help="Tikhonov weight towards the SVD solution (dimensionless; default 1e-2: a 100 %% change of "
             "every parameter costs as much as a 10 %% RMS simulation error; chosen by HSVA "
             "leave-one-out, benchmarks/refine_study.py)")
    factors: tuple = option(
        ("rudder_force",), cli="--refine-factors", metavar="NAME,...", parse=_parse_factors,
        help="rudder/propeller factors refined with the coefficients: " + ", ".join(FACTORS) +
             " or none (default rudder_force)")
    terms: tuple | None = option(
        None, cli="--refine-terms", metavar="NAME,...|none",
        parse=_parse_terms,
        help="velocity coefficients refined (default all of the set's, except those fixed with --fix); "
             "none: only the factors")
    asymmetry: bool = option(
        True, cli="--refine-asymmetry",
        help="add Yuu and Nuu (a side force and yaw moment at zero drift and yaw rate, ~u^2: the "
             "propeller-induced asymmetry of a single-screw ship, its neutral rudder angle) when the set "
             "lacks them and is not in the MMG form (default on; --no-refine-asymmetry: off)")
    max_iter: int = option(
        40, cli="--refine-iterations", metavar="N",
        parse=_parse_iterations,
        help="largest number of objective evaluations of the Levenberg-Marquardt solver (scipy's max_nfev; "
             "its Jacobian evaluations come on top); stopping there is 'not converged' and keeps the SVD set "
             "(default 40)")
    signals: tuple = option(
        (("psi", 1.0), ("r", 1.0), ("v", 1.0), ("u", 1.0)), cli="--refine-signals", metavar="psi=W,r=W,v=W,u=W",
        parse=lambda s: {"signals": _parse_signals(s)},
        help="weight of each signal's normalised error in the objective (default 1 each; a signal not "
             "named gets 0)")
    check: bool = option(
        True, cli="--refine-check",
        help="reject a refined set whose standard manoeuvres (35 deg turns, 10/10, 20/20 both sides) diverge")
    threads: int | None = option(None, help="threads for the Jacobian columns (default: the CPU count)")

    def validated(self) -> "RefineSettings":
        """The settings, or InputError naming the field (library callers skip the CLI's parsers)."""
        def number(v):
            return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)

        def whole(v):
            return not isinstance(v, bool) and isinstance(v, (int, np.integer))

        def names(v, what):
            if isinstance(v, str) or not isinstance(v, (tuple, list)) or not all(isinstance(n, str) for n in v):
                raise InputError(f"refine {what} must be a tuple of names, got {str(v)[:60]!r}")
            twice = sorted({n for n in v if list(v).count(n) > 1})
            if twice:
                raise InputError(f"refine {what}: {', '.join(twice)} given twice")

        if self.segment is not None:
            seg = self.segment if isinstance(self.segment, (tuple, list)) else (self.segment,)
            if not seg or not all(number(x) and x > 0 for x in seg) or len(set(seg)) < len(seg):
                raise InputError(f"refine segment must be a number > 0 s or a tuple of different ones, "
                                 f"got {self.segment!r}")
        if not (number(self.weight) and self.weight >= 0):
            raise InputError(f"refine weight must be a number >= 0, got {self.weight!r}")
        if not (isinstance(self.lengths, (tuple, list)) and self.lengths
                and all(number(x) and x > 0 for x in self.lengths) and len(set(self.lengths)) == len(self.lengths)):
            raise InputError(f"refine lengths must be a tuple of different numbers > 0 (ship lengths), "
                             f"got {self.lengths!r}")
        names(self.factors, "factors")
        check_factors({n: 1.0 for n in self.factors}, "refine factors")
        if self.terms is not None:
            names(self.terms, "terms")
        w = dict(self.signals) if isinstance(self.signals, (tuple, list)) else {}
        if set(w) != {n for n, _ in SIGNALS} or not all(number(v) and v >= 0 for v in w.values()) \
                or not any(w.values()):
            raise InputError(f"refine signals must give a weight >= 0 to each of psi, r, v, u (not all 0), "
                             f"got {self.signals}")
        if not (whole(self.max_iter) and 1 <= self.max_iter <= 10000):
            raise InputError(f"refine iterations must be a whole number 1..10000, got {self.max_iter!r}")
        for flag in ("asymmetry", "check"):
            if not isinstance(getattr(self, flag), (bool, np.bool_)):
                raise InputError(f"refine {flag} must be True or False, got {getattr(self, flag)!r}")
        if self.threads is not None and not (whole(self.threads) and self.threads >= 1):
            raise InputError(f"refine threads must be a whole number >= 1, got {self.threads!r}")
        return self
