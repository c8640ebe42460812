"""End-to-end: the dashboard in headless Debian Chromium driven by Playwright (DESIGN §9).

Loads the page, toggles a coefficient checkbox, sees the singular-value plot change, downloads the
coefficient JSON and the plan-view PNG, saves a screenshot, and checks that the page made no
request to anything but the local server (no CDN: plotly.js comes from the installed package).
Skips when /usr/bin/chromium or the playwright package is missing.
"""
from __future__ import annotations

import json
import socket
import time
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pytest

from shipid.engine.regression.terms import display_name

pytestmark = pytest.mark.browser

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]

# the singular-value figure's traces as plotly.js holds them: [[equation, number of values], ...]
SV_JS = """() => {
  const gd = [...document.querySelectorAll('.js-plotly-plot')].find(
      g => g.layout && g.layout.title && String(g.layout.title.text).startsWith('Singular values'));
  if (!gd || !gd._fullData) return null;
  return gd._fullData.filter(t => t.mode === 'lines+markers').map(t => [t.legendgroup, t.y.length]);
}"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        pytest.skip("Debian chromium not installed (/usr/bin/chromium)")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=ARGS)
        yield b
        b.close()


@pytest.fixture(scope="module")
def served():
    viser = pytest.importorskip("viser")
    from shipid.dashboard.app import Dashboard, load_inputs
    ship, tracks = load_inputs(None, "kvlcc2")
    port = _free_port()
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    dash = Dashboard(server, tracks, ship)
    yield f"http://127.0.0.1:{port}", dash
    dash.close()
    server.stop()


def _local(url: str, port: int) -> bool:
    if url.startswith(("data:", "blob:", "about:")):
        return True
    u = urlparse(url)
    return u.hostname in ("127.0.0.1", "localhost") and u.port == port


def test_dashboard_in_headless_chromium(browser, served, tmp_path):
    url, dash = served
    port = urlparse(url).port
    ctx = browser.new_context(viewport={"width": 1600, "height": 900}, accept_downloads=True)
    page = ctx.new_page()
    requests = []
    page.on("request", lambda r: requests.append(r.url))
    page.on("websocket", lambda ws: requests.append(ws.url))

    t0 = time.monotonic()
    page.goto(url)
    page.get_by_text("Surge force X").first.wait_for(timeout=30_000)      # coefficient table shown
    usable = time.monotonic() - t0
    assert usable < 20.0, f"page usable after {usable:.1f} s"
    session = dash.wait_for_session(10)
    assert session.wait_idle(20)

    page.get_by_role("tab", name="SVD").click()
    page.wait_for_function(f"({SV_JS})() !== null && ({SV_JS})().length === 3", timeout=15_000)
    before = dict(page.evaluate(SV_JS))
    assert before == {"X": 9, "Y": 13, "N": 13}

    # toggle a coefficient in the browser: the server refits, the plot follows
    page.get_by_role("tab", name="Model").click()
    box = page.get_by_label(display_name("Xuu", "unicode"), exact=True)
    assert box.is_checked()
    box.click()
    page.get_by_role("tab", name="SVD").click()
    page.wait_for_function(f"(() => {{ const d = ({SV_JS})(); return d && d.some(t => t[0] === 'X' && t[1] === 8); }})()",
                           timeout=15_000)
    assert session.wait_idle(10)
    assert "Xuu" not in session.result.fit.names
    assert dict(page.evaluate(SV_JS)) == {"X": 8, "Y": 13, "N": 13}

    # download the coefficient set
    page.get_by_role("tab", name="Export").click()
    with page.expect_download(timeout=15_000) as dl:
        page.get_by_role("button", name="Coefficients (JSON)").click()
    path = tmp_path / dl.value.suggested_filename
    dl.value.save_as(path)
    doc = json.loads(path.read_text())
    assert doc["schema"] == "shipid.coefficients" and "Xuu" not in doc["coefficients"]
    assert len(doc["coefficients"]) == 34 and doc["diagnostics"]["X"]["rank"] == 8

    # plan-view PNG (rendered by the browser through client.get_render)
    with page.expect_download(timeout=30_000) as dl:
        page.get_by_role("button", name="Plan view (PNG)").click()
    png = tmp_path / dl.value.suggested_filename
    dl.value.save_as(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    shot = tmp_path / "dashboard.png"
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 20_000

    foreign = [u for u in requests if not _local(u, port)]
    assert requests and not foreign, f"non-local requests: {foreign}"
    ctx.close()


def test_upload_limit_in_headless_chromium(browser, served, tmp_path):
    """The browser's chunked upload meets the server-side cap: a file over the limit is refused
    as its transfer starts (the button is usable again at once), a small track is read and added."""
    from shipid.dashboard.guard import MB, Limits
    from shipid.engine.io import write_track

    url, dash = served
    dash.limits = Limits(max_upload_bytes=1 * MB)                         # for the sessions opened now
    ctx = browser.new_context(viewport={"width": 1600, "height": 900})
    page = ctx.new_page()
    try:
        page.goto(url)
        page.get_by_text("Surge force X").first.wait_for(timeout=30_000)
        big = tmp_path / "huge.csv"
        big.write_bytes(b"t_s,x_m,y_m,psi_deg,delta_deg,n_rps\n" + b"0,0,0,0,0,1\n" * (3 * MB // 12))
        page.get_by_role("tab", name="Data").click()
        button = page.get_by_role("button", name="Upload track (CSV or SIMMAN .dat)")
        file_input = page.locator("input[type=file]")
        file_input.set_input_files(str(big))
        page.get_by_text("is over the 1 MB limit").first.wait_for(timeout=15_000)
        end = time.monotonic() + 10
        while not button.is_enabled() and time.monotonic() < end:       # disabled while "uploading"
            time.sleep(0.05)
        assert button.is_enabled()
        tr = next(t for t in dash.tracks if t.name == "zigzag_10_10_port")
        small = write_track(tr, tmp_path / "browser_trial.csv")
        (tmp_path / "browser_trial.meta.json").unlink(missing_ok=True)
        file_input.set_input_files(str(small))
        from shipid.dashboard.controls import track_label
        page.get_by_label(track_label("browser_trial"), exact=True).wait_for(timeout=30_000)
        page.get_by_text("Track loaded").first.wait_for(timeout=5_000)
    finally:
        ctx.close()


def test_typing_a_number_through_out_of_range_prefixes(browser, served):
    """Typing 0.5 into 'h (s)' (minimum 0.01) sends 0 on the way: the server keeps the fit at the
    last good h and says nothing while the typist goes on (no error on the '0'); it takes 0.5.
    A 0 left standing is reported once the typing pauses."""
    url, dash = served
    ctx = browser.new_context(viewport={"width": 1600, "height": 900})
    page = ctx.new_page()
    try:
        n0 = len(dash.sessions)
        page.goto(url)
        page.get_by_text("Surge force X").first.wait_for(timeout=30_000)
        end = time.monotonic() + 10
        while len(dash.sessions) <= n0 and time.monotonic() < end:
            time.sleep(0.05)
        session = list(dash.sessions.values())[-1]
        assert session.wait_idle(20)
        page.get_by_role("tab", name="Numerics").click()
        field = page.get_by_label("h (s)", exact=True)
        field.fill("")
        field.press_sequentially("0.5", delay=120)
        end = time.monotonic() + 10
        while session.settings.h != 0.5 and time.monotonic() < end:
            time.sleep(0.05)
        assert session.settings.h == 0.5 and field.input_value() == "0.5"
        assert session.rejections.count.get("h (s)", 0) >= 1               # the 0 on the way
        time.sleep(session.rejections.TYPING_PAUSE + 1.0)
        assert not [b for t, b in session.notifications if t == "Value rejected" and b.startswith("h (s)")]
        # a 0 that stays is an error (after the pause), the fit keeps h = 0.5
        field.fill("")
        field.press_sequentially("0", delay=120)
        page.get_by_text("is outside 0.01").first.wait_for(timeout=5_000)
        assert session.settings.h == 0.5
    finally:
        ctx.close()


def test_small_items_controls_order_and_track_names(browser, served, tmp_path):
    """Preset and x_G sit above the coefficient checkboxes; track names wrap only at '_' / '-'."""
    from shipid.dashboard.controls import track_label

    ctx, page, session = _open(browser, served, 1400, 900)
    try:
        # track names: every line break of a wrapped label is right after '_' or '-'
        breaks = page.evaluate("""(label) => {
          const lab = [...document.querySelectorAll('label')].find(l => l.textContent === label);
          const node = lab.firstChild; const r = document.createRange(); const out = []; let y = null;
          for (let i = 0; i < node.length; i++) {
            r.setStart(node, i); r.setEnd(node, i + 1);
            const rect = r.getBoundingClientRect();
            if (rect.width === 0) continue;
            if (y !== null && rect.top > y + 2) out.push(node.textContent.slice(0, i));
            y = rect.top;
          }
          return out; }""", track_label("zigzag_10_10_starboard"))
        for b in breaks:
            assert b.rstrip("\u200b")[-1] in "_-", breaks
        page.screenshot(path=str(tmp_path / "data_tab.png"))
        page.get_by_role("tab", name="Model").click()
        y_preset = page.get_by_text("Preset", exact=True).first.bounding_box()["y"]
        y_xg = page.get_by_text("x_G terms", exact=True).first.bounding_box()["y"]
        y_folder = page.get_by_text("X — surge force (9)").first.bounding_box()["y"]
        assert y_preset < y_xg < y_folder
        page.screenshot(path=str(tmp_path / "model_tab.png"))
    finally:
        ctx.close()


def test_baseline_envelope_and_force_summary(browser, served, tmp_path):
    """'Pin as baseline' in the browser: a changed fit is compared in the Baseline tab and the
    baseline's prediction is drawn (violet); a fit to zig-zags only colours the turning circle's
    segments outside the envelope (crimson); the Forces tab holds the sorted RMS bar chart."""
    from PIL import Image

    from shipid.dashboard.scene import BASE_RGB, OUTSIDE_RGB

    def count(path, rgb):
        a = np.asarray(Image.open(path).convert("RGB"), int)
        return int((np.abs(a - np.array(rgb)).sum(axis=2) < 40).sum())

    ctx, page, session = _open(browser, served, 1600, 1000)
    try:
        page.screenshot(path=str(tmp_path / "before_baseline.png"))
        assert count(tmp_path / "before_baseline.png", BASE_RGB) < 50
        assert count(tmp_path / "before_baseline.png", OUTSIDE_RGB) < 50
        page.get_by_role("button", name="Pin as baseline").click()
        end = time.monotonic() + 10
        while session.baseline is None and time.monotonic() < end:
            time.sleep(0.05)
        assert session.baseline is not None
        page.get_by_role("tab", name="Model").click()
        for name in ("Yrrr", "Nrrr"):
            page.get_by_label(display_name(name, "unicode"), exact=True).click()
            time.sleep(0.3)
        page.get_by_role("tab", name="Baseline").click()
        page.get_by_text("off now").first.wait_for(timeout=15_000)
        assert session.wait_idle(10)
        time.sleep(1.0)
        page.screenshot(path=str(tmp_path / "baseline.png"))
        assert count(tmp_path / "baseline.png", BASE_RGB) > 200           # the violet baseline track
        # fit to zig-zags only: the turning circle leaves the envelope
        page.get_by_role("tab", name="Data").click()
        from shipid.dashboard.controls import track_label
        for name in ("acceleration", "turning_35_starboard"):
            page.get_by_label(track_label(name), exact=True).click()
            time.sleep(0.3)
        end = time.monotonic() + 20
        while not session.plan.excursions and time.monotonic() < end:
            time.sleep(0.1)
        assert session.plan.excursions
        time.sleep(1.5)
        page.screenshot(path=str(tmp_path / "envelope.png"))
        assert count(tmp_path / "envelope.png", OUTSIDE_RGB) > 300
        # the plan-view PNG names them too (legend drawn on the browser's render)
        page.get_by_role("tab", name="Export").click()
        with page.expect_download(timeout=30_000) as dl:
            page.get_by_role("button", name="Plan view (PNG)").click()
        png = tmp_path / "plan_view_export.png"
        dl.value.save_as(png)
        assert count(png, OUTSIDE_RGB) > 100 and count(png, BASE_RGB) > 100
        page.get_by_role("tab", name="Forces").click()
        summary = """() => {
          const gd = [...document.querySelectorAll('.js-plotly-plot')].find(
              g => g.layout && g.layout.title && String(g.layout.title.text).startsWith('RMS contribution'));
          if (!gd || !gd._fullData) return null;
          return gd._fullData.filter(t => t.type === 'bar').map(t => [t.name, Array.from(t.x)]); }"""
        page.wait_for_function(f"({summary})() !== null", timeout=15_000)
        bars = dict(page.evaluate(summary))
        assert set(bars) == {"X", "Y", "N"}
        for v in bars.values():
            assert v == sorted(v) and len(v) >= 7
        page.screenshot(path=str(tmp_path / "forces_tab.png"))
    finally:
        ctx.close()


# ---------------------------------------------------------------------------------- issue 13

CANVAS_JS = """() => {
  const cs = [...document.querySelectorAll('canvas')].map(c => c.getBoundingClientRect())
      .filter(r => r.width > 0 && r.height > 0);
  if (!cs.length) return null;
  const r = cs.reduce((a, b) => (a.width * a.height >= b.width * b.height ? a : b));
  return [r.left, r.top, r.width, r.height];
}"""


def _open(browser, served, width, height, shots=None):
    """A new page on the dashboard and its session, after the first fit and camera fit."""
    url, dash = served
    ctx = browser.new_context(viewport={"width": width, "height": height}, accept_downloads=True)
    page = ctx.new_page()
    before = set(dash.sessions)
    page.goto(url)
    page.get_by_text("Tracks merged into the fit").first.wait_for(state="attached", timeout=30_000)
    end = time.monotonic() + 15
    while not (set(dash.sessions) - before) and time.monotonic() < end:
        time.sleep(0.05)
    session = dash.sessions[next(iter(set(dash.sessions) - before))]
    assert session.wait_idle(60)                  # the first fit of the module may compile the simulator
    end = time.monotonic() + 15
    while session._fitted_pose is None and time.monotonic() < end:
        time.sleep(0.05)
    time.sleep(2.0)                        # the camera fit's check and the canvas settling
    return ctx, page, session


def _stable_layout(page, seconds=30.0, hold=4.0):
    """Wait until the plan view's canvas keeps its place and size for `hold` s: the session corrects
    the docks to the window width once a second canvas report confirms its estimate (1.6 s later, and
    at least 2 s after the last change; session._check_layout), and a screenshot taken before that
    compares pictures of two layouts."""
    last, since = None, time.monotonic()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        box = page.evaluate(CANVAS_JS)
        now = tuple(round(v) for v in box) if box else None
        if now != last:
            last, since = now, time.monotonic()
        elif now is not None and time.monotonic() - since >= hold:
            return now
        time.sleep(0.25)
    return last


def _canvas_png(page, path):
    x, y, w, h = page.evaluate(CANVAS_JS)
    page.screenshot(path=str(path), clip={"x": x, "y": y, "width": w, "height": h})
    from PIL import Image
    return np.asarray(Image.open(path).convert("L"), float)


def _blocks(a, k=8):
    """Mean grey level of k x k pixel blocks (a one-pixel shift of the rendering is not a change)."""
    h, w = (a.shape[0] // k) * k, (a.shape[1] // k) * k
    return a[:h, :w].reshape(h // k, k, w // k, k).mean(axis=(1, 3))


def _stable_canvas(page, path, seconds=15.0):
    """The canvas once it stops changing (the scene fades in after loading)."""
    last = _canvas_png(page, path)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        time.sleep(0.5)
        now = _canvas_png(page, path)
        if now.shape == last.shape and np.mean(np.abs(now - last)) < 0.5:
            return now
        last = now
    return last


def _settle(session, seconds=8.0):
    """Wait until the browser's camera reports the same pose twice 0.4 s apart."""
    end = time.monotonic() + seconds
    last = None
    while time.monotonic() < end:
        cam = session.client.camera
        now = tuple(round(float(v), 3) for v in (*cam.position, *cam.wxyz))
        if now == last:
            return
        last = now
        time.sleep(0.4)


def test_plan_view_stays_top_down_under_a_drag(browser, served, tmp_path):
    """An ordinary (left-button) drag on the canvas leaves the camera looking straight down,
    north up; the picture is the one before the drag.  With '3D view' on, the same drag tilts it;
    switching it off returns to the plan.  The live north arrow and scale bar are on screen."""
    from shipid.dashboard.scene import view_is_plan

    ctx, page, session = _open(browser, served, 1400, 900)
    try:
        cam = session.client.camera
        assert view_is_plan(cam.wxyz)

        def drag():
            x, y, w, h = page.evaluate(CANVAS_JS)
            cx, cy = x + w / 2, y + h / 2
            page.mouse.move(cx, cy)
            page.mouse.down()
            for k in range(1, 16):
                page.mouse.move(cx + 12 * k, cy + 10 * k)
                time.sleep(0.03)
            page.mouse.up()

        # the docks are corrected to the window on a canvas report that comes after the first
        # layout has settled, and the browser may send none until the canvas is touched: a first
        # drag makes it, so the picture compared below is of the final layout
        # (that drag may coincide with the dock correction, which refits the camera, while the
        # browser echoes its pose from before the fit: it must spring back all the same)
        drag()
        _settle(session)
        _stable_layout(page)
        _settle(session)
        assert view_is_plan(session.client.camera.wxyz), session.client.camera.wxyz
        before = _stable_canvas(page, tmp_path / "plan_before_drag.png")
        snaps = session.snaps
        drag()
        time.sleep(0.5)
        _settle(session)
        assert session.snaps > snaps, "the drag did not rotate the camera at all (test not exercising it)"
        assert view_is_plan(session.client.camera.wxyz), session.client.camera.wxyz
        after = _stable_canvas(page, tmp_path / "plan_after_drag.png")
        assert after.shape == before.shape
        same = np.mean(np.abs(_blocks(after) - _blocks(before)))
        assert same < 2.0, same               # grey levels of 8 px blocks: the same picture

        # the live north arrow and scale bar: dark pixels where the camera puts them
        ov = session.plan.overlay
        assert ov["visible"] and ov["scale_m"] > 0
        cam = session.client.camera
        lx, ly = float(cam.look_at[0]), float(cam.look_at[1])
        vw, vh = ov["view_m"]
        ph, pw = after.shape

        def px(e, n):
            return int(round(pw / 2 + (e - lx) / vw * pw)), int(round(ph / 2 - (n - ly) / vh * ph))
        ax, ay = px(*ov["arrow"])
        assert after[ay - 4:ay + 5, ax - 3:ax + 4].mean() < 110, "no north arrow where it should be"
        x0, yb = px(ov["bar"][0], ov["bar"][1])
        x1, _ = px(ov["bar"][2], ov["bar"][3])
        assert x1 - x0 > 40
        row = after[yb - 3:yb + 4, x0 + 3:x1 - 3].min(axis=0)
        assert np.mean(row < 90) > 0.9, "no scale bar where it should be"

        # 3D view on: the same drag tilts the camera
        page.get_by_text("3D view (allow tilting)").click()
        end = time.monotonic() + 5
        while not session.view["3d"] and time.monotonic() < end:
            time.sleep(0.05)
        assert session.view["3d"]
        drag()
        time.sleep(0.5)
        _settle(session)
        assert not view_is_plan(session.client.camera.wxyz)
        tilted = _stable_canvas(page, tmp_path / "plan_3d_tilted.png")
        moved = np.mean(np.abs(_blocks(tilted) - _blocks(before)))
        assert moved > max(2.0, 2 * same), (moved, same)     # the picture comparison can tell
        page.get_by_text("3D view (allow tilting)").click()
        time.sleep(0.5)
        _settle(session)
        assert not session.view["3d"] and view_is_plan(session.client.camera.wxyz)
    finally:
        ctx.close()


def test_layout_at_1000x700_keeps_half_the_width_for_the_plan(browser, served, tmp_path):
    """At 1000 x 700 the docks shrink / minimise: the 3-D canvas is at least half the window wide,
    and the controls are still usable (a coefficient toggle refits)."""
    ctx, page, session = _open(browser, served, 1000, 700)
    try:
        x, y, w, h = page.evaluate(CANVAS_JS)
        page.screenshot(path=str(tmp_path / "dashboard_1000x700.png"))
        assert w >= 500, f"plan view only {w:.0f} px of 1000 (layout {session.layout}, window {session._window_w})"
        assert h >= 400
        assert session.layout is not None and session.layout[2]          # results panel minimised
        page.get_by_role("tab", name="Model").click()
        box = page.get_by_label(display_name("Xuu", "unicode"), exact=True)
        box.click()
        end = time.monotonic() + 10
        while "Xuu" in session.settings.terms and time.monotonic() < end:
            time.sleep(0.05)
        assert "Xuu" not in session.settings.terms
        # the window made wider: the results panel opens again, the plan keeps half the width
        page.set_viewport_size({"width": 1700, "height": 1000})
        end = time.monotonic() + 15
        while (session.layout is None or session.layout[2]) and time.monotonic() < end:
            time.sleep(0.1)
        assert session.layout is not None and not session.layout[2], session.layout
        time.sleep(1.5)
        x, y, w, h = page.evaluate(CANVAS_JS)
        assert w >= 0.5 * 1700 - 10, (w, session.layout)
        page.screenshot(path=str(tmp_path / "dashboard_1700x1000.png"))
    finally:
        ctx.close()


# ---------------------------------------------------------------------------------- refinement, hand tuning

def _slowed(session, delay):
    """The engine's refinement with each progress report held `delay` s (real work, slower), so a
    browser can watch it and cancel it."""
    from shipid.engine.refine import refine

    def fn(fit, tracks, ship, settings, data, progress):
        def slow(f, text):
            progress(f, text)            # raises when cancelled (before the pause)
            time.sleep(delay)
            progress(f, text)
        return refine(fit, tracks, ship, settings=settings, data=data, progress=slow)
    session.refine_fn = fn


PROGRESS_JS = """() => { const b = document.querySelector('[role=progressbar]');
  return b ? Number(b.getAttribute('aria-valuenow')) : null; }"""


def test_refine_in_the_browser_shows_progress_and_the_before_after_table(browser, served, tmp_path):
    """Click 'Refine (output error)': a progress bar and text while it runs in the background (a
    manoeuvre change meanwhile is served within the latency target), then the refined set is used:
    the coefficient table says so and the Refinement tab holds the before/after RMS per track."""
    ctx, page, session = _open(browser, served, 1600, 1000)
    try:
        _slowed(session, 0.25)
        svd = session.result.fit
        page.get_by_role("button", name="Refine (output error)").click()
        page.get_by_text("Refining").first.wait_for(timeout=15_000)
        page.get_by_role("button", name="Cancel refinement").wait_for(timeout=5_000)
        end = time.monotonic() + 10
        seen = []
        while time.monotonic() < end and session.refine_job.active:
            v = page.evaluate(PROGRESS_JS)
            if v is not None:
                seen.append(v)
            if any(x > 0 for x in seen):
                break
            time.sleep(0.1)
        assert any(x > 0 for x in seen), seen
        page.screenshot(path=str(tmp_path / "refine_progress.png"))
        # the GUI keeps working: another manoeuvre is predicted meanwhile, within the target
        n = len(session.latencies)
        session.controls.manoeuvre.value = "Zig-zag 20°/20° starboard"
        assert session.wait_idle(10)
        assert session.refine_job.active, "the refinement ended too early for this check"
        assert session.result.settings.manoeuvre == "std:zigzag_20_20_starboard"
        assert len(session.latencies) > n and session.latencies[-1] < 0.5, session.latencies[-1]
        assert session.wait_refine(60)
        page.get_by_text("Refinement accepted").first.wait_for(timeout=15_000)
        assert session.wait_idle(10)
        r = session.result
        assert r.refine is not None and r.refine.result.accepted
        assert r.fit is not svd and r.svd_fit is svd and dict(r.fit.provenance)["refine"]
        page.get_by_text("Refined set in use").first.wait_for(timeout=5_000)
        page.get_by_role("tab", name="Refinement").click()
        table = page.locator("table.sid-refine")
        table.wait_for(timeout=10_000)
        text = table.inner_text()
        for name in r.settings.tracks:
            assert name in text
        assert "psi (deg)" in text and "before" in text and "after" in text
        # how the refinement moved the manoeuvres nobody fitted, with the engine's figures
        shifts = page.locator("table.sid-shifts")
        shifts.wait_for(timeout=10_000)
        text = shifts.inner_text()
        td = [sh for sh in r.refine.result.shifts if sh.figure == "tactical_diameter_L"]
        assert td and all(sh.manoeuvre in text for sh in td)
        assert f"{td[0].svd:.3g}" in text and f"{td[0].refined:.3g}" in text
        page.get_by_role("tab", name="Coefficients").click()
        page.get_by_text("Refined set").first.wait_for(timeout=5_000)
        page.screenshot(path=str(tmp_path / "refined.png"))
    finally:
        ctx.close()


def test_cancel_stops_the_refinement_and_keeps_the_svd_set(browser, served, tmp_path):
    ctx, page, session = _open(browser, served, 1600, 1000)
    try:
        _slowed(session, 1.0)                   # ~30 s if it ran to the end
        svd = session.result.fit
        page.get_by_role("button", name="Refine (output error)").click()
        page.get_by_text("Refining").first.wait_for(timeout=15_000)
        job = session.refine_job
        page.get_by_role("button", name="Cancel refinement").click()
        t0 = time.monotonic()
        page.get_by_text("Refinement cancelled").first.wait_for(timeout=10_000)
        job.thread.join(10)
        assert not job.thread.is_alive() and time.monotonic() - t0 < 5.0
        assert job.state == "cancelled" and job.result is None
        assert session.wait_idle(10)
        assert session.refined is None and session.result.fit is svd and session.result.refine is None
        assert page.get_by_role("button", name="Refine (output error)").is_enabled()
        page.screenshot(path=str(tmp_path / "refine_cancelled.png"))
    finally:
        ctx.close()


def test_slider_drag_changes_the_tactical_diameter_and_is_in_the_export(browser, served, tmp_path):
    """Drag the 'Nur ×' slider: the predicted 35° turn's tactical diameter changes live, a reset
    button appears, and the exported coefficient JSON records the hand change."""
    ctx, page, session = _open(browser, served, 1600, 1000)
    try:
        assert session.result.settings.manoeuvre == "std:turning_35_starboard"
        td0 = session.result.metrics_pred["tactical_diameter_L"]
        nur0 = dict(session.result.fit.coefficients)["Nur"]
        page.get_by_role("tab", name="Model").click()
        uid = page.locator("label").filter(has_text="Nur ×").first.get_attribute("for")
        thumb = page.locator(f"[id='{uid}'] [role=slider]")
        thumb.scroll_into_view_if_needed()
        box = thumb.bounding_box()
        track = page.locator(f"[id='{uid}'] .mantine-Slider-track").bounding_box()
        x0, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.mouse.move(x0, y)
        page.mouse.down()
        for k in range(1, 11):
            page.mouse.move(x0 + k * (track["x"] + track["width"] - x0) * 0.05, y)
            time.sleep(0.05)
        page.mouse.up()
        end = time.monotonic() + 10
        while not session.settings.scales and time.monotonic() < end:
            time.sleep(0.05)
        assert session.settings.scales and session.settings.scales[0][0] == "Nur"
        k = session.settings.scales[0][1]
        assert k > 1.05
        assert session.wait_idle(10)
        r = session.result
        assert abs(dict(r.fit.coefficients)["Nur"] / nur0 - k) < 1e-9
        td1 = r.metrics_pred["tactical_diameter_L"]
        assert abs(td1 - td0) > 0.01 * td0, (td0, td1)
        page.get_by_role("button", name="reset Nur").wait_for(timeout=5_000)
        page.screenshot(path=str(tmp_path / "hand_tuned.png"))
        page.get_by_role("tab", name="Export").click()
        with page.expect_download(timeout=15_000) as dl:
            page.get_by_role("button", name="Coefficients (JSON)").click()
        path = tmp_path / dl.value.suggested_filename
        dl.value.save_as(path)
        doc = json.loads(path.read_text())
        tuned = doc["provenance"]["hand_tuned"]
        assert [c["coefficient"] for c in tuned["changes"]] == ["Nur"]
        assert abs(tuned["changes"][0]["factor"] - k) < 1e-6
        assert tuned["history"] and tuned["history"][-1]["coefficient"] == "Nur"
        assert abs(doc["coefficients"]["Nur"] / nur0 - k) < 1e-6          # the tuned value is exported
        # reset: the fitted value and the old tactical diameter again
        page.get_by_role("tab", name="Model").click()
        page.get_by_role("button", name="reset Nur").click()
        end = time.monotonic() + 10
        while session.settings.scales and time.monotonic() < end:
            time.sleep(0.05)
        assert not session.settings.scales and session.wait_idle(10)
        assert abs(session.result.metrics_pred["tactical_diameter_L"] - td0) < 1e-9
    finally:
        ctx.close()


# ---------------------------------------------------------------------------------- time cursor, highlight, screenshot

CURSOR_JS = """() => {
  const out = {};
  for (const gd of document.querySelectorAll('.js-plotly-plot')) {
    const t = gd.layout && gd.layout.title && String(gd.layout.title.text);
    if (!t || !/^(Surge force X|Sway force Y|Yaw moment N)/.test(t)) continue;
    const s = (gd.layout.shapes || []).find(s => s.name === 'time cursor');
    out[t[0] === 'S' && t[1] === 'u' ? 'X' : t[0] === 'S' ? 'Y' : 'N'] = s ? [s.x0, s.visible !== false] : null;
  }
  return out;
}"""


def _drag_slider(page, label, fraction, steps=10):
    uid = page.locator("label").filter(has_text=label).first.get_attribute("for")
    thumb = page.locator(f"[id='{uid}'] [role=slider]")
    thumb.scroll_into_view_if_needed()
    box = thumb.bounding_box()
    track = page.locator(f"[id='{uid}'] .mantine-Slider-track").bounding_box()
    x0, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x0, y)
    page.mouse.down()
    for k in range(1, steps + 1):
        page.mouse.move(x0 + k / steps * (track["x"] + fraction * track["width"] - x0), y)
        time.sleep(0.05)
    page.mouse.up()


def test_time_slider_drag_moves_the_cursor_in_the_force_plots(browser, served, tmp_path):
    """Dragging 'Time (s)' moves a vertical line in the three force plots (as plotly.js holds
    them in the page) to the slider's time."""
    ctx, page, session = _open(browser, served, 1600, 1000)
    try:
        page.get_by_role("tab", name="Forces").click()
        page.wait_for_function(f"Object.keys(({CURSOR_JS})()).length === 3", timeout=15_000)
        assert all(v is not None and v[0] == 0 for v in page.evaluate(CURSOR_JS).values())
        _drag_slider(page, "Time (s)", 0.4)
        end = time.monotonic() + 10
        while session.view["time"] < 100 and time.monotonic() < end:
            time.sleep(0.05)
        t = session.view["time"]
        assert 300 < t < 900, t
        page.wait_for_function(f"Object.values(({CURSOR_JS})()).every(v => v && Math.abs(v[0] - {t}) < 1e-6)",
                               timeout=10_000)
        assert all(v[1] for v in page.evaluate(CURSOR_JS).values())       # visible
        page.screenshot(path=str(tmp_path / "forces_time_cursor.png"))
    finally:
        ctx.close()


def test_choosing_a_weak_direction_highlights_it_in_the_coefficient_table(browser, served, tmp_path):
    """In the SVD tab choose one of the weakest directions under 'Highlight': the coefficient
    table (Coefficients tab) shades exactly its coefficients."""
    ctx, page, session = _open(browser, served, 1600, 1000)
    try:
        page.get_by_role("tab", name="SVD").click()
        label = next(o for o in session.panel.weak_pick.options if o.startswith("N "))
        page.get_by_label("Highlight", exact=True).click()
        page.get_by_role("option", name=label, exact=True).click()
        end = time.monotonic() + 10
        while session.panel.highlighted() is None and time.monotonic() < end:
            time.sleep(0.05)
        d = session.panel.highlighted()
        assert d is not None and d.equation == "N"
        names = sorted(n for n, _ in d.weights)
        page.get_by_text("Highlighted in the Coefficients tab").first.wait_for(timeout=10_000)
        page.get_by_role("tab", name="Coefficients").click()
        rows = page.locator("tr.sid-hl")
        rows.first.wait_for(timeout=10_000)
        got = sorted(rows.nth(i).get_attribute("data-coef") for i in range(rows.count()))
        assert got == names and len(got) >= 2
        bg = rows.first.locator("td").first.evaluate("e => getComputedStyle(e).backgroundColor")
        assert bg == "rgb(255, 243, 191)"
        page.screenshot(path=str(tmp_path / "weak_direction_highlight.png"))
    finally:
        ctx.close()


def test_screenshot_report_download_is_independent_of_the_window(browser, served, tmp_path):
    """In a 1000 x 700 window, 'Screenshot report (PNG)' downloads the whole view at 1920 x 1080, 2x."""
    from PIL import Image
    ctx, page, session = _open(browser, served, 1000, 700)
    try:
        page.get_by_role("tab", name="Export").click()
        with page.expect_download(timeout=30_000) as dl:
            page.get_by_role("button", name="Screenshot report (PNG)").click()
        path = tmp_path / dl.value.suggested_filename
        dl.value.save_as(path)
        assert path.name.endswith("_dashboard_1920x1080@2x.png")
        img = Image.open(path).convert("L")
        assert img.size == (3840, 2160)
        a = np.asarray(img)
        for x0, x1 in ((0, 0.28), (0.28, 0.71), (0.71, 1.0)):           # tables, plan, charts: drawn
            part = a[200:, int(x0 * 3840):int(x1 * 3840)]
            assert (part < 200).mean() > 0.01
    finally:
        ctx.close()


def test_validation_button_shows_the_side_by_side_table(browser, served, tmp_path):
    """Validation tab: pressing 'Validate on selected tracks' shows the measured vs predicted vs
    replayed table of each selected zig-zag / turning circle and the heading plot."""
    ctx, page, session = _open(browser, served, 1600, 1000)
    try:
        page.get_by_role("tab", name="Validation").click()
        page.get_by_role("button", name="Validate on selected tracks").click()
        page.get_by_text("overshoot 1 (deg)").first.wait_for(timeout=30_000)
        assert session.wait_tasks(30)
        val = session.panel.validation
        assert val is not None and {t.track for t in val.tracks} == {
            "zigzag_10_10_starboard", "zigzag_20_20_starboard", "turning_35_starboard"}
        page.get_by_text("tactical diameter (L)").first.wait_for(timeout=5_000)
        page.wait_for_function("""() => [...document.querySelectorAll('.js-plotly-plot')].some(
            g => g.layout && g.layout.title && String(g.layout.title.text).includes('heading, measured vs predicted'))""",
                               timeout=15_000)
        page.screenshot(path=str(tmp_path / "validation.png"))
    finally:
        ctx.close()


# ---------------------------------------------------------------------------------- issue 10: bootstrap

def test_bootstrap_and_advice_in_the_browser(browser, served, tmp_path):
    """Open 'Uncertainty (bootstrap)', click 'Run bootstrap': the ensemble runs in the background,
    then the coefficient table has its interval column, the IMO table the bands and the plan view
    the prediction's envelope (a translucent orange strip that was not there before).  Then the
    Advice tab ranks the candidate trials."""
    from PIL import Image

    from shipid.dashboard.scene import PRED_FILL

    band_rgb = tuple(int(round(255 * 0.65 + c * 0.35)) for c in PRED_FILL)   # opacity 0.35 on white

    def count(path):
        a = np.asarray(Image.open(path).convert("RGB"), int)
        return int((np.abs(a - np.array(band_rgb)).sum(axis=2) < 24).sum())

    ctx, page, session = _open(browser, served, 1600, 1000)
    try:
        page.screenshot(path=str(tmp_path / "before_bootstrap.png"))
        before = count(tmp_path / "before_bootstrap.png")
        page.get_by_text("Uncertainty (bootstrap)").first.click()
        session.controls.boot_n.value = 16
        page.get_by_role("button", name="Run bootstrap").click()
        t_click = time.monotonic()
        end = t_click + 60          # the launch itself may wait up to 30 s for a fit still computing
        clicked_again = False
        while session.boot_job is None and time.monotonic() < end:
            time.sleep(0.05)
            if not clicked_again and time.monotonic() - t_click > 15:
                # once in CI the click on the just-expanded folder never reached the server (no
                # job, no notice): a user would click again, and so does the test
                page.get_by_role("button", name="Run bootstrap").click()
                clicked_again = True
        assert session.boot_job is not None, session.notifications
        print(f"bootstrap job started {time.monotonic() - t_click:.2f} s after the click")
        assert session.wait_bootstrap(120) and session.boot_job.state == "done", session.boot_job.text
        page.get_by_text("Ensemble of").first.wait_for(timeout=20_000)
        assert session.wait_idle(20)
        assert session.result.bands is not None and session.result.bands.drawn
        page.get_by_role("tab", name="Coefficients").click()
        page.get_by_text("90 % interval (SI)").first.wait_for(timeout=10_000)
        page.get_by_role("tab", name="Manoeuvre").click()
        page.get_by_text("Bootstrap bands").first.wait_for(timeout=10_000)
        assert "90 % band" in page.locator("table.sid-t").last.inner_text()
        time.sleep(1.5)
        page.screenshot(path=str(tmp_path / "bootstrap.png"))
        after = count(tmp_path / "bootstrap.png")
        assert after > before + 300, (before, after)
        # the Advice tab: rank the candidate trials for the current fit
        page.get_by_role("tab", name="Advice").click()
        page.get_by_role("button", name="Advise next trial").click()
        page.get_by_text("Best next trial").first.wait_for(timeout=60_000)
        best = str(session.panel.advice.table["trial"].iloc[0])
        assert best in page.locator("table.sid-advice").inner_text()
        page.screenshot(path=str(tmp_path / "advice.png"))
    finally:
        ctx.close()
