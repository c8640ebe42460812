"""The default differentiation step follows Froude similarity (DESIGN §6, thesis ch. 7).

The thesis differentiates full-scale tracks at h = 1 s.  Under Froude similarity times scale with
the square root of the length ratio, t_model = t_ship sqrt(L_model / L_ship), so the equivalent
step for the 1:45.714 L7 model is sqrt(7.0 / 320) s = 0.1479 s - derived here from the two ships'
lengths, not from the code's scale field.  On sampled tracks it is the multiple of the sampling
interval nearest to that step (a default must never be refused as "not a multiple of the sampling"),
never below the track's own sampling interval.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from shipid.engine import columns as C
from shipid.engine.regression import FitSettings, TermSet, default_h, fit
from shipid.engine.ship import load_ship
from shipid.engine.track import Track, TrackMeta


def _track(dt, n=400, name="t"):
    t = np.arange(n) * dt
    df = pd.DataFrame({C.T: t, C.X: 0.5 * t + 0.01 * t ** 2, C.Y: 0.02 * t ** 2, C.PSI: 0.001 * t,
                       C.DELTA: np.zeros(n), C.N_PROP: np.full(n, 10.0),
                       C.FX: np.zeros(n), C.FY: np.zeros(n), C.FN: np.zeros(n)})
    return Track(df, TrackMeta(name=name, ship="kvlcc2_l7", scale=45.714))


def test_default_step_is_one_second_at_full_scale_froude_scaled_for_the_model():
    full, model = load_ship("kvlcc2"), load_ship("kvlcc2_l7")
    assert default_h(full) == pytest.approx(1.0, rel=1e-12)
    assert default_h(model) == pytest.approx(math.sqrt(model.L / full.L), rel=1e-9)
    h0 = math.sqrt(model.L / full.L)                                  # 0.14790 s
    assert default_h(model, [_track(0.01)]) == pytest.approx(0.15, abs=1e-12)   # nearest k * 0.01 s
    assert default_h(model, [_track(0.05)]) == pytest.approx(0.15, abs=1e-12)   # 20 Hz model tests
    assert default_h(model, [_track(0.05), _track(0.1)]) == pytest.approx(0.1, abs=1e-12)   # a multiple of both
    assert default_h(model, [_track(0.04), _track(0.06)]) == pytest.approx(0.12, abs=1e-12)  # least common: 0.12
    assert default_h(model, [_track(h0 / 2)]) == pytest.approx(h0, rel=1e-9)


def test_default_step_not_finer_than_the_sampling_and_used_by_fit():
    """A track sampled at 0.5 s cannot be differentiated at 0.148 s: the default becomes 0.5 s.  A
    track sampled at half the Froude step is differentiated at the Froude step, and the fit reports
    the step it used and why; 20 Hz model-test data fit with the default (before: refused)."""
    full, model = load_ship("kvlcc2"), load_ship("kvlcc2_l7")
    h0 = math.sqrt(model.L / full.L)
    assert default_h(model, [_track(0.5)]) == 0.5
    res = fit([_track(h0 / 2)], model, TermSet.from_names(["Xudot", "Xuu"]), FitSettings(known="columns"))
    assert dict(res.provenance)["h_s"] == pytest.approx(h0, rel=1e-9)
    res = fit([_track(0.05)], model, TermSet.from_names(["Xudot", "Xuu"]), FitSettings(known="columns"))
    prov = dict(res.provenance)
    assert prov["h_s"] == pytest.approx(0.15) and "multiple of the 0.05 s sampling" in prov["h_rule"]
    assert "h: default: the multiple of the 0.05 s sampling nearest to 0.1479 s" in res.summary()
