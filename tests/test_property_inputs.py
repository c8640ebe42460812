"""Property-based tests of every reader (hypothesis): any generated input either loads -- and the
result satisfies the loader contract: finite values, strictly increasing time, at least 2 rows --
or raises InputError; never another exception, and each example within 2 s.

The examples are derived deterministically (derandomize=True: the same inputs on every run and in
CI); budgets are tuned to keep the file well under a minute.  Generated inputs start from valid
files and mutate them (cells replaced by number-like or hostile tokens, rows dropped, repeated or
swapped, columns removed, bytes inserted), or are free-form text and bytes.
"""
from __future__ import annotations

import json
import math
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from shipid.engine import columns as C  # noqa: E402
from shipid.engine.errors import InputError, ShipidWarning  # noqa: E402
from shipid.engine.io import ColumnMapping, load_hsva, load_mapped, load_marin, read_track  # noqa: E402
from shipid.engine.io.coeffile import from_dict, load_fit, to_json  # noqa: E402
from shipid.engine.regression.terms import MAX_FACTORS, MAX_TERMS, TermSet, parse_term  # noqa: E402
from shipid.engine.track import Track  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = dict(derandomize=True, deadline=2000, database=None, print_blob=False,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
WORK = Path(tempfile.mkdtemp(prefix="shipid-property-"))


def check_track(tr: Track, uniform: bool = False) -> None:
    """The loader contract on a loaded track."""
    assert isinstance(tr, Track)
    d = tr.data
    for c in C.REQUIRED:
        assert c in d.columns, c
    assert len(d) >= 2
    values = d.to_numpy(dtype=float)
    assert np.isfinite(values).all()
    t = d[C.T].to_numpy()
    assert np.all(np.diff(t) > 0)
    if uniform:
        assert np.allclose(np.diff(t), np.diff(t)[0], rtol=1e-6, atol=0)
    assert isinstance(tr.name, str) and "\n" not in tr.name


def loads_or_input_error(fn, check):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShipidWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            out = fn()
        except InputError as e:
            assert str(e)                     # a message, located by the reader
            return None
    check(out)
    return out


# --- building blocks ----------------------------------------------------------------------------

NASTY = ["", " ", "nan", "NaN", "-inf", "Infinity", "1e308", "-1e308", "1e309", "1e-320", "4.9e-324", "1e-100",
         "1_000", "\u0661\u0662", "1\u00a0", "\ufeff1", "0x1F", "1e", ".", "+", "--1", "1.2.3", "9" * 70,
         "1" + "0" * 400, "1e99999", "\x00", "\"1\"", "'", ",", ";", "\t", "1e6", "-1e6", "2e10", "1e8", "-0.0"]


def number_strings():
    """Cells: mostly well-formed numbers across the magnitudes, some hostile tokens."""
    valid = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False).map(repr)
    return st.one_of(
        valid, valid, valid,
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(min_value=-10 ** 30, max_value=10 ** 30).map(str),
        st.sampled_from(NASTY),
        st.text(alphabet="0123456789.eE+-_ ", max_size=12),
    )


def base_rows(n, dt=1.0):
    return [[repr(i * dt), repr(7.9 * i), repr(0.05 * i * i), repr(0.3 * i), "10.0", "1.75"] for i in range(n)]


@st.composite
def mutated_table(draw, base, header):
    """A table (header, rows) derived from `base` by a few mutations."""
    rows = [list(r) for r in base]
    header = list(header)
    for _ in range(draw(st.sampled_from([0, 0, 1, 1, 1, 2, 3, 4]))):
        kind = draw(st.sampled_from(["cell", "cell", "cell", "drop_row", "dup_row", "swap_rows", "drop_col",
                                     "swap_cols", "big_time", "header", "truncate"]))
        if not rows:
            break
        i = draw(st.integers(0, len(rows) - 1))
        if kind == "cell":
            j = draw(st.integers(0, len(rows[i]) - 1)) if rows[i] else 0
            if rows[i]:
                rows[i][j] = draw(number_strings())
        elif kind == "drop_row":
            del rows[i]
        elif kind == "dup_row":
            rows.insert(i, list(rows[i]))
        elif kind == "swap_rows" and len(rows) > 1:
            k = draw(st.integers(0, len(rows) - 1))
            rows[i], rows[k] = rows[k], rows[i]
        elif kind in ("drop_col", "swap_cols") and len(header) > 1:
            j = draw(st.integers(0, len(header) - 1))
            k = draw(st.integers(0, len(header) - 1))
            for r in [header] + rows:
                if len(r) > max(j, k):
                    if kind == "drop_col":
                        del r[j]
                    else:
                        r[j], r[k] = r[k], r[j]
        elif kind == "big_time" and rows[i]:
            rows[i][0] = draw(st.sampled_from(["1e7", "1e9", "1e10", "1e12", "-1e7", "0"]))
        elif kind == "header":
            j = draw(st.integers(0, len(header) - 1))
            header[j] = draw(st.sampled_from(["t_s", "x_m", "psi_rad", "n_rps", "u_mps", "X_N", "foo", "", "x_ft",
                                              "psi_deg", "t_s ", "\ufefft_s", "a_b_c_m"]))
        elif kind == "truncate":
            rows = rows[: i + 1]
            rows[-1] = rows[-1][: draw(st.integers(0, len(rows[-1])))]
    return header, rows


def write(path: Path, data) -> Path:
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data, encoding="utf-8", newline="")
    return path


# --- shipid CSV ------------------------------------------------------------------------------------

SHIPID_HEADER = ["t_s", "x_m", "y_m", "psi_deg", "delta_deg", "n_rps"]

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10 ** 20, 10 ** 20) | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=20),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4),
    max_leaves=12)


@st.composite
def sidecars(draw):
    kind = draw(st.sampled_from(["none", "none", "valid", "valid", "field", "free", "text"]))
    if kind == "none":
        return None
    doc = {"schema": "shipid.track/1", "name": "trk", "ship": "kvlcc2", "scale": 1.0, "manoeuvre": "zigzag",
           "rudder_sign": "starboard", "source": "test", "extra": {"dt_s": 1.0}}
    if kind == "field":
        key = draw(st.sampled_from(sorted(doc) + ["bogus"]))
        doc[key] = draw(json_values)
    if kind == "free":
        doc = draw(json_values)
    if kind == "text":
        return draw(st.sampled_from(['{"scale": NaN}', "[" * 200, '{"scale": 1' + "0" * 400 + "}",
                                     '{"a": 1, "a": 2}', "\xff\xfe{}", "", "{"]))
    return json.dumps(doc)


@settings(max_examples=600, **SETTINGS)
@given(table=mutated_table(base_rows(12), SHIPID_HEADER), side=sidecars(),
       sep=st.sampled_from([",", ",", ",", ", ", ";"]), end=st.sampled_from(["\n", "\n", "\r\n", ""]))
def test_shipid_reader_structured(table, side, sep, end):
    header, rows = table
    text = end.join(sep.join(r) for r in [header] + rows) + end
    p = write(WORK / "s.csv", text)
    meta = WORK / "s.meta.json"
    if side is None:
        meta.unlink(missing_ok=True)
    else:
        write(meta, side)
    loads_or_input_error(lambda: read_track(p), check_track)


@settings(max_examples=400, **SETTINGS)
@given(data=st.one_of(st.binary(max_size=400), st.text(max_size=300),
                      st.text(alphabet="t_sxmypideglarn,0123456789.e-\n\r ", max_size=400)))
def test_shipid_reader_free_form(data):
    (WORK / "f.meta.json").unlink(missing_ok=True)
    p = write(WORK / "f.csv", data)
    loads_or_input_error(lambda: read_track(p), check_track)


# --- mapped CSV ------------------------------------------------------------------------------------

MAPPING = {"columns": {"t": {"column": "time", "unit": "s"}, "x": {"column": "north", "unit": "m"},
                       "y": {"column": "east", "unit": "m"}, "psi": {"column": "hdg", "unit": "deg"},
                       "delta": {"column": "rud", "unit": "deg"}, "n": {"column": "rpm", "unit": "rpm"}},
           "rudder_sign": "port", "name": "trial"}


@st.composite
def mappings(draw):
    doc = json.loads(json.dumps(MAPPING))
    for _ in range(draw(st.sampled_from([0, 0, 1, 1, 2]))):
        key = draw(st.sampled_from(["rudder_sign", "unwrap_heading", "delimiter", "header_lines", "has_header",
                                    "encoding", "comment", "decimal", "step_s", "max_gap_s", "name", "scale",
                                    "columns.t.unit", "columns.x", "columns.psi.column", "bogus"]))
        value = draw(st.one_of(json_values, st.sampled_from([",", ";", "whitespace", 0.5, 1e-6, 1e300, 10 ** 9, True,
                                                             "iso8601", "ms", "latin-1", "rot13", "#", 2])))
        if key.startswith("columns."):
            parts = key.split(".")
            if len(parts) == 2:
                doc["columns"][parts[1]] = value
            else:
                doc["columns"][parts[1]][parts[2]] = value
        else:
            doc[key] = value
    return doc


@settings(max_examples=500, **SETTINGS)
@given(mapping=mappings(),
       table=mutated_table([[repr(i * 1.0), repr(2.0 * i), repr(8.0 * i), repr(10.0 + 0.1 * i), "0.0", "90"]
                            for i in range(15)], ["time", "east", "north", "hdg", "rud", "rpm"]),
       other_sep=st.sampled_from([None, None, None, ",", ";", " ", "\t"]))
def test_mapped_loader(mapping, table, other_sep):
    header, rows = table
    delim = mapping.get("delimiter", ",")
    delim = delim if isinstance(delim, str) and delim else ","
    sep = other_sep or (" " if delim == "whitespace" else delim)
    p = write(WORK / "log.csv", "\n".join(sep.join(r) for r in [header] + rows) + "\n")

    def load():
        return load_mapped(p, ColumnMapping.from_dict(mapping))
    loads_or_input_error(load, lambda tr: check_track(tr, uniform=True))


# --- SIMMAN HSVA and MARIN -------------------------------------------------------------------------

def hsva_rows(n=30, dt=0.05):
    out = []
    for i in range(n):
        t = i * dt
        vals = [t, 2.0 + 1.18 * t, 0.0, 0.01 * t, 1.18, 0.0, 0.5, 0.0, 5.0 if t > 0.2 else 0.0, 10.23, 41.0, 1.02]
        out.append([f"{v:.9f}" for v in vals])
    return out


HSVA_HEAD = " HSVA, experimental data CPMC\n KVLCC2\n Z10\xb0/10\xb0 starting to port\n Time series of motions\n"


@settings(max_examples=400, **SETTINGS)
@given(table=mutated_table(hsva_rows(), [str(k) for k in range(12)]),
       head=st.sampled_from([HSVA_HEAD, HSVA_HEAD[:20], "", HSVA_HEAD + HSVA_HEAD]))
def test_hsva_loader(table, head):
    _, rows = table
    text = head + "\n".join("   ".join(r) for r in rows) + "\n"
    try:
        raw = text.encode("cp1252")
    except UnicodeEncodeError:
        raw = text.encode("utf-8")
    p = write(WORK / "HSVA_CPMC_KVLCC2_Z_10_10_P.dat", raw)
    loads_or_input_error(lambda: load_hsva(p), lambda tr: check_track(tr, uniform=True))


def marin_rows(n=60, dt=0.1352644):
    out = []
    for i in range(n):
        t = i * dt
        psi = 0.02 * t * t
        vals = [t, 7.97 * t, 0.01 * t * t, 0.1, psi, 7.97, 0.02 * t, 0.0, 0.04 * t, -10.0 if t > 1 else 0.0, 91.5]
        out.append([f"{v:.2E}" for v in vals])
    return out


@settings(max_examples=300, **SETTINGS)
@given(table=mutated_table(marin_rows(), [str(k) for k in range(11)]))
def test_marin_loader(table):
    _, rows = table
    text = "MARIN(Maritime Research Institute Netherlands)\nZig-zag manoeuvring for KVLCC2 : 10 / -10\n" + \
        "\n".join("\t".join(r) for r in rows) + "\n"
    p = write(WORK / "MARIN_FREE_KVLCC2_zz_10_m.dat", text.encode("latin-1", errors="replace"))
    loads_or_input_error(lambda: load_marin(p), lambda tr: check_track(tr, uniform=True))


# --- coefficient files ----------------------------------------------------------------------------

def _coefficient_doc():
    import shipid

    ship = shipid.load_ship("kvlcc2")
    tracks = [shipid.read_track(ROOT / "sample_tracks" / f"{n}.csv") for n in ("zigzag_10_10_starboard", "turning_35_starboard")]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShipidWarning)
        fit = shipid.fit(tracks, ship, "linear", h=1.0)
    return json.loads(to_json(fit))


DOC = None


def paths_of(doc, prefix=()):
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += paths_of(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:3]):
            out += paths_of(v, prefix + (i,))
    return out


def check_fit(res):
    assert res.names and all(math.isfinite(v) for _, v in res.coefficients)
    assert all(math.isfinite(v) for _, v in res.nondimensional)
    for n in res.names:
        parse_term(n)
    try:
        to_json(res)                 # what was read can be written again (or an InputError)
    except InputError:
        pass


@settings(max_examples=600, **SETTINGS)
@given(data=st.data())
def test_coefficient_reader(data):
    global DOC
    if DOC is None:
        DOC = _coefficient_doc()
    doc = json.loads(json.dumps(DOC))
    paths = paths_of(doc)
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(paths))
        value = data.draw(st.one_of(json_values, st.sampled_from(["inf", "nan", 1e308, -1, 10 ** 30, [], {}, "Xuu"])))
        if not path:
            doc = value
            break
        node = doc
        try:
            for k in path[:-1]:
                node = node[k]
            if data.draw(st.booleans()) and isinstance(node, dict):
                node.pop(path[-1], None)
            else:
                node[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            pass
    loads_or_input_error(lambda: from_dict(doc, where="c.json"), check_fit)


@settings(max_examples=200, **SETTINGS)
@given(data=st.one_of(st.binary(max_size=300), st.text(max_size=300)))
def test_coefficient_file_free_form(data):
    p = write(WORK / "c.json", data)
    loads_or_input_error(lambda: load_fit(p), check_fit)


# --- the term parser ---------------------------------------------------------------------------------

valid_names = st.builds(lambda eq, toks: eq + "".join(toks), st.sampled_from("XYN"),
                        st.lists(st.sampled_from(["u", "v", "r", "|u|", "|v|", "|r|"]), min_size=1, max_size=8))
name_text = st.one_of(
    valid_names, valid_names,
    st.text(alphabet="XYNuvr|dot ", max_size=14),
    st.text(max_size=10),
    st.builds(lambda eq, toks: eq + "".join(toks), st.sampled_from("XYNZx"),
              st.lists(st.sampled_from(["u", "v", "r", "|u|", "|v|", "|r|", "udot", "vdot", "rdot", "|", "w"]),
                       max_size=11)))


def check_term(term):
    assert term.equation in "XYN" and 1 <= term.order <= MAX_FACTORS
    assert term.key == parse_term(term.name).key


def check_set(ts):
    assert 1 <= len(ts) <= MAX_TERMS
    keys = [t.key for t in ts]
    assert len(set(keys)) == len(keys)
    for t in ts:
        check_term(t)


@settings(max_examples=1000, **SETTINGS)
@given(name=st.one_of(name_text, st.integers(), st.none()))
def test_parse_term(name):
    loads_or_input_error(lambda: parse_term(name), check_term)


@settings(max_examples=500, **SETTINGS)
@given(names=st.one_of(st.lists(valid_names, max_size=6),
                       st.lists(name_text, max_size=12), st.text(alphabet="XYNuvr|dot,;# \n", max_size=60),
                       st.lists(st.sampled_from(["Xuu", "Yv", "Nr"]), min_size=120, max_size=140)))
def test_term_set_from_names(names):
    loads_or_input_error(lambda: TermSet.from_names(names), check_set)
