"""The one error-location helper: every file problem is reported as
``<file>: line L (data row R), column C: <what is wrong>``, naming as much as is known."""
from __future__ import annotations

from ..errors import InputError


def where(path, line=None, row=None, col=None) -> str:
    """'file: line 12 (data row 11), column 't_s'' -- the parts that are known.

    line: 1-based line in the file; row: 1-based data row; col: the column as it should be shown
    (a quoted header name, or an index with its meaning such as "3 (y)")."""
    s = str(path)
    if line is not None:
        s += f": line {line}"
        if row is not None:
            s += f" (data row {row})"
    if col is not None:
        s += (", " if line is not None else ": ") + f"column {col}"
    return s


def fail(path, msg, line=None, row=None, col=None):
    """Raise InputError located by `where`."""
    raise InputError(f"{where(path, line, row, col)}: {msg}")


def line_col(raw: bytes, pos: int) -> tuple[int, int]:
    """1-based (line, column) of byte offset `pos` in `raw`."""
    line = raw.count(b"\n", 0, pos) + 1
    start = raw.rfind(b"\n", 0, pos) + 1
    return line, pos - start + 1
