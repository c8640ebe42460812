"""The track: a time series of a ship's manoeuvre (SI DataFrame, engine/columns.py) plus metadata."""
from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd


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


@dataclass(frozen=True)
class Track:
    data: pd.DataFrame
    meta: TrackMeta

    @property
    def name(self) -> str:
        return self.meta.name

    def __len__(self) -> int:
        return len(self.data)
