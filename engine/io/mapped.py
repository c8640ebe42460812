"""Mapped CSV: any delimited text log read through a column mapping (JSON), see `ColumnMapping`."""
from __future__ import annotations

import codecs
import csv
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .. import columns as C
from ..errors import InputError
from ..track import Track, TrackMeta
from .limits import SCALE_RANGE, check_columns, check_magnitude, check_rows, limit, parse_numbers, shorten, show
from .location import fail as _fail
from .text import check_ascii as _check_ascii
from .text import read_json, read_lines
from .timebase import check_times, uniform_or_resample

_DEG = math.pi / 180.0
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
# SI unit (io.limits.MAGNITUDES) of each converted quantity (lat/lon: checked as coordinates)
_SI_UNIT = {"x": "m", "y": "m", "psi": "rad", "delta": "rad", "n": "rps", "u": "mps", "v": "mps",
            "r": "radps", "thrust": "N"}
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
        if self.header_lines > limit("rows"):
            raise InputError(f"{where}: header_lines = {self.header_lines} is more than the limit of "
                             f"{limit('rows'):,} rows")
        for key in ("unwrap_heading", "has_header"):
            if not isinstance(getattr(self, key), bool):
                raise InputError(f"{where}: {key} must be true or false, got {getattr(self, key)!r}")
        for key in ("encoding", "comment", "name", "ship", "manoeuvre"):
            val = getattr(self, key)
            if not isinstance(val, str):
                raise InputError(f"{where}: {key} must be a string, got {show(repr(val))}")
            if len(val) > limit("name_chars") or any(ord(ch) < 32 or ord(ch) == 127 for ch in val):
                raise InputError(f"{where}: {key} {show(val)} is longer than {limit('name_chars')} "
                                 "characters or holds control characters")
        try:
            text_codec = codecs.lookup(self.encoding)._is_text_encoding
        except LookupError:
            text_codec = False
        if not text_codec:
            raise InputError(f"{where}: unknown text encoding {show(self.encoding)} (e.g. utf-8, cp1252, latin-1)")
        for key in ("step_s", "max_gap_s"):
            val = getattr(self, key)
            if val is not None and not (isinstance(val, (int, float)) and not isinstance(val, bool)
                                        and math.isfinite(val) and val > 0):
                raise InputError(f"{where}: {key} must be a number > 0 s, got {val!r}")
        if not (isinstance(self.scale, (int, float)) and not isinstance(self.scale, bool)
                and math.isfinite(self.scale) and SCALE_RANGE[0] <= self.scale <= SCALE_RANGE[1]):
            raise InputError(f"{where}: scale must be a number in [{SCALE_RANGE[0]:g}, {SCALE_RANGE[1]:g}] "
                             f"(model scale; 1 = full scale), got {self.scale!r}")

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
        return cls.from_dict(read_json(path, "mapping file"), where=str(path))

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


def _split_line(path, s: str, delimiter: str, line_no: int):
    if delimiter == "whitespace":
        return s.split()
    try:
        return next(csv.reader([s], delimiter=delimiter, skipinitialspace=True), [])
    except csv.Error as e:
        _fail(path, f"malformed line: {e}", line=line_no)


def _read_mapped_rows(path, mapping: ColumnMapping):
    lines = read_lines(path, mapping.encoding)
    i = mapping.header_lines
    comment = mapping.comment

    def skip(s):
        return not s.strip() or (comment and s.lstrip().startswith(comment))
    while i < len(lines) and skip(lines[i]):
        i += 1
    if mapping.has_header:
        if i >= len(lines):
            _fail(path, "no header line with the column names")
        header = [c.strip() for c in _split_line(path, lines[i], mapping.delimiter, i + 1)]
        header_line = i + 1
        check_columns(path, len(header), line=header_line)
        i += 1
    else:
        header, header_line = None, None
    rows, line_nos = [], []
    ncols = len(header) if header else None
    max_rows = limit("rows")
    for j in range(i, len(lines)):
        s = lines[j]
        if skip(s):
            continue
        _check_ascii(path, j + 1, s)          # before splitting: str.split() also splits at NBSP
        cells = _split_line(path, s, mapping.delimiter, j + 1)
        if ncols is None:
            ncols = len(cells)
            check_columns(path, ncols, line=j + 1)
        if len(cells) != ncols:
            what = "the header has" if header else "the first data row has"
            _fail(path, f"{len(cells)} fields but {what} {ncols} columns", line=j + 1)
        if len(rows) >= max_rows:
            check_rows(path, len(rows) + 1)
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
    return parse_numbers(path, cells, [int(x) for x in line_nos], f"'{shorten(name)}'")


def _times(path, rows, line_nos, j, name, unit, decimal="."):
    if unit.lower() != "iso8601":
        return _numbers(path, rows, line_nos, j, name, decimal) * _UNITS["t"][unit.lower()]
    cells = [r[j].strip() for r in rows]
    nmax = limit("number_chars")
    for c, ln in zip(cells, line_nos):
        if len(c) > nmax:
            _fail(path, f"a date-time of {len(c)} characters ({c[:24]!r}...), more than the limit of {nmax}",
                  line=ln, col=f"'{shorten(name)}'")
    try:
        ts = pd.to_datetime(pd.Series(cells), utc=True, format="ISO8601")
    except (ValueError, TypeError, OverflowError):
        for c, ln in zip(cells, line_nos):
            try:
                pd.to_datetime(c, utc=True, format="ISO8601")
            except (ValueError, TypeError, OverflowError):
                _fail(path, f"{show(c)} is not an ISO 8601 date-time", line=ln, col=f"'{shorten(name)}'")
        _fail(path, "the date-times cannot be read together (mixed time zones or formats?)",
              col=f"'{shorten(name)}'")
    if ts.isna().any():
        i = int(np.flatnonzero(ts.isna().to_numpy())[0])
        _fail(path, f"{show(cells[i])} is not an ISO 8601 date-time", line=line_nos[i], col=f"'{shorten(name)}'")
    return (ts - ts.iloc[0]).dt.total_seconds().to_numpy(dtype=float)


def _mapped_raw(path, mapping: ColumnMapping):
    """Parsed, converted (SI) samples of a mapped file before gap handling and resampling."""
    path = Path(path)
    header, header_line, rows, line_nos, ncols = _read_mapped_rows(path, mapping)
    idx = {}
    for q in _QUANTITIES:
        spec = getattr(mapping, q)
        if spec is not None:
            idx[q] = (_column_index(path, mapping, header, header_line, q, spec, ncols), spec)
    jt, st = idx["t"]
    t = _times(path, rows, line_nos, jt, st.column, st.unit, mapping.decimal)
    check_magnitude(path, t, C.T, line_nos, f"'{shorten(st.column)}'", file_values=[r[jt] for r in rows])
    vals = {}
    for q, (j, spec) in idx.items():
        if q == "t":
            continue
        vals[q] = _numbers(path, rows, line_nos, j, spec.column, mapping.decimal) * \
            _UNITS[_UNIT_KIND[q]][spec.unit.lower()]
        if q in _SI_UNIT:
            check_magnitude(path, vals[q], "", line_nos, f"'{shorten(spec.column)}'",
                            file_values=[r[j] for r in rows], unit_key=_SI_UNIT[q])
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
    tg, res, resampled = uniform_or_resample(t, cols, step, unwrap=(C.PSI,) if mapping.unwrap_heading else (),
                                             what=str(path))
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
    check_times(path, t, line_nos, f"'{tname}'", gap)
    return _segment_track(path, mapping, t, cols, step)


def load_mapped_segments(path, mapping: ColumnMapping, min_samples: int = 6) -> list[Track]:
    """Like :func:`load_mapped` but splits the log at intervals longer than ``max_gap_s`` instead of
    failing: one Track per segment (``<name>_part<k>``, lines recorded in meta.extra), segments with
    fewer than ``min_samples`` samples dropped.  Duplicate or backward stamps are still errors."""
    if isinstance(mapping, (str, Path)):
        mapping = ColumnMapping.from_json(mapping)
    path, t, cols, line_nos, tname = _mapped_raw(path, mapping)
    step, gap = _step_and_gap(t, mapping)
    check_times(path, t, line_nos, f"'{tname}'", None)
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


