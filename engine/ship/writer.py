"""Writing a ship file: a ship-file document (`files.ship_document`) as TOML text that
`files.load_ship` reads back to the same `Ship`.

Only what ship files hold is written: top-level strings and numbers, then one table per section
([particulars], [mass], ...) of strings and numbers ([envelope]: arrays of two numbers).  Floats
are written with Python's shortest round-trip representation (valid TOML: ``0.022``, ``1e-05``,
``3.20415e+08``), so reading the text gives the same float bits; strings are TOML basic strings
(JSON escapes are a subset of TOML's).
"""
from __future__ import annotations

import json
import math

from ..errors import InputError

#: section order of a ship file (docs/mmg_model.md#ship-files)
SECTIONS = ("particulars", "mass", "propeller", "rudder", "hull", "operation", "envelope")


def _value(v, where: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise InputError(f"ship file: {where} is not a finite number ({v})")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        return "[" + ", ".join(_value(float(x), where) for x in v) + "]"     # [envelope] ranges
    raise InputError(f"ship file: {where} has a value of type {type(v).__name__}, not a number or text")


def _key(k: str) -> str:
    if not k or not all(c.isascii() and (c.isalnum() or c in "_-") for c in k):
        raise InputError(f"ship file: field name {k!r} is not a bare TOML key")
    return k


def to_toml(doc: dict, header: str = "") -> str:
    """TOML text of a ship-file document; `header` lines are written first as ``#`` comments."""
    lines = [("# " + h).rstrip() for h in header.splitlines()] if header else []
    tables = [k for k in doc if isinstance(doc[k], dict)]
    for k, v in doc.items():
        if not isinstance(v, dict):
            lines.append(f"{_key(k)} = {_value(v, k)}")
    for sec in [s for s in SECTIONS if s in tables] + [s for s in tables if s not in SECTIONS]:
        lines.append("")
        lines.append(f"[{_key(sec)}]")
        for k, v in doc[sec].items():
            lines.append(f"{_key(k)} = {_value(v, f'[{sec}] {k}')}")
    return "\n".join(lines) + "\n"
