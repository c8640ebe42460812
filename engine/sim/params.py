"""Ship parameters packed for the simulation kernel, by field name.

`ShipParams` is a namedtuple generated from the fields of the `Ship` dataclasses (particulars,
mass, propeller, rudder, hull) plus the derived yaw inertia about midship ``I_z``: the kernel reads
``p.L_pp``, ``p.f_alpha`` ... by name (numba compiles a namedtuple attribute to a fixed offset), so
there are no hand-kept positions, and a field added to a dataclass appears here by itself
(tests/test_kernel_parity.py checks that the kernel reads every field or says why not).
"""
from __future__ import annotations

import functools
from collections import namedtuple
from dataclasses import fields

from ..ship.params import HullMMG, Mass, Particulars, Propeller, Rudder, Ship

#: (Ship attribute, dataclass) whose fields are packed, in this order
SECTIONS = (("particulars", Particulars), ("mass", Mass), ("propeller", Propeller), ("rudder", Rudder),
            ("hull", HullMMG))
#: packed quantities computed from the fields: name -> function of the Ship
DERIVED = {"I_z": lambda ship: ship.I_z}

_SHIP_FIELDS = tuple((sec, f.name) for sec, cls in SECTIONS for f in fields(cls))
FIELDS = tuple(name for _, name in _SHIP_FIELDS) + tuple(DERIVED)
if len(set(FIELDS)) != len(FIELDS):  # pragma: no cover - a dataclass change would be caught at import
    raise RuntimeError(f"ship parameter names are not unique across sections: {FIELDS}")

ShipParams = namedtuple("ShipParams", FIELDS, module=__name__)


@functools.lru_cache(maxsize=64)
def pack_ship(ship: Ship) -> ShipParams:
    """The ship's parameters by field name, as floats (a missing [hull] section packs as zeros: the
    MMG hull is then refused before it could be used)."""
    vals = {}
    for sec, name in _SHIP_FIELDS:
        obj = getattr(ship, sec)
        vals[name] = float(getattr(obj, name)) if obj is not None else 0.0
    for name, f in DERIVED.items():
        vals[name] = float(f(ship))
    return ShipParams(**vals)
