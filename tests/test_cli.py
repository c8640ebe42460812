"""The CLI through subprocess, as users meet it: outputs, JSON, and one-line errors with exit 2."""
import csv
import json

import numpy as np
import pytest
from conftest import SAMPLES


def _csv_columns(path):
    """The CSV as plain floats per column (no shipid code)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return {name: np.array([float(r[j]) for r in rows[1:]]) for j, name in enumerate(rows[0])}


def _at_heading_change(cols, target_deg):
    """(x, y) where the heading change first reaches target_deg (sign taken from the turn): local
    cubic through the 4 samples around the crossing for t(psi), then x(t), y(t)."""
    t, x, y, psi = (cols[k] for k in ("t_s", "x_m", "y_m", "psi_deg"))
    change = np.unwrap(np.radians(psi - psi[0])) * 180.0 / np.pi
    change = change * np.sign(change[np.argmax(np.abs(change))])
    i = int(np.argmax(change >= target_deg))
    sl = slice(i - 2, i + 2)
    tc = np.polyval(np.polyfit(change[sl] - target_deg, t[sl] - t[i], 3), 0.0)
    return (np.polyval(np.polyfit(t[sl] - t[i], x[sl], 3), tc), np.polyval(np.polyfit(t[sl] - t[i], y[sl], 3), tc))


def test_simulate_then_metrics_json(cli, tmp_path):
    """`shipid simulate` + `shipid metrics --json` on a 35 deg turn, checked three independent ways:

    1. against the figures computed here from the CSV columns (plain csv + numpy; rudder execute at
       t = 0, the first sample, original course = the first heading): advance = x, transfer = |y| at
       90 deg heading change, TD = |y| at 180 deg.  Both sides interpolate between 2 s samples with a
       local cubic (error ~(U dt)^4 / R^3 < 1e-3 m); tolerance 0.05 m;
    2. against the Python API run separately (simulate + turning_metrics, no file): the CLI must
       reproduce it to the CSV round trip (repr floats, exact; angles via degrees ~1 ulp): 1e-9;
    3. against the physics: DESIGN §4 quotes about 3.08 L advance and 3.11 L TD for this MMG model
       (tests/test_independent_mmg.py reproduces 3.0803 / 3.1108 with an independent integrator):
       +-0.01 L; and the IMO criterion (TD <= 5 L, MSC.137(76)) must be judged on that value.
    """
    out = tmp_path / "turn.csv"
    r = cli("simulate", "--ship", "kvlcc2", "--manoeuvre", "turning", "--rudder", "35", "--out", out)
    assert r.returncode == 0, r.stderr
    r = cli("metrics", out, "--ship", "kvlcc2", "--json")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    cols = _csv_columns(out)
    assert cols["t_s"][0] == 0.0 and cols["delta_deg"][0] == 0.0 and cols["delta_deg"][1] != 0.0
    x90, y90 = _at_heading_change(cols, 90.0)
    x180, y180 = _at_heading_change(cols, 180.0)
    L = 320.0                                      # KVLCC2 L_pp, DESIGN §4
    assert m["advance_m"] == pytest.approx(x90, abs=0.05)
    assert m["transfer_m"] == pytest.approx(abs(y90), abs=0.05)
    assert m["tactical_diameter_m"] == pytest.approx(abs(y180), abs=0.05)
    for k, ref in (("advance_L", x90), ("transfer_L", abs(y90)), ("tactical_diameter_L", abs(y180))):
        assert m[k] == pytest.approx(ref / L, abs=0.05 / L), k

    from shipid.engine.metrics import turning_metrics
    from shipid.engine.ship import load_ship
    from shipid.engine.sim import TurningCircle, simulate
    ship = load_ship("kvlcc2")
    api = turning_metrics(simulate(ship, TurningCircle(35.0)).track.data, ship.L)
    for k in ("advance_m", "transfer_m", "tactical_diameter_m"):
        assert m[k] == pytest.approx(getattr(api, k), rel=1e-9), k

    assert m["advance_L"] == pytest.approx(3.08, abs=0.01)
    assert m["tactical_diameter_L"] == pytest.approx(3.11, abs=0.01)
    td = m["imo"]["tactical_diameter"]
    assert td["limit"] == 5.0 and td["unit"] == "L"
    assert td["value"] == pytest.approx(abs(y180) / L, abs=0.05 / L)
    assert td["pass"] is bool(abs(y180) / L <= 5.0)


def test_zigzag_metrics_overshoot_list(cli, tmp_path):
    """20/20 zig-zag to port first.  The first overshoot is recomputed here from the CSV (heading change
    beyond -20 deg after the first reversal: parabola through the 3 samples around the extreme) and
    compared with an independent simulation of the same MMG model (tests/test_independent_mmg.py,
    DOP853 with event-located extremes, port first: the MMG ship is not symmetric - C2 and gamma_R
    depend on the sign of beta_P, beta_R - so port first overshoots 13.9 deg, starboard first 10.6).
    Tolerances: CLI vs CSV 0.01 deg (same samples, both refine with a parabola); CLI vs independent
    0.01 deg (RK4 at dt = 2 s: reversal times within 0.03 s at r ~ 0.2 deg/s near the reversal ->
    < 0.01 deg, and the overshoot is taken at r = 0 where a time shift hardly matters)."""
    out = tmp_path / "zz.csv"
    r = cli("simulate", "--manoeuvre", "zigzag", "--rudder", "20", "--side", "port", "--out", out)
    assert r.returncode == 0, r.stderr
    m = json.loads(cli("metrics", out, "--json").stdout)
    assert len(m["overshoot_deg"]) >= 2 and m["first_direction"] == "port"
    assert "zigzag_20_first_overshoot" in m["imo"]
    cols = _csv_columns(out)
    t, psi, delta = cols["t_s"], cols["psi_deg"] - cols["psi_deg"][0], cols["delta_deg"]
    assert delta[1] < 0                                   # port first: negative rudder
    i_rev = int(np.argmax(psi <= -20.0))                  # first reversal: heading change reaches -20
    seg = -psi[i_rev:]
    j = i_rev + int(np.argmax(seg[: int(np.argmax(np.diff(seg) < 0)) + 2]))   # first maximum of -psi
    a, b, c = np.polyfit(t[j - 1:j + 2] - t[j], -psi[j - 1:j + 2], 2)
    first = c - b * b / (4 * a) - 20.0
    assert m["overshoot_deg"][0] == pytest.approx(first, abs=0.01)

    from test_independent_mmg import run
    ref = run("zigzag", 20.0, side=-1, t_end=600.0)
    indep = -np.degrees(ref["extremes"][0][1]) - 20.0
    print(f"\nfirst overshoot: CLI {m['overshoot_deg'][0]:.4f}, CSV {first:.4f}, independent {indep:.4f} deg")
    assert m["overshoot_deg"][0] == pytest.approx(indep, abs=0.01)
    ov = m["imo"]["zigzag_20_first_overshoot"]
    assert ov["limit"] == 25.0 and ov["pass"] is bool(indep <= 25.0)


def _bad_csv(tmp_path, kind):
    src = (SAMPLES / "zigzag_10_10_starboard.csv").read_text().splitlines()
    head, rows = src[0].split(","), src[1:40]
    if kind == "truncated":
        text = "\n".join([src[0]] + rows[:-1] + [rows[-1][: len(rows[-1]) // 3]])
    elif kind == "missing":
        i = head.index("psi_deg")
        text = "\n".join(",".join(c for j, c in enumerate(line.split(",")) if j != i) for line in [src[0]] + rows)
    elif kind == "nan":
        cells = rows[10].split(",")
        cells[1] = "nan"
        rows[10] = ",".join(cells)
        text = "\n".join([src[0]] + rows)
    elif kind == "nonmonotonic":
        rows[5], rows[6] = rows[6], rows[5]
        text = "\n".join([src[0]] + rows)
    elif kind == "unit":
        text = "\n".join([src[0].replace("x_m", "x_ft")] + rows)
    p = tmp_path / f"{kind}.csv"
    p.write_text(text + "\n")
    return p


@pytest.mark.parametrize("kind,needle", [
    ("truncated", "truncated"), ("missing", "psi"), ("nan", "x_m"), ("nonmonotonic", "time"),
    ("unit", "x_ft"),
])
def test_bad_track_files_one_line_exit_2(cli, tmp_path, kind, needle):
    p = _bad_csv(tmp_path, kind)
    r = cli("metrics", p, "--json")
    assert r.returncode == 2
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1 and p.name in err and needle in err, err
    assert r.stdout == ""


@pytest.mark.parametrize("args,needle", [
    (["--ship", "nosuchship"], "unknown ship"), (["--dt", "-1"], "dt must be > 0"),
    (["--rudder", "95"], "90"), (["--rudder", "-95"], "90"),
])
def test_bad_simulate_arguments(cli, tmp_path, args, needle):
    r = cli("simulate", "--manoeuvre", "turning", *args, "--out", tmp_path / "x.csv")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr
    assert not (tmp_path / "x.csv").exists()


def test_argparse_errors_are_one_line(cli, tmp_path):
    r = cli("simulate", "--manoeuvre", "spiral", "--out", tmp_path / "x.csv")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_refuses_to_overwrite(cli, tmp_path):
    out = tmp_path / "t.csv"
    out.write_text("keep me")
    r = cli("simulate", "--manoeuvre", "turning", "--out", out)
    assert r.returncode == 2 and "--force" in r.stderr
    assert out.read_text() == "keep me"


def test_ship_follows_the_track_and_the_coefficient_file(cli, tmp_path):
    """A model-scale track is measured against the model's length by default; a full-scale ship on
    it is an error (lengths would be 45.7x off), and a set fitted for one ship is not predicted
    with another."""
    tr = tmp_path / "l7.csv"
    assert cli("simulate", "--ship", "kvlcc2_l7", "--manoeuvre", "turning", "--out", tr).returncode == 0
    m = json.loads(cli("metrics", tr, "--json").stdout)
    assert m["L_m"] == pytest.approx(7.0, rel=1e-4) and 2.95 < m["advance_L"] < 3.2
    r = cli("metrics", tr, "--ship", "kvlcc2", "--json")
    assert r.returncode == 2 and "scale" in r.stderr
    assert cli("fit", tr, "--set", "linear", "--out", tmp_path / "c.json").returncode == 0
    r = cli("predict", tmp_path / "c.json", "--ship", "kvlcc2", "--manoeuvre", "turning", "--out", tmp_path / "p.csv")
    assert r.returncode == 2 and "kvlcc2_l7" in r.stderr
    r = cli("predict", tmp_path / "c.json", "--manoeuvre", "turning", "--out", tmp_path / "p.csv")
    assert r.returncode == 0, r.stderr


def test_simulated_track_fits_with_default_h(cli, tmp_path):
    """`shipid simulate` writes 2 s samples; `shipid fit` then differentiates at 2 s by default."""
    tr = tmp_path / "z.csv"
    assert cli("simulate", "--manoeuvre", "zigzag", "--rudder", "20", "--out", tr).returncode == 0
    r = cli("fit", tr, "--set", "linear", "--out", tmp_path / "c.json")
    assert r.returncode == 0, r.stderr
    assert "h = 2 s" in r.stdout
    r = cli("fit", tr, "--set", "linear", "--h", "4", "--out", tmp_path / "d.json")
    assert r.returncode == 0, r.stderr
    r = cli("fit", tr, "--set", "linear", "--h", "3", "--out", tmp_path / "e.json")
    assert r.returncode == 2 and "multiple" in r.stderr
