"""Start-up time of the command line: wall time of whole `shipid ...` processes (median and best of N).

What a user waits for when scripting many small calls: interpreter start, imports, the work.
Commands: `--help`, `metrics FILE` (target < 0.7 s on an idle machine: it needs no simulator, no
scipy, no plotting), `metrics FILE --json`, `fit` of the linear set on one track, `simulate` of a
turn (loads the compiled simulator from numba's on-disk cache).  Also prints which heavy packages
each command imports (python -X importtime), the reason for any slowness.

Optionally the same commands on another checkout (e.g. the layout before the shipid namespace):
    python benchmarks/cli_startup.py --repeats 15
    python benchmarks/cli_startup.py --old-tree /tmp/old --old-module engine.cli
(--old-tree is put on PYTHONPATH and run as `python -m <old-module>`.)
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("scipy.signal", "scipy.optimize", "scipy.interpolate", "numba", "plotly", "viser", "pandas")


def commands(samples: Path, tmp: Path):
    turn = samples / "turning_35_starboard.csv"
    return [
        ("--help", ["--help"]),
        ("metrics FILE", ["metrics", str(turn)]),
        ("metrics FILE --json", ["metrics", str(turn), "--json"]),
        ("fit (linear, 1 track)", ["fit", str(turn), "--set", "linear", "--out", str(tmp / "c.json"), "--force"]),
        ("simulate turning", ["simulate", "--manoeuvre", "turning", "--out", str(tmp / "t.csv"), "--force"]),
    ]


def run(prefix, args, env, repeats, cwd=None):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = subprocess.run(prefix + args, env=env, capture_output=True, text=True, cwd=cwd)
        times.append(time.perf_counter() - t0)
        if r.returncode != 0:
            raise SystemExit(f"{' '.join(args)} failed: {r.stderr.strip()}")
    return statistics.median(times), min(times)


def heavy_imports(prefix, args, env, cwd=None):
    r = subprocess.run(prefix[:1] + ["-X", "importtime"] + prefix[1:] + args, env=env, capture_output=True, text=True,
                       cwd=cwd)
    found = set()
    for line in r.stderr.splitlines():
        name = line.rsplit("|", 1)[-1].strip()
        for h in HEAVY:
            if name == h:
                found.add(h)
    return ", ".join(sorted(found)) or "-"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=11)
    ap.add_argument("--old-tree", type=Path, help="another checkout to time the same commands on")
    ap.add_argument("--old-module", default="engine.cli")
    a = ap.parse_args()
    load = os.getloadavg()[0]
    print(f"CLI start-up, median / best of {a.repeats} runs (wall time of the whole process); "
          f"python {sys.version.split()[0]}, load average {load:.2f} (idle is ~0)")
    setups = [("now", [sys.executable, "-m", "shipid"], dict(os.environ))]
    if a.old_tree:
        env = dict(os.environ, PYTHONPATH=str(a.old_tree))
        setups.append((f"old ({a.old_tree})", [sys.executable, "-m", a.old_module], env))
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        subprocess.run([sys.executable, "-m", "shipid", "samples", "--out", str(tmp / "s")], check=True,
                       capture_output=True)
        rows = []
        for label, prefix, env in setups:
            cwd_samples = tmp / "s"
            for name, args in commands(cwd_samples, tmp):
                # from an empty folder, so `python -m` cannot pick up a checkout's folders by accident
                run(prefix, args, env, 1, cwd=tmp)              # warm the disk and numba caches
                med, best = run(prefix, args, env, a.repeats, cwd=tmp)
                rows.append((label, name, med, best, heavy_imports(prefix, args, env, cwd=tmp)))
    w = max(len(r[1]) for r in rows)
    print(f"{'code':<10} {'command':<{w}}  median s  best s  heavy imports")
    for label, name, med, best, heavy in rows:
        print(f"{label[:10]:<10} {name:<{w}}  {med:8.3f}  {best:6.3f}  {heavy}")
    m = next(r for r in rows if r[0] == "now" and r[1] == "metrics FILE")
    print(f"\ntarget: `shipid metrics FILE` < 0.7 s on an idle machine: median {m[2]:.3f} s -> "
          f"{'MET' if m[2] < 0.7 else 'NOT MET'}" + ("" if load < 0.5 else f" (machine not idle: load {load:.2f})"))


if __name__ == "__main__":
    main()
