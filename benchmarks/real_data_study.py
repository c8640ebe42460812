"""Real-data study: identification from noisy synthetic tracks and from the SIMMAN 2008 KVLCC2 tests.

    python benchmarks/real_data_study.py            # full study (a few minutes)
    python benchmarks/real_data_study.py --seeds 5  # quicker
    python benchmarks/real_data_study.py --part b   # real data only

(a) Synthetic.  MMG KVLCC2 full scale (engine.simulate, RK4 dt 0.5 s) zig-zags 10/10 and 20/20,
    both sides, pass through engine.noise (DGPS 1 m / 0.3 deg and RTK 0.02 m / 0.05 deg at 1 Hz),
    RTS-smoothed (engine.smoothing, order 3, ML noise), known forces from the propeller/rudder
    models, lar35 term set.  Each fit predicts the 35 deg starboard turning circle and the 10/10
    and 20/20 zig-zags; errors against the MMG truth, mean +- std over the seeds that did not diverge.
    A free fit diverges (errors in variables pull the added masses towards m), so the added masses
    need outside information.  Honest alternatives (engine/priors.py: Clarke et al. 1983 for sway
    and yaw, Soeding 1982 for surge, from L, B, T, C_b and displacement only): A fixed at the priors
    (+ variants in ridge, h and RTS order: task D), B Xudot from a fit of a noisy straight
    acceleration track first (thesis §7.7.1), Yvdot/Nrdot priors, C Tikhonov centred on the priors
    (the prior forces moved to the known side, the ridge pulls the deviation to zero), E the
    acceleration track merged into the zig-zag set.  R1 (all free) and R2 (added masses = MMG truth,
    not available for a real ship) are reference rows only.  The configuration is chosen by
    SELECTION_RULE on seeds 100-104 (never on the reported seeds 0-19).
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

from dataclasses import replace  # noqa: E402

from shipid.engine import columns as C  # noqa: E402
from shipid.engine.errors import InputError  # noqa: E402
from shipid.engine.io import SIMMAN_SCALE, load_hsva, load_marin  # noqa: E402
from shipid.engine.kinematics.smoothing import smoothed_regression_data  # noqa: E402
from shipid.engine.metrics import rudder_execute_time, track_metrics  # noqa: E402
from shipid.engine.noise import NoiseModel  # noqa: E402
from shipid.engine.regression import KN, KX, KY, FitSettings, fit, nondim_scales  # noqa: E402
from shipid.engine.regression.terms import TermSet, nondimensional_factor, parse_term, preset  # noqa: E402
from shipid.engine.ship import load_ship  # noqa: E402
from shipid.engine.ship.priors import added_mass_priors, mmg_primed_priors  # noqa: E402
from shipid.engine.sim import (  # noqa: E402
    Acceleration,
    TurningCircle,
    ZigZag,
    predict,  # noqa: E402
    simulate,
)
from shipid.engine.track import froude_scale_track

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
SELECT_SEEDS = range(100, 105)   # configuration selection (DGPS 1 Hz) ...
SELECTION_RULE = ("score per seed = max(|TD err| / 3 %, |10/10 OS1 err| / 1 deg, |20/20 OS1 err| / 1 deg), "
                  "10 for a diverged seed; choose the configuration with the lowest mean score on DGPS 1 Hz "
                  "seeds 100-104; report all on seeds 0-19 (never used for the choice)")


def _shift_prior(data, prior):
    """Tikhonov with a non-zero centre: move prior * regressor of the added-mass terms to the known
    side, so the fitted acceleration coefficient is the deviation d = x - x_prior and the ridge pulls
    it towards the prior (x = x_prior + d)."""
    d = data.copy()
    d.attrs.update(data.attrs)
    d[KX] = d[KX] + prior["Xudot"] * d[C.UDOT]
    d[KY] = d[KY] + prior["Yvdot"] * d[C.VDOT]
    d[KN] = d[KN] + prior["Nrdot"] * d[C.RDOT]
    return d


def _unshift(res, prior, ship):
    rho, L, dd, U = nondim_scales(ship)
    co = {n: v + prior.get(n, 0.0) for n, v in res.coefficients}
    pr = {n: co[n] * nondimensional_factor(parse_term(n), rho, L, dd, U) for n in co}
    return replace(res, coefficients=tuple(co.items()), nondimensional=tuple(pr.items()))


def _fit_config(cfg, noisy_zz, noisy_acc, ship, cache, prior, truth_am):
    """One fit of configuration cfg; returns a FitResult."""
    h, rts_kw = cfg.get("h", 1.0), cfg.get("rts", {})
    st = FitSettings(h=h, known="model", ridge=cfg.get("ridge", 1e-3))
    tracks = noisy_zz + ([noisy_acc] if cfg.get("merge_acc") else [])
    key = (h, tuple(sorted(rts_kw.items())), bool(cfg.get("merge_acc")))
    if key not in cache:
        cache[key] = smoothed_regression_data(tracks, ship, st, method="rts", **rts_kw)
    data = cache[key]
    mode = cfg["am"]
    if mode == "free":
        return fit(tracks, ship, TERMS, st, data=data)
    if mode == "truth":
        return fit(tracks, ship, TERMS, st, data=data, fixed=truth_am)
    if mode == "prior":
        return fit(tracks, ship, TERMS, st, data=data, fixed=prior)
    if mode == "prior_yn":        # Xudot free (merged acceleration track), Yvdot/Nrdot priors
        return fit(tracks, ship, TERMS, st, data=data, fixed={k: prior[k] for k in ("Yvdot", "Nrdot")})
    if mode == "sequential":      # Xudot (with Xuu, Xuuu) from the straight acceleration track first
        ka = ("acc", h, tuple(sorted(rts_kw.items())))
        if ka not in cache:
            da = smoothed_regression_data([noisy_acc], ship, st, method="rts", **rts_kw)
            ra = fit([noisy_acc], ship, ACC_TERMS, FitSettings(h=h, known="model"), data=da)
            cache[ka] = ra.coefficient_dict["Xudot"]
        fx = {"Xudot": cache[ka], "Yvdot": prior["Yvdot"], "Nrdot": prior["Nrdot"]}
        return fit(tracks, ship, TERMS, st, data=data, fixed=fx)
    if mode == "ridge_prior":
        return _unshift(fit(tracks, ship, TERMS, st, data=_shift_prior(data, prior)), prior, ship)
    raise ValueError(mode)


ACC_TERMS = TermSet.from_names(["Xudot", "Xuu", "Xuuu"], name="acceleration")

CONFIGS = [
    # reference rows (not honest: the first diverges, the second uses the answer)
    ("R1 all free", dict(am="free")),
    ("R2 added masses = MMG truth", dict(am="truth")),
    # honest alternatives
    ("A  added masses = priors", dict(am="prior")),
    ("A2 A, ridge 1e-2", dict(am="prior", ridge=1e-2)),
    ("A3 A, h 2 s", dict(am="prior", h=2.0)),
    ("A4 A, h 4 s", dict(am="prior", h=4.0)),
    ("A5 A, RTS order 2", dict(am="prior", rts={"order": 2})),
    ("B  Xudot from accel. fit, Y/N priors", dict(am="sequential")),
    ("C  ridge 1e-3 centred on priors", dict(am="ridge_prior")),
    ("C2 ridge 1e-2 centred on priors", dict(am="ridge_prior", ridge=1e-2)),
    ("E  + accel. track, Xudot free, Y/N priors", dict(am="prior_yn", merge_acc=True)),
    ("E2 + accel. track, all priors", dict(am="prior", merge_acc=True)),
]


def part_a(n_seeds: int):
    ship = load_ship("kvlcc2")
    sim = lambda m: simulate(ship, m, dt=0.5).track  # noqa: E731
    base = [sim(ZigZag(10, first="starboard")), sim(ZigZag(10, first="port")),
            sim(ZigZag(20, first="starboard")), sim(ZigZag(20, first="port"))]
    acc = sim(Acceleration())
    tc = track_metrics(sim(TurningCircle(35, "starboard")), ship.L)
    truth = [tc["advance_L"], tc["tactical_diameter_L"],
             track_metrics(sim(ZigZag(10)), ship.L)["overshoot_deg"][0],
             track_metrics(sim(ZigZag(20)), ship.L)["overshoot_deg"][0]]
    truth_am = {"Xudot": -ship.mass.m_x, "Yvdot": -ship.mass.m_y, "Nrdot": -ship.mass.J_z}
    prior = added_mass_priors(ship)
    q = ship.half_rho_L2_d
    print("\n(a) Synthetic MMG KVLCC2 (full scale, 15.5 kn): fit lar35 on merged zig-zags 10/10 + 20/20 both "
          "sides, RTS, predict 35 deg turn and 10/10, 20/20")
    print(f"    truth: advance {truth[0]:.3f} L, tactical diameter {truth[1]:.3f} L, "
          f"10/10 1st overshoot {truth[2]:.2f} deg, 20/20 1st overshoot {truth[3]:.2f} deg")
    pm = mmg_primed_priors(ship)
    print("    added-mass priors (engine/priors.py; Clarke et al. 1983 sway/yaw, Soeding 1982 surge) vs MMG: "
          + ", ".join(f"{k}' {pm[k]:.4f} vs {v:.4f} ({100 * (pm[k] / v - 1):+.0f} %)" for k, v in
                      (("m_x", ship.mass.m_x / q), ("m_y", ship.mass.m_y / q), ("J_z", ship.mass.J_z / q / ship.L ** 2))))
    print("    straight acceleration track (B, E): from 0.5 U0 at trim rps, 30 L/U0 long, same noise model")

    def errors(fig):
        e = [None] * 4
        for i in range(2):
            if fig[i] is not None:
                e[i] = 100.0 * (fig[i] - truth[i]) / truth[i]
        for i in (2, 3):
            if fig[i] is not None:
                e[i] = fig[i] - truth[i]
        return e

    def run(label, rate, seeds, configs):
        out = {n: [] for n, _ in configs}
        xud = {n: [] for n, _ in configs}
        for seed in seeds:
            nm = lambda k: NoiseModel.preset(label, rate_hz=rate, seed=1000 * seed + k)  # noqa: E731
            noisy = [nm(k).apply(tr) for k, tr in enumerate(base)]
            noisy_acc = nm(7).apply(acc)
            cache = {}
            for name, cfg in configs:
                try:
                    res = _fit_config(cfg, noisy, noisy_acc, ship, cache, prior, truth_am)
                    e = errors(_predict_figures(res, ship))
                    xud[name].append(-res.coefficient_dict["Xudot"] / q)
                except InputError:
                    e = [None] * 4
                out[name].append(e)
        return out, xud

    def score(rows):
        sc = []
        for e in rows:
            if any(v is None for v in e):
                sc.append(10.0)
            else:
                sc.append(max(abs(e[1]) / 3.0, abs(e[2]), abs(e[3])))
        return float(np.mean(sc))

    header = (f"    {'configuration':42s} {'advance err %':>15s} {'tact. diam. err %':>17s} "
              f"{'10/10 OS1 err deg':>18s} {'20/20 OS1 err deg':>18s} {'div.':>5s} {'m_x fitted':>11s}")

    def row(name, rows, xud, extra=""):
        ok = [e for e in rows if not any(v is None for v in e)]
        cols = list(zip(*ok)) if ok else [[]] * 4
        fails = len(rows) - len(ok)
        mx = f"{np.mean(xud):.4f}" if xud else "n/a"
        return (f"    {name:42s} {_pm(cols[0]):>15s} {_pm(cols[1]):>17s} {_pm(cols[2]):>18s} "
                f"{_pm(cols[3]):>18s} {fails:5d} {mx:>11s}{extra}")

    print(f"\n    selection rule (fixed before the test seeds were run): {SELECTION_RULE}")
    honest = [c for c in CONFIGS if not c[0].startswith("R")]
    sel, _ = run("dgps", 1.0, SELECT_SEEDS, honest)
    scores = {n: score(r) for n, r in sel.items()}
    chosen = min(scores, key=scores.get)
    print("    selection scores (DGPS 1 Hz, seeds 100-104): "
          + ", ".join(f"{n.split()[0]} {s:.2f}" for n, s in scores.items()) + f"  ->  chosen: {chosen}")
    seeds = range(n_seeds)
    for label, rate in (("dgps", 1.0), ("rtk", 1.0)):
        t0 = time.time()
        res, xud = run(label, rate, seeds, CONFIGS)
        print(f"\n    {label.upper()} {rate:g} Hz, seeds 0-{n_seeds - 1}: mean ± std over non-diverged seeds "
              f"(div. = seeds with a diverged prediction); m_x fitted = -Xudot' used (MMG 0.022)  "
              f"[{time.time() - t0:.0f} s]")
        print(header)
        for name, _ in CONFIGS:
            print(row(name, res[name], xud[name], "   <- chosen" if name == chosen else ""))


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
    prior = added_mass_priors(ship)
    lar = TERMS
    bias = TermSet.from_names(list(lar.names) + ["Yuu", "Nuu"], name="lar35+bias")
    print("    added masses: 'priors' = engine/priors.py from L, B, T, C_b, displacement of kvlcc2_simman "
          "(honest); 'MMG' = the MMG table values (reference only: not known for a real ship)")
    variants = [("lar35, all free", lar, None, settings),
                ("lar35, added masses = priors", lar, prior, settings),
                ("lar35, priors, ridge 1e-3", lar, prior, FitSettings(h=h, known="model", ridge=1e-3)),
                ("lar35 + Yuu, Nuu, priors", bias, prior, settings),
                ("lar35 + Yuu, Nuu, priors, ridge 1e-3", bias, prior, FitSettings(h=h, known="model", ridge=1e-3)),
                ("[ref] lar35, added masses = MMG", lar, added, settings),
                ("[ref] lar35 + Yuu, Nuu, MMG", bias, added, settings)]
    cache = {}
    choice = []
    for set_name, keys in HSVA_SETS.items():
        tracks = [hsva[k] for k in keys]
        cache[set_name] = (tracks, smoothed_regression_data(tracks, ship, settings, method="rts"))
    for set_name, (tracks, data) in cache.items():
        print(f"\n    HSVA fit set {set_name}; RTS on 20 Hz, h = {h:.4f} s, known forces from the models")
        print(f"    {'terms':38s} {'HSVA self-prediction OS1/OS2 err (deg)':>44s} | "
              f"{'MARIN prediction OS1/OS2 err (deg)':>46s}")
        print(f"    {'':38s} " + " ".join(f"{k[2:]:>10s}" for k in HSVA_SELF) + "   | "
              + " ".join(f"{k:>11s}" for k in MARIN))
        for vname, ts, fx, st in variants:
            res = fit(tracks, ship, ts, st, data=data, fixed=fx)
            cells = []
            self_err = []
            for k, (a, sw, first) in HSVA_SELF.items():
                os_, why = _zz(res, ship, a, sw, first, 1.179, 10.23)
                me = hsva_meas[k]
                self_err.append(float("inf") if os_ is None else abs(os_[0] - me[0]))
                cells.append("  diverged" if os_ is None else f"{os_[0] - me[0]:+5.1f}/{os_[1] - me[1]:+4.1f}")
            cells.append("  |")
            for k, v in marin.items():
                os_, why = _zz(res, ship, v["rudder"], v["switch"], v["first"], v["u0"], v["n0"])
                me = v["measured"]
                cells.append("   diverged" if os_ is None else f"{os_[0] - me[0]:+6.1f}/{os_[1] - me[1]:+4.1f}")
            print(f"    {vname:38s} " + " ".join(cells))
            if set_name.startswith("S2") and not vname.startswith("[ref]"):
                marin_os1 = [c.strip().split("/")[0] for c in cells[5:]]
                choice.append((float(np.mean(self_err)), vname, marin_os1))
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
    best = min(choice)
    print("\n    selection rule (part b): a priori fit set S2; among the honest term/added-mass variants the lowest "
          "mean |OS1 error| of the HSVA self-prediction (MARIN never used): "
          + ", ".join(f"{v} {e:.2f}" for e, v, _ in choice))
    print(f"    -> chosen: {best[1]}; its MARIN OS1 errors " + ", ".join(f"{k} {e}" for k, e in zip(MARIN, best[2]))
          + " deg (target within 2 deg)")
    print("\n    measured: HSVA " + ", ".join(f"{k[2:]} {v[0]:.2f}/{v[1]:.2f}" for k, v in hsva_meas.items())
          + "; MARIN " + ", ".join(f"{k} {v['measured'][0]:.2f}/{v['measured'][1]:.2f}" for k, v in marin.items()))
    print("    reference 35 deg turn (docs/manoeuvres.md#reference-results, SIMMAN 2008 free-running): "
          "advance 3.02-3.10 L, tactical "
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
