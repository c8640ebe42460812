"""Ship parameters packed for the simulation kernel, by field name.

`SHIP_PARAMS` (class ``ShipParams_<layout hash>``) is a namedtuple generated from the fields of the
`Ship` dataclasses (particulars, mass, propeller, rudder, hull) plus the derived yaw inertia about
midship ``I_z``.  The kernel reads ``p.L_pp``, ``p.f_alpha`` ... by name (numba compiles a
namedtuple attribute to a fixed offset), so there are no hand-kept positions, and a field added to
a dataclass appears here by itself (tests/test_kernel_parity.py checks that the kernel reads every
field or says why not).
"""
from __future__ import annotations

import functools
import hashlib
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

# The class name carries a hash of the field layout.  numba caches compiled code on disk keyed by the
# types of the arguments and compiles attribute access to fixed offsets, so a changed field order
# must give a *new* type (a cache miss and a recompile), never old code reading the wrong fields.
LAYOUT = hashlib.sha1(",".join(FIELDS).encode()).hexdigest()[:12]
SHIP_PARAMS = namedtuple(f"ShipParams_{LAYOUT}", FIELDS, module=__name__)
globals()[SHIP_PARAMS.__name__] = SHIP_PARAMS      # picklable by reference (numba's cache index)


def __getattr__(name: str):
    """A cache index written for another field layout (an older or newer shipid) names a type that
    is not here: give it a fresh class that matches nothing, so numba recompiles instead of failing
    to read its cache (or, worse, matching it)."""
    if name.startswith("ShipParams"):
        return type(name, (tuple,), {"__module__": __name__})
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@functools.lru_cache(maxsize=64)
def pack_ship(ship: Ship) -> "SHIP_PARAMS":
    """The ship's parameters by field name, as floats (a missing [hull] section packs as zeros: the
    MMG hull is then refused before it could be used)."""
    vals = {}
    for sec, name in _SHIP_FIELDS:
        obj = getattr(ship, sec)
        val = getattr(obj, name) if obj is not None else 0.0
        vals[name] = float("nan") if val is None else float(val)     # an optional field not given
    for name, f in DERIVED.items():
        vals[name] = float(f(ship))
    return SHIP_PARAMS(**vals)
