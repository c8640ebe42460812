"""shipid track files: CSV with unit-suffixed columns plus a JSON sidecar ``<stem>.meta.json``.

Every problem with a file raises InputError naming the file and, where it applies, the line
(1-based, header = line 1), data row (1-based) and column (`location.where`).
"""
from __future__ import annotations

import csv
import json
import math
import re
from array import array
from pathlib import Path

import numpy as np
import pandas as pd

from .. import columns as C
from ..errors import InputError
from ..track import Track, TrackMeta
from .limits import (
    MAGNITUDES,
    NUMBER_RE,
    SCALE_RANGE,
    TINY,
    check_columns,
    check_line_chars,
    check_magnitude,
    check_rows,
    limit,
    parse_numbers,
    shorten,
    unit_of,
)
from .location import fail as _loc_fail
from .output import check_output, write_files
from .text import check_ascii, read_json, read_text, warn_unterminated
from .timebase import check_gaps

TRACK_SCHEMA = "shipid.track/1"
SIDECAR_SUFFIX = ".meta.json"

#: unit suffixes accepted in file column names
UNITS = ("s", "m", "deg", "rad", "degps", "radps", "mps", "mps2", "degps2", "radps2", "rps", "N", "Nm")
# degree-based file unit -> radian-based engine unit (factor: columns.FROM_FILE / 1/_DEG)
_DEG_TO_RAD_UNIT = {"deg": "rad", "degps": "radps", "degps2": "radps2"}
_RAD_TO_DEG_UNIT = {v: k for k, v in _DEG_TO_RAD_UNIT.items()}
_TO_DEG = C._DEG                      # SI -> file factor (same as columns.TO_FILE)
_FROM_DEG = 1.0 / C._DEG              # file -> SI factor (same as columns.FROM_FILE)

# quantities with a fixed meaning: the units they may be given in
_QUANTITY_UNITS = {
    "t": ("s",), "x": ("m",), "y": ("m",), "psi": ("deg", "rad"), "delta": ("deg", "rad"),
    "n": ("rps",), "u": ("mps",), "v": ("mps",), "r": ("degps", "radps"),
    "udot": ("mps2",), "vdot": ("mps2",), "rdot": ("degps2", "radps2"), "thrust": ("N",),
}
_REQUIRED_HELP = {C.T: "t_s", C.X: "x_m", C.Y: "y_m", C.PSI: "psi_deg or psi_rad",
                  C.DELTA: "delta_deg or delta_rad", C.N_PROP: "n_rps"}
_META_FIELDS = ("name", "ship", "scale", "manoeuvre", "rudder_sign", "source", "extra")
RUDDER_SIGNS = ("starboard", "port")


def sidecar_path(path) -> Path:
    """The metadata sidecar of a track CSV: ``dir/turn35.csv`` -> ``dir/turn35.meta.json``."""
    path = Path(path)
    return path.with_name(path.stem + SIDECAR_SUFFIX) if path.suffix else path.with_name(path.name + SIDECAR_SUFFIX)


def _fail(path, msg, line=None, row=None, col=None):
    """InputError located by `location.where`; `col` is a header name (shown quoted)."""
    _loc_fail(path, msg, line=line, row=row, col=None if col is None else f"'{col}'")


def _allowed_units(quantity: str):
    if quantity in _QUANTITY_UNITS:
        return _QUANTITY_UNITS[quantity]
    if quantity in ("X", "Y") or quantity.startswith(("X_", "Y_")):
        return ("N",)                 # forces
    if quantity == "N" or quantity.startswith("N_"):
        return ("Nm",)                # yaw moments
    return None


def _file_column_to_engine(name: str):
    """File column name -> (engine column name, factor or None); ValueError(message) if not accepted."""
    if "_" not in name or name.startswith("_") or name.endswith("_"):
        hint = ""
        if name in _QUANTITY_UNITS:
            hint = " (write it as " + " or ".join(f"{name}_{u}" for u in _QUANTITY_UNITS[name]) + ")"
        raise ValueError(f"column name has no unit suffix{hint}; every column must end in one of "
                         f"_{', _'.join(UNITS)}")
    quantity, unit = name.rsplit("_", 1)
    allowed = _allowed_units(quantity)
    if allowed is not None and unit not in allowed:
        raise ValueError(f"unit '{unit}' is not accepted for {quantity}; accepted: "
                         + ", ".join(f"{quantity}_{u}" for u in allowed))
    if unit not in UNITS:
        raise ValueError(f"unknown unit suffix '_{unit}'; accepted units: {', '.join(UNITS)}")
    if unit in _DEG_TO_RAD_UNIT:
        return f"{quantity}_{_DEG_TO_RAD_UNIT[unit]}", _FROM_DEG
    return name, None


def _engine_column_to_file(name: str):
    """Engine (SI) column name -> (file column name, factor or None)."""
    if name in C.TO_FILE:
        return C.TO_FILE[name][0], _TO_DEG
    if "_" in name:
        quantity, unit = name.rsplit("_", 1)
        if unit in _RAD_TO_DEG_UNIT and quantity:
            return f"{quantity}_{_RAD_TO_DEG_UNIT[unit]}", _TO_DEG
    return name, None


# --- exact degree <-> radian round trip ----------------------------------------------------------
# Reading computes rad = fl(deg * _FROM_DEG).  Writing picks, for each rad, the degree value nearest
# to rad * _TO_DEG that reads back to exactly rad (about 91 % of doubles have one); for the others
# it writes the canonical preimage of the neighbouring double (1 ulp away).  Hence every file the
# writer produces is a fixed point: write(read(file)) == file byte for byte, and
# read(write(track)) equals the track exactly or within 1 ulp in angle columns.

def _preimage(rad):
    d0 = rad * _TO_DEG
    out = d0.copy()
    found = d0 * _FROM_DEG == rad
    dn = up = d0
    for _ in range(3):
        dn = np.nextafter(dn, -np.inf)
        up = np.nextafter(up, np.inf)
        for cand in (dn, up):
            m = ~found & (cand * _FROM_DEG == rad)
            out[m] = cand[m]
            found |= m
    return out, found


def _rad_to_file_deg(rad: np.ndarray) -> np.ndarray:
    out, found = _preimage(rad)
    if not found.all():
        idx = ~found
        r = rad[idx]
        best, ok = out[idx], np.zeros(r.shape, bool)
        for direction in (-np.inf, np.inf):
            o2, f2 = _preimage(np.nextafter(r, direction))
            m = ~ok & f2
            best[m] = o2[m]
            ok |= m
        out[idx] = best
    return out


# --- writing ----------------------------------------------------------------------------------

def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, (tuple, set, frozenset)):
        return list(o)
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


def _meta_to_json(meta: TrackMeta) -> dict:
    return {"schema": TRACK_SCHEMA, "name": meta.name, "ship": meta.ship, "scale": float(meta.scale),
            "manoeuvre": meta.manoeuvre, "rudder_sign": meta.rudder_sign, "source": meta.source,
            "extra": {str(k): v for k, v in meta.extra}}


def _ordered_columns(cols):
    first = [c for c in C.REQUIRED if c in cols]
    return first + [c for c in cols if c not in first]


def write_track(track: Track, path, overwrite: bool = False, flag: str = "overwrite=True") -> Path:
    """Write ``track`` to ``path`` (CSV, unit-suffixed columns, angles in degrees) and its metadata
    to ``<stem>.meta.json`` next to it, both or neither (atomically).  Refuses to replace existing
    files unless ``overwrite``; the parent folder is created.  Returns the CSV path."""
    path = Path(path)
    files = track_files(track, path)
    if path.parent.is_dir():
        for target, _ in reversed(files):          # the CSV is named first when both exist
            check_output(target, overwrite, flag)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_files(files, overwrite, flag)
    return path


def track_files(track: Track, path) -> list[tuple[Path, str]]:
    """[(sidecar path, JSON text), (CSV path, CSV text)] of a track written to ``path`` (the
    contents `write_track` writes; the sidecar first, so that a CSV never exists without its
    metadata -- the rudder sign convention lives there)."""
    path = Path(path)
    side = sidecar_path(path)
    if path.suffix.lower() != ".csv":
        _fail(path, "a track file name must end in .csv")
    meta = track.meta
    if meta.rudder_sign not in RUDDER_SIGNS:
        _fail(side, f"field 'rudder_sign' is {meta.rudder_sign!r}; must be 'starboard' or 'port'")
    if not (isinstance(meta.scale, (int, float)) and math.isfinite(meta.scale) and meta.scale > 0):
        _fail(side, f"field 'scale' is {meta.scale!r}; must be a number > 0")
    _validate_meta(side, {k: v for k, v in _meta_to_json(meta).items() if k != "extra"})   # as the reader
    df = track.data
    names = [str(c) for c in df.columns]
    if len(set(names)) != len(names):
        _fail(path, f"track '{meta.name}' has duplicate columns {names}")
    missing = [c for c in C.REQUIRED if c not in names]
    if missing:
        _fail(path, f"track '{meta.name}' lacks the engine (SI) column(s) {', '.join(missing)}")
    if len(df) < 2:
        _fail(path, f"track '{meta.name}' has {len(df)} rows; a track needs at least 2")
    file_cols, arrays = [], []
    for col in _ordered_columns(names):
        fname, factor = _engine_column_to_file(col)
        try:
            _file_column_to_engine(fname)
        except ValueError as e:
            _fail(path, f"cannot write engine column '{col}' of track '{meta.name}': {e}", col=fname)
        try:
            values = np.asarray(df[col], dtype=np.float64)
        except (TypeError, ValueError):
            _fail(path, f"engine column '{col}' of track '{meta.name}' is not numeric", col=fname)
        bad = ~np.isfinite(values)
        if bad.any():
            i = int(np.argmax(bad))
            _fail(path, f"track '{meta.name}' has a non-finite value ({values[i]}) in row {i + 1}; "
                  "files may not contain NaN or inf", col=fname)
        key = unit_of(col)
        if key is not None and np.any(np.abs(values) > MAGNITUDES[key][0] * (1 + 1e-12)):
            i = int(np.argmax(np.abs(values) > MAGNITUDES[key][0] * (1 + 1e-12)))
            _fail(path, f"track '{meta.name}' has a value ({values[i]!r} in SI units) in row {i + 1} beyond "
                  f"the input limit |value| <= {MAGNITUDES[key][1]}, which the reader would reject", col=fname)
        if col == C.DELTA and meta.rudder_sign == "port":
            values = -values          # file and sidecar stay in the source's convention
        if factor is not None:
            values = _rad_to_file_deg(values)
        # the reader rejects non-zero magnitudes below TINY (underflows): written as (signed) zero
        values = np.where(np.abs(values) < TINY, values * 0.0, values)
        file_cols.append(fname)
        arrays.append(values)
    t = arrays[0]
    step = np.diff(t)
    if (step <= 0).any():
        i = int(np.argmax(step <= 0)) + 1
        _fail(path, f"track '{meta.name}': time is not strictly increasing at row {i + 1} "
              f"(t_s = {t[i]!r} after {t[i - 1]!r})", col="t_s")
    check_rows(path, len(t))
    check_columns(path, len(file_cols))
    try:
        check_gaps(path, t, np.arange(2, t.size + 2), "'t_s'")
    except InputError as e:
        raise InputError(f"{e}; the reader would reject it (track '{meta.name}')") from None
    try:
        meta_text = json.dumps(_meta_to_json(meta), indent=2, ensure_ascii=False,
                               default=_json_default, allow_nan=False) + "\n"
    except (TypeError, ValueError) as e:
        _fail(side, f"field 'extra' cannot be written as JSON: {e}")
    cells = [[repr(v) for v in a.tolist()] for a in arrays]
    lines = [",".join(file_cols)]
    lines.extend(",".join(row) for row in zip(*cells))
    return [(side, meta_text), (path, "\n".join(lines) + "\n")]


# --- reading ----------------------------------------------------------------------------------

def _freeze(v):
    if isinstance(v, list):
        return tuple(_freeze(x) for x in v)
    if isinstance(v, dict):
        return tuple((k, _freeze(x)) for k, x in v.items())
    return v


def _load_json(path: Path):
    return read_json(path, "sidecar" if str(path).endswith(SIDECAR_SUFFIX) else "file")


def _read_sidecar(side: Path) -> dict:
    """Validated metadata fields from a sidecar (missing fields are filled in by the caller)."""
    return _validate_meta(side, _load_json(side))


def _validate_meta(side: Path, raw) -> dict:
    """The metadata fields of a sidecar document, validated (the reader's and the writer's rules)."""
    if not isinstance(raw, dict):
        _fail(side, "must contain a JSON object with the track metadata")
    schema = raw.get("schema", TRACK_SCHEMA)
    if schema != TRACK_SCHEMA:
        _fail(side, f"field 'schema' is {shorten(repr(schema))}; this version reads {TRACK_SCHEMA!r}")
    unknown = [k for k in raw if k not in _META_FIELDS and k != "schema"]
    if unknown:
        _fail(side, f"unknown field {shorten(repr(unknown[0]))}; accepted fields: schema, {', '.join(_META_FIELDS)}")
    out = {}
    for key in ("name", "ship", "manoeuvre", "source"):
        if key in raw:
            if not isinstance(raw[key], str):
                _fail(side, f"field '{key}' must be a string, got {shorten(repr(raw[key]))}")
            n = limit("name_chars") * (16 if key == "source" else 1)
            if len(raw[key]) > n or any(ord(ch) < 32 or ord(ch) == 127 for ch in raw[key]):
                _fail(side, f"field '{key}' ({shorten(repr(raw[key]))}) is longer than {n} characters or "
                      "holds control characters (line breaks, tabs)")
            out[key] = raw[key]
    if "scale" in raw:
        s = raw["scale"]
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s) or s <= 0:
            _fail(side, f"field 'scale' is {shorten(repr(s))}; must be a number > 0 (1 = full scale)")
        if not SCALE_RANGE[0] <= s <= SCALE_RANGE[1]:
            _fail(side, f"field 'scale' is {s!r}; a model scale lies in [{SCALE_RANGE[0]:g}, "
                  f"{SCALE_RANGE[1]:g}] (1 = full scale)")
        out["scale"] = float(s)
    if "rudder_sign" in raw:
        if raw["rudder_sign"] not in RUDDER_SIGNS:
            _fail(side, f"field 'rudder_sign' is {shorten(repr(raw['rudder_sign']))}; must be 'starboard' "
                  "(positive rudder turns to starboard) or 'port'")
        out["rudder_sign"] = raw["rudder_sign"]
    if "extra" in raw:
        if not isinstance(raw["extra"], dict):
            _fail(side, f"field 'extra' must be a JSON object, got {shorten(repr(raw['extra']))}")
        out["extra"] = tuple((k, _freeze(v)) for k, v in raw["extra"].items())
    return out


def _parse_column(path, cells, lines, col, col_index):
    return parse_numbers(path, cells, lines, f"'{col}'")


# characters of a data block that holds nothing but decimal literals and separators (fast path)
_FOREIGN_CSV = re.compile(r"[^0-9.eE+\- \t\r\n,]")


def _header_columns(path, header, header_line):
    """(engine column names, factors to SI, {engine column: index}) of a validated header."""
    if len(header) == 1 and any(sep in header[0] for sep in ";\t"):
        _fail(path, "columns must be separated by commas (found ';' or tab in the header)",
              line=header_line)
    engine_cols, factors, seen = [], [], {}
    for j, col in enumerate(header):
        if not col:
            _fail(path, f"column {j + 1} has an empty name", line=header_line)
        try:
            ecol, factor = _file_column_to_engine(col)
        except ValueError as e:
            _fail(path, f"{e} (column {j + 1})", line=header_line, col=shorten(col))
        if ecol in seen:
            other = header[seen[ecol]]
            what = "is given twice" if other == col else f"and '{other}' give the same quantity; keep one"
            _fail(path, f"column '{col}' {what}", line=header_line, col=col)
        seen[ecol] = j
        engine_cols.append(ecol)
        factors.append(factor)
    missing = [_REQUIRED_HELP[c] for c in C.REQUIRED if c not in seen]
    if missing:
        _fail(path, f"missing required column(s): {'; '.join(missing)} (header has: "
              f"{shorten(', '.join(header), 200)})", line=header_line)
    return engine_cols, factors, seen


def _line_start(text: str, line_no: int) -> int:
    """Offset of the first character of physical line `line_no` (1-based; CR LF, CR or LF ends)."""
    pos = 0
    for _ in range(line_no - 1):
        m = _LINE_END.search(text, pos)
        if m is None:
            return len(text)
        pos = m.end()
    return pos


_LINE_END = re.compile(r"\r\n|\r|\n")


def _physical_lines(text: str):
    """The lines of `text` with their ends (CR LF, CR or LF), one at a time."""
    pos = 0
    for m in _LINE_END.finditer(text):
        yield text[pos:m.end()]
        pos = m.end()
    if pos < len(text):
        yield text[pos:]


def _raw_line(text: str, line_no: int) -> str:
    start = _line_start(text, line_no)
    m = _LINE_END.search(text, start)
    return text[start: m.start() if m else len(text)]


def _raw_cell(text, line_no, j) -> str:
    """The cell j of physical line `line_no` as written (for a message)."""
    rec = next(csv.reader([_raw_line(text, line_no)], skipinitialspace=True), [])
    return rec[j] if j < len(rec) else ""


def read_track(path, *, name=None, max_gap_s=None) -> Track:
    """Read and validate a track CSV (and its optional ``<stem>.meta.json`` sidecar).

    Returns a Track with SI engine columns (angles in radians, rudder positive to starboard).
    The input limits of ``limits.FILE_LIMITS`` and ``limits.MAGNITUDES`` apply; an interval between
    time stamps longer than ``max_gap_s`` (default 10 x the median interval) is an error naming
    both lines: such a track has missing data that interpolation would bridge with a straight line.
    Memory: the text, 8 bytes per value and the time column's cells (~4 x the file size)."""
    path = Path(path)
    text = read_text(path, "utf-8")
    if not text.strip():
        _fail(path, "file is empty; expected a header line (t_s,x_m,y_m,psi_deg,delta_deg,n_rps,...) "
              "and at least 2 data rows")
    check_line_chars(path, text)
    n_physical = text.count("\n") + text.count("\r") - text.count("\r\n") + (not text.endswith(("\n", "\r")))
    ascii_text = text.isascii()            # numbers are ASCII (io.text policy); checked per row if not
    nmax = limit("number_chars")
    reader = csv.reader(_physical_lines(text), skipinitialspace=True)    # (io.StringIO would copy at 4 bytes a character)
    header = None
    values, t_cells, lines = [], [], []
    max_rows = limit("rows")
    strict = True
    try:
        for rec in reader:
            if not rec or (len(rec) == 1 and not rec[0].strip()):
                continue                      # blank line
            if header is None:
                header = [c.strip() for c in rec]
                header_line = reader.line_num
                check_columns(path, len(header), line=header_line)
                engine_cols, factors, seen = _header_columns(path, header, header_line)
                jt = seen[C.T]
                values = [array("d") for _ in header]
                # fast path when the data hold only digits, '.eE+-', blanks and separators, no cell
                # longer than the limit: float() then accepts exactly the decimal literals
                body = _line_start(text, header_line + 1)
                strict = bool(_FOREIGN_CSV.search(text, body))
                continue
            if len(rec) != len(header):
                last = reader.line_num == n_physical
                if len(rec) > len(header):
                    hint = " - extra values or separators"
                elif last:
                    hint = " - the file looks truncated"
                else:
                    hint = " - values are missing"
                _fail(path, f"{len(rec)} fields but the header has {len(header)} columns{hint}",
                      line=reader.line_num, row=len(lines) + 1)
            if not ascii_text and not "".join(rec).isascii():
                check_ascii(path, reader.line_num, _raw_line(text, reader.line_num))
            if len(lines) >= max_rows:
                check_rows(path, len(lines) + 1)
            try:
                if strict or max(map(len, rec)) > nmax:
                    for cell in rec:
                        if len(cell) > nmax or not NUMBER_RE.fullmatch(cell):
                            raise ValueError(cell)
                for a, cell in zip(values, rec):
                    a.append(float(cell))
            except ValueError:
                for j, cell in enumerate(rec):      # the message of the first bad cell
                    parse_numbers(path, [cell], [reader.line_num], f"'{header[j]}'", row_offset=len(lines))
                _fail(path, "a value is not a number", line=reader.line_num, row=len(lines) + 1)
            t_cells.append(rec[jt])
            lines.append(reader.line_num)
    except csv.Error as e:
        _fail(path, f"malformed CSV: {e}", line=reader.line_num)

    if header is None:
        _fail(path, "no header line (t_s,x_m,y_m,psi_deg,delta_deg,n_rps,...) and no data rows")
    n_rows = len(lines)
    if n_rows < 2:
        _fail(path, f"has {n_rows} data row{'s' if n_rows != 1 else ''}; a track needs at least 2")
    warn_unterminated(path, text, n_physical)

    # values: finite, 0 or at least TINY, within the magnitudes
    data = {}
    for j, (col, ecol, factor) in enumerate(zip(header, engine_cols, factors)):
        v = np.frombuffer(values[j], dtype=np.float64).copy()
        values[j] = None
        a = np.abs(v)
        bad = ~np.isfinite(v) | ((a > 0) & (a < TINY))
        if bad.any():
            i = int(np.argmax(bad))
            parse_numbers(path, [_raw_cell(text, lines[i], j)], [lines[i]], f"'{col}'", row_offset=i)
        si = v * factor if factor is not None else v
        key = unit_of(ecol)
        if key is not None and np.any(np.abs(si) > MAGNITUDES[key][0] * (1 + 1e-12)):
            i = int(np.argmax(np.abs(si) > MAGNITUDES[key][0] * (1 + 1e-12)))
            check_magnitude(path, si[i:i + 1], ecol, [lines[i]], f"'{col}'",
                            file_values=[_raw_cell(text, lines[i], j)], row_offset=i)
        data[ecol] = si
    del text
    t = data[C.T]
    step = np.diff(t)
    if (step <= 0).any():
        i = int(np.argmax(step <= 0)) + 1
        if step[i - 1] == 0:
            msg = f"duplicate time stamp t_s = {t_cells[i].strip()} (same as line {lines[i - 1]})"
        else:
            msg = (f"time goes backwards: t_s = {t_cells[i].strip()} after "
                   f"{t_cells[i - 1].strip()} on line {lines[i - 1]}; time must increase strictly")
        _fail(path, msg, line=lines[i], row=i + 1, col=header[seen[C.T]])
    check_gaps(path, t, lines, f"'{header[seen[C.T]]}'", max_gap_s=max_gap_s)

    # metadata
    side = sidecar_path(path)
    fields = _read_sidecar(side) if side.exists() else {}
    fields.setdefault("source", str(path))
    if name is not None:
        fields["name"] = str(name)
    if not fields.get("name"):
        fields["name"] = path.stem
    meta = TrackMeta(**fields)
    if meta.rudder_sign == "port":
        data[C.DELTA] = -data[C.DELTA]      # inside the engine positive rudder turns to starboard
    df = pd.DataFrame({c: data[c] for c in _ordered_columns(list(data))})
    return Track(df, meta)


