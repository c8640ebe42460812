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

import math
import re
from pathlib import Path

from ..errors import InputError, warn
from .limits import check_line_lengths, limit, read_limited, show
from .location import fail as _fail
from .location import line_col as _line_col

_SINGLE_BYTE = {"cp1252", "windows-1252", "latin-1", "latin1", "iso-8859-1", "iso8859-1",
                "iso-8859-15", "cp1251", "cp850", "cp437"}


def read_file_bytes(path, kind: str = "track_bytes") -> bytes:
    """The bytes of a regular file within the size limit ``limits.FILE_LIMITS[kind]``; InputError
    naming the file if it is missing, a directory, a FIFO or device, too large or unreadable."""
    return read_limited(Path(path), kind)


def _is_utf8(raw: bytes) -> bool:
    try:
        raw.decode("utf-8")
        return True
    except UnicodeDecodeError:
        return False


_LINE_BREAK = re.compile(r"\r\n|\r|\n")


def split_lines(text: str) -> list[str]:
    """Lines split at CR LF, CR or LF only (as editors number them; ``str.splitlines`` would also
    split at form feeds, U+0085 and U+2028), without a last empty line."""
    lines = _LINE_BREAK.split(text)
    if lines and lines[-1] == "":
        lines.pop()
    return lines


def read_lines(path, encoding: str, kind: str = "track_bytes") -> list[str]:
    """Lines of a text file decoded strictly in ``encoding`` (rules in the module docstring), each
    within the line-length limit."""
    text = read_text(path, encoding, kind)
    lines = split_lines(text)
    check_line_lengths(path, lines)
    warn_unterminated(path, text, len(lines))
    return lines


def warn_unterminated(path, text: str, n_lines: int) -> None:
    """A warning when the last line has no line end: a file cut short at a number boundary cannot
    be told from a complete one, and the missing line end is its only trace
    (docs/measured_data.md#input-limits)."""
    if text and not text.endswith(("\n", "\r")):
        warn(f"{path}: line {n_lines} (the last) has no line end: if the file was cut short, its last "
             "values may be truncated")


def read_text(path, encoding: str = "utf-8", kind: str = "track_bytes") -> str:
    """A text file decoded strictly in ``encoding`` (a UTF-8 BOM is dropped); the rules of the
    module docstring, errors naming line and column of the offending byte.  The file must be a
    regular file within the size limit ``limits.FILE_LIMITS[kind]``."""
    path = Path(path)
    raw = read_file_bytes(path, kind)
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
        if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
            hint = " - the file is UTF-16 encoded; re-save it as UTF-8"
        elif codecs_name.startswith("utf-8"):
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


def _json_depth_check(path, text: str, what: str) -> None:
    """Nesting depth within ``json_depth`` (brackets outside strings), before parsing."""
    lim = limit("json_depth")
    if text.count("[") + text.count("{") <= lim:
        return
    masked = _JSON_STRING.sub(lambda m: "_" * len(m.group()), text)
    depth = 0
    for i, ch in enumerate(masked):
        if ch in "[{":
            depth += 1
            if depth > lim:
                line = text.count("\n", 0, i) + 1
                col = i - (text.rfind("\n", 0, i) + 1) + 1
                _fail(path, f"this {what} nests JSON deeper than the limit of {lim} levels",
                      line=line, col=col)
        elif ch in "]}":
            depth -= 1


_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')


def read_json(path, what: str = "file", kind: str = "json_bytes"):
    """A JSON document, read under the same policy (strict UTF-8, BOM dropped) and the input limits
    (``limits.FILE_LIMITS``: size, nesting depth, characters per number); InputError naming the
    file, line and column of a syntax error.  NaN / Infinity (not JSON), numbers out of the range
    of a double and keys given twice are errors too."""
    import json

    text = read_text(path, "utf-8", kind)
    _json_depth_check(path, text, what)
    nmax = limit("number_chars")

    def where(s):
        i = text.find(s)
        if i < 0:
            return None, None
        return text.count("\n", 0, i) + 1, i - (text.rfind("\n", 0, i) + 1) + 1

    def number(s, conv):
        if len(s) > nmax:
            line, col = where(s)
            _fail(path, f"a number of {len(s)} characters ({s[:24]!r}...) in this {what}, more than "
                  f"the limit of {nmax}", line=line, col=col)
        v = conv(s)
        if isinstance(v, float) and not math.isfinite(v):
            line, col = where(s)
            _fail(path, f"number {show(s)} in this {what} is out of the range of a double",
                  line=line, col=col)
        return v

    def constant(s):
        line, col = where(s)
        _fail(path, f"{s} in this {what} is not valid JSON (write a number, or null)", line=line, col=col)

    def pairs(items):
        out = {}
        for k, v in items:
            if k in out:
                line, col = where(json.dumps(k))
                _fail(path, f"key {show(k)} appears twice in one object of this {what}", line=line, col=col)
            out[k] = v
        return out

    try:
        return json.loads(text, parse_int=lambda s: number(s, int), parse_float=lambda s: number(s, float),
                          parse_constant=constant, object_pairs_hook=pairs)
    except json.JSONDecodeError as e:
        _fail(path, f"invalid JSON in this {what}: {e.msg}", line=e.lineno, col=e.colno)
    except RecursionError:
        _fail(path, f"this {what} nests JSON too deeply to be a shipid file")
