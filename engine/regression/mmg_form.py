"""The MMG form of a fitted set: its coefficients as the hull derivatives and added masses of a ship
file (docs/identification.md#mmg-form).

A set in the MMG form (the ``mmg`` preset: terms with the speed factors U, /U) is fitted and
simulated with the MMG equations of motion (Yasukawa & Yoshimura 2015 eqs. 4-6) and its primed
values are the MMG hull derivatives of YY2015 eqs. 9-11 (`terms.scale_exponents`: each term is of
degree 2 in the speed).  So it maps one to one onto the ``[hull]`` and ``[mass]`` fields of a ship
file (`MMG_FIELDS`)::

    XUU' = -R0'     Xvv' = X'vv   Xvr' = X'vr   Xrr' = X'rr   (Xvvvv/U/U)' = X'vvvv
    YvU' = Y'v      YrU' = Y'r    (Yvvv/U)' = Y'vvv  (Yvvr/U)' = Y'vvr  (Yvrr/U)' = Y'vrr  (Yrrr/U)' = Y'rrr
    NvU' = N'v ...  (N likewise)
    Xudot' = -m'_x  Yvdot' = -m'_y  Nrdot' = -J'_z

and the ship file written from it (`ship_file_text`) simulates exactly the fitted model: the same
hull forces, mass matrix and coupling terms, the same propeller and rudder (those of the ship the
set was fitted with, with the set's rudder/propeller factors, if any, applied to their fields:
engine/factors.py).  A coefficient the set does not hold is 0 in the fitted model and is written
as 0.  Refused (InputError): a set with a coefficient that has no MMG field (lar35, Yrdot ...), a
fit made with the origin at the CG (``xg=False``: the MMG model is about midship with x_G), a set
fitted for another ship, and fitted added masses of the wrong sign (a ship file holds m_x, m_y,
J_z >= 0).
"""
from __future__ import annotations

import math
from dataclasses import replace

from ..errors import InputError
from ..ship import Ship
from ..ship.files import ship_document, ship_from_dict
from ..ship.writer import to_toml
from .terms import TermSet, is_mmg_form, nondimensional_factor, parse_term

#: coefficient of the mmg preset -> (ship-file section, field, sign): field value = sign * primed value
MMG_FIELDS = {
    "Xudot": ("mass", "m_x", -1.0), "Yvdot": ("mass", "m_y", -1.0), "Nrdot": ("mass", "J_z", -1.0),
    "XUU": ("hull", "R0", -1.0), "Xvv": ("hull", "X_vv", 1.0), "Xvr": ("hull", "X_vr", 1.0),
    "Xrr": ("hull", "X_rr", 1.0), "Xvvvv/U/U": ("hull", "X_vvvv", 1.0),
    "YvU": ("hull", "Y_v", 1.0), "YrU": ("hull", "Y_r", 1.0), "Yvvv/U": ("hull", "Y_vvv", 1.0),
    "Yvvr/U": ("hull", "Y_vvr", 1.0), "Yvrr/U": ("hull", "Y_vrr", 1.0), "Yrrr/U": ("hull", "Y_rrr", 1.0),
    "NvU": ("hull", "N_v", 1.0), "NrU": ("hull", "N_r", 1.0), "Nvvv/U": ("hull", "N_vvv", 1.0),
    "Nvvr/U": ("hull", "N_vvr", 1.0), "Nvrr/U": ("hull", "N_vrr", 1.0), "Nrrr/U": ("hull", "N_rrr", 1.0),
}
_BY_KEY = {parse_term(n).key: (n, f) for n, f in MMG_FIELDS.items()}


def mmg_form_equivalent(ship: Ship) -> dict[str, float]:
    """Primed values of the mmg preset's coefficients that the ship file's MMG model has: exact
    identities (module docstring), not first-order equivalents."""
    if ship.hull is None:
        return {}
    q = ship.half_rho_L2_d
    mass = {"m_x": ship.mass.m_x / q, "m_y": ship.mass.m_y / q, "J_z": ship.mass.J_z / (q * ship.L ** 2)}
    out = {}
    for name, (sec, key, sign) in MMG_FIELDS.items():
        out[name] = sign * (mass[key] if sec == "mass" else getattr(ship.hull, key))
    return out


def check_mappable(names, what: str = "the coefficient set", *, xg: bool = True) -> dict[str, tuple]:
    """{name: (section, field, sign)} for a set that maps one to one onto a ship file's MMG fields;
    InputError naming the coefficients that do not, or for a fit with the origin at the CG
    (xg=False; module docstring)."""
    if not xg:
        raise InputError("the set is fitted with the origin at the CG (--no-xg, x_G = 0), but an MMG ship file is "
                         "written about midship with the CG at x_G: fit with --xg to write a ship file")
    names = list(names.names if isinstance(names, TermSet) else names)
    out, bad = {}, []
    for n in names:
        hit = _BY_KEY.get(parse_term(n).key)
        if hit is None:
            bad.append(n)
        else:
            out[n] = hit[1]
    if bad or not is_mmg_form(names):
        shown = ", ".join(bad[:6]) + (f" and {len(bad) - 6} more" if len(bad) > 6 else "")
        why = (f"{shown} {'has' if len(bad) == 1 else 'have'} no field in an MMG ship file" if bad
               else "it has no term in the speed U, so it is not fitted with the MMG equations of motion")
        raise InputError(f"a ship file can only be written from a set in the MMG form (--set mmg, or a subset of "
                         f"its coefficients {', '.join(MMG_FIELDS)}): in {what}, {why}")
    return out


def ship_document_from_fit(result, ship: Ship, *, name: str | None = None) -> tuple[dict, dict]:
    """(ship-file document, {field: how it was set}) of `ship` with its MMG hull derivatives and added
    masses replaced by the fitted set `result` (a FitResult); InputError where that is not exact."""
    fields = check_mappable(result.names, f"set '{result.set_name}'", xg=result.xg)
    if result.ship != ship.name:
        raise InputError(f"the coefficient set was fitted for ship '{result.ship}', not '{ship.name}': its SI "
                         f"coefficients belong to that ship's size and mass (use that ship or refit)")
    p = ship.particulars
    scales = (p.rho, p.L_pp, p.d, ship.approach_speed)
    factors = tuple(getattr(result, "factors", ()) or ())
    if factors:         # rudder/propeller factors of the set (engine/factors.py): written into the file's fields
        from ..factors import apply_factors

        ship = apply_factors(ship, factors)
    doc = ship_document(ship)
    # the state envelope of the fitted data: `shipid simulate` with this file reports where a run
    # leaves it, as `predict` does with the coefficient set (docs/identification.md#extrapolation)
    env = dict(result.provenance).get("envelope") or {}
    doc.pop("envelope", None)
    if env:
        doc["envelope"] = {k: [float(lo), float(hi)] for k, (lo, hi) in dict(env).items()}
    hull = dict(doc.get("hull") or {})
    fixed = {n for e in result.equations for n, _ in e.fixed}
    how = {}
    for sec, key, _ in MMG_FIELDS.values():
        (hull if sec == "hull" else doc["mass"])[key] = 0.0
        how[key] = "0: not in the fitted set"
    for n, val in result.coefficients:
        sec, key, sign = fields[n]
        value = sign * float(val) * nondimensional_factor(parse_term(n), *scales)
        if sec == "mass" and value < 0:
            raise InputError(f"the fitted {n} = {val:.4g} {'kg m^2' if key == 'J_z' else 'kg'} is positive, i.e. the "
                             f"added {'inertia' if key == 'J_z' else 'mass'} {key}' = {value:.4g} < 0, which a ship "
                             f"file cannot hold: the data do not determine it (see the fit's warnings); fix the "
                             f"added masses (--added-mass prior or ridge) and refit")
        if not math.isfinite(value):
            raise InputError(f"the fitted {n} is not finite")
        (hull if sec == "hull" else doc["mass"])[key] = value
        how[key] = f"{'fixed' if n in fixed else 'fitted'} ({n})"
    doc["hull"] = {k: hull[k] for k in ("R0", "X_vv", "X_vr", "X_rr", "X_vvvv", "Y_v", "Y_r", "Y_vvv", "Y_vvr",
                                        "Y_vrr", "Y_rrr", "N_v", "N_r", "N_vvv", "N_vvr", "N_vrr", "N_rrr")}
    if name is not None:
        doc["name"] = str(name)
    n_tr = len(dict(result.provenance).get("tracks") or ())
    doc["description"] = (f"{ship.description} -- MMG hull derivatives and added masses identified by shipid "
                          f"(set '{result.set_name}', {n_tr} track{'s' if n_tr != 1 else ''})").lstrip(" -")
    return doc, how


def ship_from_fit(result, ship: Ship, *, name: str | None = None) -> Ship:
    """The `Ship` of `ship_document_from_fit`, read back with the ship-file reader (the same checks
    as a file); its MMG model simulates the fitted set exactly (module docstring)."""
    doc, _ = ship_document_from_fit(result, ship, name=name)
    try:
        out = ship_from_dict(doc, where="identified ship")
    except InputError as e:
        raise InputError(f"the fitted set does not make a valid ship file: {e}") from None
    return replace(out, source="")


def _header(result, ship: Ship, how: dict) -> str:
    from ... import __version__

    prov = dict(result.provenance)
    tracks = list(prov.get("tracks") or ())
    shown = ", ".join(tracks[:8]) + (f" and {len(tracks) - 8} more" if len(tracks) > 8 else "")
    lines = [f"Ship file written by shipid {__version__} (shipid fit --ship-out): ship '{ship.name}'",
             f"({ship.source or 'built in Python'}) with its MMG hull derivatives and added masses replaced by the",
             f"fitted coefficient set '{result.set_name}' (MMG form: docs/identification.md#mmg-form).",
             f"tracks: {shown or '(given regression data)'}",
             f"fit: {prov.get('rows')} rows, h = {prov.get('h_s')} s, filter {prov.get('filter')}, solver "
             f"{prov.get('solver')}, ridge {prov.get('ridge_used')}, x_G terms on",
             f"known forces: {prov.get('known_used') or prov.get('known')}",
             f"added masses: {prov.get('added_mass_used') or prov.get('added_mass')}"]
    groups: dict = {}
    for key, what in how.items():
        groups.setdefault(what.split(" ")[0].rstrip(":"), []).append(key)
    for kind in ("fitted", "fixed", "0"):
        if groups.get(kind):
            label = {"fitted": "fitted", "fixed": "fixed (not refitted)", "0": "0 (not in the fitted set)"}[kind]
            lines.append(f"{label}: {', '.join(groups[kind])}")
    factors = tuple(getattr(result, "factors", ()) or ())
    if factors:
        lines.append("rudder/propeller factors of the set applied to [rudder] f_alpha, gamma_R and [propeller] w_P0: "
                     + ", ".join(f"{k} {v:.6g}" for k, v in factors))
    if dict(result.provenance).get("envelope"):
        lines.append("[envelope]: the state envelope of the fitted data; shipid simulate warns where a run leaves it")
    unresolved = sum(len(e.unresolved) for e in result.equations)
    if unresolved:
        lines.append(f"warning: the fit has {unresolved} unresolved direction(s); see its coefficient file")
    return "\n".join(lines)


def ship_file_text(result, ship: Ship, *, name: str | None = None) -> str:
    """The TOML text of the identified ship file, with a comment header saying where it came from.
    Checked before it is returned: it reads back (`files.ship_from_dict`) to `ship_from_fit`."""
    doc, how = ship_document_from_fit(result, ship, name=name)
    text = to_toml(doc, _header(result, ship, how))
    import tomllib

    back = ship_from_dict(tomllib.loads(text), where="identified ship")
    if back != ship_from_fit(result, ship, name=name):       # pragma: no cover - a writer bug
        raise RuntimeError("the written ship file does not read back to the identified ship")
    return text


def write_ship_file(result, ship: Ship, path, *, overwrite: bool = False, flag: str = "overwrite=True",
                    name: str | None = None):
    """Write the identified ship file atomically (refusing an existing file unless `overwrite`)."""
    from ..io.output import write_text

    return write_text(path, ship_file_text(result, ship, name=name), overwrite, flag)
