"""Input limits: what any file shipid reads may hold, checked before (or while) it is read.

Two tables, stated once here and in docs/measured_data.md#input-limits (``limits_markdown``
generates that section; tests/test_input_limits.py keeps them equal):

``FILE_LIMITS``
    size, shape and syntax: bytes per kind of file, data rows, columns, line length, JSON nesting
    depth, characters per number, samples of any uniform grid built from a time span, and the
    longest gap between two time stamps of a shipid CSV.
``MAGNITUDES``
    the largest magnitude a value may have, per SI unit of the engine column (after conversion from
    the file's unit).  A non-zero value smaller than
    ``TINY`` is rejected as well (an underflow or a subnormal number, never a measurement).

Numbers in data rows are ASCII decimal literals only (``NUMBER_RE``: an optional sign, digits with
an optional decimal point, an optional exponent; blanks or tabs around it): Python's ``float``
would also take '1_000', Arabic-Indic digits, non-breaking spaces, 'nan' and 'infinity'.

Every violation is an InputError naming the file and, where they apply, line, data row and column.
"""
from __future__ import annotations

import math
import os
import re
import stat
from pathlib import Path

import numpy as np

from .location import fail as _fail

_MiB = 1024 * 1024

#: size, shape and syntax limits: key -> (value, what it limits, why this value)
FILE_LIMITS = {
    "track_bytes": (200 * _MiB, "bytes of a track file (shipid CSV, SIMMAN .dat, mapped log)",
                    "a 24 h log at 10 Hz with 10 columns is ~110 MB; reading takes ~4x the file "
                    "size in memory (shipid CSV), ~10x (mapped, SIMMAN): at most ~2 GB"),
    "json_bytes": (1 * _MiB, "bytes of a sidecar .meta.json, manifest.json or column mapping",
                   "the largest written by shipid is ~2 kB; 1 MB leaves room for a long 'extra'"),
    "coefficient_bytes": (4 * _MiB, "bytes of a coefficient file (.json)",
                          "lar35 is 22 kB; the correlation matrices grow with the square of the "
                          "set: 128 terms in one equation need ~0.6 MB"),
    "toml_bytes": (1 * _MiB, "bytes of a ship file (.toml)", "a ship file is ~3 kB"),
    "text_bytes": (1 * _MiB, "bytes of a coefficient-name list", "128 names are < 2 kB"),
    "rows": (2_000_000, "data rows of one track",
             "a day at 20 Hz is 1.7 million rows; equals the grid limit below"),
    "columns": (64, "columns of a track file", "a shipid CSV has 6 required and up to ~20 written columns"),
    "line_chars": (65536, "characters of one line", "64 columns of 64-character numbers fit 4.2 kB"),
    "json_depth": (32, "nesting depth of a JSON document", "shipid writes at most 5 levels"),
    "number_chars": (64, "characters of one number (CSV cell, JSON or TOML number)",
                     "a double needs at most 24 (repr); longer ones are padding or garbage, and "
                     "Python refuses integers over 4300 digits with an error of its own"),
    "grid_samples": (2_000_000, "samples of a uniform grid built from a track's time span "
                     "(resampling, differentiation at step h)",
                     "160 MB per grid column; a 6-hour trial at 0.01 s is 2.16 million"),
    "min_interval_us": (100, "shortest sampling interval (median) of a track, and resampling step, in microseconds",
                        "10 kHz; a ship's sensors log at < 1 kHz, and the default differentiation step is "
                        "chosen among multiples of the interval"),
    "gap_steps": (10, "longest interval between two time stamps of a shipid CSV, in median "
                  "intervals (lower median)",
                  "a dropout of 9 samples in a row; longer gaps are outages or joined recordings, "
                  "which interpolation would bridge with a straight line; bounds the time span to "
                  "10 x rows sampling intervals"),
    "terms": (128, "coefficients in one term set", "the presets have at most 35"),
    "term_factors": (8, "factors of one coefficient name (Xuuu has 3)",
                     "|u|^8 at 1000 m/s is 1e24: regressors and their squares stay finite"),
    "term_chars": (32, "characters of one coefficient name", "8 factors of up to 3 characters and the equation letter"),
    "name_chars": (256, "characters of a track, ship or manoeuvre name in a sidecar or mapping",
                   "names appear in messages, tables and file names"),
}

#: largest magnitude per SI unit of an engine column (value, unit shown, why)
MAGNITUDES = {
    "s": (1e10, "1e10 s", "317 years; Unix time stamps (1.7e9 s) fit"),
    "m": (1e8, "1e8 m", "2.5 x the Earth's circumference; a local frame of lat/lon is < 2e7 m"),
    "rad": (1e6 * math.pi / 180.0, "1e6 deg", "a heading unwrapped over 2778 full turns (days of turning)"),
    "radps": (1e3 * math.pi / 180.0, "1e3 deg/s", "a ship's yaw rate is < 10 deg/s (a model's < 30)"),
    "radps2": (1e4 * math.pi / 180.0, "1e4 deg/s^2", "covers differentiated noise at model scale"),
    "mps": (1e3, "1e3 m/s", "3 x the speed of sound in air"),
    "mps2": (1e3, "1e3 m/s^2", "100 g"),
    "rps": (1e4, "1e4 rps", "600,000 rpm; the sign is checked where it matters (negative rps: the fit)"),
    "N": (1e15, "1e15 N", "1e6 x the thrust of the largest ship"),
    "Nm": (1e18, "1e18 N m", "1e15 N at a lever of 1000 m"),
}

_LABELS = {"s": "a time", "m": "a length", "rad": "an angle",
           "radps": "an angular rate", "radps2": "an angular acceleration", "mps": "a speed",
           "mps2": "an acceleration", "rps": "a propeller rate", "N": "a force", "Nm": "a moment"}

#: model scale lambda accepted in sidecars and mappings (1 = full scale; SIMMAN models 45.7)
SCALE_RANGE = (1e-3, 1e4)

#: non-zero magnitudes below this (in the file's unit) are rejected: underflows, subnormals
TINY = 1e-100

_FLOAT = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
#: an ASCII decimal literal (blanks or tabs around it allowed)
NUMBER_RE = re.compile(r"[ \t]*" + _FLOAT + r"[ \t]*")
_FOREIGN_CHAR = re.compile(r"[^0-9.eE+\- \t\n]")


def limit(key: str):
    """The value of ``FILE_LIMITS[key]``."""
    return FILE_LIMITS[key][0]


def show(cell: str, n: int = 24) -> str:
    """A cell for a message: repr, shortened to ``n`` characters."""
    cell = str(cell)
    return repr(cell) if len(cell) <= n else repr(cell[:n]) + f"... ({len(cell)} characters)"


def shorten(text: str, n: int = 40) -> str:
    """``text`` cut to ``n`` characters with '...' (names in messages)."""
    text = str(text)
    return text if len(text) <= n else text[:n] + "..."


def fmt_bytes(n: int) -> str:
    return f"{n / _MiB:g} MB" if n >= _MiB else f"{n} bytes"


# --- files --------------------------------------------------------------------------------------

def check_regular_file(path, kind_bytes: str = "track_bytes") -> int:
    """os.stat the path (following symlinks): InputError unless it is a regular file within the
    size limit ``FILE_LIMITS[kind_bytes]``; returns that limit.  A FIFO, socket, device or folder
    is refused before it is opened (opening a FIFO would block; /dev/zero never ends)."""
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        _fail(path, "file not found")
    except OSError as e:
        _fail(path, f"cannot read file: {e.strerror or e}")
    mode = st.st_mode
    if stat.S_ISDIR(mode):
        _fail(path, "is a directory, not a file")
    if not stat.S_ISREG(mode):
        kind = ("a named pipe (FIFO)" if stat.S_ISFIFO(mode) else "a character device" if stat.S_ISCHR(mode)
                else "a block device" if stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode)
                else "not a regular file")
        _fail(path, f"is {kind}; shipid reads regular files only")
    lim = limit(kind_bytes)
    if st.st_size > lim:
        _fail(path, f"file is {fmt_bytes(st.st_size)}, more than the limit of {fmt_bytes(lim)} for "
              f"{FILE_LIMITS[kind_bytes][1]}")
    return lim


def read_limited(path, kind_bytes: str = "track_bytes") -> bytes:
    """The bytes of a regular file, at most the size limit (read limit + 1 bytes to tell)."""
    path = Path(path)
    lim = check_regular_file(path, kind_bytes)
    try:
        with open(path, "rb") as f:
            raw = f.read(lim + 1)
    except OSError as e:
        _fail(path, f"cannot read file: {e.strerror or e}")
    if len(raw) > lim:
        _fail(path, f"file is more than the limit of {fmt_bytes(lim)} for {FILE_LIMITS[kind_bytes][1]}")
    return raw


def read_head(path, n: int = 4096) -> bytes:
    """The first ``n`` bytes of a regular file (format detection); refuses what is not one."""
    check_regular_file(path, "track_bytes")
    try:
        with open(path, "rb") as f:
            return f.read(n)
    except OSError as e:
        _fail(path, f"cannot read file: {e.strerror or e}")


def check_line_lengths(path, lines, first_line: int = 1) -> None:
    """No line longer than the limit (line numbers counted from ``first_line``)."""
    lim = limit("line_chars")
    for i, s in enumerate(lines):
        if len(s) > lim:
            _fail(path, f"line of {len(s)} characters, more than the limit of {lim}", line=first_line + i)


def check_line_chars(path, text: str) -> None:
    """No line of ``text`` longer than the limit (line ends CR LF, CR or LF)."""
    lim = limit("line_chars")
    if len(text) <= lim:
        return
    for m in _LINE_RUN.finditer(text):
        if m.end() - m.start() > lim:
            start = m.start()
            line = text.count("\n", 0, start) + text.count("\r", 0, start) - text.count("\r\n", 0, start) + 1
            _fail(path, f"line of {m.end() - start} characters, more than the limit of {lim}", line=line)


_LINE_RUN = re.compile(r"[^\r\n]+")


def check_rows(path, n: int) -> None:
    lim = limit("rows")
    if n > lim:
        _fail(path, f"more than {lim:,} data rows (the limit for one track)")


def check_columns(path, n: int, line=None) -> None:
    lim = limit("columns")
    if n > lim:
        _fail(path, f"{n} columns, more than the limit of {lim}", line=line)


# --- numbers ------------------------------------------------------------------------------------

def _row(i, offset):
    return None if offset is None else i + 1 + offset


def parse_numbers(path, cells, lines, col, *, row_offset: int | None = 0) -> np.ndarray:
    """Strictly parsed numbers of one column: ASCII decimal literals of at most ``number_chars``
    characters, finite, and either 0 or at least ``TINY`` in magnitude.  ``lines``: the line of
    each cell; ``col``: the column as shown in messages.  Data rows are numbered from 1 (+ offset;
    None: messages name no data row).
    Messages for NaN / inf name them as such."""
    nmax = limit("number_chars")
    joined = "\n".join(cells)
    # fast path: only the characters of decimal literals and no cell too long; then numpy's parser,
    # which is Python's float(), accepts exactly NUMBER_RE (float() alone would also take '_',
    # 'nan', 'inf' and any Unicode digit or space)
    out = None
    if not _FOREIGN_CHAR.search(joined) and max(map(len, cells), default=0) <= nmax:
        try:
            out = np.array(cells, dtype=np.float64) if len(cells) else np.zeros(0)
        except ValueError:
            out = None
    del joined
    if out is None:
        for i, s in enumerate(cells):
            if len(s) > nmax:
                _fail(path, f"a number of {len(s)} characters ({s[:24]!r}...), more than the limit of {nmax}",
                      line=lines[i], row=_row(i, row_offset), col=col)
            if NUMBER_RE.fullmatch(s):
                continue
            t = s.strip().lower()
            if not t:
                what = "empty value"
            elif t.lstrip("+-") in ("nan", "inf", "infinity"):
                what = (f"value {show(s.strip())} is " + ("NaN (a missing value)" if "nan" in t else "infinite")
                        + "; every value must be a finite number")
            elif "_" in t:
                what = f"{show(s)} is not a plain decimal number (no '_' digit separators)"
            else:
                what = f"{show(s)} is not a number (ASCII decimal digits, '.', optional exponent)"
            _fail(path, what, line=lines[i], row=_row(i, row_offset), col=col)
        out = np.array(cells, dtype=np.float64) if len(cells) else np.zeros(0)
    bad = ~np.isfinite(out)
    if bad.any():
        i = int(np.argmax(bad))
        _fail(path, f"value {show(cells[i].strip())} is out of the range of a double (infinite); "
              "every value must be a finite number", line=lines[i], row=_row(i, row_offset), col=col)
    a = np.abs(out)
    tiny = (a > 0) & (a < TINY)
    if tiny.any():
        i = int(np.argmax(tiny))
        _fail(path, f"value {show(cells[i].strip())} is non-zero but below {TINY:g} in magnitude: an "
              "underflow, not a measurement (write 0)", line=lines[i], row=_row(i, row_offset), col=col)
    return out


def unit_of(column: str) -> str | None:
    """The SI unit key of ``MAGNITUDES`` for an engine column name (None: unbounded)."""
    if "_" not in column:
        return None
    unit = column.rsplit("_", 1)[1]
    return unit if unit in MAGNITUDES else None


def check_magnitude(path, values_si, column: str, lines, col, *, file_values=None, unit_key=None,
                    row_offset: int | None = 0) -> None:
    """InputError naming line, row and column of the first value above ``MAGNITUDES`` for the
    engine column ``column`` (SI values; ``file_values`` as written, for the message)."""
    key = unit_key or unit_of(column)
    if key is None:
        return
    bound, shown, _ = MAGNITUDES[key]
    a = np.abs(np.asarray(values_si, float))
    over = a > bound * (1 + 1e-12)
    if over.any():
        i = int(np.argmax(over))
        v = file_values[i] if file_values is not None else values_si[i]
        _fail(path, f"value {show(str(v).strip())} is beyond the physically possible range of "
              f"{_LABELS[key]}: |value| <= {shown} (a unit mistake, a corrupt cell or a sentinel value?)",
              line=lines[i], row=_row(i, row_offset), col=col)


# --- time ---------------------------------------------------------------------------------------

def check_grid(n, what: str = "track", step=None, span=None) -> int:
    """InputError unless a uniform grid of ``n`` samples is within ``grid_samples``."""
    lim = limit("grid_samples")
    if not math.isfinite(n) or n > lim:
        how = f" ({span:.6g} s at step {step:.6g} s)" if step is not None and span is not None else ""
        from ..errors import InputError

        raise InputError(f"{what}: a uniform grid of {n:.4g} samples{how} is more than the limit of "
                         f"{lim:,} samples per track; use a coarser step")
    return int(n)


def grid_size(span: float, step: float) -> float:
    """Samples of the grid t0, t0 + step, ... <= t0 + span (as a float: may be huge)."""
    return math.floor(span / step + 1e-9) + 1.0


# --- documentation ------------------------------------------------------------------------------

def limits_markdown() -> str:
    """The section 'Input limits' of docs/measured_data.md, generated from the two tables."""
    out = ["| limit | value | why |", "|---|---|---|"]
    for key, (val, what, why) in FILE_LIMITS.items():
        if key.endswith("bytes"):
            v = fmt_bytes(val)
        elif key == "gap_steps":
            v = f"{val} x median interval"
        elif key == "min_interval_us":
            v = f"{val} us ({val * 1e-6:g} s)"
        else:
            v = f"{val:,}"
        out.append(f"| {_md(what)} | {v} | {_md(why)} |")
    out += ["", "| quantity (SI unit of the engine column) | largest magnitude | why |", "|---|---|---|"]
    names = {"s": "times (`_s`)", "m": "lengths (`_m`)", "rad": "angles (`_deg`, `_rad`), heading unwrapped",
"radps": "angular rates (`_degps`, `_radps`)",
             "radps2": "angular accelerations (`_degps2`, `_radps2`)", "mps": "speeds (`_mps`)",
             "mps2": "accelerations (`_mps2`)", "rps": "propeller rate (`_rps`)", "N": "forces (`_N`)",
             "Nm": "moments (`_Nm`)"}
    for key, (_, shown, why) in MAGNITUDES.items():
        out.append(f"| {names[key]} | {shown} | {_md(why)} |")
    return "\n".join(out) + "\n"


def _md(text: str) -> str:
    return text.replace("|", "\\|")
