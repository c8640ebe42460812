"""Observed order of the Richardson differentiation formulas, like thesis Tables 7.2 and 7.3.

The analytic position x(t) of the straight-line cases 1-4 (thesis Table 5.1, eq. H.18; u0 =
7.9739 m/s) is sampled on [0, 4000 s] with step h and differentiated with engine.kinematics.  For
each h the order p follows from eq. 7.1, (Q(2h) - Q(4h)) / (Q(h) - Q(2h)) = 2^p, with Q the
numerical u (f') or u' (f'') at t = 0 (edge formulas 6.29, 6.30) or t = 2000 s (interior formulas
6.27, 6.28).  A negative ratio gives a complex p (aliasing or rounding noise), as in the thesis.

Run:  python benchmarks/richardson_orders.py        (about a second)
"""
from __future__ import annotations

import numpy as np

from shipid.engine.analytic import THESIS_CASES
from shipid.engine.kinematics import order_estimate, richardson_first, richardson_second

STEPS = [125.0 / 2 ** k for k in range(9)]          # 125 ... 0.4883 s

# thesis values (None: the thesis does not tabulate f'')
THESIS = {
    ("edge", 1): {  # Table 7.2
        1: [2.936, 2.973, 2.987, 2.994, 2.997, 2.999, 2.999, 3.000, 2.993],
        2: [-0.699, "0.943-4.532i", 2.906, 3.691, 3.785, 3.701, 3.549, 3.381, 3.239],
        3: [2.936, 2.973, 2.987, 2.994, 2.997, 2.999, 2.999, 3.001, 2.988],
        4: [-0.062, "1.033-4.532i", 2.905, 3.702, 3.805, 3.732, 3.588, 3.419, 3.265],
    },
    ("middle", 1): {  # Table 7.3
        1: [4.013, 4.003, 4.001, 4.000, 4.000, 3.993, 4.703, 1.059, -1.876],
        2: [0.163, 3.131, 3.787, 3.947, 3.987, 3.997, 3.999, 3.997, 4.083],
        3: [4.013, 4.003, 4.001, 4.000, 4.000, 3.993, 4.703, 1.059, -1.876],
        4: [0.185, 3.132, 3.787, 3.947, 3.987, 3.997, 3.999, 4.002, 3.977],
    },
}


def q(case, h, where, deriv):
    t = h * np.arange(int(round(4000.0 / h)) + 1)
    d = (richardson_first if deriv == 1 else richardson_second)(case.x(t), h)
    return d[0] if where == "edge" else d[int(round(2000.0 / h))]


def exact(case, where, deriv):
    t = 0.0 if where == "edge" else 2000.0
    return float(case.u(t) if deriv == 1 else case.udot(t))


def fmt(p) -> str:
    p = complex(p)
    if abs(p.imag) < 1e-12:
        return f"{p.real:7.3f}"
    return f"{p.real:.3f}{p.imag:+.3f}i"


def table(where: str, deriv: int) -> None:
    formula = {("edge", 1): "6.29", ("middle", 1): "6.27", ("edge", 2): "6.30",
               ("middle", 2): "6.28"}[(where, deriv)]
    t_at = "t = 0" if where == "edge" else "t = 2000 s"
    name = "f'" if deriv == 1 else "f''"
    ref = THESIS.get((where, deriv))
    tag = {("edge", 1): " (thesis Table 7.2 in brackets)",
           ("middle", 1): " (thesis Table 7.3 in brackets)"}.get((where, deriv), "")
    print(f"\n{name} at {t_at}, eq. {formula}: observed order p{tag}")
    print(f"{'h [s]':>9} " + " ".join(f"{'case ' + str(c):>26}" for c in THESIS_CASES))
    for i, h in enumerate(STEPS):
        cells = []
        for c, case in THESIS_CASES.items():
            p = order_estimate(q(case, h, where, deriv), q(case, 2 * h, where, deriv),
                               q(case, 4 * h, where, deriv))
            cell = fmt(p)
            if ref is not None:
                r = ref[c][i]
                cell += f" [{r if isinstance(r, str) else format(r, '.3f')}]"
            cells.append(f"{cell:>26}")
        print(f"{h:9.4f} " + " ".join(cells))
    print(f"{'':9} |Q(h) - exact| at the smallest and largest h:")
    for c, case in THESIS_CASES.items():
        e = [abs(q(case, h, where, deriv) - exact(case, where, deriv)) for h in (STEPS[0], STEPS[-1])]
        print(f"{'':9}   case {c}: {e[0]:.3e} (h = {STEPS[0]:g} s)  {e[1]:.3e} (h = {STEPS[-1]:g} s)")


def main() -> None:
    print("Richardson differentiation orders on the analytic straight-line cases (thesis §7.2)")
    for where, deriv in (("edge", 1), ("middle", 1), ("edge", 2), ("middle", 2)):
        table(where, deriv)
    print("\nTaylor expansion: 6.27, 6.28 -> p = 4; 6.29 -> p = 3; 6.30 -> p = 2 (the thesis says 3).")


if __name__ == "__main__":
    main()
