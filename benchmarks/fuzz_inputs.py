"""Fuzzing the readers through the command line: mutated track files run as `shipid metrics FILE
--json` and `shipid fit FILE --set linear --out X`, each in its own process with a CPU-time limit,
a wall-clock limit and an address-space limit, counted per mutation category and outcome.

Sources: the sample tracks (sample_tracks/*.csv with their .meta.json sidecars), an HSVA-like and a
MARIN-like SIMMAN 2008 file (simulated KVLCC2 zig-zags written in those layouts), and a mapped log
with its column mapping (JSON).  Each case applies one mutation of a category below and *declares*
what the result is by construction:

    valid        the file is a correct track (the command should succeed, or fail cleanly for a
                 reason of the manoeuvre, e.g. too short to fit: reported as 'valid, clean error')
    invalid      no reader may accept it (exit 0 is 'garbage accepted')
    undetectable a file cut inside its last number with every field present
                 (docs/measured_data.md#input-limits): accepted, with the warning that the last
                 line has no line end

Categories: truncation, byte_flip, column, bad_value (NaN/inf/1e308/1e-320 cells), huge_int,
non_ascii_digit, nbsp, underscore, bom, utf16, crlf, stamps (duplicate or decreasing), gap,
binary, sidecar (deep nesting, wrong types, huge numbers, ...), mapping.

Outcomes: ok (exit 0, valid JSON / a coefficient file that loads), clean error (exit 2, exactly one
'shipid: error:' line and nothing but 'shipid: warning:' lines besides, no Traceback), traceback
(an internal error: exit 70, a Traceback, another exit code or signal), hang (CPU time over
--timeout, or wall time over --wall), garbage accepted, valid rejected (a valid file refused: clean
error), messy error (exit 2 but not one clean line), bad output (exit 0 without a valid output).
Peak RSS per run comes from os.wait4 (ru_maxrss of that process).

Processes: --mode fork (default) forks a warmed-up server (shipid imported, one fit and metrics
run) per command, which then runs `shipid.engine.cli.main(argv)` exactly as `python -m shipid`
does; --mode exec runs `python -m shipid ...` (interpreter start and imports every time, ~10x
slower).  RLIMIT_AS is the server's address space + --mem-mb in fork mode, --mem-mb in exec mode.

    python benchmarks/fuzz_inputs.py --n 500                 # a quick run (~5 min on 2 cores)
    python benchmarks/fuzz_inputs.py --n 10000 --jobs 2      # the full run (~1-2 h)
    python benchmarks/fuzz_inputs.py --n 200 --categories sidecar,mapping --keep /tmp/fuzz-fails
"""
from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")          # one thread per process; safe to fork

import argparse
import codecs
import collections
import json
import math
import random
import resource
import shutil
import signal
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
codecs.register_error("utf8_fallback", lambda e: (e.object[e.start:e.end].encode("utf-8"), e.end))

CATEGORIES = ("truncation", "byte_flip", "column", "bad_value", "huge_int", "non_ascii_digit", "nbsp",
              "underscore", "bom", "utf16", "crlf", "stamps", "gap", "binary", "sidecar", "mapping")
KINDS = ("shipid", "hsva", "marin", "mapped")
OUTCOMES = ("ok", "clean error", "valid, clean error", "undetectable, accepted", "traceback", "hang",
            "garbage accepted", "messy error", "bad output")


# ------------------------------------------------------------------------------------------ sources
@dataclass
class Doc:
    """A track file as header lines + cells, and what the format needs to write it again."""
    kind: str
    name: str
    head: list                  # free text lines before the table (SIMMAN)
    header: list | None         # column names (shipid, mapped)
    rows: list                  # list of lists of cells
    sep: str
    encoding: str
    required: tuple = ()        # header names whose deletion makes the file invalid
    min_rows: int = 2
    sidecar: str | None = None  # JSON text (shipid)
    mapping: dict | None = None  # (mapped)
    tail: list = field(default_factory=list)   # trailing lines (MARIN: tab-only lines)

    def text(self, eol="\n") -> str:
        lines = list(self.head)
        if self.header is not None:
            lines.append(self.sep.join(self.header))
        lines += [self.sep.join(r) for r in self.rows]
        lines += self.tail
        return eol.join(lines) + eol

    def data(self, eol="\n") -> bytes:
        """Encoded in the format's encoding; a character it cannot hold goes in as UTF-8 (a mixed file)."""
        return self.text(eol).encode(self.encoding, errors="utf8_fallback")

    def copy(self) -> "Doc":
        return Doc(self.kind, self.name, list(self.head), None if self.header is None else list(self.header),
                   [list(r) for r in self.rows], self.sep, self.encoding, self.required, self.min_rows,
                   self.sidecar, None if self.mapping is None else json.loads(json.dumps(self.mapping)),
                   list(self.tail))

    def cols(self) -> int:
        return len(self.rows[0])


def _shipid_sources():
    out = []
    for p in sorted((ROOT / "sample_tracks").glob("*.csv")):
        lines = p.read_text().splitlines()
        side = p.with_name(p.stem + ".meta.json")
        out.append(Doc("shipid", p.name, [], lines[0].split(","), [ln.split(",") for ln in lines[1:]], ",", "utf-8",
                       required=("t_s", "x_m", "y_m", "psi_deg", "delta_deg", "n_rps"),
                       sidecar=side.read_text() if side.exists() else None))
    return out


def _simulated(ship_name, dt, duration, first):
    import warnings

    from shipid.engine.ship import load_ship
    from shipid.engine.sim import ZigZag, simulate
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate(load_ship(ship_name), ZigZag(10, first=first), dt=dt, duration=duration).track.data


def _hsva_source():
    from shipid.engine import columns as C
    d = _simulated("kvlcc2_simman", 0.05, 60.0, "starboard")
    psi = d[C.PSI].to_numpy()
    u, v = d[C.U].to_numpy(), d[C.V].to_numpy()
    xd, yd = u * np.cos(psi) - v * np.sin(psi), u * np.sin(psi) + v * np.cos(psi)
    thrust = d[C.THRUST].to_numpy() if C.THRUST in d else np.full(len(d), 40.0)
    rows = []
    for i in range(len(d)):
        vals = [d[C.T].iat[i], d[C.X].iat[i], d[C.Y].iat[i], math.degrees(psi[i]), xd[i], yd[i],
                math.degrees(d[C.R].iat[i]), 0.0, -math.degrees(d[C.DELTA].iat[i]), d[C.N_PROP].iat[i],
                thrust[i], 0.02 * thrust[i]]
        rows.append([f"{x:.9f}" for x in vals])
    head = [" HSVA, experimental data CPMC", " KVLCC2", " Z10\xb0/10\xb0 starting to starboard", " Time series of motions"]
    return Doc("hsva", "HSVA_CPMC_KVLCC2_Z_10_10_S.dat", head, None, rows, "   ", "cp1252", min_rows=2)


def _marin_source():
    from shipid.engine import columns as C
    d = _simulated("kvlcc2_simman_full", 0.1352644, 300.0, "starboard")
    psi = d[C.PSI].to_numpy()
    u, v = d[C.U].to_numpy(), d[C.V].to_numpy()
    xd, yd = u * np.cos(psi) - v * np.sin(psi), u * np.sin(psi) + v * np.cos(psi)
    rows = []
    for i in range(len(d)):
        vals = [d[C.T].iat[i], d[C.X].iat[i], d[C.Y].iat[i], 0.1, math.degrees(psi[i]), xd[i], yd[i], 0.0,
                math.degrees(d[C.R].iat[i]), -math.degrees(d[C.DELTA].iat[i]), 60.0 * d[C.N_PROP].iat[i]]
        rows.append([f"{x:.2E}" for x in vals])
    head = ["MARIN(Maritime Research Institute Netherlands)", "Zig-zag manoeuvring for KVLCC2 : -10 / 10", ""]
    return Doc("marin", "MARIN_FREE_KVLCC2_zz_-10_m.dat", head, None, rows, "\t", "latin-1", min_rows=20,
               tail=["\t" * 10] * 3)


MAPPING = {"columns": {"t": {"column": "time", "unit": "s"}, "x": {"column": "north", "unit": "m"},
                       "y": {"column": "east", "unit": "m"}, "psi": {"column": "hdg", "unit": "deg"},
                       "delta": {"column": "rud", "unit": "deg"}, "n": {"column": "rpm", "unit": "rpm"}},
           "rudder_sign": "starboard", "name": "log", "ship": "kvlcc2", "scale": 1, "manoeuvre": "zigzag",
           "max_gap_s": 2.5}


def _mapped_source():
    lines = (ROOT / "sample_tracks" / "zigzag_20_20_starboard.csv").read_text().splitlines()
    h = lines[0].split(",")
    j = {c: h.index(c) for c in ("t_s", "x_m", "y_m", "psi_deg", "delta_deg", "n_rps")}
    rows = []
    for ln in lines[1:]:
        c = ln.split(",")
        rows.append([c[j["t_s"]], c[j["x_m"]], c[j["y_m"]], f"{float(c[j['psi_deg']]) % 360.0:.6f}",
                     c[j["delta_deg"]], f"{60.0 * float(c[j['n_rps']]):.6f}"])
    # every column is mapped (a cell of an unmapped column may hold anything: its validity is not by construction)
    return Doc("mapped", "log.csv", [], ["time", "north", "east", "hdg", "rud", "rpm"], rows, ",",
               "utf-8", required=("time", "north", "east", "hdg", "rud", "rpm"), mapping=json.loads(json.dumps(MAPPING)))


# ---------------------------------------------------------------------------------------- mutations
NON_ASCII_DIGITS = ["\u0661\u0662\u0663", "\u0967\u0968", "\uff11\uff12", "\u0e51\u0e52", "\u00b2"]
BAD_VALUES = ["nan", "NaN", "inf", "-inf", "Infinity", "1e308", "-1e308", "1e309", "1e-320", "4.9e-324", "-1e-320"]


def _time_rows(doc, rng, limit_t=None):
    """Indices of data rows usable for time mutations (MARIN: where the stamps are fine: t < 10 s)."""
    n = len(doc.rows)
    if doc.kind == "marin":
        idx = [i for i in range(1, n - 1) if float(doc.rows[i][0]) < (limit_t or 10.0)]
        return idx or [1]
    return list(range(1, n - 1))


def _row_cell(doc, rng, cols=None):
    i = rng.randrange(len(doc.rows))
    j = rng.choice(cols) if cols else rng.randrange(doc.cols())
    return i, j


def _set_cell(doc, rng, value):
    i, j = _row_cell(doc, rng)
    doc.rows[i][j] = value
    return f"row {i + 1} col {j + 1} = {value[:24]!r}"


def mutate(category: str, src: Doc, rng: random.Random):
    """(data bytes, sidecar text or None, mapping text or None, validity, detail)."""
    doc = src.copy()
    eol = "\n"
    side = doc.sidecar
    mapping = json.dumps(doc.mapping) if doc.mapping is not None else None

    def out(validity, detail, data=None):
        return (doc.data(eol) if data is None else data), side, mapping, validity, detail

    if category == "truncation":
        text = doc.text()
        body_start = len(eol.join(doc.head + ([doc.sep.join(doc.header)] if doc.header else []))) + 1 \
            if (doc.head or doc.header) else 0
        tail_text = eol.join(doc.tail) + eol if doc.tail else ""
        end = len(text) - len(tail_text)
        r = rng.random()
        if r < 0.15:
            cut = rng.randrange(0, max(1, body_start))          # inside the header
        elif r < 0.4:                                           # at a line end: a shorter, valid track
            k = rng.randrange(min(len(doc.rows), 40))
            cut = len(doc.text()) - len(tail_text) - sum(len(doc.sep.join(x)) + len(eol) for x in doc.rows[len(doc.rows) - k:])
        else:
            cut = rng.randrange(body_start, end)
        kept = text[:cut]
        raw = kept.encode(doc.encoding, errors="utf8_fallback")
        if cut < body_start:
            return out("invalid", f"cut at {cut} (header)", raw)
        lines = kept[body_start:].split(eol)
        full_rows = lines[:-1]
        last = lines[-1]
        n_rows = len([r for r in full_rows if r.strip()])
        if not last:                                          # cut at a line end
            return out("valid" if n_rows >= doc.min_rows else "invalid", f"cut at a line end, {n_rows} rows", raw)
        cells = last.split(doc.sep) if doc.kind in ("shipid", "mapped") else last.split()
        orig = doc.rows[len(full_rows)]
        complete = len(cells) == len(orig) and all(a == b for a, b in zip(cells[:-1], orig[:-1])) and cells[-1] != ""
        if complete and n_rows + 1 >= doc.min_rows:
            if cells[-1] == orig[-1]:
                return out("valid", "cut before the last line end", raw)
            # cut inside the last number: valid digits, a different value -- undetectable unless the
            # prefix is no number ('1.2e') or breaks a limit
            from shipid.engine.io.limits import NUMBER_RE
            c = cells[-1]
            if NUMBER_RE.fullmatch(c) and c.strip() not in ("",):
                return out("undetectable", f"cut inside the last number ({orig[-1]!r} -> {c!r})", raw)
            return out("invalid", f"cut inside the last number ({orig[-1]!r} -> {c!r}, not a number)", raw)
        return out("invalid", f"cut inside the last line ({len(cells)} of {len(orig)} fields)", raw)

    if category == "byte_flip":
        mode = rng.choice(["high", "digit", "junk"])
        text = doc.text()
        body_start = len(eol.join(doc.head + ([doc.sep.join(doc.header)] if doc.header else []))) + 1 \
            if (doc.head or doc.header) else 0
        if mode == "digit":
            # a mantissa digit of a cell that is not time: another value, still a valid file
            tcols = [0]
            i, j = _row_cell(doc, rng, cols=[k for k in range(doc.cols()) if k not in tcols])
            cell = doc.rows[i][j]
            mant = cell.split("e")[0].split("E")[0]
            pos = [k for k, ch in enumerate(mant) if ch.isdigit()]
            if not pos:
                return out("valid", "no digit to change")
            k = rng.choice(pos)
            new = cell[:k] + rng.choice("0123456789") + cell[k + 1:]
            doc.rows[i][j] = new
            return out("valid", f"digit in row {i + 1} col {j + 1}: {cell!r} -> {new!r}")
        raw = bytearray(text.encode(doc.encoding))
        start = len(text[:body_start].encode(doc.encoding))
        tail_len = len((eol.join(doc.tail) + eol).encode(doc.encoding)) if doc.tail else 0
        for _ in range(rng.randint(1, 3)):
            k = rng.randrange(start, len(raw) - tail_len)
            # a byte other than the one there (a ',' over a ',' would leave the file valid)
            raw[k] = rng.randrange(0x80, 0x100) if mode == "high" else \
                ord(rng.choice([c for c in ',;x_"#\x00\x7f' if ord(c) != raw[k]]))
        return out("invalid", f"{mode} bytes in data rows", bytes(raw))

    if category == "column":
        what = rng.choice(["delete", "delete", "swap"])
        if doc.header is not None:
            j = rng.randrange(len(doc.header))
            if what == "delete":
                name = doc.header[j]
                del doc.header[j]
                for r in doc.rows:
                    del r[j]
                return out("invalid" if name in doc.required else "valid", f"deleted column {name!r}")
            k = rng.randrange(len(doc.header))
            if rng.random() < 0.5:
                for r in [doc.header] + doc.rows:
                    r[j], r[k] = r[k], r[j]
                return out("valid", f"swapped columns {j + 1} and {k + 1}")
            # the data of time and of the rudder swapped, names kept: time is no longer increasing
            jt, jd = doc.header.index(doc.required[0]), doc.header.index(doc.required[4])
            for r in doc.rows:
                r[jt], r[jd] = r[jd], r[jt]
            return out("invalid", "time and rudder data swapped")
        if what == "delete":
            j = rng.randrange(doc.cols())
            for r in doc.rows:
                del r[j]
            return out("invalid", f"deleted column {j + 1}")
        if rng.random() < 0.5:
            for r in doc.rows:
                r[1], r[2] = r[2], r[1]
            return out("valid", "x and y swapped")
        jd = 8 if doc.kind == "hsva" else 9
        for r in doc.rows:
            r[0], r[jd] = r[jd], r[0]
        return out("invalid", "time and rudder swapped")

    if category == "bad_value":
        return out("invalid", _set_cell(doc, rng, rng.choice(BAD_VALUES)))
    if category == "huge_int":
        if doc.kind == "shipid" and side is not None and rng.random() < 0.3:
            d = json.loads(side)
            d[rng.choice(["scale", "name"])] = 10 ** rng.choice([30, 400])
            side = json.dumps(d) if rng.random() < 0.5 else json.dumps(d).replace("1" + "0" * 400, "1" + "0" * 5000)
            return out("invalid", "huge integer in the sidecar")
        return out("invalid", _set_cell(doc, rng, "1" + "0" * rng.choice([25, 400, 5000])))
    if category == "non_ascii_digit":
        return out("invalid", _set_cell(doc, rng, rng.choice(NON_ASCII_DIGITS)))
    if category == "nbsp":
        i, j = _row_cell(doc, rng)
        doc.rows[i][j] = rng.choice(["\u00a0", "\u2007", "\u202f"]) + doc.rows[i][j] if rng.random() < 0.5 \
            else doc.rows[i][j] + "\u00a0"
        return out("invalid", f"non-breaking space in row {i + 1} col {j + 1}")
    if category == "underscore":
        i, j = _row_cell(doc, rng)
        c = doc.rows[i][j]
        k = max(1, len(c) // 2)
        doc.rows[i][j] = rng.choice([c[:k] + "_" + c[k:], "1_000", "_" + c])
        return out("invalid", f"underscore in row {i + 1} col {j + 1}")
    if category == "bom":
        data = b"\xef\xbb\xbf" + doc.data()
        return out("valid" if doc.kind in ("shipid", "mapped") else "invalid", "UTF-8 BOM", data)
    if category == "utf16":
        return out("invalid", "UTF-16", doc.text().encode(rng.choice(["utf-16", "utf-16-le", "utf-16-be"])))
    if category == "crlf":
        eol = rng.choice(["\r\n", "\r\n", "\r"])
        return out("valid", f"line ends {eol!r}")
    if category == "stamps":
        idx = _time_rows(doc, rng)
        i = rng.choice(idx)
        how = rng.choice(["dup_row", "same", "swap"])
        if doc.kind == "marin" and how == "same":
            how = "dup_row"                   # equal stamps are normal in MARIN files: a row too many is not
        if how == "dup_row":
            doc.rows.insert(i, list(doc.rows[i]))
        elif how == "same":
            doc.rows[i][0] = doc.rows[i - 1][0]
        else:
            doc.rows[i], doc.rows[i + 1] = doc.rows[i + 1], doc.rows[i]
        return out("invalid", f"{how} at row {i + 1}")
    if category == "gap":
        how = rng.choice(["huge_last", "drop_many", "drop_few"])
        if how == "huge_last":
            doc.rows[-1][0] = rng.choice(["1e7", "1e9", "9999999", "1.0E+07"])
            return out("invalid", "last stamp 1e7 s")
        # drop rows: over the limit (invalid) or within it (valid); MARIN: any dropped row is detectable
        # only where the stamps resolve it -- there every missing row is an error
        allowed = {"shipid": 9, "mapped": 1, "hsva": 0, "marin": 0}[doc.kind]
        k = allowed + 1 + rng.randrange(3) if how == "drop_many" else rng.randint(1, allowed) if allowed else 0
        if how == "drop_few" and not allowed:
            return out("valid", "nothing dropped")
        idx = _time_rows(doc, rng) if doc.kind == "marin" else list(range(1, len(doc.rows) - k - 1))
        i = rng.choice(idx)
        del doc.rows[i:i + k]
        return out("invalid" if how == "drop_many" else "valid", f"{k} rows dropped at row {i + 1}")
    if category == "binary":
        n = rng.choice([16, 300, 5000, 100000])
        junk = bytes(rng.randrange(256) for _ in range(n))
        if rng.random() < 0.5:
            return out("invalid", f"{n} random bytes", junk)
        return out("invalid", f"{n} random bytes appended", doc.data() + junk)
    if category == "sidecar":
        side, validity, detail = _crafted_sidecar(src.sidecar or "{}", rng)
        return out(validity, detail)
    if category == "mapping":
        mapping, validity, detail = _crafted_mapping(doc.mapping, rng)
        return out(validity, detail)
    raise ValueError(category)


def _crafted_sidecar(base: str, rng):
    d = json.loads(base)
    cases = [
        ("invalid", "deep nesting", "[" * 100000 + "]" * 100000),
        ("invalid", "depth 33 in extra", json.dumps({**d, "extra": {"a": json.loads("[" * 33 + "]" * 33)}})),
        ("valid", "depth 20 in extra", json.dumps({**d, "extra": {"a": json.loads("[" * 20 + "]" * 20)}})),
        ("invalid", "scale a string", json.dumps({**d, "scale": "big"})),
        ("invalid", "name a number", json.dumps({**d, "name": 3})),
        ("invalid", "extra a list", json.dumps({**d, "extra": [1]})),
        ("invalid", "scale 1e400", json.dumps(d).replace('"scale": 1.0', '"scale": 1e400')),
        ("invalid", "scale a 5000-digit integer", json.dumps(d).replace('"scale": 1.0', '"scale": 1' + "0" * 5000)),
        ("invalid", "scale NaN", json.dumps(d).replace('"scale": 1.0', '"scale": NaN')),
        ("invalid", "scale 1e-320", json.dumps(d).replace('"scale": 1.0', '"scale": 1e-320')),
        ("invalid", "scale 0", json.dumps({**d, "scale": 0})),
        ("invalid", "key twice", json.dumps(d)[:-1] + ', "name": "again"}'),
        ("invalid", "unknown field", json.dumps({**d, "colour": "red"})),
        ("invalid", "rudder_sign left", json.dumps({**d, "rudder_sign": "left"})),
        ("invalid", "schema", json.dumps({**d, "schema": "shipid.track/9"})),
        ("invalid", "name with a line break", json.dumps({**d, "name": "a\nb"})),
        ("invalid", "unknown ship", json.dumps({**d, "ship": "no_such_ship"})),
        ("invalid", "truncated JSON", json.dumps(d)[: len(json.dumps(d)) // 2]),
        ("invalid", "empty file", ""),
        ("invalid", "latin-1 byte", json.dumps({**d, "name": "caf\u00e9"}, ensure_ascii=False).encode("utf-8")
         .decode("utf-8").replace("\u00e9", "\udce9")),
        ("valid", "port rudder sign", json.dumps({**d, "rudder_sign": "port"})),
        ("valid", "unicode name", json.dumps({**d, "name": "zig-zag \u00fc\u2192"}, ensure_ascii=False)),
        ("valid", "integer scale", json.dumps({**d, "scale": 1})),
        ("valid", "empty object", "{}"),
        ("valid", "CRLF and BOM", "\ufeff" + json.dumps(d, indent=2).replace("\n", "\r\n")),
        ("valid", "long source", json.dumps({**d, "source": "s" * 1000})),
    ]
    validity, detail, text = cases[rng.randrange(len(cases))]
    return text, validity, f"sidecar: {detail}"


def _crafted_mapping(base: dict, rng):
    def with_(**kw):
        return json.dumps({**base, **kw})

    def col(q, **kw):
        d = json.loads(json.dumps(base))
        d["columns"][q].update(kw)
        return json.dumps(d)
    no_t = json.loads(json.dumps(base))
    del no_t["columns"]["t"]
    cases = [
        ("invalid", "unknown unit", col("x", unit="furlong")),
        ("invalid", "missing t", json.dumps(no_t)),
        ("invalid", "column not in the header", col("psi", column="heading")),
        ("invalid", "step_s 1e300", with_(step_s=1e300)),
        ("invalid", "step_s 1e-9", with_(step_s=1e-9)),
        ("invalid", "scale 0", with_(scale=0)),
        ("invalid", "wrong delimiter", with_(delimiter=";")),
        ("invalid", "encoding rot13", with_(encoding="rot13")),
        ("invalid", "encoding utf-16", with_(encoding="utf-16")),
        ("invalid", "header_lines 1e9", with_(header_lines=10 ** 9)),
        ("invalid", "header_lines 5000 digits",
         with_(header_lines=0).replace('"header_lines": 0', '"header_lines": 1' + "0" * 5000)),
        ("invalid", "deep nesting", "[" * 100000 + "]" * 100000),
        ("invalid", "NaN", with_(max_gap_s=1.0).replace('"max_gap_s": 1.0', '"max_gap_s": NaN')),
        ("invalid", "key twice", json.dumps(base)[:-1] + ', "name": "again"}'),
        ("invalid", "unwrap_heading a string", with_(unwrap_heading="yes")),
        ("invalid", "name with a line break", with_(name="a\nb")),
        ("invalid", "columns a list", with_(columns=[])),
        ("invalid", "rudder_sign up", with_(rudder_sign="up")),
        ("invalid", "max_gap_s 1e400", with_(max_gap_s=1.0).replace('"max_gap_s": 1.0', '"max_gap_s": 1e400')),
        ("valid", "max_gap_s 100", with_(max_gap_s=100)),
        ("valid", "step_s 2", with_(step_s=2.0)),
        ("valid", "rudder_sign port", with_(rudder_sign="port")),
        ("valid", "comment #", with_(comment="#")),
        ("valid", "encoding latin-1 (ASCII file)", with_(encoding="latin-1")),
    ]
    validity, detail, text = cases[rng.randrange(len(cases))]
    return text, validity, f"mapping: {detail}"


# ------------------------------------------------------------------------------------------ running
def _commands(kind, fname, mapping):
    extra = ["--format", "mapped", "--mapping", "map.json"] if kind == "mapped" else []
    return [("metrics", ["metrics", fname, "--json"] + extra),
            ("fit", ["fit", fname, "--set", "linear", "--out", "out.json"] + extra)]


class Runner:
    """Starts commands in child processes (fork server or exec), at most `jobs` at a time."""

    def __init__(self, mode, jobs, timeout, wall, mem_mb):
        self.mode, self.jobs, self.timeout, self.wall = mode, jobs, timeout, wall
        self.running = {}         # pid -> (start time, job)
        base = 0
        if mode == "fork":
            with open("/proc/self/status") as f:
                for line in f:
                    if line.startswith("VmSize:"):
                        base = int(line.split()[1]) * 1024
        self.mem = base + mem_mb * 1024 * 1024
        self.base_vm = base

    def start(self, job):
        cwd, argv = job["cwd"], job["argv"]
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:                                    # child
            try:
                os.chdir(cwd)
                fd_out = os.open("stdout", os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
                fd_err = os.open("stderr", os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
                os.dup2(fd_out, 1)
                os.dup2(fd_err, 2)
                devnull = os.open(os.devnull, os.O_RDONLY)
                os.dup2(devnull, 0)
                resource.setrlimit(resource.RLIMIT_CPU, (self.timeout, self.timeout + 1))
                resource.setrlimit(resource.RLIMIT_AS, (self.mem, self.mem))
                if self.mode == "exec":
                    os.execv(sys.executable, [sys.executable, "-m", "shipid", *argv])
                sys.stdout = os.fdopen(1, "w", buffering=1)
                sys.stderr = os.fdopen(2, "w", buffering=1)
                from shipid.engine.cli import main
                code = main(list(argv))
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(int(code or 0))
            except SystemExit as e:
                try:
                    sys.stdout.flush()
                    sys.stderr.flush()
                except Exception:        # noqa: BLE001
                    pass
                os._exit(e.code if isinstance(e.code, int) else 1)
            except BaseException:        # noqa: BLE001 - report anything, then leave
                import traceback
                try:
                    traceback.print_exc()
                    sys.stderr.flush()
                except Exception:        # noqa: BLE001
                    pass
                os._exit(99)
        self.running[pid] = (time.monotonic(), job)

    def reap(self):
        """Wait for at least one job to finish (killing those over the wall-clock limit meanwhile);
        returns [(job, status, rusage, wall seconds, killed)]."""
        done = []
        while not done and self.running:
            while True:
                try:
                    pid, status, ru = os.wait4(-1, os.WNOHANG)
                except ChildProcessError:
                    pid = 0
                if pid == 0:
                    break
                if pid not in self.running:
                    continue
                t0, job = self.running.pop(pid)
                done.append((job, status, ru, time.monotonic() - t0, job.get("killed", False)))
            now = time.monotonic()
            for pid, (t0, job) in list(self.running.items()):
                if now - t0 > self.wall and not job.get("killed"):
                    job["killed"] = True
                    try:
                        os.kill(pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
            if not done:
                time.sleep(0.01)
        return done


def classify(job, status, ru, killed):
    cwd = Path(job["cwd"])
    out = (cwd / "stdout").read_text(errors="replace")
    err = (cwd / "stderr").read_text(errors="replace")
    validity = job["validity"]
    if killed:
        return "hang", "wall-clock limit"
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        if sig in (signal.SIGXCPU, signal.SIGKILL):
            return "hang", f"CPU limit (signal {sig})"
        return "traceback", f"signal {sig}"
    code = os.WEXITSTATUS(status)
    if "Traceback" in err or code not in (0, 2):
        return "traceback", f"exit {code}: {err.strip().splitlines()[-1][:200] if err.strip() else ''}"
    if code == 2:
        lines = [ln for ln in err.strip().splitlines() if ln.strip()]
        errors = [ln for ln in lines if ln.startswith("shipid: error:")]
        others = [ln for ln in lines if not ln.startswith(("shipid: error:", "shipid: warning:"))]
        if len(errors) != 1 or others or not lines[-1].startswith("shipid: error:"):
            return "messy error", err.strip()[:300]
        if validity == "valid":
            return "valid, clean error", errors[0][:300]
        return "clean error", errors[0][:300]
    # exit 0
    if job["command"] == "metrics":
        try:
            ok = isinstance(json.loads(out), dict)
        except ValueError:
            ok = False
    else:
        try:
            from shipid.engine.io.coeffile import load_fit
            load_fit(cwd / "out.json")
            ok = True
        except Exception:            # noqa: BLE001
            ok = False
    if not ok:
        return "bad output", out[:200]
    if validity == "invalid":
        return "garbage accepted", job["detail"]
    if validity == "undetectable":
        return ("undetectable, accepted" if "no line end" in err else "garbage accepted"), job["detail"]
    return "ok", ""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=10000, help="number of mutated files (each run by both commands)")
    ap.add_argument("--jobs", type=int, default=2, help="processes at a time (keep <= 2 on a shared machine)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=int, default=10, help="CPU seconds per command")
    ap.add_argument("--wall", type=float, default=60.0, help="wall-clock seconds per command (blocking)")
    ap.add_argument("--mem-mb", type=int, default=2048, help="address space per command (fork mode: beyond the server's)")
    ap.add_argument("--mode", choices=("fork", "exec"), default="fork")
    ap.add_argument("--categories", default=",".join(CATEGORIES))
    ap.add_argument("--keep", default=None, help="copy the files of every failing case here")
    ap.add_argument("--json-out", default=None, help="write the counts as JSON here")
    ap.add_argument("--work", default=None, help="working folder (default: a temporary one)")
    args = ap.parse_args(argv)
    cats = [c for c in args.categories.split(",") if c]
    for c in cats:
        if c not in CATEGORIES:
            ap.error(f"unknown category {c!r}; choose from {', '.join(CATEGORIES)}")

    global np
    import numpy as np
    print("building sources ...", file=sys.stderr)
    sources = {"shipid": _shipid_sources(), "hsva": [_hsva_source()], "marin": [_marin_source()],
               "mapped": [_mapped_source()]}
    work = Path(args.work or tempfile.mkdtemp(prefix="shipid-fuzz-"))
    work.mkdir(parents=True, exist_ok=True)
    # warm the fork server: every import and numba cache a fit and the metrics need
    if args.mode == "fork":
        import contextlib
        import io
        import warnings

        from shipid.engine.cli import main as cli_main
        warm = work / "warm"
        warm.mkdir(exist_ok=True)
        for kind in KINDS:
            src = sources[kind][0]
            (warm / src.name).write_bytes(src.data())
            if src.sidecar:
                (warm / (Path(src.name).stem + ".meta.json")).write_text(src.sidecar)
            if src.mapping:
                (warm / "map.json").write_text(json.dumps(src.mapping))
            cwd = os.getcwd()
            os.chdir(warm)
            try:
                for _, a in _commands(kind, src.name, src.mapping):
                    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()), \
                            warnings.catch_warnings():
                        cli_main(a + (["--force"] if a[0] == "fit" else []))
            finally:
                os.chdir(cwd)
        warnings.resetwarnings()
    runner = Runner(args.mode, args.jobs, args.timeout, args.wall, args.mem_mb)
    print(f"mode {args.mode}, {args.jobs} jobs, CPU limit {args.timeout} s, wall {args.wall:g} s, address space "
          f"{runner.mem / 2**20:.0f} MB (server {runner.base_vm / 2**20:.0f} MB), work folder {work}", file=sys.stderr)

    counts = collections.Counter()
    validity_counts = collections.Counter()
    rss = collections.defaultdict(list)
    worst = {}
    examples = collections.defaultdict(list)
    pending_per_case = {}
    t_start = time.monotonic()
    queue = []
    keep = Path(args.keep) if args.keep else None

    def make_case(i):
        rng = random.Random(args.seed * 1_000_003 + i)
        cat = cats[i % len(cats)]
        kinds = ["shipid"] if cat == "sidecar" else ["mapped"] if cat == "mapping" else list(KINDS)
        kind = kinds[rng.randrange(len(kinds))] if len(kinds) > 1 else kinds[0]
        if kind in ("hsva", "marin") and rng.random() < 0.5:
            kind = "shipid"                               # the sample tracks are the main source
        src = rng.choice(sources[kind])
        data, side, mapping, validity, detail = mutate(cat, src, rng)
        cdir = work / f"case{i:06d}"
        cdir.mkdir(exist_ok=True)
        (cdir / src.name).write_bytes(data)
        if side is not None and kind == "shipid":
            p = cdir / (Path(src.name).stem + ".meta.json")
            if isinstance(side, str):
                p.write_bytes(side.encode("utf-8", errors="surrogateescape"))
            else:
                p.write_bytes(side)
        if mapping is not None:
            (cdir / "map.json").write_text(mapping)
        validity_counts[validity] += 1
        jobs = []
        for name, a in _commands(kind, src.name, mapping):
            run_dir = cdir / name
            run_dir.mkdir(exist_ok=True)
            for f in cdir.iterdir():
                if f.is_file():
                    (run_dir / f.name).symlink_to(f)
            jobs.append({"case": i, "cwd": str(run_dir), "argv": [str(x) for x in a], "command": name,
                         "category": cat, "kind": kind, "validity": validity, "detail": detail, "src": src.name})
        pending_per_case[i] = len(jobs)
        return jobs

    next_case = 0
    done_runs = 0
    total_runs = 2 * args.n
    while done_runs < total_runs:
        while len(runner.running) < args.jobs and (queue or next_case < args.n):
            if not queue:
                queue.extend(make_case(next_case))
                next_case += 1
            runner.start(queue.pop(0))
        for job, status, ru, wall, killed in runner.reap():
            outcome, why = classify(job, status, ru, killed)
            key = (job["category"], outcome)
            counts[key] += 1
            rss_mb = ru.ru_maxrss / 1024.0
            rss[job["command"]].append(rss_mb)
            if rss_mb > worst.get(job["command"], (0,))[0]:
                worst[job["command"]] = (rss_mb, job["category"], job["detail"], job["case"])
            bad = outcome in ("traceback", "hang", "garbage accepted", "messy error", "bad output")
            if outcome != "ok":
                if len(examples[key]) < (5 if bad or outcome == "valid, clean error" else 2):
                    examples[key].append(f"case {job['case']} {job['kind']} {job['src']} {job['command']}: "
                                         f"{job['detail']} -> {why}")
                if bad and keep is not None:
                    dst = keep / f"case{job['case']:06d}-{job['command']}"
                    shutil.copytree(job["cwd"], dst, symlinks=False, dirs_exist_ok=True)
            done_runs += 1
            pending_per_case[job["case"]] -= 1
            if pending_per_case[job["case"]] == 0:
                shutil.rmtree(work / f"case{job['case']:06d}", ignore_errors=True)
                del pending_per_case[job["case"]]
            if done_runs % 200 == 0:
                el = time.monotonic() - t_start
                print(f"{done_runs}/{total_runs} runs, {el:.0f} s, ~{el / done_runs * (total_runs - done_runs) / 60:.0f} "
                      "min left", file=sys.stderr)

    # report
    elapsed = time.monotonic() - t_start
    print(f"\n{args.n} files x 2 commands = {total_runs} runs in {elapsed / 60:.1f} min ({args.mode} mode, "
          f"{args.jobs} jobs, seed {args.seed}); files by construction: "
          + ", ".join(f"{k} {v}" for k, v in sorted(validity_counts.items())))
    shown = [o for o in OUTCOMES if any(counts[(c, o)] for c in cats)]
    w = max(len(c) for c in cats) + 2
    print("\n" + "category".ljust(w) + "".join(o.rjust(max(len(o), 6) + 2) for o in shown))
    for c in cats:
        print(c.ljust(w) + "".join(str(counts[(c, o)]).rjust(max(len(o), 6) + 2) for o in shown))
    print("total".ljust(w) + "".join(str(sum(counts[(c, o)] for c in cats)).rjust(max(len(o), 6) + 2) for o in shown))
    print("\npeak RSS per run (MB, ru_maxrss" + (", including the fork server's pages)" if args.mode == "fork" else ")"))
    for cmd, vals in rss.items():
        v = np.asarray(vals)
        wmb, wcat, wdet, wcase = worst[cmd]
        print(f"  {cmd:8s} median {np.median(v):7.1f}  p99 {np.percentile(v, 99):7.1f}  max {v.max():7.1f}  "
              f"(max: case {wcase}, {wcat}: {wdet})")
    for key, ex in sorted(examples.items()):
        print(f"\n{key[0]} / {key[1]}:")
        for e in ex:
            print("  " + e)
    if args.json_out:
        Path(args.json_out).write_text(json.dumps({
            "n": args.n, "seed": args.seed, "mode": args.mode, "jobs": args.jobs, "minutes": elapsed / 60,
            "validity": dict(validity_counts),
            "counts": {c: {o: counts[(c, o)] for o in OUTCOMES if counts[(c, o)]} for c in cats},
            "rss_mb": {cmd: {"median": float(np.median(v)), "max": float(np.max(v))} for cmd, v in rss.items()},
            "examples": {f"{k[0]} / {k[1]}": v for k, v in examples.items()}}, indent=1))
    if not args.work:
        shutil.rmtree(work, ignore_errors=True)
    failures = sum(counts[(c, o)] for c in cats for o in ("traceback", "hang", "garbage accepted", "messy error",
                                                           "bad output"))
    return 1 if failures else 0


np = None

if __name__ == "__main__":
    raise SystemExit(main())
