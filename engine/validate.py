"""Validation of a coefficient set against measured tracks: for each track, the prediction at its
measured condition (engine/condition.py) and a replay of its measured rudder and rps, compared with
the measurement -- IMO figures side by side and RMS errors of psi, r, u, v and position.

Alignment: the prediction starts from a steady approach at the measured speed and rps with the
rudder execute at t = 0; it is shifted to the measured execute time and rotated and translated onto
the measured heading and position at the execute, and runs as long as the measurement after it.
The replay starts from the track's first pose and velocities and covers the whole track.  RMS
errors are taken at the measured samples inside the simulated time span.  A track at another
scale than the ship is Froude-scaled to the ship's scale first (angles and lengths in L are scale
free) and says so.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from . import columns as C
from .errors import InputError
from .track import Track

#: RMS errors reported, with units
RMS_KEYS = (("psi_deg", "deg"), ("r_degps", "deg/s"), ("u_mps", "m/s"), ("v_mps", "m/s"), ("position_m", "m"),
            ("position_L", "L"))
#: tolerance keys: what they bound and how
TOLERANCE_KEYS = {
    "overshoot": ("deg", "largest |predicted - measured| overshoot angle"),
    "advance": ("%", "relative advance error"), "transfer": ("%", "relative transfer error"),
    "td": ("%", "relative tactical diameter error"),
    "psi_rms": ("deg", "RMS heading error of the prediction"), "position_rms": ("L", "RMS position error / L"),
}


@dataclass(frozen=True)
class RunComparison:
    label: str                      # 'prediction' (at the measured condition) | 'replay'
    track: Track | None             # the simulated track on the measurement's time base and frame
    figures: dict                   # IMO figures (engine/metrics.py)
    rms: dict                       # RMS_KEYS -> value
    diverged: bool = False
    reason: str = ""


@dataclass(frozen=True)
class TrackValidation:
    track: str
    kind: str
    condition: str                  # the measured condition, in words
    measured: dict                  # IMO figures of the measurement
    runs: tuple                     # RunComparison, ...
    notes: tuple = ()
    measured_track: Track | None = field(default=None, repr=False)

    def run(self, label: str) -> RunComparison | None:
        return next((r for r in self.runs if r.label == label), None)

    def to_dict(self) -> dict:
        return {"track": self.track, "manoeuvre": self.kind, "condition": self.condition, "measured": self.measured,
                **{r.label: {"figures": r.figures, "rms": r.rms, "diverged": r.diverged, "reason": r.reason,
                             "envelope_exits": r.track.meta.get("envelope_exits", []) if r.track is not None else [],
                             "outside_envelope": _outside(r)}
                   for r in self.runs}, "notes": list(self.notes)}


def _outside(run) -> float | None:
    """Share (0..1) of a run's time outside the fitted envelope; None without a track or a recorded
    envelope (a coefficient file from before envelopes were recorded)."""
    from .envelope import outside_fraction

    if run.track is None or "envelope_exits" not in dict(run.track.meta.extra):
        return None
    return outside_fraction(run.track)


def _figure_rows(kind: str, meas: dict, runs) -> list:
    """[(label, unit, measured, [value per run])] for the printed table."""
    rows = []
    if kind == "zigzag":
        n = max([len(meas.get("overshoot_deg") or [])] + [len(r.figures.get("overshoot_deg") or []) for r in runs])
        for k in range(min(n, 4)):
            def pick(f, key, k=k):
                v = f.get(key) or []
                return v[k] if k < len(v) else None
            rows.append((f"overshoot {k + 1}", "deg", pick(meas, "overshoot_deg"),
                         [pick(r.figures, "overshoot_deg") for r in runs]))
            rows.append((f"overshoot {k + 1} time", "s", pick(meas, "overshoot_time_s"),
                         [pick(r.figures, "overshoot_time_s") for r in runs]))
    else:
        for key, lab in (("advance_L", "advance"), ("transfer_L", "transfer"), ("tactical_diameter_L", "tactical diameter")):
            rows.append((lab, "L", meas.get(key), [r.figures.get(key) for r in runs]))
    return rows


def _fmt(v, unit):
    if v is None:
        return "-"
    return f"{v:.3f}" if unit == "L" else f"{v:.2f}"


@dataclass(frozen=True)
class Validation:
    coefficients: str
    ship: str
    tracks: tuple                   # TrackValidation, ...

    def to_dict(self) -> dict:
        return {"coefficients": self.coefficients, "ship": self.ship, "tracks": [t.to_dict() for t in self.tracks]}

    def table(self) -> str:
        """The side-by-side text the CLI prints."""
        lines = [f"validation of '{self.coefficients}' (ship '{self.ship}') on {len(self.tracks)} track(s)"]
        for tv in self.tracks:
            lines.append(f"\n{tv.track}: {tv.condition}")
            for note in tv.notes:
                lines.append(f"  note: {note}")
            labels = [r.label for r in tv.runs]
            lines.append(f"  {'':<22} {'measured':>10} " + " ".join(f"{lab:>18}" for lab in labels))
            for lab, unit, mv, vals in _figure_rows(tv.kind, tv.measured, tv.runs):
                cells = []
                for v in vals:
                    if v is None:
                        cells.append(f"{'-':>18}")
                    elif mv is None:
                        cells.append(f"{_fmt(v, unit):>18}")
                    else:
                        diff = f"{v - mv:+.2f}" if unit != "L" else f"{100 * (v / mv - 1):+.1f}%"
                        cells.append(f"{_fmt(v, unit) + ' (' + diff + ')':>18}")
                lines.append(f"  {lab + ' (' + unit + ')':<22} {_fmt(mv, unit):>10} " + " ".join(cells))
            for key, unit in RMS_KEYS:
                cells = [f"{'-' if r.diverged else format(r.rms.get(key, float('nan')), '.4g'):>18}" for r in tv.runs]
                lines.append(f"  {'RMS ' + key.rsplit('_', 1)[0] + ' (' + unit + ')':<22} {'':>10} " + " ".join(cells))
            shares = [_outside(r) for r in tv.runs]
            if any(x is not None for x in shares):   # where the run extrapolates beyond the fitted data
                cells = [f"{'-' if x is None else format(100 * x, '.0f'):>18}" for x in shares]
                lines.append(f"  {'outside envelope (%)':<22} {'':>10} " + " ".join(cells))
            for r in tv.runs:
                if r.diverged:
                    lines.append(f"  {r.label} {r.reason}")
        return "\n".join(lines)

    def exceeded(self, tolerance: dict) -> list[str]:
        """The tolerance bounds (TOLERANCE_KEYS) exceeded, in words (empty: all within)."""
        out = []
        for tv in self.tracks:
            pred = tv.run("prediction")
            if pred is None:
                continue
            if pred.diverged:
                out.append(f"{tv.track}: the prediction diverged")
                continue
            f, m = pred.figures, tv.measured
            if "overshoot" in tolerance and tv.kind == "zigzag":
                pairs = list(zip(m.get("overshoot_deg") or [], f.get("overshoot_deg") or []))
                worst = max((abs(a - b) for a, b in pairs), default=0.0)
                if worst > tolerance["overshoot"]:
                    out.append(f"{tv.track}: overshoot error {worst:.2f} deg > {tolerance['overshoot']:g} deg")
            for key, fig in (("advance", "advance_L"), ("transfer", "transfer_L"), ("td", "tactical_diameter_L")):
                if key in tolerance and tv.kind == "turning" and m.get(fig) and f.get(fig) is not None:
                    e = 100 * abs(f[fig] / m[fig] - 1)
                    if e > tolerance[key]:
                        out.append(f"{tv.track}: {key} error {e:.1f} % > {tolerance[key]:g} %")
            if "psi_rms" in tolerance and pred.rms.get("psi_deg", 0) > tolerance["psi_rms"]:
                out.append(f"{tv.track}: RMS heading error {pred.rms['psi_deg']:.2f} deg > {tolerance['psi_rms']:g} deg")
            if "position_rms" in tolerance and pred.rms.get("position_L", 0) > tolerance["position_rms"]:
                out.append(f"{tv.track}: RMS position error {pred.rms['position_L']:.3f} L > "
                           f"{tolerance['position_rms']:g} L")
        return out


def parse_tolerance(spec: str) -> dict:
    """'overshoot=1,td=5%,psi_rms=2' -> {'overshoot': 1.0, 'td': 5.0, 'psi_rms': 2.0} (units of TOLERANCE_KEYS)."""
    from .options import parse_number

    out = {}
    for part in [p for p in spec.split(",") if p.strip()]:
        key, _, val = part.partition("=")
        key = key.strip().lower()
        if key not in TOLERANCE_KEYS:
            raise InputError(f"--tolerance: unknown figure '{key}'; use " + ", ".join(
                f"{k} ({u}: {w})" for k, (u, w) in TOLERANCE_KEYS.items()))
        out[key] = parse_number(val.strip().rstrip("%"), f"--tolerance {key}", nonneg=True)
    if not out:
        raise InputError("--tolerance: give figure=value pairs, e.g. overshoot=1,td=5%")
    return out


# ------------------------------------------------------------------------------------------ work
def _kinematics(track: Track, ship) -> pd.DataFrame:
    """The measured u, v, r (track columns, else the smoothed or differentiated kinematics)."""
    df = track.data
    if all(c in df.columns for c in (C.U, C.V, C.R)):
        return df
    from .kinematics import track_kinematics
    from .kinematics.measured import measured_evidence
    from .regression import default_h

    h = default_h(ship, [track])
    if measured_evidence(track):
        from .kinematics.smoothing import smoothed_track_kinematics

        return smoothed_track_kinematics(track, h, "rts")
    return track_kinematics(track, h)


def _rms(meas: pd.DataFrame, sim: pd.DataFrame, L: float) -> dict:
    t = meas[C.T].to_numpy()
    ts = sim[C.T].to_numpy()
    sel = (t >= ts[0] - 1e-9) & (t <= ts[-1] + 1e-9)
    if sel.sum() < 2:
        return {k: float("nan") for k, _ in RMS_KEYS}
    t = t[sel]
    out = {}
    for key, col, k in (("psi_deg", C.PSI, 180 / math.pi), ("r_degps", C.R, 180 / math.pi), ("u_mps", C.U, 1.0),
                        ("v_mps", C.V, 1.0)):
        a = np.unwrap(meas[col].to_numpy()[sel]) if col == C.PSI else meas[col].to_numpy()[sel]
        b = np.interp(t, ts, np.unwrap(sim[col].to_numpy()) if col == C.PSI else sim[col].to_numpy())
        out[key] = float(np.sqrt(np.mean((a - b) ** 2))) * k
    dx = meas[C.X].to_numpy()[sel] - np.interp(t, ts, sim[C.X].to_numpy())
    dy = meas[C.Y].to_numpy()[sel] - np.interp(t, ts, sim[C.Y].to_numpy())
    out["position_m"] = float(np.sqrt(np.mean(dx * dx + dy * dy)))
    out["position_L"] = out["position_m"] / L
    return out


def _placed(track: Track, t_e: float, x_e: float, y_e: float, psi_e: float) -> Track:
    """A prediction (start at the origin heading north, execute at t = 0) moved onto the measurement."""
    df = track.data.copy()
    c, s = math.cos(psi_e), math.sin(psi_e)
    x, y = df[C.X].to_numpy(), df[C.Y].to_numpy()
    df[C.X], df[C.Y] = x_e + c * x - s * y, y_e + s * x + c * y
    df[C.PSI] = df[C.PSI] + psi_e
    df[C.T] = df[C.T] + t_e
    return Track(df, track.meta)


def validate_track(result, track: Track, ship, *, dt: float | None = None) -> TrackValidation:
    """Prediction at the track's measured condition and replay of its rudder and rps, compared."""
    from .condition import measured_condition
    from .metrics import heading_change, track_metrics
    from .sim import predict, replay
    from .track import froude_scale_track

    notes = []
    if track.meta.scale and abs(track.meta.scale / ship.scale - 1) > 1e-6:
        notes.append(f"track at scale 1:{track.meta.scale:g} Froude-scaled to the ship's 1:{ship.scale:g} "
                     "(angles and lengths in L are unchanged)")
        track = froude_scale_track(track, ship.scale, ship=ship.name)
    meas = _kinematics(track, ship)
    measured = track_metrics(track, ship.L)
    kind = measured.get("manoeuvre", "none")
    runs = []
    cond_words = f"{kind}; replay only"
    if kind in ("turning", "zigzag"):
        cond = measured_condition(track, ship)
        cond_words = cond.describe()
        notes += list(cond.notes)
        d = track.data
        t = d[C.T].to_numpy()
        t_e = cond.execute_time
        psi_u = np.unwrap(d[C.PSI].to_numpy())
        hc = heading_change(d)
        psi_e = float(np.interp(t_e, t, psi_u - hc))
        x_e, y_e = float(np.interp(t_e, t, d[C.X])), float(np.interp(t_e, t, d[C.Y]))
        res = predict(result, ship, cond.manoeuvre, speed=cond.speed, rps=cond.rps, rudder_rate=cond.rudder_rate,
                      duration=float((cond.end_time if cond.end_time is not None else t[-1]) - t_e), dt=dt,
                      name=f"{track.name}_predicted")
        placed = _placed(res.track, t_e, x_e, y_e, psi_e)
        figs = _figures(placed, ship, res)
        runs.append(RunComparison("prediction", placed, figs, _rms(meas, placed.data, ship.L), res.diverged, res.reason))
    res = replay(result, track, ship, dt=dt, name=f"{track.name}_replay")
    # the replay's figures with the measurement's manoeuvre, rudder and switching angles (its rudder
    # is the measured one; inferring them again from the replayed heading would not compare)
    keep = {k: measured[k] for k in ("rudder_deg", "switch_deg") if measured.get(k) is not None}
    rmeta = replace(res.track.meta, manoeuvre=kind if kind in ("turning", "zigzag") else res.track.meta.manoeuvre,
                    extra=tuple({**dict(res.track.meta.extra), **keep}.items()))
    rtrack = Track(res.track.data, rmeta)
    runs.append(RunComparison("replay", rtrack, _figures(rtrack, ship, res), _rms(meas, res.track.data, ship.L),
                              res.diverged, res.reason))
    return TrackValidation(track.name, kind, cond_words, measured, tuple(runs), tuple(notes), track)


def _figures(track: Track, ship, res) -> dict:
    from .metrics import track_metrics

    if res.diverged and len(track) < 3:
        return {}
    try:
        return track_metrics(track, ship.L)
    except (InputError, ValueError, IndexError) as e:
        return {"notes": [f"figures not available: {e}"]}


def validate(result, tracks, ship, *, dt: float | None = None, name: str = "") -> Validation:
    """`validate_track` for every track (all at the ship's scale or Froude-scaled to it)."""
    if not tracks:
        raise InputError("validate: no tracks given")
    items = tuple(validate_track(result, tr, ship, dt=dt) for tr in tracks)
    return Validation(name or getattr(result, "set_name", "coefficients"), ship.name, items)
