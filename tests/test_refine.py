"""Output-error refinement (engine/refine): what it must do on clean MMG truth, the factors' round
trip through coefficient files, the fallback to the SVD set, and the command line.

Clean truth (the issue's target): KVLCC2 zig-zags simulated with the MMG model, fitted with lar35
(h = 1 s, the thesis' step); the refinement minimises the replay error of those same zig-zags.  Its
predictions of the manoeuvres nobody fitted (35 deg turns, and the zig-zags themselves at the
standard condition) must never be worse than the SVD set's by more than 0.5 % of the tactical
diameter or 0.2 deg of an overshoot: the refinement is regularised towards the SVD solution and
may only trade equation error for simulation error, not make the model worse where it is right.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings

import pytest

import shipid
from shipid.engine.errors import InputError, ShipidWarning
from shipid.engine.factors import apply_factors, check_factors
from shipid.engine.metrics import track_metrics

STANDARD = [("turn", shipid.TurningCircle(35.0, "starboard")), ("turn", shipid.TurningCircle(35.0, "port")),
            ("zz", shipid.ZigZag(10.0, 10.0, "starboard")), ("zz", shipid.ZigZag(20.0, 20.0, "port"))]


def _figures(ship, model=None):
    """TD in L of the turns and the first two overshoots (deg) of the zig-zags."""
    out = []
    for kind, man in STANDARD:
        res = shipid.simulate(ship, man) if model is None else shipid.predict(model, man, ship=ship)
        assert not res.diverged
        m = track_metrics(res.track, ship.L)
        out.append(("td", m["tactical_diameter_L"]) if kind == "turn" else ("os", m["overshoot_deg"][:2]))
    return out


def _assert_not_worse(ship, svd, refined):
    truth, before, after = _figures(ship), _figures(ship, svd), _figures(ship, refined)
    for (kind, t), (_, b), (_, a) in zip(truth, before, after):
        if kind == "td":
            eb, ea = abs(b / t - 1) * 100, abs(a / t - 1) * 100
            assert ea <= eb + 0.5, f"TD error {eb:.2f} % -> {ea:.2f} %"
        else:
            for tt, bb, aa in zip(t, b, a):
                assert abs(aa - tt) <= abs(bb - tt) + 0.2, f"overshoot error {bb - tt:+.2f} -> {aa - tt:+.2f} deg"


def _zigzags(ship, dt):
    mans = [shipid.ZigZag(a, a, s) for a in (10.0, 20.0) for s in ("starboard", "port")]
    return [shipid.simulate(ship, m, dt=dt, name=f"zz_{m.rudder_deg:g}_{m.first}").track for m in mans]


@pytest.fixture(scope="module")
def kvlcc2_case():
    ship = shipid.load_ship("kvlcc2")
    tracks = _zigzags(ship, 1.0)
    svd = shipid.fit(tracks, ship, "lar35", h=1.0)
    out = shipid.refine(svd, tracks, ship=ship)
    return ship, tracks, svd, out


def test_clean_kvlcc2_refinement_never_worse_than_svd(kvlcc2_case):
    ship, _, svd, out = kvlcc2_case
    assert out.accepted, out.reason
    assert out.cost_after < out.cost_before
    assert len(out.tracks) == 4 and all(te.segments >= 2 for te in out.tracks)
    _assert_not_worse(ship, svd, out.fit)
    prov = dict(out.fit.provenance)["refine"]
    assert prov["status"] == "accepted" and prov["objective_after"] < prov["objective_before"]
    assert [c[0] for c in out.checks] and not any(c[1] for c in out.checks)
    # on clean truth the refinement moves no standard manoeuvre by a warned amount (3 % TD, 1 deg)
    assert out.shifts and not [sh.words() for sh in out.shifts if sh.large]


@pytest.mark.shared_data
def test_refinement_says_where_it_moved_predictions_outside_the_data():
    """Four HSVA zig-zags (rudder <= 20 deg, drift < 13 deg): the refinement improves their replay and
    moves the 35 deg turns, which lie almost wholly outside that envelope.  The fit cannot say
    which set is right there, so the user is told: a warning naming the turns, and per manoeuvre the
    SVD and refined figures -- the same figures `predict` gives with each set at that condition."""
    from conftest import SHARED_DATA

    from shipid.engine.condition import measured_condition

    files = [SHARED_DATA / f"HSVA_CPMC_KVLCC2_{k}.dat" for k in ("Z_10_10_P", "Z_10_10_S", "Z_20_10_P", "Z_20_10_S")]
    if not all(f.is_file() for f in files):
        pytest.skip(f"shared data not found in {SHARED_DATA}")
    ship = shipid.load_ship("kvlcc2_simman")
    tracks = [shipid.read_track(f) for f in files]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        svd = shipid.fit(tracks, ship, "lar35")
    with pytest.warns(ShipidWarning, match="moved predictions that lie mostly outside the fitted data") as rec:
        out = shipid.refine(svd, tracks, ship=ship)
    assert out.accepted, out.reason
    moved = [str(w.message) for w in rec if "moved predictions" in str(w.message)][0]
    assert "35 deg turn to port" in moved and "tactical diameter" in moved
    cond = measured_condition(tracks[0], ship)
    where = f"at {cond.speed:.4g} m/s, {cond.rps:.4g} rps (measured)"
    sh = {s.manoeuvre: s for s in out.shifts if s.figure == "tactical_diameter_L"}[f"35 deg turn to port {where}"]
    assert sh.large and sh.outside > 0.9
    for fit, value in ((svd, sh.svd), (out.fit, sh.refined)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = shipid.predict(fit, shipid.TurningCircle(35.0, "port"), ship=ship, speed=cond.speed, rps=cond.rps)
        assert track_metrics(res.track, ship.L)["tactical_diameter_L"] == pytest.approx(value, rel=1e-9)
    exits = dict(res.track.meta.extra)["envelope_exits"]
    t = res.track.data["t_s"]
    assert sum(e["t_end_s"] - e["t_start_s"] for e in exits) / (t.iloc[-1] - t.iloc[0]) == pytest.approx(sh.outside)
    assert "* 35 deg turn to port" in out.summary()
    assert any(r[0] == sh.manoeuvre for r in dict(out.fit.provenance)["refine"]["shifts"])


def test_clean_second_ship_refinement_never_worse_than_svd():
    """The same on a differently proportioned ship file (tests/ships/ferry.toml): nothing KVLCC2-specific."""
    from pathlib import Path

    ship = shipid.load_ship(str(Path(__file__).parent / "ships" / "ferry.toml"))
    dt = round(ship.L / ship.approach_speed / 20, 2)
    tracks = _zigzags(ship, dt)
    svd = shipid.fit(tracks, ship, "lar35")
    out = shipid.refine(svd, tracks, ship=ship)
    assert out.cost_after <= out.cost_before
    _assert_not_worse(ship, svd, out.fit)


def test_factors_round_trip_and_apply_in_predictions(kvlcc2_case, tmp_path):
    ship, _, _, out = kvlcc2_case
    from dataclasses import replace

    strong = replace(out.fit, factors=(("rudder_force", 1.3),))
    path = shipid.write_coefficients(strong, tmp_path / "c.json")
    back = shipid.read_coefficients(path)
    assert back.factors == (("rudder_force", 1.3),)
    # the factor is used by every prediction: a 30 % stronger rudder turns tighter
    td = [track_metrics(shipid.predict(f, shipid.TurningCircle(35.0)).track, ship.L)["tactical_diameter_L"]
          for f in (replace(strong, factors=()), back)]
    assert td[1] < 0.97 * td[0]
    # and it is the ship file's rudder model multiplied: F_N scales with f_alpha
    assert apply_factors(ship, {"rudder_force": 1.3}).rudder.f_alpha == pytest.approx(1.3 * ship.rudder.f_alpha)
    doc = json.loads(path.read_text())
    doc["factors"] = {"rudder_force": "big"}
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="field 'factors'.*rudder_force"):
        shipid.read_coefficients(bad)
    with pytest.raises(InputError, match="unknown factor"):
        check_factors({"rudder": 1.0})
    # a sequential fit may not fix coefficients that hold only together with their factors
    tracks = _zigzags(ship, 1.0)[:2]
    with pytest.raises(InputError, match="fixed: the set carries rudder/propeller factors \\(rudder_force 1.3"):
        shipid.fit(tracks, ship, "lar35", h=1.0, fixed=back)
    shipid.write_track(tracks[0], tmp_path / "zz.csv")
    proc = subprocess.run([sys.executable, "-m", "shipid", "fit", str(tmp_path / "zz.csv"), "--h", "1", "--fix",
                           str(path), "--out", str(tmp_path / "seq.json")], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 2 and "--fix" in proc.stderr and "factors" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "seq.json").exists()
    with pytest.raises(InputError, match="outside"):
        check_factors({"wake": 50.0})


def test_unstable_set_is_reported_and_rejected_not_crashed(kvlcc2_case, monkeypatch):
    """A set that diverges in segments: the divergences are reported with their times; if the
    refined set's standard manoeuvres diverge, the SVD set comes back with the reason."""
    from dataclasses import replace

    import shipid.engine.refine.core as core

    ship, tracks, svd, _ = kvlcc2_case
    coeffs = dict(svd.coefficients)
    for name in ("Nur", "Nuur"):                 # yaw damping of the wrong sign: unstable in yaw
        coeffs[name] = -3.0 * coeffs[name]
    bad = replace(svd, coefficients=tuple(coeffs.items()))
    out = shipid.refine(bad, tracks, ship=ship, max_iter=3, factors=())
    assert any(te.diverged_before for te in out.tracks)
    t_end = max(float(t.data["t_s"].iloc[-1]) for t in tracks)
    for te in out.tracks:            # (segment start, time it diverged), inside the track
        assert all(0.0 <= a < b <= t_end for a, b in te.diverged_before)
    assert all(math.isfinite(v) for te in out.tracks for v in te.before.values())
    assert "diverged at" in out.summary()
    monkeypatch.setattr(core, "_standard_runs",
                        lambda *a: {"35 deg turn to port": (True, "speed above 3 U", {}, math.nan)})
    with pytest.warns(ShipidWarning, match="refinement rejected: standard manoeuvre"):
        out = shipid.refine(svd, tracks[:2], ship=ship, factors=())
    assert not out.accepted and "35 deg turn to port" in out.reason
    # the stub says the SVD set diverges there as well: the reason must not imply the fallback is safe
    assert "the SVD set diverges on 1 of them too" in out.reason
    assert out.fit.coefficients == svd.coefficients and out.fit.factors == svd.factors
    prov = dict(out.fit.provenance)          # 'refine' means refined; a rejected attempt is kept apart
    assert "refine" not in prov and prov["refine_attempt"]["status"] == "rejected"


def test_a_set_that_diverges_in_every_segment_is_named_so(kvlcc2_case):
    """Surge resistance of the wrong sign and 1e4 times too large: every segment diverges on its first
    step, the objective is flat, and the reason says that the SVD set itself is the problem."""
    from dataclasses import replace

    ship, tracks, svd, _ = kvlcc2_case
    coeffs = dict(svd.coefficients)
    coeffs["Xuu"] *= -1e4
    with pytest.warns(ShipidWarning, match=r"every one of the \d+ segments diverges with the SVD set"):
        out = shipid.refine(replace(svd, coefficients=tuple(coeffs.items())), tracks, ship=ship)
    assert out.status == "no improvement"
    assert all(len(te.diverged_before) == te.segments for te in out.tracks)


def test_evaluation_limit_is_not_convergence(kvlcc2_case):
    """MINPACK stopping at its evaluation limit has not found a minimum: the SVD set comes back
    with a warning that says so and how to go further (the issue: a refinement that does not
    converge gives a warning and the SVD set)."""
    ship, tracks, svd, _ = kvlcc2_case
    with pytest.warns(ShipidWarning, match="refinement not converged: .*evaluation limit \\(1, --refine-iterations\\)"):
        out = shipid.refine(svd, tracks, ship=ship, max_iter=1)
    assert out.status == "not converged" and not out.accepted
    assert out.fit.coefficients == svd.coefficients and out.fit.factors == svd.factors


def test_ship_without_hull_model_is_checked_at_the_measured_condition(kvlcc2_case):
    """A ship file without [hull] cannot trim rps, so the standard manoeuvres are predicted at the
    tracks' measured condition only; that is not a divergence and must not reject the refinement."""
    from dataclasses import replace

    ship, tracks, svd, _ = kvlcc2_case
    bare = replace(ship, hull=None)
    out = shipid.refine(svd, tracks, ship=bare)
    assert out.checks and all("(measured)" in name for name, _, _ in out.checks)
    assert out.accepted, out.reason
    assert not any(diverged for _, diverged, _ in out.checks)


@pytest.mark.parametrize("kw, msg", [
    ({"weight": -1.0}, "weight must be a number >= 0"), ({"weight": "0.01"}, "weight must be a number"),
    ({"weight": True}, "weight must be a number"), ({"segment": "10"}, "segment must be a number"),
    ({"factors": ("rudder",)}, "unknown factor"), ({"factors": "rudder_force"}, "factors must be a tuple"),
    ({"factors": None}, "factors must be a tuple"), ({"factors": ("wake", "wake")}, "wake given twice"),
    ({"terms": "Yv"}, "terms must be a tuple"), ({"max_iter": 5.0}, "whole number 1..10000"),
    ({"max_iter": 0}, "whole number 1..10000"), ({"threads": -1}, "threads must be a whole number >= 1"),
    ({"threads": 1.5}, "threads must be"), ({"check": "no"}, "check must be True or False")])
def test_settings_are_checked(kw, msg):
    with pytest.raises(InputError, match=msg):
        shipid.RefineSettings(**kw).validated()


def test_a_set_that_cannot_be_simulated_is_not_refined(kvlcc2_case):
    """Added masses that make the mass matrix non-positive: no start to refine from.  Said at once
    (before any solver work), and the SVD set comes back, so `fit --refine` still writes it."""
    from dataclasses import replace

    ship, tracks, svd, _ = kvlcc2_case
    coeffs = dict(svd.coefficients)
    coeffs["Yvdot"] = 2.0 * ship.mass.m                  # m - Yvdot < 0
    bad = replace(svd, coefficients=tuple(coeffs.items()))
    steps = []
    with pytest.warns(ShipidWarning, match="refinement skipped: the SVD set cannot be simulated"):
        out = shipid.refine(bad, tracks, ship=ship, progress=lambda f, t: steps.append(t))
    assert out.status == "skipped" and out.evaluations == 0 and out.fit.coefficients == bad.coefficients
    assert steps == ["refinement skipped"]


def test_cli_refine_options_are_checked_before_any_work(tmp_path):
    track = str(shipid.sample_tracks_dir() / "zigzag_10_10_starboard.csv")
    for opt, msg in ((["--refine-iterations", "2.5"], "--refine-iterations: expected a whole number"),
                     (["--refine-signals", "psi=1,psi=2"], "psi given twice"),
                     (["--refine-terms", ","], "an empty name"),
                     (["--refine-factors", "wake,wake"], "wake given twice"),
                     (["--refine-segment", "300,0"], "must be > 0"),
                     (["--refine-segment", "300,300"], "300 given twice")):
        proc = subprocess.run([sys.executable, "-m", "shipid", "fit", track, "--refine", *opt, "--out",
                               str(tmp_path / "c.json")], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2 and msg in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
        assert not (tmp_path / "c.json").exists()


def test_cli_fit_refine(tmp_path):
    out = tmp_path / "c.json"
    tracks = [str(p) for p in sorted(shipid.sample_tracks_dir().glob("zigzag_10*.csv"))]
    cmd = [sys.executable, "-m", "shipid", "fit", *tracks, "--set", "linear", "--h", "1", "--refine",
           "--refine-iterations", "6", "--refine-factors", "rudder_force", "--refine-segment", "100,200",
           "--out", str(out)]
    with warnings.catch_warnings():
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "multiple-shooting RMS per track" in proc.stdout
    doc = json.loads(out.read_text())
    ref = doc["provenance"].get("refine") or doc["provenance"]["refine_attempt"]
    assert ref["status"] == "accepted" and "rudder_force" in doc["factors"]   # converges in 6 evaluations
    assert ref["segment_s"] == [100.0, 200.0]
    bad = subprocess.run(cmd[:-2] + ["--refine-weight", "-1", "--out", str(tmp_path / "d.json")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "shipid: error:" in bad.stderr and "Traceback" not in bad.stderr


def test_sensitivity_jacobian_matches_central_differences():
    """The compiled forward sensitivities (variational equations riding on the same RK4 steps) give
    the Jacobian of the objective; central differences of the objective itself, step 1e-5 in the
    scaled parameters, agree to their truncation error (~1e-5 relative per column here), for hull
    coefficients and the rudder-force factor; the wake factor's column is the forward-difference one."""
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np

    from shipid.engine.refine.core import _jacobian, _problem
    from shipid.engine.regression.data import regression_data

    ship = shipid.load_ship("kvlcc2")
    tracks = [t for t in shipid.read_tracks(shipid.sample_tracks_dir()) if t.name.startswith("zigzag_10")]
    res = shipid.fit(tracks, ship, "lar35", h=1.0)
    prob = _problem(res, tracks, ship, regression_data(tracks, ship, res.settings),
                    shipid.RefineSettings(factors=("rudder_force", "wake")))
    p = np.random.default_rng(1).normal(0.0, 0.05, len(prob.names))
    with ThreadPoolExecutor(2) as pool:
        f0, J = _jacobian(prob, p, pool)
    r0, _ = prob.simulate(p)
    assert np.allclose(prob.vector(p, r0), f0, rtol=1e-12, atol=1e-15)   # the same residuals as the shooting
    for j in range(p.size):
        q1, q2 = p.copy(), p.copy()
        q1[j] += 1e-5
        q2[j] -= 1e-5
        col = (prob.vector(q1, prob.simulate(q1)[0]) - prob.vector(q2, prob.simulate(q2)[0])) / 2e-5
        err = np.abs(J[:, j] - col).max() / np.abs(col).max()
        assert err < 1e-4, f"{prob.names[j]}: relative error {err:.2e}"


def test_several_segment_lengths_make_one_objective():
    """With segment lengths a and b every track is cut both ways, in one objective: with as many
    residual rows per length, its value is the mean of the objectives of a alone and of b alone (the
    regularisation is 0 at the SVD start), and its sensitivities stay those of the shooting.  The
    default is `lengths` (7) ship lengths at the data's median speed."""
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np

    from shipid.engine.refine.core import _jacobian, _problem
    from shipid.engine.regression.data import regression_data

    ship = shipid.load_ship("kvlcc2")
    tracks = [t for t in shipid.read_tracks(shipid.sample_tracks_dir()) if t.name.startswith("zigzag_10")]
    res = shipid.fit(tracks, ship, "lar35", h=1.0)
    data = regression_data(tracks, ship, res.settings)

    def objective(segment, p=None):
        prob = _problem(res, tracks, ship, data, shipid.RefineSettings(segment=segment))
        q = np.zeros(len(prob.names)) if p is None else p
        f = prob.vector(q, prob.simulate(q)[0])
        return float(f @ f), prob

    ja, pa = objective(150.0)
    jb, pb = objective(400.0)
    jab, pab = objective((150.0, 400.0))
    assert jab == pytest.approx(0.5 * (ja + jb), rel=1e-12)
    assert pab.seg_a.size == pa.seg_a.size + pb.seg_a.size
    U = float(np.median(np.hypot(data["u_mps"], data["v_mps"])))
    _, pdef = objective(None)
    assert shipid.RefineSettings().lengths == (7.0,)
    assert pdef.seg_a.size == objective(7.0 * ship.L / U)[1].seg_a.size
    p2 = _problem(res, tracks, ship, data, shipid.RefineSettings(lengths=(3.5, 7.0)))
    assert p2.seg_a.size == sum(objective(k * ship.L / U)[1].seg_a.size for k in (3.5, 7.0))
    p = np.random.default_rng(2).normal(0.0, 0.05, len(pab.names))
    with ThreadPoolExecutor(2) as pool:
        f0, J = _jacobian(pab, p, pool)
    j = 0                                   # one column against central differences of the objective
    q1, q2 = p.copy(), p.copy()
    q1[j] += 1e-5
    q2[j] -= 1e-5
    col = (pab.vector(q1, pab.simulate(q1)[0]) - pab.vector(q2, pab.simulate(q2)[0])) / 2e-5
    assert np.abs(J[:, j] - col).max() < 1e-4 * np.abs(col).max()


def test_refined_mmg_set_still_writes_a_ship_file(tmp_path):
    """A set in the MMG form stays in it (no Yuu/Nuu added: the ship file has no field for them),
    and its ship file carries the refined rudder factor in f_alpha."""
    ship = shipid.load_ship("kvlcc2")
    tracks = [t for t in shipid.read_tracks(shipid.sample_tracks_dir()) if t.name.startswith("zigzag")]
    out = shipid.refine(shipid.fit(tracks, ship, "mmg", h=1.0), tracks, ship=ship, max_iter=6)
    fit = out.fit
    assert fit.set_name == "mmg" and not {"Yuu", "Nuu"} & set(fit.names)
    path = shipid.write_ship_file(fit, tmp_path / "identified.toml")
    written = shipid.load_ship(str(path))
    c = dict(fit.factors).get("rudder_force", 1.0)
    assert written.rudder.f_alpha == pytest.approx(c * ship.rudder.f_alpha, rel=1e-12)
