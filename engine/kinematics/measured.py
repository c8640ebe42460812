"""Is a track measured (noisy) or clean (a simulator's output)?  The `auto` fit defaults depend on it
(docs/identification.md#measured-tracks): measured tracks are smoothed by the RTS smoother and
their added masses are regularised toward the empirical estimates; clean tracks are differentiated
as they are and every coefficient is fitted.

The test needs no knowledge of the source.  White measurement noise of standard deviation sigma
gives k-th differences of variance C(2k, k) sigma^2 at every k, so the robust noise estimates from
the 4th and the 6th differences agree; on a smooth signal each further difference shrinks by about
(omega dt)^2, so the 6th-difference estimate is far below the 4th.  A channel is noisy when the two
agree within a factor 2 and the level is above the rounding of the written numbers (1e-9 of the
values' magnitude).  Tracks from the SIMMAN and mapped-CSV loaders, and tracks with a noise model
applied (engine/noise.py), are measured by their provenance.
"""
from __future__ import annotations

import math

import numpy as np

from .. import columns as C
from ..track import Track


def _sigma(z, k: int) -> float:
    """Robust white-noise std from the k-th differences: 1.4826 MAD / sqrt(C(2k, k))."""
    d = np.diff(np.asarray(z, float), k)
    mad = np.median(np.abs(d - np.median(d)))
    return float(1.4826 * mad / math.sqrt(math.comb(2 * k, k)))


def noisy_channel(z, floor: float) -> float | None:
    """The noise std of a sampled channel if it is noisy (see module docstring), else None."""
    z = np.asarray(z, float)
    if z.size < 20:
        return None
    s4, s6 = _sigma(z, 4), _sigma(z, 6)
    if s4 > floor and s6 > 0.5 * s4:
        return s4
    return None


def measured_evidence(track: Track) -> str | None:
    """Why a track counts as measured ('loaded from HSVA model tests', 'position noise 0.9 m'), or
    None for a clean track."""
    extra = dict(track.meta.extra)
    if "facility" in extra:
        return f"loaded from the {extra['facility']} model tests"
    if extra.get("format") == "mapped":
        return "a mapped measurement log"
    if "noise_seed" in extra or "sigma_pos_m" in extra:
        return "a noise model was applied to it"
    df = track.data
    out = []
    for col, what, unit in ((C.X, "position", "m"), (C.Y, "position", "m"), (C.PSI, "heading", "rad")):
        if col not in df:
            continue
        z = df[col].to_numpy(float)
        if col == C.PSI:
            z = np.unwrap(z)
        floor = 1e-9 * max(float(np.max(np.abs(z))) if z.size else 0.0, 1.0)
        s = noisy_channel(z, floor)
        if s is not None:
            out.append(f"{what} noise {s:.2g} {unit}")
    return ", ".join(dict.fromkeys(out)) or None
