"""Fits of measured tracks with the defaults (docs/identification.md#measured-tracks).

Noisy tracks are made here from MMG truth with the noise model of engine/noise.py (DGPS class:
1 m position, 0.3 deg heading, 1 Hz), so the truth is known: the defaults must recognise the
tracks as measured, smooth them, regularise the added masses, and give a set that does not diverge
and predicts the 35 deg turn close to the truth.
"""
import dataclasses
import math
import warnings

import numpy as np
import pytest

import shipid
from shipid.engine.errors import InputError, ShipidWarning
from shipid.engine.kinematics.measured import measured_evidence
from shipid.engine.metrics import track_metrics
from shipid.engine.noise import NoiseModel
from shipid.engine.ship.priors import added_mass_priors
from shipid.engine.track import Track


@pytest.fixture(scope="module")
def ship():
    return shipid.load_ship("kvlcc2")


@pytest.fixture(scope="module")
def clean(ship):
    sim = lambda m: shipid.simulate(ship, m, dt=0.5).track  # noqa: E731
    return [sim(shipid.ZigZag(10)), sim(shipid.ZigZag(20, first="port")), sim(shipid.TurningCircle(35))]


@pytest.fixture(scope="module")
def noisy(clean):
    return [NoiseModel.preset("dgps", rate_hz=1.0, seed=k).apply(tr) for k, tr in enumerate(clean)]


def test_measured_or_clean_is_told_from_the_data(clean, noisy):
    """Clean simulator output is clean at any sampling; a noise model is recognised by its
    provenance and, with the provenance removed, by the noise itself: the 4th- and 6th-difference
    estimates agree and give the noise level (1 m, 0.3 deg = 0.0052 rad) within 20 %."""
    for tr in clean + shipid.read_tracks(shipid.sample_tracks_dir()):
        assert measured_evidence(tr) is None, tr.name
    assert "noise model" in measured_evidence(noisy[0])
    bare = Track(noisy[0].data, dataclasses.replace(noisy[0].meta, extra=()))
    words = measured_evidence(bare)
    pos = float(words.split("position noise ")[1].split(" m")[0])
    hdg = float(words.split("heading noise ")[1].split(" rad")[0])
    assert pos == pytest.approx(1.0, rel=0.2) and hdg == pytest.approx(math.radians(0.3), rel=0.2)


def test_defaults_on_measured_tracks_smooth_regularise_and_predict(ship, clean, noisy):
    """Default options only: RTS smoothing and regularised added masses are chosen and reported; the
    set does not diverge on the 35 deg turns (both sides) and predicts the starboard turn's tactical
    diameter within 3 % of the MMG truth (issue target; observed ~0.2 %: the turn is in the fit)."""
    res = shipid.fit(noisy, ship)
    prov = dict(res.provenance)
    assert set(prov["filter_used"].values()) == {"rts"}
    assert prov["added_mass_used"].startswith("auto: measured tracks")
    assert "leave-one-track-out prediction error over 3 tracks" in prov["added_mass_used"]
    assert prov["ridge"] is None and prov["ridge_used"] >= 0
    text = res.summary()
    assert "filter (auto): rts" in text and "added masses (auto)" in text and "ridge (auto)" in text
    truth = track_metrics(clean[2], ship.L)["tactical_diameter_L"]
    for side in ("starboard", "port"):
        p = shipid.predict(res, shipid.TurningCircle(35, side), dt=0.5)
        assert not p.diverged, p.reason
    p = shipid.predict(res, shipid.TurningCircle(35), dt=0.5)
    td = track_metrics(p.track, ship.L)["tactical_diameter_L"]
    assert abs(td / truth - 1) < 0.03, (td, truth)


def test_free_added_masses_on_noisy_tracks_warn_and_name_the_remedy(ship, noisy):
    """The errors-in-variables symptom: free added masses on DGPS tracks come out with the wrong sign;
    the warning says so and names the option that fixes it."""
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        res = shipid.fit(noisy, ship, added_mass="fit", ridge=0.0)
    assert res.coefficient_dict["Xudot"] > 0 or res.coefficient_dict["Yvdot"] > 0
    msgs = [str(x.message) for x in w if issubclass(x.category, ShipidWarning)]
    assert any("errors-in-variables" in m and "--added-mass ridge" in m and "added_mass='ridge'" in m for m in msgs)


def test_added_mass_choices_do_what_they_say(ship, clean, tmp_path):
    """prior: exactly the empirical estimates; file: exactly an earlier fit's values; ridge with a
    huge weight: the estimates to 0.1 %; ridge with weight 0: the free fit; all reported."""
    tracks = clean[:2]
    pri = added_mass_priors(ship)
    res = shipid.fit(tracks, ship, added_mass="prior")
    for n in ("Xudot", "Yvdot", "Nrdot"):
        assert res.coefficient_dict[n] == pri[n]
    assert "fixed at the empirical estimates" in dict(res.provenance)["added_mass_used"]
    free = shipid.fit(tracks, ship, added_mass="fit", ridge=0.0)
    shipid.write_coefficients(free, tmp_path / "free.json")
    res = shipid.fit(tracks, ship, added_mass="file", added_mass_file=str(tmp_path / "free.json"))
    for n in ("Xudot", "Yvdot", "Nrdot"):
        assert res.coefficient_dict[n] == free.coefficient_dict[n]
    strong = shipid.fit(tracks, ship, added_mass="ridge", added_mass_weight=1e8, ridge=0.0)
    for n in ("Xudot", "Yvdot", "Nrdot"):
        assert strong.coefficient_dict[n] == pytest.approx(pri[n], rel=1e-3)
    zero = shipid.fit(tracks, ship, added_mass="ridge", added_mass_weight=0.0, ridge=0.0)
    np.testing.assert_allclose([zero.coefficient_dict[n] for n in free.names],
                               [free.coefficient_dict[n] for n in free.names], rtol=1e-9)
    with pytest.raises(InputError, match="added_mass_file"):
        shipid.fit(tracks, ship, added_mass="file")


def test_clean_tracks_keep_the_plain_fit(ship, clean):
    """auto on clean tracks: no smoothing, added masses fitted, ridge 0 -- the verified thesis path."""
    res = shipid.fit(clean, ship)
    prov = dict(res.provenance)
    assert set(prov["filter_used"].values()) == {"none"} and prov["ridge_used"] == 0.0
    assert prov["added_mass_used"].startswith("auto: clean tracks; fitted from the data")


@pytest.mark.parametrize("set_name", ["lar35", "mmg"])
def test_cross_validation_on_compressed_tracks_solves_as_the_full_rows(ship, noisy, set_name):
    """The regularisation's cross-validation solves on each track's rows compressed by QR
    (`reduced_systems`).  Reference: the same solve on the full rows, for every leave-one-track-out
    mask, with and without ridge and added-mass prior, unequal track weights and (mmg) the
    added-mass coupling iteration.  QR keeps A^T A and A^T b, so the coefficients and singular
    values agree to rounding: 1e-9 relative (the condition number here is ~1e4, eps ~2e-16)."""
    from shipid.engine.regression import FitSettings, preset, regression_data
    from shipid.engine.regression.fit import equation_systems, reduced_systems, solve_systems

    st = FitSettings(filter="rts").validated()
    data = regression_data(noisy, ship, st, weights=(1.0, 2.0, 0.5))
    tid = data["track"].to_numpy()
    pri = {"Xudot": (-1e6, 1.0), "Yvdot": (-1e7, 0.1)}
    full = equation_systems(data, ship, preset(set_name), st, {})
    red, tid_red = reduced_systems(full, tid)
    assert len(tid_red) < len(tid) / 50                     # what makes the solves cheap
    for ridge in (0.0, 1e-3):
        for prior in (None, pri):
            s = dataclasses.replace(st, ridge=ridge)
            for left_out in (None, 0, 1, 2):
                rows, rows_red = (None, None) if left_out is None else (tid != left_out, tid_red != left_out)
                ref = solve_systems(full, s, rows, prior=prior)
                got = solve_systems(red, s, rows_red, prior=prior)
                for a, b, sy in zip(ref, got, full):
                    assert a.names == b.names
                    # compared as column-scaled coefficients (each one's share of the equation's force)
                    A = sy.A if rows is None else sy.A[rows]
                    sw = sy.sw if rows is None else sy.sw[rows]
                    norm = np.linalg.norm(A * sw[:, None], axis=0)
                    xa, xb = np.asarray(a.values) * norm, np.asarray(b.values) * norm
                    np.testing.assert_allclose(xb, xa, rtol=1e-9, atol=1e-9 * np.max(np.abs(xa)))
                    np.testing.assert_allclose(b.singular_values, a.singular_values, rtol=1e-9)
