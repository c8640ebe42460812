"""The Python API (`import shipid`): the facade's examples run as written, names load lazily, and
the library does the checks the command line relies on."""
import doctest
import subprocess
import sys
import warnings

import pytest

import shipid
from shipid.engine import api
from shipid.engine.errors import InputError, ShipidWarning


def test_docstring_examples_run():
    res = doctest.testmod(api, optionflags=doctest.ELLIPSIS, verbose=False)
    assert res.attempted >= 6 and res.failed == 0


def test_every_exported_name_resolves_and_import_is_light():
    for name in shipid.__all__:
        assert getattr(shipid, name) is not None, name
    code = "import sys, shipid; print(sorted(m for m in ('numba', 'scipy', 'pandas', 'viser', 'plotly') if m in sys.modules))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr
    with pytest.raises(AttributeError):
        shipid.no_such_thing


def test_nothing_imports_the_repository_folders_as_top_level_packages():
    """Only the one import name: a full import of the facade, engine and dashboard never loads a
    module called `engine` or `dashboard` (they would be second copies of the same code)."""
    code = ("import sys, shipid, shipid.engine.cli, shipid.dashboard.app, shipid.engine.sim;"
            "shipid.fit; shipid.metrics;"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('engine', 'dashboard')))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd="/")
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


def test_results_show_themselves():
    ship = shipid.load_ship("kvlcc2")
    run = shipid.simulate(ship, "zigzag")
    assert repr(run).startswith("SimResult(Track(") and "completed" in repr(run)
    m = shipid.metrics(run.track, ship)
    assert repr(m).startswith("Metrics(zigzag: 10/10, overshoots ")
    frame = m.to_frame()
    assert frame.loc["overshoot_deg[0]", "unit"] == "deg" and frame.loc["overshoot_deg[0]", "value"] == m["overshoot_deg"][0]
    assert {"t_s", "x_m", "y_m", "psi_rad", "delta_rad", "n_rps"} <= set(run.to_frame().columns)
    res = shipid.fit([run.track], ship, "linear", h=2.0)
    assert "FitResult(set 'linear'" in repr(res) and "<table" in res._repr_html_()
    assert list(res.to_frame().columns) == ["equation", "value_SI", "unit", "primed", "std_error_SI", "fixed"]


def test_the_library_refuses_a_ship_at_another_scale_than_its_tracks():
    """Checks live in the library: fit() with the 1:45.7 model on full-scale tracks is an error
    (before, only the CLI checked and fit() ran silently)."""
    full = shipid.load_ship("kvlcc2")
    run = shipid.simulate(full, "turning")
    with pytest.raises(InputError, match="scale"):
        shipid.fit([run.track], "kvlcc2_l7", "linear")
    from shipid.engine.regression import FitSettings, fit, preset

    with pytest.raises(InputError, match="scale"):
        fit([run.track], shipid.load_ship("kvlcc2_l7"), preset("linear"), FitSettings())


def test_predict_refuses_another_ship_and_warns_about_unresolved_directions():
    ship = shipid.load_ship("kvlcc2")
    turn = shipid.simulate(ship, "turning").track
    res = shipid.fit([turn], ship, "lar35", h=2.0)
    with pytest.raises(InputError, match="fitted for ship 'kvlcc2'"):
        shipid.predict(res, "turning", ship="kvlcc2_l7")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        shipid.predict(res, shipid.TurningCircle(35), duration=100.0)
    assert any(issubclass(x.category, ShipidWarning) and "unresolved" in str(x.message) for x in w)


def test_rudder_is_a_magnitude():
    with pytest.raises(InputError, match="magnitude"):
        shipid.simulate("kvlcc2", shipid.TurningCircle(-35, "starboard"))
