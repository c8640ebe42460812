"""Force models the simulator runs: the MMG reference of a ship file and a fitted coefficient set.

Both are frozen descriptions that hand the one implementation in engine/sim/kernel.py what it
needs (`kernel_model()`); their methods evaluate the forces there, on floats or on arrays.

The fitted model's equations of motion are the regression equations solved for the accelerations
(docs/identification.md#re-simulation):

    (m - X_udot) udot                          = sum' X_i phi_i + X_P + X_R + m v r + m x_G r^2
    (m - Y_vdot) vdot + (m x_G - Y_rdot) rdot  = sum' Y_i phi_i + Y_R - m u r
    (m x_G - N_vdot) vdot + (I_z - N_rdot) rdot = sum' N_i phi_i + N_R - m x_G u r

(sum' = the velocity terms; acceleration terms go into the mass matrix).  A set in the MMG form
(speed factors U, /U: the mmg preset; `terms.is_mmg_form`) uses the MMG equations of motion
(Yasukawa & Yoshimura 2015 eqs. 4-6) instead: m v r becomes (m - Yvdot) v r and m u r becomes
(m - Xudot) u r, as in the fit (docs/identification.md#mmg-form).  Propeller and rudder are
the same MMG parts as the reference, so predictions use the same controls.  With xg=False the
origin is the CG (x_G = 0, I_z = I_zG), consistent with a fit made that way.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..regression.terms import is_mmg_form, parse_term
from ..ship import Ship
from . import kernel as K
from .params import pack_ship

_FACTOR_INDEX = {"u": 0, "|u|": 1, "v": 2, "|v|": 3, "r": 4, "|r|": 5, "U": 6, "/U": 7}   # kernel.poly_hull
_ACC = {"udot": 0, "vdot": 1, "rdot": 2}
_EQ = {"X": 0, "Y": 1, "N": 2}
COMPONENTS = ("X_H", "X_P", "X_R", "Y_H", "Y_R", "N_H", "N_R", "thrust")


@dataclass(frozen=True)
class HarmonicForce:
    """Known external forces F0 + FA sin(omega t) per DOF, in N, N, N m (thesis §5.3 and the
    verification cases of chapter 7: Tables 7.4, 7.13, J.1)."""
    X0: float = 0.0
    XA: float = 0.0
    Y0: float = 0.0
    YA: float = 0.0
    N0: float = 0.0
    NA: float = 0.0
    omega: float = 0.0      # rad/s

    @classmethod
    def like(cls, obj) -> "HarmonicForce":
        """A HarmonicForce from any object with the same attributes (X0, XA, ..., omega)."""
        if isinstance(obj, cls):
            return obj
        try:
            return cls(**{k: float(getattr(obj, k)) for k in ("X0", "XA", "Y0", "YA", "N0", "NA", "omega")})
        except (AttributeError, TypeError, ValueError):
            raise InputError("external force must be a HarmonicForce (X0, XA, Y0, YA, N0, NA, omega)") from None

    def __call__(self, t):
        """(X, Y, N) at time(s) t in s."""
        s = np.sin(self.omega * np.asarray(t, dtype=float))
        return self.X0 + self.XA * s, self.Y0 + self.YA * s, self.N0 + self.NA * s

    def packed(self) -> np.ndarray:
        return np.array([self.X0, self.Y0, self.N0, self.XA, self.YA, self.NA, self.omega], float)


_NO_EXTERNAL = np.zeros(7)
_NO_TERMS = (np.zeros(0), np.zeros(0, np.int64), -np.ones((0, 1), np.int64))


def _arrays(*a):
    """Broadcast inputs to contiguous float64 1-d arrays; also tells whether they were all scalars."""
    scalar = all(np.ndim(x) == 0 for x in a)
    b = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in a))
    return [np.ascontiguousarray(x, dtype=float).reshape(-1) for x in b], scalar, b[0].shape


class _Forces:
    """Evaluation shared by both models (everything goes through the kernel)."""

    def kernel_model(self) -> K.KernelModel:  # pragma: no cover - defined by the subclasses
        raise NotImplementedError

    def evaluate(self, u, v, r, delta, n, t=0.0):
        """(accelerations, components) with each force evaluated once, on floats or arrays."""
        (u, v, r, delta, n, t), scalar, shape = _arrays(u, v, r, delta, n, t)
        out = np.empty((u.size, len(K.OUTPUTS)))
        K.evaluate(self.kernel_model(), t, u, v, r, delta, n, out)
        cols = {name: (out[:, j].reshape(shape) if not scalar else float(out[0, j]))
                for j, name in enumerate(K.OUTPUTS)}
        acc = (cols["udot"], cols["vdot"], cols["rdot"])
        return acc, {k: cols[k] for k in COMPONENTS}

    def accelerations(self, u, v, r, delta, n, t=0.0):
        """(udot, vdot, rdot) in m/s², m/s², rad/s² on floats or arrays."""
        if all(np.ndim(x) == 0 for x in (u, v, r, delta, n, t)):
            return K.accelerations(self.kernel_model(), float(t), float(u), float(v), float(r), float(delta),
                                   float(n))
        return self.evaluate(u, v, r, delta, n, t)[0]

    def components(self, u, v, r, delta, n):
        """Force components (dict name -> array, N or N m): hull (velocity terms), propeller, rudder."""
        return self.evaluate(u, v, r, delta, n)[1]


@dataclass(frozen=True)
class MMGModel(_Forces):
    """The MMG model of one ship (Yasukawa & Yoshimura 2015; docs/mmg_model.md)."""
    ship: Ship

    def kernel_model(self) -> K.KernelModel:
        return _mmg_kernel(self.ship)

    def propeller_rudder(self, u, v, r, delta, n):
        """(X_P, X_R, Y_R, N_R, thrust) in N / N m, on floats or arrays (eqs. 13-28)."""
        p = pack_ship(self.ship)
        if all(np.ndim(x) == 0 for x in (u, v, r, delta, n)):
            return K.propeller_rudder(p, float(u), float(v), float(r), float(delta), float(n))
        (u, v, r, delta, n), _, shape = _arrays(u, v, r, delta, n)
        out = np.empty((u.size, 5))
        K.propeller_rudder_on(p, u, v, r, delta, n, out)
        return tuple(out[:, j].reshape(shape) for j in range(5))

    def hull(self, u, v, r):
        """MMG hull forces (X_H, Y_H, N_H) in N, N, N m (eqs. 9-11), on floats or arrays."""
        _require_hull(self.ship)
        if all(np.ndim(x) == 0 for x in (u, v, r)):
            return K.mmg_hull(pack_ship(self.ship), float(u), float(v), float(r))
        _, comp = self.evaluate(u, v, r, 0.0, 0.0)
        return comp["X_H"], comp["Y_H"], comp["N_H"]


def _require_hull(ship: Ship) -> None:
    if ship.hull is None:
        raise InputError(f"ship '{ship.name}' has no MMG hull derivatives (section [hull] of its ship file): "
                         f"it cannot be simulated with the MMG reference model")


@functools.lru_cache(maxsize=64)
def _mmg_kernel(ship: Ship) -> K.KernelModel:
    _require_hull(ship)
    s = ship.mass
    m, xG = s.m, ship.particulars.x_G
    M = np.array([[m + s.m_x, 0.0, 0.0], [0.0, m + s.m_y, xG * m], [0.0, xG * m, ship.I_z + s.J_z]])
    return K.KernelModel(K.MMG_HULL, pack_ship(ship), *_NO_TERMS, np.linalg.inv(M), m + s.m_y, m + s.m_x, xG,
                         True, _NO_EXTERNAL, False)


@dataclass(frozen=True)
class FittedModel(_Forces):
    """Force model from a coefficient set {name: SI value} plus the ship's propeller/rudder models.

    external: optional known external force (`HarmonicForce`, thesis §5.3); with
    propeller_rudder=False only it and the hull act (verification cases of thesis ch. 5 and 7).
    """
    ship: Ship
    coefficients: tuple                     # ((name, SI value), ...)
    xg: bool = True
    propeller_rudder: bool = True
    external: HarmonicForce | None = None

    def __post_init__(self):
        if self.external is not None:
            object.__setattr__(self, "external", HarmonicForce.like(self.external))
        self.kernel_model()        # validate now (unphysical mass matrix, non-finite values)

    @property
    def x_G(self) -> float:
        """x_G used in the rigid-body terms (0 when the fit was made with xg=False)."""
        return self.ship.particulars.x_G if self.xg else 0.0

    @property
    def mmg_form(self) -> bool:
        """True for a set in the MMG form (speed factors): the MMG equations of motion (module doc)."""
        return is_mmg_form(n for n, _ in self.coefficients)

    @property
    def minv(self) -> np.ndarray:
        """Inverse of the mass matrix (rigid body minus the fitted added masses)."""
        return self.kernel_model().minv

    def kernel_model(self) -> K.KernelModel:
        return _fitted_kernel(self)

    @classmethod
    def from_fit(cls, result, ship: Ship, **kw) -> "FittedModel":
        """The model of a coefficient set, with its rudder/propeller factors applied to the ship."""
        from ..factors import apply_factors

        return cls(ship=apply_factors(ship, getattr(result, "factors", ())), coefficients=tuple(result.coefficients),
                   xg=result.xg, **kw)

    def hull(self, u, v, r):
        """Hull forces of the velocity terms (X, Y, N) in N, N, N m, on floats or arrays."""
        if all(np.ndim(x) == 0 for x in (u, v, r)):
            return K.poly_hull(self.kernel_model(), float(u), float(v), float(r))
        _, comp = self.evaluate(u, v, r, 0.0, 0.0)
        return comp["X_H"], comp["Y_H"], comp["N_H"]


@functools.lru_cache(maxsize=256)
def _fitted_kernel(model: FittedModel) -> K.KernelModel:
    s = model.ship
    m, xG = s.mass.m, model.x_G
    Iz = s.mass.I_zG + m * xG ** 2
    M = np.array([[m, 0.0, 0.0], [0.0, m, m * xG], [0.0, m * xG, Iz]])
    terms = []
    for name, val in model.coefficients:
        if not math.isfinite(val):
            raise InputError(f"coefficient {name} is not finite ({val})")
        t = parse_term(name)
        e = _EQ[t.equation]
        if t.acceleration is not None:
            M[e, _ACC[t.acceleration]] -= val
        else:
            terms.append((float(val), e, tuple(_FACTOR_INDEX[f] for f in t.factors)))
    if abs(np.linalg.det(M)) <= 1e-12 * abs(np.prod(np.diag(M))) or np.any(np.diag(M) <= 0):
        raise InputError("fitted mass matrix (m - Xudot, m - Yvdot, I_z - Nrdot) is singular or "
                         "not positive: the added-mass coefficients are unphysical")
    width = max([len(f) for _, _, f in terms] + [1])
    factors = -np.ones((len(terms), width), dtype=np.int64)
    for k, (_, _, f) in enumerate(terms):
        factors[k, :len(f)] = f
    coef = np.array([c for c, _, _ in terms], float)
    eq = np.array([e for _, e, _ in terms], np.int64)
    ext = model.external
    m_vr = m_ur = m
    if model.mmg_form:      # (m + m_y) v r, (m + m_x) u r with m_x = -Xudot, m_y = -Yvdot (YY2015 eqs. 4-5)
        acc = {parse_term(n).key: float(v) for n, v in model.coefficients if parse_term(n).acceleration}
        m_vr, m_ur = m - acc.get(("Y", ("vdot",)), 0.0), m - acc.get(("X", ("udot",)), 0.0)
    return K.KernelModel(K.POLY_HULL, pack_ship(s), coef, eq, factors, np.linalg.inv(M), m_vr, m_ur, xG,
                         bool(model.propeller_rudder), _NO_EXTERNAL if ext is None else ext.packed(),
                         ext is not None)


@functools.lru_cache(maxsize=256)
def trim_rps(ship: Ship, speed: float | None = None) -> float:
    """Propeller rps giving X = 0 on a steady straight run at `speed` (m/s), rudder amidships."""
    from scipy.optimize import brentq

    U = ship.approach_speed if speed is None else float(speed)
    if not U > 0:
        raise InputError(f"speed must be > 0 m/s, got {U}")
    p = pack_ship(ship)
    _require_hull(ship)
    X_H = K.mmg_hull(p, U, 0.0, 0.0)[0]

    def surplus(n):
        return X_H + K.propeller_rudder(p, U, 0.0, 0.0, 0.0, n)[0]

    hi = 1.0
    while surplus(hi) < 0:
        hi *= 2.0
        if hi > 1e4:
            raise InputError(f"ship '{ship.name}': cannot trim rps for {U} m/s: the propeller [propeller] "
                             f"cannot overcome the hull resistance [hull] R0 at any rps")
    return brentq(surplus, 1e-6, hi, xtol=1e-14, rtol=1e-14)
