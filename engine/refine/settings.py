"""Settings of the output-error refinement (engine/refine/core.py), each declared once with its help
and command-line flag (engine/options.py).  No numba here: the CLI imports it to build its parser."""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError
from ..factors import FACTORS, check_factors
from ..options import option, parse_number

#: residual signals, in order, with the units of the physical RMS reported
SIGNALS = (("psi", "deg"), ("r", "deg/s"), ("v", "m/s"), ("u", "m/s"))


def _parse_factors(text: str) -> dict:
    names = tuple(n.strip() for n in text.split(",") if n.strip() and n.strip().lower() != "none")
    check_factors({n: 1.0 for n in names}, "--refine-factors")
    return {"factors": names}


def _parse_signals(text: str) -> tuple:
    names = [n for n, _ in SIGNALS]
    out = dict.fromkeys(names, 0.0)
    for part in text.split(","):
        key, _, val = part.partition("=")
        key = key.strip()
        if key not in names:
            raise InputError(f"--refine-signals '{text}': expected NAME=W with NAME one of {', '.join(names)}, "
                             f"got '{part}'")
        out[key] = parse_number(val, f"--refine-signals {key}", nonneg=True)
    return tuple(out.items())


@dataclass(frozen=True)
class RefineSettings:
    """Settings of the output-error refinement (module docstring)."""
    segment: float | None = option(
        None, cli="--refine-segment", metavar="S",
        parse=lambda s: {"segment": parse_number(s, "--refine-segment (s)", positive=True)},
        help="multiple-shooting segment length in s (default 7 L/U: seven ship lengths at the approach speed)")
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
        parse=lambda s: {"terms": () if s.strip().lower() == "none" else
                         tuple(n.strip() for n in s.split(",") if n.strip())},
        help="velocity coefficients refined (default all of the set's, except those fixed with --fix); "
             "none: only the factors")
    asymmetry: bool = option(
        True, cli="--refine-asymmetry",
        help="add Yuu and Nuu (a side force and yaw moment at zero drift and yaw rate, ~u^2: the "
             "propeller-induced asymmetry of a single-screw ship, its neutral rudder angle) when the set "
             "lacks them and is not in the MMG form (default on; --no-refine-asymmetry: off)")
    max_iter: int = option(
        40, cli="--refine-iterations", metavar="N",
        parse=lambda s: {"max_iter": int(parse_number(s, "--refine-iterations", positive=True))},
        help="largest number of objective evaluations of the trust-region solver (each Jacobian counts one)")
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
        if self.segment is not None and not (math.isfinite(self.segment) and self.segment > 0):
            raise InputError(f"refine segment must be > 0 s, got {self.segment}")
        if not (math.isfinite(self.weight) and self.weight >= 0):
            raise InputError(f"refine weight must be >= 0, got {self.weight}")
        check_factors({n: 1.0 for n in self.factors}, "refine factors")
        w = dict(self.signals)
        if set(w) != {n for n, _ in SIGNALS} or not all(math.isfinite(v) and v >= 0 for v in w.values()) \
                or not any(w.values()):
            raise InputError(f"refine signals must give a weight >= 0 to each of psi, r, v, u (not all 0), "
                             f"got {self.signals}")
        if not (isinstance(self.max_iter, int) and 1 <= self.max_iter <= 10000):
            raise InputError(f"refine iterations must be 1..10000, got {self.max_iter}")
        return self
