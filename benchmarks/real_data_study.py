"""Real-data study: identification from noisy synthetic tracks and from the SIMMAN 2008 KVLCC2 tests.

    python benchmarks/real_data_study.py            # full study (a few minutes)
    python benchmarks/real_data_study.py --seeds 5  # quicker
    python benchmarks/real_data_study.py --part b   # real data only

(a) Synthetic.  MMG KVLCC2 full scale (engine.simulate, RK4 dt 0.5 s) zig-zags 10/10 and 20/20,
    both sides (4 tracks: the standard IMO pair, both sides so the MMG's port/starboard asymmetry
    is seen), pass through engine.noise (RTK 0.02 m / 0.05 deg, DGPS 1 m / 0.3 deg, 1 Hz and
    10 Hz, 20 seeds), RTS-smoothed (engine.smoothing, order 3, ML noise), h = 1 s, known forces
    from the propeller/rudder models, lar35 term set.  Each fit predicts the 35 deg starboard
    turning circle and the 10/10 and 20/20 zig-zags (starboard first) at the approach speed and
    trim rps; errors against the MMG truth, mean +- std over the seeds that did not diverge.
    Variants: V1 all 35 coefficients free; V2 the added masses Xudot, Yvdot, Nrdot fixed at the
    MMG values (noise in the accelerations is on both sides of the equation and pulls them
    towards m: errors in variables; constant-rps zig-zags cannot pin them); V3 = V2 + ridge 1e-3
    (one global value, chosen on DGPS 1 Hz seeds 0-1: it damps the poorly determined cubic
    terms that otherwise blow up in the turning-circle extrapolation).  Noise-free fits (Richardson
    on the clean tracks) show the error of the method itself; a set that adds the 35/35 zig-zags
    shows what larger drift angles do for the turning circle.  A smaller table compares smoothers
    on DGPS 1 Hz.
(b) Real data.  Fit on HSVA zig-zags (model scale, ship kvlcc2_simman, h = 1/sqrt(45.714) s =
    1 s full scale, RTS on the 20 Hz data), predict the four MARIN zig-zags, which are never
    fitted, and the +-35 deg turning circles at the MARIN approach.  HSVA sets: S2 (a priori
    choice: every standard zig-zag with switch >= 5 deg, rudder 10-35 deg, so the fit sees the
    largest yaw rates and drift angles available; the 1-deg-switch runs are low-excitation and
    dominated by asymmetry), S1 (the four runs closest to the targets), S3 (all 13).  Term-set
    choice is judged by the HSVA self-prediction (re-simulating the fitted 10/10 and 20/10 runs),
    never by MARIN.  MARIN numbers are model-test values Froude-scaled to full scale without
    scale-effect corrections, so the prediction is made at model scale with each MARIN file's
    approach speed and rps Froude-scaled down (speed / sqrt(lambda), rps x sqrt(lambda)); angles
    are scale-free and lengths in L compare directly.  This is exactly equivalent to Froude-scaling
    the fitted coefficients (same primed values) to kvlcc2_simman_full.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from engine import columns as C  # noqa: E402
from engine.errors import InputError  # noqa: E402
from engine.identify import FitSettings, fit, regression_data  # noqa: E402
from engine.loaders import SIMMAN_SCALE, froude_scale_track, load_hsva, load_marin  # noqa: E402
from engine.metrics import rudder_execute_time, track_metrics  # noqa: E402
from engine.model import predict  # noqa: E402
from engine.noise import NoiseModel  # noqa: E402
from engine.ship import load_ship  # noqa: E402
from engine.simulate import TurningCircle, ZigZag, simulate  # noqa: E402
from engine.smoothing import smoothed_regression_data  # noqa: E402
from engine.terms import TermSet, preset  # noqa: E402

DATA = ROOT / ".." / "shared" / "data" / "kvlcc2_simman2008"
TERMS = preset("lar35")


def _pm(a, fmt="{:+.2f}"):
    a = np.asarray([v for v in a if v is not None and np.isfinite(v)], float)
    if a.size == 0:
        return "   n/a   "
    return (fmt + " ± " + fmt.replace("+", "")).format(a.mean(), a.std())


def _predict_figures(res, ship, speed=None, rps=None):
    """(advance_L, TD_L, zz10 first OS, zz20 first OS) of a fit; None where it diverged."""
    out = []
    kw = {"dt": 0.5 / math.sqrt(ship.scale)}
    if speed is not None:
        kw.update(speed=speed, rps=rps)
    r = predict(res, ship, TurningCircle(35, "starboard"), **kw)
    if r.diverged:
        out += [None, None]
    else:
        m = track_metrics(r.track, ship.L)
        out += [m.get("advance_L"), m.get("tactical_diameter_L")]
    for a in (10, 20):
        r = predict(res, ship, ZigZag(a, first="starboard"), **kw)
        if r.diverged:
            out.append(None)
            continue
        try:
            out.append(track_metrics(r.track, ship.L)["overshoot_deg"][0])
        except (InputError, IndexError):
            out.append(None)
    return out


# ------------------------------------------------------------------------------------------------
# (a) synthetic
# ------------------------------------------------------------------------------------------------
def part_a(n_seeds: int):
    ship = load_ship("kvlcc2")
    sim = lambda m: simulate(ship, m, dt=0.5).track  # noqa: E731
    base = [sim(ZigZag(10, first="starboard")), sim(ZigZag(10, first="port")),
            sim(ZigZag(20, first="starboard")), sim(ZigZag(20, first="port"))]
    big = [sim(ZigZag(35, first="starboard")), sim(ZigZag(35, first="port"))]
    tc = track_metrics(sim(TurningCircle(35, "starboard")), ship.L)
    truth = [tc["advance_L"], tc["tactical_diameter_L"],
             track_metrics(sim(ZigZag(10)), ship.L)["overshoot_deg"][0],
             track_metrics(sim(ZigZag(20)), ship.L)["overshoot_deg"][0]]
    print("\n(a) Synthetic MMG KVLCC2 (full scale, 15.5 kn): fit lar35 on merged zig-zags, predict")
    print(f"    truth: advance {truth[0]:.3f} L, tactical diameter {truth[1]:.3f} L, "
          f"10/10 1st overshoot {truth[2]:.2f} deg, 20/20 1st overshoot {truth[3]:.2f} deg")
    added = {"Xudot": -ship.mass.m_x, "Yvdot": -ship.mass.m_y, "Nrdot": -ship.mass.J_z}
    variants = [("V1 lar35, all free", FitSettings(h=1.0, known="model"), None),
                ("V2 added masses fixed (MMG)", FitSettings(h=1.0, known="model"), added),
                ("V3 V2 + ridge 1e-3", FitSettings(h=1.0, known="model", ridge=1e-3), added)]

    def errors(fig):
        e = [None] * 4
        for i in range(2):
            if fig[i] is not None:
                e[i] = 100.0 * (fig[i] - truth[i]) / truth[i]
        for i in (2, 3):
            if fig[i] is not None:
                e[i] = fig[i] - truth[i]
        return e

    def row(label, rows, fails, el=None):
        cols = list(zip(*rows))
        return (f"    {label:36s} {_pm(cols[0]):>15s} {_pm(cols[1]):>17s} {_pm(cols[2]):>18s} {_pm(cols[3]):>18s} "
                f"{fails:8d}" + (f" {el:6.1f}" if el is not None else ""))

    header = (f"    {'':36s} {'advance err %':>15s} {'tact. diam. err %':>17s} "
              f"{'10/10 OS1 err deg':>18s} {'20/20 OS1 err deg':>18s} {'failed':>8s}")
    print("\n    noise-free tracks (Richardson, no filter), one fit each")
    print(header)
    for set_name, tracks in (("10/10+20/20 both sides", base), ("+ 35/35 both sides", base + big)):
        for vname, st, fx in variants:
            e = errors(_predict_figures(fit(tracks, ship, TERMS, st, fixed=fx), ship))
            print(row(f"{set_name}, {vname[:2]}", [e], int(any(v is None for v in e))))
    results = {v[0]: {} for v in variants}
    timing = {}
    for label, rate in (("rtk", 1.0), ("rtk", 10.0), ("dgps", 1.0), ("dgps", 10.0)):
        t0 = time.time()
        for vname, _, _ in variants:
            results[vname][(label, rate)] = ([], 0)
        for seed in range(n_seeds):
            noisy = [NoiseModel.preset(label, rate_hz=rate, seed=1000 * seed + k).apply(tr)
                     for k, tr in enumerate(base)]
            data = smoothed_regression_data(noisy, ship, variants[0][1], method="rts")
            for vname, st, fx in variants:
                try:
                    e = errors(_predict_figures(fit(noisy, ship, TERMS, st, data=data, fixed=fx), ship))
                except InputError:
                    e = [None] * 4
                rows, fails = results[vname][(label, rate)]
                rows.append(e)
                results[vname][(label, rate)] = (rows, fails + int(any(v is None for v in e)))
        timing[(label, rate)] = (time.time() - t0) / n_seeds
    for vname, _, _ in variants:
        print(f"\n    {vname}: fit set 10/10+20/20 both sides, RTS smoothing, {n_seeds} seeds "
              "(failed = seeds with a diverged prediction; stats over the others)")
        print(header + f" {'s/seed':>6s}")
        for (label, rate), (rows, fails) in results[vname].items():
            print(row(f"{label.upper()} {rate:g} Hz", rows, fails, timing[(label, rate)]))
    # smoother comparison, DGPS 1 Hz, V3 settings
    n_cmp = max(3, min(n_seeds, 5))
    _, st3, fx3 = variants[2]
    print(f"\n    smoother comparison: DGPS 1 Hz, V3 settings, {n_cmp} seeds (errors as above)")
    print(header)
    for method, kw in (("none", {}), ("ma", {"filter": "ma:5"}), ("savgol", {"filter": "savgol:21,3"}),
                       ("rts", {})):
        rows, fails = [], 0
        for seed in range(n_cmp):
            noisy = [NoiseModel.preset("dgps", rate_hz=1.0, seed=1000 * seed + k).apply(tr)
                     for k, tr in enumerate(base)]
            try:
                data = smoothed_regression_data(noisy, ship, st3, method=method, **kw)
                e = errors(_predict_figures(fit(noisy, ship, TERMS, st3, data=data, fixed=fx3), ship))
            except InputError:
                e = [None] * 4
            fails += any(v is None for v in e)
            rows.append(e)
        name = method + (":" + kw["filter"].split(":")[1] if kw else "")
        print(row(name, rows, fails))


# ------------------------------------------------------------------------------------------------
# (b) real data
# ------------------------------------------------------------------------------------------------
HSVA_SETS = {
    "S2 all with switch >= 5 deg (10 runs)": ["Z_10_05", "Z_15_05", "Z_20_05", "Z_25_05", "Z_30_05", "Z_35_05",
                                              "Z_10_10_P", "Z_10_10_S", "Z_20_10_P", "Z_20_10_S"],
    "S1 10/10 P,S + 20/10 P,S": ["Z_10_10_P", "Z_10_10_S", "Z_20_10_P", "Z_20_10_S"],
    "S3 all 13 runs": ["Z_05_01", "Z_10_01", "Z_15_01", "Z_10_05", "Z_15_05", "Z_20_05", "Z_25_05", "Z_30_05",
                       "Z_35_05", "Z_10_10_P", "Z_10_10_S", "Z_20_10_P", "Z_20_10_S"],
}
MARIN = ["zz_-10", "zz_10", "zz_-20", "zz_20"]
# HSVA runs re-simulated from their own approach (self-prediction, the selection criterion)
HSVA_SELF = {"Z_10_10_P": (10, 10, "port"), "Z_10_10_S": (10, 10, "starboard"),
             "Z_20_10_P": (20, 10, "port"), "Z_20_10_S": (20, 10, "starboard")}


def _approach(track):
    """Mean u over the approach before the first rudder execute (the first 5 s if the track starts
    at the execute) and the mean rps."""
    d = track.data
    te = rudder_execute_time(d)
    sel = d[C.T] <= max(te, d[C.T].iloc[0] + 5.0)
    return float(d.loc[sel, C.U].mean()), float(d[C.N_PROP].mean())


def _zz(res, ship, rudder, switch, first, u0, n0):
    r = predict(res, ship, ZigZag(rudder, switch, first=first), speed=u0, rps=n0, dt=0.5 / math.sqrt(SIMMAN_SCALE))
    if r.diverged:
        return None, r.reason
    try:
        os_ = track_metrics(r.track, ship.L)["overshoot_deg"]
    except InputError as e:
        return None, str(e)
    return (os_ + [float("nan")] * 2)[:2], ""


def part_b():
    if not DATA.is_dir():
        print("\n(b) skipped: data folder ../shared/data/kvlcc2_simman2008 not present")
        return
    ship = load_ship("kvlcc2_simman")
    L = ship.L
    hsva = {p.stem.split("KVLCC2_")[1]: load_hsva(p) for p in sorted(DATA.glob("HSVA_*.dat"))}
    hsva_meas = {k: track_metrics(hsva[k], L)["overshoot_deg"][:2] for k in HSVA_SELF}
    marin = {}
    for key in MARIN:
        full = load_marin(DATA / f"MARIN_FREE_KVLCC2_{key}_m.dat")
        model = froude_scale_track(full, SIMMAN_SCALE, ship="kvlcc2_simman")
        m = track_metrics(full, load_ship("kvlcc2_simman_full").L)
        u0, n0 = _approach(model)
        marin[key] = dict(measured=m["overshoot_deg"][:2], first=m["first_direction"],
                          rudder=m["rudder_deg"], switch=m["switch_deg"], u0=u0, n0=n0)
    u_app = float(np.mean([v["u0"] for v in marin.values()]))
    n_app = float(np.mean([v["n0"] for v in marin.values()]))
    print("\n(b) Real data: fit on HSVA (model scale, kvlcc2_simman), predict MARIN (never fitted)")
    print(f"    MARIN approach Froude-scaled to the model: u0 = {u_app:.4f} m/s, n = {n_app:.3f} rps "
          f"(HSVA 1.179 m/s, 10.23 rps); each prediction uses its file's own u0 and n")
    for k, v in marin.items():
        print(f"      MARIN {k:7s} first to {v['first']:9s} measured OS1/OS2 {v['measured'][0]:5.2f} / "
              f"{v['measured'][1]:5.2f} deg  (u0 {v['u0']:.4f} m/s, n {v['n0']:.3f} rps)")
    h = 1.0 / math.sqrt(SIMMAN_SCALE)
    settings = FitSettings(h=h, known="model")
    added = {"Xudot": -ship.mass.m_x, "Yvdot": -ship.mass.m_y, "Nrdot": -ship.mass.J_z}
    lar = TERMS
    variants = [("lar35, all free", lar, None),
                ("lar35, added masses fixed (MMG)", lar, added),
                ("lar35 + Yuu, Nuu, added masses fixed", TermSet.from_names(list(lar.names) + ["Yuu", "Nuu"],
                                                                             name="lar35+bias"), added)]
    cache = {}
    for set_name, keys in HSVA_SETS.items():
        tracks = [hsva[k] for k in keys]
        cache[set_name] = (tracks, smoothed_regression_data(tracks, ship, settings, method="rts"))
    for set_name, (tracks, data) in cache.items():
        print(f"\n    HSVA fit set {set_name}; RTS on 20 Hz, h = {h:.4f} s, known forces from the models")
        print(f"    {'terms':38s} {'HSVA self-prediction OS1/OS2 err (deg)':>44s} | "
              f"{'MARIN prediction OS1/OS2 err (deg)':>46s}")
        print(f"    {'':38s} " + " ".join(f"{k[2:]:>10s}" for k in HSVA_SELF) + "   | "
              + " ".join(f"{k:>11s}" for k in MARIN))
        for vname, ts, fx in variants:
            res = fit(tracks, ship, ts, settings, data=data, fixed=fx)
            cells = []
            for k, (a, sw, first) in HSVA_SELF.items():
                os_, why = _zz(res, ship, a, sw, first, 1.179, 10.23)
                me = hsva_meas[k]
                cells.append("  diverged" if os_ is None else f"{os_[0] - me[0]:+5.1f}/{os_[1] - me[1]:+4.1f}")
            cells.append("  |")
            for k, v in marin.items():
                os_, why = _zz(res, ship, v["rudder"], v["switch"], v["first"], v["u0"], v["n0"])
                me = v["measured"]
                cells.append("   diverged" if os_ is None else f"{os_[0] - me[0]:+6.1f}/{os_[1] - me[1]:+4.1f}")
            print(f"    {vname:38s} " + " ".join(cells))
            line = []
            for side in ("starboard", "port"):
                r = predict(res, ship, TurningCircle(35, side), speed=u_app, rps=n_app,
                            dt=0.5 / math.sqrt(SIMMAN_SCALE))
                if r.diverged:
                    line.append(f"{side}: diverged at t = {r.t_stop:.1f} s")
                    continue
                m = track_metrics(r.track, L)
                f = lambda k: f"{m[k]:.2f}" if m.get(k) is not None else "n/a"  # noqa: E731
                line.append(f"{side[:4]}: A {f('advance_L')}, Tr {f('transfer_L')}, TD {f('tactical_diameter_L')}")
            r2 = "/".join(f"{e.r2:.3f}" if e.r2 is not None else "n/a" for e in res.equations)
            print(f"    {'':38s} 35 deg turn (L): " + "; ".join(line) + f"   R^2 X/Y/N {r2}")
    print("\n    measured: HSVA " + ", ".join(f"{k[2:]} {v[0]:.2f}/{v[1]:.2f}" for k, v in hsva_meas.items())
          + "; MARIN " + ", ".join(f"{k} {v['measured'][0]:.2f}/{v['measured'][1]:.2f}" for k, v in marin.items()))
    print("    reference 35 deg turn (DESIGN §4, SIMMAN 2008 free-running): advance 3.02-3.10 L, tactical "
          "diameter 3.07-3.33 L")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--part", choices=("a", "b", "ab"), default="ab")
    args = ap.parse_args(argv)
    t0 = time.time()
    if "a" in args.part:
        part_a(args.seeds)
    if "b" in args.part:
        part_b()
    print(f"\ntotal {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
