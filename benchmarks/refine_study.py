"""Output-error refinement (docs/identification.md#output-error-refinement): does it predict better?

    python benchmarks/refine_study.py                      # all parts (~30 min on 2 idle cores)
    python benchmarks/refine_study.py --part simman        # SIMMAN: HSVA fits, MARIN predictions
    python benchmarks/refine_study.py --part loo           # HSVA leave-one-out (the selection criterion)
    python benchmarks/refine_study.py --part dgps --seeds 20
    python benchmarks/refine_study.py --part simman --marin-turns DIR   # + the measured MARIN turns
    python benchmarks/refine_study.py --part extra-turn --marin-turns DIR --sets lar35
    python benchmarks/refine_study.py --part asymmetry --marin-turns DIR --sets lar35
    python benchmarks/refine_study.py --part svd-factor --marin-turns DIR --sets lar35

The MARIN +-35 deg turning circles (MARIN_FREE_KVLCC2_tc_35_m.dat, ..._tc_-35_m.dat: SIMMAN 2008
blind data, the same release as the MARIN zig-zags in ../shared) are not in ../shared.  They are
public in github.com/martinlarsalbert/System-identification-of-Vessel-Manoeuvring-Models
(data/01_raw/kvlcc2/, commit 4b7ce53); give their folder with --marin-turns or $SHIPID_MARIN_TURNS
and each turn is predicted at its own measured condition (approach speed, rps, rudder rate) and
compared with its own measurement.  They are never fitted.

(simman) Real.  Fit on the 10 HSVA zig-zags with switching heading >= 5 deg (default options, set
         lar35 or lar35+Yuu,Nuu), refine (variants), then: HSVA self-prediction overshoot errors (each
         fitted zig-zag predicted at its measured condition: the selection criterion with loo);
         the 4 MARIN zig-zags, never fitted, at their measured conditions (first and second
         overshoot errors); the +-35 deg turns at the MARIN approach (1.19 m/s, 10.33 rps model
         scale) -- advance, transfer, tactical diameter in L, how long each leaves the fitted
         envelope -- against the SIMMAN free-running range (advance 3.02-3.10 L, TD 3.07-3.33 L);
         with --marin-turns, each measured MARIN turn at its own condition against itself
         (advance, TD error in %, the sign of the port/starboard TD asymmetry); wall time of the
         refinement.
(extra-turn) Real.  What one extra large-rudder trial buys: the HSVA zig-zags plus one measured
         MARIN 35 deg turn (up to its rudder release), then the other MARIN turn, never fitted.
(asymmetry) Real.  Which way the port/starboard asymmetry points in the HSVA and the MARIN zig-zags,
         and what the asymmetry terms the refinement fits on the HSVA zig-zags (Yuu, Nuu) do to the
         measured MARIN turns (scaled by 0, 1, 3).
(svd-factor) Real.  The rudder normal-force factor in the SVD step: F_N x c before the fit, for c
         0.9 ... 1.3; the equation residual, the refinement's shooting objective and the HSVA
         self-prediction of each, the MARIN runs reported; leave-one-out with c chosen by
         self-prediction on the training runs.
(loo)    HSVA leave-one-out: the SVD options fixed at the full-set choice, refit on 9 zig-zags,
         refine, predict the held-out one at its measured condition; mean |overshoot error|.
(dgps)   Synthetic.  MMG KVLCC2 (full scale): 10/10 and 20/20 zig-zags both sides plus the 35 deg
         starboard turn through the DGPS noise model (1 m, 0.3 deg, 1 Hz), default fit, then
         refined; tactical diameter error of the predicted 35 deg turn against the MMG truth,
         before and after, per seed.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import shipid  # noqa: E402
from shipid.engine.metrics import track_metrics  # noqa: E402
from shipid.engine.noise import NoiseModel  # noqa: E402

DATA = ROOT.parent / "shared" / "data" / "kvlcc2_simman2008"
MARIN_APPROACH = (1.19, 10.33)      # m/s, rps at model scale: the mean of the four MARIN runs
VARIANTS = {"svd": None, "refined (defaults: mu 1e-2, rudder factor, segment 7 L/U)": {},
            "refined, segments 3.5 + 7 L/U": {"segment_L": (3.5, 7.0)},
            "refined, segments 2 + 7 L/U": {"segment_L": (2.0, 7.0)},
            "refined, segments 5 + 7 L/U": {"segment_L": (5.0, 7.0)},
            "refined, segments 3.5 + 7 + 14 L/U": {"segment_L": (3.5, 7.0, 14.0)},
            "refined, no factor": {"factors": ()}, "refined, mu 1e-3": {"weight": 1e-3},
            "refined, mu 1e-3, no factor": {"weight": 1e-3, "factors": ()},
            "refined, + flow straightening": {"factors": ("rudder_force", "flow_straightening")},
            "refined, + wake": {"factors": ("rudder_force", "wake")},
            "refined, no Yuu/Nuu": {"asymmetry": False},
            "refined, segment 2 L/U": {"segment_L": 2.0}, "refined, segment 3.5 L/U": {"segment_L": 3.5},
            "refined, segment 5 L/U": {"segment_L": 5.0}, "refined, segment 14 L/U": {"segment_L": 14.0},
            "refined, segment 28 L/U": {"segment_L": 28.0},
            "refined, psi weight 4": {"signals": (("psi", 4.0), ("r", 1.0), ("v", 1.0), ("u", 1.0))},
            "refined, v and u weight 0.25": {"signals": (("psi", 1.0), ("r", 1.0), ("v", 0.25), ("u", 0.25))},
            "refined, mu 3e-2": {"weight": 3e-2}, "refined, mu 1e-1": {"weight": 1e-1}}
DEFAULT_VARIANT = "refined (defaults: mu 1e-2, rudder factor, segment 7 L/U)"


def _settings(spec, ship=None):
    spec = dict(spec)
    if "segment_L" in spec:       # segment(s) in ship lengths at the data's median speed, as the default
        k = spec.pop("segment_L")
        spec["lengths"] = k if isinstance(k, tuple) else (k,)
    return shipid.RefineSettings(**spec)


def _os_errors(fit, tracks, ship):
    out = []
    for tv in shipid.validate(fit, tracks, ship=ship).tracks:
        p = tv.run("prediction")
        if p is None or p.diverged:
            out.append(None)
            continue
        mo, po = tv.measured.get("overshoot_deg") or [], p.figures.get("overshoot_deg") or []
        out.append([a - b for a, b in zip(po[:2], mo[:2])])
    return out


def _time_outside(track):
    """Seconds a predicted track spends outside the fitted envelope (NaN when not recorded)."""
    exits = dict(track.meta.extra).get("envelope_exits") or []
    return sum(e["t_end_s"] - e["t_start_s"] for e in exits) if isinstance(exits, list) else float("nan")


def _turns(fit, ship):
    out = []
    for side in ("starboard", "port"):
        r = shipid.predict(fit, shipid.TurningCircle(35.0, side), ship=ship, speed=MARIN_APPROACH[0],
                           rps=MARIN_APPROACH[1])
        if r.diverged:
            out.append(None)
            continue
        m = track_metrics(r.track, ship.L)
        t_out = _time_outside(r.track)
        out.append((m["advance_L"], m["transfer_L"], m["tactical_diameter_L"], t_out, float(r.track.data["t_s"].iloc[-1])))
    return out


def _marin_turns(folder):
    """The measured MARIN +-35 deg turns (starboard first), or [] when the folder is not given."""
    if not folder:
        return []
    files = [Path(folder) / f"MARIN_FREE_KVLCC2_tc_{a}_m.dat" for a in ("-35", "35")]
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        sys.exit(f"--marin-turns: missing {', '.join(missing)}")
    return [shipid.read_track(f) for f in files]


def _measured_turns(fit, turns, ship):
    """Per measured turn: (side, (pred, meas) advance, (pred, meas) TD, s outside envelope, s) or None."""
    out = []
    for tv in shipid.validate(fit, turns, ship=ship).tracks:
        p, m = tv.run("prediction"), tv.measured
        if p is None or p.diverged or p.figures.get("tactical_diameter_L") is None:
            out.append(None)
            continue
        t_out = _time_outside(p.track)
        dur = float(p.track.data["t_s"].iloc[-1] - p.track.data["t_s"].iloc[0])
        out.append((m["side"], (p.figures["advance_L"], m["advance_L"]),
                    (p.figures["tactical_diameter_L"], m["tactical_diameter_L"]), t_out, dur))
    return out


def _fmt_measured_turns(rows):
    parts = []
    for r in rows:
        if r is None:
            parts.append("diverged")
            continue
        side, (pa, ma), (pt, mt), t_out, dur = r
        parts.append(f"{side[:4]} adv {pa:.2f}/{ma:.2f} L {100 * (pa / ma - 1):+.1f} %, TD {pt:.2f}/{mt:.2f} L "
                     f"{100 * (pt / mt - 1):+.1f} %, {t_out:.0f} of {dur:.0f} s out")
    if len(rows) == 2 and all(rows):
        pd_, md_ = rows[0][2][0] - rows[1][2][0], rows[0][2][1] - rows[1][2][1]
        parts.append(f"TD stbd - port {pd_:+.2f} L (measured {md_:+.2f}): "
                     + ("right sign" if pd_ * md_ > 0 else "WRONG sign"))
    return "; ".join(parts)


def _hsva(ship):
    files = sorted(DATA.glob("HSVA_*.dat"))
    tracks = {p.stem.split("KVLCC2_")[1]: shipid.read_track(p, format="simman-hsva") for p in files}
    return {k: v for k, v in tracks.items() if not k.endswith("_01")}


def _warned_shifts(out):
    """The refinement's warned moves of standard manoeuvres outside the fitted data, in short."""
    large = [sh for sh in out.shifts if sh.large]
    if not large:
        return "no warned move outside the fitted data"
    short = [f"{sh.manoeuvre.split(' at ')[0]} ({'measured' if 'measured' in sh.manoeuvre else 'file'} condition) "
             f"{sh.figure.split('_')[0]}{'' if sh.figure.endswith('_L') else ' ' + sh.figure.split('_')[1]} "
             + (f"{100 * sh.change:+.1f} %" if sh.figure.endswith("_L") else f"{sh.change:+.2f} deg") for sh in large]
    return f"warned moves outside the fitted data: {'; '.join(short)}"


def _fmt(e):
    return "diverged" if e is None else f"{e[0]:+5.2f}/{e[1]:+5.2f}"


def part_simman(sets, turns_dir=None):
    if not DATA.is_dir():
        print("(simman) skipped: ../shared/data/kvlcc2_simman2008 not present")
        return
    ship = shipid.load_ship("kvlcc2_simman")
    hsva = _hsva(ship)
    marin = [shipid.read_track(p) for p in sorted(DATA.glob("MARIN_*.dat"))]
    own = [hsva[k] for k in ("Z_10_10_P", "Z_10_10_S", "Z_20_10_P", "Z_20_10_S")]
    measured_turns = _marin_turns(turns_dir)
    if not measured_turns:
        print("  (measured MARIN turns not given: --marin-turns DIR or $SHIPID_MARIN_TURNS)")
    print("\n(simman) fit on the 10 HSVA zig-zags (switch >= 5 deg); OS errors predicted - measured (deg), OS1/OS2")
    print("  MARIN: " + ", ".join(t.name.replace("MARIN_FREE_KVLCC2_", "") for t in marin) +
          "; turns at the MARIN approach: advance / transfer / TD in L (SIMMAN range: advance 3.02-3.10, "
          "TD 3.07-3.33), time outside the fitted envelope")
    for set_name in sets:
        t0 = time.perf_counter()
        base = shipid.fit(list(hsva.values()), ship, set_name)
        t_fit = time.perf_counter() - t0
        print(f"\n  set {set_name} (SVD fit {t_fit:.1f} s)")
        for label, spec in VARIANTS.items():
            info = ""
            if spec is None:
                fit = base
            else:
                out = shipid.refine(base, list(hsva.values()), ship=ship, settings=_settings(spec, ship))
                fit = out.fit
                fac = ", ".join(f"{k} {v:.3f}" for k, v in fit.factors)
                info = (f"{out.status}, objective {out.cost_before:.4g} -> {out.cost_after:.4g}, {out.seconds:.1f} s"
                        + (f", {fac}" if fac else "") + f"; {_warned_shifts(out)}")
            self_e = _os_errors(fit, own, ship)
            self_mean = np.mean([abs(x) for e in self_e if e for x in e]) if all(self_e) else float("nan")
            me = _os_errors(fit, marin, ship)
            turns = _turns(fit, ship)
            tt = "  ".join("diverged" if t is None else f"{t[0]:.2f}/{t[1]:.2f}/{t[2]:.2f} L, {t[3]:.0f} of {t[4]:.0f} s out"
                           for t in turns)
            print(f"    {label:<34} {info}")
            print(f"      HSVA self mean |OS err| {self_mean:.2f} deg; MARIN " + "  ".join(_fmt(e) for e in me))
            print(f"      turns stbd / port: {tt}")
            if measured_turns:
                print("      MARIN turns at their measured condition, predicted/measured: "
                      + _fmt_measured_turns(_measured_turns(fit, measured_turns, ship)))


def _turn_part(track, ship):
    """The turning circle of a MARIN turn file up to the rudder release, Froude-scaled to the ship:
    the trial itself, without the pull-out and the end of the run (in tc_-35 the sway velocity
    column drops from 4.2 to 2.0 m/s within the last 2 s: the model is stopped, an acceleration
    no hull force explains)."""
    from shipid.engine.condition import measured_condition
    from shipid.engine.track import Track, froude_scale_track

    tr = froude_scale_track(track, ship.scale, ship=ship.name)
    end = measured_condition(tr, ship).end_time
    d = tr.data
    return Track(d[d["t_s"] <= end].reset_index(drop=True), tr.meta)


def part_extra_turn(set_name, turns_dir):
    """Real data: what one extra large-rudder trial buys.  HSVA zig-zags + one measured MARIN turn
    (to the rudder release), then the other MARIN turn (never fitted) and the MARIN zig-zags."""
    turns = _marin_turns(turns_dir)
    if not DATA.is_dir() or not turns:
        print("\n(extra turn) skipped: needs ../shared data and --marin-turns")
        return
    ship = shipid.load_ship("kvlcc2_simman")
    hsva = _hsva(ship)
    marin = [shipid.read_track(p) for p in sorted(DATA.glob("MARIN_*.dat"))]
    print(f"\n(extra turn) set {set_name}: 10 HSVA zig-zags + one MARIN 35 deg turn (to the rudder release), "
          "predicted/measured at each turn's condition; MARIN zig-zag OS1/OS2 errors (deg)")
    for k, lab in ((0, "+ MARIN starboard turn"), (1, "+ MARIN port turn")):
        train = list(hsva.values()) + [_turn_part(turns[k], ship)]
        t0 = time.perf_counter()
        base = shipid.fit(train, ship, set_name)
        out = shipid.refine(base, train, ship=ship, settings=_settings({}, ship))
        print(f"  {lab}: fit + refine {time.perf_counter() - t0:.1f} s, refinement {out.status}; {_warned_shifts(out)}")
        for fl, fit in (("SVD", base), ("refined", out.fit)):
            print(f"    {fl:<8} turns: " + _fmt_measured_turns(_measured_turns(fit, turns, ship)))
            print(f"    {'':<8} MARIN zig-zags: " + "  ".join(_fmt(e) for e in _os_errors(fit, marin, ship)))


def part_asymmetry(set_name, turns_dir):
    """Real data: which way the port/starboard asymmetry points in each facility's zig-zags, and what
    the asymmetry terms fitted on the HSVA zig-zags (Yuu, Nuu of the refinement) do to the turns."""
    import dataclasses

    if not DATA.is_dir():
        print("\n(asymmetry) skipped: data not present")
        return
    ship = shipid.load_ship("kvlcc2_simman")
    hsva = _hsva(ship)
    marin = {p.stem.replace("MARIN_FREE_KVLCC2_", ""): shipid.read_track(p) for p in sorted(DATA.glob("MARIN_*.dat"))}
    base = shipid.fit(list(hsva.values()), ship, set_name)
    pairs = (("HSVA 10/10", hsva["Z_10_10_S"], hsva["Z_10_10_P"]), ("HSVA 20/20", hsva["Z_20_10_S"], hsva["Z_20_10_P"]),
             ("MARIN 10/10", marin["zz_-10_m"], marin["zz_10_m"]), ("MARIN 20/20", marin["zz_-20_m"], marin["zz_20_m"]))
    print("\n(asymmetry) measured overshoots OS1/OS2 (deg), starboard-first | port-first | difference")
    for lab, s_, p_ in pairs:
        o = [tv.measured.get("overshoot_deg")[:2] for tv in shipid.validate(base, [s_, p_], ship=ship).tracks]
        print(f"  {lab:<12} {o[0][0]:5.2f}/{o[0][1]:5.2f} | {o[1][0]:5.2f}/{o[1][1]:5.2f} | "
              f"{o[0][0] - o[1][0]:+5.2f}/{o[0][1] - o[1][1]:+5.2f}")
    turns = _marin_turns(turns_dir)
    if not turns:
        print("  (measured MARIN turns not given: --marin-turns DIR)")
        return
    out = shipid.refine(base, list(hsva.values()), ship=ship, settings=_settings({}, ship))
    c = dict(out.fit.coefficients)
    print(f"  refined {set_name}: Yuu {c['Yuu']:+.4g}, Nuu {c['Nuu']:+.4g} (SI); the MARIN turns with both scaled by k:")
    for k in (0.0, 1.0, 3.0):
        cc = tuple((n, v * k if n in ("Yuu", "Nuu") else v) for n, v in out.fit.coefficients)
        fit = dataclasses.replace(out.fit, coefficients=cc)
        print(f"    k = {k:g}: " + _fmt_measured_turns(_measured_turns(fit, turns, ship)))


def _svd_with_rudder_factor(tracks, ship, set_name, c, fixed):
    """The SVD fit with the ship file's rudder normal force scaled by c (the factor kept with the set)."""
    import dataclasses

    from shipid.engine.factors import apply_factors

    f = shipid.fit(tracks, apply_factors(ship, {"rudder_force": c}), set_name, **fixed)
    return dataclasses.replace(f, factors=(("rudder_force", c),))


def _self_error(fit, tracks, ship):
    """Mean |OS1|, |OS2| error (deg) of the tracks predicted at their measured conditions; inf if one diverges."""
    e = _os_errors(fit, tracks, ship)
    return float(np.mean([abs(x) for y in e for x in y])) if all(e) else float("inf")


def part_svd_factor(set_name, turns_dir):
    """Real data: the rudder normal-force factor in the SVD step.  For each c the ship file's F_N is
    scaled by c and the hull refitted (equation error); c is then judged by the fit's own criteria --
    the equation residual, the multiple-shooting objective J of the refinement at the SVD solution,
    the HSVA self-prediction -- and the MARIN runs are reported.  Then HSVA leave-one-out with c chosen
    on the nine training runs by self-prediction, SVD and refined on top."""
    import dataclasses

    from shipid.engine.refine import core
    from shipid.engine.regression.data import regression_data

    if not DATA.is_dir():
        print("\n(svd-factor) skipped: data not present")
        return
    ship = shipid.load_ship("kvlcc2_simman")
    hsva = _hsva(ship)
    keys = list(hsva)
    own = list(hsva.values())
    marin = [shipid.read_track(p) for p in sorted(DATA.glob("MARIN_*.dat"))]
    turns = _marin_turns(turns_dir)
    prov = dict(shipid.fit(own, ship, set_name).provenance)
    fixed = dict(ridge=prov["ridge_used"], added_mass="ridge", added_mass_weight=prov["added_mass_weight"])
    grid = (0.9, 0.95, 1.0, 1.05, 1.1, 1.15, 1.2, 1.25, 1.3)

    def shooting_objective(fit):
        st = dataclasses.replace(fit.settings, h=dict(fit.provenance).get("h_s", fit.settings.h))
        prob = core._problem(fit, own, ship, regression_data(own, ship, st),
                             shipid.RefineSettings(factors=(), asymmetry=False).validated())
        p0 = np.zeros(len(prob.names))
        f0 = prob.vector(p0, prob.simulate(p0)[0])
        return float(f0 @ f0)

    print(f"\n(svd-factor) set {set_name}, 10 HSVA zig-zags, SVD options {fixed}; rudder F_N x c before the fit")
    print("  c    | residual X/Y/N (/ c=1) | shooting J | HSVA self (deg) | MARIN OS1/OS2 errors | MARIN turns")
    fits = {}
    for c in grid:
        f = _svd_with_rudder_factor(own, ship, set_name, c, fixed)
        fits[c] = (f, [e.residual_rms for e in f.equations])
    ref = fits[1.0][1]
    for c in grid:
        f, rr = fits[c]
        mt = _fmt_measured_turns(_measured_turns(f, turns, ship)) if turns else "(--marin-turns not given)"
        print(f"  {c:4.2f} | " + "/".join(f"{a / b:.4f}" for a, b in zip(rr, ref)) +
              f" | {shooting_objective(f):.5f} | {_self_error(f, own, ship):.3f} | "
              + "  ".join(_fmt(e) for e in _os_errors(f, marin, ship)) + f" | {mt}", flush=True)
    print("  leave-one-out, c chosen on the nine training runs by self-prediction (mean |OS error| of the held-out run):")
    errs = {"SVD, c chosen": [], "refined from it": []}
    for k in keys:
        train = [hsva[j] for j in keys if j != k]
        c = min(grid, key=lambda x: _self_error(_svd_with_rudder_factor(train, ship, set_name, x, fixed), train, ship))
        f = _svd_with_rudder_factor(train, ship, set_name, c, fixed)
        g = shipid.refine(f, train, ship=ship, settings=_settings({}, ship)).fit
        for lab, h in (("SVD, c chosen", f), ("refined from it", g)):
            e = _os_errors(h, [hsva[k]], ship)[0]
            errs[lab].append(e if e else [np.nan, np.nan])
        print(f"    held out {k:<10} c {c:.2f}", flush=True)
    for lab, e in errs.items():
        a = np.abs(np.array(e, float))
        print(f"    {lab:<16} OS1 {np.nanmean(a[:, 0]):.2f}  OS2 {np.nanmean(a[:, 1]):.2f}  both {np.nanmean(a):.2f}  "
              f"diverged {int(np.isnan(a[:, 0]).sum())}")


def part_loo(sets):
    if not DATA.is_dir():
        print("(loo) skipped: data not present")
        return
    ship = shipid.load_ship("kvlcc2_simman")
    hsva = _hsva(ship)
    keys = list(hsva)
    print("\n(loo) HSVA leave-one-out: mean |OS1|, |OS2| error of the held-out zig-zag (deg), divergences")
    for set_name in sets:
        full = shipid.fit(list(hsva.values()), ship, set_name)
        prov = dict(full.provenance)
        fixed = dict(ridge=prov["ridge_used"], added_mass="ridge", added_mass_weight=prov["added_mass_weight"])
        errs = {k: [] for k in VARIANTS}
        fold = {k: {} for k in VARIANTS}          # held-out run -> mean |OS1|, |OS2| error (deg)
        div = dict.fromkeys(VARIANTS, 0)
        for k in keys:
            train = [hsva[j] for j in keys if j != k]
            base = shipid.fit(train, ship, set_name, **fixed)
            for label, spec in VARIANTS.items():
                fit = base if spec is None else shipid.refine(base, train, ship=ship, settings=_settings(spec, ship)).fit
                e = _os_errors(fit, [hsva[k]], ship)[0]
                if e is None:
                    div[label] += 1
                else:
                    errs[label].append(e)
                    fold[label][k] = float(np.mean(np.abs(e)))
        print(f"  set {set_name} (SVD options fixed at the full-set choice: {fixed})")
        ref = DEFAULT_VARIANT if DEFAULT_VARIANT in VARIANTS else None
        if ref:
            print(f"    'vs default': paired over the folds, mean difference of 'both' to '{ref}' "
                  "+- its standard error (deg; negative = better than the default)")
        for label in VARIANTS:
            e = np.abs(np.array(errs[label]))
            paired = ""
            if ref and label != ref:
                common = [k for k in fold[label] if k in fold[ref]]
                dd = np.array([fold[label][k] - fold[ref][k] for k in common])
                if dd.size > 1:
                    paired = f"  vs default {dd.mean():+.2f} +- {dd.std(ddof=1) / np.sqrt(dd.size):.2f}"
            print(f"    {label:<34} OS1 {e[:, 0].mean():.2f}  OS2 {e[:, 1].mean():.2f}  both {e.mean():.2f}  "
                  f"diverged {div[label]}{paired}")


def part_dgps(seeds):
    ship = shipid.load_ship("kvlcc2")
    sim = lambda m: shipid.simulate(ship, m, dt=0.5).track  # noqa: E731
    tracks = [sim(shipid.ZigZag(a, first=s)) for a in (10.0, 20.0) for s in ("starboard", "port")]
    tracks.append(sim(shipid.TurningCircle(35.0, "starboard")))
    truth = track_metrics(sim(shipid.TurningCircle(35.0)), ship.L)["tactical_diameter_L"]
    print(f"\n(dgps) MMG KVLCC2, DGPS 1 m / 0.3 deg / 1 Hz; 10/10 + 20/20 both sides + 35 deg turn; truth TD {truth:.4f} L")
    print("  seed | TD err % SVD | refined | status | refine s")
    rows = []
    for seed in range(seeds):
        noisy = [NoiseModel.preset("dgps", rate_hz=1.0, seed=1000 * seed + k).apply(tr) for k, tr in enumerate(tracks)]
        base = shipid.fit(noisy, ship)
        out = shipid.refine(base, noisy, ship=ship, settings=_settings({}, ship))
        tds = []
        for f in (base, out.fit):
            r = shipid.predict(f, shipid.TurningCircle(35.0), ship=ship)
            tds.append(float("nan") if r.diverged else (track_metrics(r.track, ship.L)["tactical_diameter_L"] / truth - 1) * 100)
        rows.append(tds)
        print(f"  {seed:4d} | {tds[0]:+12.2f} | {tds[1]:+7.2f} | {out.status:<8} | {out.seconds:6.1f}", flush=True)
    a = np.array(rows)
    for j, lab in enumerate(("SVD", "refined")):
        ok = np.isfinite(a[:, j])
        print(f"  {lab:<8} mean {np.nanmean(a[:, j]):+.2f} %, std {np.nanstd(a[:, j]):.2f} %, within 3 %: "
              f"{int(np.sum(np.abs(a[ok, j]) <= 3))}/{seeds}, diverged {int(np.sum(~ok))}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("simman", "extra-turn", "asymmetry", "svd-factor", "loo", "dgps", "all"), default="all")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--sets", default="lar35+Yuu,Nuu;lar35", help="term sets, separated by ';'")
    ap.add_argument("--marin-turns", default=os.environ.get("SHIPID_MARIN_TURNS"),
                    help="folder with the measured MARIN turns MARIN_FREE_KVLCC2_tc_+-35_m.dat (module docstring)")
    ap.add_argument("--variants", default=None, help="indices into the variant list (0 = svd), e.g. 0,1,5,6")
    args = ap.parse_args()
    sets = [s for s in args.sets.split(";") if s]
    if args.variants:
        names = list(VARIANTS)
        try:
            keep = [names[int(i)] for i in args.variants.split(",")]
        except (ValueError, IndexError):
            sys.exit("--variants: indices of " + "; ".join(f"{i} {n}" for i, n in enumerate(names)))
        for k in list(VARIANTS):
            if k not in keep:
                del VARIANTS[k]
    warnings.simplefilter("ignore")
    if args.part in ("simman", "all"):
        part_simman(sets, args.marin_turns)
    if args.part in ("extra-turn", "all"):
        part_extra_turn(sets[-1], args.marin_turns)
    if args.part in ("asymmetry", "all"):
        part_asymmetry(sets[-1], args.marin_turns)
    if args.part in ("svd-factor", "all"):
        part_svd_factor(sets[-1], args.marin_turns)
    if args.part in ("loo", "all"):
        part_loo(sets)
    if args.part in ("dgps", "all"):
        part_dgps(args.seeds)


if __name__ == "__main__":
    main()
