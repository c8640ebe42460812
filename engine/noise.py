"""Seeded measurement-noise model for synthetic identification studies.

``NoiseModel(...).apply(track)`` turns a clean (simulated) track into what a position/heading
sensor would log:

1. resample to ``rate_hz`` on t0 + k / rate_hz: positions and heading by cubic Hermite
   interpolation with the track's own velocities (earth-fixed x', y' from u, v, psi; r) when the
   track has u, v, r (exact to O(dt^4), so the sensor sees the true motion), else a cubic spline;
   rudder, rps and thrust linearly;
2. add independent Gaussian noise: sigma_pos_m to x and to y (per axis), sigma_psi_deg to psi,
   and sigma_delta_deg to the rudder (default 0);
3. quantise x, y to multiples of quantisation_m and psi to multiples of quantisation_deg (0 = off);
4. drop samples at random with probability dropout_prob (missing samples: the rows are removed,
   the first and last kept), so the time stamps become irregular.

The output keeps only what such a log holds: t_s, x_m, y_m, psi_rad, delta_rad, n_rps (and
thrust_N if present); the track's velocities, accelerations and force components are dropped.
The random stream is ``numpy.random.default_rng(seed)``, drawn in a fixed order (x, y, psi,
delta, dropouts), so a seed reproduces a track exactly.

Presets (per-axis position and heading standard deviations): ``RTK`` 0.02 m / 0.05 deg and
``DGPS`` 1 m / 0.3 deg, at 1 Hz by default; ``NoiseModel.preset('dgps', rate_hz=10, seed=3)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd
from scipy.interpolate import CubicHermiteSpline, CubicSpline

from . import columns as C
from .errors import InputError
from .track import Track

__all__ = ["NoiseModel", "RTK", "DGPS", "PRESETS"]


def _check(name, val, lo=0.0, strict=False, hi=None):
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
        raise InputError(f"noise model: {name} must be a finite number, got {val!r}")
    if val < lo or (strict and val == lo) or (hi is not None and val >= hi):
        rng = f"> {lo}" if strict else f">= {lo}"
        if hi is not None:
            rng += f" and < {hi}"
        raise InputError(f"noise model: {name} must be {rng}, got {val!r}")


@dataclass(frozen=True)
class NoiseModel:
    sigma_pos_m: float
    sigma_psi_deg: float
    rate_hz: float = 1.0
    quantisation_m: float = 0.0
    quantisation_deg: float = 0.0
    dropout_prob: float = 0.0
    seed: int = 0
    sigma_delta_deg: float = 0.0
    label: str = ""

    def __post_init__(self):
        _check("sigma_pos_m", self.sigma_pos_m)
        _check("sigma_psi_deg", self.sigma_psi_deg)
        _check("rate_hz", self.rate_hz, strict=True)
        _check("quantisation_m", self.quantisation_m)
        _check("quantisation_deg", self.quantisation_deg)
        _check("dropout_prob", self.dropout_prob, hi=1.0)
        _check("sigma_delta_deg", self.sigma_delta_deg)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise InputError(f"noise model: seed must be an integer, got {self.seed!r}")

    @classmethod
    def preset(cls, name: str, rate_hz: float = 1.0, seed: int = 0, **overrides) -> "NoiseModel":
        key = str(name).strip().lower()
        if key not in PRESETS:
            raise InputError(f"unknown noise preset {name!r}; known: {', '.join(PRESETS)}")
        base = PRESETS[key]
        return replace(base, rate_hz=float(rate_hz), seed=int(seed), **overrides)

    def describe(self) -> str:
        s = (f"{self.label or 'noise'}: sigma_pos {self.sigma_pos_m:g} m, sigma_psi {self.sigma_psi_deg:g} deg, "
             f"{self.rate_hz:g} Hz")
        if self.quantisation_m:
            s += f", q_pos {self.quantisation_m:g} m"
        if self.quantisation_deg:
            s += f", q_psi {self.quantisation_deg:g} deg"
        if self.dropout_prob:
            s += f", dropouts {self.dropout_prob:g}"
        if self.sigma_delta_deg:
            s += f", sigma_delta {self.sigma_delta_deg:g} deg"
        return s + f", seed {self.seed}"

    def apply(self, track: Track) -> Track:
        df = track.data
        for col in (C.T, C.X, C.Y, C.PSI, C.DELTA, C.N_PROP):
            if col not in df.columns:
                raise InputError(f"track '{track.name}' has no column '{col}' to add noise to")
        t = df[C.T].to_numpy(float)
        if t.size < 4 or np.any(np.diff(t) <= 0):
            raise InputError(f"track '{track.name}': needs >= 4 samples of strictly increasing time")
        step = 1.0 / self.rate_hz
        n = int(math.floor((t[-1] - t[0]) / step + 1e-9)) + 1
        if n < 6:
            raise InputError(f"track '{track.name}': only {n} samples at {self.rate_hz:g} Hz")
        tg = t[0] + step * np.arange(n)
        x, y = df[C.X].to_numpy(float), df[C.Y].to_numpy(float)
        psi = np.unwrap(df[C.PSI].to_numpy(float))
        if all(c in df.columns for c in (C.U, C.V, C.R)):
            u, v, r = (df[c].to_numpy(float) for c in (C.U, C.V, C.R))
            c, s = np.cos(psi), np.sin(psi)
            xg = CubicHermiteSpline(t, x, u * c - v * s)(tg)
            yg = CubicHermiteSpline(t, y, u * s + v * c)(tg)
            pg = CubicHermiteSpline(t, psi, r)(tg)
        else:
            xg, yg, pg = (CubicSpline(t, a)(tg) for a in (x, y, psi))
        rng = np.random.default_rng(int(self.seed))
        xg = xg + rng.normal(0.0, self.sigma_pos_m, n) if self.sigma_pos_m > 0 else xg
        yg = yg + rng.normal(0.0, self.sigma_pos_m, n) if self.sigma_pos_m > 0 else yg
        sp = math.radians(self.sigma_psi_deg)
        pg = pg + rng.normal(0.0, sp, n) if sp > 0 else pg
        dg = np.interp(tg, t, df[C.DELTA].to_numpy(float))
        if self.sigma_delta_deg > 0:
            dg = dg + rng.normal(0.0, math.radians(self.sigma_delta_deg), n)
        if self.quantisation_m > 0:
            q = self.quantisation_m
            xg, yg = np.round(xg / q) * q, np.round(yg / q) * q
        if self.quantisation_deg > 0:
            q = math.radians(self.quantisation_deg)
            pg = np.round(pg / q) * q
        out = {C.T: tg, C.X: xg, C.Y: yg, C.PSI: pg, C.DELTA: dg,
               C.N_PROP: np.interp(tg, t, df[C.N_PROP].to_numpy(float))}
        if C.THRUST in df.columns:
            out[C.THRUST] = np.interp(tg, t, df[C.THRUST].to_numpy(float))
        new = pd.DataFrame(out)
        if self.dropout_prob > 0:
            keep = rng.random(n) >= self.dropout_prob
            keep[0] = keep[-1] = True
            new = new.loc[keep].reset_index(drop=True)
        extra = dict(track.meta.extra)
        extra.update(noise=self.describe(), noise_seed=int(self.seed), noise_rate_hz=float(self.rate_hz),
                     sigma_pos_m=float(self.sigma_pos_m), sigma_psi_deg=float(self.sigma_psi_deg))
        meta = replace(track.meta, name=f"{track.meta.name}_{self.label or 'noisy'}_s{self.seed}",
                       source=f"{track.meta.source}; {self.describe()}", extra=tuple(extra.items()))
        return Track(new, meta)


RTK = NoiseModel(sigma_pos_m=0.02, sigma_psi_deg=0.05, rate_hz=1.0, label="rtk")
DGPS = NoiseModel(sigma_pos_m=1.0, sigma_psi_deg=0.3, rate_hz=1.0, label="dgps")
PRESETS = {"rtk": RTK, "dgps": DGPS}
