"""Prediction with a fitted coefficient set: standard manoeuvres, and replays of a track's rudder and rps."""
from __future__ import annotations

import numpy as np

from .. import columns as C
from ..errors import InputError
from ..ship import Ship
from ..track import Track
from .models import FittedModel
from .simulate import Schedule, SimResult, simulate


def predict(result, ship: Ship, manoeuvre, **kw) -> SimResult:
    """Simulate `manoeuvre` with a fitted set (same controller and propeller/rudder as the reference).

    Keyword arguments go to `simulate.simulate` (speed, rps, duration, dt, method, name); rps
    defaults to the reference trim so both runs use the same controls.
    """
    model = FittedModel.from_fit(result, ship) if not isinstance(result, FittedModel) else result
    return simulate(ship, manoeuvre, model=model, **kw)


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
