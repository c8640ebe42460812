"""The MMG-form term set `mmg` (issue 9, item 4): the hull of the MMG standard method (Yasukawa &
Yoshimura 2015, eqs. 9-11) in its U-non-dimensional form, fitted with the MMG equations of motion
(eqs. 4-6), and written out as a ship file that simulates exactly what the fitted set predicts.

Verification, in the manner of tests/test_verification_thesis.py:

* structure: the mmg regressors with the ship file's derivatives reproduce the MMG hull forces and
  accelerations to rounding, on both test ships (KVLCC2; the slender synthetic ferry);
* identification, exact kinematics: fitted on the simulation's own u, v, r and accelerations, the
  set returns the ship file's derivatives and added masses to rounding (1e-9): nothing in the term
  set, the non-dimensionalisation or the coupling terms is approximate.  (Without the MMG coupling
  terms X'vr would come back as X'vr + m'_y = 0.225 instead of 0.002.)
* identification, differentiated positions (h = 1 s, the edge rows trimmed): every primed value
  lies within 3 of the fit's own standard errors of the truth.  The residual is the Richardson
  truncation error (largest at the rudder-rate kinks, where the positions are only C^3), and the
  standard errors are computed from exactly that residual; the cubic derivatives, whose regressors
  are nearly collinear (scaled condition number ~1e3), carry ~1e-3 of it, the linear ones ~1e-5.
  With the 4 one-sided edge rows kept the edge error (1e4 times the interior's,
  docs/identification.md#edge-rows) dominates and the error reaches ~7 standard errors.
* ship file: `shipid fit --set mmg --ship-out` then `shipid simulate --ship identified.toml` gives
  the fitted set's 35 deg turn and 20/20 zig-zag to 1e-9 (same forces, mass matrix and coupling;
  the only difference is the decimal round trip of the primed values, 1 ulp).
"""
from __future__ import annotations

import dataclasses
import functools
import json
import math
import re

import numpy as np
import pytest
import tomllib
from conftest import SAMPLES

import shipid
from shipid.engine import cli
from shipid.engine import columns as C
from shipid.engine.errors import InputError, ShipidWarning
from shipid.engine.metrics import track_metrics
from shipid.engine.regression import FitSettings, decompose, fit, preset, reference_primed, regression_data
from shipid.engine.regression.mmg_form import MMG_FIELDS, mmg_form_equivalent, ship_file_text, ship_from_fit
from shipid.engine.regression.terms import (
    MMG,
    dimensional_value,
    display_name,
    is_mmg_form,
    nondimensional_factor,
    parse_term,
    regressor,
    scale_exponents,
    si_unit,
)
from shipid.engine.ship import load_ship
from shipid.engine.sim import FittedModel, MMGModel, TurningCircle, ZigZag, simulate, trim_rps

FERRY = str(SAMPLES.parent / "tests" / "ships" / "ferry.toml")
SHIPS = ("kvlcc2", FERRY)


def _scales(ship):
    p = ship.particulars
    return p.rho, p.L_pp, p.d, ship.approach_speed


def _mmg_model_as_set(ship):
    """The ship file's MMG hull and added masses as dimensional coefficients of the mmg set."""
    return {n: dimensional_value(n, v, *_scales(ship)) for n, v in mmg_form_equivalent(ship).items()}


@functools.lru_cache(maxsize=None)
def _tracks(spec):
    """Acceleration, 10/10 and 20/20 zig-zags and 35 deg turns, both sides, of the ship's MMG model
    (KVLCC2: the shipped sample tracks; the ferry: simulated here at its default step)."""
    if spec == "kvlcc2":
        return tuple(shipid.read_tracks(SAMPLES))
    ship = load_ship(spec)
    mans = [shipid.Acceleration()] + [ZigZag(a, first=s) for a in (10, 20) for s in ("starboard", "port")] + \
        [TurningCircle(35, s, stop_heading_deg=400) for s in ("starboard", "port")]
    return tuple(simulate(ship, m, name=f"t{i}").track for i, m in enumerate(mans))


# ------------------------------------------------------------------------------------ terms
def test_mmg_terms_parse_and_their_primes_are_the_mmg_derivatives():
    assert len(MMG) == 20 and preset("mmg").names == MMG and is_mmg_form(MMG) and not is_mmg_form(preset("lar35").names)
    t = parse_term("Yvvr/U")
    assert (t.factors, t.a, t.b, t.s) == (("v", "v", "r", "/U"), 2, 1, -1)
    assert parse_term("Yvvr/U").key == parse_term("Y/Urvv").key and parse_term("XUU").factors == ("U", "U")
    for name in MMG:                       # degree 2 in the speed: primes independent of the reference U
        p, _ = scale_exponents(name)
        assert p == 0, name
        f1, f2 = (nondimensional_factor(name, 1025.0, 320.0, 20.8, U) for U in (1.0, 7.9739))
        assert f1 == f2, name
    q = 0.5 * 1025.0 * 320.0 * 20.8
    assert nondimensional_factor("XUU", 1025.0, 320.0, 20.8, 7.9739) == pytest.approx(1 / q, rel=1e-15)
    assert nondimensional_factor("NrU", 1025.0, 320.0, 20.8, 7.9739) == pytest.approx(1 / (q * 320.0 ** 2), rel=1e-15)
    assert (si_unit("XUU"), si_unit("YrU"), si_unit("Nrrr/U")) == ("kg/m", "kg", "kg m^3")
    assert display_name("Yvvr/U") == "Yᵥᵥᵣ/U" and display_name("YvU", "latex") == "Y_{vU}"
    assert set(MMG_FIELDS) == set(MMG)


@pytest.mark.parametrize("bad,needle", [("Yvvr/UU", "cancel"), ("YUv/U", "cancel"), ("X/U", "needs another"),
                                        ("Yv/u", "unknown factor"), ("Xudot/U", "stand alone")])
def test_bad_speed_factor_names_are_refused(bad, needle):
    with pytest.raises(InputError, match=needle):
        parse_term(bad)


def test_speed_factor_regressors_and_the_rest_guard():
    kin = {C.U: np.array([3.0, 0.0, -4.0]), C.V: np.array([4.0, 0.0, 3.0]), C.R: np.array([0.1, 0.0, 0.2])}
    assert np.allclose(regressor("XUU", kin), [25.0, 0.0, 25.0])
    assert np.allclose(regressor("Yvvv/U", kin), [64 / 5, 0.0, 27 / 5])
    assert np.allclose(regressor("Xvvvv/U/U", kin), [256 / 25, 0.0, 81 / 25])
    assert np.all(np.isfinite(regressor("Yrrr/U", kin)))        # U = 0 guarded (1e-9 m/s), as the kernel
    assert parse_term("YvU").columns == (C.V, C.U)


@pytest.mark.parametrize("spec", SHIPS)
def test_mmg_set_with_the_ship_file_derivatives_is_the_mmg_model(spec):
    """Regressors x (dimensional) ship-file derivatives = MMG hull forces (YY2015 eqs. 9-11), and the
    fitted-model kernel of that set (factors U, 1/U; coupling (m - Yvdot) v r, (m - Xudot) u r) gives
    the MMG model's accelerations, to rounding, over drift up to 40 deg and r' up to 1.5."""
    ship = load_ship(spec)
    co = _mmg_model_as_set(ship)
    rng = np.random.default_rng(7)
    U0, L = ship.approach_speed, ship.L
    n = 400
    u = rng.uniform(0.3, 1.2, n) * U0
    v = rng.uniform(-0.8, 0.8, n) * u
    r = rng.uniform(-1.5, 1.5, n) * U0 / L
    kin = {C.U: u, C.V: v, C.R: r}
    X, Y, N = MMGModel(ship).hull(u, v, r)
    for eq, F in (("X", X), ("Y", Y), ("N", N)):
        mine = sum(c * regressor(k, kin) for k, c in co.items() if k[0] == eq and parse_term(k).acceleration is None)
        np.testing.assert_allclose(mine, F, rtol=1e-12, atol=1e-12 * np.abs(F).max(), err_msg=eq)
    model = FittedModel(ship, tuple(co.items()))
    assert model.mmg_form
    km = model.kernel_model()
    assert km.m_vr == pytest.approx(ship.mass.m + ship.mass.m_y, rel=1e-14)
    assert km.m_ur == pytest.approx(ship.mass.m + ship.mass.m_x, rel=1e-14)
    delta, rps = rng.uniform(-0.6, 0.6, n), rng.uniform(0.5, 1.5, n) * trim_rps(ship)
    a_fit = np.array(model.accelerations(u, v, r, delta, rps))
    a_mmg = np.array(MMGModel(ship).accelerations(u, v, r, delta, rps))
    np.testing.assert_allclose(a_fit, a_mmg, rtol=1e-11, atol=1e-12 * np.abs(a_mmg).max())


# ------------------------------------------------------------------------------ identification
@pytest.mark.parametrize("spec", SHIPS)
def test_fit_on_exact_kinematics_returns_the_ship_file_derivatives(spec):
    ship = load_ship(spec)
    tracks = list(_tracks(spec))
    st = FitSettings(h=float(np.median(np.diff(tracks[1].data[C.T]))))
    data = regression_data(tracks, ship, st, kinematics=lambda tr, h: tr.data.copy())
    res = fit(tracks, ship, preset("mmg"), st, data=data)
    ref = mmg_form_equivalent(ship)
    for n, v in res.nondimensional:
        assert v == pytest.approx(ref[n], abs=1e-9), n
    assert res.primed_dict["Xvr"] == pytest.approx(ship.hull.X_vr, abs=1e-9)     # not X'vr + m'_y
    assert dict(res.provenance)["equations_of_motion"] == "mmg" and "MMG form" in res.summary()
    # the force decomposition closes with the coupling terms on the inertial side
    parts = decompose(res.coefficient_dict, data, ship)
    for eq, df in parts.items():
        gap = df["hull_total"] + df["known"] - df["rigid_body"]
        assert np.abs(gap).max() <= 1e-6 * np.abs(df["rigid_body"]).max(), eq


def test_fit_on_kvlcc2_positions_is_within_its_standard_errors():
    ship = load_ship("kvlcc2")
    res = shipid.fit(list(_tracks("kvlcc2")), ship, "mmg", h=1.0, trim_edges=2)
    ref = mmg_form_equivalent(ship)
    fr = res.to_frame()
    for n in res.names:
        se = fr.loc[n, "std_error_SI"] * nondimensional_factor(n, *_scales(ship))
        err = fr.loc[n, "primed"] - ref[n]
        assert abs(err) <= 3 * se, f"{n}: error {err:.3g}, standard error {se:.3g}"
    for n in ("Xudot", "XUU", "Yvdot", "YvU", "YrU", "Nrdot", "NvU", "NrU"):   # the well-determined ones
        assert fr.loc[n, "primed"] == pytest.approx(ref[n], rel=1e-3), n
    assert reference_primed(ship, res.names)["Xvr"] == ship.hull.X_vr
    assert reference_primed(ship, ["Xvr", "Xuu"])["Xvr"] == pytest.approx(ship.hull.X_vr + 0.223)


# ------------------------------------------------------------------------------------ ship file
def _run(args, capsys):
    code = cli.main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_ship_out_reproduces_the_fitted_model(tmp_path, capsys):
    """`shipid fit --set mmg --ship-out` -> `shipid simulate --ship identified.toml` against
    `shipid predict coeffs.json`, at the same rps (the identified ship's own trim differs with its
    fitted R0'), for a 35 deg turn and a 20/20 zig-zag: equal to 1e-9 (module docstring)."""
    tracks = [SAMPLES / f"{n}.csv" for n in ("zigzag_10_10_starboard", "zigzag_20_20_port", "turning_35_starboard")]
    coeffs, toml = tmp_path / "c.json", tmp_path / "identified.toml"
    code, out, err = _run(["fit", *tracks, "--set", "mmg", "--h", "1", "--out", coeffs, "--ship-out", toml], capsys)
    assert code == 0, err
    assert f"wrote {coeffs} and {toml}" in out
    text = toml.read_text()
    assert text.startswith("# Ship file written by shipid") and "fitted: m_x, m_y, J_z, R0" in text
    ident = load_ship(str(toml))
    fitres = shipid.read_coefficients(coeffs)
    assert ident == ship_from_fit(fitres, load_ship("kvlcc2"))
    assert ident.hull.R0 == pytest.approx(-fitres.primed_dict["XUU"], rel=1e-15)
    assert ident.mass.m_y == pytest.approx(-fitres.coefficient_dict["Yvdot"], rel=1e-14)
    rps = f"{trim_rps(load_ship('kvlcc2')):.17g}"
    for man in (["--manoeuvre", "turning", "--rudder", "35"], ["--manoeuvre", "zigzag", "--rudder", "20"]):
        a, b = tmp_path / "a.csv", tmp_path / "b.csv"
        assert _run(["simulate", "--ship", toml, *man, "--rps", rps, "--out", a, "--force"], capsys)[0] == 0
        assert _run(["predict", coeffs, *man, "--rps", rps, "--out", b, "--force"], capsys)[0] == 0
        ma, mb = (track_metrics(shipid.read_track(p), ident.L) for p in (a, b))
        for key in ("tactical_diameter_L", "advance_L", "overshoot_deg"):
            if key in mb:
                np.testing.assert_allclose(ma[key], mb[key], rtol=1e-9, err_msg=key)
        assert ("tactical_diameter_L" in mb) == (man[1] == "turning")


def test_ship_out_carries_the_envelope_and_simulate_reports_leaving_it(tmp_path, capsys):
    """The identified ship file has an [envelope]: the fit's state envelope, to the float.  With it,
    `shipid simulate` and `shipid.simulate` report where a run leaves the fitted data, as `predict`
    does with the coefficient set: fitted to two zig-zags, the 35 deg turn leaves it (drift, rudder),
    a re-run of the fitted 10/10 zig-zag does not.  A bad [envelope] is refused with its field named."""
    tracks = [SAMPLES / f"{n}.csv" for n in ("zigzag_10_10_starboard", "zigzag_20_20_port")]
    coeffs, toml = tmp_path / "c.json", tmp_path / "identified.toml"
    assert _run(["fit", *tracks, "--set", "mmg", "--h", "1", "--out", coeffs, "--ship-out", toml], capsys)[0] == 0
    env = dict(dict(shipid.read_coefficients(coeffs).provenance)["envelope"])
    ident = load_ship(str(toml))
    assert dict(ident.envelope) == {k: tuple(v) for k, v in env.items()} and len(env) == 4
    assert "[envelope]" in toml.read_text()
    turn, zz = tmp_path / "turn.csv", tmp_path / "zz.csv"
    code, _, err = _run(["simulate", "--ship", toml, "--manoeuvre", "turning", "--rudder", "35", "--out", turn], capsys)
    assert code == 0 and "envelope" in err and "drift angle" in err and "rudder angle" in err, err
    exits = dict(shipid.read_track(turn).meta.extra)["envelope_exits"]
    assert exits and any("drift_deg" in dict(e)["quantities"] for e in exits)
    code, _, err = _run(["simulate", "--ship", toml, "--manoeuvre", "zigzag", "--rudder", "10", "--out", zz], capsys)
    assert code == 0 and "envelope" not in err, err
    extra = dict(shipid.read_track(zz).meta.extra)
    assert "envelope_exits" in extra and not extra["envelope_exits"]
    with pytest.warns(ShipidWarning, match="envelope"):
        shipid.simulate(str(toml), "turning")
    # a ship file without one (a preset) simulates without the guard
    assert "envelope_exits" not in dict(shipid.simulate("kvlcc2", "turning").track.meta.extra)
    good = toml.read_text()
    for bad, needle in (("drift_deg = [5.0, 1.0]", "drift_deg"), ("drift_deg = [1.0]", "drift_deg"),
                        ("drift_deg = [0.0, 1.0]\nheave_m = [0.0, 1.0]", "heave_m")):
        p = tmp_path / "bad.toml"
        p.write_text(re.sub(r"drift_deg = \[[^\]]*\]", lambda m: bad, good))
        with pytest.raises(InputError, match=r"\[envelope\].*" + needle):
            load_ship(str(p))


def test_ship_out_is_refused_before_any_work_and_nothing_is_written(tmp_path, capsys):
    tr = SAMPLES / "zigzag_10_10_starboard.csv"
    c, s = tmp_path / "c.json", tmp_path / "s.toml"
    code, _, err = _run(["fit", tr, "--set", "lar35", "--out", c, "--ship-out", s], capsys)
    assert code == 2 and "MMG form" in err and "Xuuu" in err
    code, _, err = _run(["fit", tr, "--set", "mmg+Yrdot", "--out", c, "--ship-out", s], capsys)
    assert code == 2 and "Yrdot has no field" in err
    code, _, err = _run(["fit", tr, "--set", "mmg", "--no-xg", "--out", c, "--ship-out", s], capsys)
    assert code == 2 and "--no-xg" in err
    s.write_text("keep me")
    code, _, err = _run(["fit", tr, "--set", "mmg", "--out", c, "--ship-out", s], capsys)
    assert code == 2 and "--force" in err
    assert s.read_text() == "keep me" and not c.exists()


def test_ship_from_fit_for_another_ship_with_fixed_and_missing_coefficients(tmp_path):
    """The ferry, added masses fixed at the empirical priors, X'vvvv left out: the ship file says
    which fields were fitted, fixed or 0, reads back to `ship_from_fit`, and its MMG model is the
    fitted model (same accelerations)."""
    ship = load_ship(FERRY)
    res = shipid.fit(list(_tracks(FERRY)), ship, "mmg", exclude=["Xvvvv/U/U"], added_mass="prior")
    ident = shipid.ship_from_fit(res)
    assert ident.hull.X_vvvv == 0.0 and ident.name == ship.name and ident.propeller == ship.propeller
    from shipid.engine.ship.priors import added_mass_priors

    assert ident.mass.m_x == pytest.approx(-added_mass_priors(ship)["Xudot"], rel=1e-13)
    path = shipid.write_ship_file(res, tmp_path / "ferry_identified.toml")
    text = path.read_text()
    assert "fixed (not refitted): m_x, m_y, J_z" in text and "0 (not in the fitted set): X_vvvv" in text
    assert load_ship(str(path)) == ident and tomllib.loads(text)["name"] == "test_ferry"
    with pytest.raises(InputError, match="exists"):
        shipid.write_ship_file(res, path)
    rng = np.random.default_rng(3)
    u = rng.uniform(3, 9, 50)
    v, r = rng.uniform(-0.3, 0.3, 50) * u, rng.uniform(-0.1, 0.1, 50)
    a1 = np.array(FittedModel.from_fit(res, ship).accelerations(u, v, r, 0.3, 2.0))
    a2 = np.array(MMGModel(ident).accelerations(u, v, r, 0.3, 2.0))
    np.testing.assert_allclose(a1, a2, rtol=1e-12, atol=1e-14)


def test_sets_that_make_no_ship_file_are_refused():
    ship = load_ship("kvlcc2")
    tracks = list(_tracks("kvlcc2"))[1:3]
    lin = shipid.fit(tracks, ship, "linear", h=1.0)
    with pytest.raises(InputError, match="MMG form"):
        shipid.ship_from_fit(lin)
    res = shipid.fit(tracks, ship, "mmg", h=1.0)
    bad = dataclasses.replace(res, coefficients=tuple((n, abs(v) if n == "Yvdot" else v) for n, v in res.coefficients))
    with pytest.raises(InputError, match="m_y' = -0.2.* < 0"):
        ship_from_fit(bad, ship)
    with pytest.raises(InputError, match="fitted for ship 'kvlcc2'"):
        ship_file_text(res, load_ship(FERRY))
    # a coefficient file of an mmg fit round-trips (names with '/') and predicts the same
    from shipid.engine.io.coeffile import from_dict, to_json

    again = from_dict(json.loads(to_json(res)))
    assert again.coefficients == res.coefficients
    t1 = shipid.predict(res, TurningCircle(35), duration=300).track.data
    t2 = shipid.predict(again, TurningCircle(35), duration=300).track.data
    assert np.array_equal(t1[C.PSI].to_numpy(), t2[C.PSI].to_numpy())
    assert math.isfinite(t1[C.PSI].iloc[-1])


def test_rudder_and_propeller_factors_of_a_set_go_into_the_ship_file():
    """A set that carries rudder/propeller factors (engine/factors.py: predictions apply them to the
    ship) is written with them applied to the ship-file fields, so the file still simulates the set."""
    from shipid.engine.regression import FitResult

    if "factors" not in {f.name for f in dataclasses.fields(FitResult)}:
        pytest.skip("this FitResult has no rudder/propeller factors")
    ship = load_ship("kvlcc2")
    res = shipid.fit(list(_tracks("kvlcc2"))[1:3], ship, "mmg", h=1.0)
    with_f = dataclasses.replace(res, factors=(("rudder_force", 1.2), ("wake", 0.9)))
    ident = ship_from_fit(with_f, ship)
    assert ident.rudder.f_alpha == pytest.approx(1.2 * ship.rudder.f_alpha, rel=1e-15)
    assert 1 - ident.propeller.w_P0 == pytest.approx(0.9 * (1 - ship.propeller.w_P0), rel=1e-14)
    assert ident.hull == ship_from_fit(res, ship).hull
    assert "rudder_force 1.2, wake 0.9" in ship_file_text(with_f, ship)
