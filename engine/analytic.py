"""Analytic straight-line solution used to verify integration and differentiation (thesis §5.3, App. H).

Surge-only equation of motion (thesis eq. 5.45 / H.1)::

    (m - Xudot) u' - Xu u = F0 + FA sin(omega t),     u(0) = u0

With ``M = m - Xudot`` and ``k = Xu / M`` (k < 0 for a damped ship) the solution is (eq. 5.46 / H.15,
H.16)::

    u(t) = c1 exp(k t) + A + B sin(omega t) + C cos(omega t)
    A  = -F0 / Xu
    B  = -FA Xu / (M^2 omega^2 + Xu^2)
    C  = -M omega FA / (M^2 omega^2 + Xu^2)
    c1 = u0 - A - C

The acceleration is eq. H.17 and the position is the exact integral ``x(t) = int_0^t u dt`` with
x(0) = 0 (eq. H.18/H.19, written here without the large integration constant c2 so that no
cancellation of big numbers happens)::

    x(t) = c1 (exp(k t) - 1) / k + A t + B (1 - cos(omega t)) / omega + C sin(omega t) / omega

Note: eq. H.18 as printed has ``(m - Xu)^2`` in the denominator of the cos-term where
``(m - Xudot)^2`` is meant (H.19 has it right); the formula above is the correct one and is checked
against a tight-tolerance ODE integration in tests/test_kinematics.py.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError

__all__ = ["StraightLineCase", "THESIS_CASES", "THESIS_MASS_KG", "THESIS_U0_MPS", "velocity",
           "acceleration", "position"]

THESIS_MASS_KG = 320415000.0   # KVLCC2 mass, thesis §5.3.1
THESIS_U0_MPS = 7.9739         # initial surge speed, thesis Table 7.5


@dataclass(frozen=True)
class StraightLineCase:
    """One straight-line verification case (thesis Table 5.1), SI units.

    m [kg], Xudot [kg], Xu [kg/s], F0 [N], FA [N], omega [rad/s], u0 [m/s].
    """

    m: float
    Xudot: float
    Xu: float
    F0: float
    FA: float
    omega: float
    u0: float

    def __post_init__(self):
        for name in ("m", "Xudot", "Xu", "F0", "FA", "omega", "u0"):
            val = getattr(self, name)
            if not isinstance(val, (int, float, np.floating, np.integer)) or not math.isfinite(val):
                raise InputError(f"StraightLineCase.{name} must be a finite number, got {val!r}")
        if self.m - self.Xudot <= 0:
            raise InputError(
                f"StraightLineCase: m - Xudot must be positive (got m={self.m}, Xudot={self.Xudot})")
        if self.Xu == 0:
            raise InputError("StraightLineCase.Xu must be non-zero (eq. 5.46 divides by Xu)")
        if self.omega < 0:
            raise InputError(f"StraightLineCase.omega must be >= 0, got {self.omega}")

    # --- constants of eq. 5.46 / H.12-H.16 -------------------------------------------------------
    @property
    def M(self) -> float:
        """Virtual mass m - Xudot [kg]."""
        return self.m - self.Xudot

    @property
    def k(self) -> float:
        """Exponent Xu / (m - Xudot) [1/s] of the homogeneous solution (eq. H.4)."""
        return self.Xu / self.M

    def _abc(self):
        A = -self.F0 / self.Xu                                   # eq. H.12
        if self.omega == 0.0:                                    # sin(0 t) = 0: no harmonic part
            return A, 0.0, 0.0
        den = self.M ** 2 * self.omega ** 2 + self.Xu ** 2
        B = -self.FA * self.Xu / den                             # eq. H.13
        C = -self.M * self.omega * self.FA / den                 # eq. H.14
        return A, B, C

    @property
    def c1(self) -> float:
        """Constant of the homogeneous part from u(0) = u0 (eq. H.16)."""
        A, _, C = self._abc()
        return self.u0 - A - C

    def force(self, t):
        """External force F0 + FA sin(omega t) [N] (right-hand side of eq. 5.45)."""
        t = np.asarray(t, dtype=float)
        return self.F0 + self.FA * np.sin(self.omega * t)

    # --- solution --------------------------------------------------------------------------------
    def u(self, t):
        """Surge speed u(t) [m/s], thesis eq. 5.46 (= H.15 with c1 from H.16)."""
        t = np.asarray(t, dtype=float)
        A, B, C = self._abc()
        w = self.omega
        return self.c1 * np.exp(self.k * t) + A + B * np.sin(w * t) + C * np.cos(w * t)

    def udot(self, t):
        """Surge acceleration du/dt [m/s^2], thesis eq. H.17."""
        t = np.asarray(t, dtype=float)
        _, B, C = self._abc()
        w = self.omega
        return self.c1 * self.k * np.exp(self.k * t) + B * w * np.cos(w * t) - C * w * np.sin(w * t)

    def x(self, t):
        """Position x(t) = int_0^t u dt [m], x(0) = 0 (thesis eq. H.18/H.19, exact integral).

        ``expm1`` keeps the exponential part accurate for small k t.
        """
        t = np.asarray(t, dtype=float)
        A, B, C = self._abc()
        w = self.omega
        out = self.c1 * np.expm1(self.k * t) / self.k + A * t
        if w != 0.0:
            out = out + B * (1.0 - np.cos(w * t)) / w + C * np.sin(w * t) / w
        return out


def _case(F0: float, FA: float) -> StraightLineCase:
    return StraightLineCase(m=THESIS_MASS_KG, Xudot=-1.0e6, Xu=-2.0e5, F0=F0, FA=FA, omega=0.01,
                            u0=THESIS_U0_MPS)


#: Thesis Table 5.1 cases 1-4 (omega = 0.01 rad/s from Table 7.4, u0 from Table 7.5).
THESIS_CASES: dict[int, StraightLineCase] = {
    1: _case(1.0e6, 0.0),
    2: _case(1.0e6, 7.0e5),
    3: _case(1.0e7, 0.0),
    4: _case(1.0e7, 7.0e6),
}


# Module-level spellings of the same solution (thesis eq. 5.46, H.17, H.18).
def velocity(case: StraightLineCase, t):
    """u(t) [m/s] of ``case``, thesis eq. 5.46."""
    return case.u(t)


def acceleration(case: StraightLineCase, t):
    """du/dt [m/s^2] of ``case``, thesis eq. H.17."""
    return case.udot(t)


def position(case: StraightLineCase, t):
    """x(t) = int_0^t u dt [m] of ``case`` (x(0) = 0), thesis eq. H.18/H.19."""
    return case.x(t)
