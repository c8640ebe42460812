"""Which loader reads a file: detection of the format from the file name and first line, and
`load_track` for any supported format."""
from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from ..track import Track
from .limits import read_head
from .location import fail as _fail
from .mapped import ColumnMapping, load_mapped
from .shipid_csv import read_track
from .simman import HSVA_RE as _HSVA_RE
from .simman import MARIN_RE as _MARIN_RE
from .simman_hsva import load_hsva
from .simman_marin import load_marin

#: track file formats (``auto`` detects the others)
FORMATS = ("auto", "shipid", "simman-hsva", "simman-marin", "mapped")


def detect_format(path) -> str:
    """'simman-hsva', 'simman-marin' or 'shipid' from the file name and first line; InputError if
    the evidence is missing or contradictory."""
    path = Path(path)
    head = read_head(path, 256).split(b"\n", 1)[0].decode("latin-1").strip().upper()   # regular files only
    stem = path.stem.upper()
    by_name = ("simman-hsva" if stem.startswith("HSVA") and _HSVA_RE.search(path.stem) else
               "simman-marin" if stem.startswith("MARIN") and _MARIN_RE.search(path.stem) else None)
    by_head = ("simman-hsva" if head.startswith("HSVA") else
               "simman-marin" if head.startswith("MARIN") else None)
    if by_name and by_head and by_name != by_head:
        _fail(path, f"ambiguous format: the file name says {by_name} but the first line says "
              f"{by_head}; pass the format explicitly")
    if by_name or by_head:
        return by_name or by_head
    if path.suffix.lower() == ".csv":
        return "shipid"
    _fail(path, "cannot tell the file format (not a shipid .csv, no HSVA/MARIN header); pass "
          f"format= one of {', '.join(FORMATS[1:])} (with a column mapping for 'mapped')")


def load_track(path, format: str = "auto", mapping=None, **kw) -> Track:
    """Load any supported track file.

    format: 'auto' (a mapping given -> 'mapped'; HSVA/MARIN recognised by file name or first line;
    '.csv' -> our own format), 'shipid' (`read_track`), 'simman-hsva', 'simman-marin',
    'mapped' (needs ``mapping``: a ColumnMapping or the path of its JSON file).  Extra keyword
    arguments go to the specific loader (e.g. max_gap_s for HSVA, recon_window_s for MARIN)."""
    fmt = (format or "auto").lower()
    if fmt not in FORMATS:
        raise InputError(f"unknown track format {format!r}; use one of {', '.join(FORMATS)}")
    if fmt == "auto":
        fmt = "mapped" if mapping is not None else detect_format(path)
    if fmt == "mapped":
        if mapping is None:
            raise InputError(f"{path}: format 'mapped' needs a column mapping (JSON file)")
        if isinstance(mapping, (str, Path)):
            mapping = ColumnMapping.from_json(mapping)
        return _with_path(load_mapped(path, mapping), path)
    if fmt == "simman-hsva":
        return _with_path(load_hsva(path, **kw), path)
    if fmt == "simman-marin":
        return _with_path(load_marin(path, **kw), path)
    return _with_path(read_track(path, **kw), path)




def _with_path(track: Track, path) -> Track:
    from dataclasses import replace

    return replace(track, path=str(Path(path).resolve()))
