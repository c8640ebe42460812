"""Loaders: SIMMAN 2008 KVLCC2 files (skipped without ../shared/data), mapped CSV logs, bad input."""
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from shipid.engine import columns as C
from shipid.engine.errors import InputError
from shipid.engine.io import (
    ColumnMapping,
    ColumnSpec,
    detect_format,
    latlon_to_local,
    load_hsva,
    load_mapped,
    load_mapped_segments,
    load_marin,
    load_track,
    quantum_3sig,
    write_track,
)
from shipid.engine.metrics import track_metrics
from shipid.engine.ship import load_ship
from shipid.engine.track import Track, TrackMeta, froude_scale_track

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "kvlcc2_simman2008"
needs_data = pytest.mark.skipif(not DATA.is_dir(), reason="SIMMAN 2008 data folder not present")
shared = [pytest.mark.shared_data, needs_data]

# README table: first / second overshoot (deg)
REFERENCE = {
    "HSVA_CPMC_KVLCC2_Z_10_10_P.dat": (9.7, 17.8),
    "HSVA_CPMC_KVLCC2_Z_10_10_S.dat": (9.7, 20.5),
    "MARIN_FREE_KVLCC2_zz_-10_m.dat": (8.1, 22.0),
    "MARIN_FREE_KVLCC2_zz_10_m.dat": (9.3, 15.2),
    "MARIN_FREE_KVLCC2_zz_-20_m.dat": (12.6, 16.0),
    "MARIN_FREE_KVLCC2_zz_20_m.dat": (15.7, 12.8),
}


def _raises(fn, *fragments):
    with pytest.raises(InputError) as ei:
        fn()
    msg = str(ei.value)
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in {msg!r}"
    return msg


# ------------------------------------------------------------------------------ real files
@pytest.mark.shared_data
@needs_data
def test_hsva_rudder_sign_and_metadata():
    p = load_track(DATA / "HSVA_CPMC_KVLCC2_Z_10_10_P.dat")
    s = load_track(DATA / "HSVA_CPMC_KVLCC2_Z_10_10_S.dat")
    for tr, sign in ((p, -1), (s, +1)):
        d = tr.data[C.DELTA].to_numpy()
        first = d[np.argmax(np.abs(d) > math.radians(3))]
        assert np.sign(first) == sign          # _P starts to port: negative in our convention
        assert tr.meta.rudder_sign == "port" and tr.meta.scale == pytest.approx(45.714)
        assert tr.meta.ship == "kvlcc2_simman" and tr.meta.manoeuvre == "zigzag"
        assert tr.meta.get("rudder_deg") == 10 and tr.meta.get("switch_deg") == 10
        assert np.allclose(np.diff(tr.data[C.T]), 0.05)
        assert tr.data[C.N_PROP].mean() == pytest.approx(10.23, abs=0.01)
        assert C.THRUST in tr.data and tr.meta.source.endswith(".dat")
    assert p.meta.get("first") == "port" and s.meta.get("first") == "starboard"
    # the heading turns the way the rudder says: to port first
    psi = p.data[C.PSI].to_numpy()
    assert psi[np.argmax(np.abs(psi - psi[0]) > math.radians(2))] < psi[0]
    # columns 5-6 are earth-fixed velocities: the loader's body u, v match the positions
    for tr in (p, s):
        t = tr.data[C.T].to_numpy()
        ps = tr.data[C.PSI].to_numpy()
        xd, yd = np.gradient(tr.data[C.X].to_numpy(), t), np.gradient(tr.data[C.Y].to_numpy(), t)
        assert np.sqrt(np.mean((tr.data[C.U] - (xd * np.cos(ps) + yd * np.sin(ps))) ** 2)) < 0.002
        assert np.sqrt(np.mean((tr.data[C.V] - (-xd * np.sin(ps) + yd * np.cos(ps))) ** 2)) < 0.002
    # yaw rate column consistent with d psi / dt
    r = np.gradient(np.unwrap(psi), p.data[C.T].to_numpy())
    assert np.corrcoef(r, p.data[C.R])[0, 1] > 0.999


@pytest.mark.shared_data
@needs_data
@pytest.mark.parametrize("fname", sorted(REFERENCE))
def test_overshoots_match_readme(fname):
    tr = load_track(DATA / fname)
    L = load_ship(tr.meta.ship).L
    m = track_metrics(tr, L)
    first, second = REFERENCE[fname]
    assert m["manoeuvre"] == "zigzag"
    assert m["overshoot_deg"][0] == pytest.approx(first, abs=0.3)
    assert m["overshoot_deg"][1] == pytest.approx(second, abs=0.3)
    expected_dir = tr.meta.get("first")
    assert m["first_direction"] == expected_dir


@pytest.mark.shared_data
@needs_data
def test_marin_time_base_positions_and_scale():
    dts = []
    for f in sorted(DATA.glob("MARIN_*.dat")):
        tr = load_marin(f)
        e = dict(tr.meta.extra)
        t = tr.data[C.T].to_numpy()
        assert np.allclose(np.diff(t), e["dt_s"], rtol=1e-12)
        assert e["distinct_stamps"] < 0.35 * len(t)              # the raw stamps repeat
        dts.append(e["dt_s"])
        assert e["dt_model_scale_s"] == pytest.approx(0.020, rel=1e-3)   # 50 Hz model sampling
        # residual raw - reconstructed is quantisation noise
        assert e["x_resid_rms_m"] == pytest.approx(e["x_quant_rms_m"], rel=0.1)
        assert e["psi_resid_rms_deg"] == pytest.approx(e["psi_quant_rms_deg"], rel=0.15)
        assert tr.meta.scale == 1.0 and tr.meta.ship == "kvlcc2_simman_full"
        assert tr.data[C.N_PROP].mean() == pytest.approx(91.5 / 60, rel=0.01)
        # d(x,y)/dt of the reconstruction agrees with the earth-fixed velocity columns
        raw = np.array([ln.split() for ln in f.read_text(encoding="latin-1").splitlines()[2:]
                        if ln.strip()], dtype=float)
        k = 7                                                    # +-0.95 s central differences
        for col, j in ((C.X, 5), (C.Y, 6)):
            z = tr.data[col].to_numpy()
            d = (z[2 * k:] - z[:-2 * k]) / (t[2 * k:] - t[:-2 * k])
            vavg = np.convolve(raw[:, j], np.ones(2 * k + 1) / (2 * k + 1), mode="valid")
            assert np.sqrt(np.mean((d - vavg) ** 2)) < 0.03
            # whereas naive differences of the quantised column are useless (10 m steps)
            dn = (raw[2 * k:, j - 4] - raw[:-2 * k, j - 4]) / (t[2 * k:] - t[:-2 * k])
            assert np.sqrt(np.mean((dn - vavg) ** 2)) > 0.3 if col == C.X else True
    assert np.ptp(dts) < 2e-6 and np.mean(dts) == pytest.approx(0.135264, abs=2e-6)
    # Froude scaling to the model: rps and speed at the HSVA model's operating point
    tr = load_marin(DATA / "MARIN_FREE_KVLCC2_zz_10_m.dat")
    m = froude_scale_track(tr, 45.714, ship="kvlcc2_simman")
    assert m.data[C.N_PROP].mean() == pytest.approx(10.3, abs=0.1)
    assert m.data[C.U].iloc[:20].mean() == pytest.approx(1.18, abs=0.01)
    assert m.data[C.PSI].equals(tr.data[C.PSI])


@pytest.mark.shared_data
@needs_data
def test_format_detection(tmp_path):
    assert detect_format(DATA / "HSVA_CPMC_KVLCC2_Z_20_10_S.dat") == "simman-hsva"
    assert detect_format(DATA / "MARIN_FREE_KVLCC2_zz_20_m.dat") == "simman-marin"
    renamed = tmp_path / "run7.dat"                              # detected from its first line
    renamed.write_bytes((DATA / "HSVA_CPMC_KVLCC2_Z_10_10_S.dat").read_bytes())
    assert detect_format(renamed) == "simman-hsva"
    assert load_track(renamed).meta.get("rudder_deg") is None   # nothing to parse from the name
    wrong = tmp_path / "MARIN_FREE_KVLCC2_zz_10_m.dat"
    wrong.write_bytes(renamed.read_bytes())
    _raises(lambda: load_track(wrong), "ambiguous", "simman-marin", "simman-hsva")
    assert load_track(wrong, format="simman-hsva").meta.rudder_sign == "port"


# ------------------------------------------------------------------------------ synthetic files
def _hsva_text(n=30, dt=0.05, drop=None, dup=None, bad_row=None):
    lines = [" HSVA, experimental data CPMC", " KVLCC2", " Z10\xb0/10\xb0 starting to port",
             " Time series of motions"]
    for i in range(n):
        t = i * dt
        if dup is not None and i == dup:
            t = (i - 1) * dt
        if drop is not None and i in drop:
            continue
        vals = [t, 2.0 + 1.18 * t, 0.0, 0.01 * t, 1.18, 0.0, 0.5, 0.0, 5.0 if t > 0.2 else 0.0,
                10.23, 41.0, 1.02]
        if bad_row is not None and i == bad_row:
            vals = vals[:-1]
        lines.append(" ".join(f"{v:18.9f}" for v in vals))
    return "\n".join(lines) + "\n"


def test_hsva_synthetic_ok_and_sign(tmp_path):
    p = tmp_path / "HSVA_CPMC_KVLCC2_Z_10_10_P.dat"
    p.write_bytes(_hsva_text().encode("cp1252"))
    tr = load_track(p)
    assert tr.data[C.DELTA].iloc[-1] == pytest.approx(-math.radians(5.0))
    assert tr.data[C.R].iloc[0] == pytest.approx(math.radians(0.5))
    assert "Z10°/10°" in tr.meta.get("header")


def test_wrong_column_count(tmp_path):
    p = tmp_path / "HSVA_CPMC_KVLCC2_Z_10_10_S.dat"
    p.write_bytes(_hsva_text(bad_row=3).encode("cp1252"))
    _raises(lambda: load_hsva(p), p.name, "line 8", "11 values", "12 columns")


def test_duplicate_time_stamps_hsva(tmp_path):
    p = tmp_path / "HSVA_CPMC_KVLCC2_Z_10_10_S.dat"
    p.write_bytes(_hsva_text(dup=6).encode("cp1252"))
    _raises(lambda: load_hsva(p), "line 11", "duplicate time stamp 0.25 s", "same as line 10",
            "column 1 (time)")


def test_gap_hsva(tmp_path):
    p = tmp_path / "HSVA_CPMC_KVLCC2_Z_10_10_S.dat"
    p.write_bytes(_hsva_text(drop={10, 11, 12}).encode("cp1252"))
    _raises(lambda: load_hsva(p), "gap of 0.2 s", "t = 0.45 s on line 14", "t = 0.65 s",
                  "max_gap_s = 0.075", "line 15")
    tr = load_hsva(p, max_gap_s=0.25)                  # bridged when allowed: uniform again
    assert np.allclose(np.diff(tr.data[C.T]), 0.05) and tr.meta.get("resampled") is True


def test_non_ascii_in_data_row_and_bad_cp1252(tmp_path):
    p = tmp_path / "HSVA_CPMC_KVLCC2_Z_10_10_S.dat"
    text = _hsva_text().splitlines()
    text[7] = text[7][:20] + "\xe9" + text[7][21:]
    p.write_bytes(("\n".join(text) + "\n").encode("cp1252"))
    _raises(lambda: load_hsva(p), "line 8", "column 21", "non-ASCII")
    p.write_bytes(_hsva_text().encode("cp1252").replace(b" KVLCC2", b" KVLCC2 \x81", 1))
    _raises(lambda: load_hsva(p), "line 2", "0x81", "cp1252")    # undefined in cp1252


def _mapped_csv(tmp_path, name="log.csv", rows=None, header="time,east,north,hdg,rud,rpm", enc="utf-8"):
    if rows is None:
        rows = [f"{i},{2.0 * i},{8.0 * i},{10.0 + 0.1 * i},{-5.0 if i > 3 else 0.0},90" for i in range(20)]
    p = tmp_path / name
    p.write_bytes(("\n".join([header] + rows) + "\n").encode(enc))
    return p


MAP = ColumnMapping(t=ColumnSpec("time", "s"), x=ColumnSpec("north", "m"), y=ColumnSpec("east", "m"),
                    psi=ColumnSpec("hdg", "deg"), delta=ColumnSpec("rud", "deg"), n=ColumnSpec("rpm", "rpm"),
                    rudder_sign="port", max_gap_s=5.0, name="trial")


def test_mapped_basic_units_sign_and_json(tmp_path):
    p = _mapped_csv(tmp_path)
    tr = load_mapped(p, MAP)
    d = tr.data
    assert tr.name == "trial" and tr.meta.rudder_sign == "port"
    assert d[C.X].iloc[5] == pytest.approx(40.0) and d[C.Y].iloc[5] == pytest.approx(10.0)
    assert d[C.N_PROP].iloc[0] == pytest.approx(1.5)
    assert d[C.DELTA].iloc[-1] == pytest.approx(math.radians(5.0))       # port source negated
    jp = tmp_path / "map.json"
    jp.write_text(json.dumps(MAP.to_dict()), encoding="utf-8")
    assert ColumnMapping.from_json(jp) == MAP
    tr2 = load_track(p, mapping=jp)
    pd.testing.assert_frame_equal(tr2.data, d)
    bad = MAP.to_dict()
    bad["columns"]["x"]["unit"] = "furlong"
    jp.write_text(json.dumps(bad), encoding="utf-8")
    _raises(lambda: ColumnMapping.from_json(jp), "map.json", "furlong", "'x'")
    bad = MAP.to_dict()
    bad["colour"] = "red"
    jp.write_text(json.dumps(bad), encoding="utf-8")
    _raises(lambda: ColumnMapping.from_json(jp), "unknown field 'colour'")
    q = _mapped_csv(tmp_path, "x.csv", header="time,east,north,hdg,rudder,rpm")
    _raises(lambda: load_mapped(q, MAP), "'rud'", "not in the header", "line 1")


def test_mapped_wrong_column_count_and_non_number(tmp_path):
    rows = [f"{i},{2.0 * i},{8.0 * i},10,0,90" for i in range(10)]
    rows[4] = "4,8,32,10,0"
    p = _mapped_csv(tmp_path, rows=rows)
    _raises(lambda: load_mapped(p, MAP), "line 6", "5 fields", "6 columns")
    rows[4] = "4,8,32,ten,0,90"
    p = _mapped_csv(tmp_path, rows=rows)
    _raises(lambda: load_mapped(p, MAP), "line 6", "'hdg'", "'ten' is not a number")


def test_mixed_encodings(tmp_path):
    # a UTF-8 log with a stray cp1252 degree sign in the header
    p = tmp_path / "log.csv"
    body = "\n".join(f"{i},{2.0 * i},{8.0 * i},10,0,90" for i in range(10))
    p.write_bytes(b"time,east,north,hdg \xb0,rud,rpm\n" + body.encode())
    m = ColumnMapping(**{**{f.name: getattr(MAP, f.name) for f in MAP.__dataclass_fields__.values()},
                         "psi": ColumnSpec("hdg \u00b0", "deg")})
    _raises(lambda: load_mapped(p, m), "line 1", "column 21", "0xB0", "UTF-8", "cp1252")
    # declared cp1252: accepted (one encoding throughout)
    m_cp = ColumnMapping(**{**m.__dict__, "encoding": "cp1252"})
    assert len(load_mapped(p, m_cp).data) == 10
    # ... but a UTF-8 degree sign elsewhere makes it mixed
    p.write_bytes(b"# log \xc2\xb0C\ntime,east,north,hdg \xb0,rud,rpm\n" + body.encode())
    m_cp2 = ColumnMapping(**{**m_cp.__dict__, "comment": "#"})
    _raises(lambda: load_mapped(p, m_cp2), "mixed encodings", "line 1", "column 7")
    # a clean UTF-8 file declared cp1252
    p.write_bytes("time,east,north,hdg \u00b0,rud,rpm\n".encode() + body.encode())
    _raises(lambda: load_mapped(p, m_cp), "UTF-8 encoded but was declared cp1252", "line 1")


def test_mapped_duplicates_gaps_and_split(tmp_path):
    rows = [f"{t},{2.0 * t},{8.0 * t},10,0,90" for t in (0, 1, 2, 3, 3, 4, 5)]
    p = _mapped_csv(tmp_path, rows=rows)
    _raises(lambda: load_mapped(p, MAP), "line 6", "duplicate time stamp 3 s", "same as line 5", "'time'")
    times = list(range(0, 10)) + list(range(17, 30))
    rows = [f"{t},{2.0 * t},{8.0 * t},10,0,90" for t in times]
    p = _mapped_csv(tmp_path, rows=rows)
    _raises(lambda: load_mapped(p, MAP), "gap of 8 s", "t = 9 s on line 11", "t = 17 s",
            "max_gap_s = 5", "line 12")
    segs = load_mapped_segments(p, MAP)
    assert [len(s.data) for s in segs] == [10, 13]
    assert segs[1].name == "trial_part2" and segs[1].meta.get("lines") == (12, 24)
    # irregular sampling within the limit is resampled onto the median step
    times = [0, 1, 2, 3.5, 4, 5, 6, 7.2, 8, 9, 10]
    rows = [f"{t},{2.0 * t},{8.0 * t},{10 + t},0,90" for t in times]
    tr = load_mapped(_mapped_csv(tmp_path, rows=rows), MAP)
    assert np.allclose(tr.data[C.T], np.arange(11.0)) and tr.meta.get("resampled") is True
    assert np.allclose(tr.data[C.X], 8.0 * np.arange(11.0))


def test_latlon_local_plane_accuracy():
    lat0, lon0 = 53.5, 9.9
    # due north 1 km: meridian arc = M(phi_mid) dphi to < 1 mm
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    M = lambda p: a * (1 - e2) / (1 - e2 * math.sin(p) ** 2) ** 1.5
    dphi = 1000.0 / M(math.radians(lat0))
    lat = np.array([lat0, lat0 + math.degrees(dphi)])
    x, y, g = latlon_to_local(lat, np.array([lon0, lon0]))
    assert y[1] == pytest.approx(0.0, abs=1e-6)
    assert x[1] == pytest.approx(M(math.radians(lat0) + dphi / 2) * dphi, abs=1e-3)
    # due east 2 km along the parallel: chord east, the parallel curves north by d^2 tan(phi) / 2N
    N = a / math.sqrt(1 - e2 * math.sin(math.radians(lat0)) ** 2)
    r = N * math.cos(math.radians(lat0))
    dl = 2000.0 / r
    x, y, g = latlon_to_local(np.array([lat0, lat0]), np.array([lon0, lon0 + math.degrees(dl)]))
    assert y[1] == pytest.approx(2 * r * math.sin(dl / 2) * math.cos(dl / 2), abs=1e-3)
    assert x[1] == pytest.approx(2000.0 ** 2 * math.tan(math.radians(lat0)) / (2 * N), rel=0.01)
    assert g[1] == pytest.approx(dl * math.sin(math.radians(lat0)), rel=1e-3)   # convergence


def test_mapped_latlon_knots_ms_iso(tmp_path):
    lat0, lon0 = 53.5, 9.9
    t = np.arange(0, 60.0, 0.5)
    north, east = 4.0 * t, 1.0 * t
    a, f = 6378137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    phi = math.radians(lat0)
    M = a * (1 - e2) / (1 - e2 * math.sin(phi) ** 2) ** 1.5
    N = a / math.sqrt(1 - e2 * math.sin(phi) ** 2)
    lat = lat0 + np.degrees(north / M)
    lon = lon0 + np.degrees(east / (N * math.cos(phi)))
    stamps = pd.Timestamp("2024-05-01T12:00:00Z") + pd.to_timedelta(t, unit="s")
    rows = [s.isoformat() + f";{la:.9f};{lo:.9f};{14.0:.1f};{3.0:.1f};{1.5:.2f};{8.0:.2f}".replace(".", ",")
            for s, la, lo in zip(stamps, lat, lon)]
    p = tmp_path / "gps.txt"
    p.write_text("\n".join(["t;lat;lon;hdg;rud;n;sog"] + rows) + "\n", encoding="utf-8")
    m = ColumnMapping(t=ColumnSpec("t", "iso8601"), lat=ColumnSpec("lat", "deg"), lon=ColumnSpec("lon", "deg"),
                      psi=ColumnSpec("hdg", "deg"), delta=ColumnSpec("rud", "deg"), n=ColumnSpec("n", "rps"),
                      u=ColumnSpec("sog", "kn"), delimiter=";", decimal=",")
    tr = load_mapped(p, m)
    d = tr.data
    assert np.allclose(np.diff(d[C.T]), 0.5)
    assert np.allclose(d[C.X], north, atol=0.02) and np.allclose(d[C.Y], east, atol=0.02)
    assert d[C.U].iloc[0] == pytest.approx(8.0 * 1852 / 3600)
    assert d[C.DELTA].iloc[0] == pytest.approx(math.radians(3.0))
    assert tr.meta.get("positions").startswith("lat/lon")


def test_mapped_decimal_comma_applies_to_time_too(tmp_path):
    """A European log: ';' delimiter, decimal commas everywhere, time in s with a fractional part
    (0,25 s steps).  Before, the time column was parsed with '.' only and the file was refused."""
    t = np.arange(0, 30.0, 0.25)
    rows = [f"{a:.2f};{4.0 * a:.3f};{1.0 * a:.3f};{0.5:.1f};{2.0:.1f};{1.25:.2f}".replace(".", ",") for a in t]
    p = tmp_path / "eu.csv"
    p.write_text("\n".join(["zeit;x;y;kurs;ruder;n"] + rows) + "\n", encoding="utf-8")
    m = ColumnMapping(t=ColumnSpec("zeit", "s"), x=ColumnSpec("x", "m"), y=ColumnSpec("y", "m"),
                      psi=ColumnSpec("kurs", "deg"), delta=ColumnSpec("ruder", "deg"), n=ColumnSpec("n", "rps"),
                      delimiter=";", decimal=",")
    d = load_mapped(p, m).data
    assert np.allclose(d[C.T], t) and np.allclose(d[C.X], 4.0 * t) and d[C.N_PROP].iloc[0] == 1.25


def _marin_like(path, track, drop_row=None, title="Zig-zag manoeuvring for KVLCC2 : 10 / -10"):
    """Write a track in the MARIN layout with 3 significant digits (positive rudder to port)."""
    d = track.data
    psi = d[C.PSI].to_numpy()
    u, v = d[C.U].to_numpy(), d[C.V].to_numpy()
    xd, yd = u * np.cos(psi) - v * np.sin(psi), u * np.sin(psi) + v * np.cos(psi)
    cols = [d[C.T], d[C.X], d[C.Y], 0 * psi, np.degrees(psi), xd, yd, 0 * psi,
            np.degrees(d[C.R]), -np.degrees(d[C.DELTA]), d[C.N_PROP] * 60]
    arr = np.column_stack([np.asarray(c, float) for c in cols])
    lines = ["MARIN(Maritime Research Institute Netherlands)", title, ""]
    for i, row in enumerate(arr):
        if drop_row is not None and i == drop_row:
            continue
        lines.append("\t".join(f"{v:.2E}" for v in row))
    lines += ["\t" * 10] * 3
    path.write_bytes(("\n".join(lines) + "\n").encode("latin-1"))


@pytest.fixture(scope="module")
def full_scale_zigzag():
    from shipid.engine.sim import ZigZag, simulate
    ship = load_ship("kvlcc2_simman_full")
    res = simulate(ship, ZigZag(10, first="port"), dt=0.1352644, duration=700.0)
    return ship, res.track


def test_marin_reconstruction_on_synthetic_truth(tmp_path, full_scale_zigzag):
    ship, truth = full_scale_zigzag
    p = tmp_path / "MARIN_FREE_KVLCC2_zz_10_m.dat"
    _marin_like(p, truth)
    tr = load_track(p)
    t = tr.data[C.T].to_numpy()
    assert np.abs(t - truth.data[C.T].to_numpy()).max() < 1e-3          # time base recovered
    ex = tr.data[C.X].to_numpy() - truth.data[C.X].to_numpy()
    assert np.sqrt(np.mean(ex ** 2)) < 0.3                                 # << 10 m quantum
    q = quantum_3sig(truth.data[C.X])
    assert np.sqrt(np.mean(ex ** 2)) < 0.2 * np.sqrt(np.mean(q ** 2 / 12))
    ep = np.degrees(tr.data[C.PSI].to_numpy() - truth.data[C.PSI].to_numpy())
    assert np.abs(ep).max() < 0.02                                        # < quantum 0.1 deg
    mt, mr = track_metrics(truth, ship.L), track_metrics(tr, ship.L)
    assert np.allclose(mr["overshoot_deg"][:2], mt["overshoot_deg"][:2], atol=0.05)
    assert tr.data[C.DELTA].iloc[-1] * truth.data[C.DELTA].iloc[-1] > 0     # sign restored


@pytest.mark.parametrize("side,stem", [("port", "MARIN_FREE_KVLCC2_tc_35_m"),
                                       ("starboard", "MARIN_FREE_KVLCC2_tc_-35_m"),
                                       ("starboard", "renamed_turn")])
def test_marin_turning_circle_file(tmp_path, side, stem):
    # A MARIN turning-circle file (35 deg, then a pull-out) written from an MMG simulation with
    # 3 significant digits.  The name (tc_<rudder>: positive = port) or, renamed, the header line
    # says it is a turning circle; the IMO figures of the loaded track match the simulation's
    # within the reconstruction error: positions to < 0.3 m of 10 m quanta (1e-3 L) for advance,
    # transfer and TD; the steady diameter is a fitted circle's diameter, i.e. two radii, each off
    # by up to the position error (2e-3 L).
    from shipid.engine.sim import Schedule, TurningCircle, simulate
    ship = load_ship("kvlcc2_simman_full")
    turn = simulate(ship, TurningCircle(35.0, side), dt=0.1352644, duration=900.0).track
    d = turn.data
    t_end = float(d[C.T].iloc[-1])
    t = np.append(d[C.T].to_numpy(), t_end + np.arange(1, 2200) * 0.1352644)
    sign = 1.0 if side == "starboard" else -1.0
    delta = np.where(t <= t_end, sign * np.radians(np.minimum(2.32 * np.maximum(t - float(d[C.T].iloc[0]), 0), 35)),
                     sign * np.radians(np.maximum(35.0 - 2.32 * (t - t_end), 0.0)))
    sched = Schedule(tuple(t), tuple(delta), tuple(np.full(t.size, float(d[C.N_PROP].iloc[0]))))
    truth = simulate(ship, sched, dt=0.1352644).track
    p = tmp_path / f"{stem}.dat"
    _marin_like(p, truth, title="Turning / Pull-out manoeuvring for KVLCC2 : 35 (deg)")
    tr = load_track(p, format="simman-marin")
    assert tr.meta.manoeuvre == "turning"
    mt, mr = track_metrics(truth, ship.L), track_metrics(tr, ship.L)
    assert mr["manoeuvre"] == "turning" and mr["side"] == side
    for k, tol in (("advance_L", 1e-3), ("transfer_L", 1e-3), ("tactical_diameter_L", 1e-3),
                   ("steady_turning_diameter_L", 2e-3)):
        assert mr[k] == pytest.approx(mt[k], abs=tol), k
    assert any("pull-out" in n for n in mr["notes"])


def test_marin_missing_row_detected(tmp_path, full_scale_zigzag):
    _, truth = full_scale_zigzag
    p = tmp_path / "MARIN_FREE_KVLCC2_zz_10_m.dat"
    _marin_like(p, truth, drop_row=40)
    _raises(lambda: load_marin(p), "missing or duplicated", "column 1 (time)", "line ")


def test_load_track_shipid_and_errors(tmp_path):
    t = np.arange(10.0)
    df = pd.DataFrame({C.T: t, C.X: 8 * t, C.Y: 0 * t, C.PSI: 0 * t, C.DELTA: 0 * t, C.N_PROP: 1 + 0 * t})
    p = write_track(Track(df, TrackMeta(name="own")), tmp_path / "own.csv")
    assert load_track(p).name == "own" and load_track(p, format="shipid").name == "own"
    _raises(lambda: load_track(p, format="nmea"), "unknown track format 'nmea'")
    _raises(lambda: load_track(p, format="mapped"), "needs a column mapping")
    odd = tmp_path / "log.bin"
    odd.write_bytes(b"\x00\x01")
    _raises(lambda: load_track(odd), "cannot tell the file format")


@pytest.mark.shared_data
@needs_data
@pytest.mark.parametrize("fname,fmt,ship", [("HSVA_CPMC_KVLCC2_Z_10_10_P.dat", "simman-hsva", "kvlcc2_simman"),
                                            ("MARIN_FREE_KVLCC2_zz_20_m.dat", "auto", "kvlcc2_simman_full")])
def test_shipid_metrics_cli_on_real_files(cli, fname, fmt, ship):
    """The issue's check as users run it: `shipid metrics FILE --format ... --json` gives the
    README's overshoots within 0.3 deg."""
    import json

    r = cli("metrics", DATA / fname, "--format", fmt, "--ship", ship, "--json")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    first, second = REFERENCE[fname]
    assert m["overshoot_deg"][0] == pytest.approx(first, abs=0.3)
    assert m["overshoot_deg"][1] == pytest.approx(second, abs=0.3)
