"""Track files: round trips and one test per kind of bad input (real files in tmp_path)."""
import json
import math
import re

import numpy as np
import pandas as pd
import pytest

from shipid.engine import columns as C
from shipid.engine.errors import InputError
from shipid.engine.io import read_manifest, read_track, sidecar_path, tracks_in_dir, write_manifest, write_track
from shipid.engine.track import Track, TrackMeta

HEADER = "t_s,x_m,y_m,psi_deg,delta_deg,n_rps"
GOOD_ROWS = ["0.0,0.0,0.0,0.0,0.0,1.75",
             "1.0,7.9,0.1,0.5,-35.0,1.75",
             "2.0,15.8,0.4,1.5,-35.0,1.75",
             "3.0,23.6,0.9,3.0,-35.0,1.75"]


def make_track(n=200, name="turn35", seed=0, **meta):
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.5
    data = pd.DataFrame({
        C.T: t,
        C.X: np.cumsum(rng.uniform(0, 4, n)),
        C.Y: rng.normal(0, 100, n),
        C.PSI: rng.uniform(-4 * math.pi, 4 * math.pi, n),
        C.DELTA: rng.uniform(-0.61, 0.61, n),
        C.N_PROP: np.full(n, 1.75),
        C.U: rng.uniform(0, 8, n),
        C.R: rng.normal(0, 0.01, n),
        C.RDOT: rng.normal(0, 1e-4, n),
        C.FX: rng.normal(0, 1e6, n),
        C.FN: rng.normal(0, 1e9, n),
        "roll_rad": rng.normal(0, 0.05, n),
    })
    fields = dict(name=name, ship="KVLCC2", scale=1.0, manoeuvre="turning", source="unit test",
                  extra=(("rudder_deg", 35), ("note", "x")))
    fields.update(meta)
    return Track(data, TrackMeta(**fields))


def write_csv(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def good_csv(tmp_path, name="t.csv", rows=GOOD_ROWS, header=HEADER):
    return write_csv(tmp_path / name, "\n".join([header] + rows) + "\n")


def raises(path, *fragments):
    """Assert read_track(path) raises InputError naming the file and every fragment."""
    with pytest.raises(InputError) as ei:
        read_track(path)
    msg = str(ei.value)
    assert path.name in msg, msg
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in {msg!r}"
    return msg


# --- round trips ------------------------------------------------------------------------------

def test_read_write_track_round_trip(tmp_path):
    tr = make_track()
    p = write_track(tr, tmp_path / "turn35.csv")
    assert sidecar_path(p) == tmp_path / "turn35.meta.json"
    back = read_track(p)
    assert back.meta == tr.meta
    expected_cols = list(C.REQUIRED) + [c for c in tr.data.columns if c not in C.REQUIRED]
    assert list(back.data.columns) == expected_cols
    for c in tr.data.columns:
        np.testing.assert_allclose(back.data[c], tr.data[c], rtol=1e-15, atol=0, err_msg=c)
        if c in (C.T, C.X, C.Y, C.N_PROP, C.U, C.FX, C.FN):    # non-angle columns: bit exact
            assert np.array_equal(back.data[c].to_numpy(), tr.data[c].to_numpy()), c
    # most angle values come back bit for bit (the writer picks degrees that read back exactly)
    assert np.mean(back.data[C.PSI].to_numpy() == tr.data[C.PSI].to_numpy()) > 0.8
    header = p.read_text().splitlines()[0].split(",")
    assert header[:6] == ["t_s", "x_m", "y_m", "psi_deg", "delta_deg", "n_rps"]
    assert {"u_mps", "r_degps", "rdot_degps2", "X_N", "N_Nm", "roll_deg"} <= set(header)
    side = json.loads(sidecar_path(p).read_text())
    assert side["schema"] == "shipid.track/1"
    assert set(side) == {"schema", "name", "ship", "scale", "manoeuvre", "rudder_sign", "source", "extra"}
    assert side["extra"] == {"rudder_deg": 35, "note": "x"}


def test_write_read_file_round_trip_is_byte_exact(tmp_path):
    p1 = write_track(make_track(seed=3, name="zz"), tmp_path / "a.csv")
    p2 = write_track(read_track(p1), tmp_path / "b.csv")
    assert p2.read_bytes() == p1.read_bytes()
    assert sidecar_path(p2).read_bytes() == sidecar_path(p1).read_bytes()
    # also with the port convention (delta negated on read and negated back on write)
    p3 = write_track(make_track(seed=4, rudder_sign="port"), tmp_path / "c.csv")
    p4 = write_track(read_track(p3), tmp_path / "d.csv")
    assert p4.read_bytes() == p3.read_bytes()


def test_degree_values_read_exactly(tmp_path):
    p = good_csv(tmp_path)
    tr = read_track(p)
    assert tr.data[C.PSI].iloc[3] == 3.0 * C.FROM_FILE["psi_deg"][1]
    assert tr.name == "t" and tr.meta.rudder_sign == "starboard"   # defaults without a sidecar
    assert write_track(tr, tmp_path / "t2.csv").read_text() == p.read_text()


def test_radian_file_columns_accepted(tmp_path):
    p = good_csv(tmp_path, header="t_s,x_m,y_m,psi_rad,delta_rad,n_rps")
    tr = read_track(p)
    assert tr.data[C.DELTA].iloc[1] == -35.0


def test_sidecar_name_and_override(tmp_path):
    p = good_csv(tmp_path, "run1.csv")
    sidecar_path(p).write_text(json.dumps({"name": "zigzag 10/10", "scale": 45.714}))
    assert read_track(p).name == "zigzag 10/10"
    assert read_track(p).meta.scale == 45.714
    assert read_track(p, name="mine").name == "mine"


# --- bad input: one test each -------------------------------------------------------------------

def test_truncated_csv_cut_mid_line(tmp_path):
    full = "\n".join([HEADER] + GOOD_ROWS) + "\n"
    p = write_csv(tmp_path / "cut.csv", full[: full.rindex(",-35.0,1.75")] + ",-3")   # cut mid-line
    raises(p, "line 5", "data row 4", "truncated")


def test_missing_column(tmp_path):
    rows = [r.rsplit(",", 1)[0] for r in GOOD_ROWS]
    p = good_csv(tmp_path, "nocol.csv", rows=rows, header="t_s,x_m,y_m,psi_deg,delta_deg")
    raises(p, "missing required column", "n_rps", "line 1")


def test_nan_value_names_row_and_column(tmp_path):
    rows = list(GOOD_ROWS)
    rows[2] = "2.0,15.8,nan,1.5,-35.0,1.75"
    p = good_csv(tmp_path, "nan.csv", rows=rows)
    raises(p, "line 4", "data row 3", "column 'y_m'", "NaN")


def test_inf_value(tmp_path):
    rows = list(GOOD_ROWS)
    rows[1] = "1.0,inf,0.1,0.5,-35.0,1.75"
    p = good_csv(tmp_path, "inf.csv", rows=rows)
    raises(p, "line 3", "data row 2", "column 'x_m'", "infinite")


def test_non_monotonic_time_names_row(tmp_path):
    rows = list(GOOD_ROWS)
    rows[2], rows[3] = rows[3], rows[2]
    p = good_csv(tmp_path, "back.csv", rows=rows)
    raises(p, "line 5", "data row 4", "column 't_s'", "backwards")


def test_duplicate_time(tmp_path):
    rows = list(GOOD_ROWS)
    rows[2] = "1.0" + rows[2][3:]
    p = good_csv(tmp_path, "dup.csv", rows=rows)
    raises(p, "line 4", "data row 3", "column 't_s'", "duplicate time", "line 3")


@pytest.mark.parametrize("bad, accepted", [("x_ft", "x_m"), ("t_ms", "t_s"),
                                           ("psi_m", "psi_deg, psi_rad")])
def test_wrong_unit_suffix(tmp_path, bad, accepted):
    q = bad.split("_")[0]
    header = ",".join(bad if c.split("_")[0] == q else c for c in HEADER.split(","))
    p = good_csv(tmp_path, "unit.csv", header=header)
    raises(p, f"column '{bad}'", "line 1", "accepted", accepted)


def test_unknown_unit_suffix_and_valid_extra_column(tmp_path):
    p = good_csv(tmp_path, "kn.csv", header=HEADER + ",speed_kn", rows=[r + ",15.5" for r in GOOD_ROWS])
    raises(p, "column 'speed_kn'", "unknown unit suffix '_kn'", "mps")
    p = good_csv(tmp_path, "roll.csv", header=HEADER + ",roll_deg", rows=[r + ",90" for r in GOOD_ROWS])
    assert read_track(p).data["roll_rad"].iloc[0] == pytest.approx(math.pi / 2, rel=1e-15)


def test_both_degree_and_radian_column(tmp_path):
    p = good_csv(tmp_path, "both.csv", header=HEADER + ",psi_rad", rows=[r + ",0" for r in GOOD_ROWS])
    raises(p, "column 'psi_rad'", "psi_deg", "keep one")


def test_non_numeric_cell(tmp_path):
    rows = list(GOOD_ROWS)
    rows[1] = "1.0,7.9,0.1,0.5,hard-a-port,1.75"
    p = good_csv(tmp_path, "text.csv", rows=rows)
    raises(p, "line 3", "data row 2", "column 'delta_deg'", "'hard-a-port' is not a number")


def test_empty_cell(tmp_path):
    rows = list(GOOD_ROWS)
    rows[3] = "3.0,23.6,,3.0,-35.0,1.75"
    p = good_csv(tmp_path, "hole.csv", rows=rows)
    raises(p, "line 5", "data row 4", "column 'y_m'", "empty value")


def test_empty_file(tmp_path):
    raises(write_csv(tmp_path / "empty.csv", ""), "empty")


def test_header_only_and_single_row(tmp_path):
    raises(good_csv(tmp_path, "h.csv", rows=[]), "0 data rows", "at least 2")
    raises(good_csv(tmp_path, "one.csv", rows=GOOD_ROWS[:1]), "1 data row", "at least 2")


def test_missing_file(tmp_path):
    raises(tmp_path / "nowhere.csv", "not found")


def test_semicolon_separated(tmp_path):
    p = write_csv(tmp_path / "semi.csv", "\n".join(line.replace(",", ";") for line in [HEADER] + GOOD_ROWS))
    raises(p, "commas", "line 1")


@pytest.mark.parametrize("field, value, expect", [
    ("scale", 0, "field 'scale'"), ("scale", "big", "field 'scale'"),
    ("rudder_sign", "left", "field 'rudder_sign'"), ("name", 3, "field 'name'"),
    ("extra", [1], "field 'extra'"), ("rudder_sgn", "port", "unknown field 'rudder_sgn'"),
    ("schema", "shipid.track/9", "field 'schema'")])
def test_bad_sidecar_field(tmp_path, field, value, expect):
    p = good_csv(tmp_path, "meta.csv")
    side = sidecar_path(p)
    side.write_text(json.dumps({"name": "m", field: value}))
    with pytest.raises(InputError, match=re.escape(expect)) as ei:
        read_track(p)
    assert side.name in str(ei.value)


def test_sidecar_not_json(tmp_path):
    p = good_csv(tmp_path, "j.csv")
    sidecar_path(p).write_text('{"name": "a",\n "scale": }')
    with pytest.raises(InputError, match=r"j\.meta\.json: line 2, column 11: invalid JSON"):
        read_track(p)


def test_overwrite_refusal(tmp_path):
    tr = make_track(n=10)
    p = write_track(tr, tmp_path / "o.csv")
    before = p.read_bytes()
    with pytest.raises(InputError, match=r"o\.csv: file exists"):
        write_track(tr, p)
    p.unlink()                            # a stale sidecar alone also blocks the write
    with pytest.raises(InputError, match=r"o\.meta\.json: file exists"):
        write_track(tr, p)
    write_track(make_track(n=10, seed=9), p, overwrite=True)
    assert p.read_bytes() != before


def test_writer_refuses_what_the_reader_rejects(tmp_path):
    tr = make_track(n=10)
    bad = tr.data.copy()
    bad.loc[4, C.X] = np.nan
    with pytest.raises(InputError, match=r"w\.csv: column 'x_m'.*row 5"):
        write_track(Track(bad, tr.meta), tmp_path / "w.csv")
    with pytest.raises(InputError, match=r"w\.csv.*speed_kn"):
        write_track(Track(tr.data.assign(speed_kn=1.0), tr.meta), tmp_path / "w.csv")
    assert not (tmp_path / "w.csv").exists()


def test_port_sign_conversion(tmp_path):
    p = good_csv(tmp_path, "simman.csv")
    sidecar_path(p).write_text(json.dumps({"rudder_sign": "port", "ship": "KVLCC2"}))
    tr = read_track(p)
    assert tr.meta.rudder_sign == "port"
    starboard = read_track(good_csv(tmp_path, "stbd.csv"))
    assert tr.data[C.DELTA].iloc[1] == -starboard.data[C.DELTA].iloc[1] > 0
    np.testing.assert_array_equal(tr.data[C.PSI], starboard.data[C.PSI])   # only the rudder flips
    # written back in the source's convention, byte for byte
    assert write_track(tr, tmp_path / "again.csv").read_text() == p.read_text()


# --- directories ------------------------------------------------------------------------------

def test_tracks_in_dir_sorted_and_manifest_order(tmp_path):
    tracks = [make_track(n=20, name=n, seed=i) for i, n in enumerate(["c_turn", "a_zigzag", "b_accel"])]
    for tr in tracks:
        write_track(tr, tmp_path / f"{tr.name}.csv")
    assert [t.name for t in tracks_in_dir(tmp_path)] == ["a_zigzag", "b_accel", "c_turn"]
    write_manifest(tmp_path, [tracks[0], tracks[2]], "two of three")
    assert [t.name for t in tracks_in_dir(tmp_path)] == ["c_turn", "b_accel"]
    man = read_manifest(tmp_path)
    assert man["description"] == "two of three" and man["files"] == ["c_turn.csv", "b_accel.csv"]
    entry = man["tracks"][0]
    assert entry["ship"] == "KVLCC2" and entry["rows"] == 20 and entry["duration_s"] == 9.5
    with pytest.raises(InputError, match=r"manifest\.json: file exists"):
        write_manifest(tmp_path, ["a_zigzag.csv"], "again")
    write_manifest(tmp_path, ["a_zigzag.csv"], "again", overwrite=True)
    assert [t.name for t in tracks_in_dir(tmp_path)] == ["a_zigzag"]


def test_manifest_listing_missing_file(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"schema": "shipid.manifest/1",
                                                        "tracks": [{"file": "gone.csv"}]}))
    with pytest.raises(InputError, match=r"manifest\.json: lists 'gone\.csv'"):
        tracks_in_dir(tmp_path)


def test_tracks_in_dir_errors(tmp_path):
    with pytest.raises(InputError, match="contains no"):
        tracks_in_dir(tmp_path)
    with pytest.raises(InputError, match="not found"):
        tracks_in_dir(tmp_path / "nope")
    good_csv(tmp_path, "a.csv")
    good_csv(tmp_path, "b.csv")
    sidecar_path(tmp_path / "b.csv").write_text(json.dumps({"name": "a"}))
    with pytest.raises(InputError, match=r"b\.csv: track name 'a' is also used by a\.csv"):
        tracks_in_dir(tmp_path)


def test_folder_skips_files_that_are_not_tracks_with_a_notice(tmp_path):
    """A folder as users have it: a track, an open-water table (CSV without t_s), a README.  The
    track is read, the others are skipped with a notice naming each file; a broken track is an
    error, never skipped; a folder with nothing to read says what it looked for."""
    import shutil
    import warnings

    from conftest import SAMPLES

    from shipid.engine.errors import ShipidWarning

    for f in ("zigzag_10_10_starboard.csv", "zigzag_10_10_starboard.meta.json"):
        shutil.copy(SAMPLES / f, tmp_path / f)
    (tmp_path / "open_water.csv").write_text("J,KT,KQ\n0.1,0.3,0.04\n")
    (tmp_path / "README.md").write_text("data\n")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        tracks = tracks_in_dir(tmp_path)
    assert [t.name for t in tracks] == ["zigzag_10_10_starboard"]
    notes = [str(x.message) for x in w if issubclass(x.category, ShipidWarning)]
    assert len(notes) == 1 and "open_water.csv" in notes[0] and "t_s" in notes[0]
    (tmp_path / "broken.csv").write_text(HEADER + "\n" + GOOD_ROWS[0] + "\n0.5,x,0,0,0,1.75\n")
    with pytest.raises(InputError, match="broken.csv"):
        tracks_in_dir(tmp_path)
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.txt").write_text("nothing\n")
    with pytest.raises(InputError, match="contains no track files"):
        tracks_in_dir(empty)
