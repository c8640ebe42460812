"""Prediction with a fitted coefficient set: standard manoeuvres, and replays of a track's rudder and rps."""
from __future__ import annotations

import numpy as np

from .. import columns as C
from ..errors import InputError, warn
from ..ship import Ship
from ..track import Track
from .models import FittedModel, MMGModel
from .simulate import Schedule, SimResult, simulate


def _model_for(result, ship: Ship) -> FittedModel:
    """The fitted model of a coefficient set for `ship`, refusing a set fitted for another ship (its
    SI coefficients belong to that ship's size and mass) and warning about unresolved directions."""
    if isinstance(result, (FittedModel, MMGModel)):
        return result
    if getattr(result, "ship", ship.name) != ship.name:
        raise InputError(f"the coefficient set was fitted for ship '{result.ship}', not '{ship.name}': its SI "
                         f"coefficients belong to that ship's size and mass (use that ship or refit)")
    unresolved = [u.words for e in getattr(result, "equations", ()) for u in e.unresolved]
    if unresolved:
        warn(f"the coefficient set has {len(unresolved)} unresolved direction(s) (e.g. {unresolved[0]}); its "
             f"predictions are not determined by the fitted data")
    return FittedModel.from_fit(result, ship)


def _guarded(res: SimResult, result, ship: Ship) -> SimResult:
    """The envelope guard (engine/envelope.py): where the prediction leaves the fitted data's state
    envelope -- a warning, and the segments in the track's metadata ('envelope_exits')."""
    return envelope_guard(res, dict(getattr(result, "provenance", ()) or ()).get("envelope"), ship)


def envelope_guard(res: SimResult, env, ship: Ship) -> SimResult:
    """`_guarded` for an envelope {quantity: (low, high)} (a fit's, or an identified ship file's
    [envelope]: `ship.envelope`); the run unchanged when there is none."""
    if not env:
        return res
    from dataclasses import replace

    from ..envelope import as_json, excursions, summary

    exits = excursions(res.track, ship, {k: tuple(v) for k, v in env.items()})
    if exits:
        warn(summary(exits, res.track))
    meta = replace(res.track.meta, extra=res.track.meta.extra + (("envelope_exits", as_json(exits)),))
    return replace(res, track=Track(res.track.data, meta, res.track.path))


def predict(result, ship: Ship, manoeuvre, **kw) -> SimResult:
    """Simulate `manoeuvre` with a fitted set (same controller and propeller/rudder as the reference).

    result: a FitResult (or a FittedModel); keyword arguments go to `simulate.simulate` (speed,
    rps, duration, dt, method, name); rps defaults to the reference trim so both runs use the same
    controls.  A FitResult's envelope guard reports where the prediction extrapolates.
    """
    return _guarded(simulate(ship, manoeuvre, model=_model_for(result, ship), **kw), result, ship)


def replay(result, track: Track, ship: Ship, **kw) -> SimResult:
    """Replay a track's measured rudder and rps with a fitted set, from the track's first pose and
    velocities (keyword arguments as `predict`: duration, dt, method, name, speed)."""
    model = _model_for(result, ship)
    sched, init = replay_schedule(track)
    d0 = track.data
    pose = (float(d0[C.X].iloc[0]), float(d0[C.Y].iloc[0]), float(d0[C.PSI].iloc[0]))
    kw.setdefault("name", f"{track.name}_replay")
    return _guarded(simulate(ship, sched, model=model, initial=pose + tuple(init), **kw), result, ship)


def replay_schedule(track: Track) -> tuple[Schedule, tuple]:
    """The rudder/rps time series of a track as a Schedule, plus its initial (u, v, r).

    Initial velocities come from the track's u, v, r columns if present, else from its first
    positions (differences over the first samples).
    """
    df = track.data
    for col in (C.T, C.DELTA, C.N_PROP):
        if col not in df.columns:
            raise InputError(f"track '{track.name}' has no column '{col}' to replay")
    if all(c in df.columns for c in (C.U, C.V, C.R)):
        init = (float(df[C.U].iloc[0]), float(df[C.V].iloc[0]), float(df[C.R].iloc[0]))
    else:
        from ..kinematics import track_kinematics
        t = df[C.T].to_numpy()
        h = float(np.median(np.diff(t)))
        kin = track_kinematics(track, h)
        init = (float(kin[C.U].iloc[0]), float(kin[C.V].iloc[0]), float(kin[C.R].iloc[0]))
    sched = Schedule(t=tuple(df[C.T]), delta=tuple(df[C.DELTA]), n=tuple(df[C.N_PROP]))
    return sched, init
