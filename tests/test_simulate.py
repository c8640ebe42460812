"""Simulator: KVLCC2 free-running band, Froude similarity, step convergence, divergence handling.

The analytic integrator orders (thesis Table 5.1) are in test_verification_thesis.py.
"""

import numpy as np
import pytest

from shipid.engine import columns as C
from shipid.engine.errors import InputError
from shipid.engine.metrics import track_metrics
from shipid.engine.ship import load_ship
from shipid.engine.sim import FittedModel, Schedule, TurningCircle, ZigZag, default_dt, simulate


@pytest.fixture(scope="module")
def ship():
    return load_ship("kvlcc2")


@pytest.mark.parametrize("side", ["starboard", "port"])
def test_turning_circle_35_in_free_running_band(ship, side):
    """SIMMAN 2008 free-running tests: advance 3.02-3.10 L, tactical diameter 3.07-3.33 L (docs/manoeuvres.md#reference-results);
    the issue's band for the MMG model is advance 2.95-3.20 L and tactical diameter 3.0-3.4 L."""
    m = track_metrics(simulate(ship, TurningCircle(35, side)).track, ship.L)
    assert m["side"] == side
    assert 2.95 <= m["advance_L"] <= 3.20
    assert 3.0 <= m["tactical_diameter_L"] <= 3.4
    assert m["imo"]["advance"]["pass"] and m["imo"]["tactical_diameter"]["pass"]


def test_froude_similarity_l7_model(ship):
    """Same non-dimensional model at 1:45.714 with rho = 1000: advance/L and tactical diameter/L
    must agree within 0.1 % (only the default steps differ: 0.5 s vs 0.05 s)."""
    l7 = load_ship("kvlcc2_l7")
    full = track_metrics(simulate(ship, TurningCircle(35)).track, ship.L)
    model = track_metrics(simulate(l7, TurningCircle(35)).track, l7.L)
    for k in ("advance_L", "tactical_diameter_L", "transfer_L"):
        assert model[k] == pytest.approx(full[k], rel=1e-3)
    z_full = track_metrics(simulate(ship, ZigZag(20)).track, ship.L)["overshoot_deg"][0]
    z_mod = track_metrics(simulate(l7, ZigZag(20)).track, l7.L)["overshoot_deg"][0]
    assert z_mod == pytest.approx(z_full, abs=0.01)
    # IMO 10/10 limits depend on the full-scale L/V: the model-scale track must get the same limits
    i_full = track_metrics(simulate(ship, ZigZag(10)).track, ship.L)["imo"]
    i_mod = track_metrics(simulate(l7, ZigZag(10)).track, l7.L)["imo"]
    for k in ("zigzag_10_first_overshoot", "zigzag_10_second_overshoot"):
        assert i_mod[k]["limit"] == pytest.approx(i_full[k]["limit"], rel=1e-3)


def test_step_convergence_at_default_dt(ship):
    """Halving the default dt changes the tactical diameter by < 0.05 % and the first overshoot by
    < 0.02 deg (zig-zag reversals are located inside the step, so no dt-sized switching error)."""
    dt = default_dt(ship)
    td = [track_metrics(simulate(ship, TurningCircle(35), dt=h).track, ship.L)["tactical_diameter_m"]
          for h in (dt, dt / 2)]
    assert abs(td[0] / td[1] - 1) < 5e-4
    for amp in (10, 20):
        os_ = [track_metrics(simulate(ship, ZigZag(amp), dt=h).track, ship.L)["overshoot_deg"][0]
               for h in (dt, dt / 2)]
        assert abs(os_[0] - os_[1]) < 0.02


@pytest.mark.parametrize("amp", [10, 20])
@pytest.mark.parametrize("first", ["starboard", "port"])
def test_zigzag_overshoots_and_reversals(ship, amp, first):
    res = simulate(ship, ZigZag(amp, first=first))
    df = res.track.data
    sign = 1 if first == "starboard" else -1
    assert sign * df[C.DELTA].iloc[20] > 0                     # first rudder to the requested side
    m = track_metrics(res.track, ship.L)
    assert m["first_direction"] == first and len(m["overshoot_deg"]) >= 2
    assert all(0 < o < 25 for o in m["overshoot_deg"])
    # the simulator's reversal instants: heading change equals the switch angle there (heading
    # between the 2 s samples from the cubic Hermite through psi and r, as the simulator locates it)
    from scipy.interpolate import CubicHermiteSpline
    t_rev = res.track.meta.get("reversal_times_s")[0]
    psi = np.degrees(CubicHermiteSpline(df[C.T], df[C.PSI], df[C.R])(t_rev))
    assert abs(psi) == pytest.approx(amp, abs=1e-3)


def test_rudder_rate_limit(ship):
    df = simulate(ship, TurningCircle(35)).track.data
    rate = np.abs(np.diff(df[C.DELTA])) / np.diff(df[C.T])
    assert rate.max() == pytest.approx(ship.rudder.rate, rel=1e-9)


def test_schedule_replay_reproduces_mmg_run(ship):
    """Replaying a zig-zag's own rudder and rps as a schedule reproduces it (rudder linear between
    0.5 s samples: the ramp corners are not on the grid, hence a small tolerance)."""
    ref = simulate(ship, ZigZag(20), dt=0.5).track.data
    sched = Schedule(tuple(ref[C.T]), tuple(ref[C.DELTA]), tuple(ref[C.N_PROP]))
    rep = simulate(ship, sched, dt=0.5).track.data
    assert np.max(np.hypot(rep[C.X] - ref[C.X], rep[C.Y] - ref[C.Y])) < 2.0   # m over ~950 s, ~7.5 km
    assert np.max(np.abs(np.degrees(rep[C.PSI] - ref[C.PSI]))) < 0.1


def test_unstable_model_stops_with_reason_and_no_nan(ship):
    """A fitted set with a strongly destabilising yaw term diverges: the run stops with time and
    reason, and every returned row is finite."""
    q = ship.half_rho_L2_d
    coeffs = (("Xudot", -0.02 * q), ("Xuu", -0.022 * q / ship.L), ("Yvdot", -0.2 * q),
              ("Yuv", -0.3 * q / ship.L), ("Nrdot", -0.01 * q * ship.L ** 2), ("Nur", +0.5 * q * ship.L))
    res = simulate(ship, ZigZag(20), model=FittedModel(ship, coeffs))
    assert res.diverged and res.t_stop is not None and "diverged at t =" in res.reason
    assert np.isfinite(res.track.data.select_dtypes("number").to_numpy()).all()


@pytest.mark.parametrize("kw,needle", [
    (dict(dt=-1.0), "dt must be > 0"), (dict(speed=0.0), "speed"), (dict(rps=-1.0), "rps must be >= 0"),
    (dict(duration=-5.0), "duration"),
])
def test_bad_simulation_arguments(ship, kw, needle):
    with pytest.raises(InputError, match=needle):
        simulate(ship, TurningCircle(35), **kw)


def test_rudder_beyond_90_and_bad_side(ship):
    with pytest.raises(InputError, match="90"):
        simulate(ship, TurningCircle(95))
    with pytest.raises(InputError, match="starboard"):
        simulate(ship, ZigZag(10, first="left"))
