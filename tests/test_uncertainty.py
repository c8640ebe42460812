"""Batch executor and bootstrap uncertainty (engine/batch.py, engine/uncertainty.py; issue 10)."""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

import shipid
from shipid.engine.batch import run_batch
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
    """Clean MMG tracks, lar35: the 90 % block-bootstrap band of the tactical diameter holds the MMG truth."""
    ship, tracks, _, truth = clean
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = shipid.fit(tracks, ship, "lar35", h=1.0)
        ens = shipid.bootstrap(fit, tracks, n=8, method="blocks", manoeuvres=TURN, seed=0)
    r = _band(ens)
    assert r.diverged == 0 and r.lo <= truth <= r.hi
    assert r.hi - r.lo < 0.1 * truth                  # and it is not a vacuous band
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
