"""Mutation check: do the tests notice plausible hand-made bugs in the core modules?

Each mutant is (file, exact old snippet, new snippet, description).  For every mutant the
repository is copied to a scratch directory (without .venv, .git, caches), the snippet is replaced
there, and the test suite runs on the copy (``pytest -x -q -m "not browser"``) with a per-mutant
timeout.  A mutant is *killed* if the run fails (or times out), *survived* if it passes.  A snippet
that is not in the file (the code has moved on) is reported as *stale*, one found more than once as
*ambiguous*; neither is run nor counted.  No new dependency: the standard library plus the
project's own test environment.

How the copy is imported.  The project venv has an editable install whose finder maps
``shipid -> shipid/``, ``shipid.engine -> engine/``, ``shipid.dashboard -> dashboard/`` and
``shipid.sample_tracks -> sample_tracks/`` of the original checkout (pyproject.toml
[tool.setuptools.package-dir]).  For the copy the script writes a ``sitecustomize.py`` into a shim
directory and puts that directory on PYTHONPATH: at interpreter start it inserts a finder for the
same four names pointing into the copy *in front of* the editable finder, so ``import shipid`` in
pytest and in every subprocess it starts (the CLI tests run ``python -m shipid``) resolves to the
copy.  The script checks this before it starts (``shipid.engine.__file__`` must lie in the copy).
A throw-away venv with ``pip install --no-deps -e`` would also work but costs ~10 s per mutant.

Consistency.  The working tree is snapshotted once at the start (scratch/base); the baseline and
every mutant are copies of that snapshot, so edits made to the checkout while the script runs do not
mix in.

Speed.  Each slot (``--jobs``) reuses one scratch path and one NUMBA_CACHE_DIR, and files are copied
with their modification times, so numba's on-disk cache of the simulator kernel stays valid for
every mutant that does not touch engine/sim (numba keys the cache on path and mtime).  First a
baseline run of the unmutated copy (without -x) finds tests that already fail - e.g. while
engine/sim is being rewritten - and those are deselected for the mutants, so a mutant is never
"killed" by a failure it did not cause.

The engine/sim mutants target engine/sim/kernel.py as it stood when this list was written (the
simulator was being rewritten at the time): when that code changes, they show up as stale and
need new snippets.

Run:  python benchmarks/mutation_check.py [--jobs 2] [--timeout 900] [--only solve,data] [--list]
(about 15-30 minutes for the full list on 2 cores).
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# what is not copied: the venv, git data, byte-code and numba caches, build metadata
IGNORE = shutil.ignore_patterns(".venv", ".git", "__pycache__", "*.egg-info", ".pytest_cache", "*.nbi",
                                "*.nbc", ".mutation*")
PACKAGES = {"shipid": "shipid", "shipid.engine": "engine", "shipid.dashboard": "dashboard",
            "shipid.sample_tracks": "sample_tracks"}


@dataclass(frozen=True)
class Mutant:
    id: str
    file: str
    old: str
    new: str
    description: str


def M(id, file, old, new, description):
    return Mutant(id, file, old, new, description)


MUTANTS = [
    # --- engine/regression/solve.py --------------------------------------------------------------
    M("solve-dof-n", "engine/regression/solve.py", "dof = max(n_rows - k, 1)", "dof = max(n_rows, 1)",
      "standard errors: degrees of freedom n instead of n - k"),
    M("solve-sigma2-rss", "engine/regression/solve.py", "sigma2 = rss / dof", "sigma2 = rss",
      "standard errors: sigma^2 = RSS instead of RSS / dof"),
    M("solve-se-unscaled", "engine/regression/solve.py",
      "se = np.sqrt(np.maximum(np.diag(cov_s), 0.0)) / scale",
      "se = np.sqrt(np.maximum(np.diag(cov_s), 0.0))",
      "standard errors of the column-scaled problem reported without unscaling"),
    M("solve-r2-about-zero", "engine/regression/solve.py",
      "sst = float(((b - b.mean()) ** 2).sum()) if n_rows else 0.0",
      "sst = float((b ** 2).sum()) if n_rows else 0.0",
      "R^2 with the total sum of squares about zero instead of the mean"),
    M("solve-ridge-filter", "engine/regression/solve.py",
      "f = s ** 2 / (s ** 2 + ridge) if ridge > 0 else np.ones_like(s)",
      "f = s / (s + ridge) if ridge > 0 else np.ones_like(s)",
      "ridge filter factor s/(s+k) instead of s^2/(s^2+k)"),
    # --- engine/regression/data.py ---------------------------------------------------------------
    M("data-xg-r2-sign", "engine/regression/data.py",
      '"X": m * (ud - v * r - xG * r * r)', '"X": m * (ud - v * r + xG * r * r)',
      "sign of the x_G r^2 term in the surge equation"),
    M("data-ur-sign", "engine/regression/data.py",
      '"Y": m * (vd + u * r + xG * rd)', '"Y": m * (vd - u * r + xG * rd)',
      "sign of the centripetal u r term in the sway equation"),
    M("data-iz-no-parallel-axis", "engine/regression/data.py",
      "Iz = ship.mass.I_zG + m * xG ** 2", "Iz = ship.mass.I_zG",
      "yaw inertia about midship without the parallel-axis term m x_G^2"),
    M("data-thrust-no-tP", "engine/regression/data.py",
      "X_P = (1.0 - ship.propeller.t_P) * kin[C.THRUST].to_numpy()", "X_P = kin[C.THRUST].to_numpy()",
      "measured thrust used without the thrust deduction (1 - t_P)"),
    M("data-default-h-scale", "engine/regression/data.py",
      "    h0 = 1.0 / math.sqrt(ship.scale)\n    steps = [", "    h0 = 1.0 / ship.scale\n    steps = [",
      "default differentiation step scaled by lambda instead of sqrt(lambda) (Froude time)"),
    M("data-default-h-not-multiple", "engine/regression/data.py",
      "        if all(abs(h / s - round(h / s)) <= 1e-6 for s in steps):\n            return h",
      "        if all(abs(h / s - round(h / s)) <= 1e-6 for s in steps):\n            return h0",
      "default step not rounded to a multiple of the sampling interval (refused on 20 Hz model tests)"),
    # --- engine/regression/fit.py ----------------------------------------------------------------
    M("fit-weights-unsqrt", "engine/regression/fit.py",
      'sw = np.sqrt(data["weight"].to_numpy())', 'sw = data["weight"].to_numpy()',
      "track weights applied to the rows unsquare-rooted (weights squared in the loss)"),
    M("fit-fixed-sign", "engine/regression/fit.py",
      "b = b - val * regressor(t, data)", "b = b + val * regressor(t, data)",
      "fixed (sequential) coefficient's force added instead of subtracted"),
    M("fit-ref-xvr-my", "engine/regression/fit.py",
      '"Xvr": h.X_vr + my', '"Xvr": h.X_vr - my',
      "MMG-equivalent Xvr' with -m'_y instead of +m'_y"),
    M("fit-ref-yur-mx", "engine/regression/fit.py",
      '"Yur": h.Y_r - mx', '"Yur": h.Y_r + mx',
      "MMG-equivalent Yur' with +m'_x instead of -m'_x"),
    # --- engine/regression/terms.py --------------------------------------------------------------
    M("terms-U-exponent", "engine/regression/terms.py",
      "p = t.a + t.s + t.b + 2 * c + 2 * e - 2", "p = t.a + t.s + t.b + 2 * c + 2 * e - 1",
      "non-dimensional U exponent off by one"),
    M("terms-speed-exponent", "engine/regression/terms.py",
      "p = t.a + t.s + t.b + 2 * c + 2 * e - 2", "p = t.a + t.b + 2 * c + 2 * e - 2",
      "speed factors U, /U left out of the non-dimensional U exponent (mmg primes depend on U0)"),
    M("terms-inverse-speed", "engine/regression/terms.py",
      'x = speed if f == "U" else 1.0 / np.maximum(speed, TINY_U)', 'x = speed',
      "the /U regressor evaluated as U"),
    M("fit-mmg-coupling-off", "engine/regression/fit.py",
      "coupling = mmg_coupling(data) if is_mmg_form", "coupling = {} if is_mmg_form",
      "MMG-form sets fitted without the added-mass coupling terms (m_y v r, m_x u r)"),
    M("terms-L-exponent-rdot", "engine/regression/terms.py",
      "q = k + t.b + c + 2 * e", "q = k + t.b + c + e",
      "non-dimensional L exponent of rdot terms (L^3 instead of L^4 for Nrdot)"),
    M("terms-abs-dropped", "engine/regression/terms.py",
      '        if f.startswith("|"):\n            x = np.abs(x)\n',
      '        if f.startswith("|"):\n            x = x\n',
      "abs() dropped from |v|, |r| regressors"),
    # --- engine/kinematics/differentiate.py ------------------------------------------------------
    M("diff-first-offbyone", "engine/kinematics/differentiate.py",
      "d[2:n - 2] = (-f[4:] + 8.0 * f[3:n - 1] - 8.0 * f[1:n - 3] + f[:n - 4]) / (12.0 * h)",
      "d[2:n - 2] = (-f[4:] + 8.0 * f[2:n - 2] - 8.0 * f[1:n - 3] + f[:n - 4]) / (12.0 * h)",
      "interior first-derivative stencil: f(x+h) taken at x (off by one)"),
    M("diff-edge-node", "engine/kinematics/differentiate.py",
      "d[0:2] = (f[4:6] - 12.0 * f[2:4] + 32.0 * f[1:3] - 21.0 * f[0:2]) / (12.0 * h)",
      "d[0:2] = (f[3:5] - 12.0 * f[2:4] + 32.0 * f[1:3] - 21.0 * f[0:2]) / (12.0 * h)",
      "edge formula 6.29 with node x+3h instead of x+4h"),
    M("diff-second-h", "engine/kinematics/differentiate.py",
      "- f[:n - 4]) / (12.0 * h2)", "- f[:n - 4]) / (12.0 * h)",
      "interior second derivative divided by h instead of h^2"),
    M("diff-v-sign", "engine/kinematics/differentiate.py",
      "v = -xd * s + yd * c                                       # eq. 6.18",
      "v = xd * s + yd * c                                        # eq. 6.18",
      "sign in the body-frame sway velocity (eq. 6.18)"),
    M("diff-udot-transport", "engine/kinematics/differentiate.py",
      "udot = xdd * c - xd * r * s + ydd * s + yd * r * c         # eq. 6.20",
      "udot = xdd * c + ydd * s                                   # eq. 6.20",
      "rotating-frame terms dropped from udot (eq. 6.20)"),
    M("diff-no-unwrap", "engine/kinematics/differentiate.py",
      "ps = np.unwrap(arrays[C.PSI])", "ps = arrays[C.PSI]",
      "heading not unwrapped before differentiation"),
    # --- engine/io/shipid_csv.py -----------------------------------------------------------------
    M("csv-writer-backwards-time", "engine/io/shipid_csv.py",
      "    if (step <= 0).any():\n        i = int(np.argmax(step <= 0)) + 1\n        _fail(path, f\"track '{meta.name}': time",
      "    if False:\n        i = int(np.argmax(step <= 0)) + 1\n        _fail(path, f\"track '{meta.name}': time",
      "track writer accepts backward and repeated time stamps"),
    M("csv-writer-duplicate-time", "engine/io/shipid_csv.py",
      "    if (step <= 0).any():\n        i = int(np.argmax(step <= 0)) + 1\n        _fail(path, f\"track '{meta.name}': time",
      "    if (step < 0).any():\n        i = int(np.argmax(step < 0)) + 1\n        _fail(path, f\"track '{meta.name}': time",
      "track writer accepts repeated time stamps"),
    M("csv-deg-factor", "engine/io/shipid_csv.py",
      'return f"{quantity}_{_DEG_TO_RAD_UNIT[unit]}", _FROM_DEG',
      'return f"{quantity}_{_DEG_TO_RAD_UNIT[unit]}", _TO_DEG',
      "degree columns read with the rad->deg factor (wrong unit factor)"),
    M("csv-writer-port-sign", "engine/io/shipid_csv.py",
      '        if col == C.DELTA and meta.rudder_sign == "port":\n            values = -values',
      '        if col == C.DELTA and meta.rudder_sign == "port":\n            values = values',
      "writer does not convert the rudder back to a port-positive source convention"),
    # --- engine/metrics.py -----------------------------------------------------------------------
    M("metrics-td-along-course", "engine/metrics.py",
      "t180, _, tac = at(180.0)", "t180, tac, _ = at(180.0)",
      "tactical diameter measured along the original course instead of across it"),
    M("metrics-lateral-axis", "engine/metrics.py",
      "e2 = np.array([-math.sin(psi_e), math.cos(psi_e)])", "e2 = np.array([math.sin(psi_e), math.cos(psi_e)])",
      "lateral axis of the turning circle wrong unless the approach heading is north"),
    M("metrics-imo-10-limit", "engine/metrics.py",
      "return 5.0 + 0.5 * lv, 17.5 + 0.75 * lv", "return 5.0 + 0.5 * lv, 17.5 + 0.5 * lv",
      "IMO 10/10 second-overshoot limit slope 0.5 instead of 0.75"),
    M("metrics-advance-limit", "engine/metrics.py",
      'out["advance"] = _crit(turning.advance_L, 4.5, "L")', 'out["advance"] = _crit(turning.advance_L, 5.0, "L")',
      "IMO advance limit 5 L instead of 4.5 L"),
    # --- engine/sim/kernel.py (as of the rewrite in progress; may go stale) ------------------------
    M("sim-xg-r2-sign", "engine/sim/kernel.py",
      "FX = X + m.m_vr * v * r + xG * mass * r * r", "FX = X + m.m_vr * v * r - xG * mass * r * r",
      "simulator: sign of the x_G r^2 term"),
    M("sim-gamma-dropped", "engine/sim/kernel.py",
      "v_R = U * gamma_R * beta_R", "v_R = U * beta_R",
      "simulator: flow-straightening coefficient gamma_R dropped"),
    M("sim-aH-sign", "engine/sim/kernel.py",
      "-(1.0 + p.a_H) * F_N * cd", "-(1.0 - p.a_H) * F_N * cd",
      "simulator: hull-rudder interaction (1 + a_H) with the wrong sign"),
    M("sim-betaP-sign", "engine/sim/kernel.py",
      "beta_P = beta - p.x_P * r_p", "beta_P = beta + p.x_P * r_p",
      "simulator: propeller inflow angle beta_P with +x_P r'"),
    M("sim-epsilon-dropped", "engine/sim/kernel.py",
      "u_R = p.epsilon * math.sqrt(", "u_R = math.sqrt(",
      "simulator: wake ratio epsilon dropped from the rudder inflow"),
    M("sim-ramp-direction", "engine/sim/kernel.py",
      "return d0 + step if diff > 0 else d0 - step", "return d0 - step if diff > 0 else d0 + step",
      "simulator: steering gear moves away from the command"),
    M("sim-rk4-stage3", "engine/sim/kernel.py",
      "        tmp[i] = s[i] + h2 * k2[i]\n", "        tmp[i] = s[i] + h2 * k1[i]\n",
      "simulator: RK4 third stage built from k1 instead of k2"),
    M("sim-hull-U-vs-u", "engine/sim/kernel.py",
      "Y = q * ((p.Y_v * v + p.Y_r * rL) * U", "Y = q * ((p.Y_v * v + p.Y_r * rL) * u",
      "simulator: linear sway hull force scaled by u instead of U"),
    M("sim-resistance-u2", "engine/sim/kernel.py",
      "X = q * (-p.R0 * U2 +", "X = q * (-p.R0 * u * u +",
      "simulator: resistance on u^2 instead of U^2 = u^2 + v^2"),
    M("sim-late-ignored", "engine/sim/kernel.py",
      "sw = switch + late[min(n_rev, late.shape[0] - 1)]", "sw = switch",
      "simulator: measured late reversals ignored (every reversal at the nominal switching heading)"),
    M("sim-rate-ignored", "engine/sim/simulate.py",
      "rate = ship.rudder.rate if rudder_rate is None else float(rudder_rate)", "rate = ship.rudder.rate",
      "simulator: a given (measured) rudder rate ignored"),
    # --- measured tracks: condition, detection, added masses, warnings ------------------------------
    M("cond-late-sign", "engine/condition.py",
      "late.append(max(hc - sw, 0.0))", "late.append(max(sw - hc, 0.0))",
      "measured condition: lateness of a reversal with the wrong sign"),
    M("measured-ratio", "engine/kinematics/measured.py",
      "if s4 > floor and s6 > 0.5 * s4:", "if s4 > floor and s6 > 5.0 * s4:",
      "noise test: 4th/6th-difference agreement required within a factor 0.2 (no track counts as measured)"),
    M("am-prior-sign", "engine/regression/added_mass.py",
      "            prior = {n: (v, w) for n, v in values.items()}\n",
      "            prior = {n: (-v, w) for n, v in values.items()}\n",
      "added-mass penalty centred on minus the empirical estimates"),
    M("fit-eiv-warning-sign", "engine/regression/fit.py",
      "if v_ > 0 or abs(abs(v_) / ref - 1) < 0.1:", "if v_ < 0 and abs(abs(v_) / ref - 1) < 0.1:",
      "errors-in-variables warning on the wrong sign of the added mass"),
]

SITECUSTOMIZE = '''\
"""Written by benchmarks/mutation_check.py: import shipid from the mutated copy."""
import sys
from importlib.machinery import PathFinder
from importlib.util import spec_from_file_location

_ROOT = {root!r}
_MAP = {mapping!r}


class _CopyFinder:
    @classmethod
    def find_spec(cls, fullname, path=None, target=None):
        if fullname in _MAP:
            d = _ROOT + "/" + _MAP[fullname]
            return spec_from_file_location(fullname, d + "/__init__.py", submodule_search_locations=[d])
        return None


sys.meta_path.insert(0, _CopyFinder)
'''


def _check(mutant: Mutant, root: Path = ROOT) -> str:
    """'' if the mutant applies, else 'stale' / 'ambiguous' / 'missing file'."""
    p = root / mutant.file
    if not p.is_file():
        return "missing file"
    n = p.read_text(encoding="utf-8").count(mutant.old)
    return "" if n == 1 else ("stale" if n == 0 else f"ambiguous ({n}x)")


def _prepare(slot: Path, base: Path) -> tuple[Path, dict]:
    """A fresh copy of the snapshot `base` at slot/repo (mtimes kept) and the environment for it."""
    repo = slot / "repo"
    if repo.exists():
        shutil.rmtree(repo)
    shutil.copytree(base, repo, ignore=IGNORE, copy_function=shutil.copy2, symlinks=True)
    shared = ROOT.parent / "shared"               # tests read ../shared/data relative to the checkout
    if shared.exists() and not (slot / "shared").exists():
        (slot / "shared").symlink_to(shared)
    shim = slot / "shim"
    shim.mkdir(exist_ok=True)
    (shim / "sitecustomize.py").write_text(SITECUSTOMIZE.format(root=str(repo), mapping=PACKAGES))
    env = dict(os.environ)
    env["PYTHONPATH"] = str(shim) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["NUMBA_CACHE_DIR"] = str(slot / "numba_cache")
    env.pop("CI", None)                 # browser tests are deselected anyway
    return repo, env


def _pytest(repo: Path, env: dict, extra: list[str], timeout: float) -> tuple[str, float, str]:
    """Run pytest on the copy: (status, seconds, last lines of output)."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "not browser", *extra]
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=repo, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)       # the pytest run and the subprocesses it started
        out, _ = proc.communicate()
        return "timeout", time.monotonic() - t0, out or ""
    dt = time.monotonic() - t0
    status = {0: "passed", 1: "failed", 5: "no tests"}.get(proc.returncode, f"error (exit {proc.returncode})")
    return status, dt, out


def _first_failure(out: str) -> str:
    m = re.search(r"^(?:FAILED|ERROR) (\S+)", out, re.M)
    return m.group(1) if m else ""


def _verify_shim(repo: Path, env: dict) -> None:
    code = "import shipid.engine, shipid.dashboard; print(shipid.engine.__file__)"
    out = subprocess.run([sys.executable, "-c", code], cwd=repo, env=env, capture_output=True, text=True)
    where = out.stdout.strip()
    if out.returncode != 0 or not where.startswith(str(repo)):
        sys.exit(f"mutation_check: shipid does not import from the copy ({where or out.stderr.strip()})")


def _failing_tests(out: str) -> list[str]:
    return sorted(set(re.findall(r"^(?:FAILED|ERROR) (\S+?)(?: - |$)", out, re.M)))


#: test files that are fast and probe the core modules directly: run first, so that with -x a
#: mutant is usually killed within seconds instead of after the slow end-to-end files
FAST_FIRST = ("test_standard_errors.py", "test_terms.py", "test_kinematics.py", "test_track.py",
              "test_write_track_time.py", "test_metrics.py", "test_mmg.py", "test_ship.py", "test_priors.py",
              "test_default_step.py", "test_options.py", "test_independent_mmg.py", "test_measured_defaults.py",
              "test_identify.py", "test_verification_thesis.py", "test_simulate.py", "test_validate.py")


def ordered_test_files() -> list[str]:
    """Every test file, the fast core ones first (the order does not change what kills a mutant)."""
    files = sorted(p.name for p in (ROOT / "tests").glob("test_*.py"))
    first = [f for f in FAST_FIRST if f in files]
    return [f"tests/{f}" for f in first + [f for f in files if f not in first]]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), help="mutants run in parallel")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per mutant run")
    ap.add_argument("--only", default="", help="comma-separated substrings of mutant ids to run")
    ap.add_argument("--list", action="store_true", help="list the mutants and whether they apply, then exit")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated baseline run")
    ap.add_argument("--workdir", default="", help="scratch directory (default: a new temporary one)")
    ap.add_argument("pytest_args", nargs="*", help="pytest arguments (default: every test file, fast ones first)")
    args = ap.parse_args(argv)

    mutants = MUTANTS
    if args.only:
        keys = [k.strip() for k in args.only.split(",") if k.strip()]
        mutants = [m for m in MUTANTS if any(k in m.id for k in keys)]
    ids = [m.id for m in MUTANTS]
    assert len(set(ids)) == len(ids), "duplicate mutant ids"
    if args.list:
        for m in mutants:
            print(f"{m.id:28s} {_check(m) or 'ok':14s} {m.file:38s} {m.description}")
        return 0

    work = Path(args.workdir) if args.workdir else Path(tempfile.mkdtemp(prefix="shipid-mutation-"))
    work.mkdir(parents=True, exist_ok=True)
    slots = [work / f"slot{i}" for i in range(max(1, args.jobs))]
    for s in slots:
        s.mkdir(exist_ok=True)
    targets = args.pytest_args or ordered_test_files()
    print(f"repository {ROOT}\nscratch    {work}\nmutants    {len(mutants)}, jobs {len(slots)}, "
          f"timeout {args.timeout:g} s, pytest -x -q -m 'not browser' {' '.join(targets)}\n")

    # one snapshot of the working tree for the baseline and every mutant (the tree may change meanwhile)
    base = work / "base"
    if base.exists():
        shutil.rmtree(base)
    shutil.copytree(ROOT, base, ignore=IGNORE, copy_function=shutil.copy2, symlinks=True)
    repo, env = _prepare(slots[0], base)
    _verify_shim(repo, env)
    deselect: list[str] = []
    if not args.no_baseline:
        status, dt, out = _pytest(repo, env, targets, 3 * args.timeout)
        deselect = _failing_tests(out)
        summary = out.strip().splitlines()[-1] if out.strip() else ""
        print(f"baseline (unmutated copy): {status} in {dt:.0f} s  {summary}")
        if status not in ("passed", "failed"):
            print(textwrap.indent(out[-3000:], "    "))
            return 2
        for t in deselect:
            print(f"    already failing, deselected for the mutants: {t}")
        print()
    extra = [a for t in deselect for a in ("--deselect", t)] + ["-x"] + targets

    free = list(slots)
    results = {}

    def run_one(m: Mutant):
        slot = free.pop()
        try:
            repo, env = _prepare(slot, base)
            p = repo / m.file
            text = p.read_text(encoding="utf-8")
            p.write_text(text.replace(m.old, m.new, 1), encoding="utf-8")
            status, dt, out = _pytest(repo, env, extra, args.timeout)
            return m, status, dt, _first_failure(out)
        finally:
            free.append(slot)

    runnable = []
    for m in mutants:
        why = _check(m, base)
        if why:
            results[m.id] = (why, 0.0, "")
        else:
            runnable.append(m)
    t_all = time.monotonic()
    with cf.ThreadPoolExecutor(max_workers=len(slots)) as ex:
        for fut in cf.as_completed([ex.submit(run_one, m) for m in runnable]):
            m, status, dt, killer = fut.result()
            verdict = {"failed": "killed", "timeout": "killed (timeout)", "passed": "SURVIVED"}.get(
                status, f"killed ({status})")
            results[m.id] = (verdict, dt, killer)
            print(f"  {m.id:28s} {verdict:18s} {dt:6.0f} s  {killer}", flush=True)

    print(f"\n{'mutant':28s} {'result':18s} {'time':>7s}  first failing test / description")
    print("-" * 120)
    for m in mutants:
        verdict, dt, killer = results[m.id]
        shown = killer if killer else m.description
        print(f"{m.id:28s} {verdict:18s} {dt:6.0f} s  {shown}")
    ran = [results[m.id] for m in mutants if results[m.id][0].startswith(("killed", "SURVIVED"))]
    killed = sum(1 for v, _, _ in ran if v.startswith("killed"))
    stale = [m.id for m in mutants if not results[m.id][0].startswith(("killed", "SURVIVED"))]
    print("-" * 120)
    rate = 100.0 * killed / len(ran) if ran else float("nan")
    print(f"kill rate {killed}/{len(ran)} = {rate:.0f} %   ({len(stale)} not run: {', '.join(stale) or 'none'}; "
          f"wall time {time.monotonic() - t_all:.0f} s)")
    for m in mutants:
        if results[m.id][0] == "SURVIVED":
            print(f"  survived: {m.id}: {m.description} ({m.file})")
    if not args.workdir:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
