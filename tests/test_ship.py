"""Ship presets: loading, validation errors naming the field, Froude scaling."""
import math

import pytest

from shipid.engine.errors import InputError
from shipid.engine.ship import froude_scale, load_ship, ship_from_dict


def test_kvlcc2_mass_properties_match_design_table():
    s = load_ship("kvlcc2")
    assert s.mass.m == pytest.approx(3.20415e8)
    assert s.mass.I_zG == pytest.approx(2.0507e12, rel=1e-4)
    assert s.rudder.rate == pytest.approx(math.radians(2.32))


def test_l7_is_froude_scaled():
    full, l7 = load_ship("kvlcc2"), load_ship("kvlcc2_l7")
    lam = 45.714
    assert l7.L == pytest.approx(320 / lam)
    assert l7.particulars.rho == 1000.0
    assert l7.mass.m == pytest.approx(1000 * 312600 / lam**3)
    assert l7.approach_speed == pytest.approx(7.9739 / math.sqrt(lam))
    assert math.degrees(l7.rudder.rate) == pytest.approx(2.32 * math.sqrt(lam))  # ~15.7 deg/s
    assert froude_scale(full, 1.0) == full


def _doc():
    import tomllib

    from shipid.engine.ship import preset_toml
    return tomllib.loads(preset_toml("kvlcc2"))


@pytest.mark.parametrize("section,field,value,needle", [
    ("particulars", "L_pp", -1.0, "L_pp"), ("propeller", "w_P0", 1.5, "w_P0"),
    ("rudder", "max_deg", 120.0, "max_deg"), ("hull", "Y_v", "x", "Y_v"),
])
def test_bad_field_is_named(section, field, value, needle):
    doc = _doc()
    doc[section][field] = value
    with pytest.raises(InputError, match=needle):
        ship_from_dict(doc, "test.toml")


def test_missing_and_unknown_fields():
    doc = _doc()
    del doc["rudder"]["A_R"]
    with pytest.raises(InputError, match="A_R"):
        ship_from_dict(doc)
    doc = _doc()
    doc["hull"]["Y_vv"] = 0.1
    with pytest.raises(InputError, match="unknown field.*Y_vv"):
        ship_from_dict(doc)


def test_unknown_ship():
    with pytest.raises(InputError, match="unknown ship 'nope'"):
        load_ship("nope")


def test_derived_ship_file_takes_its_approach_speed(tmp_path):
    """A ship file built on a preset (`base`) may give its own approach speed (m/s at its scale);
    without it the base speed is Froude-scaled: U_model = U_full / sqrt(lambda)."""
    from shipid.engine.ship import load_ship

    full = load_ship("kvlcc2")
    f = tmp_path / "slow_l7.toml"
    f.write_text('name = "slow_l7"\nbase = "kvlcc2"\nscale = 45.714\nrho = 1000.0\napproach_speed = 0.9\n')
    assert load_ship(str(f)).approach_speed == 0.9
    f.write_text('name = "l7"\nbase = "kvlcc2"\nscale = 45.714\nrho = 1000.0\n')
    assert load_ship(str(f)).approach_speed == pytest.approx(full.approach_speed / 45.714 ** 0.5, rel=1e-12)


def test_ship_file_missing_field_is_one_line_naming_it(cli, tmp_path):
    """A ship file without a required field: one line on stderr, exit 2, naming file, section, field."""
    from shipid.engine.ship import preset_toml

    p = tmp_path / "mine.toml"
    p.write_text(preset_toml("kvlcc2").replace("f_alpha = 2.747\n", ""))
    r = cli("simulate", "--ship", p, "--manoeuvre", "turning", "--out", tmp_path / "t.csv")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "mine.toml [rudder]: missing field 'f_alpha'" in r.stderr
