"""Froude scaling of a ship (model <-> full scale)."""
from __future__ import annotations

import math
from dataclasses import replace

from ..errors import InputError
from .params import Mass, Ship


def froude_scale(ship: Ship, lam: float, rho: float | None = None) -> Ship:
    """Geometrically similar ship scaled down by lam (lengths / lam), Froude similarity.

    Lengths / lam, volumes / lam^3, speeds and times / sqrt(lam) (so rates * sqrt(lam)), masses
    = rho * volume, inertias scale with rho L^5.  Non-dimensional data are unchanged.
    """
    if lam <= 0:
        raise InputError(f"scale factor must be > 0, got {lam}")
    rho_new = ship.particulars.rho if rho is None else rho
    k_rho = rho_new / ship.particulars.rho
    p = ship.particulars
    part = replace(p, L_pp=p.L_pp / lam, B=p.B / lam, d=p.d / lam, displacement=p.displacement / lam ** 3,
                   x_G=p.x_G / lam, rho=rho_new)
    km, kI = k_rho / lam ** 3, k_rho / lam ** 5
    mass = Mass(m=ship.mass.m * km, I_zG=ship.mass.I_zG * kI, m_x=ship.mass.m_x * km,
                m_y=ship.mass.m_y * km, J_z=ship.mass.J_z * kI)
    prop = replace(ship.propeller, D_P=ship.propeller.D_P / lam)
    rud = replace(ship.rudder, A_R=ship.rudder.A_R / lam ** 2, H_R=ship.rudder.H_R / lam,
                  rate=ship.rudder.rate * math.sqrt(lam))
    return replace(ship, scale=ship.scale * lam, particulars=part, mass=mass, propeller=prop, rudder=rud,
                   approach_speed=ship.approach_speed / math.sqrt(lam))
