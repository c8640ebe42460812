"""Our verification results beside the thesis' tables (§5.3, ch. 7, Appendix J).

Runs the scenarios of tests/test_verification_thesis.py (same inputs, same cached helpers; the
setting and the thesis numbers are defined there once) and prints, per thesis table, our value
beside the thesis' value.  Relative errors are (found - input) / input in %; the thesis prints
|eps| with 2 decimals in Tables 7.14-7.19 (0.00 means < 0.005 %).

Run:  python benchmarks/thesis_tables.py        (about 10 s)
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import test_verification_thesis as tv  # noqa: E402  (the scenarios and the thesis' numbers)

from shipid.engine.analytic import THESIS_CASES  # noqa: E402
from shipid.engine.regression import solve_equation  # noqa: E402


def head(title: str) -> None:
    print(f"\n{'=' * 100}\n{title}\n{'=' * 100}")


def table(header, rows) -> None:
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(header)]
    line = lambda cells: "| " + " | ".join(str(c).rjust(w) for c, w in zip(cells, widths)) + " |"
    print(line(header))
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print(line(r))


def g(x, p=6) -> str:
    return f"{x:.{p}g}"


def pct(x) -> str:
    return f"{x:+.4g}"


# ------------------------------------------------------------------------------------------------
def section_5_3() -> None:
    head("§5.3 Global error of u at t = 4000 s (eq. 5.47) and observed order (Table 5.1 cases, Fig. 5.5)")
    for method, steps in (("rk4", tv.RK4_STEPS), ("euler", tv.EULER_STEPS)):
        rows = []
        for c in (1, 2, 3, 4):
            e = tv.integration_errors(c, method)
            p = tv.observed_orders(e)
            rows.append([c] + [f"{x:.3e}" for x in e] + [" ".join(f"{q:.3f}" for q in p)])
        print(f"\n{method.upper()} (thesis: RK4 O(dt^4), Euler O(dt); Euler 'fluctuates' in cases 2, 4)")
        table(["case"] + [f"dt={s:g} s" for s in steps] + ["orders p"], rows)


def section_7_3() -> None:
    head("§7.3 SVD on the analytic data: A = [u', u], b = m u' - F (4001 points on [0, 4000] s)")
    rows = []
    for c, case in THESIS_CASES.items():
        t = np.linspace(0.0, tv.DURATION, 4001)
        res = solve_equation("X", np.column_stack([case.udot(t), case.u(t)]),
                             case.m * case.udot(t) - case.force(t), ["Xudot", "Xu"])
        rows.append([c, g(res.values[0], 12), f"{tv.rel_err(res.values[0], case.Xudot):.1e}",
                     g(res.values[1], 12), f"{tv.rel_err(res.values[1], case.Xu):.1e}",
                     f"{res.condition_number:.3g}"])
    table(["case", "Xudot", "eps %", "Xu", "eps %", "cond (scaled)"], rows)
    print("thesis: 'the found values of Xudot and Xu indeed match the input values'")


def section_7_5() -> None:
    head("§7.5 Straight sailing, sets of Table 7.6, case-4 forces, u0 = 7.9739 m/s, 4000 s")
    for h, ref_c, ref_e, name in ((1.0, tv.THESIS_7_7, tv.THESIS_7_8, "Tables 7.7 / 7.8 (h = 1 s)"),
                                  (10.0, tv.THESIS_7_9, tv.THESIS_7_10, "Tables 7.9 / 7.10 (h = 10 s)")):
        print(f"\n{name}")
        rows = []
        for s, true in tv.TABLE_7_6.items():
            c = tv.straight_fit(s, h).coefficient_dict
            ne = tv.straight_fit(s, h, edges=False).coefficient_dict
            for k in true:
                rows.append([s, k, g(true[k]), f"{c[k]:.2f}", f"{ref_c[s][k]:.2f}",
                             pct(tv.rel_err(c[k], true[k])), pct(ref_e[s][k]),
                             pct(tv.rel_err(ne[k], true[k]))])
        table(["set", "coef", "input", "ours", "thesis", "eps % ours", "eps % thesis",
               "eps % ours, no edge rows"], rows)
    print("\nTables 7.11 (data set 1) / 7.12 (data set 2): larger fitted sets, h = 1 s")
    rows = []
    for data_set, ref in ((1, tv.THESIS_7_11), (2, tv.THESIS_7_12)):
        for fitted, names in tv.FIT_SETS.items():
            if fitted not in ref:
                continue
            c = tv.straight_fit(data_set, 1.0, names).coefficient_dict
            rows.append([data_set, fitted] + [f"{c[k]:.2f} ({ref[fitted][k]:.2f})" if k in c else "-"
                                              for k in ("Xudot", "Xu", "Xuu", "Xuuu")])
    table(["data set", "fitted set", "Xudot ours (thesis)", "Xu", "Xuu", "Xuuu"], rows)
    c = tv.straight_fit(1, 1.0, tv.FIT_SETS["Cubic"]).coefficient_dict
    print(f"(unrounded, set 1 cubic: Xuu = {c['Xuu']:.3g} kg/m, Xuuu = {c['Xuuu']:.3g} kg s/m^2)")


def _coef_table(true, results: dict, refs: dict) -> None:
    """results: label -> coefficient dict; refs: label -> thesis |eps| dict."""
    header = ["coef", "input"]
    for lab in results:
        header += [f"{lab} value", f"|eps| % {lab}"]
        if lab in refs:
            header.append("thesis |eps| %")
    rows = []
    for k, v in true.items():
        row = [k, g(v)]
        for lab, c in results.items():
            row += [g(c[k], 9), f"{abs(tv.rel_err(c[k], v)):.4g}"]
            if lab in refs:
                row.append(f"{refs[lab][k]:.2f}")
        rows.append(row)
    table(header, rows)


def _diagnostics(res, label) -> None:
    print(f"  SVD diagnostics, {label}:")
    for e in res.equations:
        print(f"    {e.equation}: singular values (scaled) {', '.join(f'{s:.3g}' for s in e.singular_values)};"
              f" cond scaled {e.condition_number:.3g}, unscaled {e.condition_number_unscaled:.3g}; "
              f"rank {e.rank}")


def section_7_6() -> None:
    head("§7.6.1 Uncoupled 3 DOF (Tables 7.13-7.15): r0 = 0.1 rad/s, N = 1e8 + 7e5 sin(0.01 t), X = Y = 0")
    u = tv.UNCOUPLED
    print("\nh = 1 s (Table 7.14); the dt columns re-simulate with a smaller RK4 step")
    _coef_table(u, {"dt1": tv.uncoupled_fit(1.0, 1.0).coefficient_dict,
                    "dt0.5": tv.uncoupled_fit(1.0, 0.5).coefficient_dict,
                    "dt0.25 no-edge": tv.uncoupled_fit(1.0, 0.25, edges=False).coefficient_dict},
                {"dt1": tv.THESIS_7_14})
    _diagnostics(tv.uncoupled_fit(1.0, 1.0), "dt = 1 s, h = 1 s")
    print("\nh = 10 s (Table 7.15)")
    _coef_table(u, {"h10": tv.uncoupled_fit(10.0).coefficient_dict}, {"h10": tv.THESIS_7_15})

    head("§7.6.2 Coupled 3 DOF (Tables 7.16, 7.17; 7.17 inputs corrected), Table 7.13 initial state,\n"
         "forces X = 1e7 + 7e6 sin, Y = 1e5 + 7e6 sin, N = 1e8 + 7e5 sin (thesis does not list them)")
    for t in ("7.16", "7.17"):
        true = tv.COUPLED[t]
        print(f"\nTable {t}: full track (the thesis' method) and without the 4 edge rows")
        _coef_table(true, {"full": tv.coupled_fit(t).coefficient_dict,
                           "no-edge": tv.coupled_fit(t, edges=False).coefficient_dict},
                    {"full": tv.THESIS_COUPLED[t], "no-edge": tv.THESIS_COUPLED[t]})
        share = tv.force_share(true, tv.coupled_track(t))
        print("  force share rms(X_i phi_i)/rms(sum): " + ", ".join(f"{k} {v:.1e}" for k, v in share.items()))
        _diagnostics(tv.coupled_fit(t), "full track")
        weak = tv.coupled_fit(t, rank=(("X", 4), ("Y", 4), ("N", 4)))
        for e in weak.equations:
            for un in e.unresolved:
                print(f"    weakest {e.equation} direction (rank forced to n-1): {un.combination}")
    print("\nWithout known surge/sway force (Table 7.13 forces), Table 7.17 set:")
    z = tv.coupled_fit("7.17", forces=tv.TABLE_7_13_FORCES)
    c = z.coefficient_dict
    print(f"  Xudot = {c['Xudot']:.6g}, Xvr = {c['Xvr']:.6g}, Yvdot = {c['Yvdot']:.6g}, "
          f"Yur = {c['Yur']:.6g} (m = {tv.SHIP.mass.m:.6g}); others: "
          + ", ".join(f"{k} {c[k]:.3g}" for k in ("Xuu", "Xvv", "Xrr", "Yuv", "Yuur", "Yvvr")))
    _diagnostics(z, "no X/Y force")
    d = tv.coupled_fit("7.17", forces=tv.TABLE_7_13_FORCES, rcond=1e-4)
    for e in d.equations:
        for un in e.unresolved:
            print(f"    rcond 1e-4, {e.equation}: {un.combination} -- {un.words}")


def section_7_7() -> None:
    head("§7.7 Two paths, Table 7.17 set: 3-DOF track + straight acceleration (case-4 surge force)")
    straight, seq = tv.sequential_fit()
    s = straight.coefficient_dict
    print(f"straight run alone: Xudot = {s['Xudot']:.2f} ({tv.rel_err(s['Xudot'], -1e5):+.4f} %), "
          f"Xuu = {s['Xuu']:.4f} ({tv.rel_err(s['Xuu'], -2e4):+.2e} %)")
    _coef_table(tv.COUPLED_7_17, {"single": tv.coupled_fit("7.17").coefficient_dict,
                                  "sequential": seq.coefficient_dict,
                                  "merged": tv.merged_fit().coefficient_dict},
                {"single": tv.THESIS_7_17, "sequential": tv.THESIS_7_18, "merged": tv.THESIS_7_19})


def section_j() -> None:
    head("Appendix J.1 Pure sway (Tables J.1-J.7): Y = 1e5 + 7e6 sin(0.01 t), v0 = 5 m/s")
    rows = []
    for s, true in tv.TABLE_J_3.items():
        c1, c10 = tv.sway_fit(s, 1.0).coefficient_dict, tv.sway_fit(s, 10.0).coefficient_dict
        for k in true:
            rows.append([s, k, g(true[k]), f"{c1[k]:.2f}", f"{tv.THESIS_J_4[s][k]:.2f}",
                         pct(tv.rel_err(c1[k], true[k])), pct(tv.THESIS_J_5[s][k]),
                         f"{c10[k]:.2f}", f"{tv.THESIS_J_6[s][k]:.2f}", pct(tv.rel_err(c10[k], true[k]))])
    table(["set", "coef", "input", "h=1 ours", "J.4", "eps % ours", "J.5", "h=10 ours", "J.6",
           "eps % ours (J.7 misprinted)"], rows)
    head("Appendix J.2 Pure yaw (Tables J.8-J.14): N = 1e8 + 7e5 sin(0.01 t), r0 = 0.01 rad/s")
    rows = []
    for s, true in tv.TABLE_J_10.items():
        c1, c10 = tv.yaw_fit(s, 1.0).coefficient_dict, tv.yaw_fit(s, 10.0).coefficient_dict
        for k in true:
            rows.append([s, k, g(true[k]), f"{c1[k]:.2f}", f"{tv.THESIS_J_11[s][k]:.2f}",
                         f"{tv.rel_err(c1[k], true[k]):+.4e}", f"{tv.THESIS_J_12[s][k]:+.4e}",
                         f"{c10[k]:.2f}", f"{tv.THESIS_J_13[s][k]:.2f}",
                         pct(tv.rel_err(c10[k], true[k])), pct(tv.THESIS_J_14[s][k])])
    table(["set", "coef", "input", "h=1 ours", "J.11", "eps % ours", "J.12", "h=10 ours", "J.13",
           "eps % ours", "J.14"], rows)


def main() -> None:
    section_5_3()
    section_7_3()
    section_7_5()
    section_7_6()
    section_7_7()
    section_j()


if __name__ == "__main__":
    main()
