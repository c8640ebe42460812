"""Identification on MMG KVLCC2 tracks (thesis §8.1, docs/verification.md) and the solver's diagnostics.

The reference tracks are the shipped sample tracks (MMG model, RK4 0.5 s, written at 1 s); the
fit sees only t, x, y, psi, rudder and rps and differentiates the positions itself (h = 1 s).
"""
import json
import math

import numpy as np
import pytest
from conftest import SAMPLES

from shipid.engine import columns as C
from shipid.engine.errors import InputError
from shipid.engine.io import tracks_in_dir
from shipid.engine.io.coeffile import from_dict, load_fit, save_fit, to_csv, to_json
from shipid.engine.metrics import track_metrics
from shipid.engine.regression import FitSettings, fit, reference_primed, regression_data, solve_equation
from shipid.engine.regression.terms import TermSet, preset
from shipid.engine.ship import load_ship
from shipid.engine.sim import TurningCircle, ZigZag, predict, simulate
from shipid.engine.track import Track, TrackMeta

FOUR = ["acceleration", "zigzag_10_10_starboard", "zigzag_20_20_starboard", "turning_35_starboard"]


@pytest.fixture(scope="module")
def ship():
    return load_ship("kvlcc2")


@pytest.fixture(scope="module")
def tracks():
    return {t.name: t for t in tracks_in_dir(SAMPLES)}


@pytest.fixture(scope="module")
def merged(ship, tracks):
    return fit([tracks[n] for n in FOUR], ship, preset("lar35"), FitSettings(h=1.0))


def _truth(ship, man):
    return track_metrics(simulate(ship, man).track, ship.L)


def test_straight_acceleration_gives_surge_added_mass_and_resistance(ship, tracks):
    """Thesis Table 8.2: from straight acceleration Xudot' ~ -0.022 (= -m'_x) and Xuu' ~ -0.022
    (= -R0').  Target: within 1 %.  With the full lar35 set the Y and N regressors are identically
    zero: the diagnostics must say so rather than fail."""
    full = fit([tracks["acceleration"]], ship, preset("lar35"), FitSettings(h=1.0))
    small = fit([tracks["acceleration"]], ship, TermSet.from_names("Xudot,Xuu,Xuuu"), FitSettings(h=1.0))
    for r in (full, small):
        nd = r.primed_dict
        assert nd["Xudot"] == pytest.approx(-0.022, rel=0.01)
        assert nd["Xuu"] == pytest.approx(-0.022, rel=0.01)
    # the excluded-coefficient fit gives exactly the same values (thesis §8.1.1)
    assert full.primed_dict["Xudot"] == pytest.approx(small.primed_dict["Xudot"], rel=1e-9)
    assert math.isfinite(small.equation("X").condition_number)
    y = full.equation("Y")
    assert y.rank == 0 and any("identically zero" in w for w in y.warnings)
    assert all(v == 0.0 for v in y.values)
    assert len(y.unresolved) == len(y.names)


def test_turning_circle_only_set_is_ill_posed_and_unstable(ship, tracks):
    """On a steady turn r > 0 and v < 0 throughout, so |r|v = -|v|r: Y|r|v and Y|v|r (and the N pair)
    only enter as one combination.  The diagnostics must name these pairs; the set is unstable
    (thesis Fig. 8.8): predicting a zig-zag with it diverges, and the run stops with a reason."""
    r = fit([tracks["turning_35_starboard"]], ship, preset("lar35"), FitSettings(h=1.0))
    for eq, pair in (("Y", {"Y|r|v", "Y|v|r"}), ("N", {"N|r|v", "N|v|r"})):
        e = r.equation(eq)
        assert e.condition_number == math.inf or e.condition_number > 1e12
        assert any({n for n, _ in u.weights} == pair for u in e.unresolved), [u.words for u in e.unresolved]
        assert any("not separable" in u.words for u in e.unresolved)
    for man in (ZigZag(20), ZigZag(10)):
        res = predict(r, ship, man)
        assert res.diverged and "diverged at t =" in res.reason
        assert np.isfinite(res.track.data.select_dtypes("number").to_numpy()).all()


def test_merged_four_manoeuvre_fit_predicts_turn_and_zigzag(ship, merged):
    """docs/verification.md / thesis §8.3.2: the set from acceleration + 10/10 + 20/20 + 35 deg turn (all to
    starboard) predicts the 35 deg turning circle tactical diameter within 3 % and the 20/20 first
    overshoot within 1 deg of the MMG truth."""
    for e in merged.equations:
        assert e.rank == len(e.names) and not e.unresolved
    tc = track_metrics(predict(merged, ship, TurningCircle(35)).track, ship.L)
    assert tc["tactical_diameter_L"] == pytest.approx(_truth(ship, TurningCircle(35))["tactical_diameter_L"], rel=0.03)
    zz = track_metrics(predict(merged, ship, ZigZag(20)).track, ship.L)
    assert zz["overshoot_deg"][0] == pytest.approx(_truth(ship, ZigZag(20))["overshoot_deg"][0], abs=1.0)


def test_merged_fit_predicts_manoeuvres_it_was_not_fitted_on(ship, merged):
    """Port-side turn and port-first zig-zags were never fitted.  The MMG propeller makes port and
    starboard differ (C2, gamma_R); the fitted polynomial hull is symmetric, the known forces carry
    the asymmetry.  Same targets as the fitted side for the turn and the 20/20; the 10/10 is the
    weakest prediction of this set (first overshoot ~ 2.7 deg high), asserted within 3 deg."""
    tc = track_metrics(predict(merged, ship, TurningCircle(35, "port")).track, ship.L)
    assert tc["tactical_diameter_L"] == pytest.approx(
        _truth(ship, TurningCircle(35, "port"))["tactical_diameter_L"], rel=0.03)
    for amp, tol in ((20, 1.0), (10, 3.0)):
        man = ZigZag(amp, first="port")
        p = predict(merged, ship, man)
        assert not p.diverged
        assert track_metrics(p.track, ship.L)["overshoot_deg"][0] == pytest.approx(
            _truth(ship, man)["overshoot_deg"][0], abs=tol)


def test_xg_terms_and_added_masses(ship, tracks):
    """With the x_G rigid-body terms (origin midship, as the MMG equations) Yvdot' comes out nearer
    the MMG -m'_y = -0.223 than with x_G = 0 (the thesis' choice), where the missing coupling
    m x_G rdot is absorbed elsewhere.  Nrdot' ~ -J'_z = -0.011 either way (within 15 %)."""
    sel = [tracks[n] for n in FOUR]
    on = fit(sel, ship, preset("lar35"), FitSettings(h=1.0, xg=True)).primed_dict
    off = fit(sel, ship, preset("lar35"), FitSettings(h=1.0, xg=False)).primed_dict
    assert abs(on["Yvdot"] + 0.223) < abs(off["Yvdot"] + 0.223)
    for nd in (on, off):
        assert nd["Nrdot"] == pytest.approx(-0.011, rel=0.15)


def test_reference_values_follow_mmg(ship):
    ref = reference_primed(ship, ["Xudot", "Xuu", "Yvdot", "Nrdot", "Xrvu", "Xvr", "Yur"])
    assert ref["Xudot"] == pytest.approx(-0.022) and ref["Yvdot"] == pytest.approx(-0.223)
    assert ref["Nrdot"] == pytest.approx(-0.011) and ref["Xrvu"] is None
    assert ref["Xvr"] == pytest.approx(0.002 + 0.223) and ref["Yur"] == pytest.approx(0.083 - 0.022)


# ----------------------------------------------------------------------------- solver

def test_svd_equals_least_squares_at_full_rank_and_rank_truncation():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(200, 4)) * [1, 1e3, 1e-3, 10]
    x_true = np.array([2.0, -1e-3, 5e2, 0.3])
    b = A @ x_true + rng.normal(scale=1e-3, size=200)
    s = solve_equation("X", A, b, list("abcd"), rcond=0.0)
    ls = np.linalg.lstsq(A, b, rcond=None)[0]
    np.testing.assert_allclose(s.values, ls, rtol=1e-9)
    assert s.rank == 4 and s.r2 > 0.999
    # the standard errors contain the truth's deviation (~3 sigma)
    assert np.all(np.abs(np.array(s.values) - x_true) < 4 * np.array(s.std_errors))
    t = solve_equation("X", A, b, list("abcd"), rank=2)
    assert t.rank == 2 and len(t.unresolved) == 2
    r = solve_equation("X", A, b, list("abcd"), rcond=0.0, ridge=10.0)
    assert np.linalg.norm(np.array(r.values) * np.linalg.norm(A, axis=0)) < \
        np.linalg.norm(np.array(s.values) * np.linalg.norm(A, axis=0))


def test_collinear_pair_is_reported_as_a_combination():
    """x2 = -x1 exactly: only x1 - x2 is determined; the unresolved direction is (1, 1)."""
    rng = np.random.default_rng(0)
    a = rng.normal(size=100)
    A = np.column_stack([a, -a, rng.normal(size=100)])
    b = A @ [1.0, 0.5, 2.0]
    e = solve_equation("Y", A, b, ["Y|r|v", "Y|v|r", "Yuv"])
    assert e.rank == 2
    (u,) = e.unresolved
    assert dict(u.weights) == pytest.approx({"Y|r|v": 1.0, "Y|v|r": 1.0}, abs=1e-9) or \
        dict(u.weights) == pytest.approx({"Y|r|v": -1.0, "Y|v|r": -1.0}, abs=1e-9)
    assert "Y|r|v - 1·Y|v|r" in u.words or "Y|v|r - 1·Y|r|v" in u.words
    assert e.values[0] - e.values[1] == pytest.approx(0.5)


def test_sequential_fit_fixes_subset(ship, tracks, merged):
    acc = fit([tracks["acceleration"]], ship, TermSet.from_names("Xudot,Xuu,Xuuu"), FitSettings(h=1.0))
    fixed = {k: v for k, v in acc.coefficients if k in ("Xudot", "Xuu")}
    seq = fit([tracks[n] for n in FOUR[1:]], ship, preset("lar35"), FitSettings(h=1.0), fixed=fixed)
    assert seq.coefficient_dict["Xudot"] == fixed["Xudot"]
    assert "Xudot" not in seq.equation("X").names and dict(seq.equation("X").fixed) == fixed
    assert seq.primed_dict["Xudot"] == pytest.approx(-0.022, rel=0.01)


# ----------------------------------------------------------------------------- bad input

def test_bad_inputs(ship, tracks):
    acc = tracks["acceleration"]
    with pytest.raises(InputError, match="empty"):
        fit([acc], ship, TermSet("none", ()), FitSettings())
    with pytest.raises(InputError, match="Xw"):
        TermSet.from_names("Xudot,Xw")
    with pytest.raises(InputError, match="no tracks"):
        fit([], ship, preset("lar35"))
    short = Track(acc.data.iloc[:4].copy(), TrackMeta(name="short"))
    with pytest.raises(InputError, match="short"):
        fit([short], ship, preset("lar35"), FitSettings(h=1.0))
    bad = acc.data.copy()
    bad.loc[10, C.X] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        fit([Track(bad, TrackMeta(name="nan"))], ship, preset("lar35"), FitSettings(h=1.0))
    with pytest.raises(InputError, match="finer than the track's sampling"):
        fit([acc], ship, preset("lar35"), FitSettings(h=0.5))
    with pytest.raises(InputError, match="rank"):
        FitSettings(rank=(("Q", 3),)).validated()


# ----------------------------------------------------------------------------- files and CLI

def test_coefficient_file_round_trip_and_validation(tmp_path, merged):
    p = save_fit(merged, tmp_path / "c.json")
    back = load_fit(p)
    assert back == merged and to_json(back) == to_json(merged)
    doc = json.loads(p.read_text())
    for k in ("coefficients", "nondimensional", "diagnostics"):
        assert k in doc
    for eq in "XYN":
        assert {"singular_values", "condition_number", "condition_number_unscaled", "rank", "residual_rms",
                "r2", "unresolved"} <= set(doc["diagnostics"][eq])
    with pytest.raises(InputError, match="exists"):
        save_fit(merged, p)
    bad = dict(doc, coefficients={**doc["coefficients"], "Xzz": 1.0})
    with pytest.raises(InputError, match="Xzz"):
        from_dict(bad)
    with pytest.raises(InputError, match="schema"):
        from_dict({**doc, "schema": "other"})
    rows = to_csv(merged).splitlines()
    assert rows[0].startswith("name,equation,value_SI,unit,primed") and len(rows) == 36


def test_cli_fit_predict_and_divergence_exit_3(cli, tmp_path):
    S = SAMPLES
    r = cli("fit", *(S / f"{n}.csv" for n in FOUR), "--ship", "kvlcc2", "--set", "lar35", "--h", "1",
            "--out", tmp_path / "c.json", "--csv", tmp_path / "c.csv")
    assert r.returncode == 0, r.stderr
    assert "condition number" in r.stdout and "Xudot" in r.stdout
    r = cli("predict", tmp_path / "c.json", "--manoeuvre", "turning", "--side", "port", "--out", tmp_path / "p.csv")
    assert r.returncode == 0, r.stderr
    # turning-circle-only set: unresolved pairs in words, and a diverging zig-zag -> exit 3
    r = cli("fit", S / "turning_35_starboard.csv", "--set", "lar35", "--out", tmp_path / "tc.json")
    assert r.returncode == 0 and "not separable" in r.stdout
    r = cli("predict", tmp_path / "tc.json", "--manoeuvre", "zigzag", "--rudder", "20", "--out", tmp_path / "z.csv")
    assert r.returncode == 3 and "diverged" in r.stderr
    meta = json.loads((tmp_path / "z.meta.json").read_text())
    assert "diverged" in meta["extra"]
    r = cli("fit", S / "acceleration.csv", "--set", "Xudot,Xqq", "--out", tmp_path / "bad.json")
    assert r.returncode == 2 and "Xqq" in r.stderr


def test_force_decomposition_balances_the_equations(ship, tracks, merged):
    """Per-coefficient contributions on the fitted data: their sum is the hull force, and hull +
    known forces reproduce the inertial side to the residual RMS the fit reports."""
    from shipid.engine.regression.decompose import contribution_rms, decompose

    data = regression_data([tracks[n] for n in FOUR], ship, FitSettings(h=1.0))
    parts = decompose(merged.coefficient_dict, data, ship, xg=True)
    for eq in "XYN":
        df = parts[eq]
        names = merged.equation(eq).names
        np.testing.assert_allclose(df[list(names)].sum(axis=1), df["hull_total"], rtol=1e-12)
        resid = df["rigid_body"] - df["hull_total"] - df["known"]
        assert np.sqrt(np.mean(resid ** 2)) == pytest.approx(merged.equation(eq).residual_rms, rel=1e-9)
    rms = contribution_rms(parts)
    assert rms["Xuu"] > rms["Xuuu"]   # resistance dominates the cubic correction


def test_replay_of_a_track_with_the_fitted_set(ship, tracks, merged):
    """Replay the reference 20/20 port zig-zag's rudder and rps (open loop) from its initial state."""
    from shipid.engine.sim import FittedModel, replay_schedule

    tr = tracks["zigzag_20_20_port"]
    sched, init = replay_schedule(tr)
    assert init == pytest.approx((ship.approach_speed, 0.0, 0.0))
    res = simulate(ship, sched, model=FittedModel.from_fit(merged, ship), initial=(0.0, 0.0, 0.0) + init)
    assert not res.diverged
    assert res.track.data[C.T].iloc[-1] == pytest.approx(tr.data[C.T].iloc[-1], abs=1.0)
    # until the first reversal the open-loop replay and the closed-loop prediction get the same
    # rudder (the replay's linear between the 1 s samples): their headings must agree closely
    closed = predict(merged, ship, ZigZag(20, first="port")).track
    t_rev = min(tr.meta.get("reversal_times_s")[0], closed.meta.get("reversal_times_s")[0])
    d = res.track.data
    m = d[C.T].to_numpy() <= t_rev
    err = np.degrees(np.interp(d[C.T].to_numpy()[m], closed.data[C.T], closed.data[C.PSI]) - d[C.PSI].to_numpy()[m])
    assert np.max(np.abs(err)) < 0.02


def test_homogeneous_equation_is_flagged(ship, tracks):
    """Known forces identically zero in X (thesis Table 7.13 forces applied to a coupled set): the
    only exact solution is the trivial balance Xudot = m; the fit must warn instead of staying silent."""
    df = tracks["zigzag_20_20_starboard"].data.copy()
    df[C.FX], df[C.FY], df[C.FN] = 0.0, 0.0, 1e8
    tr = Track(df, TrackMeta(name="homogeneous"))
    r = fit([tr], ship, TermSet.from_names("Xudot,Xuu,Xvr,Yvdot,Yuv,Yur,Nrdot,Nuv,Nur"),
            FitSettings(h=1.0, known="columns"))
    assert any("homogeneous" in w for w in r.equation("X").warnings)
    assert not any("homogeneous" in w for w in r.equation("N").warnings)


def test_trim_edges_drops_one_sided_rows(ship, tracks):
    full = regression_data([tracks["turning_35_starboard"]], ship, FitSettings(h=1.0))
    trimmed = regression_data([tracks["turning_35_starboard"]], ship, FitSettings(h=1.0, trim_edges=2))
    assert len(trimmed) == len(full) - 4
    assert trimmed[C.T].iloc[0] == full[C.T].iloc[2]


def test_per_equation_threshold(ship, tracks, tmp_path):
    """A threshold on Y alone truncates Y and leaves X and N untouched; it survives the JSON file."""
    sel = [tracks["turning_35_starboard"], tracks["zigzag_20_20_starboard"]]
    base = fit(sel, ship, preset("lar35"), FitSettings(h=1.0))
    y = fit(sel, ship, preset("lar35"), FitSettings(h=1.0, rcond_eq=(("Y", 1e-2),)))
    assert y.equation("Y").rank < base.equation("Y").rank
    assert y.equation("X").values == base.equation("X").values and y.equation("N").rank == base.equation("N").rank
    assert load_fit(save_fit(y, tmp_path / "y.json")) == y
    with pytest.raises(InputError, match="per equation"):
        FitSettings(rcond_eq=(("Y", 2.0),)).validated()


def test_negative_rps_zero_weights_and_fixed_spelling(ship, tracks):
    df = tracks["zigzag_20_20_starboard"].data.copy()
    df.loc[30, C.N_PROP] = -1.0
    with pytest.raises(InputError, match="n_rps is negative"):
        fit([Track(df, TrackMeta(name="astern"))], ship, preset("linear"), FitSettings(h=1.0))
    # a zero-weight track does not count: same fit, same rows, same residual as without it
    z = tracks["zigzag_20_20_starboard"]
    alone = fit([z], ship, preset("lar35"), FitSettings(h=1.0))
    w0 = fit([z, tracks["turning_35_starboard"]], ship, preset("lar35"), FitSettings(h=1.0), weights=[1.0, 0.0])
    for a, b in zip(alone.equations, w0.equations):
        assert a.n_rows == b.n_rows and a.residual_rms == pytest.approx(b.residual_rms, rel=1e-9)
        np.testing.assert_allclose(a.values, b.values, rtol=1e-9)
    # fixing "Xvur" in a set that spells the product "Xrvu" fixes that coefficient, once
    r = fit([z], ship, preset("lar35"), FitSettings(h=1.0), fixed={"Xvur": 1.0e7})
    assert r.coefficient_dict["Xrvu"] == 1.0e7 and "Xvur" not in r.coefficient_dict
    assert "Xrvu" not in r.equation("X").names
