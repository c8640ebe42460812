"""Speed of the identification pipeline: merged fit of the 4 sample manoeuvres + re-simulation.

Issue target: merged fit of the 4 sample manoeuvres at h = 1 s plus re-simulation of three
manoeuvres, median wall time <= 100 ms.

Tracks: sample_tracks/ (engine.track.tracks_in_dir) acceleration, zigzag_10_10_starboard,
zigzag_20_20_starboard, turning_35_starboard (KVLCC2 full scale, MMG reference, RK4 dt 0.5 s).
Fit: engine.identify.fit(tracks, ship, terms.preset('lar35'), FitSettings(h=1.0)).
Re-simulation: engine.model.predict(result, ship, m) for TurningCircle(35) (default stop at 720
deg), ZigZag(10), ZigZag(20), at the default dt and at dt = 1 s.

Figures (median of >= 10 repeats, time.perf_counter, one warm-up call first):
  (a) full pipeline from loaded tracks: fit (with regression_data inside) + 3 predictions,
      at the default dt and with dt = 1 s predictions;
  (b) the fit only, on cached regression data (regression_data once, then fit(..., data=df)),
      and regression_data alone;
  (c) each prediction at the default dt and at dt = 1 s.
  (d) measured tracks, when ../shared/data/kvlcc2_simman2008 is present: the default fit of the ten
      HSVA zig-zags (switching heading >= 5 deg; RTS smoothing, the regularisation chosen by
      leave-one-track-out replay, docs/identification.md#measured-tracks) and its output-error
      refinement (`shipid fit --refine`), median of 3; each track's rows compressed by QR for the
      cross-validation's solves (engine/regression/fit.py `reduced_systems`; before: 12-13 s).
Then cProfile of the slowest part, top 10 functions by cumulative time (and by own time).

Run:  python benchmarks/identification_speed.py [--repeats N]     (about 15 s, + ~40 s with (d))
"""
from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import statistics
import sys
import time
from pathlib import Path

from shipid.engine import regression as identify
from shipid.engine.io import tracks_in_dir
from shipid.engine.regression import terms
from shipid.engine.ship import load_ship
from shipid.engine.sim import FittedModel, TurningCircle, ZigZag, default_dt, predict

SAMPLES = Path(__file__).resolve().parents[1] / "sample_tracks"
SIMMAN = Path(__file__).resolve().parents[2] / "shared" / "data" / "kvlcc2_simman2008"
TRACKS = ("acceleration", "zigzag_10_10_starboard", "zigzag_20_20_starboard", "turning_35_starboard")
MANOEUVRES = (("turning 35", TurningCircle(35)), ("zig-zag 10/10", ZigZag(10)), ("zig-zag 20/20", ZigZag(20)))
TARGET_MS = 100.0


def median_ms(fn, repeats: int):
    out = fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times), out


def table(headers, rows):
    widths = [max(len(str(c)) for c in col) for col in zip(headers, *rows)]
    line = lambda r: " | ".join(f"{str(c):{'<' if i == 0 else '>'}{w}}" for i, (c, w) in enumerate(zip(r, widths)))
    print(line(headers))
    print("-+-".join("-" * w for w in widths))
    for r in rows:
        print(line(r))


def verdict(ms):
    return f"{ms / TARGET_MS:.2f}x target ({'OK' if ms <= TARGET_MS else 'over'})"


def measured_fit(repeats: int = 3) -> None:
    """(d): the default fit and refinement of the ten HSVA zig-zags (module docstring)."""
    import warnings

    import shipid

    files = [p for p in sorted(SIMMAN.glob("HSVA_*.dat")) if not p.stem.endswith("_01")]
    if not files:
        print("\n(d) measured tracks: skipped (../shared/data/kvlcc2_simman2008 not present)")
        return
    ship = load_ship("kvlcc2_simman")
    tracks = [shipid.read_track(p, format="simman-hsva") for p in files]
    rows = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")      # the fit's own warnings are not the point here
        shipid.fit(tracks[:2], ship)         # compile / warm up
        for _ in range(repeats):
            t0 = time.perf_counter()
            fit = shipid.fit(tracks, ship)
            t1 = time.perf_counter()
            shipid.refine(fit, tracks, ship=ship)
            rows.append((t1 - t0, time.perf_counter() - t1))
    prov = dict(fit.provenance)
    n_cand = len(prov["added_mass_cv"])
    fit_s, ref_s = (statistics.median(c) for c in zip(*rows))
    print(f"\n(d) measured tracks: {len(tracks)} HSVA zig-zags, {prov['rows']} regression rows, default options "
          f"({n_cand} regularisation candidates cross-validated over the tracks), median of {repeats}")
    table(["part", "median s"],
          [["fit (kinematics, RTS smoothing, cross-validation, SVD)", f"{fit_s:.2f}"],
           ["refinement (shooting solve, acceptance check, moves)", f"{ref_s:.2f}"],
           ["fit --refine, both", f"{fit_s + ref_s:.2f}"]])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=10, help="timed repeats per figure (median), >= 10")
    args = ap.parse_args(argv)
    repeats = max(10, args.repeats)

    t0 = time.perf_counter()
    every = {t.name: t for t in tracks_in_dir(SAMPLES)}
    load_ms = 1e3 * (time.perf_counter() - t0)
    tracks = [every[n] for n in TRACKS]
    ship = load_ship(tracks[0].meta.ship)
    lar35 = terms.preset("lar35")
    settings = identify.FitSettings(h=1.0)
    dt0 = default_dt(ship)
    print(f"Identification speed: ship '{ship.name}', set lar35 ({len(lar35)} terms), h = {settings.h} s, "
          f"median of {repeats} repeats, python {sys.version.split()[0]}")
    print(f"tracks: {', '.join(f'{t.name} ({len(t)} rows)' for t in tracks)}; "
          f"loading all of sample_tracks/ took {load_ms:.0f} ms (not counted)")
    print(f"predictions: default dt = {dt0:g} s and dt = 1 s; TurningCircle(35) runs to its default 720 deg\n")

    def pipeline(dt=None):
        res = identify.fit(tracks, ship, lar35, settings)
        return res, [predict(res, ship, m, dt=dt) for _, m in MANOEUVRES]

    ms_rd, data = median_ms(lambda: identify.regression_data(tracks, ship, settings), repeats)
    ms_fit, res = median_ms(lambda: identify.fit(tracks, ship, lar35, settings, data=data), repeats)
    ms_fit_full, _ = median_ms(lambda: identify.fit(tracks, ship, lar35, settings), repeats)
    ms_pipe, (_, preds) = median_ms(pipeline, repeats)
    ms_pipe1, (_, preds1) = median_ms(lambda: pipeline(1.0), repeats)
    model = FittedModel.from_fit(res, ship)
    ms_model, _ = median_ms(lambda: FittedModel.from_fit(res, ship), repeats)

    pred_ms = {}
    for (label, m), p, p1 in zip(MANOEUVRES, preds, preds1):
        a, _ = median_ms(lambda: predict(model, ship, m), repeats)
        b, _ = median_ms(lambda: predict(model, ship, m, dt=1.0), repeats)
        pred_ms[label] = (a, b, len(p.track) - 1, len(p1.track) - 1, p.diverged or p1.diverged,
                          float(p.track.data["t_s"].iloc[-1]))

    print("(a) full pipeline from tracks (regression_data + fit + 3 predictions)")
    table(["variant", "median ms", "vs 100 ms target"],
          [["predictions at default dt", f"{ms_pipe:.1f}", verdict(ms_pipe)],
           ["predictions at dt = 1 s", f"{ms_pipe1:.1f}", verdict(ms_pipe1)]])
    print("\n(b) fit")
    table(["part", "median ms", "share of (a)"],
          [["regression_data (4 tracks, kinematics + known forces)", f"{ms_rd:.1f}", f"{100 * ms_rd / ms_pipe:.0f} %"],
           ["fit on cached regression data (3 SVD solves)", f"{ms_fit:.1f}", f"{100 * ms_fit / ms_pipe:.0f} %"],
           ["fit from tracks (= both above)", f"{ms_fit_full:.1f}", f"{100 * ms_fit_full / ms_pipe:.0f} %"],
           ["FittedModel.from_fit (per prediction)", f"{ms_model:.2f}", ""]])
    print(f"    regression rows: {len(data)}")
    print("\n(c) predictions (FittedModel built once)")
    rows = []
    for label, (a, b, na, nb, div, t_end) in pred_ms.items():
        rows.append([label, f"{t_end:.0f}", na, f"{a:.1f}", f"{1e3 * a / na:.1f}", nb, f"{b:.1f}",
                     f"{1e3 * b / nb:.1f}", "yes" if div else "no"])
    tot_a = sum(v[0] for v in pred_ms.values())
    tot_b = sum(v[1] for v in pred_ms.values())
    rows.append(["sum of three", "", "", f"{tot_a:.1f}", "", "", f"{tot_b:.1f}", "", ""])
    table(["manoeuvre", "duration s", f"steps dt={dt0:g}", "ms", "us/step", "steps dt=1", "ms", "us/step",
           "diverged"], rows)
    print(f"\n    predictions are {100 * tot_a / ms_pipe:.0f} % of (a) at the default dt; budget left for them "
          f"after the fit: {TARGET_MS - ms_fit_full:.1f} ms")

    measured_fit()

    parts = {"regression_data": (ms_rd, lambda: identify.regression_data(tracks, ship, settings)),
             "fit (cached data)": (ms_fit, lambda: identify.fit(tracks, ship, lar35, settings, data=data))}
    for label, m in MANOEUVRES:
        parts[f"predict {label} (default dt)"] = (pred_ms[label][0], lambda m=m: predict(model, ship, m))
    slow = max(parts, key=lambda k: parts[k][0])
    for target, fn in ((slow, parts[slow][1]), ("full pipeline (default dt)", pipeline)):
        prof = cProfile.Profile()
        prof.enable()
        fn()
        prof.disable()
        for key, title in (("cumulative", "cumulative time"), ("tottime", "own time")):
            buf = io.StringIO()
            st = pstats.Stats(prof, stream=buf).strip_dirs().sort_stats(key)
            st.print_stats(10)
            text = buf.getvalue()
            body = text[text.index("   ncalls"):] if "   ncalls" in text else text
            head = [line for line in text.splitlines() if "function calls" in line]
            print(f"\ncProfile of {target}: top 10 by {title} ({head[0].strip() if head else ''}; "
                  "profiling inflates the times)")
            print(body.rstrip())
    return 0


if __name__ == "__main__":
    sys.exit(main())
