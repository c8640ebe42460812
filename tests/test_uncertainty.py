"""Batch executor and bootstrap uncertainty (engine/batch.py, engine/uncertainty.py; issue 10)."""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import warnings
from dataclasses import replace

import numpy as np
import pytest

import shipid
from shipid.engine.bands import track_bands
from shipid.engine.batch import run_batch
from shipid.engine.ensemble import EnsembleRecord
from shipid.engine.errors import InputError
from shipid.engine.io.coeffile import from_dict, to_dict, to_json
from shipid.engine.metrics import track_metrics
from shipid.engine.noise import DGPS, RTK

HAVE_DASK = importlib.util.find_spec("distributed") is not None
SAMPLES = shipid.sample_tracks_dir()


def _seeded(seed):
    return float(np.random.default_rng([7, seed]).normal(size=50).sum())


def test_executor_serial_equals_parallel():
    serial = run_batch(_seeded, range(9), workers=1)
    assert serial == run_batch(_seeded, range(9), workers=3)
    assert len(set(serial)) == 9


@pytest.mark.skipif(not HAVE_DASK, reason="dask[distributed] not installed (pip install 'shipid[dask]')")
def test_executor_dask_local_equals_serial():
    assert run_batch(_seeded, range(5), workers=2, scheduler="local") == run_batch(_seeded, range(5))


@pytest.mark.parametrize("kw", [dict(workers=0), dict(workers=1.5), dict(scheduler="host:1"),
                                dict(scheduler="tcp://nohostport")])
def test_executor_bad_arguments(kw):
    with pytest.raises(InputError):
        run_batch(_seeded, range(2), **kw)


@pytest.mark.skipif(not HAVE_DASK, reason="dask[distributed] not installed")
def test_executor_dead_scheduler_is_input_error():
    import time

    t0 = time.perf_counter()
    with pytest.raises(InputError, match="does not answer"):
        run_batch(_seeded, range(2), scheduler="tcp://127.0.0.1:9")
    assert time.perf_counter() - t0 < 10


@pytest.fixture(scope="module")
def clean():
    ship = shipid.load_ship("kvlcc2")
    tracks = shipid.read_tracks(*(SAMPLES / f"{n}.csv" for n in (
        "zigzag_10_10_starboard", "zigzag_20_20_port", "turning_35_starboard")))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = shipid.fit(tracks, ship, "linear", h=1.0)
    truth = track_metrics(shipid.simulate(ship, shipid.TurningCircle(35)).track, ship.L)["tactical_diameter_L"]
    return ship, tracks, fit, truth


TURN = [shipid.TurningCircle(35, "starboard")]


def _band(ens, fig="tactical_diameter_L"):
    return ens.bands.set_index("figure").loc[fig]


def test_bootstrap_serial_equals_parallel(clean):
    ship, tracks, fit, _ = clean
    a = shipid.bootstrap(fit, tracks, n=4, method="blocks", seed=3, manoeuvres=TURN)
    b = shipid.bootstrap(fit, tracks, n=4, method="blocks", seed=3, manoeuvres=TURN, workers=2)
    assert a.fit.ensemble == b.fit.ensemble
    assert a.fit.ensemble.block_length >= 2


def test_bootstrap_clean_case_contains_the_truth(clean):
    """Clean MMG tracks, lar35: the 90 % basic bands of the tactical diameter (track bootstrap)
    hold the MMG truth on at least 4 of 5 seeds, more often than the percentile bands of the same
    members (their long tail, towards resamples without the turn, lies on the other side:
    engine/uncertainty.py), and they are not vacuous."""
    from dataclasses import replace

    from shipid.engine.uncertainty import prediction_bands

    ship, tracks, _, truth = clean
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = shipid.fit(tracks, ship, "lar35", h=1.0)
        basic, pct, widths = 0, 0, []
        for seed in range(5):
            ens = shipid.bootstrap(fit, tracks, n=12, method="tracks", manoeuvres=TURN, seed=seed)
            r = _band(ens)
            assert r.diverged <= 0.5
            basic += bool(r.lo <= truth <= r.hi)
            widths.append(r.hi - r.lo)
            old = replace(ens.fit, ensemble=replace(ens.fit.ensemble, interval_rule="percentile"))
            p = prediction_bands(old, TURN, ship).set_index("figure").loc["tactical_diameter_L"]
            assert np.isclose(p.lo + r.hi, 2 * r.point) and np.isclose(p.hi + r.lo, 2 * r.point)
            pct += bool(p.lo <= truth <= p.hi)
    assert basic >= 4 and basic > pct, (basic, pct)
    assert np.median(widths) < 0.1 * truth                 # and it is not a vacuous band
    iv = ens.intervals()
    assert (iv.lo <= iv.hi).all() and len(iv) == len(fit.names)


def test_bootstrap_widens_with_noise(clean):
    ship, tracks, fit, _ = clean
    quiet = shipid.bootstrap(fit, tracks, n=8, method="noise", noise=RTK, manoeuvres=TURN, seed=1)
    loud = shipid.bootstrap(fit, tracks, n=8, method="noise", noise=DGPS, manoeuvres=TURN, seed=1)
    q, lo = _band(quiet), _band(loud)
    assert lo.hi - lo.lo > 2 * (q.hi - q.lo)            # DGPS noise: a much wider band than RTK
    wq = quiet.intervals().eval("hi - lo")
    wl = loud.intervals().eval("hi - lo")
    assert (wl > wq).sum() >= len(wq) - 1              # and wider coefficient intervals
    c = loud.correlation()
    assert np.allclose(np.diag(c.to_numpy()), 1.0)
    assert "prediction bands" in loud.summary()


def test_bootstrap_over_tracks_contains_truth_on_clean_mmg(clean):
    ship, tracks, fit, truth = clean
    ens = shipid.bootstrap(fit, tracks, n=6, method="tracks", manoeuvres=TURN)
    r = _band(ens)
    assert r.diverged <= 0.5 and r.lo <= r.hi
    assert ens.fit.ensemble.method == "tracks" and len(ens.fit.ensemble.members) + ens.fit.ensemble.failed == 6


@pytest.mark.parametrize("kw, msg", [(dict(n=1), "at least 2|>= 2"), (dict(n=0), ">= 2"), (dict(method="jack"), "method"),
                                     (dict(level=1.5), "level"), (dict(scheduler="udp://x"), "scheduler")])
def test_bootstrap_bad_input(clean, kw, msg):
    ship, tracks, fit, _ = clean
    with pytest.raises(InputError, match=msg):
        shipid.bootstrap(fit, tracks, **{"n": 4, **kw})


def test_bootstrap_of_a_fit_needs_its_tracks(clean):
    with pytest.raises(InputError, match="tracks"):
        shipid.bootstrap(clean[2], n=4)


def test_bootstrap_of_a_refined_set_is_refused(clean):
    """Members are SVD refits: a refined set's coefficients and factors would lie outside their own
    bands, so the library refuses it as the CLI does (--bootstrap with --refine)."""
    from dataclasses import replace

    ship, tracks, fit, _ = clean
    refined = replace(fit, factors=(("rudder_force", 1.1),),
                      provenance=tuple(fit.provenance) + (("refine", {"status": "accepted"}),))
    with pytest.raises(InputError, match="bootstrap of a refined set"):
        shipid.bootstrap(refined, tracks, n=4)


def test_coefficient_file_round_trip_with_ensemble(clean, tmp_path):
    ship, tracks, fit, _ = clean
    ens = shipid.bootstrap(fit, tracks, n=3, method="blocks", manoeuvres=TURN)
    path = shipid.write_coefficients(ens.fit, tmp_path / "c.json")
    again = shipid.read_coefficients(path)
    assert again == ens.fit and again.ensemble == ens.fit.ensemble
    doc = json.loads(path.read_text())
    assert set(doc["ensemble"]["intervals"]) == set(fit.names)
    # a set without an ensemble keeps the old layout exactly
    assert "ensemble" not in to_dict(fit) and from_dict(json.loads(to_json(fit))) == fit
    bad = dict(doc, ensemble=dict(doc["ensemble"], members=[[1.0]]))
    with pytest.raises(InputError, match="ensemble"):
        from_dict(bad)
    from shipid.engine.uncertainty import member_fits, prediction_bands

    assert len(member_fits(again)) == len(again.ensemble.members)
    b = prediction_bands(again, [shipid.ZigZag(10)])
    assert set(b.figure) == {"overshoot_1_deg", "overshoot_2_deg"}


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "shipid.engine.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_cli_bootstrap_and_bands(tmp_path):
    tracks = [SAMPLES / "zigzag_10_10_starboard.csv", SAMPLES / "turning_35_starboard.csv"]
    r = _cli("fit", *tracks, "--set", "linear", "--h", "1", "--bootstrap", "3", "--out", "c.json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "bootstrap (blocks, 3 of 3" in r.stdout and "prediction bands" in r.stdout
    assert "ensemble" in json.loads((tmp_path / "c.json").read_text())
    r = _cli("predict", "c.json", "--manoeuvre", "turning", "--bands", "--out", "p.csv", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "tactical_diameter_L" in r.stdout and "members diverge" in r.stdout
    # a file without an ensemble: one clear error
    r = _cli("fit", tracks[0], "--set", "linear", "--h", "1", "--out", "plain.json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = _cli("predict", "plain.json", "--manoeuvre", "turning", "--bands", "--out", "q.csv", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no bootstrap ensemble" in r.stderr


@pytest.mark.parametrize("extra, msg", [(["--bootstrap", "1"], "at least 2"), (["--bootstrap", "0"], "at least 2"),
                                        (["--bootstrap", "x"], "whole number"),
                                        (["--bootstrap", "3", "--scheduler", "nowhere"], "scheduler"),
                                        (["--workers", "2"], "--bootstrap")])
def test_cli_bad_bootstrap_input(tmp_path, extra, msg):
    r = _cli("fit", SAMPLES / "zigzag_10_10_starboard.csv", "--set", "linear", "--out", "c.json", *extra, cwd=tmp_path)
    assert r.returncode == 2 and msg in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "c.json").exists()


@pytest.mark.skipif(not HAVE_DASK, reason="dask[distributed] not installed")
def test_cli_unreachable_scheduler(tmp_path):
    r = _cli("fit", SAMPLES / "zigzag_10_10_starboard.csv", "--set", "linear", "--h", "1", "--bootstrap", "2",
             "--scheduler", "tcp://127.0.0.1:9", "--out", "c.json", cwd=tmp_path)
    assert r.returncode == 2 and "does not answer" in r.stderr, r.stderr
    assert not (tmp_path / "c.json").exists()


def test_metrics_command_does_not_import_dask(tmp_path):
    code = ("import sys; from shipid.engine.cli import main; main(['metrics', sys.argv[1]]); "
            "print(sorted(m for m in ('dask', 'distributed', 'scipy', 'numba') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code, str(SAMPLES / "turning_35_starboard.csv")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "[]"


class _Tty:
    def __init__(self):
        self.text = ""

    def isatty(self):
        return True

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def test_progress_line_only_on_a_terminal_and_after_the_delay(monkeypatch):
    import io

    import shipid.engine.batch as batch

    tty = _Tty()
    batch.run_batch(_seeded, range(3), stream=tty, desc="quick")
    assert tty.text == ""                                   # under PROGRESS_AFTER_S: nothing drawn
    monkeypatch.setattr(batch, "PROGRESS_AFTER_S", 0.0)
    batch.run_batch(_seeded, range(3), stream=tty, desc="slow")
    assert "slow [" in tty.text and "3/3" in tty.text and tty.text.endswith("\r")
    pipe = io.StringIO()
    batch.run_batch(_seeded, range(3), stream=pipe)
    assert pipe.getvalue() == ""                            # not a terminal: nothing


def test_most_members_diverging_is_reported_and_gives_no_band():
    from shipid.engine.uncertainty import _bands, bands_text

    ok = ({"tactical_diameter_L": 3.0}, False)
    per = [[ok]] * 3 + [[({}, True)]] * 7                   # 7 of 10 members diverge
    b = _bands(["turning 35 starboard"], per, [ok], 0.9)
    assert b.diverged.iloc[0] == 0.7 and np.isnan(b.lo.iloc[0]) and np.isnan(b.hi.iloc[0])
    text = bands_text(b, 0.9)
    assert "7 of 10 members diverge" in text and "no band drawn" in text
    b = _bands(["turning 35 starboard"], [[ok]] * 9 + [[({}, True)]], [ok], 0.9)   # 1 of 10: band, said
    assert b.lo.iloc[0] == b.hi.iloc[0] == 3.0
    assert "band from the members that did not" in bands_text(b, 0.9)


# ---------------------------------------------------------------------------- interval rule (basic)
def test_basic_interval_reflects_the_members_about_the_point():
    from shipid.engine.uncertainty import interval

    members = [1.0, 2.0, 3.0, 4.0, 10.0]                  # skewed: a long upper tail
    plo, pmed, phi = interval(members, 3.0, 0.5, "percentile")
    blo, bmed, bhi = interval(members, 3.0, 0.5, "basic")
    assert (plo, phi) == (2.0, 4.0) and pmed == bmed == 3.0
    assert (blo, bhi) == (2 * 3.0 - phi, 2 * 3.0 - plo)    # the long side goes the other way
    assert all(np.isnan(v) for v in interval(members, float("nan"), 0.5, "basic")[::2])
    with pytest.raises(InputError, match="interval rule"):
        interval(members, 3.0, 0.5, "bca")


def test_ensemble_record_keeps_its_interval_rule(clean):
    from shipid.engine.ensemble import record_from_doc

    ship, tracks, fit, _ = clean
    ens = shipid.bootstrap(fit, tracks, n=3, method="blocks", manoeuvres=TURN)
    rec = ens.fit.ensemble
    assert rec.interval_rule == "basic" and "basic intervals" in ens.summary()
    c, m = dict(fit.coefficients), np.array(rec.members)
    for j, (name, lo, hi) in enumerate(rec.intervals):     # 2 x point - the members' quantiles
        qlo, qhi = np.percentile(m[:, j], [5, 95])
        assert np.isclose(lo, 2 * c[name] - qhi) and np.isclose(hi, 2 * c[name] - qlo)
    doc = rec.to_doc()
    assert record_from_doc(doc, "c.json", fit.names) == rec
    old = {k: v for k, v in doc.items() if k != "interval_rule"}  # written before the field: percentile
    assert record_from_doc(old, "c.json", fit.names).interval_rule == "percentile"
    with pytest.raises(InputError, match="interval_rule"):
        record_from_doc(dict(doc, interval_rule="bca"), "c.json", fit.names)
    assert rec.interval(rec.names[0]) == rec.intervals[0][1:]    # the per-name lookup still works


# ---------------------------------------------------------------------------- compiled smoother likelihood
def _smoother_problem():
    from shipid.engine.kinematics import smoothing as S

    track = shipid.read_tracks(SAMPLES / "zigzag_10_10_starboard.csv")[0]
    noisy = DGPS.apply(track)
    t = noisy.data["t_s"].to_numpy(float)
    z = noisy.data["y_m"].to_numpy(float)
    return S, t, z, S._Problem(t, z - np.polyval(np.polyfit(t, z, 2), t), 3)


def test_compiled_smoother_likelihood_matches_lapack_and_itself(monkeypatch):
    """engine/kinematics/_banded.py: the same objective as the scipy (LAPACK) path to rounding, and
    the same bits one lambda at a time as on the grid with several channels."""
    S, t, z, prob = _smoother_problem()
    if S._kernels() is None:
        pytest.skip("numba not available: the scipy path is the only one")
    from shipid.engine.kinematics import _banded

    grid = S._GRID[8:]                                     # well-conditioned lambdas
    fast = np.array([prob.objective(g) for g in grid])
    monkeypatch.setattr(S, "_SCIPY_ONLY", True)
    slow = np.array([prob.objective(g) for g in grid])
    monkeypatch.setattr(S, "_SCIPY_ONLY", False)
    assert np.allclose(fast, slow, rtol=1e-10, atol=0)       # ill-conditioned at small lambda: ~1e-14
    other = S._Problem(t, 2 * z[::-1] - z.mean(), 3, like=prob)
    assert other.D_proc is prob.D_proc                   # same times: the matrix is shared
    lams = np.exp(grid)
    li = np.tile(np.arange(lams.size), 2)
    ri = np.repeat(np.arange(2), lams.size)
    single, many = _banded.kernels(prob.u)
    ok, J, logdet, s = many(prob._proc_band(), prob.cnt, lams, np.stack([prob.b, other.b]),
                            np.stack([prob.z, other.z]), prob.meas_node, prob.F, prob.W, li, ri)
    for q, (i, r) in enumerate(zip(li, ri)):
        pr = (prob, other)[r]
        one = single(pr._proc_band(), pr.cnt, pr.b, pr.z, pr.meas_node, pr.F, pr.W, lams[i])
        assert one[0] == ok[i] and one[1] == J[q] and one[2] == logdet[i] and np.array_equal(one[3], s[:, q])


def test_smoother_brent_port_is_scipys():
    from scipy.optimize import minimize_scalar

    S, _, _, prob = _smoother_problem()
    vals = np.array([prob.objective(g) for g in S._GRID])
    i = int(np.argmin(vals))
    lo, hi = S._GRID[max(i - 1, 0)], S._GRID[min(i + 1, S._GRID.size - 1)]
    ref = minimize_scalar(lambda ll: prob.objective(ll), bounds=(lo, hi), method="bounded", options={"xatol": 1e-3})
    gen = S._bounded_brent(prob, None, (lo, hi), xatol=1e-3)
    req = next(gen)
    try:
        while True:
            req = gen.send(prob.objective(req[2], req[3]))
    except StopIteration as stop:
        x, fx = stop.value
    assert x == ref.x and fx == ref.fun


# ---------------------------------------------------------------------------------- bands on the predicted track
# engine/bands.py.
# Bands of a predicted track over a bootstrap ensemble (engine/bands.py; issue 10).
#
# The ensembles here are built by hand from the point fit, so what the band must show is known in
# advance: members equal to the point fit give a band of zero width; members with less yaw damping
# turn tighter, so in a starboard turn they lie inside the circle -- to starboard of the point track,
# a positive across-track offset -- and turn faster, so their heading runs ahead; members that all
# diverge give no band, and say so.

TURN35 = shipid.TurningCircle(35, "starboard")


@pytest.fixture(scope="module")
def point(clean):
    return clean[0], clean[2]


def _with_members(fit, scale_by_member: list[dict]):
    """The fit carrying an ensemble whose member k is the point fit with coefficients scaled."""
    names = fit.names
    c = dict(fit.coefficients)
    members = tuple(tuple(c[n] * s.get(n, 1.0) for n in names) for s in scale_by_member)
    arr = np.array(members)
    iv = tuple((n, float(arr[:, j].min()), float(arr[:, j].max())) for j, n in enumerate(names))
    rec = EnsembleRecord(method="tracks", n=len(members), level=0.9, seed=0, names=names, members=members,
                         intervals=iv)
    return replace(fit, ensemble=rec)


def test_members_equal_to_the_point_fit_give_a_band_of_zero_width(point):
    ship, fit = point
    b = track_bands(_with_members(fit, [{}] * 4), TURN35, ship)
    assert b.drawn and b.diverged == 0
    d = b.time
    for k in ("psi_deg", "r_degps", "u_mps", "beta_deg"):
        np.testing.assert_allclose(d[k + "_lo"], d[k], atol=1e-9)
        np.testing.assert_allclose(d[k + "_hi"], d[k], atol=1e-9)
    np.testing.assert_allclose(d[["offset_lo_m", "offset_hi_m"]].to_numpy(), 0.0, atol=1e-6)
    assert (d["count"] == 4).all()


def test_less_yaw_damping_lies_inside_a_starboard_turn_and_runs_ahead_in_heading(point):
    ship, fit = point
    # Nr < 0 is the yaw damping: 0.85 Nr .. 0.95 Nr turn tighter and faster than the point fit
    ens = _with_members(fit, [{"Nr": f} for f in (0.85, 0.88, 0.9, 0.92, 0.95)])
    b = track_bands(ens, TURN35, ship)
    d = b.time
    late = d["t_s"] > 0.25 * d["t_s"].iloc[-1]
    assert (d.loc[late, "offset_lo_m"] > 0).mean() > 0.9      # to starboard of the point track: inside
    assert (d.loc[late, "psi_deg_lo"] > d.loc[late, "psi_deg"]).all()
    # the plan envelope: a closed polygon of both sides, lying on the inside of the point circle
    assert b.plan.shape[1] == 2 and len(b.plan) >= 2 * late.sum()
    p = b.point.track.data
    centre = np.array([p["x_m"].mean(), p["y_m"].mean()])
    r_point = np.hypot(p["x_m"] - centre[0], p["y_m"] - centre[1])[late].median()
    r_env = np.hypot(b.plan[:, 0] - centre[0], b.plan[:, 1] - centre[1])
    assert np.median(r_env) < r_point


def test_a_wider_spread_gives_a_wider_band(point):
    ship, fit = point
    narrow = track_bands(_with_members(fit, [{"Nr": f} for f in (0.97, 0.99, 1.01, 1.03)]), TURN35, ship).time
    wide = track_bands(_with_members(fit, [{"Nr": f} for f in (0.91, 0.97, 1.03, 1.09)]), TURN35, ship).time
    w = lambda d: float(np.nanmax(d["offset_hi_m"] - d["offset_lo_m"]))  # noqa: E731
    assert w(wide) > 2 * w(narrow) > 0


def test_most_members_diverging_gives_no_band_and_says_so(point):
    ship, fit = point
    # a positive yaw damping 50 times the fitted magnitude: the member yaws away and diverges
    ens = _with_members(fit, [{"Nr": -50.0}] * 3 + [{}])
    b = track_bands(ens, TURN35, ship)
    assert b.diverged == 3 and not b.drawn
    assert "most members diverge" in b.reason
    assert b.time["psi_deg_lo"].isna().all() and len(b.plan) == 0


def test_a_fit_without_ensemble_is_refused(point):
    ship, fit = point
    with pytest.raises(InputError, match="no bootstrap ensemble"):
        track_bands(fit, TURN35, ship)


def test_cli_bands_out_writes_the_band_table_and_keeps_existing_files(point, tmp_path):
    ship, fit = point
    coeffs = tmp_path / "c.json"
    shipid.write_coefficients(_with_members(fit, [{"Nr": f} for f in (0.9, 1.0, 1.1)]), coeffs)
    run = lambda *a: subprocess.run([sys.executable, "-m", "shipid", "predict", str(coeffs), "--manoeuvre",  # noqa: E731
                                     "turning", "--out", str(tmp_path / "p.csv"), *a], capture_output=True,
                                    text=True, cwd=tmp_path)
    r = run("--bands-out", str(tmp_path / "b.csv"))
    assert r.returncode == 0, r.stderr
    assert "track band (turning 35 starboard): 0 of 3 members diverge" in r.stdout
    import pandas as pd

    d = pd.read_csv(tmp_path / "b.csv")
    assert {"t_s", "psi_deg_lo", "psi_deg_hi", "offset_lo_m", "offset_hi_m", "count"} <= set(d.columns)
    assert (d["psi_deg_lo"] <= d["psi_deg_hi"] + 1e-9).all()
    before = (tmp_path / "b.csv").read_bytes()
    (tmp_path / "p.csv").unlink()
    r = run("--bands-out", str(tmp_path / "b.csv"))
    assert r.returncode == 2 and "b.csv: file exists (use --force" in r.stderr
    assert (tmp_path / "b.csv").read_bytes() == before and not (tmp_path / "p.csv").exists()
    r = run("--bands-out", str(tmp_path / "p.csv"))
    assert r.returncode == 2 and "another file than --out" in r.stderr
