"""Empirical added-mass priors (engine/priors.py) against hand-evaluated reference formulas and MMG."""
import math

import pytest

from shipid.engine.ship import load_ship
from shipid.engine.ship.priors import added_mass_priors, clarke_primed, mmg_primed_priors, surge_added_mass_brix


def test_clarke_kvlcc2_values():
    # KVLCC2 L 320, B 58, T 20.8, C_b 0.81: T/L 0.065, B/T 2.788, B/L 0.18125
    c = clarke_primed(320.0, 58.0, 20.8, 0.810)
    S = math.pi * 0.065 ** 2
    assert c["Yvdot"] == pytest.approx(-S * (1 + 0.16 * 0.81 * 58 / 20.8 - 5.1 * 0.18125 ** 2), rel=1e-12)
    assert c["Yvdot"] == pytest.approx(-0.01585, abs=5e-5)      # Clarke prime system (1/2 rho L^3)
    assert c["Nrdot"] == pytest.approx(-0.000822, abs=5e-6)     # (1/2 rho L^5)


def test_mmg_normalised_priors_vs_mmg_table():
    ship = load_ship("kvlcc2")
    pr = mmg_primed_priors(ship)
    assert pr["m_y"] == pytest.approx(0.2438, abs=5e-4)
    assert pr["J_z"] == pytest.approx(0.01264, abs=5e-5)
    assert pr["m_x"] == pytest.approx(0.0356, abs=5e-4)        # Soeding
    p = ship.particulars
    q = 0.5 * p.rho * p.L_pp ** 2 * p.d
    mmg = {"m_x": ship.mass.m_x / q, "m_y": ship.mass.m_y / q, "J_z": ship.mass.J_z / (q * p.L_pp ** 2)}
    brix = surge_added_mass_brix(p.rho, p.displacement, p.L_pp) / q
    for k in ("m_x", "m_y", "J_z"):
        print(f"{k}: prior {pr[k]:.4f}, MMG {mmg[k]:.4f}, {100 * (pr[k] / mmg[k] - 1):+.0f} %")
    print(f"m_x Brix (comparison) {brix:.4f}")
    # empirical formulas: sway/yaw within 20 % of the MMG captive-test values
    assert abs(pr["m_y"] / mmg["m_y"] - 1) < 0.2 and abs(pr["J_z"] / mmg["J_z"] - 1) < 0.2


def test_si_priors_consistent_and_independent_of_mass_table():
    ship = load_ship("kvlcc2")
    pr = added_mass_priors(ship)
    pm = mmg_primed_priors(ship)
    p = ship.particulars
    q = 0.5 * p.rho * p.L_pp ** 2 * p.d
    assert pr["Yvdot"] == pytest.approx(-pm["m_y"] * q)
    assert pr["Nrdot"] == pytest.approx(-pm["J_z"] * q * p.L_pp ** 2)
    assert pr["Xudot"] == pytest.approx(-pm["m_x"] * q)
    # does not read the ship's [mass] added masses
    other = ship.with_mass(m_x=1.0, m_y=1.0, J_z=1.0)
    assert added_mass_priors(other) == pr
    # model scale: same primed values
    assert mmg_primed_priors(load_ship("kvlcc2_simman"))["m_y"] == pytest.approx(0.2438, abs=1e-3)


def test_a_prior_that_cannot_be_computed_names_the_field(tmp_path):
    """C_b is optional in a ship file (only the priors use it); asking for priors without it is a
    one-line error naming the section and field."""
    from shipid.engine.errors import InputError
    from shipid.engine.ship import load_ship, preset_toml

    p = tmp_path / "no_cb.toml"
    p.write_text(preset_toml("kvlcc2").replace("C_b = 0.810\n", ""))
    ship = load_ship(str(p))
    assert ship.particulars.C_b is None
    with pytest.raises(InputError, match=r"'C_b' to section \[particulars\]"):
        added_mass_priors(ship)
