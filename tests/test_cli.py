"""The CLI through subprocess, as users meet it: outputs, JSON, and one-line errors with exit 2."""
import json

import pytest

from conftest import SAMPLES


def test_simulate_then_metrics_json(cli, tmp_path):
    out = tmp_path / "turn.csv"
    r = cli("simulate", "--ship", "kvlcc2", "--manoeuvre", "turning", "--rudder", "35", "--out", out)
    assert r.returncode == 0, r.stderr
    r = cli("metrics", out, "--ship", "kvlcc2", "--json")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    for k in ("advance_m", "transfer_m", "tactical_diameter_m", "advance_L", "transfer_L", "tactical_diameter_L"):
        assert isinstance(m[k], float)
    assert m["advance_m"] == pytest.approx(m["advance_L"] * 320.0)
    assert m["imo"]["tactical_diameter"] == {"value": m["tactical_diameter_L"], "limit": 5.0, "pass": True,
                                             "unit": "L"}


def test_zigzag_metrics_overshoot_list(cli, tmp_path):
    out = tmp_path / "zz.csv"
    r = cli("simulate", "--manoeuvre", "zigzag", "--rudder", "20", "--side", "port", "--out", out)
    assert r.returncode == 0, r.stderr
    m = json.loads(cli("metrics", out, "--json").stdout)
    assert len(m["overshoot_deg"]) >= 2 and m["first_direction"] == "port"
    assert "zigzag_20_first_overshoot" in m["imo"]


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
