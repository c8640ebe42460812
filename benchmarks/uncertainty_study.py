"""Bootstrap uncertainty: coverage of the intervals, and batch wall time against worker count.

    python benchmarks/uncertainty_study.py                          # both parts
    python benchmarks/uncertainty_study.py --part coverage --seeds 20 --members 50 --method blocks
    python benchmarks/uncertainty_study.py --part timing --fits 200

(coverage) Synthetic.  MMG KVLCC2 full scale (RK4 dt 0.5 s): 10/10 and 20/20 zig-zags of both sides
           plus the 35 deg starboard turn, through the DGPS noise model (1 m, 0.3 deg, 1 Hz;
           NoiseModel.preset("dgps", rate_hz=1.0, seed=1000 * seed + k)), as in
           benchmarks/measured_defaults_study.py part dgps.  Per seed: the point fit (lar35, the
           regularisation that the default cross-validation picks on these tracks held fixed:
           added mass 'ridge' with weight 1, ridge k = 0.001, to keep the study short), then
           `shipid.bootstrap(fit, tracks, n=members, method=...)`; does the nominal 90 % band of the
           predicted 35 deg starboard turn's tactical diameter cover the MMG truth?  Target 16-20 of 20.
(timing)   N noisy-track fits (the five tracks above with a fresh DGPS seed, same fixed
           regularisation) plus the 35 deg turn prediction of each, through
           `engine.batch.run_batch` with 1 and 2 local processes and a Dask LocalCluster of 2
           workers; the wall time per configuration.

Measured (2 CPUs, 2026-12-15): coverage of the nominal 90 % TD band, 20 seeds: method 'tracks'
(40 members) 15 of 20, 'blocks' (50 members) 9 of 20, 'noise' (30 members) 2 of 20.  The point
fits sit 1-2 % below the truth (3.04-3.09 vs 3.111 L; a clean lar35 fit gives 3.06 L too), a bias of
the term set / differentiation that no resampling of the same data contains; the track bootstrap
is the widest and comes closest.  Timing, 100 fits + turns: serial 45.0 s, 2 local processes
16.2 s, Dask LocalCluster(2) 21.1 s (identical results); serial runs with OpenBLAS's 2 threads,
which on these small matrices is slower than 1, hence the more than 2x of the 2 processes.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import shipid  # noqa: E402
from shipid.engine.batch import run_batch  # noqa: E402
from shipid.engine.metrics import track_metrics  # noqa: E402
from shipid.engine.noise import NoiseModel  # noqa: E402

FIT = dict(added_mass="ridge", added_mass_weight=1.0, ridge=0.001)
_CLEAN = None


def clean_tracks():
    global _CLEAN
    if _CLEAN is None:
        ship = shipid.load_ship("kvlcc2")
        sim = lambda m: shipid.simulate(ship, m, dt=0.5).track  # noqa: E731
        _CLEAN = [sim(shipid.ZigZag(10, first="starboard")), sim(shipid.ZigZag(10, first="port")),
                  sim(shipid.ZigZag(20, first="starboard")), sim(shipid.ZigZag(20, first="port")),
                  sim(shipid.TurningCircle(35, "starboard"))]
    return _CLEAN


def noisy(seed):
    return [NoiseModel.preset("dgps", rate_hz=1.0, seed=1000 * seed + k).apply(t) for k, t in enumerate(clean_tracks())]


def fit_and_turn(seed):
    """One noisy-track fit plus its 35 deg turn: the tactical diameter (L), or nan if it diverges."""
    ship = shipid.load_ship("kvlcc2")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = shipid.fit(noisy(seed), ship, **FIT)
        p = shipid.predict(res, shipid.TurningCircle(35))
    return float("nan") if p.diverged else track_metrics(p.track, ship.L)["tactical_diameter_L"]


def part_coverage(seeds, members, method, workers):
    ship = shipid.load_ship("kvlcc2")
    truth = track_metrics(shipid.simulate(ship, shipid.TurningCircle(35)).track, ship.L)["tactical_diameter_L"]
    print(f"\n(coverage) DGPS KVLCC2, method '{method}', {members} members, 90 % band of TD (35 deg starboard); "
          f"truth {truth:.4f} L")
    print("  seed |  point |     lo |     hi | diverged | covers | s")
    hits = 0
    for seed in range(seeds):
        t0 = time.perf_counter()
        tracks = noisy(seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            base = shipid.fit(tracks, ship, **FIT)
            ens = shipid.bootstrap(base, tracks, n=members, method=method, level=0.9, seed=seed, workers=workers,
                                   manoeuvres=[shipid.TurningCircle(35)])
        row = ens.bands.set_index("figure").loc["tactical_diameter_L"]
        ok = bool(row.lo <= truth <= row.hi)
        hits += ok
        print(f"  {seed:4d} | {row.point:6.3f} | {row.lo:6.3f} | {row.hi:6.3f} | {row.diverged:8.2f} | "
              f"{'yes' if ok else 'NO':>6} | {time.perf_counter() - t0:4.0f}", flush=True)
    print(f"  -> {hits} of {seeds} nominal 90 % bands cover the truth (target 16-20 of 20)")


def part_timing(n):
    print(f"\n(timing) {n} noisy-track fits + 35 deg turn predictions; {os.cpu_count()} CPUs")
    print("  executor                | wall s | fits/s")
    ref = None
    for label, kw in (("serial (workers=1)", dict(workers=1)), ("2 local processes", dict(workers=2)),
                      ("Dask LocalCluster(2)", dict(workers=2, scheduler="local"))):
        t0 = time.perf_counter()
        try:
            out = run_batch(fit_and_turn, range(n), desc=label, **kw)
        except Exception as e:  # noqa: BLE001 - report and go on (e.g. dask not installed)
            print(f"  {label:23s} | skipped: {e}")
            continue
        wall = time.perf_counter() - t0
        same = "" if ref is None else ("  (identical results)" if out == ref else "  (RESULTS DIFFER)")
        ref = ref or out
        print(f"  {label:23s} | {wall:6.1f} | {n / wall:6.2f}{same}", flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--part", choices=("coverage", "timing", "all"), default="all")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--members", type=int, default=50)
    ap.add_argument("--method", default="blocks", choices=("blocks", "tracks", "noise"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--fits", type=int, default=100)
    a = ap.parse_args()
    if a.part in ("coverage", "all"):
        part_coverage(a.seeds, a.members, a.method, a.workers)
    if a.part in ("timing", "all"):
        part_timing(a.fits)


if __name__ == "__main__":
    main()
