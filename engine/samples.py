"""The sample tracks shipped in sample_tracks/: KVLCC2 full scale at 15.5 kn, regenerable by
`shipid samples` (deterministic: fixed-step RK4, no randomness)."""
from __future__ import annotations

from importlib import resources
from pathlib import Path

from .errors import InputError
from .io.manifest import MANIFEST_NAME, manifest_text
from .io.output import write_files
from .io.shipid_csv import track_files
from .ship import load_ship
from .sim import Acceleration, TurningCircle, ZigZag, simulate
from .track import Track

SAMPLES = (
    ("acceleration", Acceleration(), "straight acceleration from 7.97/2 m/s, rps step to the 15.5 kn trim"),
    ("zigzag_10_10_starboard", ZigZag(10, first="starboard"), "10/10 zig-zag, first rudder to starboard"),
    ("zigzag_10_10_port", ZigZag(10, first="port"), "10/10 zig-zag, first rudder to port"),
    ("zigzag_20_20_starboard", ZigZag(20, first="starboard"), "20/20 zig-zag, first rudder to starboard"),
    ("zigzag_20_20_port", ZigZag(20, first="port"), "20/20 zig-zag, first rudder to port"),
    ("turning_35_starboard", TurningCircle(35, "starboard"), "35 deg turning circle to starboard, 720 deg"),
    ("turning_35_port", TurningCircle(35, "port"), "35 deg turning circle to port, 720 deg"),
)

SAMPLE_DT = 0.5     # s, integration step
SAMPLE_EVERY = 2    # write every 2nd step: 1 s sampling in the files


def sample_tracks_dir() -> Path:
    """The folder of the sample tracks installed with shipid (package data ``shipid.sample_tracks``)."""
    return Path(str(resources.files("shipid.sample_tracks")))


def sample_tracks(ship_name: str = "kvlcc2") -> list[Track]:
    ship = load_ship(ship_name)
    out = []
    for name, man, desc in SAMPLES:
        res = simulate(ship, man, dt=SAMPLE_DT, name=name)
        df = res.track.data.iloc[::SAMPLE_EVERY].reset_index(drop=True)
        meta = res.track.meta
        meta = type(meta)(**{**meta.__dict__, "source": f"{meta.source}; every {SAMPLE_EVERY}nd step; {desc}"})
        out.append(Track(df, meta))
    return out


def write_samples(directory, ship_name: str = "kvlcc2", overwrite: bool = False,
                  flag: str = "overwrite=True") -> list[Path]:
    """Write the sample tracks and their manifest into `directory` (created), all or none: every
    target is checked before anything is written, so an existing set is never half replaced."""
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise InputError(f"{directory}: is not a folder")
    tracks = sample_tracks(ship_name)
    items = [item for t in tracks for item in track_files(t, directory / f"{t.name}.csv")]
    items.append((directory / MANIFEST_NAME, manifest_text(directory, tracks, f"{ship_name} reference tracks (MMG "
                  f"model, RK4 dt = {SAMPLE_DT} s), regenerate with `shipid samples`")))
    directory.mkdir(parents=True, exist_ok=True)
    write_files(items, overwrite, flag)
    return [directory / f"{t.name}.csv" for t in tracks]
