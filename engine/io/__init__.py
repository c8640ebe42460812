"""Reading and writing files: one module per track format (`shipid_csv`, `simman_hsva`,
`simman_marin`, `mapped`), directories (`manifest`, `folders`), coefficient sets (`coeffile`), one
error-location helper (`location`) and one encoding policy (`text`).

Every loader returns a :class:`~shipid.engine.track.Track` in the engine's conventions (docs/measured_data.md#loader-contract): SI
columns of ``engine/columns.py``, x north, y east, psi clockwise from north, **rudder positive to
starboard** (sources with the opposite sign are negated here and ``meta.rudder_sign`` records the
source's convention), on a **uniform time base**.  Bad input raises :class:`InputError` naming the
file, the line (1-based line number in the file) and the column.
"""
from __future__ import annotations

from .dispatch import FORMATS, detect_format, load_track
from .folders import expand_track_paths, tracks_in_dir
from .manifest import read_manifest, write_manifest
from .mapped import ColumnMapping, ColumnSpec, latlon_to_local, load_mapped, load_mapped_segments
from .shipid_csv import read_track, sidecar_path, write_track
from .simman import SIMMAN_SCALE, parse_simman_name, quantum_3sig
from .simman_hsva import load_hsva
from .simman_marin import load_marin

__all__ = ["FORMATS", "detect_format", "load_track", "read_track", "write_track", "sidecar_path",
           "read_manifest", "tracks_in_dir", "expand_track_paths", "write_manifest", "ColumnMapping", "ColumnSpec", "load_mapped",
           "load_mapped_segments", "latlon_to_local", "load_hsva", "load_marin", "SIMMAN_SCALE",
           "parse_simman_name", "quantum_3sig"]
