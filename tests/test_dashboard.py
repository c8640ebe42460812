"""In-process dashboard tests: a real viser server, sessions built on its GUI/scene APIs (which
behave like a client's), driven by assigning handle values (fires on_update synchronously, DESIGN
§9).  Each test checks that the engine result *and* the content sent to the browser changed."""
from __future__ import annotations

import inspect
import io
import json
import math
import socket

import numpy as np
import plotly.graph_objects as go
import pytest

viser = pytest.importorskip("viser")

from shipid.dashboard import app as app_mod
from shipid.dashboard import figures as F
from shipid.dashboard import scene as S
from shipid.dashboard.app import Dashboard, load_inputs
from shipid.engine.io import write_track
from shipid.engine.io.coeffile import from_dict
from shipid.engine.regression.terms import display_name
from shipid.engine.sim import SimResult
from shipid.engine.track import Track


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def dash():
    ship, tracks = load_inputs(None, "kvlcc2")
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    d = Dashboard(server, tracks, ship)
    yield d
    d.close()
    server.stop()


@pytest.fixture
def session(dash):
    s = dash.new_session(dash.server.gui, dash.server.scene)
    assert s.wait_idle(30), "first fit did not finish"
    yield s
    s.close()


def sv_trace(session, eq):
    fig = session.figures["singular_values"]
    return next(t for t in fig.data if t.legendgroup == eq and t.mode == "lines+markers")


def test_default_session_fits_the_merged_sample_set(session):
    r = session.result
    assert r.fit is not None and not r.errors
    assert set(r.settings.tracks) == {"acceleration", "zigzag_10_10_starboard", "zigzag_20_20_starboard",
                                      "turning_35_starboard"}
    assert len(r.fit.coefficients) == 35
    assert r.prediction is not None and not r.prediction.diverged
    assert r.metrics_pred["manoeuvre"] == "turning"
    # everything a browser sees was sent
    for name in ("coefficients", "singular_values", "diagnostics", "unresolved", "imo", "time_series",
                 "forces_X", "forces_Y", "forces_N"):
        assert name in session.figures
    assert "X<sub>uu</sub>" in session.figures["coefficients"]
    assert "Advance" in session.figures["imo"]
    assert len(sv_trace(session, "X").y) == 9


def test_toggle_coefficient_refits_and_updates_table_and_svd(session):
    before = session.result
    session.controls.coef_boxes["Xuu"].value = False
    assert session.wait_idle(10)
    r = session.result
    assert "Xuu" not in r.fit.names and "Xuu" in before.fit.names
    assert r.fit.equation("X").rank == 8
    assert "X<sub>uu</sub>" not in session.figures["coefficients"]
    assert len(sv_trace(session, "X").y) == 8
    assert r.prediction is not before.prediction            # re-simulated with the new set
    # all / none per equation
    session.controls.set_all("Y", False)
    assert session.wait_idle(10)
    assert not any(n.startswith("Y") for n in session.result.fit.names)
    session.controls.set_all("Y", True)
    assert session.wait_idle(10)
    assert sum(n.startswith("Y") for n in session.result.fit.names) == 13


def test_changing_h_changes_the_regression_data_and_coefficients(session):
    before = dict(session.result.fit.coefficients)
    session.controls.h.value = 5.0
    assert session.wait_idle(10)
    r = session.result
    assert dict(r.fit.provenance)["h_s"] == 5.0
    after = dict(r.fit.coefficients)
    assert after["Xudot"] != pytest.approx(before["Xudot"], rel=1e-6)
    assert r.fit.equation("X").n_rows < 4659                 # coarser h-grid, fewer rows


def test_rank_slider_truncates_and_reports_unresolved_directions(session):
    session.controls.truncation.value = "rank"
    assert session.wait_idle(10)
    assert session.controls.rank["Y"].visible and not session.controls.thr["Y"].visible
    session.controls.rank["Y"].value = 9
    assert session.wait_idle(10)
    e = session.result.fit.equation("Y")
    assert e.rank == 9 and len(e.unresolved) == 4
    md = session.figures["unresolved"]
    assert md.count("**Y**") == 4
    tr = sv_trace(session, "Y")
    assert list(tr.marker.color).count("white") == 4        # discarded singular values drawn open
    # per-equation relative threshold (engine has one rcond: applied as the equivalent rank)
    session.controls.truncation.value = "relative threshold"
    session.controls.thr["N"].value = -2.0
    assert session.wait_idle(10)
    eN, eX = session.result.fit.equation("N"), session.result.fit.equation("X")
    assert eN.rank == sum(1 for s in eN.singular_values if s > 1e-2 * eN.singular_values[0])
    assert eN.rank < 13 and eX.rank == 9


def test_choosing_tracks_and_manoeuvre(session, monkeypatch):
    c = session.controls
    for name in ("acceleration", "zigzag_10_10_starboard", "zigzag_20_20_starboard"):
        c.track_boxes[name].value = False
    assert session.wait_idle(10)
    r = session.result
    assert dict(r.fit.provenance)["tracks"] == ("turning_35_starboard",)
    assert tuple(session.panel.forces_on.options) == ("(automatic)", "turning_35_starboard", "predicted manoeuvre")
    # a diverging prediction (the turning-circle-only set of thesis §8.1 does this in a 20/20
    # zig-zag; forced here so the test does not depend on the engine's numerics) is shown with
    # its time and reason, in the table, the status, a notification and the plan view
    real = session.pipeline.predict

    def diverging(*a):
        sim = real(*a)
        df = sim.track.data[sim.track.data["t_s"] <= 155.0].reset_index(drop=True)
        return SimResult(Track(df, sim.track.meta), True, "diverged at t = 155.0 s: non-finite state", 155.0)
    monkeypatch.setattr(session.pipeline, "predict", diverging)
    c.manoeuvre.value = "Zig-zag 20°/20° starboard"
    assert session.wait_idle(10)
    p = session.result.prediction
    assert p.diverged and p.t_stop == 155.0
    assert "non-finite state" in session.figures["imo"]
    assert session.plan.pred_df["t_s"].iloc[-1] <= 155.0
    monkeypatch.undo()
    assert "Prediction diverged" in session.figures["imo"] and f"{p.t_stop:.1f} s" in session.figures["imo"]
    assert any(t == "Prediction diverged" for t, _ in session.notifications)
    # no track at all: a notification, no crash; ticking one back refits
    c.track_boxes["turning_35_starboard"].value = False
    assert session.wait_idle(10)
    assert session.result.fit is None and any("no track selected" in b for _, b in session.notifications)
    c.track_boxes["zigzag_10_10_starboard"].value = True
    assert session.wait_idle(10)
    assert session.result.fit is not None
    # a loaded track as the manoeuvre: reference is the track itself
    c.manoeuvre.value = "Track: zigzag_10_10_port"
    assert session.wait_idle(10)
    assert session.result.reference.name == "zigzag_10_10_port"
    assert session.result.metrics_pred["manoeuvre"] == "zigzag"


def test_forces_decomposition_follows_source_and_toggles(session):
    fX = session.figures["forces_X"]
    names = {t.name for t in fX.data}
    assert {"hull total Σ", "propeller + rudder", "rigid body (inertia)"} <= names
    assert len(fX.data) == 9 + 3
    session.panel.forces_on.value = "predicted manoeuvre"
    assert session.wait_idle(10)
    assert "predicted" in session.result.forces_label
    session.panel.top.value = True
    assert session.wait_idle(10)
    assert len(session.figures["forces_Y"].data) == 8 + 3


def test_two_sessions_keep_separate_state(dash):
    a = dash.new_session(dash.server.gui, dash.server.scene)
    b = dash.new_session(dash.server.gui, dash.server.scene)
    try:
        assert a.wait_idle(30) and b.wait_idle(30)
        a.controls.coef_boxes["Nrdot"].value = False
        b.controls.h.value = 2.0
        assert a.wait_idle(10) and b.wait_idle(10)
        assert "Nrdot" not in a.result.fit.names and "Nrdot" in b.result.fit.names
        assert dict(a.result.fit.provenance)["h_s"] == 1.0 and dict(b.result.fit.provenance)["h_s"] == 2.0
        nrdot = display_name("Nrdot", "html")
        assert nrdot not in a.figures["coefficients"] and nrdot in b.figures["coefficients"]
        assert a.settings is not b.settings and a.tracks is not b.tracks
        assert a.plan.p != b.plan.p                          # own scene nodes
    finally:
        a.close()
        b.close()


def test_debounce_coalesces_a_burst(session):
    n0 = session.compute_count
    for v in (2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 3.0):      # a dragged number field
        session.controls.h.value = v
    assert session.wait_idle(10)
    assert session.compute_count - n0 <= 2
    assert dict(session.result.fit.provenance)["h_s"] == 3.0


def test_busy_indicator_and_errors_never_escape(dash):
    s = dash.new_session(dash.server.gui, dash.server.scene)
    s.busy_after = 0.0                                       # everything counts as slow
    try:
        s.controls.h.value = 3.0
        assert s.wait_idle(10)
        assert s.busy_count >= 1 and not s.controls.busy.visible
        # a value outside the widget's bounds is rejected on the server: the last good one stays
        s.controls.h.value = -1.0
        assert any(t == "Value rejected" and "h (s)" in b and "outside" in b for t, b in s.notifications)
        assert s.controls.h.value == 3.0 and s.settings.h == 3.0
        # an exception inside a callback becomes a notification
        def boom(**changes):
            raise RuntimeError("boom")
        s.set = boom
        s.controls.xg.value = not s.controls.xg.value
        del s.set
        assert any("RuntimeError: boom" in b for _, b in s.notifications)
        # the preset switch rebuilds the coefficient checkboxes
        s.controls.preset.value = "linear"
        assert s.wait_idle(10)
        assert set(s.controls.coef_boxes) == {"Xudot", "Xu", "Yvdot", "Yv", "Yr", "Nrdot", "Nv", "Nr"}
        assert s.result.fit.names == ("Xudot", "Xu", "Yvdot", "Yv", "Yr", "Nrdot", "Nv", "Nr")
        assert s.controls.rank["X"].max == 2
    finally:
        s.close()


def test_upload_validates_and_adds_a_track(session, tmp_path):
    session.add_upload("bad.csv", b"t_s,x_m\n0,0\n")
    assert session.notifications[-1][0] == "Upload rejected" and "bad.csv" in session.notifications[-1][1]
    session.add_upload("notes.txt", b"hello")
    assert session.notifications[-1][0] == "Upload rejected"
    tr = session.tracks["zigzag_10_10_port"]
    path = write_track(tr, tmp_path / "my_trial.csv")
    from viser._gui_handles import GuiEvent, UploadedFile
    up = session.controls.upload                             # what viser does when a browser uploads:
    for _ in range(2):
        up._impl.value = UploadedFile("my_trial.csv", path.read_bytes())
        for cb in up._impl.update_cb:
            cb(GuiEvent(client=None, client_id=None, target=up))
    assert session.wait_tasks(60)                            # read off the callback thread
    assert "my_trial" in session.tracks
    name = "my_trial_2"                                      # the second upload gets a unique name
    assert "Track: my_trial_2" in session.controls.manoeuvre.options
    assert name in session.tracks and session.tracks[name].meta.source.startswith("upload")
    assert name in session.controls.track_boxes
    session.controls.track_boxes[name].value = True
    assert session.wait_idle(10)
    assert name in dict(session.result.fit.provenance)["tracks"]


def test_exports(session):
    for kind in ("json", "csv", "html", "png"):
        session.export(kind)
    files = dict(session.downloads)
    js = json.loads(files["kvlcc2_lar35_coefficients.json"])
    res = from_dict(js)
    assert dict(res.coefficients) == pytest.approx(dict(session.result.fit.coefficients))
    csv = files["kvlcc2_lar35_coefficients.csv"].decode()
    assert csv.splitlines()[0].startswith("name,equation,value_SI") and len(csv.splitlines()) == 36
    html = files["kvlcc2_lar35_report.html"].decode()
    assert html.count("Plotly.newPlot") >= 6 and "X<sub>uu</sub>" in html and "Differentiation step h" in html
    assert "cdn.plot.ly/plotly" not in html and "<script src=\"http" not in html     # plotly embedded
    assert html.index("* plotly.js v") < html.index("Plotly.newPlot")                  # ... before any figure
    png = files["kvlcc2_lar35_plan_view.png"]
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image
    assert Image.open(io.BytesIO(png)).size[0] >= 800


def test_figures_are_valid_plotly(session):
    """The figures are built without validation for speed; check them with validation here."""
    for name, fig in session.figures.items():
        if isinstance(fig, go.Figure):
            go.Figure(fig.to_dict())                          # raises on an invalid property
    for ax in ("xaxis", "yaxis"):
        assert session.figures["singular_values"].layout[ax].title.text
    lay = session.figures["time_series"].layout
    assert [lay[f"yaxis{k}"].title.text for k in ("", "2", "3", "4", "5")] == \
        ["u (m/s)", "v (m/s)", "r (°/s)", "ψ (°)", "δ (°)"]
    assert session.figures["singular_values"].layout.yaxis.type == "log"


def test_plan_view_geometry():
    o = S.hull_outline(320.0, 58.0)
    assert o[:, 0].max() == pytest.approx(160.0) and abs(o[:, 1]).max() == pytest.approx(29.0)
    bow = o[np.argmax(o[:, 0])]
    assert bow[1] == pytest.approx(0.0)                       # pointed bow on the centre line
    # heading 90 deg (east): the bow points to scene +X (east)
    pts = S.body_to_scene(o, 0.0, 0.0, np.pi / 2)
    assert pts[np.argmax(o[:, 0])] == pytest.approx([160.0, 0.0], abs=1e-9)
    w = S.heading_wxyz(np.pi / 2)
    assert w == pytest.approx((np.cos(-np.pi / 4), 0, 0, np.sin(-np.pi / 4)))
    v, f = S.polygons_mesh([pts], 1.0)
    assert v.shape == (len(o) + 1, 3) and f.shape == (len(o), 3)


def test_plan_view_draws_contours_every_interval(session):
    r = session.result
    T = float(r.reference.data["t_s"].iloc[-1])
    session.set_interval(100.0)
    n_ref = len(session.plan.contours[0])
    assert n_ref == int(T // 100) + 1
    session.set_interval(50.0)
    assert len(session.plan.contours[0]) == int(T // 50) + 1
    session.set_time(200.0)
    m = session.plan.markers["ref"]
    x, y, psi = S.sample_state(r.reference.data, 200.0)
    assert tuple(m.position[:2]) == pytest.approx((y, x))
    assert session.plan.time_label.text == "t = 200 s"
    pose = session.plan.camera_pose(1.0)
    e0, e1, n0, n1 = session.plan.box
    assert pose["look_at"][0] == pytest.approx((e0 + e1) / 2) and pose["position"][2] > 1000


def test_main_signature_and_urls():
    assert list(inspect.signature(app_mod.main).parameters) == ["host", "port", "tracks_dir", "ship_name", "mapping"]
    assert any("127.0.0.1" in u for u in app_mod._urls("0.0.0.0", 8080))
    assert app_mod._urls("127.0.0.1", 9000) == ["http://127.0.0.1:9000"]


def test_imo_table_shows_divergence():
    sim = SimResult(track=None, diverged=True, reason="diverged at t = 206.0 s: non-finite state", t_stop=206.0)
    html = F.imo_table_html(None, None, sim)
    assert "206.0 s" in html and "non-finite state" in html


def test_upload_port_convention(session, tmp_path):
    """A CSV written in the port-positive convention (no sidecar) is negated when the user says so."""
    tr = session.tracks["zigzag_20_20_starboard"]
    df = tr.data.copy()
    df["delta_rad"] = -df["delta_rad"]                       # as a port-positive log would store it
    from shipid.engine.track import TrackMeta
    path = write_track(Track(df, TrackMeta(name="portlog")), tmp_path / "portlog.csv")
    (tmp_path / "portlog.meta.json").unlink()                # uploaded alone, without its sidecar
    name = session.add_upload("portlog.csv", path.read_bytes(), rudder_sign="port")
    assert name == "portlog"
    np.testing.assert_allclose(session.tracks[name].data["delta_rad"], tr.data["delta_rad"])


@pytest.mark.shared_data
def test_upload_simman_hsva_file(session):
    """A SIMMAN HSVA file uploaded to the dashboard is recognised by the engine loader as a zig-zag.
    Needs ../shared/data: skipped, with the reason shown, when that file is absent (never a silent pass)."""
    from conftest import SHARED_DATA

    hsva = SHARED_DATA / "HSVA_CPMC_KVLCC2_Z_10_10_P.dat"
    if not hsva.is_file():
        pytest.skip(f"shared data file {hsva} not found")
    n2 = session.add_upload(hsva.name, hsva.read_bytes())
    assert n2 is not None and session.tracks[n2].meta.manoeuvre == "zigzag"
    assert n2 in session.tracks and len(session.tracks[n2].data) > 100


# ---------------------------------------------------------------------------------- issue 13

def test_weakest_directions_always_shown_each_combination_once(session):
    """At the default threshold nothing is discarded, yet the SVD tab lists the 3 weakest
    directions of every equation with sigma/sigma_max, each combination written once; lowering
    the rank flags the discarded ones."""
    from shipid.dashboard.pipeline import WEAK_K
    md = session.figures["unresolved"]
    r = session.result
    assert all(e.rank == len(e.names) for e in r.fit.equations)
    for eq in "XYN":
        assert md.count(f"**{eq}** σ") == WEAK_K
    smallest = {e.equation: e.singular_values[-1] / e.singular_values[0] for e in r.fit.equations}
    weak = {d.equation: d for d in r.weak if d.index == d.n}
    for eq, rel in smallest.items():                     # the weakest is the fit's smallest singular value
        assert weak[eq].rel == pytest.approx(rel, rel=1e-4)
        assert F._sci(weak[eq].rel) in md
    assert "⚠" not in md and "None is below the threshold" in md
    for line in md.splitlines()[1:]:
        if line.startswith("- "):
            comb = line.split(": ", 1)[1]
            first = comb.split(" ")[-1]
            assert line.count(first) == 1, line          # the combination once, not twice
    session.controls.truncation.value = "rank"
    assert session.wait_idle(10)
    session.controls.rank["N"].value = 9
    assert session.wait_idle(10)
    md = session.figures["unresolved"]
    assert md.count("**N** σ") == 4 and md.count("⚠ discarded by the chosen rank") == 4
    assert md.count("**X** σ") == WEAK_K


def test_reference_error_column_is_not_comparable_for_lar35(session):
    """lar35 has terms without an MMG counterpart: no per-coefficient error (no red +563 %), the
    column says 'not comparable' and the hull force is compared with the MMG hull force on the
    fitted data instead; a set that maps 1:1 gets its coefficient errors."""
    html = session.figures["coefficients"]
    assert "not comparable" in html and "class='sid-bad'" not in html and " %</span>" not in html
    rf = dict((eq, (d, ref)) for eq, d, ref in session.result.reference_forces)
    assert set(rf) == {"X", "Y", "N"}
    for eq, (d, ref) in rf.items():                      # a near-perfect fit of clean MMG data
        assert 0 < d < 0.15 * ref, (eq, d, ref)
    assert "RMS difference" in session.figures["reference_forces"]
    # a 1:1 set: taylor3 without its terms that have no MMG counterpart
    from shipid.engine.regression import reference_primed
    session.controls.preset.value = "taylor3"
    assert session.wait_idle(10)
    ref = reference_primed(session.ship, session.settings.terms)
    for name, box in session.controls.coef_boxes.items():
        if ref.get(name) is None:
            box.value = False
    assert session.wait_idle(10)
    html = session.figures["coefficients"]
    assert "not comparable" not in html and " %</span>" in html
    assert session.result.reference_forces == () and session.figures["reference_forces"] == ""


def test_plan_view_readable_on_a_long_narrow_track():
    """A 12 km straight run north: ship symbols enlarged (noted), contours that do not overlap,
    at least MIN_TICKS labels along the narrow east axis too."""
    import pandas as pd

    from shipid.engine.ship import load_ship
    ship = load_ship("kvlcc2")
    t = np.arange(0.0, 1500.0, 1.0)
    df = pd.DataFrame({"t_s": t, "x_m": 8.0 * t, "y_m": 60.0 * np.sin(t / 80.0), "psi_rad": 0.0 * t})
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        pv = S.PlanView(server.scene, ship, prefix="/t")
        pv.update(df, df, 10.0, "ref", "pred")
        assert pv.symbol_k > 1                                # L = 320 m on a 12 km track
        assert pv.symbol_k * ship.L >= S.SYMBOL_FRACTION * 12_000 - 1e-6
        iv = pv.intervals["ref"]
        assert iv > 10.0 and 8.0 * iv >= pv.symbol_k * ship.L    # contours do not overlap
        east, north = pv.ticks
        assert len(east) >= S.MIN_TICKS and len(north) >= S.MIN_TICKS
        assert pv.tick_steps[0] < pv.tick_steps[1]           # the narrow east axis: finer labels
        # north arrow and scale bar follow the camera; hidden in 3-D
        pv.set_view((0.0, 6000.0, 0.0), 20_000.0, S.FOV, 0.8)
        ov = pv.overlay
        assert ov["visible"] and ov["scale_m"] in (500, 1000, 2000)
        assert ov["bar"][2] - ov["bar"][0] == ov["scale_m"]
        pv.set_view((0.0, 6000.0, 0.0), 20_000.0, S.FOV, 0.8, plan=False)
        assert not pv.overlay["visible"]
    finally:
        server.stop()


def test_a_drag_while_the_camera_is_refitted_springs_back():
    """The first-drag race: the dock correction refits the camera (a new plan pose), the browser then
    echoes its pose from before the fit, and the user's drag orbits the fitted pose.  That drag is an
    orbit of a recent plan pose: it is turned back to top-down about the fitted point at the fitted
    distance.  A tilted pose about a point and distance that were never a plan pose (an intermediate
    while a fit is applied) is left alone."""
    from types import SimpleNamespace

    import pandas as pd

    from shipid.engine.ship import load_ship
    ship = load_ship("kvlcc2")
    t = np.arange(0.0, 600.0, 1.0)
    df = pd.DataFrame({"t_s": t, "x_m": 400.0 * np.sin(t / 100.0), "y_m": 6.0 * t, "psi_rad": 0.0 * t})   # east-west
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        pv = S.PlanView(server.scene, ship, prefix="/t")
        pv.update(df, df, 10.0, "ref", "pred")
        plan_q = (0.0, 1.0, 0.0, 0.0)
        cam = SimpleNamespace(aspect=1.6, max_orbit_distance=1e6, far=0.0, near=0.0, fov=0.0, up_direction=None,
                              position=None, look_at=None, wxyz=plan_q)
        pv.fit_camera(cam)
        old_look, old_pos = np.asarray(cam.look_at, float), np.asarray(cam.position, float)
        cam.aspect = 0.6                                   # the docks corrected: a narrower canvas
        pv.fit_camera(cam)
        look = np.asarray(cam.look_at, float)
        dist = float(np.linalg.norm(np.asarray(cam.position, float) - look))
        assert abs(dist - np.linalg.norm(old_pos - old_look)) > 0.1 * dist     # two different plan poses
        assert not pv.orbited(SimpleNamespace(wxyz=plan_q, look_at=old_look, position=old_pos))   # the echo
        tilt = math.radians(10)
        q = (-math.sin(tilt / 2), math.cos(tilt / 2), 0.0, 0.0)
        drag = SimpleNamespace(wxyz=q, look_at=tuple(look), up_direction=None,
                               position=tuple(look + dist * np.array([0.0, -math.sin(tilt), math.cos(tilt)])))
        assert pv.orbited(drag) and pv.snap_to_plan(drag)
        pos, at = S.plan_pose(look, dist)
        np.testing.assert_allclose(drag.position, pos, atol=1e-6 * dist)
        np.testing.assert_allclose(drag.look_at, at, atol=1e-6 * dist)
        elsewhere = SimpleNamespace(wxyz=q, look_at=tuple(look + [3000.0, 0.0, 0.0]),
                                    position=tuple(look + [3000.0, 0.0, 0.0] + 0.5 * dist * np.array([0.0, -0.17, 0.98])))
        assert not pv.orbited(elsewhere)
    finally:
        server.stop()


def test_view_is_plan_and_snap_geometry():
    assert S.view_is_plan((0.0, 1.0, 0.0, 0.0))                   # looking down, north up
    tilt = math.radians(10)
    # the nadir camera (0, 1, 0, 0) rotated by 10 deg about scene X (a tilt): no longer a plan view
    w = (-math.sin(tilt / 2), math.cos(tilt / 2), 0.0, 0.0)
    assert not S.view_is_plan(w)
    assert S.view_is_plan((-math.sin(0.01), math.cos(0.01), 0.0, 0.0))   # 1.1 deg: within tolerance
    assert not S.view_is_plan((0.0, 0.0, 1.0, 0.0))               # looking down, south up
    pos, look = S.plan_pose((10.0, 20.0, 0.0), 1000.0)
    assert pos[2] == pytest.approx(1000.0) and pos[0] == 10.0 and pos[1] < 20.0


def test_envelope_excursions_coloured_in_the_plan_view(session):
    """Fitted to zig-zags only, the 35 deg turning circle leaves the fit's envelope (rudder, drift):
    those segments of the predicted track are over-drawn and named in the legend; with the turning
    circle in the fit they are gone."""
    c = session.controls
    assert session.result.excursions == () and not session.plan.excursions
    assert not any("envelope" in e for e in session.plan.legend_entries)
    for name in ("acceleration", "turning_35_starboard"):
        c.track_boxes[name].value = False
    assert session.wait_idle(20)
    r = session.result
    assert r.excursions and "rudder_deg" in r.excursions[0].quantities
    assert session.plan.excursions == tuple((e.t_start, e.t_end) for e in r.excursions)
    assert any("outside the fitted envelope" in e for e in session.plan.legend_entries)
    assert "outside the fitted envelope" in c.legend.content
    c.track_boxes["turning_35_starboard"].value = True
    assert session.wait_idle(20)
    assert session.result.excursions == () and session.plan.excursions == ()
    assert "outside" not in c.legend.content


def test_failed_fit_leaves_no_prediction_in_the_legend(session):
    c = session.controls
    assert "prediction" in c.legend.content and "prediction — fitted set" in session.plan.legend_entries
    for eq in "XYN":
        c.set_all(eq, False)
    assert session.wait_idle(10)
    assert session.result.fit is None and session.plan.pred_df is None
    assert "prediction — fitted set" not in session.plan.legend_entries
    assert "prediction" not in c.legend.content
    c.set_all("X", True)
    c.set_all("Y", True)
    c.set_all("N", True)
    assert session.wait_idle(10)
    assert "prediction — fitted set" in session.plan.legend_entries


def test_baseline_pin_and_compare(session):
    """Pin the fit, change it: the Baseline tab compares coefficients, singular values and IMO
    figures; the plan view overlays the baseline's prediction; clearing removes both."""
    s = session
    assert "No baseline" in s.figures["baseline"]
    s.pin_baseline()
    assert s.wait_idle(10)
    assert s.baseline is not None and s.plan.base_df is not None
    assert "0 of 35 coefficients differ" in s.figures["baseline"]
    base_td = s.result.metrics_pred["tactical_diameter_L"]
    s.controls.coef_boxes["Yrrr"].value = False
    s.controls.coef_boxes["Nrrr"].value = False
    assert s.wait_idle(10)
    html = s.figures["baseline"]
    assert "off now" in html and "coefficients differ" in html and "0 of 35" not in html
    assert "<th>Baseline</th><th>Current</th>" in html and "κ baseline" in html
    assert f"{base_td:.4g}" in html                      # the baseline's tactical diameter
    assert any(e.startswith("baseline") for e in s.plan.legend_entries) and "baseline" in s.controls.legend.content
    # the baseline follows the manoeuvre
    s.controls.manoeuvre.value = "Zig-zag 10°/10° starboard"
    assert s.wait_idle(10)
    assert "Overshoot 1" in s.figures["baseline"] and s.plan.base_df is not None
    rep = __import__("shipid.dashboard.report", fromlist=["x"]).build_report(s)
    assert "Baseline vs current" in rep
    s.clear_baseline()
    assert s.wait_idle(10)
    assert s.plan.base_df is None and "No baseline" in s.figures["baseline"]
    assert not any(e.startswith("baseline") for e in s.plan.legend_entries)


def test_force_summary_sorted_and_largest_n_in_the_report(session, monkeypatch):
    from shipid.dashboard import report
    fig = session.figures["forces_summary"]
    bars = {t.name: t for t in fig.data}
    assert set(bars) == {"X", "Y", "N"} and len(bars["X"].x) == 9 and len(bars["Y"].x) == 13
    for t in bars.values():
        assert list(t.x) == sorted(t.x)                   # largest at the top (plotly draws bottom-up)
    ranking = F.contribution_ranking(session.result.forces, "Y")
    assert ranking[0][1] >= ranking[-1][1] and t.type == "bar"
    html = report.build_report(session)
    assert "largest contributions per equation" not in html
    session.panel.top.value = True
    assert session.wait_idle(10)
    assert all(len(t.x) == 8 for t in session.figures["forces_summary"].data if t.name != "X")
    made = []
    real = F.forces_figure

    def spy(*a, **kw):
        fig = real(*a, **kw)
        made.append(len(fig.data))
        return fig
    monkeypatch.setattr(report.F, "forces_figure", spy)
    html = report.build_report(session)
    assert "the 8 largest contributions per equation" in html
    assert made == [8 + 3, 8 + 3, 8 + 3]                  # X has 9 terms: 8 of them; Y, N: 8 of 13
    assert html.count("RMS contribution per coefficient") == 1


# ---------------------------------------------------------------------------------- refinement, hand tuning

def test_refinement_replaces_the_fit_until_the_fit_settings_change(session):
    svd = session.result.fit
    td_svd = session.result.metrics_pred["tactical_diameter_L"]
    job = session.start_refine()
    assert job is not None and session.wait_refine(60) and job.state == "done"
    assert session.wait_idle(10)
    r = session.result
    assert r.refine is not None and r.refine.result.accepted and r.svd_fit is svd
    assert r.fit is r.refine.result.fit and r.fit is not svd and r.fit.factors
    assert r.metrics_pred["tactical_diameter_L"] != td_svd                  # predictions use the refined set
    # the force breakdown on a fitted track uses the refined rudder factor too: Y_R is proportional
    # to the rudder normal force, so the known side force is the plain ship's times the factor
    c = dict(r.fit.factors)["rudder_force"]
    assert "fitted data" in r.forces_label and abs(c - 1.0) > 1e-3
    idx = r.settings.tracks.index(r.forces_label.split("'")[1])
    plain = r.data[r.data["track"] == idx].set_index("t_s")["known_Y_N"]
    fy = r.forces["Y"].set_index("t_s")["known"]
    assert np.allclose(fy.to_numpy(), c * plain.loc[fy.index].to_numpy(), rtol=1e-9, atol=1e-9)
    assert "Refined set" in session.figures["set_banner"]
    html = session.figures["refinement"]
    assert "sid-refine" in html and all(n in html for n in r.settings.tracks)
    assert session.controls.refine_md.content.startswith("✔")
    # a change that is not a fit setting keeps it, a fit setting drops it
    session.controls.manoeuvre.value = "Zig-zag 10°/10° starboard"
    assert session.wait_idle(10) and session.result.refine is not None
    from shipid.dashboard import report
    assert "Refinement</h2>" in report.build_report(session)
    session.controls.h.value = 1.5
    assert session.wait_idle(20)
    assert session.refined is None and session.result.refine is None and session.result.fit is session.result.svd_fit
    assert ("Refined set discarded" in [t for t, _ in session.notifications])


def test_rejected_refinement_keeps_the_svd_set_and_says_why(session):
    from dataclasses import replace

    from shipid.engine.refine import refine

    def rejected(fit, tracks, ship, settings, data, progress):
        res = refine(fit, tracks, ship, settings=settings, data=data, progress=progress)
        return replace(res, fit=fit, accepted=False, status="rejected",
                       reason="standard manoeuvre(s) diverge with the refined set: 35 deg turn to port")
    session.refine_fn = rejected
    svd = session.result.fit
    session.start_refine()
    assert session.wait_refine(60) and session.wait_idle(10)
    r = session.result
    assert r.fit is svd and r.refine is not None and not r.refine.result.accepted
    title, body = next((t, b) for t, b in reversed(session.notifications) if t.startswith("Refinement"))
    assert title == "Refinement rejected" and "35 deg turn to port" in body and "SVD set is kept" in body
    assert "rejected" in session.figures["refinement"] and "35 deg turn to port" in session.figures["set_banner"]


def test_a_fit_setting_change_cancels_a_running_refinement(session):
    import time

    from shipid.engine.refine import refine

    def slow(fit, tracks, ship, settings, data, progress):
        def p(f, t):
            progress(f, t)
            time.sleep(0.5)
            progress(f, t)
        return refine(fit, tracks, ship, settings=settings, data=data, progress=p)
    session.refine_fn = slow
    job = session.start_refine()
    end = time.monotonic() + 20
    while job.state != "running" and time.monotonic() < end:
        time.sleep(0.02)
    session.controls.coef_boxes["Xuu"].value = False
    assert session.wait_refine(10) and job.state == "cancelled" and "fit settings changed" in job.text
    assert session.wait_idle(10) and session.refined is None and "Xuu" not in session.result.fit.names


def test_hand_tuning_rescales_records_provenance_and_marks_the_report(session):
    from shipid.dashboard import report

    r0 = session.result
    td0 = r0.metrics_pred["tactical_diameter_L"]
    nur = dict(r0.fit.coefficients)["Nur"]
    session.controls.scale_sliders["Nur"].value = 1.3
    assert session.wait_idle(10)
    r = session.result
    assert r.settings.scales == (("Nur", 1.3),) and r.svd_fit is r0.svd_fit      # no refit
    assert dict(r.fit.coefficients)["Nur"] == pytest.approx(1.3 * nur)
    assert r.metrics_pred["tactical_diameter_L"] != pytest.approx(td0, rel=1e-3)
    assert "Hand-tuned" in session.figures["set_banner"] and session.controls.scale_resets["Nur"].visible
    html = report.build_report(session)
    assert "hand-tuned set" in html and "Nur x1.30" in html
    session.export("json")
    doc = json.loads(session.downloads[-1][1])
    ht = doc["provenance"]["hand_tuned"]
    assert ht["changes"][0]["coefficient"] == "Nur" and ht["changes"][0]["factor"] == 1.3
    assert ht["history"][-1]["to"] == 1.3 and doc["coefficients"]["Nur"] == pytest.approx(1.3 * nur)
    assert dict(from_dict(doc).coefficients)["Nur"] == pytest.approx(1.3 * nur)      # reloadable
    session.controls.scale_sliders["Yur"].value = 0.8
    session.reset_scales(["Nur"])
    assert session.wait_idle(10) and session.settings.scales == (("Yur", 0.8),)
    assert float(session.controls.scale_sliders["Nur"].value) == 1.0
    session.reset_scales()
    assert session.wait_idle(10) and not session.settings.scales
    assert session.result.fit is session.result.svd_fit
    assert session.result.metrics_pred["tactical_diameter_L"] == pytest.approx(td0)


# ---------------------------------------------------------------------------------- measured tracks

def _model_scale_zigzags():
    import shipid
    ship = shipid.load_ship("kvlcc2_simman")
    out = []
    for a, side in ((10, "starboard"), (20, "port")):
        res = shipid.simulate(ship, shipid.ZigZag(float(a), float(a), side), dt=0.05, name=f"zz{a}{side[0]}")
        out.append((a, side, res.track))
    return ship, out


def _write_hsva(path, track):
    """A synthetic HSVA SIMMAN 2008 file (4 header lines, 12 columns, rudder positive to port)."""
    d = track.data.iloc[::2]
    psi = d["psi_rad"].to_numpy()
    u, v = d["u_mps"].to_numpy(), d["v_mps"].to_numpy()
    xd, yd = u * np.cos(psi) - v * np.sin(psi), u * np.sin(psi) + v * np.cos(psi)
    lines = [" HSVA, experimental data CPMC", " KVLCC2", " Z synthetic", " Time series of motions"]
    for k, (_, row) in enumerate(d.iterrows()):
        vals = [row["t_s"], row["x_m"], row["y_m"], math.degrees(row["psi_rad"]), xd[k], yd[k],
                math.degrees(row["r_radps"]), 0.0, -math.degrees(row["delta_rad"]), row["n_rps"], 40.0, 1.0]
        lines.append(" ".join(f"{v:18.9f}" for v in vals))
    path.write_text("\n".join(lines) + "\n", encoding="cp1252")


def test_tracks_folder_of_simman_dat_files_and_mapped_csvs(tmp_path):
    """`shipid dashboard --tracks DIR` on a folder of SIMMAN .dat files beside an open-water table
    and a README (skipped with a notice), and on a folder of logs read through a column mapping."""
    import warnings

    from shipid.engine.errors import ShipidWarning
    from shipid.engine.io.mapped import ColumnMapping, ColumnSpec

    ship, runs = _model_scale_zigzags()
    sim = tmp_path / "simman"
    sim.mkdir()
    for a, side, tr in runs:
        _write_hsva(sim / f"HSVA_CPMC_KVLCC2_Z_{a}_{a}_{side[0].upper()}.dat", tr)
    (sim / "kvlcc2_model_propeller_open_water.csv").write_text("J,KT,KQ\n0.1,0.3,0.04\n0.2,0.27,0.035\n")
    (sim / "README.md").write_text("data\n")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always", ShipidWarning)
        ship2, tracks = load_inputs(sim, None)
    assert ship2.name == "kvlcc2_simman" and ship2.scale == ship.scale
    assert sorted(t.name for t in tracks) == ["HSVA_CPMC_KVLCC2_Z_10_10_S", "HSVA_CPMC_KVLCC2_Z_20_20_P"]
    assert all(t.meta.scale == ship.scale for t in tracks)
    assert any("open_water" in str(x.message) and "skipped" in str(x.message) for x in w)
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    d = Dashboard(server, tracks, ship2)
    try:
        s = d.new_session(server.gui, server.scene)
        assert s.wait_idle(60)
        assert s.result.fit is not None
        for b in s.controls.track_boxes.values():
            b.value = True
        assert s.wait_idle(60)
        assert s.result.fit is not None and set(s.result.settings.tracks) == {t.name for t in tracks}
        # the delta sign of the port-positive files was converted: the fitted rudder response is a turn
        assert s.result.prediction is not None and not s.result.prediction.diverged
        s.close()
    finally:
        d.close()
        server.stop()
    # mapped logs: a folder of another layout opens with a mapping
    logs = tmp_path / "logs"
    logs.mkdir()
    for a, side, tr in runs:
        dd = tr.data.iloc[::4]
        rows = [f"{r.t_s:.3f},{r.y_m:.4f},{r.x_m:.4f},{math.degrees(r.psi_rad):.5f},{-math.degrees(r.delta_rad):.4f},"
                f"{r.n_rps * 60:.3f}" for r in dd.itertuples()]
        (logs / f"trial_{a}{side[0]}.csv").write_text("\n".join(["time,east,north,hdg,rud,rpm"] + rows) + "\n")
    mapping = ColumnMapping(t=ColumnSpec("time", "s"), x=ColumnSpec("north", "m"), y=ColumnSpec("east", "m"),
                            psi=ColumnSpec("hdg", "deg"), delta=ColumnSpec("rud", "deg"), n=ColumnSpec("rpm", "rpm"),
                            rudder_sign="port", max_gap_s=5.0, scale=ship.scale)
    ship3, mapped = load_inputs(logs, "kvlcc2_simman", mapping)
    assert len(mapped) == 2 and all(len(t.data) > 100 for t in mapped)
    np.testing.assert_allclose(mapped[0].data["x_m"].to_numpy()[:50], runs[0][2].data["x_m"].to_numpy()[::4][:50],
                               atol=1e-3)


SHARED_DATA = __import__("pathlib").Path(__file__).resolve().parents[1].parent / "shared" / "data" / "kvlcc2_simman2008"


@pytest.mark.skipif(not SHARED_DATA.is_dir(), reason="SIMMAN 2008 data folder not present")
@pytest.mark.filterwarnings("ignore::shipid.engine.errors.ShipidWarning")     # the skipped files' notices
def test_the_simman_folder_opens():
    ship, tracks = load_inputs(SHARED_DATA, None)
    assert ship.name == "kvlcc2_simman" and len([t for t in tracks if t.name.startswith("HSVA")]) == 13


def test_upload_with_sidecar_and_a_model_scale(session, tmp_path):
    """A model-scale CSV uploaded with its sidecar, or alone with 'CSV model scale λ' set, is read at its
    scale and Froude-scaled to the (full-scale) ship; alone at the default scale it is taken at the
    ship's scale, never silently as another."""
    import shipid
    model = shipid.load_ship("kvlcc2_simman")
    tr = shipid.simulate(model, shipid.ZigZag(10.0, 10.0, "starboard"), dt=0.05, name="model_zz").track
    assert tr.meta.scale == pytest.approx(45.714)
    path = write_track(tr, tmp_path / "model_zz.csv")
    side = tmp_path / "model_zz.meta.json"
    assert session.add_upload("model_zz.meta.json", side.read_bytes()) is None
    assert session.notifications[-1][0] == "Sidecar kept"
    name = session.add_upload("model_zz.csv", path.read_bytes())
    got = session.tracks[name]
    assert got.meta.scale == 1.0 and ("Track scaled" in [t for t, _ in session.notifications])
    k = 45.714
    assert got.data["x_m"].iloc[-1] == pytest.approx(tr.data["x_m"].iloc[-1] * k, rel=1e-6)
    assert got.data["t_s"].iloc[-1] == pytest.approx(tr.data["t_s"].iloc[-1] * math.sqrt(k), rel=1e-6)
    # the same CSV alone, its scale given in the control
    session.controls.upload_scale.value = 45.714
    name2 = session.add_upload("model_zz.csv", path.read_bytes(), scale=float(session.controls.upload_scale.value))
    assert session.tracks[name2].data["x_m"].iloc[-1] == pytest.approx(got.data["x_m"].iloc[-1], rel=1e-6)
    # alone at the ship's scale (the default): taken as the ship's scale
    name3 = session.add_upload("model_zz.csv", path.read_bytes())
    assert session.tracks[name3].data["x_m"].iloc[-1] == pytest.approx(tr.data["x_m"].iloc[-1], rel=1e-9)


# ---------------------------------------------------------------------------------- time cursor, highlight, screenshot

def _cursor(session, eq):
    shapes = [s for s in session.figures[f"forces_{eq}"].layout.shapes if s.name == F.CURSOR_NAME]
    assert len(shapes) == 1
    return shapes[0]


def _wait(cond, seconds=5.0):
    import time
    end = time.monotonic() + seconds
    while not cond() and time.monotonic() < end:
        time.sleep(0.02)
    return cond()


def test_time_slider_moves_the_cursor_of_the_force_plots(session):
    """The force plots carry a vertical line at the time slider's time; a drag (a burst of values)
    is throttled to a few sends and ends on the last value; outside the plotted time it is hidden."""
    import time
    t_end = float(session.result.forces["X"]["t_s"].iloc[-1])
    assert all(_cursor(session, eq).x0 == 0.0 for eq in "XYN")
    sends = session.panel.cursor_sends
    for v in range(100, 600, 5):                          # 100 slider values in ~0.5 s
        session.controls.time.value = float(v)
        time.sleep(0.005)
    assert _wait(lambda: _cursor(session, "N").x0 == 595.0)
    for eq in "XYN":
        c = _cursor(session, eq)
        assert c.x0 == c.x1 == 595.0 and c.visible and c.yref == "paper"
    n = session.panel.cursor_sends - sends
    assert 1 <= n <= 20, n                                 # throttled, not one send per value
    # a recompute keeps the cursor where the slider is
    session.controls.coef_boxes["Yrrr"].value = False
    assert session.wait_idle(10) and _cursor(session, "Y").x0 == 595.0
    session.controls.coef_boxes["Yrrr"].value = True
    session.controls.time.value = float(session.controls.time.max)
    assert _wait(lambda: _cursor(session, "X").x0 == float(session.controls.time.max))
    assert (_cursor(session, "X").visible is False) == (float(session.controls.time.max) > t_end + 1e-9)


def test_choosing_a_weak_direction_highlights_its_coefficients(session):
    import re
    p = session.panel
    opts = p.weak_pick.options
    assert opts[0] == "(no highlight)" and len(opts) >= 1 + 9        # 3 per equation at least
    assert "class='sid-hl'" not in session.figures["coefficients"]
    label = next(o for o in opts if o.startswith("Y "))
    p.weak_pick.value = label
    assert session.wait_idle(10)
    d = p.highlighted()
    assert d is not None and d.equation == "Y" and F.direction_label(d) == label
    html = session.figures["coefficients"]
    rows = re.findall(r"<tr class='sid-hl' data-coef='(\w+)'>", html)
    assert sorted(rows) == sorted(n for n, _ in d.weights) and len(rows) >= 2
    assert "Highlighted: " in html and "Highlighted in the **Coefficients** tab" in p.weak_md.content
    # the highlight follows refits of the same direction; choosing none clears it
    session.controls.h.value = 2.0
    assert session.wait_idle(10) and session.result.fit is not None
    assert p.highlighted() is not None and "class='sid-hl'" in session.figures["coefficients"]
    p.weak_pick.value = "(no highlight)"
    assert session.wait_idle(10)
    assert p.highlighted() is None and "class='sid-hl'" not in session.figures["coefficients"] and not p.weak_md.content
    session.controls.h.value = 1.0
    assert session.wait_idle(10)


def test_screenshot_report_png_at_the_chosen_size(session):
    """'Screenshot report (PNG)' draws the whole view on the server at the chosen size and scale,
    without a browser; every region (header, tables, plan, singular values, forces) is drawn."""
    from PIL import Image

    from shipid.dashboard import screenshot as SH
    session.controls.shot_size.value = "1920×1080"
    session.controls.shot_scale.value = "2×"
    session.export("screenshot")
    name, png = session.downloads[-1]
    assert name == "kvlcc2_lar35_dashboard_1920x1080@2x.png" and png[:8] == b"\x89PNG\r\n\x1a\n"
    img = Image.open(io.BytesIO(png)).convert("RGB")
    assert img.size == (3840, 2160)
    a = np.asarray(img, int)
    k, W, H = 2, 1920, 1080
    lw, rw = int(SH.LEFT * W), int(SH.RIGHT * W)

    def region(x0, y0, x1, y1):
        return a[int(y0 * k):int(y1 * k), int(x0 * k):int(x1 * k)]

    def near(r, rgb, tol=40):
        return int((np.abs(r - np.array(rgb)).sum(axis=2) < tol).sum())

    head = region(0, 0, W, SH.HEADER)
    assert near(head, SH._BRAND) > 0.5 * head.shape[0] * head.shape[1]
    assert near(head, (255, 255, 255), 60) > 500                       # the title text
    regions = {"tables": region(0, 50, lw, H - 10), "plan": region(lw, 50, W - rw, H - 10),
               "singular values": region(W - rw, 50, W, 50 + 0.38 * (H - 60)),
               "forces": region(W - rw, 60 + 0.38 * (H - 60), W, H - 10)}
    for what, r in regions.items():
        ink = (r.sum(axis=2) < 600).mean()
        assert ink > 0.01, (what, ink)                                  # not blank
    assert near(regions["plan"], S.PRED_RGB) > 2000 and near(regions["plan"], S.REF_RGB) > 2000
    for eq in "XYN":
        rgb = tuple(int(F.EQ_COLORS[eq][i:i + 2], 16) for i in (1, 3, 5))
        assert near(regions["forces"], rgb, 20) > 5000, eq             # the bars of each equation
        assert near(regions["singular values"], rgb, 20) > 200, eq     # the singular values
    # another size, 1x; a highlighted direction is shaded in the table
    session.panel.weak_pick.value = session.panel.weak_pick.options[1]
    assert session.wait_idle(10)
    session.controls.shot_size.value = "1280×720"
    session.controls.shot_scale.value = "1×"
    session.export("screenshot")
    img = Image.open(io.BytesIO(session.downloads[-1][1])).convert("RGB")
    assert img.size == (1280, 720)
    assert near(np.asarray(img, int)[:, :int(SH.LEFT * 1280)], SH._HL, 8) > 1000
    session.panel.weak_pick.value = "(no highlight)"
    with pytest.raises(ValueError, match="out of range"):
        SH.screenshot_png(session, (5000, 3000), 2.0)


def test_validation_tab_lists_measured_and_predicted_overshoots(session):
    """'Validate on selected tracks' runs engine.validate in the background on the selected zig-zags
    and turning circles; the tab's table has the engine's numbers (first overshoot measured and
    predicted) and the heading plot shows measured vs predicted for the chosen track."""
    from shipid.engine.validate import validate

    p = session.panel
    assert "validation" not in session.figures          # nothing computed before it is asked for
    session.controls.coef_boxes["Xuu"].value = False     # an ordinary change does not validate
    assert session.wait_idle(10) and p.validation is None
    assert p.request_validation()
    assert session.wait_tasks(60)
    val = p.validation
    assert val is not None
    assert [t.track for t in val.tracks] == ["zigzag_10_10_starboard", "zigzag_20_20_starboard",
                                             "turning_35_starboard"]
    r = session.result
    zz = session.tracks["zigzag_10_10_starboard"]
    ref = validate(r.fit, [zz], session.ship).tracks[0]
    m1 = ref.measured["overshoot_deg"][0]
    p1 = ref.run("prediction").figures["overshoot_deg"][0]
    html = session.figures["validation"]
    assert "zigzag_10_10_starboard" in html and "overshoot 1 (deg)" in html
    row = next(line for line in html.split("zigzag_10_10_starboard", 2)[-1].splitlines()
               if "overshoot 1 (deg)" in line)
    assert f"{m1:.2f}" in row and f"{p1:.2f}" in row and "measured" in html and "replay" in html
    assert "tactical diameter (L)" in html and "RMS psi (deg)" in html and "RMS position (m)" in html
    fig = session.figures["validation_heading"]
    assert {t.name for t in fig.data} == {"measured", "prediction", "replay"}
    p.val_pick.value = "turning_35_starboard"
    assert session.figures["validation_heading"].layout.title.text.startswith("turning_35_starboard")
    # a change of the set marks the validation out of date
    session.controls.coef_boxes["Xuu"].value = True
    assert session.wait_idle(10)
    assert "changed since" in session.figures["validation_note"]


def test_coefficient_checkboxes_are_typeset(session):
    box = session.controls.coef_boxes["Xuu"]
    assert box.label == display_name("Xuu", "unicode") == "Xᵤᵤ"
    assert "Xuu" in box.hint


# ---------------------------------------------------------------------------------- issue 10: bootstrap, advice
# The ensemble runs in the background with progress and cancel; when it ends the coefficient table
# has an interval column, the prediction gets its bands (time series, plan envelope, IMO figures)
# and the HTML report carries them; a change of the fit settings drops it.

def test_bootstrap_adds_intervals_and_bands_until_the_fit_settings_change(session):
    from shipid.dashboard import report

    svd = session.result.fit
    session.controls.boot_n.value = 12
    job = session.start_bootstrap()
    assert job is not None and session.wait_bootstrap(120) and job.state == "done", job.text
    assert session.wait_idle(20)
    r = session.result
    rec = r.fit.ensemble
    assert rec is not None and len(rec.members) + rec.failed == 12
    assert dict(r.fit.coefficients) == dict(svd.coefficients)          # the same point fit, with its ensemble
    assert "90 % interval (SI)" in session.figures["coefficients"]
    # the default prediction is a standard manoeuvre: bands on every view
    b = r.bands
    assert b is not None and b.drawn and b.members == len(rec.members)
    assert "Bootstrap bands" in session.figures["imo"] and "90 % band" in session.figures["imo"]
    ts = session.figures["time_series"]
    assert any(getattr(t, "fill", None) == "tonexty" for t in ts.data)
    assert session.plan.band is b
    lo, hi = b.sides()
    assert len(lo) == len(hi) > 10 and np.all(np.isfinite(lo))
    html = report.build_report(session)
    assert "Bootstrap bands" in html and "envelope of the prediction" in html and "interval (SI)" in html
    assert session.controls.boot_md.content.startswith("✔")
    # a change that is not a fit setting keeps it; a fit setting drops it
    session.controls.manoeuvre.value = "Zig-zag 10°/10° starboard"
    assert session.wait_idle(20) and session.result.ensemble is not None and session.result.bands.drawn
    session.controls.h.value = 2.0
    assert session.wait_idle(20)
    assert session.result.fit is not None, session.result.errors
    assert session.ensemble_set is None and session.result.fit.ensemble is None and session.result.bands is None
    assert "Bootstrap ensemble discarded" in [t for t, _ in session.notifications]
    assert session.plan.band is None


def test_bootstrap_can_be_cancelled_and_the_fit_stays(session):
    import time

    session.controls.boot_n.value = 400
    job = session.start_bootstrap()
    end = time.monotonic() + 30
    while not (job.state == "running" and job.fraction > 0) and time.monotonic() < end:
        time.sleep(0.02)
    assert session.cancel_bootstrap()
    assert session.wait_bootstrap(20) and job.state == "cancelled"
    assert session.ensemble_set is None and session.result.fit.ensemble is None
    assert "Bootstrap cancelled" in [t for t, _ in session.notifications]


def test_hand_tuned_set_gets_no_bands_and_says_why(session):
    session.controls.boot_n.value = 10
    session.start_bootstrap()
    assert session.wait_bootstrap(120) and session.wait_idle(20) and session.result.bands is not None
    session.controls.scale_sliders["Nur"].value = 1.2
    assert session.wait_idle(20)
    r = session.result
    assert r.ensemble is not None and r.fit.ensemble is None and r.bands is None
    assert "no bands for the refined or hand-tuned set" in session.figures["imo"]
    assert "interval (SI)" not in session.figures["coefficients"]


def test_advice_tab_ranks_the_candidate_trials_and_goes_into_the_report(session):
    from shipid.dashboard import report

    assert session.panel.request_advice()
    assert session.wait_tasks(120)
    adv = session.panel.advice
    assert adv is not None and len(adv.table) >= 10
    html = session.figures["advice"]
    assert "sid-advice" in html and str(adv.table["trial"].iloc[0]) in html
    assert "Best next trial" in session.panel.content["advice_note"]
    assert "Manoeuvre-design advice" in report.build_report(session)


def test_advice_for_the_predicted_manoeuvre_ranks_by_its_certainty(session):
    session.panel.adv_by.value = "certainty of the predicted manoeuvre"
    assert session.panel.request_advice() and session.wait_tasks(120)
    adv = session.panel.advice
    assert adv.by == "target" and "tactical_diameter_L of turning 35 starboard" in adv.target["label"]
    assert "target sd" in session.figures["advice"]
    rated = adv.table[~adv.table["diverged"]]
    assert list(rated["target_ratio"]) == sorted(rated["target_ratio"])
    # a replayed track has no such figure: the tab says why, nothing crashes
    session.controls.manoeuvre.value = next(k for k in session.controls.man_options if k.startswith("Track"))
    assert session.wait_idle(20)
    assert session.panel.request_advice() and session.wait_tasks(60)
    assert "needs a standard turning circle or zig-zag" in session.panel.content["advice_note"]
