"""Track directories: ``manifest.json`` (the tracks of a folder, in order, with their metadata)."""
from __future__ import annotations

import json
from pathlib import Path

from .. import columns as C
from ..track import Track
from .limits import shorten
from .location import fail as _fail
from .output import write_text
from .shipid_csv import _json_default, _load_json, _meta_to_json, read_track

MANIFEST_SCHEMA = "shipid.manifest/1"
MANIFEST_NAME = "manifest.json"


def read_manifest(directory) -> dict | None:
    """The validated ``manifest.json`` of a track directory, or None if there is none."""
    mpath = Path(directory) / MANIFEST_NAME
    if not mpath.exists():
        return None
    raw = _load_json(mpath)
    if not isinstance(raw, dict):
        _fail(mpath, "must contain a JSON object with fields 'schema', 'description', 'tracks'")
    schema = raw.get("schema", MANIFEST_SCHEMA)
    if schema != MANIFEST_SCHEMA:
        _fail(mpath, f"field 'schema' is {schema!r}; this version reads {MANIFEST_SCHEMA!r}")
    tracks = raw.get("tracks")
    if not isinstance(tracks, list) or not tracks:
        _fail(mpath, "field 'tracks' must be a non-empty list of {\"file\": \"<name>.csv\", ...} entries")
    files = []
    for i, entry in enumerate(tracks):
        f = entry.get("file") if isinstance(entry, dict) else entry
        if not isinstance(f, str) or not f:
            _fail(mpath, f"entry {i + 1} of 'tracks' has no 'file' name")
        if len(f) > 4096 or any(ord(ch) < 32 or ord(ch) == 127 for ch in f):
            _fail(mpath, f"entry {i + 1} of 'tracks': file name {shorten(repr(f))} is longer than 4096 characters "
                  "or holds control characters")
        files.append(f)
    if not isinstance(raw.get("description", ""), str):
        _fail(mpath, "field 'description' must be a string")
    return {"description": raw.get("description", ""), "files": files, "tracks": tracks}


def write_manifest(directory, tracks, description: str, overwrite: bool = False) -> Path:
    """Write ``directory/manifest.json`` listing the track files (in the given order) with their
    metadata.  ``tracks`` holds Track objects (file ``<name>.csv``, as written by
    ``write_track(track, directory / f"{track.name}.csv")``) or CSV file names/paths in
    ``directory``.  Every listed file must exist."""
    directory = Path(directory)
    mpath = directory / MANIFEST_NAME
    for item in tracks:
        if isinstance(item, Track) and not (directory / f"{item.name}.csv").is_file():
            _fail(directory / f"{item.name}.csv", f"track '{item.name}' has not been written to {directory}")
    text = manifest_text(directory, tracks, description)
    directory.mkdir(parents=True, exist_ok=True)
    return write_text(mpath, text, overwrite=overwrite)


def manifest_text(directory, tracks, description: str) -> str:
    """The JSON text of ``directory/manifest.json`` listing `tracks` (Track objects, file
    ``<name>.csv``, or CSV file names/paths in ``directory``, which are read)."""
    directory = Path(directory)
    mpath = directory / MANIFEST_NAME
    entries = []
    for item in tracks:
        if isinstance(item, Track):
            fname = f"{item.name}.csv"
            tr = item
        else:
            p = Path(item)
            p = p if p.is_absolute() or p.parent != Path(".") else directory / p
            try:
                fname = p.resolve().relative_to(directory.resolve()).as_posix()
            except ValueError:
                _fail(p, f"is not inside {directory}")
            tr = read_track(p)
        entry = {"file": fname}
        entry.update({k: v for k, v in _meta_to_json(tr.meta).items() if k != "schema"})
        entry["rows"] = len(tr.data)
        entry["duration_s"] = float(tr.data[C.T].iloc[-1] - tr.data[C.T].iloc[0])
        entries.append(entry)
    files = [e["file"] for e in entries]
    dup = {f for f in files if files.count(f) > 1}
    if dup:
        _fail(mpath, f"file '{sorted(dup)[0]}' listed twice")
    return json.dumps({"schema": MANIFEST_SCHEMA, "description": str(description), "tracks": entries},
                      indent=2, ensure_ascii=False, default=_json_default, allow_nan=False) + "\n"
