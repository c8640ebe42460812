"""Fixed-step integrators (RK4, explicit Euler) and manoeuvre controllers (IMO manoeuvres, schedules).

A *model* is anything with
    accelerations(u, v, r, delta, n, ops) -> (udot, vdot, rdot)   (floats, or arrays with ops=ARRAY)
    components(u, v, r, delta, n) -> dict of force-component arrays
(`mmg.MMGModel`, `model.FittedModel`).  The rudder is a state moving at the steering-gear rate
towards its command; within a step it follows the exact rate-limited ramp.  Zig-zag rudder
reversals are located inside the step (cubic Hermite interpolation of the heading) so the result
converges with the integrator's order instead of being limited by the step size.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .. import columns as C
from ..errors import InputError
from ..ship import Ship
from ..track import Track, TrackMeta
from .mmg import ARRAY, MATH, MMGModel, trim_rps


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
    if not (math.isfinite(deg) and -90.0 < deg < 90.0):
        raise InputError(f"{what} angle must lie within +-90 deg, got {deg}")


# ------------------------------------------------------------------------------ results

@dataclass(frozen=True)
class SimResult:
    track: Track
    diverged: bool = False
    reason: str = ""          # why the run stopped early
    t_stop: float | None = None


# ------------------------------------------------------------------------------ integration

def _ramp(d0: float, cmd: float, rate: float, tau: float) -> float:
    step = rate * tau
    diff = cmd - d0
    return cmd if abs(diff) <= step else d0 + math.copysign(step, diff)


def _deriv(model, t, s, delta, n):
    x, y, psi, u, v, r = s
    ud, vd, rd = model.accelerations(u, v, r, delta, n, MATH, t)
    c, sn = math.cos(psi), math.sin(psi)
    return (u * c - v * sn, u * sn + v * c, r, ud, vd, rd)


def _step(model, method, t, s, dt, dfun, n):
    """One step of length dt from time t; dfun(tau) is the rudder angle at t + tau, tau in [0, dt]."""
    if method == "euler":
        k1 = _deriv(model, t, s, dfun(0.0), n)
        return tuple(a + dt * b for a, b in zip(s, k1))
    h2 = 0.5 * dt
    k1 = _deriv(model, t, s, dfun(0.0), n)
    k2 = _deriv(model, t + h2, tuple(a + h2 * b for a, b in zip(s, k1)), dfun(h2), n)
    k3 = _deriv(model, t + h2, tuple(a + h2 * b for a, b in zip(s, k2)), dfun(h2), n)
    k4 = _deriv(model, t + dt, tuple(a + dt * b for a, b in zip(s, k3)), dfun(dt), n)
    return tuple(a + dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4))


def _hermite_root(g0, g1, dg0, dg1, dt):
    """Root in [0, dt] of the cubic Hermite interpolant of g (values and slopes at both ends)."""
    lo, hi = 0.0, dt
    for _ in range(60):  # bisection: robust, and cheap since it runs once per reversal
        tau = 0.5 * (lo + hi)
        s = tau / dt
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        g = h00 * g0 + h10 * dt * dg0 + h01 * g1 + h11 * dt * dg1
        if (g < 0) == (g0 < 0):
            lo = tau
        else:
            hi = tau
    return 0.5 * (lo + hi)


def _diverged(s, U_ref) -> int:
    """0 if the state is plausible; 1 non-finite, 2 speed > 3 U_ref, 3 |v| > 1.5 U_ref (as fastsim)."""
    x, y, psi, u, v, r = s
    if not all(math.isfinite(a) for a in s):
        return 1
    if math.hypot(u, v) > 3.0 * U_ref:
        return 2
    if abs(v) > 1.5 * U_ref:
        return 3
    return 0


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


def _loop_python(model, sp: _LoopSpec):
    """The integration loop in Python (any model object); engine/fastsim.py is its compiled twin."""
    state, delta, n_now = sp.state0, sp.delta0, sp.rps
    sign, delta_cmd, rate, dt, t0_s = sp.sign, sp.delta_cmd, sp.rate, sp.dt, sp.t0_s
    psi0 = state[2]
    rows, deltas, ns, revs = [state], [delta], [n_now], []
    reason, t_stop = "", None
    for k in range(sp.n_steps):
        t = k * dt
        if sp.t_sched is not None:
            n_now = float(np.interp(t0_s + t, sp.t_sched, sp.n_sched))
            if sp.rate_limited:
                cmd = float(np.interp(t0_s + t + dt, sp.t_sched, sp.d_sched))
                dfun = lambda tau, d0=delta, c=cmd: _ramp(d0, c, rate, tau)
            else:
                dfun = lambda tau, tt=t: float(np.interp(t0_s + tt + tau, sp.t_sched, sp.d_sched))
        else:
            dfun = lambda tau, d0=delta, c=delta_cmd: _ramp(d0, c, rate, tau)
        new = _step(model, sp.method, t0_s + t, state, dt, dfun, n_now)
        new_delta = dfun(dt)
        if sp.switch is not None:
            g0 = sign * (state[2] - psi0) - sp.switch
            g1 = sign * (new[2] - psi0) - sp.switch
            if g0 < 0 <= g1:
                # reversal inside this step: integrate to the crossing, reverse the command, go on
                tau = _hermite_root(g0, g1, sign * state[5], sign * new[5], dt)
                mid = _step(model, sp.method, t0_s + t, state, tau, dfun, n_now) if tau > 0 else state
                d_mid = dfun(tau)
                sign = -sign
                delta_cmd = sign * sp.amp
                dfun2 = lambda s_, d0=d_mid, c=delta_cmd: _ramp(d0, c, rate, s_)
                new = _step(model, sp.method, t0_s + t + tau, mid, dt - tau, dfun2, n_now) if dt - tau > 0 else mid
                new_delta = dfun2(dt - tau)
                revs.append(t + tau)
        code = _diverged(new, sp.U_ref)
        if code:
            t_stop = t0_s + t + dt
            reason = _divergence_reason(code, t_stop, dt, state, sp.U_ref)
            break
        state, delta = new, new_delta
        rows.append(state)
        deltas.append(delta)
        ns.append(n_now)
        if sp.stop_heading is not None and abs(state[2] - psi0) >= sp.stop_heading:
            break
        if sp.max_rev and len(revs) >= sp.max_rev:
            break
    return np.asarray(rows), np.asarray(deltas), np.asarray(ns), revs, reason, t_stop


def _fast_model(model):
    """Parameter arrays of `model` for the compiled loop, or None (run the Python loop)."""
    from . import fastsim
    from .model import FittedModel

    if not fastsim.AVAILABLE:
        return None
    if type(model) is MMGModel:
        P = fastsim.pack_ship(model.ship)
        if model.ship.hull is None:
            return None
        z = np.zeros(0)
        return (0, P, z, np.zeros(0, np.int64), np.zeros((0, 1), np.int64), np.eye(3), False,
                np.zeros(9))
    if type(model) is FittedModel and model.external is None:
        P = fastsim.pack_ship(model.ship)
        pc, peq, pf = model.term_arrays()
        ext = np.zeros(9)
        ext[8] = model.x_G
        return (1, P, pc, peq, pf, np.array(model.minv), bool(model.propeller_rudder), ext)
    return None


def _loop_fast(arrays, sp: _LoopSpec):
    from . import fastsim

    kind, P, pc, peq, pf, minv, pr, ext = arrays
    z = np.zeros(2)
    ts = sp.t_sched if sp.t_sched is not None else z
    ds = sp.d_sched if sp.d_sched is not None else z
    nsch = sp.n_sched if sp.n_sched is not None else z
    states, deltas, nvals, rows, rev, n_rev, code, value = fastsim.run(
        kind, P, pc, peq, pf, minv, pr, ext, sp.method == "euler", np.array(sp.state0, float), float(sp.delta0),
        float(sp.delta_cmd), float(sp.rps), float(sp.sign), float(sp.amp),
        float(sp.switch) if sp.switch is not None else -1.0,
        float(sp.stop_heading) if sp.stop_heading is not None else -1.0, int(sp.max_rev), ts, ds, nsch,
        1 if sp.t_sched is not None else 0, sp.rate_limited, float(sp.rate), float(sp.dt), int(sp.n_steps),
        float(sp.t0_s), float(sp.U_ref))
    reason, t_stop = "", None
    if code:
        t_stop = (rows - 1) * sp.dt + sp.dt
        t_stop = sp.t0_s + t_stop
        reason = _divergence_reason(int(code), t_stop, sp.dt, tuple(states[rows - 1]), sp.U_ref)
    return states[:rows], deltas[:rows], nvals[:rows], [float(x) for x in rev[:n_rev]], reason, t_stop


def simulate(ship: Ship, manoeuvre, *, model=None, speed: float | None = None, rps: float | None = None,
             duration: float | None = None, dt: float | None = None, method: str = "rk4",
             name: str | None = None, initial: tuple | None = None) -> SimResult:
    """Simulate a manoeuvre from a steady straight approach.

    ship: parameters (rudder rate, approach speed); model: force model (default the ship's MMG model);
    speed: approach speed in m/s (default ship.approach_speed); rps: propeller rps (default: trimmed
    for a steady straight run at `speed` with the ship's MMG model); duration in s (default per
    manoeuvre); dt: fixed step in s (default `default_dt`, 2 s for KVLCC2 full scale); method 'rk4'|'euler';
    initial: optional start (u, v, r) or (x, y, psi, u, v, r) in m, rad, m/s, rad/s (default: at the
    origin heading north, straight at the speed).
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
    rate = ship.rudder.rate
    u_init = U0
    extra = {}

    # controller state, closed over by the loop below
    sign = 1
    delta_cmd = 0.0
    switch = None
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
        delta_cmd = sign * amp
        t_max = duration if duration is not None else 60.0 * L / U0
        kind = "zigzag"
        extra = {"rudder_deg": abs(manoeuvre.rudder_deg), "switch_deg": sw, "first": manoeuvre.first}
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
                     sign=sign, amp=amp if switch is not None else 0.0, switch=switch,
                     stop_heading=stop_heading if duration is None else None,
                     max_rev=manoeuvre.reversals if (switch is not None and duration is None) else 0,
                     t_sched=t_sched, d_sched=None if t_sched is None else d_sched,
                     n_sched=None if t_sched is None else n_sched,
                     rate_limited=bool(getattr(manoeuvre, "rate_limited", False)), rate=rate, dt=dt,
                     n_steps=n_steps, t0_s=0.0 if t_sched is None else float(t_sched[0]),
                     U_ref=max(U0, u_init, math.hypot(state[3], state[4])), method=method)
    arrays = _fast_model(model)
    if arrays is not None:
        arr, deltas, ns, revs, reason, t_stop = _loop_fast(arrays, spec)
    else:
        arr, deltas, ns, revs, reason, t_stop = _loop_python(model, spec)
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
    extra.update({"dt_s": dt, "method": method, "approach_speed_mps": U0, "rps": rps})
    if reason:
        extra["diverged"] = reason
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
    if hasattr(model, "evaluate"):
        acc, comp = model.evaluate(u, v, r, d, n, t)
    else:
        acc, comp = model.accelerations(u, v, r, d, n, ARRAY, t), model.components(u, v, r, d, n)
    out = dict(zip((C.UDOT, C.VDOT, C.RDOT), acc))
    names = {"X_H": C.X_H, "X_P": C.X_P, "X_R": C.X_R, "Y_H": C.Y_H, "Y_R": C.Y_R, "N_H": C.N_H,
             "N_R": C.N_R, "thrust": C.THRUST}
    for k, v_ in comp.items():
        out[names.get(k, k)] = np.broadcast_to(v_, u.shape).astype(float)
    return out
