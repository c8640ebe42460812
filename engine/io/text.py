"""The one encoding policy for every text format we read.

Text decoding (one strict rule for every format)
    A file is decoded strictly in one declared encoding (HSVA: cp1252, MARIN: latin-1, mapped:
    ``mapping.encoding``, default UTF-8).  Numeric data rows must be pure ASCII: a non-ASCII byte
    in a data row is an error naming line and column.  A UTF-8 file with a stray single-byte
    (cp1252/latin-1) character fails UTF-8 decoding and is reported with line and column; a file
    declared single-byte that contains both valid UTF-8 multi-byte sequences and bytes that are not
    valid UTF-8 is rejected as *mixed encodings*; one that is entirely valid UTF-8 with non-ASCII
    text although declared single-byte is rejected too (its header would read as mojibake).
"""
from __future__ import annotations

import re
from pathlib import Path

from ..errors import InputError
from .location import fail as _fail
from .location import line_col as _line_col

_SINGLE_BYTE = {"cp1252", "windows-1252", "latin-1", "latin1", "iso-8859-1", "iso8859-1",
                "iso-8859-15", "cp1251", "cp850", "cp437"}


def read_file_bytes(path) -> bytes:
    """The bytes of a file; InputError naming the file if it is missing, a directory or unreadable."""
    path = Path(path)
    if not path.exists():
        _fail(path, "file not found")
    if path.is_dir():
        _fail(path, "is a directory, not a track file")
    try:
        return path.read_bytes()
    except OSError as e:
        _fail(path, f"cannot read file: {e.strerror or e}")


def _is_utf8(raw: bytes) -> bool:
    try:
        raw.decode("utf-8")
        return True
    except UnicodeDecodeError:
        return False


def read_lines(path, encoding: str) -> list[str]:
    """Lines of a text file decoded strictly in ``encoding`` (rules in the module docstring)."""
    return read_text(path, encoding).splitlines()


def read_text(path, encoding: str = "utf-8") -> str:
    """A text file decoded strictly in ``encoding`` (a UTF-8 BOM is dropped); the rules of the
    module docstring, errors naming line and column of the offending byte."""
    path = Path(path)
    raw = read_file_bytes(path)
    enc = encoding.lower().replace("_", "-")
    try:
        codecs_name = "utf-8-sig" if enc in ("utf-8", "utf8", "utf-8-sig") else encoding
        text = raw.decode(codecs_name, errors="strict")
    except LookupError:
        raise InputError(f"{path}: unknown encoding {encoding!r}") from None
    except UnicodeDecodeError as e:
        line, col = _line_col(raw, e.start)
        byte = raw[e.start]
        hint = ""
        if codecs_name.startswith("utf-8"):
            hint = (" - the file mixes encodings or is not UTF-8 (byte 0x%02X is a single-byte "
                    "cp1252/latin-1 character); re-save it as UTF-8 or declare its encoding, e.g. "
                    "\"encoding\": \"cp1252\"" % byte)
        _fail(path, f"byte 0x{byte:02X} cannot be decoded as {encoding}{hint}", line=line, col=col)
    if enc in _SINGLE_BYTE and any(b >= 0x80 for b in raw):
        utf8_seq = re.search(rb"[\xc2-\xf4][\x80-\xbf]+", raw)
        if _is_utf8(raw):
            line, col = _line_col(raw, utf8_seq.start()) if utf8_seq else (None, None)
            _fail(path, f"the file is UTF-8 encoded but was declared {encoding}; declare "
                  "encoding 'utf-8'", line=line, col=col)
        if utf8_seq is not None and _has_valid_utf8_seq(raw):
            line, col = _line_col(raw, utf8_seq.start())
            _fail(path, f"mixed encodings: UTF-8 multi-byte text here, but other bytes are not "
                  f"valid UTF-8 (declared {encoding}); re-save the file in one encoding",
                  line=line, col=col)
    return text


def _has_valid_utf8_seq(raw: bytes) -> bool:
    for m in re.finditer(rb"[\xc2-\xdf][\x80-\xbf]|[\xe0-\xef][\x80-\xbf]{2}|[\xf0-\xf4][\x80-\xbf]{3}", raw):
        try:
            m.group().decode("utf-8")
            return True
        except UnicodeDecodeError:
            continue
    return False


def check_ascii(path, line_no: int, text: str):
    """Numbers are ASCII: a non-ASCII character in a numeric data row is an error (line, column)."""
    if text.isascii():
        return
    for j, ch in enumerate(text):
        if ord(ch) > 127:
            _fail(path, f"non-ASCII character {ch!r} (U+{ord(ch):04X}) in a numeric data row",
                  line=line_no, col=j + 1)


def read_json(path, what: str = "file"):
    """A JSON document, read under the same policy (strict UTF-8, BOM dropped); InputError naming the
    file, line and column of a syntax error (or a nesting too deep to be a shipid file)."""
    import json

    text = read_text(path, "utf-8")
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        _fail(path, f"invalid JSON in this {what}: {e.msg}", line=e.lineno, col=e.colno)
    except RecursionError:
        _fail(path, f"this {what} nests JSON too deeply to be a shipid file")
