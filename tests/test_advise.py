"""Manoeuvre-design advice (engine/advise.py, docs/advise.md): verified on MMG truth for two ships
of different proportions, the information figures' basic properties, divergent candidates, and the
command line."""
import json
import math
import warnings

import numpy as np
import pytest
from conftest import ROOT

import shipid
from shipid.engine.advise import Candidate, _candidate_dt, advise, candidate_trials
from shipid.engine.cli import json_ready
from shipid.engine.errors import ShipidWarning
from shipid.engine.noise import NoiseModel
from shipid.engine.sim import TurningCircle, ZigZag, predict, simulate

FERRY = ROOT / "tests" / "ships" / "ferry.toml"
#: the held-out manoeuvre of the verification: not in the candidate list (a 15/5 zig-zag, first
#: rudder to port, while the candidates' zig-zags are 10/10, 20/20 and 35/5 to starboard)
HELD_OUT = ZigZag(15.0, 5.0, first="port")


def _quiet(f, *a, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShipidWarning)   # envelope exits, wrong-sign hints: expected here
        return f(*a, **kw)


def _position_rms_L(run, truth, L):
    """Trajectory error of a prediction against the MMG truth: RMS over the common time span of the
    distance between the predicted and the true position, in ship lengths; a diverged prediction
    counts as infinitely wrong."""
    if run.diverged:
        return math.inf
    tp, tt = run.track.data["t_s"].to_numpy(), truth.data["t_s"].to_numpy()
    t = tt[tt <= min(tp[-1], tt[-1])]
    dx = np.interp(t, tp, run.track.data["x_m"]) - np.interp(t, tt, truth.data["x_m"])
    dy = np.interp(t, tp, run.track.data["y_m"]) - np.interp(t, tt, truth.data["y_m"])
    return float(np.sqrt(np.mean(dx ** 2 + dy ** 2))) / L


def _noisy(track, ship, seed):
    """RTK-grade logging (0.02 m, 0.05 deg) at about 20 samples per ship length sailed, >= 1 Hz."""
    rate = max(1.0, round(20.0 * ship.approach_speed / ship.L))
    return NoiseModel.preset("rtk", rate_hz=rate, seed=seed).apply(track)


@pytest.mark.parametrize("noise", [False, True], ids=["clean", "rtk"])
@pytest.mark.parametrize("ship_spec", ["kvlcc2", FERRY], ids=["kvlcc2", "ferry"])
def test_the_top_ranked_trial_improves_a_held_out_prediction_more_than_the_lowest(ship_spec, noise):
    """The advice checked against what actually happens, with the ship's MMG model as the truth.

    Start: one 10/10 zig-zag (MMG, clean or with RTK noise), fitted with lar35 at the default
    settings -- deficient: the surge terms and the cubic drift terms are weakly determined (thesis
    ch. 8-9).  The advice ranks the candidates with the *fitted* model's predictions.  Then the
    top-ranked and the lowest-ranked rated trial (a diverged candidate is not rated) are run with the
    MMG truth (noisy like the start when noisy), each is added to the zig-zag and refitted, and both
    refits predict the held-out 15/5 zig-zag to port.  Metric: trajectory RMS against the MMG truth
    of that zig-zag, in ship lengths.  The top-ranked trial must give the smaller error.

    Measured (docs/advise.md#verification): clean -- KVLCC2 top zig-zag 35/5 0.0048 L vs
    acceleration 0.0078 L; ferry top zig-zag 20/20 0.0013 L vs acceleration 0.029 L; RTK noise -- KVLCC2
    35/5 0.014 L vs acceleration 0.056 L, ferry 35/5 0.0095 L vs acceleration 0.049 L.
    """
    ship = shipid.load_ship(ship_spec)
    zz = simulate(ship, ZigZag(10.0)).track
    if noise:
        zz = _noisy(zz, ship, seed=0)
    base = _quiet(shipid.fit, [zz], ship, "lar35")
    adv = _quiet(advise, base, [zz], ship)
    rated = adv.table[~adv.table["diverged"]]
    assert len(rated) >= 2
    top, bottom = (adv.candidate(lab) for lab in (rated["trial"].iloc[0], rated["trial"].iloc[-1]))
    assert top.label != bottom.label
    step = _candidate_dt(ship, dict(base.provenance)["h_s"], None)
    truth = simulate(ship, HELD_OUT, dt=step).track
    errors = {}
    for c in (top, bottom):
        trial = simulate(ship, c.manoeuvre, duration=c.duration, dt=step).track      # the MMG truth
        if noise:
            trial = _noisy(trial, ship, seed=100)
        refit = _quiet(shipid.fit, [zz, trial], ship, "lar35")
        errors[c.label] = _position_rms_L(_quiet(predict, refit, ship, HELD_OUT, dt=step), truth, ship.L)
    assert math.isfinite(errors[top.label]), errors
    assert errors[top.label] < errors[bottom.label], (adv.table[["trial", "min_sv_gain"]], errors)


@pytest.mark.parametrize("ship_spec", ["kvlcc2", FERRY], ids=["kvlcc2", "ferry"])
def test_targeted_advice_picks_the_trial_that_predicts_the_target_best(ship_spec):
    """Targeted advice (c-optimality, docs/advise.md#targeted-advice-c-optimality) checked on MMG truth.

    Start: 10/10 and 20/20 zig-zags to starboard (MMG, clean), fitted with lar35 at the default
    settings; target: the tactical diameter of the 35 deg turn to starboard -- an extrapolation from
    zig-zags.  The advice ranks the candidates by the linearised standard deviation of that figure
    with each trial added.  The top-ranked and the lowest-ranked rated trial are run with the MMG
    truth, added, refitted, and the refits predict the 35 deg turn: the top-ranked trial must give
    the smaller tactical-diameter error against the truth, and must lower the predicted sd."""
    from shipid.engine.metrics import track_metrics

    ship = shipid.load_ship(ship_spec)
    zz = [simulate(ship, ZigZag(a)).track for a in (10.0, 20.0)]
    base = _quiet(shipid.fit, zz, ship, "lar35")
    adv = _quiet(advise, base, zz, ship, target="turning:35:starboard")
    assert adv.by == "target" and adv.target["sd"] > 0 and "c-optimality" in adv.criterion
    # the turn is an extrapolation from two zig-zags (their drift and yaw rate stay far below it),
    # and the advice says so next to the sd that cannot cover it
    assert adv.target["outside_envelope"] > 0.5 and "outside the fitted envelope" in adv.words()
    rated = adv.table[~adv.table["diverged"]]
    assert list(rated["target_ratio"]) == sorted(rated["target_ratio"])
    assert rated["target_ratio"].iloc[0] < 1.0
    top, bottom = (adv.candidate(lab) for lab in (rated["trial"].iloc[0], rated["trial"].iloc[-1]))
    step = _candidate_dt(ship, dict(base.provenance)["h_s"], None)
    target = TurningCircle(35.0, "starboard")
    true_td = track_metrics(simulate(ship, target, dt=step).track, ship.L)["tactical_diameter_L"]
    err = {}
    for c in (top, bottom):
        trial = simulate(ship, c.manoeuvre, duration=c.duration, dt=step).track
        refit = _quiet(shipid.fit, zz + [trial], ship, "lar35")
        run = _quiet(predict, refit, ship, target, dt=step)
        err[c.label] = (math.inf if run.diverged else
                        abs(track_metrics(run.track, ship.L)["tactical_diameter_L"] / true_td - 1))
    assert math.isfinite(err[top.label]) and err[top.label] < err[bottom.label], (adv.table[["trial", "target_ratio"]],
                                                                                   err)


@pytest.mark.parametrize("spec, msg", [("circle:35", "target must be like"), ("turning:90", "in (0, 45]"),
                                       ("turning:abc", "must be a number"), ("zigzag:20@advance_L", "figure must be"),
                                       ("turning:1:2:3", "target must be like")])
def test_bad_targets_are_named(spec, msg):
    from shipid.engine.advise import parse_target
    from shipid.engine.errors import InputError

    with pytest.raises(InputError, match=msg.replace("(", r"\(").replace(")", r"\)").replace("]", r"\]")):
        parse_target(spec)


def test_information_only_grows_and_a_repeat_adds_about_sqrt2():
    """With the column scaling of the current data held fixed, stacking rows can only raise every
    singular value (the Gram matrix gains a positive semi-definite term): every ratio >= 1, every
    log-det gain >= 0.  Repeating the fitted trial (the 10/10 zig-zag, predicted by a fit that
    reproduces it) doubles A^T A: every singular value grows by about sqrt 2, the weak directions get
    'little change'."""
    ship = shipid.load_ship("kvlcc2")
    zz = simulate(ship, ZigZag(10.0)).track
    res = _quiet(shipid.fit, [zz], ship, "lar35")
    adv = advise(res, [zz], ship)
    rated = adv.table[~adv.table["diverged"]]
    for eq in "XYN":
        assert (rated[f"ratio_{eq}"] >= 1 - 1e-9).all() and (rated[f"d_opt_{eq}"] >= -1e-9).all()
        assert rated[f"min_sv_{eq}"].gt(0).all()
    rep = adv.table.set_index("trial").loc["zig-zag 10/10"]
    for eq in "XYN":
        assert rep[f"ratio_{eq}"] == pytest.approx(math.sqrt(2), rel=0.03)
    assert "little change" in rep["resolves"]
    # the ranking is the stated criterion, best first
    assert list(rated["min_sv_gain"]) == sorted(rated["min_sv_gain"], reverse=True)
    assert adv.by == "min_sv" and "geometric mean" in adv.words()
    by_d = advise(res, [zz], ship, by="d_opt")
    rd = by_d.table[~by_d.table["diverged"]]
    assert list(rd["d_opt"]) == sorted(rd["d_opt"], reverse=True) and "D-optimality" in by_d.words()
    # per-minute figures are consistent with the totals
    r0 = rated.iloc[0]
    assert r0["d_opt_per_min"] == pytest.approx(r0["d_opt"] / (r0["duration_s"] / 60))
    assert r0["min_sv_gain_per_min"] == pytest.approx(r0["min_sv_gain"] ** (60 / r0["duration_s"]))
    # every standard trial is in the table, and the Advice serialises to JSON
    assert sorted(adv.table["trial"]) == sorted(c.label for c in candidate_trials(ship))
    json.dumps(json_ready(adv.to_dict()), allow_nan=False)


def test_divergent_and_impossible_candidates_are_ranked_last_with_the_reason():
    """A turning-circle-only fit (thesis Fig. 8.8: unstable) cannot separate Y|v|r from Y|r|v (v and r
    keep their signs); its predictions of the zig-zags diverge.  The advice must not crash: those
    candidates are ranked last, not rated, with the divergence reason; a candidate that cannot be
    simulated at all says why; the unresolved directions are named, and a turning circle (v and r
    again of constant sign) leaves them unresolved."""
    ship = shipid.load_ship("kvlcc2")
    tc = simulate(ship, TurningCircle(35.0)).track
    res = _quiet(shipid.fit, [tc], ship, "lar35")
    assert any(e.unresolved for e in res.equations)
    cands = candidate_trials(ship) + [Candidate("not a manoeuvre", "zigzag please")]
    adv = _quiet(advise, res, [tc], ship, candidates=cands)
    t = adv.table
    div = t[t["diverged"]]
    assert len(div) >= 2 and (div["rank"] > t[~t["diverged"]]["rank"].max()).all()
    assert div["reason"].str.contains("diverged at t =").any()
    assert t.set_index("trial").loc["not a manoeuvre", "reason"].startswith("cannot be simulated")
    assert div[["min_sv_gain", "d_opt"]].isna().all().all()
    unresolved = [d for d in adv.weak if d.unresolved]
    assert {d.equation for d in unresolved} == {"Y", "N"}
    assert any("|v|r" in d.combination and "|r|v" in d.combination for d in unresolved)
    turn_port = t.set_index("trial").loc["turning 35 deg port"]
    assert not turn_port["diverged"] and "unresolved" in turn_port["resolves"]
    assert "not rated" in adv.words()


def test_cli_advise(cli, tmp_path):
    """`shipid advise` on a track (fitting lar35 itself) and on a coefficient file (--by d_opt --json);
    bad input is one line naming the problem, exit 2."""
    ship = shipid.load_ship("kvlcc2")
    zz = simulate(ship, ZigZag(10.0)).track
    track = shipid.write_track(zz, tmp_path / "zz.csv")
    r = cli("advise", track, "--top", "3")
    assert r.returncode == 0, r.stderr
    assert "fitted set 'lar35'" in r.stdout and "ranked by min_sv" in r.stdout and "duration_s: s" in r.stdout
    assert "\n1. " in r.stdout and "\n3. " in r.stdout and "\n4. " not in r.stdout

    coeffs = tmp_path / "c.json"
    shipid.write_coefficients(_quiet(shipid.fit, [shipid.read_track(track)], ship, "lar35"), coeffs)
    r = cli("advise", track, "--coefficients", coeffs, "--by", "d_opt", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["by"] == "d_opt" and len(out["trials"]) == 12
    gains = [t["d_opt"] for t in out["trials"] if not t["diverged"]]
    assert gains == sorted(gains, reverse=True) and out["trials"][0]["rank"] == 1

    r = cli("advise", track, "--top", "0")
    assert r.returncode == 2 and r.stderr.strip() == "shipid: error: --top: must be >= 1, got 0"
    r = cli("advise", track, "--coefficients", tmp_path / "missing.json")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "missing.json" in r.stderr
    r = cli("advise", track, "--coefficients", coeffs, "--target", "turning:35:port", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["by"] == "target" and out["target"]["label"] == "tactical_diameter_L of turning 35 port"
    assert 0.0 <= out["target"]["outside_envelope"] <= 1.0
    ratios = [t["target_ratio"] for t in out["trials"] if not t["diverged"]]
    assert ratios == sorted(ratios) and 0 < ratios[0] < 1
    r = cli("advise", track, "--coefficients", coeffs, "--target", "circle:35")
    assert r.returncode == 2 and "target must be like" in r.stderr
    r = cli("advise", track, "--coefficients", coeffs, "--by", "target")
    assert r.returncode == 2 and "needs a target manoeuvre" in r.stderr
