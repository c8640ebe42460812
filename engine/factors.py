"""Rudder and propeller factors: multipliers on parts of the ship file's known-force models that a
fit may identify (the output-error refinement, engine/refine.py) and every prediction applies.

The propeller and rudder forces are *known* in the regression (DESIGN §6): they come from the
ship file's MMG models.  Where those models are off for the ship that was measured (a rudder
normal force that is ~20 % larger on model tests than the f_alpha formula gives, a wake fraction
at another Reynolds number), the hull coefficients absorb the difference and extrapolate badly.
A factor corrects the model itself:

    rudder_force         F_N  -> c F_N        (f_alpha -> c f_alpha; Yasukawa & Yoshimura 2015 eq. 21)
    flow_straightening   gamma_R -> c gamma_R (both signs; eq. 24: the lateral inflow to the rudder)
    wake                 1 - w_P -> c (1 - w_P) (w_P0 -> 1 - c (1 - w_P0); eq. 15: the propeller
                         advance J, hence thrust and the rudder inflow u_R)

A factor of 1 is the ship file's model.  Factors are stored with the coefficient set (field
'factors' of the coefficient file) and applied to the ship by `apply_factors` wherever the set is
simulated (engine/sim/predict.py), so fit, predict, validate and the dashboard agree.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Mapping

from .errors import InputError

#: factor name -> what it multiplies (words, for help and reports)
FACTORS = {
    "rudder_force": "the rudder normal force F_N (f_alpha)",
    "flow_straightening": "the flow-straightening coefficients gamma_R (lateral inflow to the rudder)",
    "wake": "the propeller inflow 1 - w_P0 (advance ratio J, thrust and rudder inflow)",
}

#: accepted range of a factor (a factor outside it is a different ship, not a correction)
RANGE = (0.2, 5.0)


def check_factors(factors, where: str = "factors") -> tuple:
    """((name, value), ...) sorted by name; InputError naming the field for an unknown name or a
    value that is not a finite number within RANGE."""
    items = factors.items() if isinstance(factors, Mapping) else factors
    out = {}
    for name, val in items:
        if name not in FACTORS:
            raise InputError(f"{where}: unknown factor {str(name)[:40]!r}; known: {', '.join(FACTORS)}")
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            raise InputError(f"{where}: factor {name} must be a finite number, got {str(val)[:40]!r}")
        if not RANGE[0] <= val <= RANGE[1]:
            raise InputError(f"{where}: factor {name} = {val:g} is outside {RANGE[0]:g}..{RANGE[1]:g}")
        out[name] = float(val)
    return tuple(sorted(out.items()))


def apply_factors(ship, factors) -> "object":
    """The ship with its propeller/rudder models multiplied by the factors (module docstring);
    the ship itself when there are none (or all are 1)."""
    f = dict(check_factors(factors))
    if all(v == 1.0 for v in f.values()):
        return ship
    rud, prop = ship.rudder, ship.propeller
    c = f.get("rudder_force", 1.0)
    g = f.get("flow_straightening", 1.0)
    rud = replace(rud, f_alpha=rud.f_alpha * c, gamma_R_neg=rud.gamma_R_neg * g, gamma_R_pos=rud.gamma_R_pos * g)
    w = f.get("wake", 1.0)
    prop = replace(prop, w_P0=1.0 - w * (1.0 - prop.w_P0))
    return replace(ship, rudder=rud, propeller=prop)


def fixable_coefficients(fit, where: str) -> dict:
    """The coefficients of an earlier fit to fix in a sequential fit (thesis §7.7.1); InputError when
    the set carries rudder/propeller factors: its coefficients hold together with those factors,
    while the new fit's known forces are the ship file's (fix them from the SVD fit instead)."""
    active = {k: v for k, v in fit.factors if v != 1.0}
    if active:
        raise InputError(f"{where}: the set carries rudder/propeller factors "
                         f"({', '.join(f'{k} {v:.4g}' for k, v in active.items())}, from a refinement); its "
                         "coefficients belong with them, not with the ship file's known forces: fix the "
                         "coefficients of the SVD fit (without --refine)")
    return dict(fit.coefficients)
