"""Each option is defined once (FitSettings fields with their Option: help, choices, CLI flag);
the command line and the dashboard are built from that definition.  These tests fail when one of
them drifts: a flag, a choice list, a default or a help text that differs from the definition."""
import argparse

import pytest

from shipid.engine import cli
from shipid.engine.io import FORMATS
from shipid.engine.options import option_of, options
from shipid.engine.regression import FitSettings
from shipid.engine.sim import MANOEUVRES


def _fit_parser():
    p = cli.build_parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["fit"]


def test_every_fit_option_is_a_cli_flag_with_its_help_and_choices():
    actions = {a.dest: a for a in _fit_parser()._actions}
    for name, (default, opt) in options(FitSettings).items():
        if opt.cli is None:
            continue
        a = actions[name]
        assert opt.cli in a.option_strings, name
        assert a.help.startswith(opt.help), name
        assert tuple(a.choices or ()) == tuple(opt.choices if not isinstance(default, bool) else ()), name
    # options without a flag of their own are reachable through another one (documented in the help)
    assert option_of(FitSettings, "rcond_eq").cli is None and "--rcond" in option_of(FitSettings, "rcond_eq").help


def test_cli_defaults_are_the_library_defaults():
    args = cli.build_parser().parse_args(["fit", "t.csv", "--out", "c.json"])
    assert cli.settings_from(args, FitSettings) == FitSettings()
    args = cli.build_parser().parse_args(["fit", "t.csv", "--out", "c.json", "--no-xg", "--rcond", "Y=1e-6",
                                          "--filter", "rts", "--known", "model", "--trim-edges", "2"])
    st = cli.settings_from(args, FitSettings)
    assert (st.xg, st.rcond_eq, st.filter, st.known, st.trim_edges) == (False, (("Y", 1e-6),), "rts", "model", 2)


@pytest.mark.parametrize("bad,needle", [(["--rcond", "1_0"], "--rcond"), (["--h", "nan"], "--h"),
                                        (["--ridge", "-1"], "--ridge"), (["--trim-edges", "x"], "--trim-edges"),
                                        (["--rcond", "1e-6", "--rank", "X=3"], "either")])
def test_bad_option_values_name_the_option(bad, needle):
    from shipid.engine.errors import InputError

    args = cli.build_parser().parse_args(["fit", "t.csv", "--out", "c.json", *bad])
    with pytest.raises(InputError, match=needle):
        cli.settings_from(args, FitSettings)


def test_cli_lists_are_the_library_lists():
    assert cli.FORMATS == FORMATS and cli.MANOEUVRES == MANOEUVRES


def test_dashboard_controls_use_the_definitions():
    viser = pytest.importorskip("viser")
    import socket

    from shipid.dashboard.app import Dashboard, load_inputs
    from shipid.dashboard.pipeline import Settings

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ship, tracks = load_inputs(None, "kvlcc2")
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    dash = Dashboard(server, tracks, ship)
    try:
        ses = dash.new_session(server.gui, server.scene)
        c = ses.controls
        assert tuple(c.known.options) == option_of(FitSettings, "known").choices
        assert tuple(c.solver.options) == option_of(FitSettings, "solver").labels
        assert tuple(c.filter.options) == option_of(FitSettings, "filter").examples
        assert c.h._impl.props.hint == option_of(FitSettings, "h").help
        assert c.known._impl.props.hint == option_of(FitSettings, "known").help
        d = Settings()
        f = FitSettings()
        assert (d.filter, d.known, d.solver, d.ridge, d.xg) == (f.filter, f.known, f.solver, f.ridge, f.xg)
        ses.close()
    finally:
        dash.close()
        server.stop()
