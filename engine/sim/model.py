"""Simulating a fitted coefficient set (DESIGN §6, re-simulation).

The fitted model's equations of motion are the regression equations solved for the accelerations:

    (m - X_udot) udot                      = sum' X_i phi_i + X_P + X_R + m v r + m x_G r^2
    (m - Y_vdot) vdot + (m x_G - Y_rdot) rdot = sum' Y_i phi_i + Y_R - m u r
    (m x_G - N_vdot) vdot + (I_z - N_rdot) rdot = sum' N_i phi_i + N_R - m x_G u r

(sum' = the velocity terms; acceleration terms go into the mass matrix).  Propeller and rudder are
the same MMG parts as the reference, so predictions use the same controls.  With xg=False the
origin is the CG (x_G = 0, I_z = I_zG), consistent with a fit made that way.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

from .. import columns as C
from ..errors import InputError
from ..regression.terms import parse_term
from ..ship import Ship
from ..track import Track
from .mmg import ARRAY, MATH, MMGModel
from .simulate import Schedule, SimResult, simulate

# factor -> index into the (u, |u|, v, |v|, r, |r|) value tuple
_IDX = {"u": 0, "|u|": 1, "v": 2, "|v|": 3, "r": 4, "|r|": 5}
_ACC = {"udot": 0, "vdot": 1, "rdot": 2}
_EQ = {"X": 0, "Y": 1, "N": 2}


@dataclass(frozen=True)
class FittedModel:
    """Force model from a coefficient set {name: SI value} plus the ship's propeller/rudder models.

    external: optional known external forces as a function of time, t -> (X, Y, N) in N, N m; with
    propeller_rudder=False only these act (verification cases of thesis ch. 5 and 7).
    """
    ship: Ship
    coefficients: tuple                     # ((name, SI value), ...)
    xg: bool = True
    propeller_rudder: bool = True
    external: Callable | None = None
    _poly: tuple = field(default=(), repr=False, compare=False)
    _minv: tuple = field(default=(), repr=False, compare=False)

    def __post_init__(self):
        poly = ([], [], [])
        M = np.zeros((3, 3))
        s = self.ship
        m = s.mass.m
        xG = s.particulars.x_G if self.xg else 0.0
        Iz = s.mass.I_zG + m * xG ** 2
        M[:] = [[m, 0, 0], [0, m, m * xG], [0, m * xG, Iz]]
        for name, val in self.coefficients:
            if not math.isfinite(val):
                raise InputError(f"coefficient {name} is not finite ({val})")
            t = parse_term(name)
            e = _EQ[t.equation]
            if t.acceleration is not None:
                M[e, _ACC[t.acceleration]] -= val
            else:
                poly[e].append((float(val), tuple(_IDX[f] for f in t.factors)))
        if abs(np.linalg.det(M)) <= 1e-12 * abs(np.prod(np.diag(M))) or np.any(np.diag(M) <= 0):
            raise InputError("fitted mass matrix (m - Xudot, m - Yvdot, I_z - Nrdot) is singular or "
                             "not positive: the added-mass coefficients are unphysical")
        object.__setattr__(self, "_poly", tuple(tuple(p) for p in poly))
        object.__setattr__(self, "_minv", tuple(tuple(float(a) for a in row) for row in np.linalg.inv(M)))
        object.__setattr__(self, "_mmg", MMGModel(self.ship))
        object.__setattr__(self, "_xG", xG)

    @property
    def x_G(self) -> float:
        """x_G used in the rigid-body terms (0 when the fit was made with xg=False)."""
        return self._xG

    @property
    def minv(self) -> tuple:
        """Inverse of the mass matrix (rigid body minus the fitted added masses)."""
        return self._minv

    def term_arrays(self):
        """Velocity terms as arrays for the compiled loop: coefficient, equation index (0 X, 1 Y,
        2 N), factor indices into (u, |u|, v, |v|, r, |r|) padded with -1."""
        terms = [(e, c, idx) for e, p in enumerate(self._poly) for c, idx in p]
        width = max([len(i) for _, _, i in terms] + [1])
        pf = -np.ones((len(terms), width), dtype=np.int64)
        for k, (_, _, idx) in enumerate(terms):
            pf[k, :len(idx)] = idx
        return (np.array([c for _, c, _ in terms], float), np.array([e for e, _, _ in terms], np.int64), pf)

    @classmethod
    def from_fit(cls, result, ship: Ship, **kw) -> "FittedModel":
        return cls(ship=ship, coefficients=tuple(result.coefficients), xg=result.xg, **kw)

    @staticmethod
    def _sum(terms, vals):
        tot = 0.0
        for c, idx in terms:
            p = c
            for i in idx:
                p = p * vals[i]
            tot = tot + p
        return tot

    def hull(self, u, v, r, ops=MATH):
        vals = (u, ops.abs(u), v, ops.abs(v), r, ops.abs(r))
        return tuple(self._sum(p, vals) for p in self._poly)

    def accelerations(self, u, v, r, delta, n, ops=MATH, t=0.0):
        X, Y, N = self.hull(u, v, r, ops)
        if self.propeller_rudder:
            X_P, X_R, Y_R, N_R, _ = self._mmg.propeller_rudder(u, v, r, delta, n, ops)
            X, Y, N = X + X_P + X_R, Y + Y_R, N + N_R
        return self._solve(u, v, r, X, Y, N, t)

    def _solve(self, u, v, r, X, Y, N, t):
        m, xG = self.ship.mass.m, self._xG
        if self.external is not None:
            eX, eY, eN = self.external(t)
            X, Y, N = X + eX, Y + eY, N + eN
        FX = X + m * v * r + m * xG * r * r
        FY = Y - m * u * r
        FN = N - m * xG * u * r
        a = self._minv
        return (a[0][0] * FX + a[0][1] * FY + a[0][2] * FN,
                a[1][0] * FX + a[1][1] * FY + a[1][2] * FN,
                a[2][0] * FX + a[2][1] * FY + a[2][2] * FN)

    def components(self, u, v, r, delta, n):
        """Force components over arrays: hull (velocity terms only), propeller, rudder."""
        u, v, r, delta, n = (np.asarray(a, dtype=float) for a in (u, v, r, delta, n))
        z = np.zeros_like(u)
        X_H, Y_H, N_H = (np.broadcast_to(a, u.shape).astype(float) for a in self.hull(u, v, r, ARRAY))
        if self.propeller_rudder:
            X_P, X_R, Y_R, N_R, T = self._mmg.propeller_rudder(u, v, r, delta, n, ARRAY)
        else:
            X_P = X_R = Y_R = N_R = T = z
        return dict(X_H=X_H, X_P=X_P, X_R=X_R, Y_H=Y_H, Y_R=Y_R, N_H=N_H, N_R=N_R, thrust=T)

    def evaluate(self, u, v, r, delta, n, t=0.0):
        """Arrays: (accelerations, components) with each force evaluated once."""
        c = self.components(u, v, r, delta, n)
        u, v, r = (np.asarray(a, float) for a in (u, v, r))
        acc = self._solve(u, v, r, c["X_H"] + c["X_P"] + c["X_R"], c["Y_H"] + c["Y_R"], c["N_H"] + c["N_R"], t)
        return acc, c


def predict(result, ship: Ship, manoeuvre, **kw) -> SimResult:
    """Simulate `manoeuvre` with a fitted set (same controller and propeller/rudder as the reference).

    Keyword arguments go to `simulate.simulate` (speed, rps, duration, dt, method, name); rps
    defaults to the reference trim so both runs use the same controls.
    """
    model = FittedModel.from_fit(result, ship) if not isinstance(result, FittedModel) else result
    return simulate(ship, manoeuvre, model=model, **kw)


def replay_schedule(track: Track) -> tuple[Schedule, tuple]:
    """The rudder/rps time series of a track as a Schedule, plus its initial (u, v, r).

    Initial velocities come from the track's u, v, r columns if present, else from its first
    positions (differences over the first samples).
    """
    df = track.data
    for col in (C.T, C.DELTA, C.N_PROP):
        if col not in df.columns:
            raise InputError(f"track '{track.name}' has no column '{col}' to replay")
    if all(c in df.columns for c in (C.U, C.V, C.R)):
        init = (float(df[C.U].iloc[0]), float(df[C.V].iloc[0]), float(df[C.R].iloc[0]))
    else:
        from ..kinematics import track_kinematics
        t = df[C.T].to_numpy()
        h = float(np.median(np.diff(t)))
        kin = track_kinematics(track, h)
        init = (float(kin[C.U].iloc[0]), float(kin[C.V].iloc[0]), float(kin[C.R].iloc[0]))
    sched = Schedule(t=tuple(df[C.T]), delta=tuple(df[C.DELTA]), n=tuple(df[C.N_PROP]))
    return sched, init
