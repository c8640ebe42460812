"""Measured tracks with default options only (docs/identification.md#measured-tracks).

    python benchmarks/measured_defaults_study.py              # all parts (~10 minutes)
    python benchmarks/measured_defaults_study.py --part dgps --seeds 20
    python benchmarks/measured_defaults_study.py --part simman

(dgps)   Synthetic.  MMG KVLCC2 full scale (RK4 dt 0.5 s): 10/10 and 20/20 zig-zags of both sides plus
         one large-rudder manoeuvre -- the 35 deg starboard turn (variant 'turn') or a 35/5 zig-zag to
         starboard (variant 'zz35_5', a large-rudder trial that is not the predicted one) -- through
         the DGPS noise model (1 m, 0.3 deg, 1 Hz; engine/noise.py), fitted with `shipid.fit(tracks,
         ship)` and nothing else; predicted: the 35 deg starboard turn at the ship file's condition.
         Reported per seed: tactical diameter error against the MMG truth, divergence, the chosen
         added-mass weight w and ridge k.  Targets (issue): 0 divergences, |TD error| <= 3 % on >= 18
         of 20 seeds with a large-rudder manoeuvre in the fit.
(simman) Real.  The SIMMAN 2008 KVLCC2 model tests (../shared/data): every file fitted alone with
         defaults (its own manoeuvre predicted at its measured condition, and the 35 deg turn at
         that condition: must not diverge); the 13 HSVA zig-zags fitted together and validated
         (`shipid validate`) on the 4 MARIN zig-zags, which are never fitted.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import shipid  # noqa: E402
from shipid.engine.condition import predict_like  # noqa: E402
from shipid.engine.metrics import track_metrics  # noqa: E402
from shipid.engine.noise import NoiseModel  # noqa: E402
from shipid.engine.validate import validate  # noqa: E402

DATA = ROOT.parent / "shared" / "data" / "kvlcc2_simman2008"


def part_dgps(seeds: int, variants):
    ship = shipid.load_ship("kvlcc2")
    sim = lambda m: shipid.simulate(ship, m, dt=0.5).track  # noqa: E731
    zz = [sim(shipid.ZigZag(10, first="starboard")), sim(shipid.ZigZag(10, first="port")),
          sim(shipid.ZigZag(20, first="starboard")), sim(shipid.ZigZag(20, first="port"))]
    big = {"turn": sim(shipid.TurningCircle(35, "starboard")), "zz35_5": sim(shipid.ZigZag(35, 5, first="starboard"))}
    truth = track_metrics(sim(shipid.TurningCircle(35)), ship.L)["tactical_diameter_L"]
    print(f"\n(dgps) MMG KVLCC2, DGPS noise 1 m / 0.3 deg / 1 Hz, default fit options; truth TD {truth:.4f} L")
    for var in variants:
        errs, div, t_fit = [], 0, []
        print(f"\n  variant '{var}': 10/10 + 20/20 both sides + {var}")
        print("  seed |   TD err % | w (added mass) | k (ridge) | fit s")
        for seed in range(seeds):
            noisy = [NoiseModel.preset("dgps", rate_hz=1.0, seed=1000 * seed + k).apply(tr)
                     for k, tr in enumerate(zz + [big[var]])]
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = shipid.fit(noisy, ship)
            t_fit.append(time.perf_counter() - t0)
            prov = dict(res.provenance)
            p = shipid.predict(res, shipid.TurningCircle(35), dt=0.5)
            if p.diverged:
                div += 1
                w, k = prov["added_mass_weight"], prov["ridge_used"]
                print(f"  {seed:4d} |   diverged | {w!s:>14} | {k:>9g} | {t_fit[-1]:5.1f}")
                continue
            e = 100 * (track_metrics(p.track, ship.L)["tactical_diameter_L"] / truth - 1)
            errs.append(e)
            print(f"  {seed:4d} | {e:+10.2f} | {prov['added_mass_weight']!s:>14} | {prov['ridge_used']:>9g} | {t_fit[-1]:5.1f}")
        e = np.array(errs)
        print(f"  -> divergences {div} of {seeds} (target 0); TD error mean {e.mean():+.2f} %, std {e.std():.2f} %, "
              f"range {e.min():+.2f} .. {e.max():+.2f} %; within 3 %: {(abs(e) <= 3).sum()} of {seeds} (target >= "
              f"{math.ceil(0.9 * seeds)}); fit wall time median {np.median(t_fit):.1f} s")


def part_simman():
    if not DATA.is_dir():
        print(f"\n(simman) skipped: {DATA} not present")
        return
    print("\n(simman) SIMMAN 2008 KVLCC2: every file fitted alone with defaults")
    print("  file                           | own manoeuvre at its condition | 35 deg turn at its condition | w | k")
    n_div = 0
    for f in sorted(DATA.glob("*.dat")):
        tr = shipid.read_track(f)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = shipid.fit([tr])
        ship = shipid.load_ship(res.ship)
        like, cond = predict_like(res, tr, ship)
        turn = shipid.predict(res, shipid.TurningCircle(35), speed=cond.speed, rps=cond.rps, rudder_rate=cond.rudder_rate)
        td = "diverged" if turn.diverged else f"TD {track_metrics(turn.track, ship.L)['tactical_diameter_L']:.2f} L"
        n_div += like.diverged + turn.diverged
        prov = dict(res.provenance)
        print(f"  {tr.name:30s} | {'diverged' if like.diverged else 'ok':30s} | {td:28s} | {prov['added_mass_weight']} | "
              f"{prov['ridge_used']:g}")
    print(f"  -> {n_div} divergences (target 0)")
    hsva = shipid.read_tracks(*sorted(DATA.glob("HSVA*.dat")))
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = shipid.fit(hsva)
    print(f"\n  13 HSVA zig-zags fitted together with defaults in {time.perf_counter() - t0:.1f} s:")
    prov = dict(res.provenance)
    print(f"    added masses: {prov['added_mass_used'][:150]} ...")
    print(f"    ridge: {prov['ridge_used']:g}")
    ship = shipid.load_ship(res.ship)
    marin = shipid.read_tracks(*sorted(DATA.glob("MARIN*.dat")))
    val = validate(res, marin, ship, name="13 HSVA zig-zags, defaults")
    print("\n" + val.table())
    rows = []
    for tv in val.tracks:
        p = tv.run("prediction")
        os_m, os_p = tv.measured.get("overshoot_deg") or [], p.figures.get("overshoot_deg") or []
        rows.append((tv.track, *(b - a for a, b in zip(os_m[:2], os_p[:2]))))
    print("\n  MARIN zig-zag | OS1 error deg | OS2 error deg")
    for r in rows:
        print(f"  {r[0]:28s} | {r[1]:+13.2f} | {r[2]:+13.2f}" if len(r) > 2 else f"  {r[0]:28s} | {r[1]:+13.2f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--part", choices=("dgps", "simman", "all"), default="all")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--variants", default="turn,zz35_5")
    a = ap.parse_args()
    if a.part in ("dgps", "all"):
        part_dgps(a.seeds, a.variants.split(","))
    if a.part in ("simman", "all"):
        part_simman()


if __name__ == "__main__":
    main()
