"""In-process dashboard tests: a real viser server, sessions built on its GUI/scene APIs (which
behave like a client's), driven by assigning handle values (fires on_update synchronously, DESIGN
§9).  Each test checks that the engine result *and* the content sent to the browser changed."""
from __future__ import annotations

import inspect
import io
import json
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
