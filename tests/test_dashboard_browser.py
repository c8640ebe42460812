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

import pytest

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
    box = page.get_by_label("Xuu", exact=True)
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
        page.get_by_label("browser_trial", exact=True).wait_for(timeout=30_000)
        page.get_by_text("Track loaded").first.wait_for(timeout=5_000)
    finally:
        ctx.close()


def test_typing_a_number_through_out_of_range_prefixes(browser, served):
    """Typing 0.05 into 'h (s)' (minimum 0.01) sends 0 on the way: the server refuses it (a
    notification) without resetting the field under the typist's fingers, and takes 0.05."""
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
        field.press_sequentially("0.05", delay=120)
        end = time.monotonic() + 10
        while session.settings.h != 0.05 and time.monotonic() < end:
            time.sleep(0.05)
        assert session.settings.h == 0.05 and field.input_value() == "0.05"
        assert session.rejections.count.get("h (s)", 0) >= 1               # the 0 on the way
        page.get_by_text("is outside 0.01").first.wait_for(timeout=5_000)
    finally:
        ctx.close()
