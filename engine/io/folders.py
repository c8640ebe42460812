"""Folders of tracks: the files a ``manifest.json`` lists, or else every track file found.

Without a manifest a folder may mix formats and hold other files (a data README, an open-water
table, a report PDF): shipid CSVs (their header has ``t_s``), SIMMAN 2008 HSVA/MARIN ``.dat`` files
(recognised by name or first line) and, with a column mapping, delimited logs are read; every other
file is skipped with a notice (`ShipidWarning`) that says why.  A file that *is* a track but is
broken is an error, never skipped.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import InputError, warn
from ..track import Track
from .dispatch import detect_format, load_track
from .limits import read_head
from .location import fail as _fail
from .manifest import MANIFEST_NAME, read_manifest
from .shipid_csv import SIDECAR_SUFFIX

#: suffixes looked at in a folder without a manifest (others are not tracks: no notice)
TRACK_SUFFIXES = (".csv", ".dat", ".txt", ".tsv", ".log")


def _first_line(path: Path) -> str:
    return read_head(path, 4096).split(b"\n", 1)[0].decode("latin-1")      # regular files only


def classify(path, mapping=None) -> tuple[str | None, str]:
    """(format, why): the loader for a file in a track folder, or None and the reason to skip it."""
    path = Path(path)
    try:
        fmt = detect_format(path)
    except InputError:
        fmt = None
    if fmt in ("simman-hsva", "simman-marin"):
        return fmt, ""
    if mapping is not None:
        return "mapped", ""
    if path.suffix.lower() == ".csv":
        head = [c.strip().lstrip("\ufeff") for c in _first_line(path).split(",")]
        if "t_s" in head:
            return "shipid", ""
        return None, "not a shipid track (its header has no t_s column); a log of another layout needs a column mapping"
    return None, "not a track format shipid recognises (shipid CSV, SIMMAN 2008 HSVA/MARIN; others need a column mapping)"


def tracks_in_dir(directory, format: str = "auto", mapping=None) -> list[Track]:
    """All tracks of a folder: the files listed in ``manifest.json`` in its order, or else every
    track file (`classify`) sorted by name, the others skipped with a notice.  Track names must be
    unique.  format/mapping: as `load_track` (a mapping applies to the files that are not SIMMAN)."""
    directory = Path(directory)
    if not directory.is_dir():
        _fail(directory, "track directory not found" if not directory.exists() else "is not a directory")
    manifest = read_manifest(directory)
    jobs = []
    if manifest is not None:
        for f in manifest["files"]:
            p = directory / f
            if not p.is_file():
                _fail(directory / MANIFEST_NAME, f"lists '{f}', which does not exist in {directory}")
            jobs.append((p, format))
    else:
        skipped = []
        for p in sorted(directory.iterdir()):
            if not p.is_file() or p.name.startswith(".") or p.name.endswith(SIDECAR_SUFFIX) \
                    or p.suffix.lower() not in TRACK_SUFFIXES:
                continue
            fmt, why = (format, "") if format not in (None, "auto") else classify(p, mapping)
            if fmt is None:
                skipped.append(p.name)
                warn(f"{p}: skipped: {why}")
                continue
            jobs.append((p, fmt))
        if not jobs:
            extra = f" (skipped: {', '.join(skipped)})" if skipped else ""
            _fail(directory, "contains no track files: shipid *.csv, SIMMAN 2008 *.dat, or logs with a column "
                  f"mapping{extra}")
    tracks, names = [], {}
    for p, fmt in jobs:
        tr = load_track(p, format=fmt, mapping=mapping if fmt == "mapped" else None)
        if tr.name in names:
            _fail(p, f"track name '{tr.name}' is also used by {names[tr.name]}; names must be unique")
        names[tr.name] = p.name
        tracks.append(tr)
    return tracks


def expand_track_paths(paths, format: str = "auto", mapping=None) -> list[Track]:
    """Tracks from a mix of files and folders (each folder as `tracks_in_dir`)."""
    out = []
    for p in paths:
        if Path(p).is_dir():
            out.extend(tracks_in_dir(p, format=format, mapping=mapping))
        else:
            out.append(load_track(p, format=format, mapping=mapping))
    return out
