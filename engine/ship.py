"""Ship parameters: frozen dataclasses loaded from TOML presets in engine/ships/.

All values SI (m, kg, s, rad) except where a name says otherwise; MMG interaction factors and hull
derivatives are non-dimensional exactly as in Yasukawa & Yoshimura (2015) / DESIGN §4.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields, replace
from pathlib import Path

from .errors import InputError

SHIPS_DIR = Path(__file__).with_name("ships")


@dataclass(frozen=True)
class Particulars:
    L_pp: float          # m
    B: float             # m
    d: float             # m
    displacement: float  # m^3
    x_G: float           # m, CG forward of midship
    C_b: float
    rho: float           # kg/m^3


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


# ---------------------------------------------------------------- loading and validation

def _section(doc: dict, key: str, where: str) -> dict:
    sec = doc.get(key)
    if not isinstance(sec, dict):
        raise InputError(f"{where}: missing section [{key}]")
    return sec


def _number(sec: dict, key: str, where: str, *, positive=False, nonneg=False, default=None) -> float:
    if key not in sec:
        if default is not None:
            return float(default)
        raise InputError(f"{where}: missing field '{key}'")
    val = sec[key]
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
        raise InputError(f"{where}: field '{key}' must be a finite number, got {val!r}")
    if positive and val <= 0:
        raise InputError(f"{where}: field '{key}' must be > 0, got {val!r}")
    if nonneg and val < 0:
        raise InputError(f"{where}: field '{key}' must be >= 0, got {val!r}")
    return float(val)


def _check_unknown(sec: dict, allowed: set, where: str) -> None:
    unknown = sorted(set(sec) - allowed)
    if unknown:
        raise InputError(f"{where}: unknown field(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")


_POSITIVE = {"L_pp", "B", "d", "displacement", "rho", "C_b", "D_P", "A_R", "H_R", "f_alpha",
             "epsilon", "k_zz", "m", "C1", "rate_deg_s", "max_deg"}
_FRACTION = {"t_P", "w_P0", "t_R"}  # must lie in [0, 1)


def ship_from_dict(doc: dict, where: str = "ship") -> Ship:
    """Build and validate a Ship from a parsed TOML document (see engine/ships/kvlcc2.toml)."""
    if "base" in doc:
        base = load_ship(str(doc["base"]))
        _check_unknown(doc, {"name", "description", "base", "scale", "rho", "approach_speed"}, where)
        lam = _number(doc, "scale", where, positive=True)
        rho = _number(doc, "rho", where, positive=True, default=base.particulars.rho)
        ship = froude_scale(base, lam / base.scale, rho=rho)
        return replace(ship, name=str(doc.get("name", ship.name)),
                       description=str(doc.get("description", ship.description)), scale=lam)

    _check_unknown(doc, {"name", "description", "scale", "particulars", "mass", "propeller", "rudder",
                         "hull", "operation"}, where)

    def read(key, names):
        sec = _section(doc, key, where)
        _check_unknown(sec, set(names), f"{where} [{key}]")
        out = {}
        for n in names:
            w = f"{where} [{key}]"
            out[n] = _number(sec, n, w, positive=n in _POSITIVE)
            if n in _FRACTION and not 0 <= out[n] < 1:
                raise InputError(f"{w}: field '{n}' must lie in [0, 1), got {out[n]!r}")
        return out

    part = Particulars(**read("particulars", [f.name for f in fields(Particulars)]))
    msec = _section(doc, "mass", where)
    _check_unknown(msec, {"m", "k_zz", "I_zG", "m_x", "m_y", "J_z"}, f"{where} [mass]")
    w = f"{where} [mass]"
    m = _number(msec, "m", w, positive=True, default=part.rho * part.displacement)
    if "I_zG" in msec:
        I_zG = _number(msec, "I_zG", w, positive=True)
    else:
        I_zG = m * (_number(msec, "k_zz", w, positive=True) * part.L_pp) ** 2
    q = 0.5 * part.rho * part.L_pp ** 2 * part.d
    mass = Mass(m=m, I_zG=I_zG, m_x=_number(msec, "m_x", w, nonneg=True) * q,
                m_y=_number(msec, "m_y", w, nonneg=True) * q,
                J_z=_number(msec, "J_z", w, nonneg=True) * q * part.L_pp ** 2)
    prop = Propeller(**read("propeller", [f.name for f in fields(Propeller)]))
    rsec = read("rudder", [f.name for f in fields(Rudder) if f.name not in ("rate", "max_angle")]
                + ["rate_deg_s", "max_deg"])
    rate, max_deg = rsec.pop("rate_deg_s"), rsec.pop("max_deg")
    if max_deg > 90:
        raise InputError(f"{where} [rudder]: field 'max_deg' must be <= 90, got {max_deg}")
    rudder = Rudder(**rsec, rate=math.radians(rate), max_angle=math.radians(max_deg))
    hull = HullMMG(**read("hull", [f.name for f in fields(HullMMG)])) if "hull" in doc else None
    op = _section(doc, "operation", where)
    _check_unknown(op, {"approach_speed"}, f"{where} [operation]")
    U0 = _number(op, "approach_speed", f"{where} [operation]", positive=True)
    return Ship(name=str(doc.get("name", "ship")), description=str(doc.get("description", "")),
                scale=_number(doc, "scale", where, positive=True, default=1.0), particulars=part,
                mass=mass, propeller=prop, rudder=rudder, hull=hull, approach_speed=U0)


def available_ships() -> list[str]:
    return sorted(p.stem for p in SHIPS_DIR.glob("*.toml"))


def load_ship(name_or_path: str) -> Ship:
    """Load a preset by name (engine/ships/NAME.toml) or a TOML file by path."""
    path = Path(name_or_path)
    if not (path.suffix == ".toml" and path.exists()):
        path = SHIPS_DIR / f"{name_or_path}.toml"
        if not path.exists():
            raise InputError(f"unknown ship '{name_or_path}'; presets: {', '.join(available_ships())}"
                             " (or give a path to a .toml file)")
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML: {exc}") from None
    return ship_from_dict(doc, where=str(path.name))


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
