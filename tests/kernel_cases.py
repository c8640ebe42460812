"""Simulations run twice by tests/test_kernel_parity.py: compiled (numba) in the test process and
as plain Python in a subprocess with SHIPID_NO_NUMBA=1 (``python tests/kernel_cases.py OUT.npz``)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from shipid.engine import columns as C
from shipid.engine.ship import load_ship
from shipid.engine.sim import Acceleration, FittedModel, HarmonicForce, MMGModel, Schedule, TurningCircle, ZigZag, simulate

HERE = Path(__file__).resolve().parent
#: two differently proportioned ships (KVLCC2 tanker; a slender synthetic ferry, CG aft of midship)
SHIPS = {"kvlcc2": "kvlcc2", "ferry": str(HERE / "ships" / "ferry.toml")}
COLUMNS = (C.X, C.Y, C.PSI, C.U, C.V, C.R, C.DELTA, C.N_PROP, C.UDOT, C.VDOT, C.RDOT, C.X_H, C.Y_R, C.N_R)


def fitted(ship, stable=True):
    """A polynomial set in primed values typical of a fitted lar35 subset, made dimensional for `ship`."""
    q, L = ship.half_rho_L2_d, ship.L
    nr = -0.05 if stable else 0.5          # a destabilising yaw damping makes the set diverge
    return FittedModel(ship, (("Xudot", -0.022 * q), ("Xuu", -0.022 * q / L), ("Xvr", 0.2 * q), ("Yvdot", -0.2 * q),
                              ("Yuv", -0.3 * q / L), ("Yur", 0.06 * q), ("Y|v|v", -1.0 * q / L),
                              ("Nrdot", -0.011 * q * L ** 2), ("Nuv", -0.13 * q), ("Nur", nr * q * L),
                              ("N|r|r", -0.02 * q * L ** 2)))


def fitted_mmg(ship):
    """The ship's own MMG hull and added masses as a set in the MMG form (speed factors U, /U: the
    mmg preset), made dimensional: the poly_hull path with factors 6 (U) and 7 (1/U)."""
    from shipid.engine.regression.mmg_form import mmg_form_equivalent
    from shipid.engine.regression.terms import dimensional_value

    p = ship.particulars
    return FittedModel(ship, tuple((n, dimensional_value(n, v, p.rho, p.L_pp, p.d, ship.approach_speed))
                                   for n, v in mmg_form_equivalent(ship).items()))


def cases():
    """name -> SimResult for every manoeuvre type, both models, both integrators, both ships."""
    out = {}
    for sname, spec in SHIPS.items():
        ship = load_ship(spec)
        dt = 0.005 * ship.L / ship.approach_speed * 10      # ~ L/U/20, the default's order
        mans = {"turn35s": TurningCircle(35), "turn20p": TurningCircle(20, "port"), "zz10": ZigZag(10),
                "zz20p": ZigZag(20, first="port"), "zz20_10": ZigZag(20, switch_deg=10), "acc": Acceleration()}
        for mname, man in mans.items():
            for which, model in (("mmg", MMGModel(ship)), ("fit", fitted(ship))):
                for method in ("rk4", "euler") if mname in ("turn35s", "zz10") else ("rk4",):
                    out[f"{sname}/{mname}/{which}/{method}"] = simulate(ship, man, model=model, method=method, dt=dt)
        for mname in ("turn35s", "zz20p"):      # the MMG form: U and 1/U factors, MMG coupling terms
            out[f"{sname}/{mname}/mmgform/rk4"] = simulate(ship, mans[mname], model=fitted_mmg(ship), dt=dt)
        ref = simulate(ship, ZigZag(20), dt=dt).track.data
        for rl in (False, True):
            sched = Schedule(tuple(ref[C.T]), tuple(ref[C.DELTA]), tuple(ref[C.N_PROP]), rate_limited=rl)
            out[f"{sname}/schedule_rl{int(rl)}/mmg/rk4"] = simulate(ship, sched, dt=dt)
        out[f"{sname}/zz20/diverging/rk4"] = simulate(ship, ZigZag(20), model=fitted(ship, stable=False), dt=dt)
        ext = FittedModel(ship, fitted(ship).coefficients, xg=False, propeller_rudder=False,
                          external=HarmonicForce(X0=1e-3 * ship.mass.m, XA=5e-4 * ship.mass.m, N0=1e-2 * ship.I_z / ship.L,
                                                 omega=0.05))
        out[f"{sname}/external/harmonic/rk4"] = simulate(ship, Schedule((0.0, 200.0), (0.0, 0.0), (0.0, 0.0)),
                                                         model=ext, dt=dt, initial=(ship.approach_speed, 0.0, 0.0))
    return out


def arrays(results) -> dict:
    """Flat dict of arrays: the track columns, reversal times, divergence time and stop flag."""
    flat = {}
    for name, res in results.items():
        df = res.track.data
        for col in COLUMNS:
            flat[f"{name}|{col}"] = df[col].to_numpy()
        flat[f"{name}|reversals"] = np.asarray(res.track.meta.get("reversal_times_s") or (), float)
        flat[f"{name}|t_stop"] = np.asarray([np.nan if res.t_stop is None else res.t_stop])
        flat[f"{name}|diverged"] = np.asarray([res.diverged])
    return flat


if __name__ == "__main__":
    np.savez(sys.argv[1], **arrays(cases()))
