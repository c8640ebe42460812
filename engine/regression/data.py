"""Regression data: the tracks differentiated (each on its own), the known forces, the rigid-body
side of the equations of motion (thesis eqs. 6.1-6.3 with the x_G terms; docs/identification.md#regression-equations)."""
from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from .. import columns as C
from ..errors import InputError, warn
from ..kinematics import track_kinematics
from ..kinematics.measured import measured_evidence
from ..ship import Ship
from ..track import Track
from .settings import FitSettings

KX, KY, KN = "known_X_N", "known_Y_N", "known_N_Nm"
TRACK_COL = "track"


def sampling_interval(track: Track) -> float | None:
    """The track's sampling interval in s (median of the time steps), None for fewer than 2 rows."""
    t = track.data[C.T].to_numpy() if C.T in track.data else np.zeros(0)
    return float(np.median(np.diff(t))) if t.size > 1 else None


def default_h(ship: Ship, tracks: Sequence[Track] = ()) -> float:
    """The default differentiation step in s: 1 s at full scale (thesis ch. 7), Froude-scaled to
    the ship's scale (h0 = 1/sqrt(scale) s), rounded to the nearest multiple of the tracks' sampling
    interval -- a multiple of every track's interval, never finer than the coarsest -- so that a
    default is never refused (e.g. 0.15 s for 20 Hz model-scale data, 2 s for a 2 s simulated track)."""
    h0 = 1.0 / math.sqrt(ship.scale)
    steps = [s for s in (sampling_interval(tr) for tr in tracks) if s and s > 0]
    if not steps:
        return h0
    base = max(steps)
    k0 = max(1, int(round(h0 / base)))
    for k in sorted(range(1, 4 * k0 + 8), key=lambda k: (abs(k * base - h0), k)):
        h = float(f"{k * base:.12g}")
        if all(abs(h / s - round(h / s)) <= 1e-6 for s in steps):
            return h
    return base


def default_h_rule(ship: Ship, tracks: Sequence[Track] = ()) -> str:
    """How `default_h` chose its value, in words (printed by the fit and kept in its provenance)."""
    h0 = 1.0 / math.sqrt(ship.scale)
    steps = sorted({round(s, 12) for s in (sampling_interval(tr) for tr in tracks) if s})
    target = "1 s (full scale)" if ship.scale == 1 else f"{h0:.4g} s (1 s full scale, Froude-scaled to 1:{ship.scale:g})"
    if not steps:
        return f"default: {target}"
    return f"default: the multiple of the {', '.join(f'{s:g}' for s in steps)} s sampling nearest to {target}"


# ----------------------------------------------------------------------------- regression data

#: what each known-force source means, in words (printed by the fit, kept in its provenance)
KNOWN_WORDS = {"model": "propeller and rudder models of the ship file on the measured kinematics",
               "thrust": "measured thrust_N for X_P, rudder model of the ship file",
               "columns": "the X_N, Y_N, N_Nm columns of the track"}


def known_source(kin, mode: str) -> str:
    """The known-force source a mode means for these data ('auto': columns if present, else model)."""
    if mode != "auto":
        return mode
    return "columns" if all(c in kin.columns for c in (C.FX, C.FY, C.FN)) else "model"


def known_forces(kin: pd.DataFrame, ship: Ship, mode: str, where: str = "track") -> pd.DataFrame:
    """Known force columns (KX, KY, KN) on a kinematics table."""
    have_cols = all(c in kin.columns for c in (C.FX, C.FY, C.FN))
    mode = known_source(kin, mode)
    if mode == "columns":
        if not have_cols:
            raise InputError(f"{where}: known='columns' needs columns X_N, Y_N, N_Nm")
        return pd.DataFrame({KX: kin[C.FX], KY: kin[C.FY], KN: kin[C.FN]}, index=kin.index)
    for col in (C.DELTA, C.N_PROP):
        if col not in kin.columns:
            raise InputError(f"{where}: known forces from the propeller/rudder models need column {col}")
    n = kin[C.N_PROP].to_numpy()
    if np.any(n < 0):
        i = int(np.flatnonzero(n < 0)[0])
        raise InputError(f"{where}: column n_rps is negative ({n[i]:g} rps at t = {kin[C.T].iloc[i]:g} s): the "
                         f"MMG K_T polynomial is for forward thrust only (no four-quadrant propeller model); "
                         f"cut the astern part of the track or supply known forces (X_N, Y_N, N_Nm)")
    from ..sim.models import MMGModel  # lazy: the simulator (numba) is not needed to read data

    X_P, X_R, Y_R, N_R, _ = MMGModel(ship).propeller_rudder(
        kin[C.U].to_numpy(), kin[C.V].to_numpy(), kin[C.R].to_numpy(), kin[C.DELTA].to_numpy(),
        kin[C.N_PROP].to_numpy())
    if mode == "thrust":
        if C.THRUST not in kin.columns:
            raise InputError(f"{where}: known='thrust' needs a measured thrust_N column")
        X_P = (1.0 - ship.propeller.t_P) * kin[C.THRUST].to_numpy()
    return pd.DataFrame({KX: X_P + X_R, KY: Y_R, KN: N_R}, index=kin.index)


def _kinematics(track: Track, h: float, filt: str) -> pd.DataFrame:
    """Kinematics of one track on the h-grid: Richardson differentiation after an optional
    moving-average / Savitzky-Golay filter, or the RTS smoother of engine/smoothing.py ('rts')."""
    if filt == "rts":
        from ..kinematics.smoothing import smoothed_track_kinematics

        return smoothed_track_kinematics(track, h, "rts")
    return track_kinematics(track, h, filt)


def regression_data(tracks: Sequence[Track], ship: Ship, settings: FitSettings = FitSettings(),
                    weights: Sequence[float] | None = None, kinematics=None) -> pd.DataFrame:
    """Differentiate each track separately, add known forces, stack the rows (thesis §7.7.2).

    Never differentiates across a join.  Returns a DataFrame with the kinematics columns, delta,
    n, the known forces, a 'track' column (track index) and a 'weight' column.  kinematics:
    optional callable (track, h) -> kinematics DataFrame replacing the settings' filter.
    """
    settings = settings.validated()
    if not tracks:
        raise InputError("no tracks selected for the fit")
    if weights is not None and len(weights) != len(tracks):
        raise InputError(f"{len(weights)} weights given for {len(tracks)} tracks")
    h = settings.h if settings.h is not None else default_h(ship, tracks)
    parts, sources, filters, measured = [], {}, {}, {}
    for i, tr in enumerate(tracks):
        filt = settings.filter
        evidence = measured_evidence(tr)
        if evidence:
            measured[tr.name] = evidence
        if filt == "auto":
            filt = "rts" if evidence else "none"
        filters[tr.name] = filt if kinematics is None else "given kinematics"
        kin = kinematics(tr, h) if kinematics is not None else _kinematics(tr, h, filt)
        if settings.trim_edges:
            k = settings.trim_edges
            if len(kin) <= 2 * k + 1:
                raise InputError(f"track '{tr.name}': {len(kin)} rows at h = {h:g} s, too few to trim {k} at each end")
            kin = kin.iloc[k:-k].reset_index(drop=True)
        if evidence:
            _warn_end_spikes(tr.name, kin)
        kf = known_forces(kin, ship, settings.known, where=f"track '{tr.name}'")
        sources[tr.name] = known_source(kin, settings.known)
        df = pd.concat([kin, kf], axis=1)
        df[TRACK_COL] = i
        w = 1.0 if weights is None else float(weights[i])
        if not (math.isfinite(w) and w >= 0):
            raise InputError(f"weight of track '{tr.name}' must be >= 0, got {w}")
        df["weight"] = w
        parts.append(df)
    out = pd.concat(parts, ignore_index=True)
    out.attrs.update(h_s=h, filter=settings.filter, tracks=tuple(t.name for t in tracks),
                     h_rule="given" if settings.h is not None else default_h_rule(ship, tracks),
                     known_sources=tuple(sources.items()), filters=tuple(filters.items()),
                     measured=tuple(measured.items()))
    return out


#: an acceleration at a track end this many times the interior's 99.5th percentile is no manoeuvre
END_SPIKE_RATIO = 5.0


def _warn_end_spikes(name: str, kin: pd.DataFrame) -> None:
    """Warn when either end of a measured track (its first or last 2 %, at least 10 rows) carries
    an acceleration END_SPIKE_RATIO times the 99.5th percentile inside it: a model being caught or
    stopped at the end of the basin, a logger started mid-manoeuvre.  No hull force explains it and
    the regression takes it in anyway (the end of MARIN tc_-35: 12x in sway, every regularisation
    then diverges).  On the 16 SIMMAN runs otherwise the largest end ratio is 2.8."""
    n = len(kin)
    e = max(10, n // 50)
    if n < 4 * e:
        return
    t = kin[C.T].to_numpy()
    for col, what, unit, k in ((C.UDOT, "surge", "m/s^2", 1.0), (C.VDOT, "sway", "m/s^2", 1.0),
                               (C.RDOT, "yaw", "deg/s^2", 180.0 / math.pi)):
        if col not in kin:
            continue
        a = np.abs(kin[col].to_numpy())
        inner = float(np.percentile(a[e:-e], 99.5))
        if not (np.isfinite(inner) and inner > 0):
            continue
        for end, seg in (("first", slice(0, e)), ("last", slice(n - e, n))):
            idx = np.arange(n)[seg]
            hot = idx[a[seg] > END_SPIKE_RATIO * inner]
            if not hot.size:
                continue
            big = idx[a[seg] > 2.0 * inner]
            rows = (int(big.max()) + 1) if end == "first" else n - int(big.min())
            span = abs(t[rows - 1] - t[0]) if end == "first" else abs(t[-1] - t[n - rows])
            warn(f"track '{name}': the {end} {span:.3g} s ({rows} rows) carry a {what} acceleration of "
                 f"{float(a[seg].max()) * k:.3g} {unit}, {float(a[seg].max()) / inner:.0f}x the 99.5th percentile "
                 f"inside the track ({inner * k:.3g}): probably the run's {'start' if end == 'first' else 'end'} (the model "
                 f"caught or stopped), which no hull force explains; cut the track there (--trim-edges {rows} drops "
                 f"{rows} rows at each end) or check the run")
            break


def rigid_body_side(data: Mapping, ship: Ship, xg: bool) -> dict[str, np.ndarray]:
    """Right-hand sides m(udot - v r - x_G r^2), m(vdot + u r + x_G rdot), I_z rdot + m x_G (vdot + u r)."""
    m = ship.mass.m
    xG = ship.particulars.x_G if xg else 0.0
    Iz = ship.mass.I_zG + m * xG ** 2
    u, v, r = (np.asarray(data[c], float) for c in (C.U, C.V, C.R))
    ud, vd, rd = (np.asarray(data[c], float) for c in (C.UDOT, C.VDOT, C.RDOT))
    return {"X": m * (ud - v * r - xG * r * r),
            "Y": m * (vd + u * r + xG * rd),
            "N": Iz * rd + m * xG * (vd + u * r)}


#: the added-mass coupling of the MMG equations of motion (Yasukawa & Yoshimura 2015 eqs. 4-5):
#: equation -> (product key of the added-mass coefficient, the kinematics it multiplies)
_COUPLING = {"X": (("Y", ("vdot",)), lambda u, v, r: v * r),      # -(m + m_y) v r = -m v r + Yvdot v r
             "Y": (("X", ("udot",)), lambda u, v, r: -u * r)}     # (m + m_x) u r = m u r - Xudot u r


def mmg_coupling(data: Mapping) -> dict[str, tuple[tuple, np.ndarray]]:
    """The added-mass coupling terms of the MMG equations of motion, per equation: {eq: (key, phi)}.

    In the MMG form (docs/identification.md#mmg-form) the surge equation reads
    ``Xudot udot + X_H + X_P + X_R = m (udot - v r - x_G r^2) - Yvdot v r`` and the sway equation
    ``Yvdot vdot + Y_H + Y_R = m (vdot + u r + x_G rdot) + Xudot u r`` (YY2015 eqs. 4-5 with
    m_x = -Xudot, m_y = -Yvdot), i.e. the inertial side gains ``value(key) * phi``; the fit moves it
    to the known side with the current added masses (`fit.solve_systems`)."""
    u, v, r = (np.asarray(data[c], float) for c in (C.U, C.V, C.R))
    return {eq: (key, f(u, v, r)) for eq, (key, f) in _COUPLING.items()}
