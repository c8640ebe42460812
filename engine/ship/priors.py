"""Added-mass estimates from the main particulars only (no model test, no MMG table).

Used as fixed values or as the centre of a Tikhonov (ridge) penalty when the added masses cannot be
identified from noisy free-running tracks (benchmarks/real_data_study.py).

Sway and yaw: Clarke, Gedling & Hine (1983) regression on PMM / rotating-arm data,

    -Y'_vdot = pi (T/L)^2 (1 + 0.16 C_b B/T - 5.1 (B/L)^2)
    -N'_rdot = pi (T/L)^2 (1/12 + 0.017 C_b B/T - 0.33 B/L)

in Clarke's prime system, where acceleration derivatives are divided by 1/2 rho L^3 (force) and
1/2 rho L^5 (moment).  Reference: D. Clarke, P. Gedling, G. Hine (1983), "The application of
manoeuvring criteria in hull design using linear theory", Trans. RINA 125, 45-68; the same
formulas and normalisation are implemented in T. I. Fossen's MSS toolbox, VESSELS/clarke83.m
(MA = 1/2 rho L^3 T^-2 (T MA' T^-1), T = diag(1, 1, 1/L)), and in Alexandersson's
vessel-manoeuvring-models ("[Clarke]").  The MMG normalisation (Yasukawa & Yoshimura 2015) divides
by 1/2 rho L^2 d and 1/2 rho L^4 d, so m'_y(MMG) = -Y'_vdot(Clarke) L/T = pi (T/L)(...) and likewise
J'_z.

Surge: Soeding (1982) as given in Fossen's MSS toolbox, HYDRO/addedMassSurge.m:
    m_x = -X_udot = 2.7 rho nabla^(5/3) / L^2
(H. Soeding, "Prediction of ship steering capabilities", Schiffstechnik 29 (1982) 3-29).
An alternative, Brix (1993, Manoeuvring Technical Manual) m_x = m / (pi sqrt(L^3/nabla) - 14), is
returned by ``surge_added_mass_brix`` for comparison only.
"""
from __future__ import annotations

import math

from ..errors import InputError
from .params import Ship


def _particulars(ship: Ship):
    p = ship.particulars
    if p.C_b is None:
        raise InputError(f"ship '{ship.name}': the empirical added-mass estimates need the block coefficient: "
                         f"add field 'C_b' to section [particulars] of its ship file")
    return p


def clarke_primed(L: float, B: float, T: float, C_b: float) -> dict[str, float]:
    """Clarke et al. (1983) in Clarke's prime system: {'Yvdot': Y'_vdot (1/2 rho L^3),
    'Nrdot': N'_rdot (1/2 rho L^5)} (both negative)."""
    S = math.pi * (T / L) ** 2
    return {"Yvdot": -S * (1.0 + 0.16 * C_b * B / T - 5.1 * (B / L) ** 2),
            "Nrdot": -S * (1.0 / 12.0 + 0.017 * C_b * B / T - 0.33 * B / L)}


def surge_added_mass_soding(rho: float, volume: float, L: float) -> float:
    """m_x = 2.7 rho nabla^(5/3) / L^2 in kg (Soeding 1982, via MSS addedMassSurge.m)."""
    return 2.7 * rho * volume ** (5.0 / 3.0) / L ** 2


def surge_added_mass_brix(rho: float, volume: float, L: float) -> float:
    """m_x = m / (pi sqrt(L^3/nabla) - 14) in kg (Brix 1993), for comparison."""
    return rho * volume / (math.pi * math.sqrt(L ** 3 / volume) - 14.0)


def mmg_primed_priors(ship: Ship) -> dict[str, float]:
    """The priors as MMG non-dimensional added masses {'m_x', 'm_y', 'J_z'} (positive; m_x, m_y by
    1/2 rho L^2 d, J_z by 1/2 rho L^4 d), directly comparable with the MMG tables."""
    p = _particulars(ship)
    L, B, T = p.L_pp, p.B, p.d
    c = clarke_primed(L, B, T, p.C_b)
    q = 0.5 * p.rho * L ** 2 * T
    return {"m_x": surge_added_mass_soding(p.rho, p.displacement, L) / q,
            "m_y": -c["Yvdot"] * L / T,
            "J_z": -c["Nrdot"] * L / T}


def added_mass_priors(ship: Ship) -> dict[str, float]:
    """Empirical added-mass coefficients in SI, as the regression's acceleration coefficients:
    {'Xudot': -m_x (kg), 'Yvdot': -m_y (kg), 'Nrdot': -J_z (kg m^2)}.

    Uses only L_pp, B, d (= T), C_b, displacement and rho of the ship (never its [mass] m_x, m_y, J_z):
    Clarke, Gedling & Hine (1983) for sway and yaw, Soeding (1982) for surge (see module docstring).
    """
    p = _particulars(ship)
    L, B, T = p.L_pp, p.B, p.d
    c = clarke_primed(L, B, T, p.C_b)
    k3 = 0.5 * p.rho * L ** 3
    return {"Xudot": -surge_added_mass_soding(p.rho, p.displacement, L),
            "Yvdot": c["Yvdot"] * k3,
            "Nrdot": c["Nrdot"] * k3 * L ** 2}
