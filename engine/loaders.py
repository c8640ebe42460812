"""Loaders for measured tracks: SIMMAN 2008 KVLCC2 files (HSVA, MARIN) and mapped CSV logs.

Every loader returns a :class:`engine.track.Track` in the engine's conventions (DESIGN §3): SI
columns of ``engine/columns.py``, x north, y east, psi clockwise from north, **rudder positive to
starboard** (sources with the opposite sign are negated here and ``meta.rudder_sign`` records the
source's convention), on a **uniform time base**.  Bad input raises :class:`InputError` naming the
file, the line (1-based line number in the file) and the column.

Text decoding (one strict rule for every format)
    A file is decoded strictly in one declared encoding (HSVA: cp1252, MARIN: latin-1, mapped:
    ``mapping.encoding``, default UTF-8).  Numeric data rows must be pure ASCII: a non-ASCII byte
    in a data row is an error naming line and column.  A UTF-8 file with a stray single-byte
    (cp1252/latin-1) character fails UTF-8 decoding and is reported with line and column; a file
    declared single-byte that contains both valid UTF-8 multi-byte sequences and bytes that are not
    valid UTF-8 is rejected as *mixed encodings*; one that is entirely valid UTF-8 with non-ASCII
    text although declared single-byte is rejected too (its header would read as mojibake).

HSVA (``HSVA_CPMC_KVLCC2_Z_<rudder>_<switch>[_P|_S].dat``, model scale 1:45.714)
    4 header lines, 12 whitespace-separated columns (README of the data folder): t, x, y, psi (deg),
    dx/dt, dy/dt, r (deg/s), roll (deg), delta (deg, positive to PORT -> negated), n (rps), thrust
    (N), torque (N m).  Columns 5-6 are NOT body u, v as the README says: they are the earth-fixed
    velocities (equal to the differences of x, y within 0.0005 m/s RMS on all 13 files; as body
    u, v they would be off by up to 0.34 m/s RMS), so they are rotated into the body frame by psi
    for the track's u_mps, v_mps.  20 Hz, uniform.  Duplicate stamps and gaps longer than ``max_gap_s`` (default
    1.5 x the median step: no missing sample) are errors; shorter irregularities are resampled.

MARIN (``MARIN_FREE_KVLCC2_zz_<first rudder>_m.dat``, full-scale values)
    2 header lines, 11 columns: t, x, y, roll, psi, dx/dt, dy/dt (earth-fixed), roll rate, r, delta
    (positive to PORT -> negated), n (rpm -> rps).  Every number has 3 significant digits.

    *Time base.*  Stamps repeat (0.1 s resolution from 10 s, 1 s from 100 s), so the stamps are
    replaced by ``t_k = t_0 + k dt`` with the constant true interval estimated by a weighted least-
    squares line through (row index, stamp), each stamp weighted by 1 / its quantum (3 significant
    digits).  This is the "count of rows over the span" estimate made robust: the long span fixes
    dt, the finely resolved early stamps fix t_0.  Every stamp must then lie within one quantum of
    its line value, else rows are missing or duplicated and an InputError names the first bad line.
    On the four files dt = 0.1352644 +- 0.0000003 s (span estimate 0.13527-0.13531 s); this is
    0.02000 s at model scale (50 Hz) x sqrt(45.714) within 0.03 %.

    *Positions and heading* (complementary reconstruction).  x, y above 1000 m are quantised to
    10 m and psi above 10 deg to 0.1 deg, so they must not be differentiated as given.  The
    earth-fixed velocity columns (and the yaw rate) are quantised at 0.1 % but unbiased sample to
    sample: x_rec = X + S(x - X) with X the trapezoidal integral of dx/dt and S a weighted local-
    quadratic smoother (Hann window of ``recon_window_s`` = 60 s full scale, weights 1/quantum^2),
    i.e. the short-term shape comes from the velocities and the long-term level from the positions
    (the correction S(x - X) is slow: a drift of 1-3 m over the run on x, < 1 m on y).  psi uses the
    yaw-rate column the same way; r differs from d(psi)/dt by a bias of about -0.005 deg/s and a
    slow +-0.15 deg wander that the correction removes.  The residuals raw - reconstructed are
    quantisation noise (RMS ~ quantum / sqrt(12)); their RMS and the derivative check
    d(x_rec, y_rec)/dt - (velocity columns) are stored in ``meta.extra`` (on the four files: 99th
    percentile < 0.06 m/s, max 0.04-0.10 m/s at the ends of a run, mean <= 0.004 m/s, i.e.
    < 0.5 % of the speed).  The velocity columns themselves carry wiggles of ~0.1 m/s over ~1 s,
    so the reconstructed positions still need smoothing before a second derivative
    (engine.smoothing).  The track's u, v, r are the
    derivatives of the reconstructed x, y, psi (velocity columns + the slow correction), rotated
    into the body frame.
"""
from __future__ import annotations

import csv
import io
import json
import math
import re
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np
import pandas as pd

from . import columns as C
from .errors import InputError
from .track import Track, TrackMeta, read_file_bytes, read_track

__all__ = [
    "SIMMAN_SCALE", "FORMATS", "load_hsva", "load_marin", "ColumnSpec", "ColumnMapping",
    "load_mapped", "load_mapped_segments", "load_track", "detect_format", "froude_scale_track",
    "latlon_to_local", "quantum_3sig", "parse_simman_name",
]

#: model scale of the SIMMAN 2008 KVLCC2 models (HSVA and MARIN)
SIMMAN_SCALE = 45.714
FORMATS = ("auto", "shipid", "simman-hsva", "simman-marin", "mapped")

_DEG = math.pi / 180.0
_HSVA_COLS = ("time", "x", "y", "psi", "u", "v", "r", "roll", "delta", "n", "thrust", "torque")
_MARIN_COLS = ("time", "x", "y", "roll", "psi", "dx/dt", "dy/dt", "roll rate", "r", "delta", "n")
_HSVA_RE = re.compile(r"Z_(\d+)_(\d+)(?:_([PS]))?$", re.I)
_MARIN_RE = re.compile(r"zz_([+-]?\d+)_m$", re.I)
_SINGLE_BYTE = {"cp1252", "windows-1252", "latin-1", "latin1", "iso-8859-1", "iso8859-1",
                "iso-8859-15", "cp1251", "cp850", "cp437"}


# ------------------------------------------------------------------------------------------------
# text reading (strict encodings) and row parsing
# ------------------------------------------------------------------------------------------------
def _fail(path, msg, line=None, col=None):
    where = str(path)
    if line is not None:
        where += f": line {line}"
    if col is not None:
        where += f", column {col}"
    raise InputError(f"{where}: {msg}")


def _line_col(raw: bytes, pos: int) -> tuple[int, int]:
    line = raw.count(b"\n", 0, pos) + 1
    start = raw.rfind(b"\n", 0, pos) + 1
    return line, pos - start + 1


def _is_utf8(raw: bytes) -> bool:
    try:
        raw.decode("utf-8")
        return True
    except UnicodeDecodeError:
        return False


def _read_text(path, encoding: str) -> list[str]:
    """Lines of a text file decoded strictly in ``encoding`` (rules in the module docstring)."""
    path = Path(path)
    raw = read_file_bytes(path)
    enc = encoding.lower().replace("_", "-")
    try:
        codecs_name = "utf-8-sig" if enc in ("utf-8", "utf8", "utf-8-sig") else encoding
        text = raw.decode(codecs_name, errors="strict")
    except LookupError:
        raise InputError(f"{path}: unknown encoding {encoding!r}") from None
    except UnicodeDecodeError as e:
        line, col = _line_col(raw, e.start)
        byte = raw[e.start]
        hint = ""
        if codecs_name.startswith("utf-8"):
            hint = (" - the file mixes encodings or is not UTF-8 (byte 0x%02X is a single-byte "
                    "cp1252/latin-1 character); re-save it as UTF-8 or declare its encoding, e.g. "
                    "\"encoding\": \"cp1252\"" % byte)
        _fail(path, f"byte 0x{byte:02X} cannot be decoded as {encoding}{hint}", line=line, col=col)
    if enc in _SINGLE_BYTE and any(b >= 0x80 for b in raw):
        utf8_seq = re.search(rb"[\xc2-\xf4][\x80-\xbf]+", raw)
        if _is_utf8(raw):
            line, col = _line_col(raw, utf8_seq.start()) if utf8_seq else (None, None)
            _fail(path, f"the file is UTF-8 encoded but was declared {encoding}; declare "
                  "encoding 'utf-8'", line=line, col=col)
        if utf8_seq is not None and _has_valid_utf8_seq(raw):
            line, col = _line_col(raw, utf8_seq.start())
            _fail(path, f"mixed encodings: UTF-8 multi-byte text here, but other bytes are not "
                  f"valid UTF-8 (declared {encoding}); re-save the file in one encoding",
                  line=line, col=col)
    return text.splitlines()


def _has_valid_utf8_seq(raw: bytes) -> bool:
    for m in re.finditer(rb"[\xc2-\xdf][\x80-\xbf]|[\xe0-\xef][\x80-\xbf]{2}|[\xf0-\xf4][\x80-\xbf]{3}", raw):
        try:
            m.group().decode("utf-8")
            return True
        except UnicodeDecodeError:
            continue
    return False


def _check_ascii(path, line_no: int, text: str):
    for j, ch in enumerate(text):
        if ord(ch) > 127:
            _fail(path, f"non-ASCII character {ch!r} (U+{ord(ch):04X}) in a numeric data row",
                  line=line_no, col=j + 1)


def _parse_whitespace_rows(path, lines, first: int, names: tuple, *, skip_empty_fields=True):
    """Parse data lines ``lines[first:]`` (whitespace separated, len(names) numbers each).

    Blank lines (or lines of tabs only) are skipped.  Returns (array (n, k), line numbers)."""
    k = len(names)
    rows, line_nos = [], []
    for i in range(first, len(lines)):
        s = lines[i]
        if not s.strip():
            continue
        ln = i + 1
        _check_ascii(path, ln, s)
        cells = s.split()
        if len(cells) != k:
            _fail(path, f"{len(cells)} values but this format has {k} columns "
                  f"({', '.join(names)})" + (" - the file looks truncated" if len(cells) < k and i == len(lines) - 1 else ""),
                  line=ln)
        rows.append(cells)
        line_nos.append(ln)
    if len(rows) < 2:
        _fail(path, f"has {len(rows)} data rows; a track needs at least 2")
    try:
        arr = np.array(rows, dtype=float)
    except ValueError:
        for r, ln in zip(rows, line_nos):
            for j, c in enumerate(r):
                try:
                    float(c)
                except ValueError:
                    _fail(path, f"{c!r} is not a number", line=ln, col=f"{j + 1} ({names[j]})")
        raise AssertionError("unreachable")
    bad = ~np.isfinite(arr)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        _fail(path, f"value {rows[i][j]!r} is not finite", line=line_nos[i], col=f"{j + 1} ({names[j]})")
    return arr, np.asarray(line_nos)


def _check_times(path, t, line_nos, colname, max_gap_s):
    """Strictly increasing time with no gap above max_gap_s (errors name both lines)."""
    dt = np.diff(t)
    dup = np.flatnonzero(dt == 0)
    if dup.size:
        i = int(dup[0])
        n_dup = int(dup.size)
        _fail(path, f"duplicate time stamp {t[i]:g} s (same as line {line_nos[i]}); "
              f"{n_dup} duplicate stamp(s) in the file", line=line_nos[i + 1], col=colname)
    back = np.flatnonzero(dt < 0)
    if back.size:
        i = int(back[0])
        _fail(path, f"time goes backwards: {t[i + 1]:g} s after {t[i]:g} s on line {line_nos[i]}",
              line=line_nos[i + 1], col=colname)
    if max_gap_s is not None:
        gaps = np.flatnonzero(dt > max_gap_s)
        if gaps.size:
            i = int(gaps[0])
            _fail(path, f"gap of {dt[i]:.6g} s in the time stamps (from t = {t[i]:.6g} s on line "
                  f"{line_nos[i]} to t = {t[i + 1]:.6g} s) exceeds the limit max_gap_s = "
                  f"{max_gap_s:.6g} s; {gaps.size} such gap(s)", line=line_nos[i + 1], col=colname)


def _uniform_or_resample(t, cols: dict, step: float, unwrap=()):
    """Data on the uniform grid t0 + k step: as given if already uniform, else interpolated."""
    if t.size >= 2 and np.all(np.abs(np.diff(t) - step) <= 1e-6 * step):
        return t0_grid(t[0], step, t.size), cols, False
    n = int(math.floor((t[-1] - t[0]) / step + 1e-9)) + 1
    tg = t0_grid(t[0], step, n)
    out = {}
    for k, v in cols.items():
        vv = np.unwrap(v) if k in unwrap else v
        out[k] = np.interp(tg, t, vv)
    return tg, out, True


def t0_grid(t0, step, n):
    return t0 + step * np.arange(n)


def parse_simman_name(path) -> dict:
    """Manoeuvre facts from a SIMMAN file name: rudder_deg, switch_deg, first ('port'|'starboard')."""
    stem = Path(path).stem
    m = _HSVA_RE.search(stem)
    if m and "marin" not in stem.lower():
        side = {"P": "port", "S": "starboard", None: "starboard"}[(m.group(3) or "").upper() or None]
        return {"rudder_deg": float(int(m.group(1))), "switch_deg": float(int(m.group(2))), "first": side}
    m = _MARIN_RE.search(stem)
    if m:
        a = int(m.group(1))
        # MARIN names give the first rudder in the source convention (positive = to port)
        return {"rudder_deg": float(abs(a)), "switch_deg": float(abs(a)),
                "first": "port" if a > 0 else "starboard"}
    return {}


def quantum_3sig(v) -> np.ndarray:
    """Resolution of values written with 3 significant digits (d.ddE+xx): 10^(exponent - 2)."""
    v = np.abs(np.asarray(v, dtype=float))
    with np.errstate(divide="ignore"):
        e = np.floor(np.log10(np.where(v > 0, v, 1.0)))
    # a value like 9.995 rounds up to 1.00E+01: the exponent is that of the written value
    return np.where(v > 0, 10.0 ** (e - 2), 0.0)


# ------------------------------------------------------------------------------------------------
# HSVA
# ------------------------------------------------------------------------------------------------
def load_hsva(path, *, max_gap_s: float | None = None, name: str | None = None) -> Track:
    """Load an HSVA SIMMAN 2008 KVLCC2 zig-zag file (model scale; see the module docstring).

    ``max_gap_s``: largest accepted interval between stamps (default 1.5 x the median step, i.e.
    no missing sample); intervals up to it are bridged by linear interpolation onto the uniform
    grid of the median step.  Raises InputError for a wrong column count, a non-number, a duplicate
    stamp, time going backwards or a longer gap (naming file, line and column)."""
    path = Path(path)
    lines = _read_text(path, "cp1252")
    if len(lines) < 6:
        _fail(path, f"has {len(lines)} lines; an HSVA file has 4 header lines and data rows")
    header = [s.strip() for s in lines[:4]]
    a, line_nos = _parse_whitespace_rows(path, lines, 4, _HSVA_COLS)
    t = a[:, 0]
    steps = np.diff(t)
    step = float(np.median(steps[steps > 0])) if np.any(steps > 0) else 0.0
    if not step > 0:
        _fail(path, "time stamps do not increase", col="1 (time)")
    step = float(np.round(step, 9))
    gap = 1.5 * step if max_gap_s is None else float(max_gap_s)
    _check_times(path, t, line_nos, "1 (time)", gap)
    # columns 5-6 are the EARTH-fixed velocities dx/dt, dy/dt (they agree with differences of
    # columns 2-3 to 0.0005 m/s RMS on all 13 files, body u, v differ by up to 0.34 m/s RMS):
    # rotated into the body frame here
    psi = a[:, 3] * _DEG
    cps, sps = np.cos(psi), np.sin(psi)
    cols = {
        C.X: a[:, 1], C.Y: a[:, 2], C.PSI: psi,
        C.U: a[:, 4] * cps + a[:, 5] * sps, C.V: -a[:, 4] * sps + a[:, 5] * cps,
        C.R: a[:, 6] * _DEG, "roll_rad": a[:, 7] * _DEG,
        C.DELTA: -a[:, 8] * _DEG,                          # source: positive to port
        C.N_PROP: a[:, 9], C.THRUST: a[:, 10], "torque_Nm": a[:, 11],
    }
    tg, cols, resampled = _uniform_or_resample(t, cols, step, unwrap=(C.PSI,))
    df = pd.DataFrame({C.T: tg, **cols})
    df = df[[C.T, C.X, C.Y, C.PSI, C.DELTA, C.N_PROP, C.U, C.V, C.R, C.THRUST, "roll_rad", "torque_Nm"]]
    info = parse_simman_name(path)
    extra = dict(info, facility="HSVA", model_scale=SIMMAN_SCALE, dt_s=step, encoding="cp1252",
                 header=" | ".join(h for h in header if h), resampled=resampled,
                 time_origin="first rudder execute")
    meta = TrackMeta(name=name or path.stem, ship="kvlcc2_simman", scale=SIMMAN_SCALE,
                     manoeuvre="zigzag", rudder_sign="port", source=str(path),
                     extra=tuple(extra.items()))
    return Track(df.reset_index(drop=True), meta)


# ------------------------------------------------------------------------------------------------
# MARIN
# ------------------------------------------------------------------------------------------------
def _time_base(path, tq, line_nos):
    """(t0, dt, check) of the uniform base under 3-significant-digit stamps (module docstring)."""
    n = tq.size
    k = np.arange(n, dtype=float)
    q = quantum_3sig(tq)
    qmin = float(q[q > 0].min()) if np.any(q > 0) else 1e-3
    q = np.where(q > 0, q, qmin)
    if np.any(np.diff(tq) < 0):
        i = int(np.flatnonzero(np.diff(tq) < 0)[0])
        _fail(path, f"time goes backwards: {tq[i + 1]:g} s after {tq[i]:g} s on line {line_nos[i]}",
              line=line_nos[i + 1], col="1 (time)")
    span_dt = (tq[-1] - tq[0]) / (n - 1)
    if not span_dt > 0:
        _fail(path, "time stamps span no time", col="1 (time)")
    w = 1.0 / q
    A = np.column_stack([np.ones(n), k])
    (t0, dt), *_ = np.linalg.lstsq(A * w[:, None], tq * w, rcond=None)
    res = (tq - (t0 + k * dt)) / q
    bad = np.flatnonzero(np.abs(res) > 1.0)
    if bad.size:
        i = int(bad[0])
        _fail(path, f"time stamp {tq[i]:g} s is {res[i]:+.2f} quanta from the constant-interval "
              f"time base (t0 = {t0:.6g} s, dt = {dt:.7g} s): rows are missing or duplicated "
              "near here", line=line_nos[i], col="1 (time)")
    # the written first stamp (usually exactly 0) if it is consistent with the fit
    if abs(t0 - tq[0]) <= 0.5 * q[0]:
        kk = k[1:]
        dt = float(np.sum(w[1:] ** 2 * kk * (tq[1:] - tq[0])) / np.sum(w[1:] ** 2 * kk * kk))
        t0 = float(tq[0])
    return float(t0), float(dt), {"dt_span_s": float(span_dt), "max_stamp_residual_quanta": float(np.abs(res).max()),
                                  "distinct_stamps": int(np.unique(tq).size)}


def _hann_local_quadratic(y, w, half):
    """Weighted local-quadratic smoother on a uniform grid: at each sample the value at the centre
    of a weighted least-squares parabola over +-half samples (Hann kernel x weights w)."""
    n = y.size
    half = int(max(2, min(half, (n - 1) // 2)))
    m = np.arange(-half, half + 1, dtype=float)
    u = m / half
    kern = 0.5 * (1.0 + np.cos(np.pi * u))                 # Hann window, zero at the ends
    def corr(a, p):                                         # sum_m kern u^p a[i+m]
        return np.convolve(a, (kern * u ** p)[::-1], mode="same")
    S = [corr(w, p) for p in range(5)]
    T = [corr(w * y, p) for p in range(3)]
    M = np.stack([np.stack([S[0], S[1], S[2]], -1), np.stack([S[1], S[2], S[3]], -1),
                  np.stack([S[2], S[3], S[4]], -1)], -2)
    b = np.stack(T, -1)
    # a tiny ridge keeps the 3x3 systems regular at the ends
    M = M + np.eye(3) * (1e-12 * S[0])[:, None, None]
    coef = np.linalg.solve(M, b[..., None])[..., 0]
    return coef[:, 0]


def _complementary(t, rate, level, q, window_s, floor):
    """level-accurate, rate-shaped reconstruction: X + S(level - X), X = integral of rate."""
    X = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])
    dt = float(np.mean(np.diff(t)))
    half = int(round(0.5 * window_s / dt))
    w = 1.0 / (q ** 2 / 12.0 + floor ** 2)
    corr = _hann_local_quadratic(level - X, w, half)
    rec = X + corr
    resid = level - rec
    return rec, resid


def load_marin(path, *, recon_window_s: float = 60.0, name: str | None = None) -> Track:
    """Load a MARIN SIMMAN 2008 KVLCC2 zig-zag file (full-scale values; module docstring).

    Reconstructs the uniform time base and the positions/heading from the 3-significant-digit
    columns.  Duplicate time stamps are expected (they are why the time base is reconstructed);
    a stamp more than one quantum off the constant-interval base (missing/extra rows), a wrong
    column count, non-ASCII data or a non-number raise InputError naming line and column."""
    path = Path(path)
    lines = _read_text(path, "latin-1")
    if len(lines) < 4:
        _fail(path, f"has {len(lines)} lines; a MARIN file has 2 header lines and data rows")
    header = [s.strip() for s in lines[:2]]
    a, line_nos = _parse_whitespace_rows(path, lines, 2, _MARIN_COLS)
    n = a.shape[0]
    if n < 20:
        _fail(path, f"has {n} data rows; too few to reconstruct the time base")
    t0, dt, tinfo = _time_base(path, a[:, 0], line_nos)
    t = t0 + dt * np.arange(n)
    window = float(recon_window_s)
    x, y, psi_deg = a[:, 1], a[:, 2], a[:, 4]
    xd, yd, r_deg = a[:, 5], a[:, 6], a[:, 8]
    xr, ex = _complementary(t, xd, x, quantum_3sig(x), window, 1e-3)
    yr, ey = _complementary(t, yd, y, quantum_3sig(y), window, 1e-3)
    pr, ep = _complementary(t, r_deg, psi_deg, quantum_3sig(psi_deg), window, 1e-3)
    # derivatives of the reconstruction: velocity columns + the slow correction
    xdot = xd + np.gradient(xr - _cumtrapz(t, xd), t)
    ydot = yd + np.gradient(yr - _cumtrapz(t, yd), t)
    rdot_deg = r_deg + np.gradient(pr - _cumtrapz(t, r_deg), t)
    psi = pr * _DEG
    c, s = np.cos(psi), np.sin(psi)
    u = xdot * c + ydot * s
    v = -xdot * s + ydot * c
    df = pd.DataFrame({
        C.T: t, C.X: xr, C.Y: yr, C.PSI: psi,
        C.DELTA: -a[:, 9] * _DEG,                         # source: positive to port
        C.N_PROP: a[:, 10] / 60.0,                        # rpm -> rps
        C.U: u, C.V: v, C.R: rdot_deg * _DEG,
        "roll_rad": a[:, 3] * _DEG, "rollrate_radps": a[:, 7] * _DEG,
    })
    # check: d(x_rec, y_rec)/dt minus the velocity columns = the rate of the slow correction
    cx, cy = xdot - xd, ydot - yd
    vel_dev = float(max(np.abs(cx).max(), np.abs(cy).max()))
    vel_bias = (float(np.mean(cx)), float(np.mean(cy)))
    info = parse_simman_name(path)
    extra = dict(info, facility="MARIN", model_scale=SIMMAN_SCALE, dt_s=dt, t0_s=t0,
                 dt_model_scale_s=dt / math.sqrt(SIMMAN_SCALE), encoding="latin-1",
                 header=" | ".join(h for h in header if h), time_base="reconstructed: t0 + k dt",
                 reconstruction=f"complementary: integral of rate columns + local-quadratic "
                 f"correction to the quantised levels over {window:g} s",
                 recon_window_s=window,
                 x_resid_rms_m=float(np.sqrt(np.mean(ex ** 2))),
                 y_resid_rms_m=float(np.sqrt(np.mean(ey ** 2))),
                 psi_resid_rms_deg=float(np.sqrt(np.mean(ep ** 2))),
                 x_quant_rms_m=float(np.sqrt(np.mean(quantum_3sig(x) ** 2 / 12))),
                 psi_quant_rms_deg=float(np.sqrt(np.mean(quantum_3sig(psi_deg) ** 2 / 12))),
                 velocity_correction_max_mps=vel_dev,
                 velocity_correction_mean_mps=vel_bias, **tinfo)
    meta = TrackMeta(name=name or path.stem, ship="kvlcc2_simman_full", scale=1.0, manoeuvre="zigzag",
                     rudder_sign="port", source=str(path), extra=tuple(extra.items()))
    return Track(df, meta)


def _cumtrapz(t, f):
    return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])


# ------------------------------------------------------------------------------------------------
# mapped CSV
# ------------------------------------------------------------------------------------------------
_UNITS = {
    "t": {"s": 1.0, "ms": 1e-3, "min": 60.0, "h": 3600.0, "iso8601": None},
    "x": {"m": 1.0, "ft": 0.3048, "km": 1000.0, "nmi": 1852.0},
    "psi": {"deg": _DEG, "rad": 1.0},
    "n": {"rps": 1.0, "hz": 1.0, "rpm": 1.0 / 60.0},
    "u": {"m/s": 1.0, "mps": 1.0, "kn": 1852.0 / 3600.0, "knots": 1852.0 / 3600.0, "km/h": 1.0 / 3.6},
    "r": {"deg/s": _DEG, "degps": _DEG, "rad/s": 1.0, "radps": 1.0, "deg/min": _DEG / 60.0},
    "thrust": {"n": 1.0, "kn": 1000.0},
    "lat": {"deg": 1.0, "rad": 1.0 / _DEG},
}
_UNIT_KIND = {"t": "t", "x": "x", "y": "x", "psi": "psi", "delta": "psi", "n": "n", "u": "u",
              "v": "u", "r": "r", "thrust": "thrust", "lat": "lat", "lon": "lat"}
_QUANTITIES = ("t", "x", "y", "psi", "delta", "n", "u", "v", "r", "thrust", "lat", "lon")
_MAPPING_OPTIONS = ("rudder_sign", "unwrap_heading", "delimiter", "header_lines", "has_header",
                    "encoding", "comment", "decimal", "step_s", "max_gap_s", "name", "ship",
                    "scale", "manoeuvre")


@dataclass(frozen=True)
class ColumnSpec:
    """One source column: its header name (or 1-based index as a string/int when the file has no
    header) and its unit (see ``ColumnMapping``)."""
    column: str
    unit: str

    def __post_init__(self):
        object.__setattr__(self, "column", str(self.column))
        object.__setattr__(self, "unit", str(self.unit))


@dataclass(frozen=True)
class ColumnMapping:
    """How to read a delimited text log (``load_mapped``); loadable from JSON (``from_json``).

    Quantities and accepted units (case-insensitive):
      t: s, ms, min, h, iso8601 (date-time strings; time counts from the first row) - required
      x, y: m, ft, km, nmi   |  or lat, lon: deg, rad (converted to local x north / y east)
      psi (heading, clockwise from north), delta (rudder): deg, rad - required
      n: rps, hz, rpm - required;  u, v: m/s, kn, km/h;  r: deg/s, rad/s, deg/min;  thrust: N, kN
    Options: rudder_sign 'starboard' (positive turns to starboard) | 'port' (negated on load);
    unwrap_heading (remove 360 deg jumps before resampling; False: the column is already
    continuous); delimiter ',', ';', '\\t' or 'whitespace'; header_lines = lines to skip before
    the column-name line; has_header (False: columns are 1-based indices); encoding (strict,
    module docstring); comment prefix of lines to skip ('' = none); decimal '.' or ',';
    step_s = uniform output step (default: median interval); max_gap_s = longest interval
    bridged by interpolation (default 2.5 x the step: one missing sample is bridged, two are not);
    name/ship/scale/manoeuvre = track metadata.
    """
    t: ColumnSpec
    psi: ColumnSpec
    delta: ColumnSpec
    n: ColumnSpec
    x: ColumnSpec | None = None
    y: ColumnSpec | None = None
    u: ColumnSpec | None = None
    v: ColumnSpec | None = None
    r: ColumnSpec | None = None
    thrust: ColumnSpec | None = None
    lat: ColumnSpec | None = None
    lon: ColumnSpec | None = None
    rudder_sign: str = "starboard"
    unwrap_heading: bool = True
    delimiter: str = ","
    header_lines: int = 0
    has_header: bool = True
    encoding: str = "utf-8"
    comment: str = ""
    decimal: str = "."
    step_s: float | None = None
    max_gap_s: float | None = None
    name: str = ""
    ship: str = ""
    scale: float = 1.0
    manoeuvre: str = ""

    def __post_init__(self):
        where = "column mapping"
        for q in _QUANTITIES:
            spec = getattr(self, q)
            if spec is None:
                continue
            if isinstance(spec, dict):
                try:
                    spec = ColumnSpec(**spec)
                except TypeError:
                    raise InputError(f"{where}: quantity '{q}' must be {{\"column\": ..., \"unit\": ...}}, "
                                     f"got {spec!r}") from None
                object.__setattr__(self, q, spec)
            elif isinstance(spec, (list, tuple)) and len(spec) == 2:
                spec = ColumnSpec(*spec)
                object.__setattr__(self, q, spec)
            if not isinstance(spec, ColumnSpec):
                raise InputError(f"{where}: quantity '{q}' must be a ColumnSpec, got {spec!r}")
            units = _UNITS[_UNIT_KIND[q]]
            if spec.unit.lower() not in units:
                raise InputError(f"{where}: unit {spec.unit!r} of '{q}' (column {spec.column!r}) is not "
                                 f"accepted; use one of {', '.join(units)}")
        has_xy = self.x is not None or self.y is not None
        has_ll = self.lat is not None or self.lon is not None
        if has_xy and has_ll:
            raise InputError(f"{where}: give positions either as x/y or as lat/lon, not both")
        if has_xy and (self.x is None or self.y is None):
            raise InputError(f"{where}: both x and y are needed")
        if has_ll and (self.lat is None or self.lon is None):
            raise InputError(f"{where}: both lat and lon are needed")
        if not (has_xy or has_ll):
            raise InputError(f"{where}: positions missing: map x and y, or lat and lon")
        if self.rudder_sign not in ("starboard", "port"):
            raise InputError(f"{where}: rudder_sign must be 'starboard' or 'port', got {self.rudder_sign!r}")
        if self.delimiter not in (",", ";", "\t", "whitespace", "|"):
            raise InputError(f"{where}: delimiter must be ',', ';', '\\t', '|' or 'whitespace', got {self.delimiter!r}")
        if self.decimal not in (".", ","):
            raise InputError(f"{where}: decimal must be '.' or ',', got {self.decimal!r}")
        if self.decimal == "," and self.delimiter == ",":
            raise InputError(f"{where}: decimal ',' needs another delimiter (';', tab or whitespace)")
        if isinstance(self.header_lines, bool) or not isinstance(self.header_lines, int) or self.header_lines < 0:
            raise InputError(f"{where}: header_lines must be an integer >= 0, got {self.header_lines!r}")
        for key in ("step_s", "max_gap_s"):
            val = getattr(self, key)
            if val is not None and not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise InputError(f"{where}: {key} must be a number > 0 s, got {val!r}")
        if not (isinstance(self.scale, (int, float)) and math.isfinite(self.scale) and self.scale > 0):
            raise InputError(f"{where}: scale must be > 0, got {self.scale!r}")

    # --- (de)serialisation
    @classmethod
    def from_dict(cls, doc: dict, where: str = "column mapping") -> "ColumnMapping":
        if not isinstance(doc, dict):
            raise InputError(f"{where}: must be a JSON object")
        cols = doc.get("columns", {})
        if not isinstance(cols, dict):
            raise InputError(f"{where}: 'columns' must be an object {{quantity: {{column, unit}}}}")
        unknown = [k for k in cols if k not in _QUANTITIES]
        if unknown:
            raise InputError(f"{where}: unknown quantity '{unknown[0]}' in 'columns'; accepted: "
                             + ", ".join(_QUANTITIES))
        unknown = [k for k in doc if k not in _MAPPING_OPTIONS and k != "columns"]
        if unknown:
            raise InputError(f"{where}: unknown field '{unknown[0]}'; accepted: columns, "
                             + ", ".join(_MAPPING_OPTIONS))
        for q in ("t", "psi", "delta", "n"):
            if q not in cols:
                raise InputError(f"{where}: 'columns' lacks the required quantity '{q}'")
        kw = {}
        for q, spec in cols.items():
            if not isinstance(spec, dict) or set(spec) != {"column", "unit"}:
                raise InputError(f"{where}: columns.{q} must be {{\"column\": ..., \"unit\": ...}}")
            kw[q] = ColumnSpec(**spec)
        kw.update({k: doc[k] for k in _MAPPING_OPTIONS if k in doc})
        try:
            return cls(**kw)
        except InputError as e:
            raise InputError(f"{where}: {str(e).replace('column mapping: ', '')}") from None

    @classmethod
    def from_json(cls, path) -> "ColumnMapping":
        path = Path(path)
        try:
            doc = json.loads(path.read_text(encoding="utf-8-sig"))
        except OSError as e:
            raise InputError(f"{path}: cannot read mapping file: {e.strerror or e}") from None
        except UnicodeDecodeError:
            raise InputError(f"{path}: mapping file is not UTF-8 text") from None
        except json.JSONDecodeError as e:
            raise InputError(f"{path}: line {e.lineno}: invalid JSON: {e.msg}") from None
        return cls.from_dict(doc, where=str(path))

    def to_dict(self) -> dict:
        out = {"columns": {q: asdict(getattr(self, q)) for q in _QUANTITIES if getattr(self, q) is not None}}
        for k in _MAPPING_OPTIONS:
            out[k] = getattr(self, k)
        return out


# WGS84
_WGS84_A = 6378137.0
_WGS84_F = 1.0 / 298.257223563
_WGS84_E2 = _WGS84_F * (2.0 - _WGS84_F)


def latlon_to_local(lat_deg, lon_deg, lat0_deg=None, lon0_deg=None):
    """WGS84 latitude/longitude (deg) -> local tangent-plane (x north, y east) metres about the first
    fix (or lat0/lon0), and the meridian convergence gamma (rad) at each point.

    Exact geodetic -> ECEF -> ENU rotation about the origin (height 0); the 'up' component is
    dropped.  The plane distance differs from the distance along the ellipsoid by about
    d^3 / (6 R^2): < 1 mm within 5 km, ~ 3 cm at 20 km.  Local north at a point is rotated from the
    plane's north by gamma ~ (lon - lon0) sin(lat0) (0.05 deg at 5 km east, latitude 50 deg); a
    heading measured against local north is converted to the plane by psi_plane = psi - gamma."""
    lat = np.radians(np.asarray(lat_deg, float))
    lon = np.radians(np.asarray(lon_deg, float))
    lat0 = lat[0] if lat0_deg is None else math.radians(lat0_deg)
    lon0 = lon[0] if lon0_deg is None else math.radians(lon0_deg)

    def ecef(phi, lam):
        N = _WGS84_A / np.sqrt(1.0 - _WGS84_E2 * np.sin(phi) ** 2)
        return (N * np.cos(phi) * np.cos(lam), N * np.cos(phi) * np.sin(lam),
                N * (1.0 - _WGS84_E2) * np.sin(phi))
    X, Y, Z = ecef(lat, lon)
    X0, Y0, Z0 = ecef(np.asarray(lat0), np.asarray(lon0))
    dX, dY, dZ = X - X0, Y - Y0, Z - Z0
    sl, cl = math.sin(lat0), math.cos(lat0)
    so, co = math.sin(lon0), math.cos(lon0)
    east = -so * dX + co * dY
    north = -sl * co * dX - sl * so * dY + cl * dZ
    # convergence: plane azimuth of the local north unit vector (ECEF) projected on the plane
    nX, nY, nZ = -np.sin(lat) * np.cos(lon), -np.sin(lat) * np.sin(lon), np.cos(lat)
    ne = -so * nX + co * nY
    nn = -sl * co * nX - sl * so * nY + cl * nZ
    gamma = np.arctan2(-ne, nn)       # > 0: local north is rotated anticlockwise (to the west)
    return north, east, gamma


def _split_line(s: str, delimiter: str):
    if delimiter == "whitespace":
        return s.split()
    return next(csv.reader([s], delimiter=delimiter, skipinitialspace=True))


def _read_mapped_rows(path, mapping: ColumnMapping):
    lines = _read_text(path, mapping.encoding)
    i = mapping.header_lines
    comment = mapping.comment

    def skip(s):
        return not s.strip() or (comment and s.lstrip().startswith(comment))
    while i < len(lines) and skip(lines[i]):
        i += 1
    if mapping.has_header:
        if i >= len(lines):
            _fail(path, "no header line with the column names")
        header = [c.strip() for c in _split_line(lines[i], mapping.delimiter)]
        header_line = i + 1
        i += 1
    else:
        header, header_line = None, None
    rows, line_nos = [], []
    ncols = len(header) if header else None
    for j in range(i, len(lines)):
        s = lines[j]
        if skip(s):
            continue
        cells = _split_line(s, mapping.delimiter)
        if ncols is None:
            ncols = len(cells)
        if len(cells) != ncols:
            what = "the header has" if header else "the first data row has"
            _fail(path, f"{len(cells)} fields but {what} {ncols} columns", line=j + 1)
        rows.append(cells)
        line_nos.append(j + 1)
    if len(rows) < 2:
        _fail(path, f"has {len(rows)} data rows; a track needs at least 2")
    return header, header_line, rows, np.asarray(line_nos), ncols


def _column_index(path, mapping, header, header_line, q, spec, ncols):
    if header is not None:
        if spec.column in header:
            return header.index(spec.column)
        _fail(path, f"mapped column {spec.column!r} (quantity '{q}') is not in the header "
              f"({', '.join(header)})", line=header_line)
    try:
        j = int(spec.column)
    except ValueError:
        raise InputError(f"{path}: the file has no header (has_header = false): column of '{q}' must "
                         f"be a 1-based index, got {spec.column!r}") from None
    if not 1 <= j <= ncols:
        _fail(path, f"column index {j} of '{q}' is outside 1..{ncols}")
    return j - 1


def _numbers(path, rows, line_nos, j, name, decimal):
    cells = [r[j].strip() for r in rows]
    if decimal == ",":
        cells = [c.replace(",", ".") for c in cells]
    try:
        out = np.array(cells, dtype=float)
    except ValueError:
        for c, ln in zip(cells, line_nos):
            try:
                float(c)
            except ValueError:
                what = "empty value" if not c else f"{c!r} is not a number"
                _fail(path, what, line=ln, col=f"'{name}'")
        raise AssertionError("unreachable")
    bad = np.flatnonzero(~np.isfinite(out))
    if bad.size:
        _fail(path, f"value {cells[bad[0]]!r} is not finite", line=line_nos[bad[0]], col=f"'{name}'")
    return out


def _times(path, rows, line_nos, j, name, unit):
    if unit.lower() != "iso8601":
        return _numbers(path, rows, line_nos, j, name, ".") * _UNITS["t"][unit.lower()]
    cells = [r[j].strip() for r in rows]
    try:
        ts = pd.to_datetime(pd.Series(cells), utc=True, format="ISO8601")
    except (ValueError, TypeError):
        for c, ln in zip(cells, line_nos):
            try:
                pd.to_datetime(c, utc=True, format="ISO8601")
            except (ValueError, TypeError):
                _fail(path, f"{c!r} is not an ISO 8601 date-time", line=ln, col=f"'{name}'")
        raise
    return (ts - ts.iloc[0]).dt.total_seconds().to_numpy(dtype=float)


def _mapped_raw(path, mapping: ColumnMapping):
    """Parsed, converted (SI) samples of a mapped file before gap handling and resampling."""
    path = Path(path)
    header, header_line, rows, line_nos, ncols = _read_mapped_rows(path, mapping)
    for r, ln in zip(rows, line_nos):
        _check_ascii(path, int(ln), "".join(r))
    idx = {}
    for q in _QUANTITIES:
        spec = getattr(mapping, q)
        if spec is not None:
            idx[q] = (_column_index(path, mapping, header, header_line, q, spec, ncols), spec)
    jt, st = idx["t"]
    t = _times(path, rows, line_nos, jt, st.column, st.unit)
    vals = {}
    for q, (j, spec) in idx.items():
        if q == "t":
            continue
        vals[q] = _numbers(path, rows, line_nos, j, spec.column, mapping.decimal) * \
            _UNITS[_UNIT_KIND[q]][spec.unit.lower()]
    out = {}
    gamma = 0.0
    if "lat" in vals:
        lat, lon = vals["lat"], vals["lon"]
        bad = np.flatnonzero((np.abs(lat) > 90) | (np.abs(lon) > 360))
        if bad.size:
            _fail(path, f"latitude/longitude ({lat[bad[0]]:g}, {lon[bad[0]]:g}) out of range",
                  line=line_nos[bad[0]], col=f"'{mapping.lat.column}'")
        out[C.X], out[C.Y], gamma = latlon_to_local(lat, lon)
    else:
        out[C.X], out[C.Y] = vals["x"], vals["y"]
    psi = vals["psi"] - gamma
    out[C.PSI] = np.unwrap(psi) if mapping.unwrap_heading else psi
    out[C.DELTA] = -vals["delta"] if mapping.rudder_sign == "port" else vals["delta"]
    out[C.N_PROP] = vals["n"]
    for q, col in (("u", C.U), ("v", C.V), ("r", C.R), ("thrust", C.THRUST)):
        if q in vals:
            out[col] = vals[q]
    return path, t, out, line_nos, st.column


def _segment_track(path, mapping, t, cols, step, part=None, line_range=None):
    tg, res, resampled = _uniform_or_resample(t, cols, step, unwrap=(C.PSI,) if mapping.unwrap_heading else ())
    df = pd.DataFrame({C.T: tg, **res})
    order = [c for c in (C.T, C.X, C.Y, C.PSI, C.DELTA, C.N_PROP, C.U, C.V, C.R, C.THRUST) if c in df]
    name = mapping.name or path.stem
    extra = {"format": "mapped", "dt_s": step, "resampled": resampled, "encoding": mapping.encoding,
             "positions": "lat/lon -> local ENU about the first fix" if mapping.lat is not None else "x/y"}
    if part is not None:
        name = f"{name}_part{part}"
        extra["lines"] = line_range
    meta = TrackMeta(name=name, ship=mapping.ship, scale=float(mapping.scale), manoeuvre=mapping.manoeuvre,
                     rudder_sign=mapping.rudder_sign, source=str(path), extra=tuple(extra.items()))
    return Track(df[order], meta)


def _step_and_gap(t, mapping):
    dt = np.diff(t)
    pos = dt[dt > 0]
    step = float(mapping.step_s) if mapping.step_s is not None else float(np.median(pos)) if pos.size else 0.0
    gap = float(mapping.max_gap_s) if mapping.max_gap_s is not None else 2.5 * step
    return step, gap


def load_mapped(path, mapping: ColumnMapping) -> Track:
    """Read a delimited text log with a ColumnMapping into a uniform-step Track.

    Time must increase strictly: a duplicate stamp or time going backwards is an error naming both
    lines.  Irregular sampling is linearly interpolated onto ``t0 + k step`` (``step_s``, default
    the median interval; the heading unwrapped first); an interval longer than ``max_gap_s`` raises
    InputError naming its lines and times (use :func:`load_mapped_segments` to split there instead).
    Lat/lon are converted to local metres (:func:`latlon_to_local`) before resampling."""
    if isinstance(mapping, (str, Path)):
        mapping = ColumnMapping.from_json(mapping)
    path, t, cols, line_nos, tname = _mapped_raw(path, mapping)
    step, gap = _step_and_gap(t, mapping)
    if not step > 0:
        _fail(path, "time stamps do not increase", col=f"'{tname}'")
    _check_times(path, t, line_nos, f"'{tname}'", gap)
    return _segment_track(path, mapping, t, cols, step)


def load_mapped_segments(path, mapping: ColumnMapping, min_samples: int = 6) -> list[Track]:
    """Like :func:`load_mapped` but splits the log at intervals longer than ``max_gap_s`` instead of
    failing: one Track per segment (``<name>_part<k>``, lines recorded in meta.extra), segments with
    fewer than ``min_samples`` samples dropped.  Duplicate or backward stamps are still errors."""
    if isinstance(mapping, (str, Path)):
        mapping = ColumnMapping.from_json(mapping)
    path, t, cols, line_nos, tname = _mapped_raw(path, mapping)
    step, gap = _step_and_gap(t, mapping)
    _check_times(path, t, line_nos, f"'{tname}'", None)
    cuts = np.flatnonzero(np.diff(t) > gap) + 1
    bounds = np.r_[0, cuts, t.size]
    out = []
    for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:]), start=1):
        if b - a < min_samples:
            continue
        seg = {c: v[a:b] for c, v in cols.items()}
        out.append(_segment_track(path, mapping, t[a:b], seg, step, part=k,
                                  line_range=(int(line_nos[a]), int(line_nos[b - 1]))))
    if not out:
        _fail(path, f"no segment of at least {min_samples} samples between gaps longer than {gap:g} s")
    return out


# ------------------------------------------------------------------------------------------------
# dispatcher
# ------------------------------------------------------------------------------------------------
def detect_format(path) -> str:
    """'simman-hsva', 'simman-marin' or 'shipid' from the file name and first line; InputError if
    the evidence is missing or contradictory."""
    path = Path(path)
    if not path.exists():
        _fail(path, "file not found")
    try:
        with open(path, "rb") as f:
            head = f.read(256).split(b"\n", 1)[0].decode("latin-1").strip().upper()
    except OSError as e:
        _fail(path, f"cannot read file: {e.strerror or e}")
    stem = path.stem.upper()
    by_name = ("simman-hsva" if stem.startswith("HSVA") and _HSVA_RE.search(path.stem) else
               "simman-marin" if stem.startswith("MARIN") and _MARIN_RE.search(path.stem) else None)
    by_head = ("simman-hsva" if head.startswith("HSVA") else
               "simman-marin" if head.startswith("MARIN") else None)
    if by_name and by_head and by_name != by_head:
        _fail(path, f"ambiguous format: the file name says {by_name} but the first line says "
              f"{by_head}; pass the format explicitly")
    if by_name or by_head:
        return by_name or by_head
    if path.suffix.lower() == ".csv":
        return "shipid"
    _fail(path, "cannot tell the file format (not a shipid .csv, no HSVA/MARIN header); pass "
          f"format= one of {', '.join(FORMATS[1:])} (with a column mapping for 'mapped')")


def load_track(path, format: str = "auto", mapping=None, **kw) -> Track:
    """Load any supported track file.

    format: 'auto' (a mapping given -> 'mapped'; HSVA/MARIN recognised by file name or first line;
    '.csv' -> our own format), 'shipid' (engine.track.read_track), 'simman-hsva', 'simman-marin',
    'mapped' (needs ``mapping``: a ColumnMapping or the path of its JSON file).  Extra keyword
    arguments go to the specific loader (e.g. max_gap_s for HSVA, recon_window_s for MARIN)."""
    fmt = (format or "auto").lower()
    if fmt not in FORMATS:
        raise InputError(f"unknown track format {format!r}; use one of {', '.join(FORMATS)}")
    if fmt == "auto":
        fmt = "mapped" if mapping is not None else detect_format(path)
    if fmt == "mapped":
        if mapping is None:
            raise InputError(f"{path}: format 'mapped' needs a column mapping (JSON file)")
        if isinstance(mapping, (str, Path)):
            mapping = ColumnMapping.from_json(mapping)
        return load_mapped(path, mapping)
    if fmt == "simman-hsva":
        return load_hsva(path, **kw)
    if fmt == "simman-marin":
        return load_marin(path, **kw)
    return read_track(path, **kw)


# ------------------------------------------------------------------------------------------------
# scale conversion
# ------------------------------------------------------------------------------------------------
_LENGTH = (C.X, C.Y)
_SPEED = (C.U, C.V)
_RATE = (C.R, "rollrate_radps", C.N_PROP)
_ACCEL = (C.UDOT, C.VDOT)
_RATE2 = (C.RDOT,)


def froude_scale_track(track: Track, scale: float, ship: str | None = None) -> Track:
    """The track at another model scale by Froude similarity (1 = full scale).

    With k = scale_old / scale_new (> 1 scales up): lengths x k, times and speeds x sqrt(k), rates
    and rps / sqrt(k), linear accelerations unchanged, angular accelerations / k, forces x k^3 and
    moments x k^4 (same water density: correct for rho separately).  Angles are unchanged, so
    overshoot angles compare directly across scales."""
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise InputError(f"scale must be > 0, got {scale!r}")
    k = track.meta.scale / float(scale)
    sk = math.sqrt(k)
    df = track.data.copy()
    for c in df.columns:
        if c == C.T or c in _SPEED:
            df[c] = df[c] * sk
        elif c in _LENGTH:
            df[c] = df[c] * k
        elif c in _RATE:
            df[c] = df[c] / sk
        elif c in _RATE2:
            df[c] = df[c] / k
        elif c.endswith("_Nm"):
            df[c] = df[c] * k ** 4
        elif c.endswith("_N"):
            df[c] = df[c] * k ** 3
    extra = dict(track.meta.extra)
    for key in ("dt_s", "t0_s"):
        if key in extra:
            extra[key] = extra[key] * sk
    extra["froude_scaled_from"] = track.meta.scale
    meta = replace(track.meta, scale=float(scale), ship=ship if ship is not None else track.meta.ship,
                   extra=tuple(extra.items()))
    return Track(df, meta)
