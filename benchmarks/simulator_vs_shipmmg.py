"""Wall time and accuracy of our simulator against the PyPI package `shipmmg` (KVLCC2 L7 model).

Manoeuvres: 35 deg turning circle to 360 deg heading change, 10/10 and 20/20 zig-zags (first rudder
to starboard, stopped at the 5th reversal).  Ours: engine.simulate (fixed-step RK4) at
`default_dt` with the 'kvlcc2_l7' preset (Froude-scaled from full scale, fresh water, rps trimmed
for the approach speed).  shipmmg gets the same durations (the ones our runs take).

Accuracy, the same meaning in both columns: "error of the run timed against a much more accurate
run of the same model" -- max position error over the run (m and % of L) and the heading error at
the end.  Ours: against our own run at dt/4.  shipmmg: against shipmmg at rtol = atol = 1e-12 on the
same time grid (its solver's self-convergence); a second figure adds a 4x finer time grid, because
shipmmg also discretises its *inputs* on the time grid (rudder ramp through a cubic spline, zig-zag
reversals at the first grid sample past the switching heading).

shipmmg inputs (all printed at run time): its own KVLCC2 L7 case, the `ship_KVLCC2_L7_model`
fixture of ShipMMG/shipmmg tests/conftest.py (L_pp 7.00, B 1.27, d 0.46, nabla 3.27 m^3, x_G 0.25,
D_p 0.216, H_R 0.345, A_R 0.0539, x_P' -0.690, rho 1.025 t/m^3, hull/propeller/rudder
coefficients of Yasukawa & Yoshimura 2015), with two departures, both needed for a fair run:
  * the fixture gives masses in tonnes (rho = 1.025) but leaves simulate_mmg_3dof at its default
    rho = 1025 for the forces (kg/m^3), i.e. forces 1000x too large for the mass.  We pass
    rho = 1.025 to the simulator, so everything is in t, kN, m, s (= SI with rho = 1025 kg/m^3);
    the verbatim fixture is shown once for the record.
  * zigzag_test_mmg_3dof does not forward **options (method, rtol, ...) to simulate_mmg_3dof
    (mmg_3dof.py, "# TODO"), so it always runs RK45 at scipy's default rtol 1e-3.  We wrap the
    module's simulate_mmg_3dof to add the solver options; its zig-zag logic runs unchanged.
nps = 17.95 rps (its case), u0 = our approach speed, rudder rate = ours (2.32 deg/s full scale,
Froude-scaled), time grid 10 samples/s for the turn (its fixture) and 125 samples/s for the
zig-zags (its zig-zag test: 10000 samples over 80 s).  solver RK45, rtol 1e-9 (atol scipy's
default 1e-6; an rtol = atol = 1e-9 variant is printed as well).

Run:  python benchmarks/simulator_vs_shipmmg.py [--repeats N]     (about a minute)
"""
from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

import numpy as np
import pandas as pd

from shipid.engine import columns as C
from shipid.engine.metrics import track_metrics
from shipid.engine.ship import load_ship
from shipid.engine.sim import TurningCircle, ZigZag, default_dt, simulate

SHIP = "kvlcc2_l7"
MANOEUVRES = [("turning 35 -> 360 deg", TurningCircle(35, stop_heading_deg=360)),
              ("zig-zag 10/10", ZigZag(10)),
              ("zig-zag 20/20", ZigZag(20))]
DT_FACTORS = (2, 4, 10)          # extra runs of ours, dt = factor x default, for the trade-off

SM_NPS = 17.95                   # rps, shipmmg's KVLCC2 L7 case
SM_RTOL = 1e-9
SM_REF_TOL = 1e-12
SM_SPS = {"turning": 10, "zigzag": 125}   # time-grid samples per second (its fixtures)
SM_RHO = 1.025                   # t/m^3: consistent with its masses in t


def median_time(fn, repeats: int):
    """(median wall time in s, last result) of fn() over `repeats` calls after one warm-up."""
    out = fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def errors(t, x, y, psi, t_ref, x_ref, y_ref, psi_ref):
    """Max position error (m) over t and |heading error| (deg) at t[-1], reference interpolated."""
    keep = t <= t_ref[-1] + 1e-9
    t, x, y, psi = t[keep], x[keep], y[keep], psi[keep]
    ex = x - np.interp(t, t_ref, x_ref)
    ey = y - np.interp(t, t_ref, y_ref)
    e_psi = psi[-1] - np.interp(t[-1], t_ref, psi_ref)
    return float(np.max(np.hypot(ex, ey))), abs(math.degrees(e_psi))


def fmt_acc(pos_m, psi_deg, L):
    return f"{pos_m:.1e} m ({100 * pos_m / L:.1e} %L), psi {psi_deg:.1e} deg"


def table(headers, rows, align=None):
    cols = list(zip(*([headers] + rows)))
    widths = [max(len(str(c)) for c in col) for col in cols]
    align = align or ["<"] + [">"] * (len(headers) - 1)
    line = lambda r: " | ".join(f"{str(c):{a}{w}}" for c, a, w in zip(r, align, widths))
    print(line(headers))
    print("-+-".join("-" * w for w in widths))
    for r in rows:
        print(line(r))


def fnum(v, nd=3):
    return "-" if v is None else f"{v:.{nd}f}"


# ------------------------------------------------------------------------------------ ours

def run_ours(repeats: int):
    ship = load_ship(SHIP)
    dt0 = default_dt(ship)
    L = ship.L
    print(f"ours: ship '{ship.name}' ({ship.description})")
    print(f"      L = {L:.4f} m, approach speed {ship.approach_speed:.5f} m/s "
          f"(Fn {ship.approach_speed / math.sqrt(9.81 * L):.4f}), rudder rate "
          f"{math.degrees(ship.rudder.rate):.3f} deg/s, default dt = {dt0:g} s, RK4")
    simulate(ship, MANOEUVRES[0][1])  # warm-up (imports, trim)
    res = {}
    for label, man in MANOEUVRES:
        wall, r = median_time(lambda: simulate(ship, man), repeats)
        df = r.track.data
        T = float(df[C.T].iloc[-1])
        rps = dict(r.track.meta.extra)["rps"]
        # reference: dt/4, run a little past T so coarser runs (which may stop a step later) are covered
        ref = simulate(ship, man, dt=dt0 / 4, duration=T + 20 * dt0).track.data
        rv = tuple(ref[c].to_numpy() for c in (C.T, C.X, C.Y, C.PSI))
        wall_ref, _ = median_time(lambda: simulate(ship, man, dt=dt0 / 4), max(3, repeats // 2))
        rows = []
        for f in (1,) + DT_FACTORS:
            if f == 1:
                w, d = wall, df
            else:
                w, rr = median_time(lambda: simulate(ship, man, dt=f * dt0), repeats)
                d = rr.track.data
            e_pos, e_psi = errors(*(d[c].to_numpy() for c in (C.T, C.X, C.Y, C.PSI)), *rv)
            rows.append((f, f * dt0, len(d) - 1, float(d[C.T].iloc[-1]), w, e_pos, e_psi))
        res[label] = dict(T=T, wall=wall, track=r.track, rps=rps, rows=rows, wall_ref=wall_ref,
                          steps=len(df) - 1)
    return ship, dt0, res


# ------------------------------------------------------------------------------------ shipmmg

def shipmmg_case():
    """shipmmg's own KVLCC2 L7 parameters (tests/conftest.py, fixture ship_KVLCC2_L7_model)."""
    from shipmmg.mmg_3dof import Mmg3DofBasicParams, Mmg3DofManeuveringParams
    rho = 1.025                       # t/m^3 (masses in t)
    L_pp, B, d, nabla, x_G = 7.00, 1.27, 0.46, 3.27, 0.25
    D_p, H_R, A_R = 0.216, 0.345, 0.0539
    q = 0.5 * rho * L_pp ** 2 * d
    basic = Mmg3DofBasicParams(
        L_pp=L_pp, B=B, d=d, x_G=x_G, D_p=D_p, m=rho * nabla, I_zG=rho * nabla * (0.25 * L_pp) ** 2,
        A_R=A_R, η=D_p / H_R, m_x=q * 0.022, m_y=q * 0.223, J_z=q * L_pp ** 2 * 0.011, f_α=2.747,
        ϵ=1.09, t_R=0.387, x_R=-0.500 * L_pp, a_H=0.312, x_H=-0.464 * L_pp, γ_R_minus=0.395,
        γ_R_plus=0.640, l_R=-0.710, κ=0.50, t_P=0.220, w_P0=0.40, x_P=-0.690)
    # (the conftest fixture leaves x_R at the dataclass' required argument: -0.5 L_pp as in its
    # docstring example and in Yasukawa & Yoshimura 2015)
    man = Mmg3DofManeuveringParams(
        k_0=0.2931, k_1=-0.2753, k_2=-0.1385, R_0_dash=0.022, X_vv_dash=-0.040, X_vr_dash=0.002,
        X_rr_dash=0.011, X_vvvv_dash=0.771, Y_v_dash=-0.315, Y_r_dash=0.083, Y_vvv_dash=-1.607,
        Y_vvr_dash=0.379, Y_vrr_dash=-0.391, Y_rrr_dash=0.008, N_v_dash=-0.137, N_r_dash=-0.049,
        N_vvv_dash=-0.030, N_vvr_dash=-0.294, N_vrr_dash=0.055, N_rrr_dash=-0.013)
    return basic, man


class ShipMMG:
    def __init__(self, u0: float, rate: float):
        import shipmmg.mmg_3dof as M
        self.M = M
        self.orig = M.simulate_mmg_3dof
        self.basic, self.man = shipmmg_case()
        self.u0, self.rate = u0, rate
        self.nfev = 0

    def _grid(self, T, sps, refine=1):
        n = int(round(T * sps)) * refine
        return np.linspace(0.0, T, n + 1)

    def turning(self, T, rudder_deg, nps=SM_NPS, refine=1, rho=SM_RHO, **opts):
        t = self._grid(T, SM_SPS["turning"], refine)
        delta = np.minimum(self.rate * t, math.radians(rudder_deg))
        sol = self.orig(self.basic, self.man, t, delta, np.full(len(t), nps), u0=self.u0, ρ=rho,
                        method="RK45", **opts)
        self.nfev = sol.nfev
        u, v, r, x, y, psi, d, n = sol.sol(t)
        return dict(t=t, u=u, v=v, r=r, x=x, y=y, psi=psi, delta=d, n=n)

    def zigzag(self, T, rudder_deg, nps=SM_NPS, refine=1, **opts):
        t = self._grid(T, SM_SPS["zigzag"], refine)
        self.nfev = 0

        def patched(*a, **k):   # forward the solver options zigzag_test_mmg_3dof drops
            sol = self.orig(*a, **k, method="RK45", **opts)
            self.nfev += sol.nfev
            return sol

        self.M.simulate_mmg_3dof = patched
        try:
            d, u, v, r, x, y, psi = self.M.zigzag_test_mmg_3dof(
                self.basic, self.man, math.radians(rudder_deg), math.radians(rudder_deg), t,
                np.full(len(t), nps), δ_rad_rate=self.rate, u0=self.u0, ρ=SM_RHO)
        finally:
            self.M.simulate_mmg_3dof = self.orig
        return dict(t=t, u=np.asarray(u), v=np.asarray(v), r=np.asarray(r), x=np.asarray(x),
                    y=np.asarray(y), psi=np.asarray(psi), delta=np.asarray(d), n=np.full(len(t), nps))

    def run(self, man, T, **kw):
        if isinstance(man, TurningCircle):
            return self.turning(T, man.rudder_deg, **kw)
        return self.zigzag(T, man.rudder_deg, **kw)

    def trim_rps(self):
        """rps for X = 0 straight ahead at u0, with shipmmg's own force functions."""
        from scipy.optimize import brentq
        f = lambda n: sum(a[0] for a in self.M.get_sub_values_from_simulation_result(
            [self.u0], [0.0], [0.0], [0.0], [n], self.basic, self.man, ρ=SM_RHO)[:3])
        return brentq(f, 1.0, 100.0, xtol=1e-12)


def sm_frame(o) -> pd.DataFrame:
    return pd.DataFrame({C.T: o["t"], C.X: o["x"], C.Y: o["y"], C.PSI: o["psi"], C.U: o["u"],
                         C.V: o["v"], C.R: o["r"], C.DELTA: o["delta"], C.N_PROP: o["n"]})


def sm_err(o, ref, step=1):
    """Errors of o against ref (ref's grid `step` times finer and containing o's samples)."""
    return errors(o["t"], o["x"], o["y"], o["psi"], ref["t"][::step], ref["x"][::step],
                  ref["y"][::step], ref["psi"][::step])


# ------------------------------------------------------------------------------------ main

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="timed repeats per figure (median), >= 5")
    args = ap.parse_args(argv)
    repeats = max(5, args.repeats)
    print(f"Simulator benchmark: ours vs shipmmg, KVLCC2 L7, median of {repeats} repeats "
          f"(time.perf_counter), python {sys.version.split()[0]}\n")

    ship, dt0, ours = run_ours(repeats)
    L = ship.L

    try:
        import shipmmg
        sm_version = getattr(shipmmg, "__version__", None)
        if sm_version is None:
            from importlib.metadata import version
            sm_version = version("shipmmg")
        sm = ShipMMG(u0=ship.approach_speed, rate=ship.rudder.rate)
    except Exception as exc:  # ImportError or a changed API
        print(f"\nshipmmg is not usable here ({type(exc).__name__}: {exc}); install it with "
              "`pip install shipmmg` for the side-by-side run. Our figures only:\n")
        table(["manoeuvre", "duration s", "steps", "ours wall ms", "ours accuracy (vs dt/4)"],
              [[lab, f"{r['T']:.2f}", r["steps"], f"{1e3 * r['wall']:.1f}",
                fmt_acc(r["rows"][0][5], r["rows"][0][6], L)] for lab, r in ours.items()])
        return 0

    b = sm.basic
    print(f"shipmmg {sm_version}: KVLCC2 L7 case of its tests/conftest.py; L_pp {b.L_pp}, B {b.B}, "
          f"d {b.d}, x_G {b.x_G}, D_p {b.D_p}, A_R {b.A_R}, eta {b.η:.4f}, m {b.m:.4f} t, x_P' {b.x_P}")
    print(f"      solved in t/kN (rho = {SM_RHO} passed to the simulator), u0 = {sm.u0:.5f} m/s, "
          f"nps = {SM_NPS} rps, rudder rate {math.degrees(sm.rate):.3f} deg/s, RK45 rtol {SM_RTOL:g} "
          f"(atol default 1e-6)")
    print(f"      time grid: {SM_SPS['turning']} samples/s (turning), {SM_SPS['zigzag']} samples/s "
          "(zig-zags); wall time includes evaluating the dense output on the grid")
    print(f"      (shipmmg's fixture itself uses u0 = 2.29*0.512 = {2.29 * 0.512:.4f} m/s and "
          "an instantaneous 35 deg rudder for its turn)\n")

    sm_res = {}
    for label, man in MANOEUVRES:
        T = ours[label]["T"]
        w, o = median_time(lambda: sm.run(man, T, rtol=SM_RTOL), repeats)
        nfev = sm.nfev
        w9, o9 = median_time(lambda: sm.run(man, T, rtol=SM_RTOL, atol=SM_RTOL), max(5, repeats // 2))
        nfev9 = sm.nfev
        ref = sm.run(man, T, rtol=SM_REF_TOL, atol=SM_REF_TOL)
        nfev_ref = sm.nfev
        ref4 = sm.run(man, T, rtol=SM_REF_TOL, atol=SM_REF_TOL, refine=4)
        sm_res[label] = dict(T=T, wall=w, out=o, nfev=nfev, err=sm_err(o, ref), err4=sm_err(o, ref4, 4),
                             wall9=w9, nfev9=nfev9, err9=sm_err(o9, ref), err9_4=sm_err(o9, ref4, 4),
                             nfev_ref=nfev_ref)

    print("=" * 100)
    print(f"Wall time at our default dt = {dt0:g} s vs shipmmg RK45 rtol {SM_RTOL:g}; accuracy = error "
          "against a much more accurate run of the same model")
    print("  ours accuracy: vs our dt/4 run; shipmmg accuracy: vs shipmmg rtol = atol = 1e-12, same "
          "time grid (solver only)")
    print("=" * 100)
    rows = []
    for label, _ in MANOEUVRES:
        o, s = ours[label], sm_res[label]
        rows.append([label, f"{o['T']:.2f}", f"{1e3 * o['wall']:.1f}", f"{1e3 * s['wall']:.1f}",
                     f"{s['wall'] / o['wall']:.2f}x", fmt_acc(o["rows"][0][5], o["rows"][0][6], L),
                     fmt_acc(*s["err"], b.L_pp)])
    tot_o = sum(ours[lab]["wall"] for lab, _ in MANOEUVRES)
    tot_s = sum(sm_res[lab]["wall"] for lab, _ in MANOEUVRES)
    rows.append(["all three", "", f"{1e3 * tot_o:.1f}", f"{1e3 * tot_s:.1f}", f"{tot_s / tot_o:.2f}x", "", ""])
    table(["manoeuvre", "duration s", "ours wall ms", "shipmmg wall ms", "speed-up",
           "ours accuracy", "shipmmg accuracy"], rows)
    best = min(sm_res[lab]["wall"] / ours[lab]["wall"] for lab, _ in MANOEUVRES)
    print(f"\ntarget >= 10x faster at equal or better accuracy: speed-up at default dt "
          f"{best:.2f}x (worst manoeuvre) -> {'MET' if best >= 10 else 'NOT MET'}")
    print("at matched accuracy (coarsest of our tested dt whose max position error <= shipmmg's solver error):")
    for label, _ in MANOEUVRES:
        s = sm_res[label]
        ok = [r for r in ours[label]["rows"] if r[5] <= s["err"][0]]
        if ok:
            f, dt, n, t_end, w, e_pos, _ = max(ok, key=lambda r: r[0])
            print(f"  {label:22s} dt = {dt:g} s ({f}x default): {1e3 * w:.1f} ms, {e_pos:.1e} m vs shipmmg "
                  f"{1e3 * s['wall']:.1f} ms, {s['err'][0]:.1e} m -> {s['wall'] / w:.1f}x")
        else:
            print(f"  {label:22s} none of our tested dt reaches shipmmg's {s['err'][0]:.1e} m")

    print("\n--- ours: step-size trade-off (errors vs the dt/4 run) ---")
    for label, _ in MANOEUVRES:
        o = ours[label]
        rows = []
        for f, dt, n, t_end, w, e_pos, e_psi in o["rows"]:
            rows.append([f"{f}x default" if f != 1 else "default", f"{dt:g}", n, f"{t_end:.2f}",
                         f"{1e3 * w:.1f}", f"{e_pos:.2e}", f"{100 * e_pos / L:.2e}", f"{e_psi:.2e}",
                         f"{sm_res[label]['wall'] / w:.1f}x"])
        rows.append(["dt/4 (reference)", f"{dt0 / 4:g}", 4 * o["steps"], f"{o['T']:.2f}",
                     f"{1e3 * o['wall_ref']:.1f}", "0 (ref)", "", "", f"{sm_res[label]['wall'] / o['wall_ref']:.1f}x"])
        print(f"\n{label}:")
        table(["dt", "dt s", "steps", "end s", "wall ms", "max pos err m", "% L", "final psi err deg",
               "vs shipmmg"], rows)

    print("\n--- shipmmg detail (errors: 'solver' = vs rtol=atol=1e-12 on the same time grid; "
          "'total' = vs rtol=atol=1e-12 on a 4x finer grid) ---")
    rows = []
    for label, _ in MANOEUVRES:
        s = sm_res[label]
        for name, w, nf, e, e4 in (("rtol 1e-9", s["wall"], s["nfev"], s["err"], s["err4"]),
                                   ("rtol=atol=1e-9", s["wall9"], s["nfev9"], s["err9"], s["err9_4"])):
            rows.append([label, name, f"{1e3 * w:.1f}", nf, f"{1e6 * w / nf:.1f}", f"{e[0]:.2e}",
                         f"{e[1]:.2e}", f"{e4[0]:.2e}", f"{e4[1]:.2e}"])
        rows.append([label, "ref 1e-12 (nfev)", "", s["nfev_ref"], "", "", "", "", ""])
    table(["manoeuvre", "solver", "wall ms", "RHS evals", "us/eval", "solver pos m", "solver psi deg",
           "total pos m", "total psi deg"], rows)
    for label, _ in MANOEUVRES:
        o = ours[label]
        n_eval = 4 * o["steps"]
        print(f"ours {label}: {o['steps']} RK4 steps, ~{n_eval} model evaluations, "
              f"{1e6 * o['wall'] / n_eval:.1f} us per evaluation incl. loop and track assembly")

    # the fixture exactly as published (rho = 1025 forces on masses in t) -- for the record
    T = ours[MANOEUVRES[0][0]]["T"]
    t0 = time.perf_counter()
    v = sm.turning(T, 35, rho=1025.0, rtol=SM_RTOL)
    wv = time.perf_counter() - t0
    nfev_v = sm.nfev
    ok = sm.turning(T, 35, rtol=SM_RTOL)
    print(f"\nshipmmg fixture verbatim (forces with rho = 1025 kg/m^3 on masses in t): turn {T:.1f} s took "
          f"{1e3 * wv:.0f} ms ({nfev_v} RHS evals), psi_end {math.degrees(v['psi'][-1]):.1f} deg, "
          f"u_end {v['u'][-1]:.3f} m/s, vs {math.degrees(ok['psi'][-1]):.1f} deg, "
          f"{ok['u'][-1]:.3f} m/s with consistent units: the accelerations are 1000x too large (stiff).")

    # ------------------------------------------------------------ physical results side by side
    n_trim = sm.trim_rps()
    print("\n" + "=" * 100)
    print("Physical results (the two models differ: shipmmg uses w_P = w_P0 exp(-4 beta_P^2) with "
          f"x_P' = {b.x_P}, beta and U from v - x_G r, its own L7 geometry (d 0.46, rho 1025); ours "
          "docs/mmg_model.md: YY2015 C1/C2 wake correction, x_P' = -0.48, Froude-scaled geometry, rho 1000) "
          "-- not expected to agree exactly")
    print(f"ours at trimmed {ours[MANOEUVRES[0][0]]['rps']:.3f} rps; shipmmg at its case's {SM_NPS} "
          f"rps (the timed runs) and at {n_trim:.3f} rps (X = 0 straight ahead at u0 with its "
          f"own formulas, rtol {SM_RTOL:g})")
    print("=" * 100)
    sm_trim = {lab: sm.run(man, ours[lab]["T"], nps=n_trim, rtol=SM_RTOL) for lab, man in MANOEUVRES}
    rows = []
    for label, man in MANOEUVRES:
        mo = track_metrics(ours[label]["track"], L)
        ms = track_metrics(sm_frame(sm_res[label]["out"]), b.L_pp)
        mt = track_metrics(sm_frame(sm_trim[label]), b.L_pp)
        o_end = ours[label]["track"].data
        ends = [float(o_end[C.U].iloc[-1]), float(sm_res[label]["out"]["u"][-1]), float(sm_trim[label]["u"][-1])]
        psis = [math.degrees(float(o_end[C.PSI].iloc[-1])), math.degrees(sm_res[label]["out"]["psi"][-1]),
                math.degrees(sm_trim[label]["psi"][-1])]
        if isinstance(man, TurningCircle):
            for key, name in (("advance_L", "advance / L"), ("transfer_L", "transfer / L"),
                              ("tactical_diameter_L", "tactical diameter / L"),
                              ("time_to_90_s", "time to 90 deg s"), ("time_to_180_s", "time to 180 deg s")):
                rows.append([label, name, fnum(mo.get(key)), fnum(ms.get(key)), fnum(mt.get(key))])
        else:
            for k, name in ((0, "1st overshoot deg"), (1, "2nd overshoot deg"), (2, "3rd overshoot deg")):
                g = lambda m: m["overshoot_deg"][k] if len(m.get("overshoot_deg", [])) > k else None
                rows.append([label, name, fnum(g(mo), 2), fnum(g(ms), 2), fnum(g(mt), 2)])
            rows.append([label, "1st reversal s", fnum(mo["reversal_times_s"][0], 2),
                         fnum(ms["reversal_times_s"][0], 2), fnum(mt["reversal_times_s"][0], 2)])
        rows.append([label, "heading at end deg", *(f"{p:.1f}" for p in psis)])
        rows.append([label, "u at end m/s", *(f"{u:.3f}" for u in ends)])
    table(["manoeuvre", "figure", "ours", f"shipmmg {SM_NPS} rps", f"shipmmg {n_trim:.2f} rps"], rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
