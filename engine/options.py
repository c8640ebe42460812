"""Options defined once: a settings dataclass declares each field with `option(...)` -- its default,
help (with unit), allowed choices or suggested values, and how the command line spells and parses
it.  The CLI (engine/cli.py) builds its arguments from these declarations and the dashboard takes
its choices, labels and hints from them, so the three cannot drift apart (tests/test_options.py).
"""
from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields
from typing import Any, Callable

from .errors import InputError


@dataclass(frozen=True)
class Option:
    """How one settings field is presented: help text, choices, command-line flag and parser."""
    help: str                                  # one line, with unit
    choices: tuple = ()                        # the only allowed values (validated), in display order
    labels: tuple = ()                         # display labels of the choices (same order); default the values
    examples: tuple = ()                       # suggested values of a free-form option (e.g. filters)
    cli: str | None = None                     # command-line flag, e.g. '--h'; None: not on the CLI
    metavar: str | None = None
    parse: Callable[[str], dict] | None = None  # text -> {field: value}; default: the field's own type

    def label(self, value) -> str:
        return dict(zip(self.choices, self.labels or self.choices)).get(value, str(value))

    def value_of(self, label: str):
        """The choice whose label (or value) is `label`."""
        for v, lab in zip(self.choices, self.labels or self.choices):
            if label in (lab, v):
                return v
        raise InputError(f"'{label}' is not one of {', '.join(map(str, self.labels or self.choices))}")


def option(default: Any, **kw) -> Any:
    """A dataclass field with its `Option` (help, choices, CLI spelling) in the field metadata."""
    return field(default=default, metadata={"option": Option(**kw)})


def options(cls) -> dict[str, tuple[Any, Option]]:
    """name -> (default, Option) of every field of a settings dataclass declared with `option`."""
    out = {}
    for f in fields(cls):
        opt = f.metadata.get("option")
        if opt is not None:
            out[f.name] = (None if f.default is MISSING else f.default, opt)
    return out


def option_of(cls, name: str) -> Option:
    return options(cls)[name][1]


def check_choice(cls, name: str, value) -> None:
    """InputError naming the option unless `value` is one of its choices."""
    opt = option_of(cls, name)
    if opt.choices and value not in opt.choices:
        raise InputError(f"{name} must be one of {', '.join(map(str, opt.choices))}, got {value!r}")


def parse_number(text: str, what: str, *, positive: bool = False, nonneg: bool = False) -> float:
    """A finite decimal number written in ASCII ('1e-6', '0.25'); InputError naming `what` otherwise
    (Python's float() would also take '1_000', non-ASCII digits and 'nan')."""
    s = str(text).strip()
    ok = s.isascii() and "_" not in s and s.lower().lstrip("+-") not in ("nan", "inf", "infinity")
    try:
        val = float(s) if ok else math.nan
    except ValueError:
        val = math.nan
    if not math.isfinite(val):
        raise InputError(f"{what}: expected a finite number, got '{text}'")
    if positive and not val > 0:
        raise InputError(f"{what}: must be > 0, got {text}")
    if nonneg and val < 0:
        raise InputError(f"{what}: must be >= 0, got {text}")
    return val


def parse_int(text: str, what: str, *, nonneg: bool = True) -> int:
    s = str(text).strip()
    if not (s.isascii() and s.lstrip("+-").isdigit()):
        raise InputError(f"{what}: expected a whole number, got '{text}'")
    val = int(s)
    if nonneg and val < 0:
        raise InputError(f"{what}: must be >= 0, got {text}")
    return val
