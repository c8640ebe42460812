"""The state envelope of a fit's data, and where a prediction leaves it (an extrapolation guard).

A polynomial hull model fitted to zig-zags knows the drift angles, yaw rates and speeds those
zig-zags reached; a 35 deg turning circle may go far beyond (KVLCC2: 19 deg drift in the turn,
below 8 deg in its 10/10 zig-zags), and a cubic fitted inside may do anything outside.  Each fit records the
envelope of its regression rows: drift angle beta = atan2(-v, u) (deg), non-dimensional yaw rate
r' = r L / U, speed ratio U / U_0 (U_0 the ship file's approach speed) and rudder angle (deg), each
as the 0.5 % .. 99.5 % quantile range (robust to single noisy samples).  `excursions` tells where a
simulated track leaves it, for how long and by how much (docs/identification.md#extrapolation).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import columns as C

#: quantity -> (label, unit)
QUANTITIES = {"drift_deg": ("drift angle", "deg"), "yaw_rate_nd": ("yaw rate r'", ""),
              "speed_ratio": ("speed U/U0", ""), "rudder_deg": ("rudder angle", "deg")}
QUANTILE = 0.005


def _states(df, ship) -> dict:
    u, v, r = (np.asarray(df[c], float) for c in (C.U, C.V, C.R))
    U = np.maximum(np.hypot(u, v), 1e-9)
    out = {"drift_deg": np.degrees(np.arctan2(-v, u)), "yaw_rate_nd": r * ship.L / U,
           "speed_ratio": U / ship.approach_speed}
    if C.DELTA in df:
        out["rudder_deg"] = np.degrees(np.asarray(df[C.DELTA], float))
    return out


def envelope(data, ship) -> dict:
    """{quantity: (low, high)} of the regression rows (module docstring)."""
    out = {}
    for k, a in _states(data, ship).items():
        a = a[np.isfinite(a)]
        if a.size:
            out[k] = (float(np.quantile(a, QUANTILE)), float(np.quantile(a, 1 - QUANTILE)))
    return out


@dataclass(frozen=True)
class Excursion:
    t_start: float          # s
    t_end: float            # s
    quantities: tuple       # names of QUANTITIES outside their range
    worst: tuple            # ((quantity, value, limit), ...) the largest excess of each

    def words(self) -> str:
        parts = []
        for q, val, lim in self.worst:
            label, unit = QUANTITIES[q]
            parts.append(f"{label} {val:.3g}{(' ' + unit) if unit else ''} (fitted to {lim:.3g})")
        return f"t {self.t_start:.1f}-{self.t_end:.1f} s: " + ", ".join(parts)


def excursions(track, ship, env: dict, margin: float = 0.05) -> list[Excursion]:
    """Segments of a simulated track outside the envelope `env` (widened by `margin` of each
    range, at least 0.5 deg for angles), in track time."""
    if not env or len(track) < 2:
        return []
    df = track.data
    st = _states(df, ship)
    t = np.asarray(df[C.T], float)
    out_mask = np.zeros(len(t), bool)
    per = {}
    for q, (lo, hi) in env.items():
        if q not in st:
            continue
        pad = max(margin * (hi - lo), 0.5 if q.endswith("_deg") else 0.0)
        bad = (st[q] < lo - pad) | (st[q] > hi + pad)
        per[q] = (bad, lo, hi)
        out_mask |= bad
    segs = []
    idx = np.flatnonzero(out_mask)
    if not idx.size:
        return segs
    starts = [idx[0]] + [b for a, b in zip(idx[:-1], idx[1:]) if b != a + 1]
    ends = [a for a, b in zip(idx[:-1], idx[1:]) if b != a + 1] + [idx[-1]]
    for a, b in zip(starts, ends):
        qs, worst = [], []
        for q, (bad, lo, hi) in per.items():
            seg = bad[a:b + 1]
            if seg.any():
                vals = st[q][a:b + 1][seg]
                i = int(np.argmax(np.maximum(vals - hi, lo - vals)))
                qs.append(q)
                worst.append((q, float(vals[i]), float(hi if vals[i] > hi else lo)))
        segs.append(Excursion(float(t[a]), float(t[b]), tuple(qs), tuple(worst)))
    return segs


def summary(exits: list[Excursion], track) -> str:
    """One line for a warning: total time outside and the worst excesses."""
    if not exits:
        return ""
    t = track.data[C.T]
    span = float(t.iloc[-1] - t.iloc[0]) or 1.0
    total = sum(e.t_end - e.t_start for e in exits)
    worst = {}
    for e in exits:
        for q, val, lim in e.worst:
            if q not in worst or abs(val - lim) > abs(worst[q][0] - worst[q][1]):
                worst[q] = (val, lim)
    parts = []
    for q, (val, lim) in worst.items():
        label, unit = QUANTITIES[q]
        way = "up to" if val > lim else "down to"
        parts.append(f"{label} {way} {val:.3g}{(' ' + unit) if unit else ''} (fitted data: {lim:.3g})")
    name = getattr(getattr(track, "meta", None), "name", "") or ""
    what = f"the prediction {name!r}" if name else "the prediction"
    return (f"{what} leaves the fitted data's envelope for {total:.0f} s ({100 * total / span:.0f} % of the "
            f"run, {len(exits)} segment(s)): " + ", ".join(parts) + "; it is an extrapolation there")


def outside_fraction(track) -> float:
    """Share (0..1) of a guarded prediction's time outside the fitted envelope, from the exits its
    metadata records ('envelope_exits', engine/sim/predict.py); 0 when none are recorded."""
    exits = dict(track.meta.extra).get("envelope_exits") or []
    t = track.data[C.T]
    span = float(t.iloc[-1] - t.iloc[0]) if len(t) > 1 else 0.0
    if not exits or span <= 0:
        return 0.0
    return min(max(sum(e["t_end_s"] - e["t_start_s"] for e in exits) / span, 0.0), 1.0)


def as_json(exits: list[Excursion]) -> list:
    return [{"t_start_s": e.t_start, "t_end_s": e.t_end, "quantities": list(e.quantities),
             "worst": [{"quantity": q, "value": v, "limit": lim} for q, v, lim in e.worst]} for e in exits]


def is_finite_env(env) -> bool:
    return bool(env) and all(math.isfinite(a) and math.isfinite(b) for a, b in env.values())
