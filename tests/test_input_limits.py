"""Input limits (engine/io/limits.py, docs/measured_data.md#input-limits): every reader refuses what
no valid file holds -- before any work starts, with an InputError naming file, line, row, column or
field -- and nothing valid is refused.  One test (or parameter) per limit; real files in tmp_path."""
from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
import threading
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from test_loaders import _raises as raises  # one InputError-and-message helper for the reader tests

from shipid.engine import columns as C
from shipid.engine.errors import InputError, ShipidWarning
from shipid.engine.io import (
    ColumnMapping,
    ColumnSpec,
    detect_format,
    load_hsva,
    load_mapped,
    load_marin,
    load_track,
    read_track,
    sidecar_path,
    write_track,
)
from shipid.engine.io import limits as L
from shipid.engine.io.coeffile import from_dict, load_fit, to_dict, to_json
from shipid.engine.io.timebase import uniform_or_resample
from shipid.engine.kinematics.differentiate import body_kinematics, track_kinematics
from shipid.engine.regression.terms import TermSet, parse_term
from shipid.engine.ship import load_ship
from shipid.engine.track import Track, TrackMeta

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_tracks"
HEADER = "t_s,x_m,y_m,psi_deg,delta_deg,n_rps"


def rows(n=12, dt=1.0):
    return [f"{i * dt!r},{7.9 * i!r},{0.1 * i * i!r},{0.5 * i!r},10.0,1.75" for i in range(n)]


def csv_file(tmp_path, body_rows=None, name="t.csv", header=HEADER, end="\n"):
    p = tmp_path / name
    p.write_text("\n".join([header] + (rows() if body_rows is None else body_rows)) + end, encoding="utf-8")
    return p


def _hsva_text(n=30, dt=0.05):
    lines = [" HSVA, experimental data CPMC", " KVLCC2", " Z10\xb0/10\xb0 starting to port", " Time series of motions"]
    for i in range(n):
        t = i * dt
        vals = [t, 2.0 + 1.18 * t, 0.0, 0.01 * t, 1.18, 0.0, 0.5, 0.0, 5.0 if t > 0.2 else 0.0, 10.23, 41.0, 1.02]
        lines.append(" ".join(f"{v:18.9f}" for v in vals))
    return "\n".join(lines) + "\n"


def _mapped_csv(tmp_path, name="log.csv", rows=None, header="time,east,north,hdg,rud,rpm"):
    if rows is None:
        rows = [f"{i},{2.0 * i},{8.0 * i},{10.0 + 0.1 * i},{-5.0 if i > 3 else 0.0},90" for i in range(20)]
    p = tmp_path / name
    p.write_bytes(("\n".join([header] + rows) + "\n").encode("utf-8"))
    return p


MAP = ColumnMapping(t=ColumnSpec("time", "s"), x=ColumnSpec("north", "m"), y=ColumnSpec("east", "m"),
                    psi=ColumnSpec("hdg", "deg"), delta=ColumnSpec("rud", "deg"), n=ColumnSpec("rpm", "rpm"),
                    rudder_sign="port", max_gap_s=5.0, name="trial")


def with_cell(r, col, value):
    cells = r.split(",")
    cells[col] = value
    return ",".join(cells)


# --- the stated limits ----------------------------------------------------------------------

def test_docs_state_the_limits_of_the_code():
    """docs/measured_data.md carries the two tables generated from engine/io/limits.py."""
    doc = (ROOT / "docs" / "measured_data.md").read_text(encoding="utf-8")
    start = doc.index("<!-- input limits: generated")
    block = doc[doc.index("\n", start) + 1: doc.index("<!-- end of input limits -->")]
    assert block == L.limits_markdown()
    for key in ("track_bytes", "json_bytes", "rows", "columns", "line_chars", "json_depth", "number_chars",
                "grid_samples", "gap_steps"):
        assert key in L.FILE_LIMITS


# --- numbers: ASCII decimal literals only ------------------------------------------------------

@pytest.mark.parametrize("cell, fragment", [
    ("1_000", "no '_' digit separators"),
    ("\u0661\u0662\u0663", "non-ASCII character '\u0661' (U+0661)"),   # Arabic-Indic 123: float() takes it
    ("1.5\u00a0", "non-ASCII character '\\xa0' (U+00A0)"),          # NBSP: float() strips it
    ("nan", "NaN"), ("-inf", "infinite"), ("Infinity", "infinite"),
    ("1e309", "out of the range of a double"),
    ("1e-320", "below 1e-100"),                              # subnormal: an underflow, not a value
    ("0x10", "is not a number"), ("1.5.2", "is not a number"), ("1e", "is not a number"),
    ("+", "is not a number"), ("\x0c1.5", "is not a number"),
    ("1" * 65, "65 characters"),
    ("1" + "0" * 5000, "5001 characters"),                   # int('1000...') would raise ValueError
])
def test_number_syntax_in_the_shipid_csv(tmp_path, cell, fragment):
    body = rows()
    body[4] = with_cell(body[4], 3, cell)
    p = csv_file(tmp_path, body)
    where = ("line 6, column",) if "non-ASCII" in fragment else ("line 6", "data row 5", "column 'psi_deg'")
    msg = raises(lambda: read_track(p), p.name, *where, fragment)
    assert len(msg) < 400                                   # the cell is shortened, not echoed


@pytest.mark.parametrize("cell, value", [(" 1.5", 1.5), ("1.5 ", 1.5), ("+1.5", 1.5), (".5", 0.5), ("5.", 5.0),
                                         ("-1.5E+01", -15.0), ("0", 0.0), ("-0.0", 0.0), ("1e-99", 1e-99)])
def test_valid_number_spellings_are_read(tmp_path, cell, value):
    body = rows()
    body[4] = with_cell(body[4], 3, cell)
    tr = read_track(csv_file(tmp_path, body))
    assert tr.data[C.PSI].iloc[4] == pytest.approx(math.radians(value), rel=1e-15)


def test_numbers_in_simman_and_mapped_files(tmp_path):
    p = tmp_path / "HSVA_CPMC_KVLCC2_Z_10_10_S.dat"
    lines = _hsva_text().splitlines()
    cells = lines[8].split()
    cells[3] = "1_0"
    lines[8] = "  ".join(cells)
    p.write_text("\n".join(lines) + "\n", encoding="cp1252")
    raises(lambda: load_hsva(p), "line 9", "column 4 (psi)", "'_'")
    body = [f"{i},{2.0 * i},{8.0 * i},10,0,90" for i in range(10)]
    body[3] = "3,6,24,1e400,0,90"
    raises(lambda: load_mapped(_mapped_csv(tmp_path, rows=body), MAP), "line 5", "'hdg'", "range of a double")
    # whitespace-delimited: a non-breaking space is not a separator (str.split() would take it)
    m = ColumnMapping(**{**MAP.__dict__, "delimiter": "whitespace"})
    body = [f"{i} {2.0 * i} {8.0 * i} 10 0 90" for i in range(10)]
    body[2] = "2 4\u00a016 10 0 90"
    p = _mapped_csv(tmp_path, "ws.log", rows=body, header="time east north hdg rud rpm")
    raises(lambda: load_mapped(p, m), "line 4", "non-ASCII", "U+00A0")


# --- magnitudes ----------------------------------------------------------------------------------

@pytest.mark.parametrize("col, ok, bad", [
    (3, "1e6", "1.0001e6"),            # psi_deg: heading unwrapped over 2778 turns
    (3, "-1e6", "1e308"),              # the probe's 'fit' with R^2 = 1
    (1, "1e8", "2e8"),                 # x_m
    (5, "1e4", "-2e4"),                # n_rps (negative rps is the fit's business)
])
def test_magnitudes_in_the_shipid_csv(tmp_path, col, ok, bad):
    body = rows()
    body[6] = with_cell(body[6], col, ok)
    assert len(read_track(csv_file(tmp_path, body))) == 12
    body[6] = with_cell(body[6], col, bad)
    p = csv_file(tmp_path, body)
    raises(lambda: read_track(p), "line 8", "data row 7", HEADER.split(",")[col], "physically possible")


def test_magnitudes_of_optional_columns_and_time(tmp_path):
    body = [r + ",1e15,1e18,1e3" for r in rows()]
    tr = read_track(csv_file(tmp_path, body, header=HEADER + ",X_N,N_Nm,u_mps"))
    assert tr.data[C.FN].iloc[0] == 1e18
    for j, bad, what in ((6, "2e15", "a force"), (7, "2e18", "a moment"), (8, "1001", "a speed")):
        b = list(body)
        b[2] = with_cell(b[2], j, bad)
        p = csv_file(tmp_path, b, header=HEADER + ",X_N,N_Nm,u_mps")
        raises(lambda: read_track(p), "line 4", what)
    b = rows()
    b = [with_cell(r, 0, repr(2e10 + i)) for i, r in enumerate(b)]
    p = csv_file(tmp_path, b)
    raises(lambda: read_track(p), "column 't_s'", "a time", "1e10 s")


def test_writer_refuses_magnitudes_and_writes_underflows_as_zero(tmp_path):
    t = np.arange(10.0)
    df = pd.DataFrame({C.T: t, C.X: 8 * t, C.Y: 0 * t, C.PSI: 0 * t, C.DELTA: 0 * t, C.N_PROP: 1 + 0 * t})
    tiny = df.copy()
    tiny.loc[3, C.Y] = 1e-320
    tiny.loc[4, C.PSI] = -1e-200
    p = write_track(Track(tiny, TrackMeta(name="tiny")), tmp_path / "tiny.csv")
    back = read_track(p)
    assert back.data[C.Y].iloc[3] == 0.0 and back.data[C.PSI].iloc[4] == 0.0
    assert write_track(back, tmp_path / "again.csv").read_bytes() == p.read_bytes()
    big = df.copy()
    big.loc[5, C.X] = 1e9
    raises(lambda: write_track(Track(big, TrackMeta(name="big")), tmp_path / "big.csv"), "big.csv", "x_m",
           "row 6", "1e8 m")
    assert not (tmp_path / "big.csv").exists()


def test_denormal_heading_is_refused_before_the_fit(tmp_path):
    """psi_deg = 1e-320 in the acceleration track used to end in 'Out of range float values are not
    JSON compliant' when the coefficient file was written."""
    lines = (SAMPLES / "acceleration.csv").read_text().splitlines()
    lines[600] = with_cell(lines[600], 3, "1e-320")
    p = tmp_path / "acc.csv"
    p.write_text("\n".join(lines) + "\n")
    raises(lambda: read_track(p), "line 601", "data row 600", "'psi_deg'", "below 1e-100")


def test_coefficient_file_with_non_finite_values_is_not_written():
    fit = load_fit(_coefficient_file())
    bad = replace(fit, coefficients=tuple((n, float("nan") if i == 1 else v) for i, (n, v) in enumerate(fit.coefficients)))
    raises(lambda: to_json(bad), "non-finite value in coefficients.", "degenerate")


# --- time: gaps and grids -------------------------------------------------------------------------

def test_a_huge_time_gap_is_an_error_naming_both_lines(tmp_path):
    """The probe's 11-row, 420-byte track whose last stamp is 1e7 s made 'fit' allocate 4 GB."""
    body = rows(11)
    body[-1] = with_cell(body[-1], 0, "1e7")
    p = csv_file(tmp_path, body)
    assert p.stat().st_size < 600
    raises(lambda: read_track(p), "line 12", "data row 11", "'t_s'", "gap of", "line 11", "t = 1e+07 s",
           "exceeds the limit max_gap_s = 10 s (10 x the median interval 1 s)")
    # the lower median: among two intervals one long one cannot hide
    p = csv_file(tmp_path, ["0,0,0,0,0,1", "1,8,0,0,0,1", "1e6,16,0,0,0,1"])
    raises(lambda: read_track(p), "gap of", "line 4")
    # within the limit (a dropout of 9 samples) the stamps are kept as they are
    body = [r for i, r in enumerate(rows(30)) if not 5 <= i < 14]
    assert np.diff(read_track(csv_file(tmp_path, body)).data[C.T]).max() == 10.0
    body = [r for i, r in enumerate(rows(30)) if not 5 <= i < 15]
    p = csv_file(tmp_path, body)
    raises(lambda: read_track(p), "gap of 11 s")
    assert len(read_track(p, max_gap_s=11.0)) == 20          # the Python API can allow more


def test_sampling_faster_than_10_khz_is_refused(tmp_path):
    """t_s = k * 1e-90 used to end in 'Python int too large to convert to C ssize_t' (the default
    step is sought among multiples of the sampling interval)."""
    for dt in (1e-90, 1e-6):
        p = csv_file(tmp_path, rows(12, dt=dt))
        raises(lambda: read_track(p), "'t_s'", "median sampling interval", "shorter than the limit of 0.0001 s")
    assert len(read_track(csv_file(tmp_path, rows(12, dt=1e-3)))) == 12
    m = ColumnMapping(**{**MAP.__dict__, "step_s": 1e-5})
    raises(lambda: load_mapped(_mapped_csv(tmp_path), m), "log.csv", "sampling step is 1e-05 s")


def test_near_duplicate_stamp_is_a_duplicate(tmp_path):
    body = rows()
    body[1] = with_cell(body[1], 0, "1e-12")
    p = csv_file(tmp_path, body)
    raises(lambda: read_track(p), "line 3", "a duplicate stamp")


def test_writer_refuses_a_track_the_reader_would_reject_for_its_gap(tmp_path):
    t = np.r_[np.arange(10.0), 1e7]
    df = pd.DataFrame({C.T: t, C.X: 8 * np.arange(11.0), C.Y: 0 * t, C.PSI: 0 * t, C.DELTA: 0 * t,
                       C.N_PROP: 1 + 0 * t})
    raises(lambda: write_track(Track(df, TrackMeta(name="gap")), tmp_path / "gap.csv"), "gap of",
           "the reader would reject it")


def test_grid_limits_name_the_track():
    t = np.r_[np.arange(100) * 1e-3, 1e4]            # 1 ms sampling, then a long span: 1e7 samples at h = 1 ms
    raises(lambda: body_kinematics(t, 8 * t, 0 * t, 0.01 * t, 1e-3), "uniform grid of 1e+07 samples",
           "2,000,000 samples")
    n = 100
    t = np.arange(n, dtype=float)
    df = pd.DataFrame({C.T: t, C.X: 8 * t, C.Y: 0 * t, C.PSI: 0.01 * t, C.DELTA: 0 * t, C.N_PROP: 1 + 0 * t})
    tr = Track(df, TrackMeta(name="long"))
    raises(lambda: track_kinematics(tr, 1e-5), "track 'long'", "uniform grid of 9.9e+06 samples")
    # the RTS smoother's output grid goes through the same check (before any smoothing)
    from shipid.engine.kinematics.smoothing import smoothed_track_kinematics
    raises(lambda: smoothed_track_kinematics(tr, 1e-5), "track 'long'", "uniform grid")
    raises(lambda: uniform_or_resample(np.array([0.0, 0.5, 1e4]), {"a": np.zeros(3)}, 1e-3, what="log.csv"),
           "log.csv", "uniform grid")


def test_mapped_step_cannot_build_a_huge_grid(tmp_path):
    p = _mapped_csv(tmp_path, rows=[f"{1000 * i},{2.0 * i},{8.0 * i},10,0,90" for i in range(20)])
    m = ColumnMapping(**{**MAP.__dict__, "step_s": 1e-3, "max_gap_s": 2000.0})
    raises(lambda: load_mapped(p, m), p.name, "uniform grid of 1.9e+07 samples", "2,000,000")


def _run_cli(args, cwd, mem_bytes=2_000_000_000, timeout=60):
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (mem_bytes, mem_bytes))
    return subprocess.run([sys.executable, "-m", "shipid", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, preexec_fn=limit)


def test_cli_fit_of_the_gap_track_fails_cleanly_within_bounded_memory(tmp_path):
    body = rows(11)
    body[-1] = with_cell(body[-1], 0, "1e7")
    csv_file(tmp_path, body, name="gap.csv")
    r = _run_cli(["fit", "gap.csv", "--set", "linear", "--out", "c.json"], tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("shipid: error: gap.csv: line 12"), r.stderr
    assert not (tmp_path / "c.json").exists()


# --- truncation -----------------------------------------------------------------------------------

def test_truncation_what_is_and_is_not_detected(tmp_path):
    full = "\n".join([HEADER] + rows()) + "\n"
    # a last row with missing fields: an error
    p = tmp_path / "cut.csv"
    p.write_text(full[: full.rindex(",10.0,1.75")] + ",10")
    raises(lambda: read_track(p), "line 13", "data row 12", "truncated")
    # cut inside the last number, every field present: undetectable, but the missing line end warns
    p.write_text(full[:-2])
    with pytest.warns(ShipidWarning, match=r"line 13 \(the last\) has no line end"):
        assert read_track(p).data[C.N_PROP].iloc[-1] == 1.7
    # cut at a line end: a complete, shorter track; no warning
    p.write_text(full[: full.rindex("11.0,")])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(read_track(p)) == 11


def test_every_line_reader_warns_of_a_missing_last_line_end(tmp_path):
    p = tmp_path / "HSVA_CPMC_KVLCC2_Z_10_10_S.dat"
    p.write_bytes(_hsva_text().rstrip("\n").encode("cp1252"))
    with pytest.warns(ShipidWarning, match=r"line 34 \(the last\) has no line end"):
        assert len(load_hsva(p)) == 30
    q = _mapped_csv(tmp_path)
    q.write_bytes(q.read_bytes().rstrip(b"\n"))
    with pytest.warns(ShipidWarning, match=r"log\.csv: line 21 \(the last\) has no line end"):
        assert len(load_mapped(q, MAP)) == 20


# --- files: regular files within the size limits ------------------------------------------------

def _with_timeout(fn, seconds=10):
    out = {}

    def run():
        try:
            fn()
        except BaseException as e:        # noqa: BLE001 - reported to the test
            out["e"] = e
    th = threading.Thread(target=run, daemon=True)
    th.start()
    th.join(seconds)
    assert not th.is_alive(), "the reader blocked"
    return out.get("e")


@pytest.mark.parametrize("reader", ["read_track", "load_track", "detect_format", "hsva", "marin", "mapping",
                                    "coefficients", "ship", "terms", "mapped"])
def test_a_fifo_is_refused_without_blocking(tmp_path, reader):
    p = tmp_path / {"hsva": "HSVA_CPMC_KVLCC2_Z_10_10_S.dat", "marin": "MARIN_FREE_KVLCC2_zz_10_m.dat",
                    "mapping": "m.json", "coefficients": "c.json", "ship": "s.toml", "terms": "t.txt"}.get(reader, "f.csv")
    os.mkfifo(p)
    fn = {"read_track": lambda: read_track(p), "load_track": lambda: load_track(p),
          "detect_format": lambda: detect_format(p), "hsva": lambda: load_hsva(p), "marin": lambda: load_marin(p),
          "mapping": lambda: ColumnMapping.from_json(p), "coefficients": lambda: load_fit(p),
          "ship": lambda: load_ship(str(p)), "terms": lambda: TermSet.from_file(p),
          "mapped": lambda: load_mapped(p, MAP)}[reader]
    e = _with_timeout(fn)
    assert isinstance(e, InputError) and "named pipe (FIFO)" in str(e) and p.name in str(e), e


def test_devices_and_directories_are_refused(tmp_path):
    (tmp_path / "zero.csv").symlink_to("/dev/zero")
    e = _with_timeout(lambda: read_track(tmp_path / "zero.csv"))
    assert isinstance(e, InputError) and "character device" in str(e)
    e = _with_timeout(lambda: load_track(tmp_path / "zero.csv"))
    assert isinstance(e, InputError) and "character device" in str(e)
    (tmp_path / "d.csv").mkdir()
    raises(lambda: read_track(tmp_path / "d.csv"), "is a directory")
    side = csv_file(tmp_path, name="s.csv")
    sidecar_path(side).symlink_to("/dev/zero")
    raises(lambda: read_track(side), "s.meta.json", "character device")


def test_a_folder_with_a_fifo_does_not_block(tmp_path):
    from shipid.engine.io import read_manifest, tracks_in_dir

    csv_file(tmp_path, name="good.csv")
    os.mkfifo(tmp_path / "pipe.csv")
    out = {}
    e = _with_timeout(lambda: out.setdefault("tracks", tracks_in_dir(tmp_path)))
    assert e is None and [t.name for t in out["tracks"]] == ["good"]
    (tmp_path / "manifest.json").write_text(json.dumps({"schema": "shipid.manifest/1", "tracks": ["pipe.csv"]}))
    e = _with_timeout(lambda: tracks_in_dir(tmp_path))
    assert isinstance(e, InputError) and "pipe.csv" in str(e)
    (tmp_path / "manifest.json").write_text(json.dumps({"schema": "shipid.manifest/1", "tracks": ["good\u0000.csv"]}))
    raises(lambda: read_manifest(tmp_path), "manifest.json", "control characters")


def test_size_limits(tmp_path, monkeypatch):
    p = csv_file(tmp_path)
    monkeypatch.setitem(L.FILE_LIMITS, "track_bytes", (100, "bytes of a track file", ""))
    raises(lambda: read_track(p), p.name, "more than the limit of 100 bytes")
    monkeypatch.undo()
    sidecar_path(p).write_text(json.dumps({"extra": {"pad": "x" * (1 << 20)}}))
    raises(lambda: read_track(p), "t.meta.json", "more than the limit of 1 MB")
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (1 << 20) + "\n")
    raises(lambda: load_ship(str(big)), "big.toml", "1 MB")


def test_line_length_columns_and_rows(tmp_path, monkeypatch):
    body = rows()
    body[2] = body[2] + " " * 70000
    p = csv_file(tmp_path, body)
    raises(lambda: read_track(p), "line 4", "more than the limit of 65536")
    header = HEADER + "".join(f",c{j}_m" for j in range(60))
    p = csv_file(tmp_path, [r + ",0" * 60 for r in rows()], header=header)
    raises(lambda: read_track(p), "line 1", "66 columns", "limit of 64")
    monkeypatch.setitem(L.FILE_LIMITS, "rows", (10, "rows", ""))
    p = csv_file(tmp_path)
    raises(lambda: read_track(p), "more than 10 data rows")


# --- JSON: depth, numbers, constants, keys ---------------------------------------------------

@pytest.mark.parametrize("text, fragment", [
    ("[" * 100000 + "]" * 100000, "deeper than the limit of 32"),
    ('{"extra": {"a": ' + "[" * 32 + "]" * 32 + "}}", "deeper than the limit of 32"),
    ('{"scale": 1' + "0" * 5000 + "}", "5001 characters"),          # int() would raise ValueError
    ('{"scale": 1e400}', "out of the range of a double"),
    ('{"scale": NaN}', "NaN in this sidecar is not valid JSON"),
    ('{"scale": -Infinity}', "not valid JSON"),
    ('{"name": "a", "name": "b"}', "'name' appears twice"),
    ('{"scale": 1e-320}', "a model scale lies in"),
    ('{"scale": 1e9}', "a model scale lies in"),
    ('{"name": "two\\nlines"}', "control characters"),
    ('{"name": "' + "n" * 300 + '"}', "longer than 256"),
])
def test_sidecar_limits(tmp_path, text, fragment):
    p = csv_file(tmp_path)
    sidecar_path(p).write_text(text)
    msg = raises(lambda: read_track(p), "t.meta.json", fragment)
    assert len(msg) < 500


def test_deepest_allowed_sidecar_is_read(tmp_path):
    p = csv_file(tmp_path)
    sidecar_path(p).write_text('{"extra": {"a": ' + "[" * 30 + "]" * 30 + "}}")
    a = read_track(p).meta.get("a")
    for _ in range(29):
        assert isinstance(a, tuple) and len(a) == 1
        a = a[0]
    assert a == ()


def test_mapping_and_coefficient_file_limits(tmp_path):
    jp = tmp_path / "map.json"
    doc = MAP.to_dict()
    text = json.dumps(doc).replace('"header_lines": 0', '"header_lines": 1' + "0" * 5000)
    jp.write_text(text)
    raises(lambda: ColumnMapping.from_json(jp), "map.json", "5001 characters")
    for key, value, fragment in (("header_lines", 10 ** 9, "more than the limit"), ("scale", 0.0, "scale must be"),
                                 ("name", "a\tb", "control characters"), ("has_header", "yes", "true or false"),
                                 ("encoding", 5, "must be a string"), ("encoding", "rot13", "unknown text encoding"),
                                 ("step_s", True, "step_s")):
        jp.write_text(json.dumps({**doc, key: value}))
        raises(lambda: ColumnMapping.from_json(jp), "map.json", fragment)
    cp = tmp_path / "c.json"
    cp.write_text(_coefficient_file().read_text().replace('"version": 1', '"version": 1' + "0" * 5000))
    raises(lambda: load_fit(cp), "c.json", "5001 characters")


def _coefficient_file(cache={}):
    if "p" not in cache:
        import tempfile

        import shipid

        ship = shipid.load_ship("kvlcc2")
        tracks = [shipid.read_track(SAMPLES / f"{n}.csv") for n in ("zigzag_10_10_starboard", "turning_35_starboard")]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ShipidWarning)      # advice on the added masses
            fit = shipid.fit(tracks, ship, "linear", h=1.0)
        d = Path(tempfile.mkdtemp())
        cache["p"] = d / "linear.json"
        cache["p"].write_text(to_json(fit) + "\n")
    return cache["p"]


@pytest.mark.parametrize("mutate, fragment", [
    (lambda d: d.update(settings=[1]), "field 'settings' must be a JSON object"),
    (lambda d: d.update(provenance="x"), "field 'provenance' must be a JSON object"),
    (lambda d: d["settings"].update(rank=[1]), "field 'settings'"),
    (lambda d: d["settings"].update(rank={"X": "two"}), "field 'settings'"),
    (lambda d: d["settings"].update(rcond="small"), "field 'settings'"),
    (lambda d: d["nondimensional"].update(Xu="big"), "field 'nondimensional'"),
    (lambda d: d["diagnostics"]["X"].update(rank=1e300), "field 'diagnostics'"),
    (lambda d: d["diagnostics"]["X"].update(values="abc"), "field 'diagnostics'"),
    (lambda d: d["diagnostics"].update(Z={}), "unknown equation 'Z'"),
    (lambda d: d.update(ship=["kvlcc2"]), "field 'ship' must be a string"),
    (lambda d: d.update(coefficients={f"X{'u' * 9}": 1.0}), "more than the limit of 8"),
])
def test_coefficient_file_reader_names_the_bad_field(mutate, fragment):
    doc = json.loads(_coefficient_file().read_text())
    assert from_dict(doc).names == tuple(doc["coefficients"])
    mutate(doc)
    raises(lambda: from_dict(doc, where="c.json"), "c.json", fragment)


def test_coefficient_file_round_trip_is_unchanged():
    fit = load_fit(_coefficient_file())
    assert to_json(from_dict(to_dict(fit))) == to_json(fit)


# --- ship files (TOML) and term lists -------------------------------------------------------------

def test_ship_file_limits(tmp_path):
    from shipid.engine.ship import preset_toml

    good = preset_toml("kvlcc2")
    p = tmp_path / "mine.toml"
    p.write_bytes(good.replace('name = "kvlcc2"', 'name = "caf\xe9"').encode("latin-1"))
    raises(lambda: load_ship(str(p)), "mine.toml", "line ", "column", "0xE9")
    p.write_text(good + "\nbig = 1" + "0" * 5000 + "\n")
    raises(lambda: load_ship(str(p)), "mine.toml", "4300 digits")
    p.write_text(good.replace("[particulars]", "[particulars]\nx = " + "[" * 5000 + "]" * 5000, 1))
    raises(lambda: load_ship(str(p)), "mine.toml", "too deeply")
    p.write_text(good.replace("[particulars]", "[particulars]\nx = " + "[" * 40 + "]" * 40, 1))
    raises(lambda: load_ship(str(p)), "mine.toml", "deeper than the limit of 32")
    p.write_text(good.replace("[particulars]", "[particulars]\nx = 1" + "0" * 100, 1))
    raises(lambda: load_ship(str(p)), "mine.toml", "more than 64 digits")
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text(f'base = "{b}"\nscale = 10\n')
    b.write_text(f'base = "{a}"\nscale = 10\n')
    raises(lambda: load_ship(str(a)), "in a loop", "a.toml -> b.toml -> a.toml")
    a.write_text('base = "kvlcc2"\nscale = 10\n')
    assert load_ship(str(a)).scale == 10


def test_term_parser_limits(tmp_path):
    assert parse_term("X" + "u" * 8).order == 8
    raises(lambda: parse_term("X" + "u" * 9), "9 factors", "limit of 8")
    raises(lambda: parse_term("X" + "u" * 100000), "100001 characters", "limit of 32")
    assert len(TermSet.from_names([f"X{'u' * a}{'v' * b}" for a in range(1, 9) for b in range(0, 8 - a + 1)]
                                  + [f"Y{'u' * a}{'r' * b}" for a in range(1, 9) for b in range(0, 8 - a + 1)]
                                  + [f"N{'v' * a}{'r' * b}" for a in range(1, 9) for b in range(0, 8 - a + 1)])) == 108
    raises(lambda: TermSet.from_names(["Xuu"] * 129), "129 coefficients", "limit of 128")
    f = tmp_path / "set.txt"
    f.write_bytes(b"Xuu\nYv\xe9\n")
    raises(lambda: TermSet.from_file(f), "set.txt", "line 2", "column 3", "0xE9")


# --- encodings: every UTF-8 reader names line and byte ----------------------------------------

def test_every_reader_names_line_and_byte_of_an_encoding_error(tmp_path):
    p = csv_file(tmp_path)
    p.write_bytes(p.read_bytes().replace(b"1.75\n", b"1.7\xe9\n", 3))
    raises(lambda: read_track(p), "line 2, column 25", "0xE9")
    q = csv_file(tmp_path, name="q.csv")
    sidecar_path(q).write_bytes(b'{"name":\n "caf\xe9"}')
    raises(lambda: read_track(q), "q.meta.json", "line 2", "column 6", "0xE9")
    m = tmp_path / "m.json"
    m.write_bytes(json.dumps(MAP.to_dict()).encode().replace(b'"trial"', b'"tri\xe9l"'))
    raises(lambda: ColumnMapping.from_json(m), "m.json", "line 1", "0xE9")
    c = tmp_path / "c.json"
    c.write_bytes(_coefficient_file().read_bytes().replace(b'"kvlcc2"', b'"kvlcc\xe9"', 1))
    raises(lambda: load_fit(c), "c.json", "line ", "0xE9")
    u16 = tmp_path / "u16.csv"
    u16.write_bytes(("\n".join([HEADER] + rows()) + "\n").encode("utf-16"))
    raises(lambda: read_track(u16), "line 1", "UTF-16")


def test_mapped_log_with_huge_iso_dates_and_columns(tmp_path):
    m = ColumnMapping(t=ColumnSpec("time", "iso8601"), x=ColumnSpec("north", "m"), y=ColumnSpec("east", "m"),
                      psi=ColumnSpec("hdg", "deg"), delta=ColumnSpec("rud", "deg"), n=ColumnSpec("rpm", "rpm"))
    body = [f"2024-01-01T00:00:{i:02d}Z,{2.0 * i},{8.0 * i},10,0,90" for i in range(20)]
    assert len(load_mapped(_mapped_csv(tmp_path, rows=body), m)) == 20
    body[5] = "99999-01-01T00:00:05Z,10,40,10,0,90"
    raises(lambda: load_mapped(_mapped_csv(tmp_path, rows=body), m), "line 7", "'time'")
    body[5] = "2024-01-01T00:00:05Z" + "0" * 80 + ",10,40,10,0,90"
    raises(lambda: load_mapped(_mapped_csv(tmp_path, rows=body), m), "line 7", "more than the limit of 64")
