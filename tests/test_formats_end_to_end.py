"""Every track format, through the command line with default options: fit, predict at the measured
condition, validate.  The SIMMAN 2008 files are read from ../shared/data (skipped when absent); the
mapped log is made here from a sample track.

With the defaults a fit of any single SIMMAN file must not give a set that diverges: neither its own
manoeuvre at its measured condition nor the standard 35 deg turn (docs/identification.md#measured-tracks).
"""
import json
import math
import shutil

import numpy as np
import pytest
from conftest import SAMPLES, SHARED_DATA

SIMMAN = sorted(p.name for p in SHARED_DATA.glob("*.dat")) if SHARED_DATA.is_dir() else []
needs_data = pytest.mark.skipif(not SIMMAN, reason=f"SIMMAN 2008 data folder {SHARED_DATA} not present")


def _ok(r):
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr
    return r.stdout


@pytest.mark.shared_data
@needs_data
@pytest.mark.parametrize("name", SIMMAN or ["none"])
def test_each_simman_file_fits_and_predicts_with_defaults(cli, tmp_path, name):
    f = SHARED_DATA / name
    out = _ok(cli("fit", f, "--out", tmp_path / "c.json", cwd=tmp_path))
    assert "filter (auto): rts" in out and "added masses (auto): auto: measured tracks" in out
    out = _ok(cli("predict", tmp_path / "c.json", "--like", f, "--out", tmp_path / "like.csv", cwd=tmp_path))
    assert "measured condition of" in out and "(measured)" in out
    _ok(cli("predict", tmp_path / "c.json", "--manoeuvre", "turning", "--out", tmp_path / "turn.csv", cwd=tmp_path))


@pytest.mark.shared_data
@needs_data
def test_hsva_fit_validated_on_marin(cli, tmp_path):
    """The thirteen HSVA model tests fitted with defaults, validated on the four MARIN zig-zags (never
    fitted; full scale, Froude-scaled to the model): no divergence, first overshoots within 3 deg
    (measured here: within 2.5 deg), a JSON report per track."""
    hsva = [SHARED_DATA / n for n in SIMMAN if n.startswith("HSVA")]
    _ok(cli("fit", *hsva, "--out", tmp_path / "h.json", cwd=tmp_path))
    marin = [SHARED_DATA / n for n in SIMMAN if n.startswith("MARIN")]
    doc = json.loads(_ok(cli("validate", tmp_path / "h.json", *marin, "--json", cwd=tmp_path)))
    assert len(doc["tracks"]) == 4
    for t in doc["tracks"]:
        assert not t["prediction"]["diverged"], t["track"]
        os_m, os_p = t["measured"]["overshoot_deg"][0], t["prediction"]["figures"]["overshoot_deg"][0]
        assert abs(os_p - os_m) < 3.0, (t["track"], os_m, os_p)
        assert "Froude-scaled" in " ".join(t["notes"])


@pytest.mark.shared_data
@needs_data
def test_folder_of_dat_files_with_a_non_track_file(cli, tmp_path):
    """A folder of HSVA .dat files plus the open-water CSV: the tracks are read, the CSV is skipped
    with a notice naming it."""
    d = tmp_path / "hsva"
    d.mkdir()
    for n in [n for n in SIMMAN if n.startswith("HSVA_CPMC_KVLCC2_Z_20")][:2] + ["kvlcc2_model_propeller_open_water.csv"]:
        shutil.copy(SHARED_DATA / n, d / n)
    r = cli("fit", d, "--out", tmp_path / "c.json", cwd=tmp_path)
    _ok(r)
    assert "skipped" in r.stderr and "kvlcc2_model_propeller_open_water.csv" in r.stderr
    assert "HSVA_CPMC_KVLCC2_Z_20_05" in r.stdout or "HSVA_CPMC_KVLCC2_Z_20_10" in r.stdout


def test_mapped_log_end_to_end(cli, tmp_path):
    """A GNSS-style log of another layout (lat/lon, ';' and decimal commas, rpm, rudder positive to
    port, 1 Hz) read through a mapping file: fit with defaults, predict like it, validate it."""
    from shipid.engine.io import read_track
    from shipid.engine.noise import NoiseModel

    tr = NoiseModel.preset("rtk", rate_hz=1.0, seed=3).apply(read_track(SAMPLES / "zigzag_20_20_starboard.csv"))
    d = tr.data
    lat0, lon0 = 53.5, 9.9
    lat = lat0 + np.degrees(d["x_m"].to_numpy() / 6371000.0)
    lon = lon0 + np.degrees(d["y_m"].to_numpy() / (6371000.0 * math.cos(math.radians(lat0))))
    rows = [f"{t:.2f};{a:.9f};{b:.9f};{math.degrees(p) % 360:.3f};{-math.degrees(r):.2f};{60 * n:.2f}".replace(".", ",")
            for t, a, b, p, r, n in zip(d["t_s"], lat, lon, d["psi_rad"], d["delta_rad"], d["n_rps"])]
    (tmp_path / "log.txt").write_text("time;lat;lon;hdg;rudder;rpm\n" + "\n".join(rows) + "\n")
    mapping = {"columns": {"t": {"column": "time", "unit": "s"}, "lat": {"column": "lat", "unit": "deg"},
                           "lon": {"column": "lon", "unit": "deg"}, "psi": {"column": "hdg", "unit": "deg"},
                           "delta": {"column": "rudder", "unit": "deg"}, "n": {"column": "rpm", "unit": "rpm"}},
               "rudder_sign": "port", "delimiter": ";", "decimal": ",", "ship": "kvlcc2", "name": "gnss_zz"}
    (tmp_path / "map.json").write_text(json.dumps(mapping))
    args = ("--format", "mapped", "--mapping", tmp_path / "map.json")
    out = _ok(cli("fit", tmp_path / "log.txt", *args, "--set", "lar35", "--out", tmp_path / "c.json", cwd=tmp_path))
    assert "measured: gnss_zz (a mapped measurement log)" in out and "filter (auto): rts" in out
    _ok(cli("predict", tmp_path / "c.json", "--like", tmp_path / "log.txt", *args, "--out", tmp_path / "l.csv",
            cwd=tmp_path))
    doc = json.loads(_ok(cli("validate", tmp_path / "c.json", tmp_path / "log.txt", *args, "--json", cwd=tmp_path)))
    t = doc["tracks"][0]
    assert t["manoeuvre"] == "zigzag" and not t["prediction"]["diverged"]


def test_shipid_csv_end_to_end(cli, tmp_path):
    """The sample tracks (shipid CSV) with defaults: fit the merged set, predict like a track, validate."""
    tracks = [SAMPLES / f"{n}.csv" for n in ("acceleration", "zigzag_10_10_starboard", "zigzag_20_20_starboard",
                                             "turning_35_starboard")]
    out = _ok(cli("fit", *tracks, "--out", tmp_path / "c.json", cwd=tmp_path))
    assert "added masses (auto): auto: clean tracks; fitted from the data" in out
    _ok(cli("predict", tmp_path / "c.json", "--like", SAMPLES / "zigzag_20_20_port.csv", "--out", tmp_path / "l.csv",
            cwd=tmp_path))
    doc = json.loads(_ok(cli("validate", tmp_path / "c.json", SAMPLES / "zigzag_20_20_port.csv", "--json", cwd=tmp_path)))
    t = doc["tracks"][0]
    assert abs(t["prediction"]["figures"]["overshoot_deg"][0] - t["measured"]["overshoot_deg"][0]) < 1.0
