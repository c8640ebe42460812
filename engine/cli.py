"""Command line: `shipid simulate | metrics | samples | fit | predict | dashboard`.

Bad arguments or files: one line on stderr and exit status 2.  `predict` exits with 3 when the
fitted model diverges (the partial track is still written and marked in its metadata).
(`dashboard` imports the dashboard package lazily; the engine itself never imports viser/plotly.)
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

from .errors import InputError

EXIT_INPUT = 2
EXIT_DIVERGED = 3


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints the usage too)
        sys.stderr.write(f"shipid: error: {message}\n")
        raise SystemExit(EXIT_INPUT)


def _add_manoeuvre_args(p, required=True, ship_default="kvlcc2"):
    p.add_argument("--ship", default=ship_default,
                   help=f"ship preset name or TOML path (default {ship_default or 'the one the set was fitted for'})")
    p.add_argument("--manoeuvre", required=required, choices=("turning", "zigzag", "acceleration"))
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
    p.add_argument("--dt", type=float, default=None, metavar="S", help="integration step in s (default L/U/20 rounded: 2 s for KVLCC2)")
    p.add_argument("--method", choices=("rk4", "euler"), default="rk4")
    p.add_argument("--out", required=True, metavar="FILE.csv")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")


def _manoeuvre(args):
    from .sim import Acceleration, TurningCircle, ZigZag

    if args.manoeuvre == "turning":
        return TurningCircle(rudder_deg=35.0 if args.rudder is None else args.rudder, side=args.side)
    if args.manoeuvre == "zigzag":
        return ZigZag(rudder_deg=10.0 if args.rudder is None else args.rudder, switch_deg=args.heading,
                      first=args.side)
    return Acceleration(start_speed=args.start_speed)


def _check_rudder_arg(args):
    if args.rudder is not None and not (math.isfinite(args.rudder) and abs(args.rudder) < 90):
        raise InputError(f"--rudder must lie within +-90 deg, got {args.rudder}")
    if args.rudder is not None and args.rudder < 0:
        raise InputError("--rudder is a magnitude in deg; choose the direction with --side")


def _load_tracks(paths, fmt, mapping=None):
    from .io import load_track

    return [load_track(p, format=fmt, mapping=mapping) for p in paths]


def _check_out(path, force):
    if Path(path).exists() and not force:
        raise InputError(f"{path}: file exists (use --force to replace it)")


def _write_sim(result, out, force):
    from .io import write_track

    _check_out(out, force)
    write_track(result.track, out, overwrite=force)


def cmd_simulate(args):
    from .ship import load_ship
    from .sim import simulate

    _check_rudder_arg(args)
    ship = load_ship(args.ship)
    res = simulate(ship, _manoeuvre(args), speed=args.speed, rps=args.rps, duration=args.duration,
                   dt=args.dt, method=args.method, name=Path(args.out).stem)
    return _finish_run(res, args, "model")


def _finish_run(res, args, what: str) -> int:
    """Write the simulated track; exit status 3 (with the reason) if the run diverged."""
    _write_sim(res, args.out, args.force)
    print(f"wrote {args.out}: {len(res.track)} rows, {res.track.data['t_s'].iloc[-1]:.1f} s")
    if res.diverged:
        sys.stderr.write(f"shipid: {what} {res.reason} (partial track written, marked 'diverged')\n")
        return EXIT_DIVERGED
    return 0


def _json_default(o):
    if isinstance(o, float) and not math.isfinite(o):
        return None
    raise TypeError(type(o).__name__)


def cmd_metrics(args):
    from .metrics import track_metrics
    from .ship import load_ship

    track = _load_tracks([args.file], args.format, args.mapping)[0]
    ship = _ship_for(args.ship, [track])
    m = track_metrics(track, ship.L)
    if args.json:
        print(json.dumps(m, default=_json_default))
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

    paths = write_samples(args.out, ship_name=args.ship, overwrite=args.force)
    print(f"wrote {len(paths)} sample tracks to {args.out}")
    return 0


def _termset(args):
    from .regression.terms import TermSet, preset, preset_names

    spec = args.set
    if spec in preset_names() or spec.lower() in preset_names():
        ts = preset(spec)
    elif Path(spec).is_file():
        ts = TermSet.from_file(spec)
    else:
        ts = TermSet.from_names(spec, name="custom")
    if args.exclude:
        ts = ts.without([n for e in args.exclude for n in e.split(",") if n])
    return ts


def _ship_for(arg: str | None, tracks, what: str = "track"):
    """The ship: --ship, else the one named in the tracks' metadata (kvlcc2 if none).  A --ship at
    another scale than a track says it was recorded at is an error (lengths, masses would be wrong);
    another ship at the same scale is a warning."""
    from .ship import load_ship

    named = {t.meta.ship for t in tracks if t.meta.ship}
    if arg is None:
        if len(named) > 1:
            raise InputError(f"the {what}s name different ships ({', '.join(sorted(named))}): give --ship")
        arg = named.pop() if named else "kvlcc2"
    ship = load_ship(arg)
    for t in tracks:
        if t.meta.scale and abs(t.meta.scale / ship.scale - 1) > 1e-6:
            raise InputError(f"{what} '{t.name}' is at scale 1:{t.meta.scale:g} but ship '{ship.name}' is at "
                             f"1:{ship.scale:g}: choose a ship preset of the same scale with --ship")
        if t.meta.ship and t.meta.ship != ship.name:
            sys.stderr.write(f"shipid: warning: {what} '{t.name}' was recorded for ship '{t.meta.ship}', "
                             f"using '{ship.name}'\n")
    return ship


def _float(text, what):
    try:
        return float(text)
    except ValueError:
        raise InputError(f"{what}: expected a number, got '{text}'") from None


def _settings(args):
    from .regression import FitSettings, parse_rank

    if args.rank and args.rcond is not None:
        raise InputError("give either --rcond or --rank, not both")
    rcond, rcond_eq = 1e-9, ()
    if args.rcond is not None:
        if "=" in args.rcond:
            rcond_eq = tuple((k.strip(), _float(v, "--rcond")) for k, _, v in
                             (p.partition("=") for p in args.rcond.split(",")))
        else:
            rcond = _float(args.rcond, "--rcond")
    return FitSettings(h=args.h, filter=args.filter, rcond=rcond, rcond_eq=rcond_eq,
                       rank=parse_rank(args.rank), ridge=args.ridge, solver=args.solver, xg=args.xg,
                       known=args.known, trim_edges=args.trim_edges).validated()


def format_summary(result) -> str:
    """Readable fit summary: coefficients with primed values, condition numbers, unresolved words."""
    lines = [f"coefficient set '{result.set_name}' for ship '{result.ship}' "
             f"({dict(result.provenance).get('rows')} rows, h = {dict(result.provenance).get('h_s'):g} s, "
             f"x_G terms {'on' if result.xg else 'off'})"]
    nd = dict(result.nondimensional)
    from .regression.terms import si_unit

    for e in result.equations:
        r2 = "n/a" if e.r2 is None else f"{e.r2:.6f}"
        lines.append(f"\n{e.equation}: rank {e.rank}/{len(e.names)}, condition number {e.condition_number:.3g} "
                     f"(unscaled {e.condition_number_unscaled:.3g}), residual RMS {e.residual_rms:.4g}, R2 {r2}")
        for n, v, se in zip(e.names, e.values, e.std_errors):
            lines.append(f"  {n:<8} {v:>14.6g} {si_unit(n):<10} primed {nd[n]:>12.6f}  +- {se:.3g}")
        for n, v in e.fixed:
            lines.append(f"  {n:<8} {v:>14.6g} {si_unit(n):<10} primed {nd[n]:>12.6f}  (fixed)")
        for u in e.unresolved:
            lines.append(f"  unresolved (s = {u.singular_value:.2e}): {u.words}")
        for w in e.warnings:
            lines.append(f"  warning: {w}")
    return "\n".join(lines)


def cmd_fit(args):
    from .io.coeffile import load_fit, save_fit, to_csv
    from .regression import fit
    from .ship import load_ship

    ts = _termset(args)
    settings = _settings(args)
    fixed = None
    if args.fix:
        prev = load_fit(args.fix)
        fixed = dict(prev.coefficients)
        if args.fix_names:
            names = [n for n in args.fix_names.split(",") if n]
            missing = [n for n in names if n not in fixed]
            if missing:
                raise InputError(f"--fix-names: {', '.join(missing)} not in {args.fix}")
            fixed = {n: fixed[n] for n in names}
    tracks = _load_tracks(args.tracks, args.format, args.mapping)
    ship = _ship_for(args.ship, tracks)
    out = Path(args.out)
    _check_out(out, args.force)
    if args.csv:
        _check_out(args.csv, args.force)
    weights = None
    if args.weights:
        try:
            weights = [float(w) for w in args.weights.split(",")]
        except ValueError:
            raise InputError(f"--weights must be numbers separated by commas, got '{args.weights}'") from None
    result = fit(tracks, ship, ts, settings, fixed=fixed, weights=weights)
    save_fit(result, out, overwrite=args.force)
    if args.csv:
        Path(args.csv).write_text(to_csv(result), encoding="utf-8")
    print(format_summary(result))
    print(f"\nwrote {out}")
    return 0


def cmd_predict(args):
    from .io.coeffile import load_fit
    from .sim import predict
    from .ship import load_ship
    from .track import Track

    _check_rudder_arg(args)
    result = load_fit(args.coeffs)
    if args.ship is not None and args.ship != result.ship:
        raise InputError(f"{args.coeffs} was fitted for ship '{result.ship}', not '{args.ship}': its SI "
                         f"coefficients belong to that ship's size and mass (omit --ship or refit)")
    ship = load_ship(result.ship if args.ship is None else args.ship)
    unresolved = [u.words for e in result.equations for u in e.unresolved]
    if unresolved:
        sys.stderr.write(f"shipid: warning: the coefficient set has {len(unresolved)} unresolved direction(s) "
                         f"(e.g. {unresolved[0]}); its predictions are not determined by the fitted data\n")
    if args.replay:
        from .sim import replay_schedule

        if args.manoeuvre:
            raise InputError("give either --manoeuvre or --replay, not both")
        track = _load_tracks([args.replay], args.format, args.mapping)[0]
        sched, init = replay_schedule(track)
        d0 = track.data
        pose = (float(d0["x_m"].iloc[0]), float(d0["y_m"].iloc[0]), float(d0["psi_rad"].iloc[0]))
        res = predict(result, ship, sched, duration=args.duration, dt=args.dt, method=args.method,
                      name=Path(args.out).stem, initial=pose + tuple(init), speed=args.speed)
    else:
        if not args.manoeuvre:
            raise InputError("give --manoeuvre turning|zigzag|acceleration or --replay TRACK.csv")
        res = predict(result, ship, _manoeuvre(args), speed=args.speed, rps=args.rps, duration=args.duration,
                      dt=args.dt, method=args.method, name=Path(args.out).stem)
    return _finish_run(res, args, "fitted model")


def cmd_dashboard(args):
    from shipid.dashboard.app import main as run_dashboard  # lazy: viser/plotly only for this command

    run_dashboard(args.host, args.port, args.tracks, args.ship)
    return 0


def build_parser():
    p = _Parser(prog="shipid", description="Hydrodynamic coefficients from ship tracks (MMG, SVD).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    fmt_help = "track file format (default auto: shipid CSV, or SIMMAN 2008 HSVA/MARIN files)"
    fmts = ("auto", "shipid", "simman-hsva", "simman-marin", "mapped")
    map_help = "column mapping JSON for --format mapped (generic CSV import, see README)"

    s = sub.add_parser("simulate", help="simulate a manoeuvre with the ship's MMG model")
    _add_manoeuvre_args(s)
    s.set_defaults(func=cmd_simulate)

    m = sub.add_parser("metrics", help="IMO manoeuvre characteristics of a track")
    m.add_argument("file", metavar="FILE.csv")
    m.add_argument("--ship", default=None, help="ship preset (default: the track's, else kvlcc2)")
    m.add_argument("--json", action="store_true", help="print one JSON object")
    m.add_argument("--format", default="auto", choices=fmts, help=fmt_help)
    m.add_argument("--mapping", metavar="MAP.json", help=map_help)
    m.set_defaults(func=cmd_metrics)

    sm = sub.add_parser("samples", help="regenerate the sample tracks")
    sm.add_argument("--out", default="sample_tracks", metavar="DIR",
                    help="folder to write the tracks to (default ./sample_tracks)")
    sm.add_argument("--ship", default="kvlcc2")
    sm.add_argument("--force", action="store_true", help="overwrite existing files")
    sm.set_defaults(func=cmd_samples)

    f = sub.add_parser("fit", help="identify coefficients from tracks")
    f.add_argument("tracks", nargs="+", metavar="TRACK.csv")
    f.add_argument("--ship", default=None, help="ship preset (default: the tracks', else kvlcc2)")
    f.add_argument("--set", default="lar35", help="preset (lar35, taylor3, linear), a file, or NAME,NAME,...")
    f.add_argument("--exclude", action="append", default=[], metavar="NAME", help="switch off coefficients")
    f.add_argument("--h", type=float, default=None, metavar="S", help="differentiation step in s")
    f.add_argument("--filter", default="none", help="none | ma:N | savgol:N,P | rts (Kalman/RTS smoother, for measured tracks)")
    f.add_argument("--rcond", default=None,
                   help="relative singular-value threshold (default 1e-9), or per equation X=r,Y=r,N=r")
    f.add_argument("--rank", default=None, help="rank per equation, e.g. X=8,Y=12,N=12")
    f.add_argument("--ridge", type=float, default=0.0, metavar="K", help="ridge factor on the scaled matrix")
    f.add_argument("--solver", choices=("svd", "lstsq"), default="svd")
    f.add_argument("--xg", dest="xg", action="store_true", default=True, help="x_G rigid-body terms (default)")
    f.add_argument("--no-xg", dest="xg", action="store_false", help="origin at the CG (x_G = 0), as the thesis")
    f.add_argument("--known", choices=("auto", "model", "thrust", "columns"), default="auto")
    f.add_argument("--trim-edges", type=int, default=0, metavar="K",
                   help="drop K rows at each end of every track (one-sided difference rows)")
    f.add_argument("--fix", metavar="COEFFS.json", help="sequential fit: fix coefficients of an earlier fit")
    f.add_argument("--fix-names", metavar="NAME,...", help="with --fix: only these coefficients")
    f.add_argument("--weights", metavar="W,W,...", help="row weight per track (default all 1)")
    f.add_argument("--format", default="auto", choices=fmts, help=fmt_help)
    f.add_argument("--mapping", metavar="MAP.json", help=map_help)
    f.add_argument("--out", required=True, metavar="COEFFS.json")
    f.add_argument("--csv", metavar="COEFFS.csv", help="also export a CSV table")
    f.add_argument("--force", action="store_true", help="overwrite existing output files")
    f.set_defaults(func=cmd_fit)

    pr = sub.add_parser("predict", help="simulate a manoeuvre with a fitted coefficient set")
    pr.add_argument("coeffs", metavar="COEFFS.json")
    _add_manoeuvre_args(pr, required=False, ship_default=None)
    pr.add_argument("--replay", metavar="TRACK.csv", help="replay this track's rudder and rps (instead of --manoeuvre)")
    pr.add_argument("--format", default="auto", choices=fmts, help=fmt_help)
    pr.add_argument("--mapping", metavar="MAP.json", help=map_help)
    pr.set_defaults(func=cmd_predict)

    d = sub.add_parser("dashboard", help="start the browser dashboard")
    d.add_argument("--host", default="127.0.0.1", help="0.0.0.0 serves the network")
    d.add_argument("--port", type=int, default=8080)
    d.add_argument("--tracks", default=None, metavar="DIR",
                   help="folder of tracks (default: the sample tracks installed with shipid)")
    d.add_argument("--ship", default="kvlcc2")
    d.set_defaults(func=cmd_dashboard)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as e:
        sys.stderr.write(f"shipid: error: {' '.join(str(e).split())}\n")
        return EXIT_INPUT
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
