"""Verification of simulation and identification against the thesis (§5.3, ch. 7, Appendix J).

The thesis verifies its method in the order of chapter 7 (DESIGN §7):

1. §5.3   the integrator against the analytic straight-line solution (Table 5.1, eq. 5.46);
2. §7.3   the SVD on analytic data (u, u', F) must return Xudot, Xu exactly;
3. §7.4-5 straight sailing, sets 1-3 of Table 7.6, case-4 forces (Table 7.4), u0 of Table 7.5:
          differentiation step 1 s (Tables 7.7, 7.8), 10 s (Tables 7.9, 7.10), unused coefficients
          (Tables 7.11, 7.12);
4. §7.6   3 DOF with uncoupled (Tables 7.13-7.15) and coupled coefficients (Tables 7.16, 7.17);
5. §7.7   two paths: sequential (Table 7.18) and merged (Table 7.19);
6. App. J pure sway (Tables J.1-J.7) and pure yaw (Tables J.8-J.14).

Every track here is simulated with `engine.model.FittedModel` (the known polynomial coefficients,
no propeller or rudder) plus known external forces F0 + FA sin(omega t) per DOF, then handed to
`engine.identify.fit` with those forces as the known-force columns X_N, Y_N, N_Nm.  The fit sees
positions only (x, y, psi), differentiated with Richardson extrapolation at step h (§6.2).

Setting used throughout (thesis §5.3.1, §7, Table J.8): KVLCC2, m = 320 415 000 kg (the ship file's
rho * displacement), x_G = 0 (the thesis' equations have no x_G terms), I_z = I_zG = m (0.25 L)^2 =
2.0507e12 kg m^2 (Table J.8), RK4 with dt = 1 s (Table 7.13), runs of 4000 s (§5.3: "the length of the
manoeuvres ... could be of the order of an hour"; with 4000 s we reproduce Table 7.9 (sets 2, 3) and
Table J.6 to the printed digits, so it is the thesis' length).  omega = 0.01 rad/s everywhere.  Relative errors are
(found - input) / input in %, the thesis' sign convention (Tables 7.8, J.5, J.12).

Findings the tests pin down (details in the docstrings; tables: benchmarks/thesis_tables.py):

* The straight-sailing errors of Table 7.8 are not rounding errors (as §7.5 says) but the truncation
  error of the one-sided edge formulas 6.29/6.30 at the first and last two samples: without those 4
  rows the errors drop from ~1e-2 % to ~1e-5 %.
* The ~3 % added-mass errors of Table 7.14 are not differentiation errors but the RK4 integration
  error of the simulated track at dt = 1 s with r dt up to 0.23 rad; they fall ~16-fold per halving
  of dt (observed 13x and 15x).
* The coupled sets (Tables 7.16, 7.17) cannot be identified with the forces of Table 7.13 (no known
  surge and sway force): the surge and sway equations of motion are then homogeneous linear
  relations between the regressors, and the fit returns Xudot = m, Xvr = -m, Yvdot = Yur = m (the
  rigid-body terms) with all other X, Y coefficients ~0.  The thesis does not list the
  forces of §7.6.2 / §7.7; we use the case-4 surge force (Table 7.4), the sway force of Table J.1
  and the yaw moment of Table 7.13.
* Thesis misprints used corrected: Table 7.17 inputs Xrr = -5e6 (printed -5000000000) and Nuur =
  -7e6 (printed -700000000), as in Tables 7.18/7.19 and consistent with 7.17's own outputs and
  errors; Table 7.16 'Y_vur' is Yvvr (Tables 7.17-7.19); Table J.7 repeats Table J.5 (the 10 s
  errors are those implied by Table J.6, ~ -23 % for Yvdot); Tables 7.8/7.10 head the first column
  eps_Xu (meant eps_Xudot); Table 7.13 lists u'0 twice (second is v'0); §7.7.2 writes the surge
  inertia as (m + Xudot) u' + (-m + Xvr) v r, from eq. 6.1 it is (Xudot - m) u' + (Xvr + m) v r
  (the sum Xudot + Xvr is what a turning track determines).  Eq. 7.2 as printed has
  b = F_known; with eq. 5.45 it must be b = m u' - F (the known force including the rigid-body
  inertia), see test_svd_on_analytic_data_returns_coefficients_exactly.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pandas as pd
import pytest

from shipid.engine import columns as C
from shipid.engine.analytic import THESIS_CASES, THESIS_MASS_KG, THESIS_U0_MPS
from shipid.engine.regression import FitSettings, fit, regression_data, solve_equation
from shipid.engine.regression.terms import TermSet, regressor
from shipid.engine.ship import load_ship
from shipid.engine.sim import FittedModel, Schedule, simulate
from shipid.engine.track import Track

# ================================================================================================
# Setting and helpers
# ================================================================================================
DURATION = 4000.0        # s, thesis §5.3 (t = 4000 s); reproduces Tables 7.9 and J.6 to the printed digits
DT_SIM = 1.0             # s, RK4 step of the thesis' verification runs (Table 7.13)
OMEGA = 0.01             # rad/s, Tables 7.4, 7.13, J.1, J.8
# The simulator stops a run whose speed exceeds 3x its `speed` argument (divergence guard).  The
# verification forces push the ship to ~50 m/s (case 3/4: -F0/Xu = 50 m/s), which is correct
# physics here, so the guard reference is raised to this value.
SPEED_REF = 60.0         # m/s


def thesis_ship():
    """KVLCC2 as the thesis verifies it: m = 320 415 000 kg, x_G = 0, I_z = I_zG (Table J.8)."""
    ship = load_ship("kvlcc2")
    ship = dataclasses.replace(ship, particulars=dataclasses.replace(ship.particulars, x_G=0.0))
    assert ship.mass.m == pytest.approx(THESIS_MASS_KG, rel=1e-12)
    assert ship.mass.I_zG == pytest.approx(2.0507e12, rel=1e-4)      # Table J.8
    return ship


SHIP = thesis_ship()


@dataclasses.dataclass(frozen=True)
class Forces:
    """Known external forces F0 + FA sin(omega t) per DOF [N, N, N m] (thesis Tables 7.4, 7.13, J.1)."""
    X0: float = 0.0
    XA: float = 0.0
    Y0: float = 0.0
    YA: float = 0.0
    N0: float = 0.0
    NA: float = 0.0
    omega: float = OMEGA

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        s = np.sin(self.omega * t)
        return (self.X0 + self.XA * s, self.Y0 + self.YA * s, self.N0 + self.NA * s)


# thesis inputs ---------------------------------------------------------------------------------
CASE4_SURGE = Forces(X0=1.0e7, XA=7.0e6)                        # Table 7.4
TABLE_7_13_FORCES = Forces(N0=1.0e8, NA=7.0e5)                  # Table 7.13 (X, Y forces zero)
SWAY_FORCES = Forces(Y0=1.0e5, YA=7.0e6)                        # Table J.1
YAW_FORCES = Forces(N0=1.0e8, NA=7.0e5)                         # Table J.8
# §7.6.2 / §7.7 do not list their forces; a known force is needed in every DOF (see
# test_coupled_set_needs_a_known_force_in_every_dof), so each DOF gets its thesis force:
COUPLED_FORCES = Forces(X0=1.0e7, XA=7.0e6, Y0=1.0e5, YA=7.0e6, N0=1.0e8, NA=7.0e5)

STRAIGHT_INIT = (THESIS_U0_MPS, 0.0, 0.0)                       # Table 7.5
TURN_INIT = (THESIS_U0_MPS, 0.0, 0.1)                           # Table 7.13
SWAY_INIT = (0.0, 5.0, 0.0)                                     # Table J.2
YAW_INIT = (0.0, 0.0, 0.01)                                     # Table J.9

TABLE_7_6 = {                                                   # straight-sailing sets
    1: {"Xudot": -1.0e6, "Xu": -2.0e5},
    2: {"Xudot": -1.0e5, "Xu": -2.0e4, "Xuu": -1.0e4},
    3: {"Xudot": -1.0e5, "Xu": -2.0e4, "Xuu": -8.0e3, "Xuuu": -500.0},
}
TABLE_J_3 = {                                                   # pure sway sets
    1: {"Yvdot": -1.0e5, "Yv": -2.0e4},
    2: {"Yvdot": -1.0e5, "Yv": -2.0e4, "Yvv": -8.0e3},
    3: {"Yvdot": -1.0e5, "Yv": -2.0e4, "Yvv": -8.0e3, "Yvvv": -500.0},
}
TABLE_J_10 = {                                                  # pure yaw sets
    1: {"Nrdot": -1.0e12, "Nr": -1.0e7},
    2: {"Nrdot": -1.0e12, "Nr": -1.0e7, "Nrr": -8.0e6},
    3: {"Nrdot": -1.0e12, "Nr": -1.0e7, "Nrr": -8.0e6, "Nrrr": -7.0e6},
}
UNCOUPLED = {                                                   # Table 7.14 input
    "Xudot": -1.0e5, "Xu": -2.0e4, "Xuu": -8.0e3, "Xuuu": -500.0,
    "Yvdot": -1.0e5, "Yv": -2.0e4, "Yvv": -8.0e3, "Yvvv": -500.0,
    "Nrdot": -1.0e12, "Nr": -1.0e7, "Nrr": -8.0e6, "Nrrr": -7.0e6,
}
COUPLED_7_16 = {                                                # Table 7.16 input ('Y_vur' = Yvvr)
    "Xudot": -1.0e5, "Xuu": -2.0e4, "Xvv": -8.0e3, "Xrr": -500.0, "Xvr": -1.0e5,
    "Yvdot": -2.0e4, "Yuv": -8.0e3, "Yur": -500.0, "Yuur": -2.0e3, "Yvvr": -2.0e3,
    "Nrdot": -1.0e12, "Nuv": -1.0e7, "Nur": -8.0e6, "Nuur": -7.0e6, "Nvvr": -7.0e6,
}
# Table 7.17 input, misprints corrected (Xrr -5000000000 -> -5e6, Nuur -700000000 -> -7e6)
COUPLED_7_17 = dict(COUPLED_7_16, Xrr=-5.0e6, Yvdot=-2.0e6, Yur=-5.0e5)

# thesis outputs --------------------------------------------------------------------------------
THESIS_7_7 = {1: {"Xudot": -999990.96, "Xu": -199999.99},
              2: {"Xudot": -99982.29, "Xu": -20000.09, "Xuu": -10000.00},
              3: {"Xudot": -99998.55, "Xu": -19998.83, "Xuu": -8000.12, "Xuuu": -500.00}}
THESIS_7_8 = {1: {"Xudot": -0.0009, "Xu": -4.2667e-06},                      # %
              2: {"Xudot": -0.0177, "Xu": 0.0005, "Xuu": -3.4595e-05},
              3: {"Xudot": -0.0014, "Xu": -0.0059, "Xuu": 0.0015, "Xuuu": -0.0006}}
THESIS_7_9 = {1: {"Xudot": -984426.36, "Xu": -199990.94},
              2: {"Xudot": -74497.08, "Xu": -20092.43, "Xuu": -9996.50},
              3: {"Xudot": -99044.36, "Xu": -18473.14, "Xuu": -8153.52, "Xuuu": -496.18}}
THESIS_7_10 = {1: {"Xudot": -1.5574, "Xu": -0.0045},
               2: {"Xudot": -25.5029, "Xu": 0.4622, "Xuu": -0.0350},
               3: {"Xudot": -0.9556, "Xu": -7.6343, "Xuu": 1.9190, "Xuuu": -0.7646}}
# Tables 7.11 (data set 1) and 7.12 (data set 2): fitted sets larger than the simulated one
THESIS_7_11 = {"Constant": {"Xudot": -999990.97, "Xu": -199999.99},
               "Quadratic": {"Xudot": -999977.08, "Xu": -200000.09, "Xuu": 0.00},
               "Cubic": {"Xudot": -999988.13, "Xu": -199999.76, "Xuu": -0.02, "Xuuu": 0.00}}
THESIS_7_12 = {"Quadratic": {"Xudot": -99982.29, "Xu": -20000.09, "Xuu": -10000.00},
               "Cubic": {"Xudot": -99990.06, "Xu": -19999.69, "Xuu": -10000.03, "Xuuu": 0.00}}
FIT_SETS = {"Constant": ("Xudot", "Xu"), "Quadratic": ("Xudot", "Xu", "Xuu"),
            "Cubic": ("Xudot", "Xu", "Xuu", "Xuuu")}
# |eps| in % as printed (2 decimals; 0.00 means < 0.005 %)
THESIS_7_14 = dict(Xudot=2.87, Xu=0.82, Xuu=0.00, Xuuu=0.58, Yvdot=2.76, Yv=0.34, Yvv=0.07,
                   Yvvv=0.24, Nrdot=0.00, Nr=0.15, Nrr=1.13, Nrrr=2.56)
THESIS_7_15 = dict(Xudot=3.32, Xu=141.75, Xuu=17.42, Xuuu=146.23, Yvdot=57.99, Yv=2.63, Yvv=8.33,
                   Yvvv=5.25, Nrdot=0.01, Nr=0.72, Nrr=6.66, Nrrr=17.71)
THESIS_7_16 = dict(Xudot=4.34, Xuu=0.01, Xvv=0.01, Xrr=5637.15, Xvr=4.29, Yvdot=290.27, Yuv=0.02,
                   Yur=11646.74, Yuur=0.38, Yvvr=0.09, Nrdot=0.02, Nuv=0.01, Nur=0.20, Nuur=0.05,
                   Nvvr=0.00)
THESIS_7_17 = dict(Xudot=4.50, Xuu=0.01, Xvv=0.05, Xrr=0.49, Xvr=4.72, Yvdot=15.78, Yuv=0.10,
                   Yur=62.87, Yuur=1.61, Yvvr=0.56, Nrdot=0.05, Nuv=0.02, Nur=0.33, Nuur=0.09,
                   Nvvr=0.01)
THESIS_7_18 = dict(THESIS_7_17, Xudot=0.01, Xuu=0.00, Xvv=0.03, Xrr=0.52, Xvr=0.20)
THESIS_7_19 = dict(THESIS_7_17, Xudot=0.35, Xuu=0.00, Xvv=0.03, Xrr=0.50, Xvr=0.55)
# thesis found values (signed) of Tables 7.16-7.19 where they show which way the error goes
THESIS_7_16_OUT = dict(Xudot=-104344.24, Xvr=-95714.82, Yvdot=38053.11, Yur=57733.71)
THESIS_7_17_OUT = dict(Xudot=-95496.00, Xvr=-104720.00, Yvdot=-1684443.00, Yur=-185674.00)
THESIS_J_4 = {1: {"Yvdot": -99980.53, "Yv": -19999.95},
              2: {"Yvdot": -99980.75, "Yv": -19999.82, "Yvv": -8000.02},
              3: {"Yvdot": -99980.64, "Yv": -20000.18, "Yvv": -7999.88, "Yvvv": -500.01}}
THESIS_J_5 = {1: {"Yvdot": -0.0195, "Yv": -0.0002},
              2: {"Yvdot": -0.0192, "Yv": -0.0009, "Yvv": 0.0002},
              3: {"Yvdot": -0.0194, "Yv": 0.0009, "Yvv": -0.0015, "Yvvv": 0.0026}}
THESIS_J_6 = {1: {"Yvdot": -76960.77, "Yv": -19939.23},
              2: {"Yvdot": -77032.18, "Yv": -19739.30, "Yvv": -8029.42},
              3: {"Yvdot": -76775.90, "Yv": -20195.63, "Yvv": -7851.42, "Yvvv": -515.86}}
THESIS_J_11 = {1: {"Nrdot": -1.00e12, "Nr": -9999992.70},
               2: {"Nrdot": -1.00e12, "Nr": -10000000.32, "Nrr": -8000137.09},
               3: {"Nrdot": -1.00e12, "Nr": -10001157.87, "Nrr": -7980274.76, "Nrrr": -7096090.51}}
THESIS_J_12 = {1: {"Nrdot": -3.5897e-06, "Nr": -7.2977e-05},
               2: {"Nrdot": -2.7034e-06, "Nr": 3.2482e-06, "Nrr": 0.0017},
               3: {"Nrdot": -5.5341e-05, "Nr": 0.0116, "Nrr": -0.2466, "Nrrr": 1.3727}}
THESIS_J_13 = {1: {"Nrdot": -1.00e12, "Nr": -9998775.05},
               2: {"Nrdot": -1.00e12, "Nr": -10009683.27, "Nrr": -7927103.95},
               3: {"Nrdot": -1.00e12, "Nr": -9985986.00, "Nrr": -8299292.12, "Nrrr": -5348112.72}}
THESIS_J_14 = {1: {"Nrdot": 0.0002, "Nr": -0.0122},
               2: {"Nrdot": -0.0008, "Nr": 0.0968, "Nrr": -0.9112},
               3: {"Nrdot": 0.0004, "Nr": -0.1401, "Nrr": 3.7412, "Nrrr": -23.5984}}

#: a thesis error printed as 0.00 (2 decimals) is below this, in %
PRINT_FLOOR = 0.005


def rel_err(found: float, true: float) -> float:
    """Relative error (found - input) / input in %, the thesis' sign convention."""
    return 100.0 * (found - true) / true


def errors(found: dict, true: dict) -> dict:
    return {k: rel_err(found[k], v) for k, v in true.items()}


@functools.lru_cache(maxsize=None)
def simulate_known(coefficients: tuple, forces: Forces, initial: tuple, *, duration=DURATION,
                   dt=DT_SIM, method="rk4") -> Track:
    """Simulate a known coefficient set under known forces; the track carries X_N, Y_N, N_Nm.

    Zero rudder and rps, no propeller/rudder model: only the polynomial hull forces of
    `coefficients` and `forces(t)` act (thesis §7.1.2).
    """
    model = FittedModel(SHIP, coefficients=coefficients, xg=False, propeller_rudder=False,
                        external=forces)
    res = simulate(SHIP, Schedule(t=(0.0, duration), delta=(0.0, 0.0), n=(0.0, 0.0)), model=model,
                   dt=dt, duration=duration, method=method, initial=initial, speed=SPEED_REF)
    assert not res.diverged, res.reason
    df = res.track.data.copy()
    df[C.FX], df[C.FY], df[C.FN] = forces(df[C.T].to_numpy())
    return Track(df, res.track.meta)


def identify(tracks, names, *, h=1.0, edges=True, fixed=None, **settings):
    """Fit `names` to `tracks` with the known-force columns (x_G = 0, as the thesis).

    edges=False drops the first and last two samples of every track (the rows of the one-sided
    formulas 6.29/6.30) before stacking; the thesis keeps them (edges=True).
    """
    st = FitSettings(h=h, known="columns", xg=False, **settings)
    data = None
    if not edges:
        data = pd.concat([regression_data([tr], SHIP, st).iloc[2:-2] for tr in tracks],
                         ignore_index=True)
    return fit(list(tracks), SHIP, TermSet.from_names(list(names)), st, fixed=fixed, data=data)


def force_share(coefficients: dict, track: Track, h=1.0) -> dict:
    """rms(X_i phi_i) / rms(sum of the equation's hydrodynamic force), per coefficient.

    How much of its equation's force a coefficient carries on this track: a tiny share means the
    data hardly constrain it (thesis §7.6.2 on Xrr).
    """
    data = regression_data([track], SHIP, FitSettings(h=h, known="columns", xg=False))
    out = {}
    for eq in "XYN":
        terms = {k: v * regressor(k, data) for k, v in coefficients.items() if k[0] == eq}
        total = math.sqrt(float(np.mean(sum(terms.values()) ** 2)))
        out.update({k: math.sqrt(float(np.mean(f ** 2))) / total for k, f in terms.items()})
    return out


def _items(d: dict) -> tuple:
    return tuple(d.items())


# --- scenarios (cached: tests and benchmarks/thesis_tables.py share them) ----------------------
RK4_STEPS = (40.0, 20.0, 10.0, 5.0)
EULER_STEPS = (8.0, 4.0, 2.0, 1.0)


@functools.lru_cache(maxsize=None)
def integration_errors(case_no: int, method: str) -> tuple:
    """Relative global error (y - w) / y of u at t = 4000 s (eq. 5.47) for the step sequence."""
    case = THESIS_CASES[case_no]
    steps = RK4_STEPS if method == "rk4" else EULER_STEPS
    forces = Forces(X0=case.F0, XA=case.FA, omega=case.omega)
    out = []
    for dt in steps:
        tr = simulate_known(_items({"Xudot": case.Xudot, "Xu": case.Xu}), forces,
                            (case.u0, 0.0, 0.0), dt=dt, method=method)
        t_end = float(tr.data[C.T].iloc[-1])
        assert t_end == pytest.approx(DURATION)
        y = float(case.u(t_end))
        out.append((y - float(tr.data[C.U].iloc[-1])) / y)
    return tuple(out)


def observed_orders(errs) -> np.ndarray:
    e = np.abs(np.asarray(errs))
    return np.log2(e[:-1] / e[1:])


def straight_track(set_no: int) -> Track:
    return simulate_known(_items(TABLE_7_6[set_no]), CASE4_SURGE, STRAIGHT_INIT)


@functools.lru_cache(maxsize=None)
def straight_fit(set_no: int, h: float = 1.0, names: tuple | None = None, edges: bool = True):
    names = tuple(TABLE_7_6[set_no]) if names is None else names
    return identify([straight_track(set_no)], names, h=h, edges=edges)


def uncoupled_track(dt=DT_SIM) -> Track:
    return simulate_known(_items(UNCOUPLED), TABLE_7_13_FORCES, TURN_INIT, dt=dt)


@functools.lru_cache(maxsize=None)
def uncoupled_fit(h=1.0, dt=DT_SIM, edges=True):
    return identify([uncoupled_track(dt)], tuple(UNCOUPLED), h=h, edges=edges)


COUPLED = {"7.16": COUPLED_7_16, "7.17": COUPLED_7_17}
THESIS_COUPLED = {"7.16": THESIS_7_16, "7.17": THESIS_7_17}


def coupled_track(table: str, forces: Forces = COUPLED_FORCES) -> Track:
    return simulate_known(_items(COUPLED[table]), forces, TURN_INIT)


@functools.lru_cache(maxsize=None)
def coupled_fit(table: str, edges=True, forces: Forces = COUPLED_FORCES, **settings):
    return identify([coupled_track(table, forces)], tuple(COUPLED[table]), edges=edges,
                    **settings)


def acceleration_track() -> Track:
    """§7.7.1: a straight path on which the ship accelerates (case-4 surge force, Table 7.4)."""
    return simulate_known(_items(COUPLED_7_17), CASE4_SURGE, STRAIGHT_INIT)


@functools.lru_cache(maxsize=None)
def sequential_fit():
    """§7.7.1: Xudot, Xuu from the straight acceleration, fixed; the rest from the 3-DOF track."""
    straight = identify([acceleration_track()], ("Xudot", "Xuu"))
    fixed = straight.coefficient_dict
    rest = tuple(k for k in COUPLED_7_17 if k not in fixed)
    return straight, identify([coupled_track("7.17")], rest, fixed=fixed)


@functools.lru_cache(maxsize=None)
def merged_fit():
    """§7.7.2: both tracks differentiated separately, stacked, one fit."""
    return identify([coupled_track("7.17"), acceleration_track()], tuple(COUPLED_7_17))


@functools.lru_cache(maxsize=None)
def sway_fit(set_no: int, h=1.0):
    tr = simulate_known(_items(TABLE_J_3[set_no]), SWAY_FORCES, SWAY_INIT)
    return identify([tr], tuple(TABLE_J_3[set_no]), h=h)


@functools.lru_cache(maxsize=None)
def yaw_fit(set_no: int, h=1.0):
    tr = simulate_known(_items(TABLE_J_10[set_no]), YAW_FORCES, YAW_INIT)
    return identify([tr], tuple(TABLE_J_10[set_no]), h=h)


def show(title: str, rows, labels=("ours", "thesis")) -> None:
    """Print `rows` of (name, ours, reference) for pytest -s."""
    print(f"\n{title}")
    for name, ours, ref in rows:
        ref = ref if isinstance(ref, str) else f"{ref:+15.9g}"
        print(f"  {name:9s} {labels[0]} {ours:+15.9g}   {labels[1]} {ref}")


# ================================================================================================
# §5.3 Verifying numerical integration (Table 5.1, eq. 5.46, Fig. 5.5)
# ================================================================================================
@pytest.mark.parametrize("case_no", [1, 2, 3, 4])
def test_rk4_global_error_is_fourth_order(case_no):
    """RK4 on (m - Xudot) u' - Xu u = F0 + FA sin(omega t) against eq. 5.46 at t = 4000 s.

    Simulated: Table 5.1 case, u0 = 7.9739 m/s, dt = 40, 20, 10, 5 s (all divide 4000 s, so the
    last sample is exactly t = 4000 s).  Expected: the relative global error (eq. 5.47) shrinks as
    dt^4, i.e. observed order log2(e(2dt)/e(dt)) = 4 (observed 4.000-4.015).  Tolerance 4 +- 0.2:
    these steps keep the error (2e-7 ... 1e-13) above the rounding floor of u (~1e-15 relative);
    at dt = 2, 1 s case 1 reaches that floor and the estimates drift to 3.1, 2.3 (as the thesis'
    Table 7.3 shows for differentiation).
    """
    errs = integration_errors(case_no, "rk4")
    p = observed_orders(errs)
    print(f"\ncase {case_no} RK4 dt={RK4_STEPS} err={['%.2e' % e for e in errs]} p={np.round(p, 3)}")
    assert np.all(np.abs(p - 4.0) < 0.2)
    assert abs(errs[-1]) < 1e-8           # 5 s steps: RK4 is exact for all practical purposes


@pytest.mark.parametrize("case_no", [1, 2, 3, 4])
def test_euler_global_error_is_first_order(case_no):
    """Explicit Euler, same runs, dt = 8, 4, 2, 1 s: observed order 1 +- 0.1 (O(dt), §5.3.2).

    The thesis (Fig. 5.5b/d) saw Euler's error fluctuate in the sinusoidal cases 2 and 4; at
    t = 4000 s with steps that divide 4000 s we see a clean first order in all four cases
    (orders 1.00-1.02), so all four are asserted.  (A possible cause of the thesis' fluctuation, not
    verifiable from the text: steps that do not divide 4000 s, so that the last numerical u is
    compared with y(4000) at a different time and the sinusoid's phase enters the 'error'.)  The
    Euler error at dt = 1 s (4e-5 ... 2e-4) exceeds RK4's at dt = 5 s by more than 1e4 (asserted).
    """
    errs = integration_errors(case_no, "euler")
    p = observed_orders(errs)
    print(f"\ncase {case_no} Euler dt={EULER_STEPS} err={['%.2e' % e for e in errs]} p={np.round(p, 3)}")
    assert np.all(np.abs(p - 1.0) < 0.1)
    assert abs(errs[-1]) > 1e4 * abs(integration_errors(case_no, "rk4")[-1])   # Euler 1 s vs RK4 5 s


# ================================================================================================
# §7.3 Verifying SVD using the analytic solution (eq. 7.2)
# ================================================================================================
@pytest.mark.parametrize("n", [2, 41, 4001])
@pytest.mark.parametrize("case_no", [1, 2, 3, 4])
def test_svd_on_analytic_data_returns_coefficients_exactly(case_no, n):
    """SVD of [u', u] x = b on the analytic solution returns (Xudot, Xu) to 1e-9 relative.

    Data: u(t), u'(t) of eq. 5.46/H.17 and F = F0 + FA sin(omega t) at n points in [0, 4000] s
    (the thesis: 'independently of the amount of data points n'; n = 2 is the exactly determined
    system).  Sign convention: eq. 5.45 reads Xudot u' + Xu u = m u' - F, so b = m u' - F (eq. 7.2
    prints b = F_known, which holds only if 'known' includes the rigid-body inertia, as App. J
    says: 'together with the inertial forces, they make up the known forces').  The data are exact
    to rounding (~1e-16) and the column-scaled matrix is well conditioned (cond <= ~1e3), so 1e-9
    is rounding times condition number with a wide margin; any formula or solver error would be
    of order 1.
    """
    case = THESIS_CASES[case_no]
    t = np.linspace(0.0, DURATION, n)
    u, ud, F = case.u(t), case.udot(t), case.force(t)
    A = np.column_stack([ud, u])
    b = case.m * ud - F
    res = solve_equation("X", A, b, ["Xudot", "Xu"])
    xudot, xu = res.values
    assert res.rank == 2 and not res.unresolved
    assert xudot == pytest.approx(case.Xudot, rel=1e-9)
    assert xu == pytest.approx(case.Xu, rel=1e-9)
    assert res.condition_number < 1e4


# ================================================================================================
# §7.4-7.5 Straight sailing (Tables 7.4-7.12)
# ================================================================================================
@pytest.mark.parametrize("set_no", [1, 2, 3])
def test_straight_sailing_step_1s_matches_table_7_8(set_no):
    """Sets 1-3 of Table 7.6, case-4 forces, u0 = 7.9739 m/s, 4000 s, h = 1 s (Tables 7.7, 7.8).

    Expected: every coefficient within 0.02 % (Table 7.8's largest entry is 0.0177 %), and our error
    no larger than the thesis' beyond a factor 2.  Why a factor: the error is the deterministic
    truncation error of the edge formulas (next test) and is the same as the thesis' to ~1e-5 of
    the coefficient; the thesis' h = 1 s values carry an extra scatter of that size (the thesis
    calls it rounding; its h = 10 s values, where truncation is 1000x larger, agree with ours to
    six digits).  Ours vs thesis, in %: set 1 Xudot -0.00086 / -0.0009, set 2 Xudot -0.0179 /
    -0.0177, set 3 Xudot -0.0025 / -0.0014 (the largest ratio, 1.8).
    """
    res = straight_fit(set_no).coefficient_dict
    true = TABLE_7_6[set_no]
    err = errors(res, true)
    show(f"Table 7.7/7.8 set {set_no} (h = 1 s): coefficient, eps % ours vs thesis",
         [(k, err[k], THESIS_7_8[set_no][k]) for k in true])
    for k in true:
        assert abs(err[k]) <= 0.02, k
        assert abs(err[k]) <= 2.0 * abs(THESIS_7_8[set_no][k]), k


@pytest.mark.parametrize("set_no", [1, 2, 3])
def test_straight_sailing_error_comes_from_the_edge_formulas(set_no):
    """The Table 7.8 errors are the one-sided edge formulas' truncation, not rounding (cf. §7.5).

    Same data; the first and last two samples (eqs. 6.29, 6.30: O(h^3) and only O(h^2)) are left
    out of the regression.  Expected: every error falls below 1e-4 %.  Bound: what is left is
    rounding.  u' from positions of ~1e5 m carries ~1e-10 relative rounding noise after the
    regression averages it; Xudot u' is only |Xudot|/m (1/320 for set 1, 1/3200 for sets 2, 3) of
    the rigid-body side m u' it is taken from, so its relative error is ~3e-7 (3e-5 %).  Observed:
    <= 4.2e-5 % (Xudot, set 3).
    """
    true = TABLE_7_6[set_no]
    with_edges = errors(straight_fit(set_no).coefficient_dict, true)
    without = errors(straight_fit(set_no, edges=False).coefficient_dict, true)
    show(f"set {set_no}: eps %", [(k, without[k], with_edges[k]) for k in true],
         labels=("without edge rows", "with them"))
    for k in true:
        assert abs(without[k]) < 1e-4, k
    assert max(abs(e) for e in with_edges.values()) > 10 * max(abs(e) for e in without.values())


@pytest.mark.parametrize("set_no", [1, 2, 3])
def test_straight_sailing_step_10s_is_much_worse_and_reproduces_table_7_9(set_no):
    """h = 10 s (Tables 7.9, 7.10): errors grow > 100x, up to 25 % (set 2 Xudot: -25.50 %).

    The h = 10 s error is the deterministic truncation error of the same formulas on the same
    trajectory, so our coefficients must equal Table 7.9: sets 2 and 3 to the printed digits
    (+- 0.02; observed <= 0.012, i.e. <= 1.2e-7 relative).  Set 1 differs by 3e-4 in Xudot (-984746.89 vs
    -984426.36, eps -1.525 % vs -1.557 %) - the one entry we do not reproduce to the printed digits;
    its Xu agrees to 1e-6 (printed in the benchmark, asserted to 1e-3).
    Growth: the worst coefficient per set is > 100x worse than at h = 1 s (edge errors ~h^2..h^3:
    100-1000x; observed 1400-2000x).
    """
    true = TABLE_7_6[set_no]
    e1 = errors(straight_fit(set_no, 1.0).coefficient_dict, true)
    res10 = straight_fit(set_no, 10.0).coefficient_dict
    e10 = errors(res10, true)
    show(f"Table 7.9/7.10 set {set_no} (h = 10 s): coefficient ours vs thesis",
         [(k, res10[k], THESIS_7_9[set_no][k]) for k in true])
    assert max(map(abs, e10.values())) > 100 * max(map(abs, e1.values()))
    for k in true:
        if set_no in (2, 3):      # the printed digits (2 decimals) +- 0.02
            assert res10[k] == pytest.approx(THESIS_7_9[set_no][k], abs=0.02), k
        else:
            assert res10[k] == pytest.approx(THESIS_7_9[set_no][k], rel=1e-3), k
        assert abs(e10[k] - THESIS_7_10[set_no][k]) <= max(0.05 * abs(THESIS_7_10[set_no][k]), 1e-3), k
    if set_no == 2:
        assert e10["Xudot"] == pytest.approx(-25.50, abs=0.01)     # "up to 25 %" (§7.5)


@pytest.mark.parametrize("data_set, fitted", [(1, "Quadratic"), (1, "Cubic"), (2, "Cubic")])
def test_unused_coefficients_come_back_zero(data_set, fitted):
    """Tables 7.11, 7.12: fitting a larger set than simulated gives ~0 for the extra coefficients.

    Data set 1 (Xudot, Xu) or 2 (+ Xuu), h = 1 s, fitted with the quadratic/cubic sets.
    '~0' is measured by the force the extra coefficient would carry, max_t |X_i phi_i(t)|, against
    the largest hydrodynamic force on the track, max_t |sum X_j phi_j|: it must be below 1e-4 -
    smaller than the resolution with which the true coefficients themselves come back (<= 0.02 %
    = 2e-4, Table 7.8).  Observed ~5e-6 (Xuu = -0.016 kg/m on set 1, thesis -0.02).  The true
    coefficients still come back within 0.02 %.
    """
    true = TABLE_7_6[data_set]
    names = FIT_SETS[fitted]
    res = straight_fit(data_set, 1.0, names).coefficient_dict
    ref = (THESIS_7_11 if data_set == 1 else THESIS_7_12)[fitted]
    show(f"Table 7.1{data_set} data set {data_set}, {fitted} fit: coefficient ours vs thesis",
         [(k, res[k], ref[k]) for k in names])
    data = regression_data([straight_track(data_set)], SHIP, FitSettings(h=1.0, known="columns", xg=False))
    hydro = np.max(np.abs(sum(v * regressor(k, data) for k, v in true.items())))
    for k in names:
        if k in true:
            assert abs(rel_err(res[k], true[k])) <= 0.02, k
        else:
            assert np.max(np.abs(res[k] * regressor(k, data))) < 1e-4 * hydro, k
            assert abs(res[k] - ref[k]) < 0.01, k        # thesis prints 0.00 / -0.02


# ================================================================================================
# §7.6.1 Uncoupled coefficients in 3 DOF (Tables 7.13-7.15)
# ================================================================================================
def test_uncoupled_3dof_reproduces_table_7_14():
    """Table 7.13 run (u0 = 7.9739 m/s, r0 = 0.1 rad/s, N = 1e8 + 7e5 sin(0.01 t) N m, dt = 1 s), h = 1 s.

    Expected, as Table 7.14: the added masses Xudot, Yvdot come back with ~3 % error (thesis 2.87 %,
    2.76 %; ours 2.94 %, 2.90 %: asserted within a factor 1.5 of the thesis), every other
    coefficient within 1 % (thesis up to 2.56 %, Nrrr), and the yaw equation no worse than the
    thesis coefficient by coefficient (a printed 0.00 counts as < 0.005 %): ours 1e-5 ... 0.02 %
    against the thesis' 0.00 ... 2.56 %.  Not asserted: the thesis' X/Y errors other than the added
    masses (e.g. Yv 0.34 % vs our 0.86 %, Xuu 0.00 % vs 0.011 %) - they are dominated by the
    integration error of the next test, which depends on integration details the thesis does not
    report (its h = 10 s yaw errors, Table 7.15, agree with ours to 2 %, its X/Y ones do not).
    """
    res = uncoupled_fit().coefficient_dict
    err = errors(res, UNCOUPLED)
    show("Table 7.14 (h = 1 s): |eps| % ours vs thesis", [(k, abs(err[k]), THESIS_7_14[k]) for k in UNCOUPLED])
    for k in ("Xudot", "Yvdot"):
        assert THESIS_7_14[k] / 1.5 <= abs(err[k]) <= 1.5 * THESIS_7_14[k], k
    for k in UNCOUPLED:
        if k not in ("Xudot", "Yvdot"):
            assert abs(err[k]) < 1.0, k
        if k[0] == "N":
            assert abs(err[k]) <= max(THESIS_7_14[k], PRINT_FLOOR), k


def test_uncoupled_added_mass_error_is_the_simulation_step():
    """The ~3 % Xudot/Yvdot errors of Table 7.14 are RK4 integration error of the track, not the method.

    With r up to 0.23 rad/s the body turns r dt = 0.1-0.23 rad per 1 s step, and u' ~ v r is
    ~3200x the hydrodynamic Xudot u' (m / |Xudot|): the track's O(dt^4) defect against its own
    equation of motion goes almost entirely into Xudot and Yvdot.  Halving dt must cut their error
    by ~2^4 = 16; asserted >= 8 (observed 13 and 15.5).  With dt = 0.25 s and the edge rows left out
    they are below 0.05 % (observed 0.011 %, 0.012 %).
    """
    e1 = errors(uncoupled_fit(dt=1.0).coefficient_dict, UNCOUPLED)
    e05 = errors(uncoupled_fit(dt=0.5).coefficient_dict, UNCOUPLED)
    e025 = errors(uncoupled_fit(dt=0.25, edges=False).coefficient_dict, UNCOUPLED)
    show("added masses, eps %", [(k, e1[k], f"{e05[k]:+.3g}   dt 0.25 s, no edge rows {e025[k]:+.3g}")
                                 for k in ("Xudot", "Yvdot")], labels=("dt 1 s", "dt 0.5 s"))
    for k in ("Xudot", "Yvdot"):
        assert abs(e1[k]) >= 8.0 * abs(e05[k]), k
        assert abs(e025[k]) < 0.05, k


def test_uncoupled_step_10s_is_much_worse_table_7_15():
    """h = 10 s on the same track (Table 7.15): every DOF's worst error grows > 5x (observed 20-900x).

    The yaw equation (weakly coupled to the others) reproduces Table 7.15: Nr, Nrr, Nrrr errors
    equal the thesis' within 5 % of their value (0.73/0.72, 6.72/6.66, 17.85/17.71 %); the truncation
    error of h = 10 s is deterministic, so the same trajectory must give the same numbers.
    """
    e1 = errors(uncoupled_fit(1.0).coefficient_dict, UNCOUPLED)
    e10 = errors(uncoupled_fit(10.0).coefficient_dict, UNCOUPLED)
    show("Table 7.15 (h = 10 s): |eps| % ours vs thesis", [(k, abs(e10[k]), THESIS_7_15[k]) for k in UNCOUPLED])
    for eq in "XYN":
        worst1 = max(abs(v) for k, v in e1.items() if k[0] == eq)
        worst10 = max(abs(v) for k, v in e10.items() if k[0] == eq)
        assert worst10 > 5.0 * worst1, eq
    for k in ("Nr", "Nrr", "Nrrr"):
        assert abs(e10[k]) == pytest.approx(THESIS_7_15[k], rel=0.05), k


# ================================================================================================
# §7.6.2 Coupled coefficients in 3 DOF (Tables 7.16, 7.17)
# ================================================================================================
def test_coupled_set_needs_a_known_force_in_every_dof():
    """With Table 7.13's forces (no surge or sway force) the coupled set is not identifiable.

    Physics: with X_known = 0 the surge equation (Xudot - m) u' + Xuu u^2 + Xvv v^2 + Xrr r^2 +
    (Xvr + m) v r = 0 is a homogeneous linear relation between the regressors: x_true and the
    'trivial' x = (Xudot = m, Xvr = -m, others 0) fit equally, and the trivial one fits the
    *numerical* data exactly (b = m(u' - v r) is built from the same derivatives as the regressors);
    likewise sway with b = m(v' + u r): Yvdot = m, Yur = m.
    Expected: the fit returns these trivial solutions (to 1e-3 of m), the column-scaled
    condition number of the X and Y equations exceeds 1e5 (only truncation noise separates the
    directions), and with rcond = 1e-4 the SVD names the unresolved pairs Xudot/Xvr and Yvdot/Yur.
    The yaw equation, which has a known moment, is unaffected (cond < 100).  The thesis' Table 7.16
    results are sensible, so it must have applied surge and sway forces it does not list.
    """
    res = coupled_fit("7.17", forces=TABLE_7_13_FORCES)
    c = res.coefficient_dict
    assert c["Xudot"] == pytest.approx(SHIP.mass.m, rel=1e-3)
    assert c["Xvr"] == pytest.approx(-SHIP.mass.m, rel=1e-3)
    assert c["Yvdot"] == pytest.approx(SHIP.mass.m, rel=1e-3)
    assert c["Yur"] == pytest.approx(SHIP.mass.m, rel=1e-3)
    assert res.equation("X").condition_number > 1e5
    assert res.equation("Y").condition_number > 1e5
    assert res.equation("N").condition_number < 100
    diag = coupled_fit("7.17", forces=TABLE_7_13_FORCES, rcond=1e-4)
    for eq, pair in (("X", {"Xudot", "Xvr"}), ("Y", {"Yvdot", "Yur"})):
        (unres,) = diag.equation(eq).unresolved
        print(f"\n{eq}: {unres.combination}  -- {unres.words}")
        assert {n for n, w in unres.weights if abs(w) > 0.9} == pair
    assert not diag.equation("N").unresolved


@pytest.mark.parametrize("table", ["7.16", "7.17"])
def test_coupled_3dof_in_character_of_tables_7_16_7_17(table):
    """Coupled sets of Tables 7.16/7.17, Table 7.13 initial state, forces COUPLED_FORCES, h = 1 s.

    What the thesis found, and what must come back:
    * Table 7.16: Xrr r^2 is a tiny force (|Xrr| = 500, r ~ 0.1): its share of the X force is
      < 1e-4 (observed 1e-5) and it comes back with > 100 % error (thesis 5637 %, ours ~1.3e4 %);
      Yur likewise carries < 1 % of Y and errs > 50 % (thesis 11647 %, ours 300 %).  After the
      increase of Table 7.17 (Xrr x 1e4, Yur x 1e3) both carry > 1 % and come back within 1 %
      (thesis 0.49 %, 62.87 %; ours 0.91 %, 0.84 %).
    * The added mass Xudot errs by several % with an opposite error in Xvr (thesis 4.3-4.7 %): on
      this motion u' ~ v r, so only Xudot + Xvr is well determined.  The SVD diagnostic shows it:
      the weakest direction of the X equation (rank forced to 4) has its two largest primed weights
      on Xudot and Xvr with opposite signs (x -> x + t(1, -1) barely changes A x), and the errors
      lie along it: dXudot / dXvr in [-1.5, -0.67] (ours -0.90, -0.89; thesis -1.01, -0.95).
      Likewise sway: v' ~ -u r, the weakest Y direction is Yvdot' + Yur' (same sign, both |w| > 0.9),
      and the thesis' huge Yvdot/Yur errors lie exactly on it (dYvdot / dYur = 0.997 and 1.004 in
      its Tables 7.16, 7.17).  With our forces the sway equation is better conditioned for them
      (Yvdot 2.8 %, Yur 300 % in 7.16; 0.16 %, 0.84 % in 7.17).
    * All other coefficients ('accurately predicted' in the thesis): within 1 % (thesis <= 1.61 %).
      Ours are not all below the thesis' (e.g. 7.17 Nrdot 0.38 % vs 0.05 %): with the thesis'
      full-track method they are dominated by the 4 edge rows; next test.
    """
    true = COUPLED[table]
    res = coupled_fit(table)
    c = res.coefficient_dict
    err = errors(c, true)
    share = force_share(true, coupled_track(table))
    show(f"Table {table} (full track, h = 1 s): |eps| % ours vs thesis",
         [(k, abs(err[k]), THESIS_COUPLED[table][k]) for k in true])
    print("  force shares:", {k: f"{v:.1e}" for k, v in share.items()})
    if table == "7.16":
        assert share["Xrr"] < 1e-4 and abs(err["Xrr"]) > 100
        assert share["Yur"] < 1e-2 and abs(err["Yur"]) > 50
    else:
        for k in ("Xrr", "Yur"):
            assert share[k] > 1e-2 and abs(err[k]) < 1.0, k
    forced = coupled_fit(table, rank=(("X", 4), ("Y", 4), ("N", 4)))
    weak = forced.equation("X").unresolved[0]
    print(f"  weakest X direction: {weak.combination}")
    top = dict(sorted(weak.weights, key=lambda nw: -abs(nw[1]))[:2])
    assert set(top) == {"Xudot", "Xvr"} and top["Xudot"] * top["Xvr"] < 0
    weak_y = forced.equation("Y").unresolved[0]
    print(f"  weakest Y direction: {weak_y.combination}")
    top_y = dict(sorted(weak_y.weights, key=lambda nw: -abs(nw[1]))[:2])
    assert set(top_y) == {"Yvdot", "Yur"} and top_y["Yvdot"] * top_y["Yur"] > 0
    assert min(abs(w) for w in top_y.values()) > 0.9
    ratio = (c["Xudot"] - true["Xudot"]) / (c["Xvr"] - true["Xvr"])
    out = THESIS_7_16_OUT if table == "7.16" else THESIS_7_17_OUT
    thesis_ratio = (out["Xudot"] - true["Xudot"]) / (out["Xvr"] - true["Xvr"])
    # Xudot and Xvr have the same primed factor 1/(1/2 rho L^2 d) (Xvr: a = b = 1), so the dimensional
    # ratio of the direction's components is the ratio of its primed weights.
    dir_x = top["Xudot"] / top["Xvr"]
    print(f"  dXudot/dXvr ours {ratio:.3f}, thesis {thesis_ratio:.3f}, weakest direction {dir_x:.3f}")
    assert -1.5 <= ratio <= -0.67
    # The thesis' errors lie along the weakest direction our SVD finds on this track: their ratio is
    # the direction's (observed 1.5 % and 4.5 % apart; tolerance 10 %: the direction also has
    # components ~0.15 on Xvv and Xuu, which the thesis' tiny Xvv/Xuu errors do not follow).
    assert thesis_ratio == pytest.approx(dir_x, rel=0.10)
    # the thesis' large Yvdot / Yur errors lie on the weakest Y direction, (1, 1): v' ~ -u r
    # (Yvdot and Yur also share the primed factor 1/(1/2 rho L^2 d)); the direction has no third
    # component above 0.05, so the match is tight: observed 0.3 % and 0.1 %, tolerance 2 %.
    thesis_y = (out["Yvdot"] - true["Yvdot"]) / (out["Yur"] - true["Yur"])
    dir_y = top_y["Yvdot"] / top_y["Yur"]
    print(f"  thesis dYvdot/dYur {thesis_y:.4f}, weakest direction {dir_y:.4f}")
    assert thesis_y == pytest.approx(dir_y, rel=0.02)
    assert 1.0 < abs(err["Xudot"]) < 20.0
    poor = {"Xudot", "Xvr"} | ({"Xrr", "Yur", "Yvdot"} if table == "7.16" else set())
    for k in true:
        if k not in poor:
            assert abs(err[k]) < 1.0, k


@pytest.mark.parametrize("table", ["7.16", "7.17"])
def test_coupled_3dof_without_edge_rows_beats_the_thesis(table):
    """Same runs, the first/last two samples (one-sided formulas 6.29/6.30) left out of the fit.

    On the turning track the edge formulas' error (-7/6 h^2 f'''' in u', v') is ~1e4x the interior
    error, so 4 rows out of 4001 set most of the full-track error.  Without them every coefficient
    - including the poorly determined Xrr, Yur, Yvdot of Table 7.16 - is at or below the thesis'
    error (printed 0.00 taken as 0.005 %).  Observed e.g. 7.17: Xudot 1.8 % (thesis 4.50), Yur
    0.22 % (62.87), Nur 0.014 % (0.33); 7.16: Xrr 317 % (5637), Yur 212 % (11647).
    """
    true = COUPLED[table]
    err = errors(coupled_fit(table, edges=False).coefficient_dict, true)
    show(f"Table {table} (no edge rows): |eps| % ours vs thesis",
         [(k, abs(err[k]), THESIS_COUPLED[table][k]) for k in true])
    for k in true:
        assert abs(err[k]) <= max(THESIS_COUPLED[table][k], PRINT_FLOOR), k


# ================================================================================================
# §7.7 Using multiple paths (Tables 7.18, 7.19)
# ================================================================================================
def test_sequential_and_merged_fits_improve_surge_coefficients():
    """Table 7.17's set: 3-DOF track + a straight acceleration (case-4 surge force, u0 = 7.9739 m/s).

    Sequential (§7.7.1, Table 7.18): Xudot, Xuu from the straight run (only they act there), fixed,
    the rest from the 3-DOF track.  Merged (§7.7.2, Table 7.19): both tracks differentiated
    separately, stacked, one fit.  Expected, as the thesis:
    * sequential Xudot error at the straight-sailing level (<= 0.02 %, Table 7.8; ours 0.012 %,
      thesis 0.01 %) and no larger than the merged one (ours 2.9 %, thesis 0.35 %);
    * every X coefficient better than the single-manoeuvre fit (Table 7.17) in both;
    * Y and N identical in all three (Tables 7.17-7.19 print the same Y, N columns): the straight
      run has v = r = 0 exactly, so its rows are zero in the Y and N equations.  Asserted to 1e-9.
    """
    true = COUPLED_7_17
    single = coupled_fit("7.17").coefficient_dict
    straight, seq = sequential_fit()
    seq = seq.coefficient_dict
    mer = merged_fit().coefficient_dict
    e_single, e_seq, e_mer = (errors(c, true) for c in (single, seq, mer))
    show("§7.7 X coefficients |eps| %: sequential (thesis Table 7.18); merged, single (thesis 7.19, 7.17)",
         [(k, abs(e_seq[k]), f"{THESIS_7_18[k]:.2f}   merged {abs(e_mer[k]):.4g} ({THESIS_7_19[k]:.2f})"
           f"   single {abs(e_single[k]):.4g} ({THESIS_7_17[k]:.2f})") for k in true if k[0] == "X"],
         labels=("sequential", "(thesis)"))
    assert abs(e_seq["Xudot"]) <= 0.02
    assert abs(e_seq["Xudot"]) <= abs(e_mer["Xudot"])
    for k in true:
        if k[0] == "X":
            assert abs(e_seq[k]) < abs(e_single[k]), k
            assert abs(e_mer[k]) < abs(e_single[k]), k
        else:
            assert seq[k] == pytest.approx(single[k], rel=1e-9), k
            assert mer[k] == pytest.approx(single[k], rel=1e-9), k
    assert dict(straight.equation("X").fixed) == {} and dict(
        sequential_fit()[1].equation("X").fixed) == straight.coefficient_dict


# ================================================================================================
# Appendix J Pure sway and pure yaw
# ================================================================================================
@pytest.mark.parametrize("set_no", [1, 2, 3])
def test_pure_sway_reproduces_tables_j4_j6(set_no):
    """Pure sway (Tables J.1-J.3: Y = 1e5 + 7e6 sin(0.01 t) N, v0 = 5 m/s, u0 = r0 = 0).

    h = 1 s: errors within 0.02 % (Table J.5: -0.0195 % for Yvdot, again the edge rows); h = 10 s:
    much worse (Yvdot -23 %).  Both reproduce the thesis' coefficients (Tables J.4, J.6) to the
    printed digits (+- 0.02; observed +- 0.01, <= 1.3e-7 relative): same method, same trajectory.
    (Table J.7, printed for h = 10 s, repeats Table J.5; the 10 s errors follow from Table J.6.)
    """
    true = TABLE_J_3[set_no]
    r1 = sway_fit(set_no, 1.0).coefficient_dict
    r10 = sway_fit(set_no, 10.0).coefficient_dict
    show(f"Tables J.4/J.6 set {set_no}: h = 1 s and h = 10 s, ours vs thesis",
         [(k + "@1", r1[k], THESIS_J_4[set_no][k]) for k in true]
         + [(k + "@10", r10[k], THESIS_J_6[set_no][k]) for k in true])
    for k in true:
        assert abs(rel_err(r1[k], true[k])) <= 0.02, k
        assert r1[k] == pytest.approx(THESIS_J_4[set_no][k], abs=0.02), k
        assert r10[k] == pytest.approx(THESIS_J_6[set_no][k], abs=0.02), k
    assert abs(rel_err(r10["Yvdot"], true["Yvdot"])) > 20.0


@pytest.mark.parametrize("set_no", [1, 2, 3])
def test_pure_yaw_tables_j11_j14(set_no):
    """Pure yaw (Tables J.8-J.10: N = 1e8 + 7e5 sin(0.01 t) N m, r0 = 0.01 rad/s, u0 = v0 = 0).

    h = 1 s (Table J.12): every error no larger than the thesis' (where the thesis' is below 1e-4 %,
    the rounding level, ours must be below 1e-4 % too); observed max 0.027 % (Nrrr, set 3) against
    the thesis' 1.37 %.  h = 10 s (Tables J.13/J.14): the truncation error is deterministic and
    matches the thesis' coefficients to 1e-3 relative (observed <= 8e-4, Nrrr set 3: -5343854 vs
    -5348113); set 3's Nrrr error is ~ -24 % in both.
    """
    true = TABLE_J_10[set_no]
    e1 = errors(yaw_fit(set_no, 1.0).coefficient_dict, true)
    r10 = yaw_fit(set_no, 10.0).coefficient_dict
    show(f"Table J.12 set {set_no} (h = 1 s): eps % ours vs thesis",
         [(k, e1[k], THESIS_J_12[set_no][k]) for k in true])
    show(f"Table J.13 set {set_no} (h = 10 s): ours vs thesis",
         [(k, r10[k], THESIS_J_13[set_no][k]) for k in true])
    for k in true:
        assert abs(e1[k]) <= max(abs(THESIS_J_12[set_no][k]), 1e-4), k
        assert r10[k] == pytest.approx(THESIS_J_13[set_no][k], rel=1e-3), k
        assert rel_err(r10[k], true[k]) == pytest.approx(THESIS_J_14[set_no][k],
                                                         abs=max(0.05 * abs(THESIS_J_14[set_no][k]), 2e-3)), k
