"""The track: a time series of a ship's manoeuvre (SI DataFrame, engine/columns.py) plus metadata.

Files are read and written by `engine.io`; this module only holds the data type and the Froude
conversion of a track between scales."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import pandas as pd

from . import columns as C
from .errors import InputError


@dataclass(frozen=True)
class TrackMeta:
    name: str
    ship: str = ""
    scale: float = 1.0            # model scale ratio lambda (1 = full scale, 45.714 = L7 model)
    manoeuvre: str = ""           # e.g. "turning", "zigzag", "acceleration", "schedule", "measured"
    rudder_sign: str = "starboard"  # sign convention of the *source*; inside the engine always starboard-positive
    source: str = ""              # where the data came from (simulator settings, file path, ...)
    extra: tuple = field(default_factory=tuple)  # ((key, value), ...) free-form, e.g. (("rudder_deg", 35),)

    def get(self, key, default=None):
        return dict(self.extra).get(key, default)


@dataclass(frozen=True, repr=False, eq=False)
class Track:
    """A manoeuvre's time series: `data` (SI columns of engine/columns.py: t_s, x_m, y_m, psi_rad,
    delta_rad, n_rps, ...; rudder positive to starboard) and `meta` (name, ship, scale, source).
    Tracks compare by identity (two tracks with equal data are still two tracks)."""
    data: pd.DataFrame
    meta: TrackMeta
    path: str | None = field(default=None, compare=False)   # the file it was read from, if any

    @property
    def name(self) -> str:
        return self.meta.name

    def __len__(self) -> int:
        return len(self.data)

    def to_frame(self) -> pd.DataFrame:
        """A copy of the data (SI units, angles in rad; the unit is in every column name)."""
        return self.data.copy()

    def __repr__(self) -> str:
        t = self.data[C.T] if C.T in self.data else None
        span = f", {t.iloc[0]:g}-{t.iloc[-1]:g} s" if t is not None and len(t) else ""
        ship = f", ship '{self.meta.ship}'" if self.meta.ship else ""
        scale = f", scale 1:{self.meta.scale:g}" if self.meta.scale != 1 else ""
        return f"Track('{self.name}', {len(self.data)} rows{span}{ship}{scale})"


_LENGTH = (C.X, C.Y)
_SPEED = (C.U, C.V)
_RATE = (C.R, "rollrate_radps", C.N_PROP)
_ACCEL = (C.UDOT, C.VDOT)
_RATE2 = (C.RDOT,)


def froude_scale_track(track: Track, scale: float, ship: str | None = None) -> Track:
    """The track at another model scale by Froude similarity (1 = full scale).

    With k = scale_old / scale_new (> 1 scales up): lengths x k, times and speeds x sqrt(k), rates
    and rps / sqrt(k), linear accelerations unchanged, angular accelerations / k, forces x k^3 and
    moments x k^4 (same water density: correct for rho separately).  Angles are unchanged, so
    overshoot angles compare directly across scales."""
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise InputError(f"scale must be > 0, got {scale!r}")
    k = track.meta.scale / float(scale)
    sk = math.sqrt(k)
    df = track.data.copy()
    for c in df.columns:
        if c == C.T or c in _SPEED:
            df[c] = df[c] * sk
        elif c in _LENGTH:
            df[c] = df[c] * k
        elif c in _RATE:
            df[c] = df[c] / sk
        elif c in _RATE2:
            df[c] = df[c] / k
        elif c.endswith("_Nm"):
            df[c] = df[c] * k ** 4
        elif c.endswith("_N"):
            df[c] = df[c] * k ** 3
    extra = dict(track.meta.extra)
    for key in ("dt_s", "t0_s"):
        if key in extra:
            extra[key] = extra[key] * sk
    extra["froude_scaled_from"] = track.meta.scale
    meta = replace(track.meta, scale=float(scale), ship=ship if ship is not None else track.meta.ship,
                   extra=tuple(extra.items()))
    return Track(df, meta)
