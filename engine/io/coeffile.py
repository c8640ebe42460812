"""Coefficient set files: JSON (schema 'shipid.coefficients', version 1) and CSV export.

JSON layout: schema, version, ship, set, xg, coefficients {name: SI value}, nondimensional
{name: primed}, std_errors {name: SI}, units {name: SI unit}, diagnostics {X|Y|N: {...}},
settings {...}, provenance {...}.  Floats are written with Python's shortest round-trip repr, so
load(save(fit)) reproduces the fit exactly.
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import fields
from pathlib import Path

from ..errors import InputError
from ..regression.fit import FitResult
from ..regression.settings import FitSettings
from ..regression.solve import EquationFit, Unresolved
from ..regression.terms import TermSet, parse_term, si_unit
from .output import write_text
from .text import read_json

SCHEMA = "shipid.coefficients"
VERSION = 1


def _num(x):
    """JSON has no inf/nan: write them as strings and read them back."""
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return x


def _unnum(x):
    if isinstance(x, str) and x in ("inf", "-inf", "nan"):
        return float(x)
    return x


def _eq_to_dict(e: EquationFit) -> dict:
    return {
        "names": list(e.names), "values": list(e.values), "std_errors": list(e.std_errors),
        "singular_values": list(e.singular_values), "condition_number": _num(e.condition_number),
        "condition_number_unscaled": _num(e.condition_number_unscaled), "rank": e.rank,
        "threshold": e.threshold, "residual_rms": _num(e.residual_rms), "r2": e.r2,
        "correlation": [list(r) for r in e.correlation],
        "unresolved": [{"combination": u.combination, "singular_value": u.singular_value,
                        "weights": [[n, w] for n, w in u.weights], "words": u.words} for u in e.unresolved],
        "n_rows": e.n_rows, "fixed": [[n, v] for n, v in e.fixed], "warnings": list(e.warnings),
    }


def _eq_from_dict(eq: str, d: dict) -> EquationFit:
    return EquationFit(
        equation=eq, names=tuple(d["names"]), values=tuple(d["values"]), std_errors=tuple(d["std_errors"]),
        singular_values=tuple(d["singular_values"]), condition_number=_unnum(d["condition_number"]),
        condition_number_unscaled=_unnum(d["condition_number_unscaled"]), rank=int(d["rank"]),
        threshold=d["threshold"], residual_rms=_unnum(d["residual_rms"]), r2=d["r2"],
        correlation=tuple(tuple(r) for r in d["correlation"]),
        unresolved=tuple(Unresolved(u["combination"], u["singular_value"], tuple((n, w) for n, w in u["weights"]),
                                    u["words"]) for u in d["unresolved"]),
        n_rows=int(d["n_rows"]), fixed=tuple((n, v) for n, v in d["fixed"]), warnings=tuple(d["warnings"]))


def _jsonable(v):
    if isinstance(v, tuple):
        return [_jsonable(a) for a in v]
    if isinstance(v, dict):
        return {k: _jsonable(a) for k, a in v.items()}
    return _num(v)


def to_dict(result: FitResult) -> dict:
    coeffs = dict(result.coefficients)
    return {
        "schema": SCHEMA, "version": VERSION, "ship": result.ship, "set": result.set_name, "xg": result.xg,
        "coefficients": coeffs, "nondimensional": dict(result.nondimensional),
        "std_errors": {n: result.std_error(n) for n in coeffs},
        "units": {n: si_unit(n) for n in coeffs},
        "diagnostics": {e.equation: _eq_to_dict(e) for e in result.equations},
        "settings": {**{f.name: _jsonable(getattr(result.settings, f.name)) for f in fields(FitSettings)},
                     "rank": dict(result.settings.rank), "rcond_eq": dict(result.settings.rcond_eq)},
        "provenance": {k: _jsonable(v) for k, v in result.provenance},
    }


def to_json(result: FitResult) -> str:
    return json.dumps(to_dict(result), indent=1, allow_nan=False)


def _tuplify(v):
    if isinstance(v, list):
        return tuple(_tuplify(a) for a in v)
    if isinstance(v, dict):
        return {k: _tuplify(a) for k, a in v.items()}
    return _unnum(v)


def from_dict(doc: dict, where: str = "coefficients") -> FitResult:
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise InputError(f"{where}: not a shipid coefficient file (field 'schema' must be '{SCHEMA}')")
    if doc.get("version") != VERSION:
        raise InputError(f"{where}: unsupported version {doc.get('version')!r} (expected {VERSION})")
    for key in ("ship", "set", "coefficients", "nondimensional"):
        if key not in doc:
            raise InputError(f"{where}: missing field '{key}'")
    coeffs = doc["coefficients"]
    if not isinstance(coeffs, dict) or not coeffs:
        raise InputError(f"{where}: field 'coefficients' must be a non-empty object {{name: value}}")
    for name, val in coeffs.items():
        try:
            parse_term(name)
        except InputError as e:
            raise InputError(f"{where}: field 'coefficients': {e}") from None
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
            raise InputError(f"{where}: coefficient '{name}' must be a finite number, got {val!r}")
    TermSet.from_names(list(coeffs), name=str(doc["set"]))  # rejects duplicate products
    nd = doc["nondimensional"]
    if not isinstance(nd, dict) or set(nd) != set(coeffs):
        raise InputError(f"{where}: field 'nondimensional' must have the same names as 'coefficients'")
    diag = doc.get("diagnostics", {})
    try:
        eqs = tuple(_eq_from_dict(eq, diag[eq]) for eq in ("X", "Y", "N") if eq in diag)
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(f"{where}: field 'diagnostics' is malformed ({e})") from None
    st = doc.get("settings", {})
    try:
        settings = FitSettings(**{k: v for k, v in st.items() if k not in ("rank", "rcond_eq")},
                               rank=tuple((k, int(v)) for k, v in st.get("rank", {}).items()),
                               rcond_eq=tuple((k, float(v)) for k, v in st.get("rcond_eq", {}).items())).validated()
    except TypeError as e:
        raise InputError(f"{where}: field 'settings': {e}") from None
    prov = tuple((k, _tuplify(v)) for k, v in doc.get("provenance", {}).items())
    xg = doc.get("xg", True)
    if not isinstance(xg, bool):
        raise InputError(f"{where}: field 'xg' must be true or false")
    return FitResult(ship=str(doc["ship"]), set_name=str(doc["set"]), names=tuple(coeffs),
                     coefficients=tuple((n, float(v)) for n, v in coeffs.items()),
                     nondimensional=tuple((n, float(nd[n])) for n in coeffs), equations=eqs,
                     settings=settings, provenance=prov, xg=xg)


def save_fit(result: FitResult, path, overwrite: bool = False) -> Path:
    """Write the coefficient set as JSON (atomically; an existing file only with overwrite)."""
    return write_text(path, to_json(result) + "\n", overwrite=overwrite, flag="overwrite / --force")


def save_csv(result: FitResult, path, overwrite: bool = False) -> Path:
    """Write the coefficient table (`to_csv`) atomically."""
    return write_text(path, to_csv(result), overwrite=overwrite, flag="overwrite / --force")


def load_fit(path) -> FitResult:
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    return from_dict(read_json(path, "coefficient file"), where=str(path))


def to_csv(result: FitResult) -> str:
    """One row per coefficient: name, equation, value (SI), unit, primed, std error (SI)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["name", "equation", "value_SI", "unit", "primed", "std_error_SI"])
    nd = dict(result.nondimensional)
    for name, val in result.coefficients:
        se = result.std_error(name)
        w.writerow([name, parse_term(name).equation, repr(val), si_unit(name), repr(nd[name]),
                    "" if se is None else repr(se)])
    return buf.getvalue()
