"""The Python API: the small, stable front door re-exported by ``import shipid``.

Each function takes and returns plain values (frozen dataclasses, pandas DataFrames) and does the
same checks as the command line, which calls the same engine functions.  Heavy modules (the
compiled simulator, scipy) load on first use, so ``import shipid`` is quick.

Example
-------
>>> import shipid
>>> ship = shipid.load_ship("kvlcc2")
>>> turn = shipid.simulate(ship, shipid.TurningCircle(35, "starboard"))
>>> round(shipid.metrics(turn.track, ship)["tactical_diameter_L"], 2)
3.11
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Mapping, Sequence

if TYPE_CHECKING:  # pragma: no cover
    from .metrics import Metrics
    from .regression import FitResult, FitSettings, TermSet
    from .ship import Ship
    from .sim import SimResult
    from .track import Track

__all__ = ["load_ship", "read_track", "read_tracks", "write_track", "read_coefficients", "write_coefficients",
           "simulate", "metrics", "fit", "predict", "replay", "validate", "measured_condition", "sample_tracks_dir",
           "ship_from_fit", "write_ship_file", "bootstrap", "advise"]


def load_ship(spec: "str | Path | Ship") -> "Ship":
    """Load a ship: a bundled preset or a ship file of your own.

    Parameters
    ----------
    spec : str or Path or Ship
        Preset name (``"kvlcc2"``, ``"kvlcc2_l7"``, ``"kvlcc2_simman"``, ``"kvlcc2_simman_full"``) or
        the path of a TOML ship file (layout: docs/mmg_model.md#ship-files).  A `Ship` is returned as is.

    Returns
    -------
    Ship
        Frozen parameters in SI units (``ship.L``, ``ship.mass.m``, ``ship.approach_speed`` ...).

    Examples
    --------
    >>> import shipid
    >>> round(shipid.load_ship("kvlcc2_l7").L, 3)      # 320 m / 45.714
    7.0
    """
    from .ship import Ship
    from .ship import load_ship as _load

    return spec if isinstance(spec, Ship) else _load(str(spec))


def read_track(path: "str | Path", format: str = "auto", mapping=None) -> "Track":
    """Read one track file.

    Parameters
    ----------
    path : str or Path
        A shipid CSV (with its optional ``.meta.json`` sidecar), a SIMMAN 2008 HSVA or MARIN
        ``.dat`` file, or any delimited log with a column mapping.
    format : {"auto", "shipid", "simman-hsva", "simman-marin", "mapped"}
        ``auto`` recognises SIMMAN files by name or first line and ``.csv`` as shipid CSV.
    mapping : ColumnMapping or path, optional
        Column mapping (JSON) for ``format="mapped"`` (README, "Measured tracks").

    Returns
    -------
    Track
        SI columns (``t_s, x_m, y_m, psi_rad, delta_rad, n_rps`` ...), rudder positive to starboard.

    Examples
    --------
    >>> import shipid
    >>> tr = shipid.read_track(shipid.sample_tracks_dir() / "zigzag_10_10_starboard.csv")
    >>> tr.meta.ship, len(tr) > 100
    ('kvlcc2', True)
    """
    from .io import load_track

    return load_track(path, format=format, mapping=mapping)


def read_tracks(*paths: "str | Path", format: str = "auto", mapping=None) -> "list[Track]":
    """Read several track files and/or folders (a folder: the files its ``manifest.json`` lists, or
    every track file in it -- shipid CSV, SIMMAN .dat, logs with the mapping -- others skipped with a
    notice).

    Examples
    --------
    >>> import shipid
    >>> [t.name for t in shipid.read_tracks(shipid.sample_tracks_dir())][:2]
    ['acceleration', 'zigzag_10_10_starboard']
    """
    from .io import expand_track_paths

    return expand_track_paths(paths, format=format, mapping=mapping)


def write_track(track: "Track", path: "str | Path", *, overwrite: bool = False) -> Path:
    """Write a track as shipid CSV (angles in degrees) plus its ``.meta.json`` sidecar, atomically;
    an existing file is only replaced with ``overwrite=True``."""
    from .io import write_track as _write

    return _write(track, path, overwrite=overwrite)


def read_coefficients(path: "str | Path") -> "FitResult":
    """Read a coefficient set (JSON, schema ``shipid.coefficients``) written by `write_coefficients`
    or ``shipid fit``."""
    from .io.coeffile import load_fit

    return load_fit(path)


def write_coefficients(result: "FitResult", path: "str | Path", *, overwrite: bool = False,
                       csv: "str | Path | None" = None) -> Path:
    """Write a coefficient set as JSON (exact round trip) and optionally its table as CSV.  Both
    targets are checked before either is written; each write is atomic."""
    from .io.coeffile import to_csv, to_json
    from .io.output import write_files

    items = [(path, to_json(result) + "\n")] + ([(csv, to_csv(result))] if csv is not None else [])
    return write_files(items, overwrite, "overwrite=True")[0]


def simulate(ship: "str | Ship", manoeuvre="turning", **kw) -> "SimResult":
    """Simulate a manoeuvre with the ship's MMG reference model (fixed-step RK4).

    Parameters
    ----------
    ship : str or Ship
        Preset name, ship-file path or `Ship`.
    manoeuvre : TurningCircle, ZigZag, Acceleration, Schedule or str
        A manoeuvre object, or ``"turning"`` / ``"zigzag"`` / ``"acceleration"`` with their defaults
        (35 deg starboard turn; 10/10 zig-zag starting to starboard; acceleration from half speed).
    **kw
        speed (m/s), rps, duration (s), dt (s), method ("rk4" | "euler"), name, initial.

    Returns
    -------
    SimResult
        ``.track`` (a Track), ``.diverged`` and ``.reason``.  For a ship file written by
        ``shipid fit --ship-out`` (it has an [envelope]), a ShipidWarning says where the run leaves
        the fitted data's envelope, and ``track.meta`` has ``envelope_exits``.

    Examples
    --------
    >>> import shipid
    >>> run = shipid.simulate("kvlcc2", shipid.ZigZag(20, first="port"))
    >>> run.diverged
    False
    """
    from .sim import simulate as _simulate
    from .sim import standard_manoeuvre
    from .sim.predict import envelope_guard

    man = standard_manoeuvre(manoeuvre) if isinstance(manoeuvre, str) else manoeuvre
    ship = load_ship(ship)
    # an identified ship file (fit --ship-out) carries its data's envelope: say where the run leaves it
    return envelope_guard(_simulate(ship, man, **kw), dict(ship.envelope), ship)


def metrics(track: "Track", ship: "str | Ship | None" = None) -> "Metrics":
    """IMO manoeuvre figures of a track (turning circle or zig-zag, detected from the rudder).

    Parameters
    ----------
    track : Track
        Simulated or measured.
    ship : str or Ship, optional
        Default: the ship named in the track's metadata.  A ship at another scale than the track
        is an error.

    Returns
    -------
    Metrics
        ``m["advance_L"]``, ``m["tactical_diameter_L"]``, ``m["overshoot_deg"]`` ...,
        ``m.imo`` (criteria with limits), ``m.to_frame()``.
    """
    from .metrics import Metrics, track_metrics
    from .ship import resolve_ship

    s = resolve_ship(ship, [track])
    return Metrics(track_metrics(track, s.L))


def fit(tracks: "Track | Sequence[Track]", ship: "str | Ship | None" = None, terms: "str | TermSet" = "lar35", *,
        exclude: Iterable[str] = (), settings: "FitSettings | None" = None,
        fixed: "Mapping[str, float] | FitResult | None" = None, weights: Sequence[float] | None = None,
        **options) -> "FitResult":
    """Identify the coefficients of a term set from merged tracks (truncated SVD with diagnostics).

    Parameters
    ----------
    tracks : Track or sequence of Track
        Differentiated one by one, then stacked.
    ship : str or Ship, optional
        Default: the ship named in the tracks' metadata.  Its scale must match the tracks'.
    terms : str or TermSet
        Preset (``"lar35"``, ``"taylor3"``, ``"linear"``), names (``"Xudot,Xuu,Yvdot,..."``) or a file.
    exclude : iterable of str
        Coefficients to switch off.
    settings : FitSettings, optional
        Numerical settings; or give its fields as keywords (``h=1.0, filter="rts", rcond=1e-6``).
    fixed : mapping or FitResult, optional
        Coefficients known from an earlier fit (sequential use, thesis §7.7.1).
    weights : sequence of float, optional
        Row weight per track.

    Returns
    -------
    FitResult
        ``.to_frame()`` coefficient table, ``.summary()``, ``.equations`` diagnostics.

    Examples
    --------
    >>> import shipid
    >>> tracks = shipid.read_tracks(shipid.sample_tracks_dir())
    >>> res = shipid.fit(tracks, terms="linear", h=1.0)
    >>> res.to_frame().loc["Yvdot", "unit"]
    'kg'
    """
    from dataclasses import replace

    from .regression import FitResult, FitSettings, term_set
    from .regression import fit as _fit
    from .ship import resolve_ship
    from .track import Track

    tracks = [tracks] if isinstance(tracks, Track) else list(tracks)
    s = resolve_ship(ship, tracks, check=False)              # _fit checks the tracks against it
    st = replace(settings or FitSettings(), **options).validated()
    if isinstance(fixed, FitResult):
        from .factors import fixable_coefficients

        fixed = fixable_coefficients(fixed, "fixed")
    res = _fit(tracks, s, term_set(terms, exclude), st, fixed=fixed, weights=weights)
    from .errors import warn

    for e in res.equations:            # the advice a notebook user must not miss (the CLI prints it)
        for w in e.warnings:
            if "wrong sign" in w or "is close to -" in w or "homogeneous" in w:
                warn(f"equation {e.equation}: {w}")
    return res


def predict(coefficients: "FitResult | str | Path", manoeuvre="turning", *, ship: "str | Ship | None" = None,
            **kw) -> "SimResult":
    """Simulate a manoeuvre with a fitted coefficient set (same controls as the MMG reference).

    Parameters
    ----------
    coefficients : FitResult or path
        A fit, or its JSON file.
    manoeuvre : TurningCircle, ZigZag, Acceleration, Schedule or str
        As in `simulate`.
    ship : str or Ship, optional
        Default: the ship the set was fitted for; another ship is an error.
    **kw
        speed, rps, duration, dt, method, name.

    Examples
    --------
    >>> import shipid
    >>> res = shipid.fit(shipid.read_tracks(shipid.sample_tracks_dir()), h=1.0)
    >>> shipid.predict(res, shipid.TurningCircle(35, "port")).diverged
    False
    """
    from .sim import predict as _predict
    from .sim import standard_manoeuvre

    res = read_coefficients(coefficients) if isinstance(coefficients, (str, Path)) else coefficients
    s = _ship_of(res, ship)
    man = standard_manoeuvre(manoeuvre) if isinstance(manoeuvre, str) else manoeuvre
    return _predict(res, s, man, **kw)


def replay(coefficients: "FitResult | str | Path", track: "Track", *, ship: "str | Ship | None" = None,
           **kw) -> "SimResult":
    """Replay a track's measured rudder and rps with a fitted set, from its first pose and velocities."""
    from .sim import replay as _replay

    res = read_coefficients(coefficients) if isinstance(coefficients, (str, Path)) else coefficients
    return _replay(res, track, _ship_of(res, ship, [track]), **kw)


def measured_condition(track: "Track", ship: "str | Ship | None" = None):
    """The condition a measured turning circle or zig-zag was run at: approach speed, rps, rudder rate,
    how late each reversal came past the switching heading (docs/identification.md#measured-condition).

    Examples
    --------
    >>> import shipid
    >>> tr = shipid.read_track(shipid.sample_tracks_dir() / "zigzag_20_20_port.csv")
    >>> c = shipid.measured_condition(tr)
    >>> round(c.speed, 2), round(c.rps, 3), c.manoeuvre.first
    (7.97, 1.75, 'port')
    """
    from .condition import measured_condition as _mc
    from .ship import resolve_ship

    return _mc(track, resolve_ship(ship, [track]))


def validate(coefficients: "FitResult | str | Path", tracks, *, ship: "str | Ship | None" = None,
             dt: float | None = None):
    """Compare a coefficient set with measured tracks: for each, the prediction at its measured
    condition and a replay of its rudder and rps, against the measurement.

    Returns
    -------
    Validation
        ``.table()`` (the text ``shipid validate`` prints), ``.to_dict()``, ``.exceeded({...})``,
        ``.tracks[i].run("prediction").figures`` / ``.rms``.

    Examples
    --------
    >>> import shipid
    >>> res = shipid.fit(shipid.read_tracks(shipid.sample_tracks_dir()), h=1.0)
    >>> v = shipid.validate(res, shipid.read_tracks(shipid.sample_tracks_dir() / "zigzag_10_10_port.csv"))
    >>> v.tracks[0].run("prediction").diverged
    False
    """
    from .track import Track
    from .validate import validate as _validate

    res = read_coefficients(coefficients) if isinstance(coefficients, (str, Path)) else coefficients
    tracks = [tracks] if isinstance(tracks, Track) else list(tracks)
    s = _ship_of(res, ship)
    return _validate(res, tracks, s, dt=dt, name=getattr(res, "set_name", ""))


def refine(coefficients: "FitResult | str | Path", tracks, *, ship: "str | Ship | None" = None,
           settings=None, progress=None, **options):
    """Output-error refinement of a fitted set on measured tracks: the simulated motion (psi, r, v,
    u), replaying the measured rudder and rps in segments restarted from the measured state
    (multiple shooting), is fitted to the measurement, regularised towards the SVD solution; with the
    rudder normal-force factor (and optionally others) as parameters.

    Parameters
    ----------
    coefficients : FitResult or path
        The SVD fit (normally of the same tracks).
    tracks : Track or sequence of Track
        Tracks with rudder and rps (the fit's tracks).
    ship : str or Ship, optional
        Default: the ship the set was fitted for.
    settings : RefineSettings, optional
        Or its fields as keywords: ``segment`` (s), ``weight`` (Tikhonov weight), ``factors``
        (names from ``shipid.engine.factors.FACTORS``), ``max_iter``, ``check``.
    progress : callable(fraction, text), optional

    Returns
    -------
    RefineResult
        ``.fit`` (the refined set if accepted, else the SVD set), ``.accepted``, ``.reason``,
        ``.summary()``, ``.to_frame()`` (RMS per track and signal, before and after).

    Examples
    --------
    >>> import shipid
    >>> tracks = [t for t in shipid.read_tracks(shipid.sample_tracks_dir()) if "zigzag" in t.name]
    >>> res = shipid.fit(tracks, terms="linear", h=1.0)
    >>> out = shipid.refine(res, tracks[:2], factors=(), max_iter=5)
    >>> out.cost_after <= out.cost_before
    True
    """
    from dataclasses import replace

    from .refine import RefineSettings
    from .refine import refine as _refine
    from .track import Track

    res = read_coefficients(coefficients) if isinstance(coefficients, (str, Path)) else coefficients
    tracks = [tracks] if isinstance(tracks, Track) else list(tracks)
    s = _ship_of(res, ship, tracks)
    st = replace(settings or RefineSettings(), **options).validated()
    return _refine(res, tracks, s, st, progress=progress)


def ship_from_fit(coefficients: "FitResult | str | Path", ship: "str | Ship | None" = None, *,
                  name: str | None = None) -> "Ship":
    """The ship with its MMG hull derivatives and added masses replaced by a set fitted in the MMG form.

    The ``mmg`` set's primed values are the hull derivatives of the MMG standard method (Yasukawa &
    Yoshimura 2015 eqs. 9-11: ``XUU' = -R0'``, ``YvU' = Y'v``, ``(Yvvr/U)' = Y'vvr`` ...) and its added
    masses ``Xudot' = -m'_x``, ``Yvdot' = -m'_y``, ``Nrdot' = -J'_z``; it is fitted with the MMG equations
    of motion (eqs. 4-6), so the MMG model of the returned ship simulates exactly what the fitted set
    predicts (docs/identification.md#mmg-form).

    Parameters
    ----------
    coefficients : FitResult or path
        A set in the MMG form (``terms="mmg"``, or a subset of its coefficients), fitted with the x_G
        terms (the default); or its JSON file.
    ship : str or Ship, optional
        The ship it was fitted for (default: the one the set names).  Particulars, masses, propeller,
        rudder and approach speed are kept.
    name : str, optional
        The new ship's name (default: the fitted ship's name, so the set's predictions and the ship
        file's simulations can be compared directly).

    Returns
    -------
    Ship
        Coefficients the set does not hold are 0 (as in the fitted model).

    Raises
    ------
    InputError
        A set with a coefficient that has no MMG ship-file field (e.g. ``lar35``), a fit with the origin
        at the CG (``xg=False``), a set fitted for another ship, or an added mass of the wrong sign.

    Examples
    --------
    >>> import shipid
    >>> fit = shipid.fit(shipid.read_tracks(shipid.sample_tracks_dir()), terms="mmg", h=1.0)
    >>> ident = shipid.ship_from_fit(fit)
    >>> round(ident.hull.Y_v, 3), round(ident.hull.R0, 4)
    (-0.315, 0.022)
    """
    from .regression.mmg_form import ship_from_fit as _sff

    res = read_coefficients(coefficients) if isinstance(coefficients, (str, Path)) else coefficients
    return _sff(res, _ship_of(res, ship), name=name)


def write_ship_file(coefficients: "FitResult | str | Path", path: "str | Path", *, ship: "str | Ship | None" = None,
                    name: str | None = None, overwrite: bool = False) -> Path:
    """Write `ship_from_fit` as a ship TOML file (with a comment header saying how it was identified)
    that `load_ship` and ``shipid simulate --ship PATH`` read; atomic, and an existing file is only
    replaced with ``overwrite=True``.  Parameters and errors as `ship_from_fit`."""
    from .regression.mmg_form import write_ship_file as _write

    res = read_coefficients(coefficients) if isinstance(coefficients, (str, Path)) else coefficients
    return _write(res, _ship_of(res, ship), path, overwrite=overwrite, name=name)


def bootstrap(fit_or_tracks, tracks=None, **kw):
    """Bootstrap / Monte-Carlo ensemble of a fit: coefficient intervals and correlations, and
    prediction bands of the IMO figures with the fraction of members that diverge.

    Parameters
    ----------
    fit_or_tracks : FitResult or Track or sequence of Track
        A fit (then give `tracks`, the tracks it was fitted on) or tracks (fitted first).
    tracks : sequence of Track, optional
        With a fit: its tracks.
    **kw
        ``n`` (members, >= 2), ``method`` ("noise" | "tracks" | "blocks"), ``level`` (0.9),
        ``seed``, ``noise`` (NoiseModel), ``block_length``, ``manoeuvres``, ``dt``, ``workers``,
        ``scheduler`` ("local" or "tcp://host:port"), ``ship``, ``terms`` and FitSettings fields;
        see `shipid.engine.uncertainty.bootstrap` (and its module docstring for the schemes and the
        block-length rule).

    Returns
    -------
    Ensemble
        ``.fit`` (the point fit holding ``.ensemble``; `write_coefficients` stores it),
        ``.intervals()``, ``.correlation()``, ``.bands``, ``.summary()``.

    Examples
    --------
    >>> import shipid
    >>> tracks = [t for t in shipid.read_tracks(shipid.sample_tracks_dir()) if "zigzag" in t.name]
    >>> ens = shipid.bootstrap(tracks, terms="linear", n=4, method="tracks", h=1.0,
    ...                        manoeuvres=[shipid.ZigZag(10)])
    >>> len(ens.fit.ensemble.members) + ens.fit.ensemble.failed
    4
    """
    from .uncertainty import bootstrap as _bootstrap

    return _bootstrap(fit_or_tracks, tracks, **kw)


def advise(coefficients: "FitResult | str | Path", tracks, *, ship: "str | Ship | None" = None, by: str | None = None,
           candidates=None, dt: float | None = None, speed: float | None = None, rps: float | None = None,
           target=None):
    """Manoeuvre-design advice: rank candidate trials by what they would add to a fit's information.

    Each candidate (turning circles 15/25/35 deg both sides, zig-zags 10/10, 20/20, 35/5, a
    pull-out, spiral points, an acceleration) is predicted with the fit, its regression rows are
    stacked under those of the fit's tracks (same h, filter and columns; column scaling of the
    current data held fixed), and the smallest scaled singular value per equation, the log-det
    (D-optimality) and the weakest directions are compared before and after (docs/advise.md).

    Parameters
    ----------
    coefficients : FitResult or path
        The current fit, or its JSON file.
    tracks : Track or sequence of Track
        The tracks it was fitted on: their rows are the current information.
    ship : str or Ship, optional
        Default: the ship the set was fitted for.
    by : {"min_sv", "d_opt", "min_sv_per_min", "d_opt_per_min", "target"}, optional
        Ranking: geometric mean over X, Y, N of the smallest singular value after / before
        (default), total log-det gain, either per minute of trial time, or (the default with
        `target`) the linearised standard deviation of the target figure after / before.
    target : str or (manoeuvre, figure), optional
        A prediction the next trial should make more certain: ``"turning:35:port"`` (tactical
        diameter), ``"zigzag:20:20"`` (first overshoot), ``"turning:35@advance_L"``; adds
        ``target_sd`` and ``target_ratio`` to the table (c-optimality, docs/advise.md).
    candidates : sequence of Candidate, optional
        Default ``shipid.engine.advise.candidate_trials(ship)``.
    dt, speed, rps : float, optional
        The candidates' simulation step (s) and approach condition (m/s, rps).

    Returns
    -------
    Advice
        ``.table`` (one row per candidate, best first; a candidate the fit cannot predict --
        diverged -- is ranked last with the reason), ``.best``, ``.words()``, ``.summary()``,
        ``.to_dict()``.

    Examples
    --------
    >>> import shipid
    >>> ship = shipid.load_ship("kvlcc2")
    >>> zz = shipid.simulate(ship, shipid.ZigZag(10)).track
    >>> adv = shipid.advise(shipid.fit([zz], ship, "lar35"), [zz])
    >>> adv.by, len(adv.table), adv.best.label
    ('min_sv', 12, 'zig-zag 35/5')
    """
    from .advise import advise as _advise
    from .track import Track

    res = read_coefficients(coefficients) if isinstance(coefficients, (str, Path)) else coefficients
    tracks = [tracks] if isinstance(tracks, Track) else list(tracks)
    return _advise(res, tracks, _ship_of(res, ship, tracks), candidates=candidates, by=by, dt=dt, speed=speed,
                   rps=rps, target=target)


def _ship_of(result, ship, tracks=()):
    from .ship import resolve_ship

    return resolve_ship(ship, tracks, fitted_for=result.ship,
                           definition=dict(result.provenance).get("ship_definition"))


def sample_tracks_dir() -> Path:
    """The folder of the KVLCC2 sample tracks installed with shipid."""
    from .samples import sample_tracks_dir as _dir

    return _dir()
