"""SIMMAN 2008 KVLCC2 free-running model tests by HSVA.

HSVA (``HSVA_CPMC_KVLCC2_Z_<rudder>_<switch>[_P|_S].dat``, model scale 1:45.714)
    4 header lines, 12 whitespace-separated columns (README of the data folder): t, x, y, psi (deg),
    dx/dt, dy/dt, r (deg/s), roll (deg), delta (deg, positive to PORT -> negated), n (rps), thrust
    (N), torque (N m).  Columns 5-6 are NOT body u, v as the README says: they are the earth-fixed
    velocities (equal to the differences of x, y within 0.0005 m/s RMS on all 13 files; as body
    u, v they would be off by up to 0.34 m/s RMS), so they are rotated into the body frame by psi
    for the track's u_mps, v_mps.  20 Hz, uniform.  Duplicate stamps and gaps longer than ``max_gap_s`` (default
    1.5 x the median step: no missing sample) are errors; shorter irregularities are resampled.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from .. import columns as C
from ..track import Track, TrackMeta
from .location import fail as _fail
from .simman import SIMMAN_SCALE, parse_simman_name, parse_whitespace_rows
from .text import read_lines
from .timebase import check_times, uniform_or_resample

_DEG = math.pi / 180.0
_HSVA_COLS = ("time", "x", "y", "psi", "u", "v", "r", "roll", "delta", "n", "thrust", "torque")
# io.limits.MAGNITUDES key and factor to SI of each column
_HSVA_UNITS = (("s", 1.0), ("m", 1.0), ("m", 1.0), ("rad", _DEG), ("mps", 1.0), ("mps", 1.0), ("radps", _DEG),
               ("rad", _DEG), ("rad", _DEG), ("rps", 1.0), ("N", 1.0), ("Nm", 1.0))


def load_hsva(path, *, max_gap_s: float | None = None, name: str | None = None) -> Track:
    """Load an HSVA SIMMAN 2008 KVLCC2 zig-zag file (model scale; see the module docstring).

    ``max_gap_s``: largest accepted interval between stamps (default 1.5 x the median step, i.e.
    no missing sample); intervals up to it are bridged by linear interpolation onto the uniform
    grid of the median step.  Raises InputError for a wrong column count, a non-number, a duplicate
    stamp, time going backwards or a longer gap (naming file, line and column)."""
    path = Path(path)
    lines = read_lines(path, "cp1252")
    if len(lines) < 6:
        _fail(path, f"has {len(lines)} lines; an HSVA file has 4 header lines and data rows")
    header = [s.strip() for s in lines[:4]]
    a, line_nos = parse_whitespace_rows(path, lines, 4, _HSVA_COLS, units=_HSVA_UNITS)
    t = a[:, 0]
    steps = np.diff(t)
    step = float(np.median(steps[steps > 0])) if np.any(steps > 0) else 0.0
    if not step > 0:
        _fail(path, "time stamps do not increase", col="1 (time)")
    step = float(np.round(step, 9))
    gap = 1.5 * step if max_gap_s is None else float(max_gap_s)
    check_times(path, t, line_nos, "1 (time)", gap)
    # columns 5-6 are the EARTH-fixed velocities dx/dt, dy/dt (they agree with differences of
    # columns 2-3 to 0.0005 m/s RMS on all 13 files, body u, v differ by up to 0.34 m/s RMS):
    # rotated into the body frame here
    psi = a[:, 3] * _DEG
    cps, sps = np.cos(psi), np.sin(psi)
    cols = {
        C.X: a[:, 1], C.Y: a[:, 2], C.PSI: psi,
        C.U: a[:, 4] * cps + a[:, 5] * sps, C.V: -a[:, 4] * sps + a[:, 5] * cps,
        C.R: a[:, 6] * _DEG, "roll_rad": a[:, 7] * _DEG,
        C.DELTA: -a[:, 8] * _DEG,                          # source: positive to port
        C.N_PROP: a[:, 9], C.THRUST: a[:, 10], "torque_Nm": a[:, 11],
    }
    tg, cols, resampled = uniform_or_resample(t, cols, step, unwrap=(C.PSI,), what=str(path))
    df = pd.DataFrame({C.T: tg, **cols})
    df = df[[C.T, C.X, C.Y, C.PSI, C.DELTA, C.N_PROP, C.U, C.V, C.R, C.THRUST, "roll_rad", "torque_Nm"]]
    info = parse_simman_name(path)
    info.pop("manoeuvre", None)
    extra = dict(info, facility="HSVA", model_scale=SIMMAN_SCALE, dt_s=step, encoding="cp1252",
                 header=" | ".join(h for h in header if h), resampled=resampled,
                 time_origin="first rudder execute")
    meta = TrackMeta(name=name or path.stem, ship="kvlcc2_simman", scale=SIMMAN_SCALE,
                     manoeuvre="zigzag", rudder_sign="port", source=str(path),
                     extra=tuple(extra.items()))
    return Track(df.reset_index(drop=True), meta)


