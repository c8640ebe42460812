"""Coefficient set files: JSON (schema 'shipid.coefficients', version 1) and CSV export.

JSON layout: schema, version, ship, set, xg, coefficients {name: SI value}, nondimensional
{name: primed}, std_errors {name: SI}, units {name: SI unit}, diagnostics {X|Y|N: {...}},
settings {...}, provenance {...}; optional factors {...} and ensemble {...} (a bootstrap ensemble:
members and intervals, engine/ensemble.py).  Floats are written with Python's shortest round-trip repr, so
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
from ..factors import check_factors
from ..regression.fit import FitResult
from ..regression.settings import FitSettings
from ..regression.solve import EquationFit, Unresolved
from ..regression.terms import TermSet, parse_term, si_unit
from .limits import shorten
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


def _check_eq_doc(eq: str, d) -> None:
    """TypeError/ValueError (reported as a malformed field) unless `d` has the layout `_eq_to_dict` writes."""
    def numbers(key, v, allow_none=False):
        ok = (v is None and allow_none) or isinstance(v, (int, float)) and not isinstance(v, bool) \
            or v in ("inf", "-inf", "nan")
        if not ok:
            raise TypeError(f"{eq}.{key} must be a number, got {shorten(repr(v))}")

    if not isinstance(d, dict):
        raise TypeError(f"{eq} must be an object")
    names = d["names"]
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise TypeError(f"{eq}.names must be a list of names")
    for key in ("values", "std_errors", "singular_values", "correlation", "unresolved", "fixed", "warnings"):
        if not isinstance(d[key], list):
            raise TypeError(f"{eq}.{key} must be a list")
    for key in ("values", "std_errors"):
        if len(d[key]) != len(names):
            raise ValueError(f"{eq}.{key} must have one entry per name")
        for v in d[key]:
            numbers(key, v, allow_none=key == "std_errors")
    for v in d["singular_values"]:
        numbers("singular_values", v)
    for key in ("condition_number", "condition_number_unscaled", "threshold", "residual_rms"):
        numbers(key, d[key])
    numbers("r2", d["r2"], allow_none=True)
    for key in ("rank", "n_rows"):
        if isinstance(d[key], bool) or not isinstance(d[key], int):
            raise TypeError(f"{eq}.{key} must be a whole number")
    for r in d["correlation"]:
        if not isinstance(r, list):
            raise TypeError(f"{eq}.correlation must be a list of rows")
        for v in r:
            numbers("correlation", v, allow_none=True)
    for u in d["unresolved"]:
        if not (isinstance(u, dict) and isinstance(u["combination"], str) and isinstance(u["words"], str)
                and isinstance(u["weights"], list)):
            raise TypeError(f"{eq}.unresolved entries must be objects with combination, singular_value, "
                            "weights, words")
        numbers("unresolved.singular_value", u["singular_value"])
        for w in u["weights"]:
            if not (isinstance(w, list) and len(w) == 2 and isinstance(w[0], str)):
                raise TypeError(f"{eq}.unresolved.weights entries must be [name, weight]")
            numbers("unresolved.weights", w[1])
    for f in d["fixed"]:
        if not (isinstance(f, list) and len(f) == 2 and isinstance(f[0], str)):
            raise TypeError(f"{eq}.fixed entries must be [name, value]")
        numbers("fixed", f[1])
    if not all(isinstance(w, str) for w in d["warnings"]):
        raise TypeError(f"{eq}.warnings must be a list of strings")


def _eq_from_dict(eq: str, d: dict) -> EquationFit:
    _check_eq_doc(eq, d)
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
        **({"factors": dict(result.factors)} if result.factors else {}),
        **({"ensemble": result.ensemble.to_doc()} if result.ensemble is not None else {}),
    }


def _first_non_finite(o, where=""):
    """The path ('coefficients.Xu') of the first non-finite float in a document, or None."""
    if isinstance(o, float) and not math.isfinite(o):
        return where or "(top)"
    if isinstance(o, dict):
        items = o.items()
    elif isinstance(o, (list, tuple)):
        items = enumerate(o)
    else:
        return None
    for k, v in items:
        hit = _first_non_finite(v, f"{where}.{k}" if where else str(k))
        if hit is not None:
            return hit
    return None


def to_json(result: FitResult) -> str:
    """The coefficient file's JSON text; InputError if the fit holds a non-finite value (a coefficient
    of degenerate data: JSON has no NaN, and such a set could not be predicted with)."""
    doc = to_dict(result)
    bad = _first_non_finite(doc)
    if bad is not None:
        raise InputError(f"the fit of set '{result.set_name}' produced a non-finite value in {bad}: the "
                         "regression data are degenerate (a regressor vanishes or is out of floating-point "
                         "range); check the tracks, or leave the coefficient out (--exclude)")
    return json.dumps(doc, indent=1, allow_nan=False)


def _tuplify(v):
    if isinstance(v, list):
        return tuple(_tuplify(a) for a in v)
    if isinstance(v, dict):
        return {k: _tuplify(a) for k, a in v.items()}
    return _unnum(v)


def _finite_number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def from_dict(doc: dict, where: str = "coefficients") -> FitResult:
    """A FitResult from a parsed coefficient document; InputError naming the field for anything
    malformed (never another exception)."""
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise InputError(f"{where}: not a shipid coefficient file (field 'schema' must be '{SCHEMA}')")
    if doc.get("version") != VERSION or isinstance(doc.get("version"), bool):
        raise InputError(f"{where}: unsupported version {shorten(repr(doc.get('version')))} (expected {VERSION})")
    for key in ("ship", "set", "coefficients", "nondimensional"):
        if key not in doc:
            raise InputError(f"{where}: missing field '{key}'")
    for key in ("ship", "set"):
        if not isinstance(doc[key], str) or len(doc[key]) > 4096:
            raise InputError(f"{where}: field '{key}' must be a string, got {shorten(repr(doc[key]))}")
    coeffs = doc["coefficients"]
    if not isinstance(coeffs, dict) or not coeffs:
        raise InputError(f"{where}: field 'coefficients' must be a non-empty object {{name: value}}")
    for name, val in coeffs.items():
        try:
            parse_term(name)
        except InputError as e:
            raise InputError(f"{where}: field 'coefficients': {e}") from None
        if not _finite_number(val):
            raise InputError(f"{where}: coefficient {shorten(repr(name))} must be a finite number, got "
                             f"{shorten(repr(val))}")
    try:
        TermSet.from_names(list(coeffs), name=str(doc["set"]))  # rejects duplicate products, too many terms
    except InputError as e:
        raise InputError(f"{where}: field 'coefficients': {e}") from None
    nd = doc["nondimensional"]
    if not isinstance(nd, dict) or set(nd) != set(coeffs):
        raise InputError(f"{where}: field 'nondimensional' must have the same names as 'coefficients'")
    for name, val in nd.items():
        if not _finite_number(val):
            raise InputError(f"{where}: field 'nondimensional': {shorten(repr(name))} must be a finite number, "
                             f"got {shorten(repr(val))}")
    for key in ("diagnostics", "settings", "provenance"):
        if not isinstance(doc.get(key, {}), dict):
            raise InputError(f"{where}: field '{key}' must be a JSON object")
    diag = doc.get("diagnostics", {})
    unknown = [k for k in diag if k not in ("X", "Y", "N")]
    if unknown:
        raise InputError(f"{where}: field 'diagnostics' has the unknown equation {shorten(repr(unknown[0]))}")
    try:
        eqs = tuple(_eq_from_dict(eq, diag[eq]) for eq in ("X", "Y", "N") if eq in diag)
    except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as e:
        raise InputError(f"{where}: field 'diagnostics' is malformed ({shorten(str(e), 80)})") from None
    st = doc.get("settings", {})
    try:
        for key in ("rank", "rcond_eq"):
            if not isinstance(st.get(key, {}), dict):
                raise TypeError(f"'{key}' must be an object {{X|Y|N: value}}")
        settings = FitSettings(**{k: v for k, v in st.items() if k not in ("rank", "rcond_eq")},
                               rank=tuple(st.get("rank", {}).items()),
                               rcond_eq=tuple((k, float(v)) for k, v in st.get("rcond_eq", {}).items())).validated()
    except InputError as e:
        raise InputError(f"{where}: field 'settings': {e}") from None
    except (TypeError, ValueError, AttributeError, OverflowError, KeyError) as e:
        raise InputError(f"{where}: field 'settings': {shorten(str(e), 120)}") from None
    prov = tuple((k, _tuplify(v)) for k, v in doc.get("provenance", {}).items())
    xg = doc.get("xg", True)
    if not isinstance(xg, bool):
        raise InputError(f"{where}: field 'xg' must be true or false")
    factors = doc.get("factors", {})
    if not isinstance(factors, dict):
        raise InputError(f"{where}: field 'factors' must be a JSON object {{name: value}}")
    factors = check_factors(factors, f"{where}: field 'factors'")
    ensemble = None
    if "ensemble" in doc:                    # optional: a bootstrap ensemble (engine/ensemble.py)
        from ..ensemble import record_from_doc

        ensemble = record_from_doc(doc["ensemble"], where, coeffs)
    return FitResult(ensemble=ensemble, factors=factors, ship=doc["ship"], set_name=doc["set"], names=tuple(coeffs),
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
    """A coefficient file (a regular file within ``limits.FILE_LIMITS['coefficient_bytes']``)."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    return from_dict(read_json(path, "coefficient file", kind="coefficient_bytes"), where=str(path))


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
