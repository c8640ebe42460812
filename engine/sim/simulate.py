"""Simulating a manoeuvre: the IMO manoeuvres and schedules as controller settings for the kernel's
fixed-step integrator (RK4, explicit Euler; engine/sim/kernel.py), and the simulated track.

A *model* is an `MMGModel` (the ship file's reference) or a `FittedModel` (a coefficient set).
The rudder is a state moving at the steering-gear rate towards its command; within a step it
follows the exact rate-limited ramp.  Zig-zag rudder reversals are located inside the step (cubic
Hermite interpolation of the heading) so the result converges with the integrator's order instead
of being limited by the step size (docs/manoeuvres.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import columns as C
from ..errors import InputError
from ..ship import Ship
from ..track import Track, TrackMeta
from . import kernel as K
from .models import FittedModel, MMGModel, trim_rps

# ------------------------------------------------------------------------------ manoeuvres

@dataclass(frozen=True)
class TurningCircle:
    rudder_deg: float = 35.0
    side: str = "starboard"
    stop_heading_deg: float = 720.0   # stop after this heading change (unless duration is given)


@dataclass(frozen=True)
class ZigZag:
    rudder_deg: float = 10.0
    switch_deg: float | None = None   # heading change that triggers a reversal (default = rudder_deg)
    first: str = "starboard"
    reversals: int = 5                # stop at this reversal (unless duration is given)
    late_deg: tuple = ()              # per reversal: how far past the switching heading the rudder is
                                      # reversed (a measured execution; the last value holds on; deg >= 0)


@dataclass(frozen=True)
class Acceleration:
    start_speed: float | None = None  # m/s, steady straight start (default half the approach speed)


@dataclass(frozen=True)
class Schedule:
    """User schedule: rudder angle (rad) and rps given as time series (linear interpolation)."""
    t: tuple
    delta: tuple
    n: tuple
    rate_limited: bool = False  # True: the schedule is a rudder *command* passed through the steering gear


def _check_side(side: str, what: str) -> int:
    if side not in ("starboard", "port"):
        raise InputError(f"{what} must be 'starboard' or 'port', got {side!r}")
    return 1 if side == "starboard" else -1


def _check_rudder(deg: float, what="rudder") -> None:
    if not (isinstance(deg, (int, float)) and math.isfinite(deg) and -90.0 < deg < 90.0):
        raise InputError(f"{what} angle must lie within +-90 deg, got {deg}")
    if deg < 0:
        raise InputError(f"{what} angle is a magnitude in deg, got {deg}; choose the direction with the side "
                         f"(turning) or the first rudder direction (zig-zag)")


#: the standard manoeuvres by name (`standard_manoeuvre`)
MANOEUVRES = ("turning", "zigzag", "acceleration")


def standard_manoeuvre(kind: str, *, rudder_deg: float | None = None, heading_deg: float | None = None,
                       side: str = "starboard", start_speed: float | None = None):
    """A standard manoeuvre by name: 'turning' (rudder default 35 deg), 'zigzag' (rudder default
    10 deg, switching heading default = rudder), 'acceleration' (start speed in m/s, default half
    the approach speed).  side: turning side, or the first rudder direction of a zig-zag."""
    if kind not in MANOEUVRES:
        raise InputError(f"manoeuvre must be one of {', '.join(MANOEUVRES)}, got {kind!r}")
    if rudder_deg is not None:
        _check_rudder(rudder_deg)
    if kind == "turning":
        return TurningCircle(rudder_deg=35.0 if rudder_deg is None else rudder_deg, side=side)
    if kind == "zigzag":
        return ZigZag(rudder_deg=10.0 if rudder_deg is None else rudder_deg, switch_deg=heading_deg, first=side)
    return Acceleration(start_speed=start_speed)


# ------------------------------------------------------------------------------ results

@dataclass(frozen=True, repr=False)
class SimResult:
    """A simulated manoeuvre: the track, and whether (and why) the model diverged."""
    track: Track
    diverged: bool = False
    reason: str = ""          # why the run stopped early
    t_stop: float | None = None

    def to_frame(self):
        """The simulated track's data (SI columns, engine/columns.py)."""
        return self.track.to_frame()

    def __repr__(self) -> str:
        state = f"diverged: {self.reason}" if self.diverged else "completed"
        return f"SimResult({self.track!r}, {state})"


# ------------------------------------------------------------------------------ integration

def _divergence_reason(code: int, t_stop: float, dt: float, last, U_ref: float) -> str:
    """Message for a stopped run: the limit crossed and the last plausible state (the blown-up value
    itself, often 1e50 after one step of an unstable set, tells the user nothing)."""
    why = {1: "the state became non-finite",
           2: f"the speed exceeded 3x the approach speed ({3 * U_ref:.3g} m/s)",
           3: f"the sway velocity exceeded 1.5x the approach speed ({1.5 * U_ref:.3g} m/s)"}[code]
    x, y, psi, u, v, r = last
    return (f"diverged at t = {t_stop:.1f} s: {why} within one step; last state at t = {t_stop - dt:.1f} s: "
            f"u {u:.3g} m/s, v {v:.3g} m/s, r {math.degrees(r):.3g} deg/s")


@dataclass(frozen=True)
class _LoopSpec:
    state0: tuple
    delta0: float
    delta_cmd: float
    rps: float
    sign: int
    amp: float
    switch: float | None
    late: tuple
    stop_heading: float | None
    max_rev: int
    t_sched: np.ndarray | None
    d_sched: np.ndarray | None
    n_sched: np.ndarray | None
    rate_limited: bool
    rate: float
    dt: float
    n_steps: int
    t0_s: float
    U_ref: float
    method: str


def _kernel_model(model):
    if not isinstance(model, (MMGModel, FittedModel)):
        raise InputError(f"cannot simulate a {type(model).__name__}: give an MMGModel or a FittedModel")
    return model.kernel_model()


def _integrate(model, sp: _LoopSpec):
    """Run the kernel's integration loop (engine/sim/kernel.py `run`) for one manoeuvre."""
    z = np.zeros(2)
    ts = sp.t_sched if sp.t_sched is not None else z
    ds = sp.d_sched if sp.d_sched is not None else z
    nsch = sp.n_sched if sp.n_sched is not None else z
    states, deltas, nvals, rows, rev, n_rev, code, value = K.run(
        _kernel_model(model), sp.method == "euler", np.array(sp.state0, float), float(sp.delta0),
        float(sp.delta_cmd), float(sp.rps), float(sp.sign), float(sp.amp),
        float(sp.switch) if sp.switch is not None else -1.0, np.array(sp.late or (0.0,), float),
        float(sp.stop_heading) if sp.stop_heading is not None else -1.0, int(sp.max_rev), ts, ds, nsch,
        1 if sp.t_sched is not None else 0, sp.rate_limited, float(sp.rate), float(sp.dt), int(sp.n_steps),
        float(sp.t0_s), float(sp.U_ref))
    reason, t_stop = "", None
    if code:
        t_stop = sp.t0_s + rows * sp.dt
        reason = _divergence_reason(int(code), t_stop, sp.dt, tuple(states[rows - 1]), sp.U_ref)
    return states[:rows], deltas[:rows], nvals[:rows], [float(x) for x in rev[:n_rev]], reason, t_stop


def simulate(ship: Ship, manoeuvre, *, model=None, speed: float | None = None, rps: float | None = None,
             duration: float | None = None, dt: float | None = None, method: str = "rk4",
             name: str | None = None, initial: tuple | None = None, rudder_rate: float | None = None) -> SimResult:
    """Simulate a manoeuvre from a steady straight approach.

    ship: parameters (rudder rate, approach speed); model: force model (default the ship's MMG model);
    speed: approach speed in m/s (default ship.approach_speed); rps: propeller rps (default: trimmed
    for a steady straight run at `speed` with the ship's MMG model); duration in s (default per
    manoeuvre); dt: fixed step in s (default `default_dt`, 2 s for KVLCC2 full scale); method 'rk4'|'euler';
    initial: optional start (u, v, r) or (x, y, psi, u, v, r) in m, rad, m/s, rad/s (default: at the
    origin heading north, straight at the speed); rudder_rate: steering-gear rate in rad/s (default the
    ship file's, e.g. a measured execution's).
    Output: SimResult with a track of t, x, y, psi, u, v, r, their derivatives, delta, n and the force
    components.  A diverging model stops with the time and reason (no NaN rows are returned).
    """
    if model is None:
        if ship.hull is None:
            raise InputError(f"ship '{ship.name}' has no [hull] section: the MMG reference model cannot "
                             f"simulate it (simulate a fitted coefficient set with `shipid predict`)")
        model = MMGModel(ship)
    if method not in ("rk4", "euler"):
        raise InputError(f"method must be 'rk4' or 'euler', got {method!r}")
    U0 = ship.approach_speed if speed is None else float(speed)
    if not (math.isfinite(U0) and U0 > 0):
        raise InputError(f"speed must be > 0 m/s, got {speed}")
    L = ship.L
    if dt is None:
        dt = default_dt(ship, U0)
    if not (math.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be > 0 s, got {dt}")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be > 0 s, got {duration}")
    if rps is None and not isinstance(manoeuvre, Schedule):   # a schedule brings its own rps
        rps = trim_rps(ship, U0) if ship.hull is not None else None
        if rps is None:
            raise InputError(f"ship '{ship.name}' has no reference hull model to trim rps: give rps")
    if rps is None:
        rps = 0.0
    if not (math.isfinite(rps) and rps >= 0):
        raise InputError(f"rps must be >= 0 (forward thrust only: the K_T polynomial is not a "
                         f"four-quadrant model), got {rps}")
    rate = ship.rudder.rate if rudder_rate is None else float(rudder_rate)
    if not (math.isfinite(rate) and rate > 0):
        raise InputError(f"rudder rate must be > 0 rad/s, got {rudder_rate}")
    u_init = U0
    extra = {}

    # controller state, closed over by the loop below
    sign = 1
    delta_cmd = 0.0
    switch = None
    late = ()
    stop_heading = None
    t_sched = None
    if isinstance(manoeuvre, TurningCircle):
        _check_rudder(manoeuvre.rudder_deg)
        sign = _check_side(manoeuvre.side, "side")
        delta_cmd = sign * math.radians(abs(manoeuvre.rudder_deg))
        stop_heading = math.radians(manoeuvre.stop_heading_deg)
        t_max = duration if duration is not None else 60.0 * L / U0
        kind = "turning"
        extra = {"rudder_deg": abs(manoeuvre.rudder_deg), "side": manoeuvre.side}
    elif isinstance(manoeuvre, ZigZag):
        _check_rudder(manoeuvre.rudder_deg)
        sign = _check_side(manoeuvre.first, "first")
        amp = math.radians(abs(manoeuvre.rudder_deg))
        sw = abs(manoeuvre.rudder_deg) if manoeuvre.switch_deg is None else abs(manoeuvre.switch_deg)
        if not 0 < sw < 180:
            raise InputError(f"switch heading must lie in (0, 180) deg, got {sw}")
        switch = math.radians(sw)
        late = tuple(float(x) for x in manoeuvre.late_deg)
        if not all(math.isfinite(x) and 0 <= x < 90 for x in late):
            raise InputError(f"late_deg (reversal past the switching heading) must be >= 0 deg each, got {late}")
        late = tuple(math.radians(x) for x in late)
        delta_cmd = sign * amp
        t_max = duration if duration is not None else 60.0 * L / U0
        kind = "zigzag"
        extra = {"rudder_deg": abs(manoeuvre.rudder_deg), "switch_deg": sw, "first": manoeuvre.first}
        if late:
            extra["late_deg"] = tuple(manoeuvre.late_deg)
    elif isinstance(manoeuvre, Acceleration):
        u_init = 0.5 * U0 if manoeuvre.start_speed is None else float(manoeuvre.start_speed)
        if not (math.isfinite(u_init) and u_init > 0):
            raise InputError(f"start speed must be > 0 m/s, got {manoeuvre.start_speed}")
        t_max = duration if duration is not None else 30.0 * L / U0
        kind = "acceleration"
        extra = {"start_speed_mps": u_init}
    elif isinstance(manoeuvre, Schedule):
        t_sched = np.asarray(manoeuvre.t, float)
        d_sched = np.asarray(manoeuvre.delta, float)
        n_sched = np.asarray(manoeuvre.n, float)
        if not (len(t_sched) == len(d_sched) == len(n_sched) >= 2) or np.any(np.diff(t_sched) <= 0):
            raise InputError("schedule needs >= 2 rows of increasing time with rudder and rps each")
        if np.any(np.abs(d_sched) >= math.pi / 2) or np.any(n_sched < 0) or not np.all(np.isfinite(d_sched)):
            raise InputError("schedule rudder must lie within +-90 deg and rps must be >= 0")
        t_max = duration if duration is not None else float(t_sched[-1] - t_sched[0])
        kind = "schedule"
        rps = float(n_sched[0])
        delta_cmd = float(d_sched[0])
    else:
        raise InputError(f"unknown manoeuvre {manoeuvre!r}")

    n_steps = int(round(t_max / dt))
    if n_steps < 1:
        raise InputError(f"duration {t_max} s is shorter than one step dt = {dt} s")
    if n_steps > 5_000_000:
        raise InputError(f"{n_steps} steps (duration / dt) is too many; increase dt")

    state = (0.0, 0.0, 0.0, u_init, 0.0, 0.0)
    if initial is not None:
        if len(initial) not in (3, 6) or not all(math.isfinite(float(a)) for a in initial):
            raise InputError("initial must be (u, v, r) or (x, y, psi, u, v, r), finite, in m, rad, m/s, "
                             f"rad/s; got {initial!r}")
        state = ((0.0, 0.0, 0.0) if len(initial) == 3 else ()) + tuple(float(a) for a in initial)
    spec = _LoopSpec(state0=state, delta0=0.0 if t_sched is None else delta_cmd, delta_cmd=delta_cmd, rps=rps,
                     sign=sign, amp=amp if switch is not None else 0.0, switch=switch, late=late,
                     stop_heading=stop_heading if duration is None else None,
                     max_rev=manoeuvre.reversals if (switch is not None and duration is None) else 0,
                     t_sched=t_sched, d_sched=None if t_sched is None else d_sched,
                     n_sched=None if t_sched is None else n_sched,
                     rate_limited=bool(getattr(manoeuvre, "rate_limited", False)), rate=rate, dt=dt,
                     n_steps=n_steps, t0_s=0.0 if t_sched is None else float(t_sched[0]),
                     U_ref=max(U0, u_init, math.hypot(state[3], state[4])), method=method)
    arr, deltas, ns, revs, reason, t_stop = _integrate(model, spec)
    if revs:
        extra["reversal_times_s"] = list(revs)
    t0_s = spec.t0_s
    cols = {C.T: np.arange(len(arr)) * dt + t0_s}
    cols.update(zip((C.X, C.Y, C.PSI, C.U, C.V, C.R), arr.T))
    cols[C.DELTA], cols[C.N_PROP] = deltas, ns
    cols.update(model_columns(cols, model))
    names = list(cols)
    df = pd.DataFrame(np.column_stack([cols[k] for k in names]), columns=names)  # one block: fast
    if "reversal_times_s" in extra:
        extra["reversal_times_s"] = tuple(round(x, 9) for x in extra["reversal_times_s"])
    extra.update({"dt_s": dt, "method": method, "approach_speed_mps": U0, "rps": rps,
                  "rudder_rate_degps": math.degrees(rate)})
    if reason:
        extra["diverged"] = reason
    if ship.source and not ship.source.startswith("preset:"):
        extra["ship_file"] = ship.source           # so the track finds its ship again (resolve_ship)
    meta = TrackMeta(name=name or f"{ship.name}_{kind}", ship=ship.name, scale=ship.scale, manoeuvre=kind,
                     source=f"shipid simulate ({type(model).__name__}, {method}, dt={dt:g} s)",
                     extra=tuple(sorted(extra.items())))
    return SimResult(track=Track(df, meta), diverged=bool(reason), reason=reason, t_stop=t_stop)


def default_dt(ship: Ship, speed: float | None = None) -> float:
    """Default fixed step: L/U/20 rounded down to 1, 2, 2.5 or 5 x 10^k s (2 s for KVLCC2 full scale,
    0.25 s for the L7 model).

    Measured on KVLCC2 (tests/test_simulate.py): halving it changes the tactical diameter by 5e-4 %
    and the zig-zag overshoots by < 0.004 deg; the position error against a dt/4 run is ~1e-4 L.
    """
    raw = ship.L / (ship.approach_speed if speed is None else speed) / 20.0
    k = math.floor(math.log10(raw))
    return max(m * 10.0 ** k for m in (1.0, 2.0, 2.5, 5.0) if m * 10.0 ** k <= raw * (1 + 1e-12))


def model_columns(track_cols, model) -> dict:
    """Accelerations and force components of `model` evaluated on a track's states (column arrays)."""
    u, v, r, d, n = (np.asarray(track_cols[c], float) for c in (C.U, C.V, C.R, C.DELTA, C.N_PROP))
    t = np.asarray(track_cols[C.T])
    acc, comp = model.evaluate(u, v, r, d, n, t)
    out = dict(zip((C.UDOT, C.VDOT, C.RDOT), acc))
    names = {"X_H": C.X_H, "X_P": C.X_P, "X_R": C.X_R, "Y_H": C.Y_H, "Y_R": C.Y_R, "N_H": C.N_H,
             "N_R": C.N_R, "thrust": C.THRUST}
    for k, v_ in comp.items():
        out[names.get(k, k)] = np.broadcast_to(v_, u.shape).astype(float)
    return out
