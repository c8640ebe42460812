"""A measured track whose end is not the manoeuvre: the model caught or stopped at the end of the
basin (the end of MARIN tc_-35, where dy/dt drops from 4.2 to 2.0 m/s within 2 s).  The fit must
say so, naming the track, the end and the rows to cut, and stay quiet on a track without it."""
import warnings

import numpy as np
import pytest

import shipid
from shipid.engine import columns as C
from shipid.engine.noise import NoiseModel
from shipid.engine.regression.data import regression_data
from shipid.engine.regression.settings import FitSettings
from shipid.engine.track import Track


@pytest.fixture(scope="module")
def noisy_turn():
    ship = shipid.load_ship("kvlcc2")
    truth = shipid.simulate(ship, shipid.TurningCircle(35.0), dt=0.5, duration=600.0).track
    return ship, NoiseModel.preset("dgps", rate_hz=1.0, seed=3).apply(truth)


def _end_warnings(tracks, ship, **kw):
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        regression_data(tracks, ship, FitSettings(**kw))
    return [str(x.message) for x in w if "acceleration of" in str(x.message)]


def test_no_warning_on_a_whole_manoeuvre(noisy_turn):
    ship, tr = noisy_turn
    assert _end_warnings([tr], ship) == []


def test_a_stopped_model_at_the_end_is_named(noisy_turn):
    # the last 6 s: the ship is pushed 40 m sideways (2.2 m/s^2, the order of the MARIN end: 2.2 m/s
    # lost in 2 s; the interior's largest, at the execute, is 0.03 m/s^2), as a caught model would be
    ship, tr = noisy_turn
    d = tr.data.copy()
    t = d[C.T].to_numpy()
    s = np.clip((t - (t[-1] - 6.0)) / 6.0, 0.0, 1.0)
    psi = d[C.PSI].to_numpy()
    push = 40.0 * s ** 2
    d[C.X] = d[C.X] - push * np.sin(psi)
    d[C.Y] = d[C.Y] + push * np.cos(psi)
    bad = Track(d, tr.meta)
    msgs = _end_warnings([bad], ship)
    sway = [m for m in msgs if "sway" in m]
    assert sway and all(f"'{tr.name}'" in m and "the last" in m and "--trim-edges" in m for m in msgs)
    k = max(int(m.split("--trim-edges ")[1].split()[0]) for m in msgs)
    assert _end_warnings([bad], ship, trim_edges=k) == []     # the advice removes it
