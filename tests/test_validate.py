"""Prediction at the measured condition and `shipid validate`, on tracks whose execution is known.

The tracks are simulated with an execution that differs from the ship file's nominal one (another
speed, rps, rudder rate, reversals late past the switching heading); `measured_condition` must read
it back, and a prediction at that condition must reproduce the track.  The CLI part runs on the
second, differently proportioned test ship, given by its TOML path only.
"""
import json
import math
from pathlib import Path

import pytest

import shipid
import shipid.engine.sim
from shipid.engine.condition import measured_condition, predict_like
from shipid.engine.errors import InputError
from shipid.engine.metrics import track_metrics
from shipid.engine.validate import parse_tolerance, validate

FERRY = Path(__file__).resolve().parent / "ships" / "ferry.toml"


@pytest.fixture(scope="module")
def ship():
    return shipid.load_ship("kvlcc2")


@pytest.fixture(scope="module")
def executed(ship):
    """A 20/20 zig-zag at 7.5 m/s, 1.6 rps, rudder rate 3 deg/s, reversals 1.0 / 0.5 deg late."""
    man = shipid.ZigZag(20, first="port", late_deg=(1.0, 0.5))
    return shipid.simulate(ship, man, speed=7.5, rps=1.6, rudder_rate=math.radians(3.0), dt=0.5).track


def test_measured_condition_reads_the_execution_back(ship, executed):
    """Speed to 0.5 % (the approach is straight and steady), rps exactly (constant column), rudder
    rate to 1 % (line through the ramp samples), reversal lateness to 0.05 deg (heading change at the
    reversal, interpolated between 1 s... here 0.5 s samples)."""
    c = measured_condition(executed, ship)
    assert c.kind == "zigzag" and c.manoeuvre.first == "port" and c.manoeuvre.rudder_deg == 20
    assert c.speed == pytest.approx(7.5, rel=5e-3) and c.rps == 1.6
    assert math.degrees(c.rudder_rate) == pytest.approx(3.0, rel=0.01)
    late = c.manoeuvre.late_deg
    assert late[0] == pytest.approx(1.0, abs=0.05) and all(x == pytest.approx(0.5, abs=0.05) for x in late[1:])


def test_turning_circle_ending_in_a_pull_out(ship):
    """A 35 deg port turn held for 900 s, then the rudder back to midships for 400 s (the MARIN
    turning files).  The condition must read the held rudder angle (35 deg to 0.1 deg, not the
    median over a second half that is mostly pull-out), end the turn at the release, and the
    prediction at that condition with the true model (MMG) must give the track's advance and
    tactical diameter (to 0.2 %: the same model and rate-limited rudder; the replayed execute time
    is read from 0.5 s samples)."""
    import numpy as np
    t = np.arange(0.0, 1300.0, 0.5)
    rate = math.radians(2.32)
    delta = np.where(t <= 910.0, -np.minimum(rate * np.maximum(t - 10.0, 0.0), math.radians(35.0)),
                     -np.maximum(math.radians(35.0) - rate * (t - 910.0), 0.0))
    sched = shipid.Schedule(tuple(t), tuple(delta), tuple(np.full(t.size, 1.75)))
    track = shipid.simulate(ship, sched, dt=0.5).track
    c = measured_condition(track, ship)
    assert c.kind == "turning" and c.manoeuvre.side == "port"
    assert c.manoeuvre.rudder_deg == pytest.approx(35.0, abs=0.1)
    assert c.end_time == pytest.approx(910.0, abs=1.0)
    assert any("pull-out" in n for n in c.notes)
    tv = validate(shipid.engine.sim.MMGModel(ship), [track], ship, dt=0.5).tracks[0]
    p = tv.run("prediction")
    assert not p.diverged and p.track.data["t_s"].iloc[-1] == pytest.approx(910.0, abs=1.0)
    for k in ("advance_L", "tactical_diameter_L"):
        assert p.figures[k] == pytest.approx(tv.measured[k], rel=2e-3), k


def test_prediction_at_the_measured_condition_reproduces_the_track(ship, executed):
    """With the true model (MMG), the prediction at the condition read from the track reproduces the
    track's overshoots to 0.05 deg (what the condition read-back resolves), while the nominal
    prediction (ship-file speed, trimmed rps, ship rudder rate, on-time reversals) is off by more
    than 0.5 deg -- that is what --like is for.  A fitted set at that condition stays within its own
    fit error (1 deg; thesis §8.1 class) and validate reports it."""
    meas = track_metrics(executed, ship.L)["overshoot_deg"]
    like, cond = predict_like(shipid.engine.sim.MMGModel(ship), executed, ship, dt=0.5)
    got = track_metrics(like.track, ship.L)["overshoot_deg"]
    for a, b in zip(meas[:3], got[:3]):
        assert b == pytest.approx(a, abs=0.05)
    nominal = track_metrics(shipid.simulate(ship, shipid.ZigZag(20, first="port"), dt=0.5).track, ship.L)["overshoot_deg"]
    assert max(abs(a - b) for a, b in zip(meas[:3], nominal[:3])) > 0.5
    train = [shipid.simulate(ship, m, dt=0.5).track for m in
             (shipid.ZigZag(10), shipid.ZigZag(20, first="port"), shipid.TurningCircle(35), shipid.ZigZag(20))]
    res = shipid.fit(train, ship, h=1.0)
    val = validate(res, [executed], ship, dt=0.5)
    tv = val.tracks[0]
    assert not tv.run("prediction").diverged and tv.run("prediction").rms["psi_deg"] < 1.0
    assert "overshoot 1 (deg)" in val.table() and val.exceeded({"overshoot": 1.0}) == []
    assert val.exceeded({"overshoot": 0.001})


def test_tolerance_spec_and_bad_input(ship):
    assert parse_tolerance("overshoot=1,td=5%,psi_rms=2") == {"overshoot": 1.0, "td": 5.0, "psi_rms": 2.0}
    with pytest.raises(InputError, match="unknown figure 'tdd'"):
        parse_tolerance("tdd=3")
    tr = shipid.read_track(shipid.sample_tracks_dir() / "zigzag_10_10_starboard.csv")
    bare = shipid.Track(tr.data.drop(columns=["n_rps"]), tr.meta)
    with pytest.raises(InputError, match="no column 'n_rps'"):
        measured_condition(bare, ship)
    res = shipid.fit([tr], ship, "linear", h=1.0)
    with pytest.raises(InputError, match="n_rps"):
        shipid.replay(res, bare)


def test_second_ship_by_path_through_simulate_fit_predict_validate(cli, tmp_path):
    """A ship of the user's own, given only as a TOML path: simulate, then metrics/fit/predict/validate
    find it again from the track metadata and the coefficient file; validate writes JSON, PNG and
    HTML and exits 1 when a tolerance is exceeded."""
    def run(*a):
        r = cli(*a, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        return r.stdout
    run("simulate", "--ship", FERRY, "--manoeuvre", "zigzag", "--rudder", "20", "--out", "zz.csv")
    run("simulate", "--ship", FERRY, "--manoeuvre", "turning", "--out", "turn.csv")
    assert json.loads(run("metrics", "zz.csv", "--json"))["L_m"] == 100.0       # found test_ferry by itself
    assert "for ship 'test_ferry'" in run("fit", "zz.csv", "turn.csv", "--out", "c.json")
    out = run("predict", "c.json", "--manoeuvre", "turning", "--side", "port", "--out", "p.csv")
    assert "used: speed 9 m/s (ship file), rps 3.667 (trimmed" in out and "rudder rate 4 deg/s" in out
    run("predict", "c.json", "--ship", FERRY, "--manoeuvre", "zigzag", "--out", "p2.csv")
    out = run("predict", "c.json", "--like", "zz.csv", "--out", "like.csv")
    assert "measured condition of zz: zig-zag 20/20" in out
    doc = json.loads(run("validate", "c.json", "zz.csv", "turn.csv", "--json", "--png", "v.png", "--html", "v.html"))
    assert [t["track"] for t in doc["tracks"]] == ["zz", "turn"]
    zz = doc["tracks"][0]
    assert abs(zz["prediction"]["figures"]["overshoot_deg"][0] - zz["measured"]["overshoot_deg"][0]) < 0.5
    assert (tmp_path / "v.png").read_bytes()[:4] == b"\x89PNG" and b"plotly" in (tmp_path / "v.html").read_bytes()
    r = cli("validate", "c.json", "zz.csv", "--tolerance", "overshoot=0.0001", cwd=tmp_path)
    assert r.returncode == 1 and "tolerance exceeded" in r.stderr
    r = cli("validate", "c.json", "zz.csv", "--tolerance", "speed=1", cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_envelope_guard_reports_where_a_prediction_extrapolates(ship):
    """A set fitted on 10/10 zig-zags knows drift angles below 8 deg (KVLCC2); a 35 deg turn reaches
    19 deg in the ship file's own simulation: the prediction says where and by how much (warning
    and track metadata); its own zig-zag stays inside (the 5 % margin covers re-simulation error)."""
    import warnings

    from shipid.engine.errors import ShipidWarning

    train = [shipid.simulate(ship, m, dt=1.0).track for m in (shipid.ZigZag(10), shipid.ZigZag(10, first="port"))]
    res = shipid.fit(train, ship, h=1.0)
    env = dict(res.provenance)["envelope"]
    assert env["drift_deg"][1] < 10 and env["rudder_deg"][1] == pytest.approx(10, abs=0.1)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        turn = shipid.predict(res, shipid.TurningCircle(35), duration=300.0)
    msgs = [str(x.message) for x in w if issubclass(x.category, ShipidWarning) and "envelope" in str(x.message)]
    assert msgs and "drift angle up to" in msgs[0] and "rudder angle up to 35" in msgs[0]
    exits = turn.track.meta.get("envelope_exits")
    assert exits and "drift_deg" in [q for e in exits for q in e["quantities"]]
    zz = shipid.predict(res, shipid.ZigZag(10))
    assert zz.track.meta.get("envelope_exits") == []  # checked and found inside, not absent
    # validation against measurements says the same, per run: the share of each run outside the
    # fitted envelope, in the printed table (CLI, HTML report, dashboard) and in the JSON
    from shipid.engine.envelope import outside_fraction

    measured = [shipid.simulate(ship, shipid.TurningCircle(35), dt=1.0, name="tc35").track,
                shipid.simulate(ship, shipid.ZigZag(10), dt=1.0, name="zz10").track]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        val = shipid.validate(res, measured, ship=ship)
    rows = [ln for ln in val.table().splitlines() if ln.strip().startswith("outside envelope (%)")]
    assert len(rows) == 2
    turn_pct = [float(x) for x in rows[0].split()[-2:]]
    assert all(p > 50 for p in turn_pct) and [float(x) for x in rows[1].split()[-2:]] == [0.0, 0.0]
    doc = val.to_dict()["tracks"][0]
    assert doc["prediction"]["outside_envelope"] == outside_fraction(val.tracks[0].run("prediction").track)
    assert round(100 * doc["prediction"]["outside_envelope"]) == turn_pct[0]
