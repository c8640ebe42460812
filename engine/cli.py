"""Command line: `shipid simulate | metrics | samples | fit | predict | validate | advise | dashboard`.

Argument parsing only: every check lives in the library (ship/scale consistency, rudder and
manoeuvre checks, term sets, output targets), and the fit options are built from their one
definition in `FitSettings` (engine/options.py).  Bad arguments or files: one line on stderr and
exit status 2; library warnings are one line each ("shipid: warning: ...").  `predict` exits with 3
when the fitted model diverges (the partial track is still written and marked in its metadata);
`validate` exits with 1 when a --tolerance is exceeded.
Modules load lazily per command, so `shipid metrics` does not pay for the simulator or scipy.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path

from .errors import InputError, ShipidWarning

EXIT_INPUT = 2
EXIT_DIVERGED = 3
EXIT_TOLERANCE = 1
EXIT_INTERNAL = 70          # EX_SOFTWARE
FORMATS = ("auto", "shipid", "simman-hsva", "simman-marin", "mapped")   # = engine.io.FORMATS (test_options)
MANOEUVRES = ("turning", "zigzag", "acceleration")                      # = engine.sim.MANOEUVRES


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints the usage too)
        sys.stderr.write(f"shipid: error: {message}\n")
        raise SystemExit(EXIT_INPUT)


# ------------------------------------------------------------------------ options from their definition
def add_options(parser, cls) -> None:
    """Command-line arguments for the fields of a settings dataclass declared with `option`."""
    from .options import options

    for name, (default, opt) in options(cls).items():
        if opt.cli is None:
            continue
        shown = "" if default in (None, (), "") else f" (default {default})"
        if isinstance(default, bool):
            parser.add_argument(opt.cli, dest=name, action=argparse.BooleanOptionalAction, default=argparse.SUPPRESS,
                                help=opt.help)
        else:
            parser.add_argument(opt.cli, dest=name, default=argparse.SUPPRESS, choices=opt.choices or None,
                                metavar=opt.metavar, help=opt.help + shown)


def settings_from(args, cls):
    """The settings dataclass from the parsed arguments (fields not given keep their defaults)."""
    from .options import options

    values = {}
    given = []
    for name, (_, opt) in options(cls).items():
        if opt.cli is None or not hasattr(args, name):
            continue
        given.append(opt.cli)
        raw = getattr(args, name)
        values.update(opt.parse(raw) if opt.parse is not None and isinstance(raw, str) else {name: raw})
    if "--rcond" in given and "--rank" in given:
        raise InputError("give either --rcond or --rank, not both")
    return cls(**values).validated()


# ------------------------------------------------------------------------ shared arguments
def _add_manoeuvre_args(p, required=True, ship_default="kvlcc2"):
    p.add_argument("--ship", default=ship_default,
                   help=f"ship preset name or TOML path (default {ship_default or 'the one the set was fitted for'})")
    p.add_argument("--manoeuvre", required=required, choices=MANOEUVRES)
    p.add_argument("--rudder", type=float, default=None, metavar="DEG",
                   help="rudder angle in deg (turning default 35, zigzag default 10)")
    p.add_argument("--heading", type=float, default=None, metavar="DEG",
                   help="zig-zag switching heading change in deg (default = rudder)")
    p.add_argument("--side", choices=("starboard", "port"), default="starboard",
                   help="turning side, or first rudder direction of a zig-zag")
    p.add_argument("--speed", type=float, default=None, metavar="M_S", help="approach speed in m/s")
    p.add_argument("--start-speed", type=float, default=None, metavar="M_S",
                   help="acceleration: steady start speed in m/s (default half the approach speed)")
    p.add_argument("--rps", type=float, default=None, help="propeller rps (default: trimmed for --speed)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="duration in s")
    p.add_argument("--dt", type=float, default=None, metavar="S",
                   help="integration step in s (default L/U/20 rounded: 2 s for KVLCC2)")
    p.add_argument("--method", choices=("rk4", "euler"), default="rk4")
    p.add_argument("--out", required=True, metavar="FILE.csv")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")


def _add_track_format_args(p):
    p.add_argument("--format", default="auto", choices=FORMATS,
                   help="track file format (default auto: shipid CSV, or SIMMAN 2008 HSVA/MARIN files)")
    p.add_argument("--mapping", metavar="MAP.json", help="column mapping JSON for --format mapped (README)")


def _manoeuvre(args):
    from .sim import standard_manoeuvre

    return standard_manoeuvre(args.manoeuvre, rudder_deg=args.rudder, heading_deg=args.heading, side=args.side,
                              start_speed=args.start_speed)


def _load_tracks(paths, fmt, mapping=None):
    from .io import expand_track_paths

    return expand_track_paths(paths, format=fmt, mapping=mapping)


def _finish_run(res, args, what: str) -> int:
    """Write the simulated track; exit status 3 (with the reason) if the run diverged."""
    from .io import write_track

    if res.diverged and len(res.track) < 2:
        sys.stderr.write(f"shipid: {what} {res.reason} (nothing written: the run stopped within its first step)\n")
        return EXIT_DIVERGED
    write_track(res.track, args.out, overwrite=args.force, flag="--force")
    print(f"wrote {args.out}: {len(res.track)} rows, {res.track.data['t_s'].iloc[-1]:.1f} s")
    if res.diverged:
        sys.stderr.write(f"shipid: {what} {res.reason} (partial track written, marked 'diverged')\n")
        return EXIT_DIVERGED
    return 0


def _progress():
    """A one-line progress display on stderr for long library work (only on a terminal)."""
    if not sys.stderr.isatty():
        return None

    def show(frac: float, text: str) -> None:
        sys.stderr.write(f"\r  {100 * frac:5.1f} % {text[:70]:<70}")
        if frac >= 1:
            sys.stderr.write("\r" + " " * 80 + "\r")
        sys.stderr.flush()
    return show


def json_ready(o):
    """A copy of `o` that is valid JSON: non-finite floats become null, tuples lists, numpy
    scalars Python numbers (Python's json would write NaN / Infinity, which is not JSON)."""
    import numpy as np

    if isinstance(o, dict):
        return {str(k): json_ready(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [json_ready(v) for v in o]
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def _print_json(obj) -> None:
    print(json.dumps(json_ready(obj), allow_nan=False))


# ------------------------------------------------------------------------ commands
def cmd_simulate(args):
    from .io.output import check_output
    from .ship import load_ship
    from .sim import simulate

    check_output(args.out, args.force)
    ship = load_ship(args.ship)
    res = simulate(ship, _manoeuvre(args), speed=args.speed, rps=args.rps, duration=args.duration,
                   dt=args.dt, method=args.method, name=Path(args.out).stem)
    if ship.envelope:               # an identified ship file (fit --ship-out): where the run extrapolates
        from .sim.predict import envelope_guard

        res = envelope_guard(res, dict(ship.envelope), ship)
    return _finish_run(res, args, "model")


def cmd_metrics(args):
    from .metrics import track_metrics
    from .ship import resolve_ship

    track = _load_tracks([args.file], args.format, args.mapping)[0]
    ship = resolve_ship(args.ship, [track])
    m = track_metrics(track, ship.L)
    if args.json:
        _print_json(m)
    else:
        for k, v in m.items():
            if k == "imo":
                for crit, d in v.items():
                    print(f"  IMO {crit}: {d['value']:.3g} (limit {d['limit']:.3g}) {'pass' if d['pass'] else 'FAIL'}")
            else:
                print(f"{k}: {v}")
    return 0


def cmd_samples(args):
    from .samples import write_samples

    paths = write_samples(args.out, ship_name=args.ship, overwrite=args.force, flag="--force")
    print(f"wrote {len(paths)} sample tracks to {args.out}")
    return 0


def cmd_fit(args):
    from .io.coeffile import load_fit
    from .io.output import check_output
    from .options import parse_number
    from .regression import FitSettings, fit, term_set
    from .ship import resolve_ship

    terms = term_set(args.set, args.exclude)
    settings = settings_from(args, FitSettings)
    fixed = None
    if args.fix:
        from .factors import fixable_coefficients

        fixed = fixable_coefficients(load_fit(args.fix), f"--fix {args.fix}")
        if args.fix_names:
            names = [n for n in args.fix_names.split(",") if n]
            missing = [n for n in names if n not in fixed]
            if missing:
                raise InputError(f"--fix-names: {', '.join(missing)} not in {args.fix}")
            fixed = {n: fixed[n] for n in names}
    elif args.fix_names:
        raise InputError("--fix-names needs --fix COEFFS.json")
    weights = None
    if args.weights:
        weights = [parse_number(w, "--weights") for w in args.weights.split(",")]
    check_output(args.out, args.force)
    if args.csv:
        check_output(args.csv, args.force)
    if args.ship_out:                       # refused before any work unless the set maps onto a ship file
        from .regression.mmg_form import check_mappable

        check_mappable(list(terms.names) + list(fixed or {}), f"--set {args.set}" + (" with --fix" if fixed else ""),
                       xg=settings.xg)
        check_output(args.ship_out, args.force)
    n_boot = _check_bootstrap(args)
    tracks = _load_tracks(args.tracks, args.format, args.mapping)
    ship = resolve_ship(args.ship, tracks, check=False)      # fit() checks the tracks against it
    refined = None
    if args.refine:
        from .refine import RefineSettings, refine
        from .regression.data import regression_data

        refine_settings = settings_from(args, RefineSettings)
        data = regression_data(tracks, ship, settings, weights)
        result = fit(tracks, ship, terms, settings, fixed=fixed, weights=weights, data=data, progress=_progress())
        refined = refine(result, tracks, ship, refine_settings, data=data, progress=_progress())
        result = refined.fit
    else:
        result = fit(tracks, ship, terms, settings, fixed=fixed, weights=weights, progress=_progress())
    ensemble = None
    if n_boot:
        from .uncertainty import bootstrap

        ensemble = bootstrap(result, tracks, ship=ship, n=n_boot, method=args.bootstrap_method, seed=args.seed,
                             workers=args.workers, scheduler=args.scheduler)
        result = ensemble.fit
    from .io.coeffile import to_csv, to_json
    from .io.output import write_files

    outputs = [(args.out, to_json(result) + "\n")] + ([(args.csv, to_csv(result))] if args.csv else [])
    if args.ship_out:
        from .regression.mmg_form import ship_file_text

        outputs.append((args.ship_out, ship_file_text(result, ship)))
    write_files(outputs, overwrite=args.force, flag="--force")      # all or none
    print(result.summary())
    if refined is not None:
        print("\n" + refined.summary())
    if ensemble is not None:
        print("\n" + ensemble.summary())
    print(f"\nwrote {args.out}" + (f" and {args.ship_out} (the ship file with the identified MMG hull)"
                                   if args.ship_out else ""))
    return 0


def _check_bootstrap(args) -> int:
    """--bootstrap N (N >= 2) with its executor options, checked before any work; 0 when not asked."""
    from .batch import check_executor

    if args.bootstrap is None:
        if args.workers is not None or args.scheduler is not None:
            raise InputError("--workers and --scheduler go with --bootstrap N")
        return 0
    from .options import parse_int

    n = parse_int(args.bootstrap, "--bootstrap")
    if n < 2:
        raise InputError(f"--bootstrap: the ensemble needs at least 2 members, got {n}")
    if args.refine:
        raise InputError("--bootstrap with --refine is not supported: the members would be SVD refits "
                         "of a refined set")
    workers = None if args.workers is None else parse_int(args.workers, "--workers")
    if workers is not None and workers < 1:
        raise InputError("--workers: must be >= 1")
    args.workers = workers if workers is not None else (None if args.scheduler else 1)
    if args.scheduler == "local" and workers is None:
        args.workers = None
    check_executor(args.workers, args.scheduler)
    return n


def _print_bands(result, ship, args, man, **kw) -> None:
    """--bands: the IMO-figure bands, the track band in one line, and with --bands-out its table."""
    from .bands import track_bands
    from .io.output import write_text
    from .uncertainty import bands_text, prediction_bands

    bands = prediction_bands(result, [man], ship, dt=args.dt, **kw)
    print(bands_text(bands, result.ensemble.level, result.ensemble.interval_rule))
    tb = track_bands(result, man, ship, dt=args.dt, duration=args.duration, **kw)
    print(f"track band ({tb.manoeuvre}): {tb.reason}")
    if tb.drawn:
        d = tb.time
        width = (d["offset_hi_m"] - d["offset_lo_m"]).to_numpy()
        k = int(width.argmax())
        dpsi = (d["psi_deg_hi"] - d["psi_deg_lo"]).to_numpy()
        print(f"  widest across-track band {width[k]:.3g} m ({width[k] / ship.L:.3g} L) at t = {d['t_s'].iloc[k]:.0f} s; "
              f"widest heading band {dpsi.max():.3g} deg")
    if args.bands_out:
        write_text(args.bands_out, tb.time.to_csv(index=False, float_format="%.6g"), overwrite=args.force,
                   flag="--force")
        print(f"wrote {args.bands_out}: {len(tb.time)} rows (t_s; u_mps, v_mps, r_degps, psi_deg, delta_deg, U_mps, "
              f"beta_deg with _lo/_median/_hi; offset_lo_m/offset_hi_m across the track, + to starboard; count)")


def _used(res, ship, args, like=None) -> str:
    """What a simulation ran at, and where each value came from."""
    ex = dict(res.track.meta.extra)
    src_speed = "--speed" if args.speed is not None else ("the track" if like else "ship file")
    if args.rps is not None:
        src_rps = "--rps"
    elif like:
        src_rps = "measured"
    elif ex.get("manoeuvre") == "schedule" or args.replay:
        src_rps = "replayed"
    else:
        src_rps = f"trimmed for X = 0 at the approach speed with the MMG model of ship '{ship.name}'"
    src_rate = "measured" if like is not None and like.rudder_rate is not None else "ship file"
    src_dt = "--dt" if args.dt is not None else "default L/U/20 rounded"
    return (f"used: speed {ex.get('approach_speed_mps', float('nan')):.4g} m/s ({src_speed}), "
            f"rps {ex.get('rps', float('nan')):.4g} ({src_rps}), rudder rate "
            f"{ex.get('rudder_rate_degps', float('nan')):.3g} deg/s ({src_rate}), dt {ex.get('dt_s', float('nan')):g} s "
            f"({src_dt})")


def cmd_predict(args):
    from .io.coeffile import load_fit
    from .io.output import check_output
    from .ship import resolve_ship
    from .sim import predict, replay

    check_output(args.out, args.force)
    if args.bands_out:
        args.bands = True
        check_output(args.bands_out, args.force)
        if Path(args.bands_out).resolve() == Path(args.out).resolve():
            raise InputError("--bands-out must be another file than --out")
    result = load_fit(args.coeffs)
    if args.bands and result.ensemble is None:
        raise InputError(f"--bands: {args.coeffs} holds no bootstrap ensemble (fit it with --bootstrap N)")
    if args.bands and args.replay:
        raise InputError("--bands goes with --manoeuvre or --like (a replay has no IMO figures)")
    given = [o for o, v in (("--manoeuvre", args.manoeuvre), ("--replay", args.replay), ("--like", args.like)) if v]
    if len(given) > 1:
        raise InputError(f"give one of --manoeuvre, --replay, --like, not {' and '.join(given)}")
    cond = None
    if args.replay:
        track = _load_tracks([args.replay], args.format, args.mapping)[0]
        ship = resolve_ship(args.ship, [track], fitted_for=result.ship,
                           definition=dict(result.provenance).get("ship_definition"))
        res = replay(result, track, ship, duration=args.duration, dt=args.dt, method=args.method,
                     name=Path(args.out).stem, speed=args.speed)
    elif args.like:
        from .condition import measured_condition

        track = _load_tracks([args.like], args.format, args.mapping)[0]
        ship = resolve_ship(args.ship, fitted_for=result.ship,
                           definition=dict(result.provenance).get("ship_definition"))
        if track.meta.scale and abs(track.meta.scale / ship.scale - 1) > 1e-6:
            from .track import froude_scale_track

            print(f"note: track at scale 1:{track.meta.scale:g} Froude-scaled to the ship's 1:{ship.scale:g}")
            track = froude_scale_track(track, ship.scale, ship=ship.name)
        cond = measured_condition(track, ship)
        print(f"measured condition of {track.name}: {cond.describe()}")
        res = predict(result, ship, cond.manoeuvre, speed=cond.speed if args.speed is None else args.speed,
                      rps=cond.rps if args.rps is None else args.rps, rudder_rate=cond.rudder_rate,
                      duration=args.duration, dt=args.dt, method=args.method, name=Path(args.out).stem)
        if args.bands:
            _print_bands(result, ship, args, cond.manoeuvre, speed=cond.speed if args.speed is None else args.speed,
                         rps=cond.rps if args.rps is None else args.rps, rudder_rate=cond.rudder_rate)
    else:
        if not args.manoeuvre:
            raise InputError("give --manoeuvre turning|zigzag|acceleration, --replay TRACK or --like TRACK")
        ship = resolve_ship(args.ship, fitted_for=result.ship,
                           definition=dict(result.provenance).get("ship_definition"))
        res = predict(result, ship, _manoeuvre(args), speed=args.speed, rps=args.rps, duration=args.duration,
                      dt=args.dt, method=args.method, name=Path(args.out).stem)
        if args.bands:
            _print_bands(result, ship, args, _manoeuvre(args), speed=args.speed, rps=args.rps)
    print(_used(res, ship, args, like=cond))
    return _finish_run(res, args, "fitted model")


def cmd_validate(args):
    from .io.coeffile import load_fit
    from .io.output import check_output
    from .ship import resolve_ship
    from .validate import parse_tolerance, validate

    tol = parse_tolerance(args.tolerance) if args.tolerance else None
    for out in (args.png, args.html):
        if out:
            check_output(out, args.force)
    result = load_fit(args.coeffs)
    tracks = _load_tracks(args.tracks, args.format, args.mapping)
    # tracks at another scale are Froude-scaled to the set's ship by validate (and say so)
    ship = resolve_ship(args.ship, tracks, fitted_for=result.ship,
                        definition=dict(result.provenance).get("ship_definition"), check=False)
    val = validate(result, tracks, ship, dt=args.dt, name=Path(args.coeffs).name)
    if args.json:
        _print_json(val.to_dict())
    else:
        print(val.table())
    if args.png or args.html:
        from shipid.dashboard.validation_report import write_validation_html, write_validation_png

        if args.html:
            write_validation_html(val, ship, args.html, overwrite=args.force)
            print(f"wrote {args.html}", file=sys.stderr if args.json else sys.stdout)
        if args.png:
            write_validation_png(val, ship, args.png, overwrite=args.force)
            print(f"wrote {args.png}", file=sys.stderr if args.json else sys.stdout)
    if tol is not None:
        bad = val.exceeded(tol)
        for b in bad:
            sys.stderr.write(f"shipid: tolerance exceeded: {b}\n")
        if bad:
            return EXIT_TOLERANCE
    return 0


def cmd_advise(args):
    """Rank candidate trials by what they would add to a fit (engine/advise.py, docs/advise.md)."""
    from .advise import advise
    from .ship import resolve_ship

    top = None
    if args.top is not None:
        from .options import parse_int

        top = parse_int(args.top, "--top")
        if top < 1:
            raise InputError(f"--top: must be >= 1, got {top}")
    if args.dt is not None and not (math.isfinite(args.dt) and args.dt > 0):
        raise InputError(f"--dt: must be > 0 s, got {args.dt}")
    tracks = _load_tracks(args.tracks, args.format, args.mapping)
    out = sys.stderr if args.json else sys.stdout
    if args.coefficients:
        from .io.coeffile import load_fit

        result = load_fit(args.coefficients)
        ship = resolve_ship(args.ship, tracks, fitted_for=result.ship,
                            definition=dict(result.provenance).get("ship_definition"), check=False)
    else:
        from .regression import FitSettings, fit, term_set

        ship = resolve_ship(args.ship, tracks, check=False)
        result = fit(tracks, ship, term_set(args.set), FitSettings())
        print(f"fitted set '{result.set_name}' to the {len(tracks)} track(s) with the default settings "
              f"(h = {dict(result.provenance)['h_s']:g} s); give --coefficients FILE to advise on another fit",
              file=out)
    adv = advise(result, tracks, ship, by=args.by, dt=args.dt, target=args.target)
    if args.json:
        _print_json(adv.to_dict(top))
    else:
        print(adv.summary(top))
    return 0


def cmd_dashboard(args):
    from shipid.dashboard.app import main as run_dashboard  # lazy: viser/plotly only for this command

    run_dashboard(args.host, args.port, args.tracks, args.ship, args.mapping)
    return 0


def build_parser():
    from .regression.settings import FitSettings

    p = _Parser(prog="shipid", description="Hydrodynamic coefficients from ship tracks (MMG, SVD). "
                "Errors are one line (exit 2); add --debug anywhere for the traceback.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("simulate", help="simulate a manoeuvre with the ship's MMG model")
    _add_manoeuvre_args(s)
    s.set_defaults(func=cmd_simulate)

    m = sub.add_parser("metrics", help="IMO manoeuvre characteristics of a track")
    m.add_argument("file", metavar="FILE.csv")
    m.add_argument("--ship", default=None, help="ship preset or TOML path (default: the track's, else kvlcc2)")
    m.add_argument("--json", action="store_true", help="print one JSON object")
    _add_track_format_args(m)
    m.set_defaults(func=cmd_metrics)

    sm = sub.add_parser("samples", help="write the sample tracks (deterministic regeneration)")
    sm.add_argument("--out", default="sample_tracks", metavar="DIR",
                    help="folder to write the tracks to (default ./sample_tracks)")
    sm.add_argument("--ship", default="kvlcc2")
    sm.add_argument("--force", action="store_true", help="overwrite existing files")
    sm.set_defaults(func=cmd_samples)

    f = sub.add_parser("fit", help="identify coefficients from tracks")
    f.add_argument("tracks", nargs="+", metavar="TRACK", help="track files and/or folders of tracks")
    f.add_argument("--ship", default=None, help="ship preset or TOML path (default: the tracks', else kvlcc2)")
    f.add_argument("--set", default="lar35", help="preset (lar35, taylor3, linear, mmg), a file, or NAME,NAME,...")
    f.add_argument("--exclude", action="append", default=[], metavar="NAME", help="switch off coefficients")
    add_options(f, FitSettings)
    f.add_argument("--refine", action="store_true",
                   help="after the SVD fit, output-error refinement on the tracks (multiple shooting; "
                        "docs/identification.md#output-error-refinement)")
    from .refine import RefineSettings

    add_options(f, RefineSettings)
    f.add_argument("--bootstrap", metavar="N", help="also an ensemble of N refits (>= 2): coefficient intervals "
                   "and prediction bands, stored in the coefficient file (docs/identification.md#uncertainty)")
    f.add_argument("--bootstrap-method", default="auto", choices=("auto", "tracks", "blocks", "noise"),
                   help="resampling: whole tracks, time blocks of the tracks, or Monte-Carlo over the measurement "
                        "noise on replayed tracks (default auto: tracks with 3 or more tracks, else blocks)")
    f.add_argument("--seed", type=int, default=0, help="seed of the bootstrap ensemble (default 0)")
    f.add_argument("--workers", metavar="N", help="with --bootstrap: local worker processes (default 1), or the "
                   "Dask LocalCluster size with --scheduler local")
    f.add_argument("--scheduler", metavar="tcp://HOST:PORT|local",
                   help="with --bootstrap: run the members on this Dask scheduler (needs shipid[dask])")
    f.add_argument("--fix", metavar="COEFFS.json", help="sequential fit: fix coefficients of an earlier fit")
    f.add_argument("--fix-names", metavar="NAME,...", help="with --fix: only these coefficients")
    f.add_argument("--weights", metavar="W,W,...", help="row weight per track (default all 1)")
    _add_track_format_args(f)
    f.add_argument("--out", required=True, metavar="COEFFS.json")
    f.add_argument("--csv", metavar="COEFFS.csv", help="also export a CSV table")
    f.add_argument("--ship-out", metavar="SHIP.toml", help="also write the ship file with the fitted MMG hull "
                   "derivatives and added masses (only for a set in the MMG form: --set mmg)")
    f.add_argument("--force", action="store_true", help="overwrite existing output files")
    f.set_defaults(func=cmd_fit)

    pr = sub.add_parser("predict", help="simulate a manoeuvre with a fitted coefficient set")
    pr.add_argument("coeffs", metavar="COEFFS.json")
    _add_manoeuvre_args(pr, required=False, ship_default=None)
    pr.add_argument("--replay", metavar="TRACK", help="replay this track's measured rudder and rps (instead of --manoeuvre)")
    pr.add_argument("--like", metavar="TRACK", help="the track's manoeuvre at its measured condition: approach speed, "
                                                   "rps, rudder rate, reversals past the switching heading")
    pr.add_argument("--bands", action="store_true", help="also print the band of the IMO figures over the "
                    "bootstrap ensemble the coefficient file holds (fit --bootstrap N), and of the track")
    pr.add_argument("--bands-out", metavar="FILE.csv", help="write the track's band table (time series bands and "
                    "the across-track envelope over the ensemble; implies --bands)")
    _add_track_format_args(pr)
    pr.set_defaults(func=cmd_predict)

    v = sub.add_parser("validate", help="compare a coefficient set with measured tracks (prediction at the measured "
                                        "condition and replay)")
    v.add_argument("coeffs", metavar="COEFFS.json")
    v.add_argument("tracks", nargs="+", metavar="TRACK", help="measured track files and/or folders")
    v.add_argument("--ship", default=None, help="ship preset or TOML path (default: the one the set was fitted for)")
    v.add_argument("--dt", type=float, default=None, metavar="S", help="integration step in s (default L/U/20 rounded)")
    v.add_argument("--json", action="store_true", help="print one JSON object")
    v.add_argument("--png", metavar="FILE.png", help="write plan view and time series, measured vs predicted")
    v.add_argument("--html", metavar="FILE.html", help="write a self-contained HTML page of the comparison")
    v.add_argument("--tolerance", metavar="FIG=VAL,...",
                   help="exit 1 when exceeded: overshoot=DEG, advance=%%, transfer=%%, td=%%, psi_rms=DEG, position_rms=L")
    v.add_argument("--force", action="store_true", help="overwrite existing output files")
    _add_track_format_args(v)
    v.set_defaults(func=cmd_validate)

    a = sub.add_parser("advise", help="rank candidate trials by what they would add to a fit (manoeuvre design, "
                                      "docs/advise.md)")
    a.add_argument("tracks", nargs="+", metavar="TRACK", help="the tracks the set was fitted on (files and/or folders)")
    a.add_argument("--coefficients", metavar="COEFFS.json",
                   help="the fitted set (shipid fit); default: fit --set to the tracks with the default settings")
    a.add_argument("--set", default="lar35", help="without --coefficients: the set fitted (default lar35)")
    a.add_argument("--ship", default=None, help="ship preset or TOML path (default: the one the set was fitted for, "
                                                "else the tracks')")
    from .advise import RANKINGS

    a.add_argument("--by", default=None, choices=tuple(RANKINGS),
                   help="ranking: min_sv (geometric mean over X, Y, N of the smallest scaled singular value after / "
                        "before; the default), d_opt (log-det gain), either per minute of trial, or target "
                        "(the default with --target)")
    a.add_argument("--target", metavar="MANOEUVRE", default=None,
                   help="rank by how much each trial reduces the linearised standard deviation of this predicted "
                        "figure (c-optimality): turning[:RUDDER[:SIDE]] (tactical diameter) or "
                        "zigzag[:RUDDER[:SWITCH[:SIDE]]] (first overshoot), optionally @FIGURE, e.g. "
                        "turning:35:port@advance_L")
    a.add_argument("--top", metavar="N", help="show only the N best trials")
    a.add_argument("--dt", type=float, default=None, metavar="S",
                   help="simulation step of the candidates in s (default: the largest h/k not above L/U/20)")
    a.add_argument("--json", action="store_true", help="print one JSON object")
    _add_track_format_args(a)
    a.set_defaults(func=cmd_advise)

    d = sub.add_parser("dashboard", help="start the browser dashboard")
    d.add_argument("--host", default="127.0.0.1", help="0.0.0.0 serves the network")
    d.add_argument("--port", type=int, default=8080)
    d.add_argument("--tracks", default=None, metavar="DIR",
                   help="folder of tracks (default: the sample tracks installed with shipid)")
    d.add_argument("--ship", default=None, help="ship preset or TOML path (default: the one the tracks name)")
    d.add_argument("--mapping", metavar="MAP.json", help="column mapping for the logs in --tracks that are not "
                                                         "shipid CSV or SIMMAN files (README)")
    d.set_defaults(func=cmd_dashboard)
    return p


def _show_warning(message, category, filename, lineno, file=None, line=None):
    if issubclass(category, ShipidWarning):
        sys.stderr.write(f"shipid: warning: {' '.join(str(message).split())}\n")
    else:  # pragma: no cover - a library's own warning, shown as usual
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


#: exceptions a user's files, arguments or machine can cause, beside InputError: one line, exit 2
_USER_FAULTS = (OSError, MemoryError, RecursionError, UnicodeError, OverflowError)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    if debug:
        argv.remove("--debug")
    args = build_parser().parse_args(argv)
    warnings.showwarning = _show_warning
    warnings.simplefilter("always", ShipidWarning)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        return 130
    except Exception as e:                         # noqa: BLE001 - the one error path of the CLI
        if debug:
            raise
        msg = " ".join(str(e).split()) or e.__class__.__name__
        if isinstance(e, InputError):
            sys.stderr.write(f"shipid: error: {msg}\n")
            return EXIT_INPUT
        if isinstance(e, _USER_FAULTS):
            where = f"{e.filename}: " if getattr(e, "filename", None) else ""
            what = getattr(e, "strerror", None) or msg
            sys.stderr.write(f"shipid: error: {where}{what} ({e.__class__.__name__})\n")
            return EXIT_INPUT
        sys.stderr.write(f"shipid: internal error: {e.__class__.__name__}: {msg} (this is a bug: please report it with "
                         f"the output of the same command with --debug)\n")
        return EXIT_INTERNAL


if __name__ == "__main__":
    raise SystemExit(main())
