"""The compiled integration loop (engine/fastsim.py) against the Python loop it twins.

Same algorithm, so the results must agree to rounding (relative 1e-9) for the MMG model and a
fitted set, on every manoeuvre type, including zig-zag reversal times and a divergence stop.
"""
import numpy as np
import pytest

from shipid.engine.sim import fastsim as fastsim
from shipid.engine import columns as C
from shipid.engine.sim import FittedModel
from shipid.engine.ship import load_ship
from shipid.engine.sim import Acceleration, Schedule, TurningCircle, ZigZag, simulate

pytestmark = pytest.mark.skipif(not fastsim.AVAILABLE, reason="numba not installed")


@pytest.fixture(scope="module")
def ship():
    return load_ship("kvlcc2")


def _both(monkeypatch, ship, man, **kw):
    fast = simulate(ship, man, **kw)
    monkeypatch.setattr(fastsim, "AVAILABLE", False)
    slow = simulate(ship, man, **kw)
    monkeypatch.setattr(fastsim, "AVAILABLE", True)
    return fast, slow


def _fitted(ship):
    q, L = ship.half_rho_L2_d, ship.L
    return FittedModel(ship, (("Xudot", -0.022 * q), ("Xuu", -0.022 * q / L), ("Xvr", 0.2 * q), ("Yvdot", -0.2 * q),
                              ("Yuv", -0.3 * q / L), ("Yur", 0.06 * q), ("Y|v|v", -1.0 * q / L),
                              ("Nrdot", -0.011 * q * L ** 2), ("Nuv", -0.13 * q), ("Nur", -0.05 * q * L),
                              ("N|r|r", -0.02 * q * L ** 2)))


@pytest.mark.parametrize("man", [TurningCircle(35), TurningCircle(20, "port"), ZigZag(10), ZigZag(20, first="port"),
                                 ZigZag(20, switch_deg=10), Acceleration()])
@pytest.mark.parametrize("which", ["mmg", "fitted"])
@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_compiled_loop_equals_python_loop(monkeypatch, ship, man, which, method):
    model = None if which == "mmg" else _fitted(ship)
    fast, slow = _both(monkeypatch, ship, man, model=model, method=method, dt=1.0)
    a, b = fast.track.data, slow.track.data
    assert len(a) == len(b) and fast.diverged == slow.diverged and fast.reason == slow.reason
    for col in (C.X, C.Y, C.PSI, C.U, C.V, C.R, C.DELTA, C.N_PROP, C.UDOT, C.RDOT):
        np.testing.assert_allclose(a[col], b[col], rtol=1e-9, atol=1e-9 * np.abs(b[col]).max() + 1e-12)
    ra, rb = fast.track.meta.get("reversal_times_s"), slow.track.meta.get("reversal_times_s")
    assert (ra is None) == (rb is None)
    if ra:
        np.testing.assert_allclose(ra, rb, atol=1e-8)


def test_schedule_and_divergence_agree(monkeypatch, ship):
    ref = simulate(ship, ZigZag(20)).track.data
    for rl in (False, True):
        sched = Schedule(tuple(ref[C.T]), tuple(ref[C.DELTA]), tuple(ref[C.N_PROP]), rate_limited=rl)
        fast, slow = _both(monkeypatch, ship, sched)
        np.testing.assert_allclose(fast.track.data[C.PSI], slow.track.data[C.PSI], rtol=1e-9, atol=1e-12)
    q, L = ship.half_rho_L2_d, ship.L
    bad = FittedModel(ship, (("Xudot", -0.02 * q), ("Xuu", -0.022 * q / L), ("Yvdot", -0.2 * q),
                             ("Yuv", -0.3 * q / L), ("Nrdot", -0.01 * q * L ** 2), ("Nur", 0.5 * q * L)))
    fast, slow = _both(monkeypatch, ship, ZigZag(20), model=bad)
    assert fast.diverged and fast.reason == slow.reason and fast.t_stop == slow.t_stop
    assert len(fast.track.data) == len(slow.track.data)
