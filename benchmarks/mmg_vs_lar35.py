"""Extrapolation: the MMG-form set `mmg` against the thesis' `lar35`, both fitted on zig-zags only.

    python benchmarks/mmg_vs_lar35.py                 # all parts (~5 minutes with 5 seeds)
    python benchmarks/mmg_vs_lar35.py --seeds 20      # the DGPS part over 20 seeds
    python benchmarks/mmg_vs_lar35.py --part clean    # clean | dgps | simman | all

(clean)  MMG truth (engine.simulate, RK4 dt 0.5 s) of KVLCC2 and of the synthetic ferry
         (tests/ships/ferry.toml): 10/10 and 20/20 zig-zags, both sides, fitted with each set and
         default options (h 1 s; the added masses fitted, clean tracks); predicted: the +-35 deg
         turning circles at the ship file's condition.  Reported: advance and tactical diameter
         error against the MMG truth per side, and the largest drift angle / r' of the fitted data
         against those of the turn (how far the prediction extrapolates).
(dgps)   The KVLCC2 zig-zags through the DGPS noise model (1 m, 0.3 deg, 1 Hz; engine/noise.py),
         fitted with default options (RTS smoother, added masses and ridge chosen by
         leave-one-track-out prediction error, docs/identification.md#measured-tracks); seeds 0..N-1
         (the seed of track k is 1000 seed + k, as benchmarks/measured_defaults_study.py).
(simman) If ../shared/data/kvlcc2_simman2008 exists: the 13 HSVA zig-zags (model scale, ship
         kvlcc2_simman, `--format simman-hsva`) fitted with defaults; predicted: the 4 MARIN zig-zags
         at their measured condition (`validate`: first and second overshoot errors) and the +-35 deg
         turns at the MARIN condition (mean approach speed and rps of the MARIN runs, Froude-scaled
         to the model; no measured turn is in the data folder, so the turn figures are shown against
         the SIMMAN 2008 free-running range, advance 3.02-3.10 L, TD 3.07-3.33 L, DESIGN.md §4).
Nothing here is tuned on the predicted manoeuvres.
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
from shipid.engine.condition import measured_condition  # noqa: E402
from shipid.engine.metrics import track_metrics  # noqa: E402
from shipid.engine.noise import NoiseModel  # noqa: E402
from shipid.engine.track import froude_scale_track  # noqa: E402
from shipid.engine.validate import validate  # noqa: E402

DATA = ROOT.parent / "shared" / "data" / "kvlcc2_simman2008"
FERRY = ROOT / "tests" / "ships" / "ferry.toml"
SETS = ("lar35", "mmg")
SIDES = ("starboard", "port")


def _zigzags(ship):
    return [shipid.simulate(ship, shipid.ZigZag(a, first=s), dt=0.5).track for a in (10, 20) for s in SIDES]


def _turns(res, ship, **kw):
    """{side: (advance_L, TD_L) or None if diverged} of the +-35 deg turns predicted with a fit."""
    out = {}
    for side in SIDES:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")          # the envelope guard: every turn extrapolates here
            p = shipid.predict(res, shipid.TurningCircle(35, side), **kw)
        if p.diverged:
            out[side] = None
            continue
        m = track_metrics(p.track, ship.L)
        out[side] = (m.get("advance_L"), m.get("tactical_diameter_L"))
    return out


def _fit(tracks, ship, terms):
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = shipid.fit(tracks, ship, terms)
    return res, time.perf_counter() - t0


def _err(pred, truth, k):
    return "diverged" if pred is None or pred[k] is None else f"{100 * (pred[k] / truth[k] - 1):+7.2f} %"


def part_clean():
    print("\n(clean) MMG truth; fit: 10/10 + 20/20 zig-zags, both sides, defaults; predicted: +-35 deg turns")
    print(f"  {'ship':10s} {'set':6s} | {'advance err stb':>15s} {'TD err stb':>10s} | {'advance err port':>16s} "
          f"{'TD err port':>11s} | fit s | fitted envelope: drift, r' (turn reaches)")
    for spec in ("kvlcc2", FERRY):
        ship = shipid.load_ship(str(spec))
        zz = _zigzags(ship)
        truth = {}
        reach = []
        for side in SIDES:
            tr = shipid.simulate(ship, shipid.TurningCircle(35, side), dt=0.5).track
            m = track_metrics(tr, ship.L)
            truth[side] = (m["advance_L"], m["tactical_diameter_L"])
            d = tr.data
            U = np.hypot(d["u_mps"], d["v_mps"])
            reach.append((np.degrees(np.max(np.abs(np.arctan2(-d["v_mps"], d["u_mps"])))),
                          float(np.max(np.abs(d["r_radps"] * ship.L / U)))))
        for terms in SETS:
            res, t = _fit(zz, ship, terms)
            env = dict(res.provenance)["envelope"]
            pred = _turns(res, ship, dt=0.5)
            cells = [f"{_err(pred[s], truth[s], 0):>15s} {_err(pred[s], truth[s], 1):>10s}" for s in SIDES]
            drift = max(abs(x) for x in env["drift_deg"])
            rp = max(abs(x) for x in env["yaw_rate_nd"])
            print(f"  {ship.name:10s} {terms:6s} | {cells[0]} | {cells[1]:>28s} | {t:5.1f} | {drift:.1f} deg, {rp:.2f} "
                  f"({max(r[0] for r in reach):.1f} deg, {max(r[1] for r in reach):.2f})")


def part_dgps(seeds: int):
    ship = shipid.load_ship("kvlcc2")
    zz = _zigzags(ship)
    truth = {s: track_metrics(shipid.simulate(ship, shipid.TurningCircle(35, s), dt=0.5).track, ship.L)
             for s in SIDES}
    truth = {s: (m["advance_L"], m["tactical_diameter_L"]) for s, m in truth.items()}
    print(f"\n(dgps) KVLCC2 zig-zags with DGPS noise (1 m / 0.3 deg / 1 Hz), defaults; {seeds} seeds; "
          f"truth TD stb {truth['starboard'][1]:.4f} L, port {truth['port'][1]:.4f} L")
    print("  seed | " + " | ".join(f"{t:5s} TD err stb / port   w, k  fit s" for t in SETS))
    errs = {t: {s: [] for s in SIDES} for t in SETS}
    div = {t: 0 for t in SETS}
    times = {t: [] for t in SETS}
    for seed in range(seeds):
        noisy = [NoiseModel.preset("dgps", rate_hz=1.0, seed=1000 * seed + k).apply(tr) for k, tr in enumerate(zz)]
        cells = []
        for terms in SETS:
            res, t = _fit(noisy, ship, terms)
            times[terms].append(t)
            prov = dict(res.provenance)
            pred = _turns(res, ship, dt=0.5)
            parts = []
            for s in SIDES:
                if pred[s] is None or pred[s][1] is None:
                    div[terms] += 1
                    parts.append("diverged")
                    continue
                e = 100 * (pred[s][1] / truth[s][1] - 1)
                errs[terms][s].append(e)
                parts.append(f"{e:+6.2f} %")
            w = prov["added_mass_weight"]
            cells.append(f"{parts[0]:>8s} / {parts[1]:>8s}  {w if w is not None else '-'!s:>4}, {prov['ridge_used']:g}"
                         f"  {t:5.1f}")
        print(f"  {seed:4d} | " + " | ".join(cells))
    for terms in SETS:
        line = []
        for s in SIDES:
            e = np.array(errs[terms][s])
            line.append(f"{s}: mean {e.mean():+.2f} %, std {e.std():.2f} %, max |err| {np.abs(e).max():.2f} %"
                        if e.size else f"{s}: all diverged")
        print(f"  -> {terms:6s} " + "; ".join(line) + f"; divergences {div[terms]} of {2 * seeds}; fit median "
              f"{np.median(times[terms]):.1f} s")


def part_simman():
    if not DATA.is_dir():
        print(f"\n(simman) skipped: {DATA} not present")
        return
    ship = shipid.load_ship("kvlcc2_simman")
    hsva = shipid.read_tracks(*sorted(DATA.glob("HSVA*.dat")), format="simman-hsva")
    marin = shipid.read_tracks(*sorted(DATA.glob("MARIN*.dat")), format="simman-marin")
    conds = [measured_condition(froude_scale_track(t, ship.scale, ship=ship.name), ship) for t in marin]
    speed, rps = float(np.mean([c.speed for c in conds])), float(np.mean([c.rps for c in conds]))
    rate = float(np.mean([c.rudder_rate for c in conds if c.rudder_rate]))
    print(f"\n(simman) 13 HSVA zig-zags fitted with defaults; MARIN condition at model scale: {speed:.4f} m/s, "
          f"{rps:.3f} rps, rudder rate {math.degrees(rate):.1f} deg/s")
    print("  set    | MARIN zig-zag OS1 / OS2 error (deg), each run            | 35 deg turn stb: A, TD (L) | port: A, "
          "TD (L) | fit s")
    for terms in SETS:
        res, t = _fit(hsva, ship, terms)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            val = validate(res, marin, ship, name=terms)
        os_cells = []
        for tv in val.tracks:
            p = tv.run("prediction")
            m_os, p_os = tv.measured.get("overshoot_deg") or [], (p.figures.get("overshoot_deg") or []) if not \
                p.diverged else []
            d = [b - a for a, b in zip(m_os[:2], p_os[:2])]
            os_cells.append("diverged" if p.diverged else "/".join(f"{x:+.1f}" for x in d))
        turns = _turns(res, ship, speed=speed, rps=rps, rudder_rate=rate)
        tc = ["diverged" if turns[s] is None else f"{turns[s][0]:.2f}, {turns[s][1]:.2f}" for s in SIDES]
        prov = dict(res.provenance)
        print(f"  {terms:6s} | {'  '.join(f'{c:>10s}' for c in os_cells):56s} | {tc[0]:>26s} | {tc[1]:>14s} | {t:5.1f}"
              f"  (w {prov['added_mass_weight']}, k {prov['ridge_used']:g})")
    print("  MARIN runs: " + ", ".join(str(tv.track) for tv in val.tracks) + "; reference turn (SIMMAN 2008 free running): "
          "advance 3.02-3.10 L, TD 3.07-3.33 L")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--part", choices=("clean", "dgps", "simman", "all"), default="all")
    ap.add_argument("--seeds", type=int, default=5)
    a = ap.parse_args(argv)
    t0 = time.time()
    if a.part in ("clean", "all"):
        part_clean()
    if a.part in ("dgps", "all"):
        part_dgps(a.seeds)
    if a.part in ("simman", "all"):
        part_simman()
    print(f"\ntotal {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
