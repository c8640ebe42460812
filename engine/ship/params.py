"""Ship parameters: the frozen dataclasses a ship file (engine/ship/presets/*.toml) is read into.

All values SI (m, kg, s, rad) except where a name says otherwise; MMG interaction factors and hull
derivatives are non-dimensional exactly as in Yasukawa & Yoshimura (2015); docs/mmg_model.md#ship-files.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace


@dataclass(frozen=True)
class Particulars:
    L_pp: float          # m
    B: float             # m
    d: float             # m
    displacement: float  # m^3
    x_G: float           # m, CG forward of midship
    rho: float           # kg/m^3
    C_b: float | None = None   # block coefficient (only the added-mass priors need it)


@dataclass(frozen=True)
class Mass:
    m: float     # kg
    I_zG: float  # kg m^2, about the CG
    m_x: float   # kg, added mass in surge
    m_y: float   # kg, added mass in sway
    J_z: float   # kg m^2, added moment of inertia in yaw


@dataclass(frozen=True)
class Propeller:
    D_P: float
    t_P: float
    w_P0: float
    x_P: float   # x_P / L_pp
    k0: float
    k1: float
    k2: float
    C1: float
    C2_pos: float
    C2_neg: float


@dataclass(frozen=True)
class Rudder:
    A_R: float
    H_R: float
    t_R: float
    a_H: float
    x_H: float   # x_H / L_pp
    x_R: float   # x_R / L_pp
    epsilon: float
    kappa: float
    l_R: float   # l_R / L_pp
    gamma_R_neg: float
    gamma_R_pos: float
    f_alpha: float
    rate: float      # rad/s, steering gear rate limit
    max_angle: float  # rad


@dataclass(frozen=True)
class HullMMG:
    """MMG hull derivatives (primed, Yasukawa & Yoshimura 2015 eq. 9-11)."""
    R0: float
    X_vv: float
    X_vr: float
    X_rr: float
    X_vvvv: float
    Y_v: float
    Y_r: float
    Y_vvv: float
    Y_vvr: float
    Y_vrr: float
    Y_rrr: float
    N_v: float
    N_r: float
    N_vvv: float
    N_vvr: float
    N_vrr: float
    N_rrr: float


@dataclass(frozen=True)
class Ship:
    name: str
    description: str
    scale: float            # model scale ratio lambda (1 = full scale)
    particulars: Particulars
    mass: Mass
    propeller: Propeller
    rudder: Rudder
    hull: HullMMG | None    # reference MMG hull model (None if the ship only has propeller/rudder data)
    approach_speed: float   # m/s
    # ((quantity, (low, high)), ...): the state envelope of the data an identified ship file was fitted
    # to ([envelope] of `shipid fit --ship-out`; engine/envelope.py); () for a ship that is not fitted
    envelope: tuple = ()
    # where it was read from: "preset:NAME", an absolute file path, or "" (built in Python); not part
    # of the ship's identity (equality, hashing): the same ship read from two places is the same ship
    source: str = field(default="", compare=False)

    @property
    def L(self) -> float:
        return self.particulars.L_pp

    @property
    def I_z(self) -> float:
        """Yaw moment of inertia about midship, I_zG + m x_G^2 (kg m^2)."""
        return self.mass.I_zG + self.mass.m * self.particulars.x_G ** 2

    @property
    def half_rho_L2_d(self) -> float:
        p = self.particulars
        return 0.5 * p.rho * p.L_pp ** 2 * p.d

    def with_mass(self, **kw) -> "Ship":
        return replace(self, mass=replace(self.mass, **kw))
