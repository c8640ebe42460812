"""What the two SIMMAN 2008 KVLCC2 formats share: the model scale, file names, whitespace rows,
3-significant-digit quanta."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .limits import check_magnitude, check_rows, limit, parse_numbers
from .location import fail as _fail
from .text import check_ascii as _check_ascii

#: model scale of the SIMMAN 2008 KVLCC2 models (HSVA and MARIN)
SIMMAN_SCALE = 45.714
HSVA_RE = re.compile(r"Z_(\d+)_(\d+)(?:_([PS]))?$", re.I)
MARIN_RE = re.compile(r"(zz|tc)_([+-]?\d+)_m$", re.I)


def parse_whitespace_rows(path, lines, first: int, names: tuple, *, units=None, skip_empty_fields=True):
    """Parse data lines ``lines[first:]`` (whitespace separated, len(names) numbers each).

    Numbers are strict ASCII decimal literals (``limits.parse_numbers``); ``units``: per column
    (MAGNITUDES key, factor to SI) for the magnitude limits.  Blank lines (or lines of tabs only)
    are skipped.  Returns (array (n, k), line numbers)."""
    k = len(names)
    rows, line_nos = [], []
    max_rows = limit("rows")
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
        if len(rows) >= max_rows:
            check_rows(path, len(rows) + 1)
        rows.append(cells)
        line_nos.append(ln)
    if len(rows) < 2:
        _fail(path, f"has {len(rows)} data rows; a track needs at least 2")
    cols = []
    for j in range(k):
        cells = [r[j] for r in rows]
        where = f"{j + 1} ({names[j]})"
        v = parse_numbers(path, cells, line_nos, where, row_offset=None)
        if units is not None and units[j] is not None:
            key, factor = units[j]
            check_magnitude(path, v * factor, "", line_nos, where, file_values=cells, unit_key=key,
                            row_offset=None)
        cols.append(v)
    return np.column_stack(cols), np.asarray(line_nos)


def parse_simman_name(path) -> dict:
    """Manoeuvre facts from a SIMMAN file name: manoeuvre ('zigzag'|'turning'), rudder_deg,
    switch_deg (zig-zags), first ('port'|'starboard': the first rudder's side)."""
    stem = Path(path).stem
    m = HSVA_RE.search(stem)
    if m and "marin" not in stem.lower():
        side = {"P": "port", "S": "starboard", None: "starboard"}[(m.group(3) or "").upper() or None]
        return {"manoeuvre": "zigzag", "rudder_deg": float(int(m.group(1))),
                "switch_deg": float(int(m.group(2))), "first": side}
    m = MARIN_RE.search(stem)
    if m:
        a = int(m.group(2))
        # MARIN names give the first rudder in the source convention (positive = to port):
        # zz_<a> is the a/|a| zig-zag, tc_<a> the turning circle (then pull-out) with rudder a
        side = "port" if a > 0 else "starboard"
        if m.group(1).lower() == "tc":
            return {"manoeuvre": "turning", "rudder_deg": float(abs(a)), "first": side}
        return {"manoeuvre": "zigzag", "rudder_deg": float(abs(a)), "switch_deg": float(abs(a)),
                "first": side}
    return {}


def quantum_3sig(v) -> np.ndarray:
    """Resolution of values written with 3 significant digits (d.ddE+xx): 10^(exponent - 2)."""
    v = np.abs(np.asarray(v, dtype=float))
    with np.errstate(divide="ignore"):
        e = np.floor(np.log10(np.where(v > 0, v, 1.0)))
    # a value like 9.995 rounds up to 1.00E+01: the exponent is that of the written value
    return np.where(v > 0, 10.0 ** (e - 2), 0.0)


