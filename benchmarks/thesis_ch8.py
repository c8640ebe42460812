"""Thesis chapter 8 with MMG KVLCC2 tracks: the test scheme of Table 8.1 plus the merged sets of §8.3.

    python benchmarks/thesis_ch8.py

Fits the lar35 set (h = 1 s, x_G terms on) on each input manoeuvre of Table 8.1 (sample tracks,
starboard), predicts the manoeuvres of the scheme, and prints the IMO figures against the MMG truth.
Also prints §8.1.1 (straight acceleration: Xudot', Xuu') and the x_G on/off effect on the added
masses.  Predictions that diverge are reported with time and reason.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from shipid.engine.io import tracks_in_dir  # noqa: E402
from shipid.engine.metrics import track_metrics  # noqa: E402
from shipid.engine.regression import FitSettings, fit  # noqa: E402
from shipid.engine.regression.terms import TermSet, preset  # noqa: E402
from shipid.engine.ship import load_ship  # noqa: E402
from shipid.engine.sim import (  # noqa: E402
    TurningCircle,
    ZigZag,
    predict,  # noqa: E402
    simulate,
)

ROOT = Path(__file__).resolve().parents[1]
MANS = {"10/10 stbd": ZigZag(10), "20/20 stbd": ZigZag(20), "turn 35 stbd": TurningCircle(35),
        "10/10 port": ZigZag(10, first="port"), "20/20 port": ZigZag(20, first="port"),
        "turn 35 port": TurningCircle(35, "port")}
SETS = {"10/10": ["zigzag_10_10_starboard"], "20/20": ["zigzag_20_20_starboard"],
        "turning circle": ["turning_35_starboard"],
        "TC + 10/10 (§8.3.1)": ["zigzag_10_10_starboard", "turning_35_starboard"],
        "4 manoeuvres (§8.3.2)": ["acceleration", "zigzag_10_10_starboard", "zigzag_20_20_starboard",
                                  "turning_35_starboard"]}


def figure(m: dict) -> str:
    if "tactical_diameter_L" in m:
        return f"A {m['advance_L']:.3f} L, TD {m['tactical_diameter_L']:.3f} L"
    os_ = m.get("overshoot_deg") or []
    return "OS " + " / ".join(f"{o:.2f}" for o in os_[:2]) + " deg"


def main():
    ship = load_ship("kvlcc2")
    tr = {t.name: t for t in tracks_in_dir(ROOT / "sample_tracks")}
    truth = {k: track_metrics(simulate(ship, m).track, ship.L) for k, m in MANS.items()}
    print("MMG truth:", "; ".join(f"{k}: {figure(v)}" for k, v in truth.items()))
    acc = fit([tr["acceleration"]], ship, TermSet.from_names("Xudot,Xuu,Xuuu"), FitSettings(h=1.0))
    nd = acc.primed_dict
    print(f"\n§8.1.1 straight acceleration: Xudot' {nd['Xudot']:.6f}, Xuu' {nd['Xuu']:.6f}, Xuuu' {nd['Xuuu']:.3e}"
          f" (thesis Table 8.2: -0.022001, -0.022000; MMG -m'_x = -0.022, -R0' = -0.022); "
          f"cond(A_X) = {acc.equation('X').condition_number_unscaled:.4g} (thesis 1464143)")
    for label, names in SETS.items():
        t0 = time.perf_counter()
        res = fit([tr[n] for n in names], ship, preset("lar35"), FitSettings(h=1.0))
        t_fit = time.perf_counter() - t0
        unres = sum(len(e.unresolved) for e in res.equations)
        print(f"\nfit on {label}: {t_fit * 1e3:.0f} ms, ranks " +
              ", ".join(f"{e.equation} {e.rank}/{len(e.names)}" for e in res.equations) +
              f", {unres} unresolved direction(s)")
        for e in res.equations:
            for u in e.unresolved:
                print(f"    {e.equation}: {u.words}")
        for k, man in MANS.items():
            p = predict(res, ship, man)
            if p.diverged:
                print(f"  {k:<13} DIVERGED: {p.reason}")
                continue
            m = track_metrics(p.track, ship.L)
            t = truth[k]
            if "tactical_diameter_L" not in t and not m.get("overshoot_deg"):
                print(f"  {k:<13} no complete overshoot: {'; '.join(m.get('notes', [])) or 'no reversal'}")
                continue
            if "tactical_diameter_L" in t:
                err = f"TD {100 * (m['tactical_diameter_L'] / t['tactical_diameter_L'] - 1):+.2f} %, " \
                      f"advance {100 * (m['advance_L'] / t['advance_L'] - 1):+.2f} %"
            else:
                err = "OS " + " / ".join(f"{a - b:+.2f}" for a, b in zip(m["overshoot_deg"][:2], t["overshoot_deg"][:2])) + " deg"
            print(f"  {k:<13} {figure(m):<32} error {err}")
    sel = [tr[n] for n in SETS["4 manoeuvres (§8.3.2)"]]
    for xg in (True, False):
        nd = fit(sel, ship, preset("lar35"), FitSettings(h=1.0, xg=xg)).primed_dict
        print(f"\nx_G terms {'on ' if xg else 'off'}: Yvdot' {nd['Yvdot']:.4f} (MMG -m'_y -0.223), "
              f"Nrdot' {nd['Nrdot']:.5f} (MMG -J'_z -0.011), Xudot' {nd['Xudot']:.4f} (-m'_x -0.022)")


if __name__ == "__main__":
    main()
