"""The condition a measured manoeuvre was run at, so that a prediction can be made at the same one.

A model test or trial is not run at the ship file's nominal condition: the approach speed, the
propeller rps (model tests run at the self-propulsion point of the *model*, e.g. 10.23 rps for
the SIMMAN KVLCC2 where the MMG trim gives 12.04), the steering-gear rate and how late the rudder
was reversed past the switching heading (0.6-1.5 deg on the HSVA zig-zags) all move the figures.
`measured_condition` reads them from the track:

* manoeuvre: turning circle or zig-zag and its rudder / switching angles (engine/metrics.py);
* approach speed: `metrics.approach_speed` (mean speed over the approach);
* rps: the median over the approach (before the execute), else over the whole run;
* rudder rate: the median slope of the rudder ramps (execute and reversals) between 20 % and 80 %
  of each ramp; the ship file's rate if no ramp has three samples in that band;
* late reversals: the heading change at each reversal start minus the switching heading (>= 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import columns as C
from .errors import InputError
from .metrics import heading_change, rudder_held_until, track_metrics
from .sim import TurningCircle, ZigZag
from .track import Track


@dataclass(frozen=True, repr=False)
class MeasuredCondition:
    track: str
    kind: str                     # 'turning' | 'zigzag'
    manoeuvre: object             # TurningCircle | ZigZag, with the measured angles and late reversals
    speed: float                  # m/s, approach
    rps: float                    # propeller rps
    rudder_rate: float | None     # rad/s, measured (None: not measurable, the ship file's is used)
    execute_time: float           # s, track time of the rudder execute
    notes: tuple = ()
    end_time: float | None = None  # s, track time the manoeuvre ends (a turn's rudder release)

    def describe(self) -> str:
        m = self.manoeuvre
        if self.kind == "zigzag":
            what = f"zig-zag {m.rudder_deg:.3g}/{m.switch_deg:.3g}, first to {m.first}"
            if any(m.late_deg):
                what += ", reversals " + ", ".join(f"{x:+.2f}" for x in m.late_deg) + " deg past the switch"
        else:
            what = f"turning circle {m.rudder_deg:.3g} deg to {m.side}"
        rate = "ship file's rudder rate" if self.rudder_rate is None else \
            f"rudder rate {math.degrees(self.rudder_rate):.3g} deg/s"
        return f"{what}; approach {self.speed:.4g} m/s, {self.rps:.4g} rps, {rate}"

    def __repr__(self) -> str:
        return f"MeasuredCondition('{self.track}': {self.describe()})"


def _ramp_slopes(t, d, starts, plateaus):
    """Slope (rad/s) of each rudder ramp between 20 % and 80 % of its travel."""
    out = []
    for k, t0 in enumerate(starts):
        old, new = plateaus[k], plateaus[k + 1]
        if abs(new - old) < math.radians(1.0):
            continue
        i0 = int(np.searchsorted(t, t0))
        f = (d - old) / (new - old)
        j = i0
        while j < len(t) - 1 and f[j] < 0.95:
            j += 1
        sel = np.arange(max(i0 - 1, 0), j + 1)
        sel = sel[(f[sel] >= 0.2) & (f[sel] <= 0.8)]
        if sel.size >= 3:
            out.append(abs(float(np.polyfit(t[sel], d[sel], 1)[0])))
    return out


def measured_condition(track: Track, ship) -> MeasuredCondition:
    """The condition the track was run at (module docstring); InputError if it is neither a turning
    circle nor a zig-zag, or lacks rudder or rps."""
    df = track.data
    for col in (C.T, C.DELTA, C.N_PROP, C.X, C.Y, C.PSI):
        if col not in df.columns:
            raise InputError(f"track '{track.name}' has no column '{col}': the measured condition needs it")
    m = track_metrics(track, ship.L)
    kind = m.get("manoeuvre")
    if kind not in ("turning", "zigzag"):
        raise InputError(f"track '{track.name}': no turning circle or zig-zag found in its rudder signal "
                         "(a replay of its rudder and rps needs no condition)")
    t, d, n = (df[c].to_numpy(float) for c in (C.T, C.DELTA, C.N_PROP))
    te = float(m["execute_time_s"])
    approach = t < te
    rps = float(np.median(n[approach])) if approach.sum() >= 3 else float(np.median(n))
    speed = float(m["speed_mps"])
    notes = []
    if approach.sum() < 3:
        notes.append("the track starts at the execute: rps is the run's median")
    t_end = float(t[-1])
    if kind == "turning":
        d0 = float(np.median(d[approach])) if approach.sum() >= 3 else 0.0
        # the rudder angle held in the turn: a turning circle that ends in a pull-out (rudder back
        # to midships) holds it only up to the release
        held = rudder_held_until(d, d0, int(np.searchsorted(t, te)))
        t_end = float(t[held])
        if held < len(t) - 1:
            notes.append(f"rudder returned {t_end - te:.1f} s after the execute (pull-out): the turn is "
                         "predicted up to there")
        after = (t > te + 0.5 * (t_end - te)) & (t <= t_end)
        amp = float(np.median(np.abs(d[after] - d0)))
        man = TurningCircle(rudder_deg=math.degrees(amp), side=m["side"])
        slopes = _ramp_slopes(t, d, [te], [d0, d0 + math.copysign(amp, float(np.median(d[after]) - d0))])
    else:
        rev = list(m.get("reversal_times_s") or ())
        sw = float(m["switch_deg"])
        psi = np.degrees(heading_change(df))
        sign = 1.0 if m["first_direction"] == "starboard" else -1.0
        late = []
        for k, tr in enumerate(rev):
            hc = sign * (-1) ** k * float(np.interp(tr, t, psi))
            late.append(max(hc - sw, 0.0))
        man = ZigZag(rudder_deg=float(m["rudder_deg"]), switch_deg=sw, first=m["first_direction"],
                     late_deg=tuple(round(x, 4) for x in late))
        amp = math.radians(float(m["rudder_deg"]))
        d0 = float(np.median(d[approach])) if approach.sum() >= 3 else 0.0
        plateaus = [d0] + [d0 + sign * (-1) ** k * amp for k in range(len(rev) + 1)]
        slopes = _ramp_slopes(t, d, [te] + rev, plateaus)
    rate = float(np.median(slopes)) if slopes else None
    if rate is None:
        notes.append("no rudder ramp resolved by three samples: the ship file's rudder rate is used")
    return MeasuredCondition(track.name, kind, man, speed, rps, rate, te, tuple(notes), t_end)


def predict_like(result, track: Track, ship, *, dt: float | None = None, name: str | None = None):
    """Predict the track's manoeuvre with a fitted set at the track's measured condition (speed,
    rps, rudder rate, late reversals); returns (SimResult, MeasuredCondition).  The prediction starts
    from a steady approach with the execute at t = 0 (engine/validate.py places it on the track)."""
    from .sim import predict

    cond = measured_condition(track, ship)
    res = predict(result, ship, cond.manoeuvre, speed=cond.speed, rps=cond.rps, rudder_rate=cond.rudder_rate,
                  dt=dt, name=name or f"{track.name}_like")
    return res, cond
