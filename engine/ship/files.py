"""Ship files: TOML presets (package data in engine/ship/presets/) or a user's file, validated into
a `Ship`; every problem names the file, section and field."""
from __future__ import annotations

import math
import threading
from dataclasses import fields, replace
from importlib import resources
from pathlib import Path

import tomllib

from ..errors import InputError
from .params import HullMMG, Mass, Particulars, Propeller, Rudder, Ship
from .scaling import froude_scale
from .schema import field_of, fields_of


def _presets():
    """The folder of bundled presets (a Traversable: works from a wheel or a checkout)."""
    return resources.files(__package__) / "presets"


def _section(doc: dict, key: str, where: str) -> dict:
    sec = doc.get(key)
    if not isinstance(sec, dict):
        raise InputError(f"{where}: missing section [{key}]")
    return sec


def _number(sec: dict, key: str, where: str, *, positive=False, nonneg=False, default=None) -> float:
    if key not in sec:
        if default is not None:
            return float(default)
        raise InputError(f"{where}: missing field '{key}'")
    val = sec[key]
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
        raise InputError(f"{where}: field '{key}' must be a finite number, got {val!r}")
    if positive and val <= 0:
        raise InputError(f"{where}: field '{key}' must be > 0, got {val!r}")
    if nonneg and val < 0:
        raise InputError(f"{where}: field '{key}' must be >= 0, got {val!r}")
    return float(val)


def _check_unknown(sec: dict, allowed: set, where: str) -> None:
    unknown = sorted(set(sec) - allowed)
    if unknown:
        raise InputError(f"{where}: unknown field(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")


def _checked(sec: dict, key: str, where: str, section: str, default=None) -> float:
    """A number of the ship file, checked as the schema says (engine/ship/schema.py)."""
    check = field_of(section, key).check
    val = _number(sec, key, where, positive=check in ("positive", "angle"), nonneg=check == "nonneg", default=default)
    if check == "fraction" and not 0 <= val < 1:
        raise InputError(f"{where}: field '{key}' must lie in [0, 1), got {val!r}")
    if check == "angle" and val > 90:
        raise InputError(f"{where}: field '{key}' must be <= 90, got {val}")
    return val


def ship_from_dict(doc: dict, where: str = "ship") -> Ship:
    """Build and validate a Ship from a parsed TOML document: the fields of engine/ship/schema.py
    (see engine/ship/presets/kvlcc2.toml); every problem names the file, section and field."""
    if not isinstance(doc, dict):
        raise InputError(f"{where}: a ship file is a TOML document of sections")
    top = {f.key for f in fields_of("")}
    if "base" in doc:
        base = load_ship(str(doc["base"]))
        _check_unknown(doc, top, where)
        lam = _checked(doc, "scale", where, "")
        rho = _checked(doc, "rho", where, "", default=base.particulars.rho)
        ship = froude_scale(base, lam / base.scale, rho=rho)
        # approach speed: the Froude-scaled base speed unless the file gives one (m/s at this scale)
        U0 = _checked(doc, "approach_speed", where, "", default=ship.approach_speed)
        return replace(ship, name=str(doc.get("name", ship.name)),
                       description=str(doc.get("description", ship.description)), scale=lam, approach_speed=U0)

    sections = {"particulars", "mass", "propeller", "rudder", "hull", "operation", "envelope"}
    _check_unknown(doc, (top - {"base", "rho", "approach_speed"}) | sections, where)

    def read(key, names, optional=()):
        sec = _section(doc, key, where)
        _check_unknown(sec, {f.key for f in fields_of(key)}, f"{where} [{key}]")
        return {n: _checked(sec, n, f"{where} [{key}]", key) for n in names if n in sec or n not in optional}

    part = Particulars(**read("particulars", [f.name for f in fields(Particulars)], optional=("C_b",)))
    msec = _section(doc, "mass", where)
    _check_unknown(msec, {f.key for f in fields_of("mass")}, f"{where} [mass]")
    w = f"{where} [mass]"
    m = _checked(msec, "m", w, "mass", default=part.rho * part.displacement)
    if "I_zG" in msec and "k_zz" in msec:
        raise InputError(f"{w}: give either 'k_zz' or 'I_zG', not both")
    if "I_zG" in msec:
        I_zG = _checked(msec, "I_zG", w, "mass")
    elif "k_zz" in msec:
        I_zG = m * (_checked(msec, "k_zz", w, "mass") * part.L_pp) ** 2
    else:
        raise InputError(f"{w}: missing field 'k_zz' (yaw radius of gyration / L_pp) or 'I_zG' (kg m^2)")
    q = 0.5 * part.rho * part.L_pp ** 2 * part.d
    mass = Mass(m=m, I_zG=I_zG, m_x=_checked(msec, "m_x", w, "mass") * q, m_y=_checked(msec, "m_y", w, "mass") * q,
                J_z=_checked(msec, "J_z", w, "mass") * q * part.L_pp ** 2)
    prop = Propeller(**read("propeller", [f.name for f in fields(Propeller)]))
    rsec = read("rudder", [f.name for f in fields(Rudder) if f.name not in ("rate", "max_angle")]
                + ["rate_deg_s", "max_deg"])
    rate, max_deg = rsec.pop("rate_deg_s"), rsec.pop("max_deg")
    rudder = Rudder(**rsec, rate=math.radians(rate), max_angle=math.radians(max_deg))
    hull = HullMMG(**read("hull", [f.name for f in fields(HullMMG)])) if "hull" in doc else None
    op = _section(doc, "operation", where)
    _check_unknown(op, {f.key for f in fields_of("operation")}, f"{where} [operation]")
    U0 = _checked(op, "approach_speed", f"{where} [operation]", "operation")
    env = _envelope(doc["envelope"], f"{where} [envelope]") if "envelope" in doc else ()
    return Ship(name=str(doc.get("name", "ship")), description=str(doc.get("description", "")),
                scale=_checked(doc, "scale", where, "", default=1.0), particulars=part,
                mass=mass, propeller=prop, rudder=rudder, hull=hull, approach_speed=U0, envelope=env)


def _envelope(sec, where: str) -> tuple:
    """((quantity, (low, high)), ...) of an [envelope] section: each field two finite numbers, low <= high."""
    if not isinstance(sec, dict):
        raise InputError(f"{where}: must be a section of [low, high] pairs")
    _check_unknown(sec, {f.key for f in fields_of("envelope")}, where)
    out = []
    for f in fields_of("envelope"):
        if f.key not in sec:
            continue
        val = sec[f.key]
        ok = (isinstance(val, list) and len(val) == 2
              and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in val))
        if not ok or val[0] > val[1]:
            raise InputError(f"{where}: field '{f.key}' must be [low, high], two finite numbers with low <= high, "
                             f"got {str(val)[:60]}")
        out.append((f.key, (float(val[0]), float(val[1]))))
    return tuple(out)


def available_ships() -> list[str]:
    """Names of the bundled ship presets."""
    return sorted(p.name[:-5] for p in _presets().iterdir() if p.name.endswith(".toml"))


def preset_toml(name: str) -> str:
    """The TOML text of a bundled preset (a starting point for a ship file of your own)."""
    res = _presets() / f"{name}.toml"
    if "/" in name or not res.is_file():
        raise InputError(f"unknown ship preset '{name}'; presets: {', '.join(available_ships())}")
    return res.read_text(encoding="utf-8")


_BASE_CHAIN = threading.local()       # ship files being read: a 'base' that refers back is an error
_MAX_BASE_DEPTH = 8


def _check_toml_limits(doc, where: str) -> None:
    """Input limits on a parsed ship file (io.limits.FILE_LIMITS): nesting depth and digits per
    integer (Python's int -> float conversion of a longer one overflows)."""
    from ..io.limits import limit

    nmax, dmax = limit("number_chars"), limit("json_depth")
    stack = [(doc, 1)]
    while stack:
        o, depth = stack.pop()
        if depth > dmax:
            raise InputError(f"{where}: nests tables or arrays deeper than the limit of {dmax} levels")
        if isinstance(o, dict):
            stack.extend((v, depth + 1) for v in o.values())
        elif isinstance(o, list):
            stack.extend((v, depth + 1) for v in o)
        elif isinstance(o, int) and not isinstance(o, bool) and abs(o) >= 10 ** nmax:
            raise InputError(f"{where}: an integer of more than {nmax} digits; numbers must be at most "
                             f"{nmax} characters")


def load_ship(name_or_path: str) -> Ship:
    """Load a preset by name (engine/ship/presets/NAME.toml) or a TOML file by path (a regular file
    of at most 1 MB, io.limits.FILE_LIMITS['toml_bytes'])."""
    chain = getattr(_BASE_CHAIN, "files", None)
    if chain is None:
        chain = _BASE_CHAIN.files = []
    key = str(Path(name_or_path).resolve()) if str(name_or_path).endswith(".toml") else str(name_or_path)
    if key in chain or len(chain) >= _MAX_BASE_DEPTH:
        raise InputError(f"{name_or_path}: ship files refer to each other through 'base' in a loop "
                         f"({' -> '.join(Path(c).name for c in chain + [key])})" if key in chain else
                         f"{name_or_path}: more than {_MAX_BASE_DEPTH} ship files chained through 'base'")
    chain.append(key)
    try:
        return _load_ship(name_or_path)
    finally:
        chain.pop()


def _load_ship(name_or_path: str) -> Ship:
    path = Path(name_or_path)
    if path.suffix == ".toml" and path.exists():
        from ..io.text import read_text  # the one encoding policy (strict UTF-8, errors located)

        where = str(path.name)
        text = read_text(path, "utf-8", kind="toml_bytes")
    else:
        res = _presets() / f"{name_or_path}.toml"
        if "/" in str(name_or_path) or not res.is_file():
            raise InputError(f"unknown ship '{name_or_path}'; presets: {', '.join(available_ships())}"
                             " (or give a path to a .toml file)")
        where, text = res.name, res.read_text(encoding="utf-8")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{where}: not valid TOML: {exc}") from None
    except ValueError as exc:          # e.g. an integer of more than 4300 digits
        what = ("an integer of more than 4300 digits (numbers must be at most 64 characters)"
                if "digits" in str(exc) else " ".join(str(exc).split())[:120])
        raise InputError(f"{where}: not valid TOML: {what}") from None
    except RecursionError:
        raise InputError(f"{where}: nests arrays or tables too deeply to be a ship file") from None
    _check_toml_limits(doc, where)
    source = str(path.resolve()) if path.suffix == ".toml" and path.exists() else f"preset:{name_or_path}"
    return replace(ship_from_dict(doc, where=where), source=source)


def ship_document(ship: Ship) -> dict:
    """The ship as a ship-file document (the layout `ship_from_dict` reads): coefficient files
    embed it, so a set fitted for a ship of your own can be predicted without the file."""
    p, m, pr, rd = ship.particulars, ship.mass, ship.propeller, ship.rudder
    q = 0.5 * p.rho * p.L_pp ** 2 * p.d
    part = {f.name: getattr(p, f.name) for f in fields(Particulars) if getattr(p, f.name) is not None}
    doc = {"name": ship.name, "description": ship.description, "scale": ship.scale, "particulars": part,
           "mass": {"m": m.m, "I_zG": m.I_zG, "m_x": m.m_x / q, "m_y": m.m_y / q, "J_z": m.J_z / (q * p.L_pp ** 2)},
           "propeller": {f.name: getattr(pr, f.name) for f in fields(Propeller)},
           "rudder": {**{f.name: getattr(rd, f.name) for f in fields(Rudder) if f.name not in ("rate", "max_angle")},
                      "rate_deg_s": math.degrees(rd.rate), "max_deg": math.degrees(rd.max_angle)},
           "operation": {"approach_speed": ship.approach_speed}}
    if ship.hull is not None:
        doc["hull"] = {f.name: getattr(ship.hull, f.name) for f in fields(HullMMG)}
    if ship.envelope:
        doc["envelope"] = {k: [lo, hi] for k, (lo, hi) in ship.envelope}
    return doc


def check_ship_for_tracks(ship: Ship, tracks, what: str = "track") -> None:
    """Refuse a ship at another scale than a track says it was recorded at (lengths, masses and
    times would all be wrong); warn when a track names another ship at the same scale."""
    from ..errors import warn

    for t in tracks:
        scale = t.meta.scale
        if scale and abs(scale / ship.scale - 1) > 1e-6:
            raise InputError(f"{what} '{t.name}' is at scale 1:{scale:g} but ship '{ship.name}' is at "
                             f"1:{ship.scale:g}: choose a ship of the same scale (--ship), or convert the "
                             f"track (froude_scale_track)")
        if t.meta.ship and t.meta.ship != ship.name and not t.meta.ship.endswith(".toml"):
            warn(f"{what} '{t.name}' was recorded for ship '{t.meta.ship}', using '{ship.name}'")


def _track_ship(track) -> Ship:
    """The ship a track's metadata names: a preset, a ship file (absolute, or relative to the working
    folder or the track's own folder), or the file recorded when the track was simulated."""
    named = track.meta.ship
    cands = []
    recorded = dict(track.meta.extra).get("ship_file")
    if named.endswith(".toml"):
        cands += [Path(named)] + ([Path(track.path).parent / named] if track.path else [])
    elif named in available_ships():
        return load_ship(named)
    if recorded:
        cands.append(Path(str(recorded)))
    if track.path and not named.endswith(".toml"):
        cands.append(Path(track.path).parent / f"{named}.toml")
    for c in cands:
        if c.is_file():
            return load_ship(str(c))
    where = f"track '{track.name}'" + (f" ({track.path})" if track.path else "")
    raise InputError(f"{where} names ship '{named}', which is neither a preset ({', '.join(available_ships())}) nor a "
                     f"ship file found beside it: give the ship (--ship PATH.toml)")


def resolve_ship(spec=None, tracks=(), *, fitted_for: str | None = None, definition: dict | None = None,
                 what: str = "track", check: bool = True) -> Ship:
    """The ship a command works with, checked against its tracks.

    spec: a `Ship`, a preset name or a TOML path; else the ship a coefficient set was fitted for --
    its embedded `definition` (coefficient files carry the ship they were fitted with) or the preset
    named `fitted_for`; else the ship named in the tracks' metadata (all must agree: a preset, or a
    ship file beside the track or recorded when it was simulated); else 'kvlcc2'.  A set fitted for
    another ship (by name) is an error; a ship at another scale than a track is an error
    (`check_ship_for_tracks`; check=False leaves that to the operation that follows, e.g. `fit`,
    which checks itself).
    """
    if isinstance(spec, Ship):
        ship = spec
    elif spec is not None:
        ship = load_ship(str(spec))
    elif fitted_for is not None:
        if definition:
            ship = replace(ship_from_dict(definition, where=f"ship '{fitted_for}' of the coefficient file"),
                           source="coefficient file")
        else:
            ship = load_ship(fitted_for)
    else:
        named = {t.meta.ship for t in tracks if t.meta.ship}
        if len(named) > 1:
            raise InputError(f"the {what}s name different ships ({', '.join(sorted(named))}): give the ship")
        with_ship = [t for t in tracks if t.meta.ship]
        ship = _track_ship(with_ship[0]) if with_ship else load_ship("kvlcc2")
    if fitted_for is not None and ship.name != fitted_for:
        raise InputError(f"the coefficient set was fitted for ship '{fitted_for}', not '{ship.name}': its SI "
                         f"coefficients belong to that ship's size and mass (use that ship or refit)")
    if check:
        check_ship_for_tracks(ship, tracks, what)
    return ship
