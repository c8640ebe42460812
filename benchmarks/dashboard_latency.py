"""Dashboard latency: GUI change -> updated figures sent, and page-usable time in headless Chromium.

    python benchmarks/dashboard_latency.py [--changes 50] [--no-browser]

Starts the dashboard in-process on a free port, opens it in headless Debian Chromium (Playwright,
/usr/bin/chromium; DESIGN §9) and measures

* page usable: from navigation to the coefficient table of the first fit being on screen;
* server-side latency of 50 GUI changes on the browser's own session (toggle coefficients, change
  h, change the rank and the threshold, choose tracks, choose the manoeuvre), each leading to a
  *new* state (no cache hits): from the change (the handle's on_update, as a websocket event
  fires it) to the updated figures being flushed to the browser's websocket.  Two numbers:
  ``fit`` = coefficient table + singular values sent (phase 1), ``all`` = every figure, the
  prediction, IMO figures, forces and the plan view sent.  Both include the 50 ms debounce.
* browser round trip: a checkbox clicked in the page (DOM click, timed with performance.now())
  until plotly.js holds the new singular values (client event + websocket + server + re-render).

Targets (issue): median <= 150 ms, p95 <= 300 ms; page usable <= 6 s.
"""
from __future__ import annotations

import argparse
import os
import socket
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]
# click a checkbox by its label in the page and time until plotly holds new singular values
CLICK_JS = """async ([label, svSource]) => {
  const sv = eval(svSource);
  const lab = [...document.querySelectorAll('label')].find(l => l.textContent === label);
  const input = document.getElementById(lab.htmlFor);
  const before = sv();
  const t0 = performance.now();
  input.click();
  return await new Promise((resolve, reject) => {
    const tick = () => {
      const v = sv();
      if (v !== null && v !== before) resolve(performance.now() - t0);
      else if (performance.now() - t0 > 15000) reject(new Error('no update'));
      else setTimeout(tick, 2);
    };
    tick();
  });
}"""
SV_JS = """() => {
  const gd = [...document.querySelectorAll('.js-plotly-plot')].find(
      g => g.layout && g.layout.title && String(g.layout.title.text).startsWith('Singular values'));
  if (!gd || !gd._fullData) return null;
  return gd._fullData.filter(t => t.mode === 'lines+markers').map(t => t.legendgroup + t.y.length).join(',');
}"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def changes(session, n: int):
    """n GUI changes, each to a state not seen before: (label, callable)."""
    c = session.controls
    out = []
    coefs = [k for k in c.coef_boxes if k not in ("Xudot", "Yvdot", "Nrdot")]
    for name in coefs[:15]:
        out.append(("toggle " + name, lambda name=name: setattr(c.coef_boxes[name], "value", False)))
    for h in (1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9, 2.0):
        out.append((f"h = {h}", lambda h=h: setattr(c.h, "value", h)))
    out.append(("truncation rank", lambda: setattr(c.truncation, "value", "rank")))
    for k in range(9, 0, -1):
        out.append((f"rank Y = {k}", lambda k=k: setattr(c.rank["Y"], "value", k)))
    out.append(("truncation threshold", lambda: setattr(c.truncation, "value", "relative threshold")))
    for v in (-3.0, -4.0, -5.0, -6.0):
        out.append((f"log thr N = {v}", lambda v=v: setattr(c.thr["N"], "value", v)))
    for name, on in (("zigzag_10_10_port", True), ("zigzag_20_20_port", True), ("acceleration", False),
                     ("turning_35_port", True), ("zigzag_10_10_port", False)):
        out.append((f"track {name} {'on' if on else 'off'}", lambda name=name, on=on: setattr(c.track_boxes[name], "value", on)))
    for label in ("Zig-zag 10°/10° starboard", "Zig-zag 20°/20° starboard", "Turning circle 35° port",
                  "Track: zigzag_20_20_port", "Turning circle 35° starboard"):
        out.append((f"predict {label}", lambda label=label: setattr(c.manoeuvre, "value", label)))
    return out[:n]


def stats(xs) -> str:
    a = np.asarray(xs) * 1000
    return f"median {np.median(a):6.1f} ms   p95 {np.percentile(a, 95):6.1f} ms   max {a.max():6.1f} ms"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--changes", type=int, default=50)
    ap.add_argument("--no-browser", action="store_true", help="in-process session only (no Chromium)")
    args = ap.parse_args()

    import viser

    from shipid.dashboard.app import Dashboard, load_inputs
    ship, tracks = load_inputs(None, "kvlcc2")
    port = free_port()
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    dash = Dashboard(server, tracks, ship)
    # warm the compiled simulator and the shared MMG references (a once-per-process cost)
    from shipid.dashboard.pipeline import Pipeline, default_settings
    Pipeline(ship, dash.references).run(default_settings(tracks, ship), {t.name: t for t in tracks})

    pw = browser = page = None
    usable = None
    try:
        if not args.no_browser:
            from playwright.sync_api import sync_playwright
            pw = sync_playwright().start()
            browser = pw.chromium.launch(executable_path="/usr/bin/chromium", headless=True, args=ARGS)
            page = browser.new_page(viewport={"width": 1600, "height": 900})
            t0 = time.monotonic()
            page.goto(f"http://127.0.0.1:{port}")
            page.get_by_text("Surge force X").first.wait_for(timeout=60_000)
            usable = time.monotonic() - t0
            session = dash.wait_for_session(30)
        else:
            session = dash.new_session(server.gui, server.scene)
        session.wait_idle(30)
        time.sleep(1.0)

        n0, f0, g0 = len(session.latencies), len(session.latencies_fit), len(session.stage_log)
        labels = []
        for label, act in changes(session, args.changes):
            act()
            assert session.wait_idle(30), label
            labels.append(label)
        stages = session.stage_log[g0:]
        lat_all = session.latencies[n0:]
        lat_fit = session.latencies_fit[f0:]
        errors = [e for e in (session.result.errors if session.result else ())]

        # hand tuning: slider values of a few coefficients (no refit, a new prediction each)
        c = session.controls
        from dataclasses import fields

        from shipid.dashboard.pipeline import Settings
        d0 = default_settings(tracks, ship)                      # back to the default fit (the changes end broken)
        session.set(**{f.name: getattr(d0, f.name) for f in fields(Settings)})
        session.wait_idle(30)
        c.manoeuvre.value = "Turning circle 35° port"
        session.wait_idle(30)
        n1 = len(session.latencies)
        for name in ("Nur", "Yur", "Nuv"):
            if name in c.scale_sliders:
                for k in (1.1, 1.2, 1.3, 0.9, 1.0):
                    c.scale_sliders[name].value = k
                    assert session.wait_idle(30)
        lat_tune = session.latencies[n1:]

        # while a refinement runs in the background: changes that do not refine (manoeuvre, tuning)
        from shipid.engine.refine import refine

        def slowed(fit, trs, shp, settings, data, progress):      # the real refinement, long enough
            def p(f, t):
                progress(f, t)
                time.sleep(0.4)
            return refine(fit, trs, shp, settings=replace(settings, max_iter=400), data=data, progress=p)
        session.refine_fn = slowed
        job = session.start_refine()
        lat_bg, n2 = [], len(session.latencies)
        mans = ["Zig-zag 10°/10° port", "Zig-zag 20°/20° port", "Turning circle 35° starboard",
                "Zig-zag 10°/10° starboard", "Turning circle 35° port"]
        for i, lab in enumerate(mans * 2):
            if not job.active:
                break
            if i % 2:
                c.scale_sliders["Nur"].value = 1.0 + 0.05 * (i + 1)
            else:
                c.manoeuvre.value = lab
            assert session.wait_idle(30)
        bg_active = job is not None and job.active
        lat_bg = session.latencies[n2:]
        session.cancel_refine()
        session.wait_refine(30)

        rt = []
        if page is not None:
            page.get_by_role("tab", name="SVD").click()
            page.get_by_role("tab", name="Model").click()
            time.sleep(0.5)
            for name in ("Xuu", "Xvv", "Xrr", "Xuu", "Xvv", "Xrr", "Yuv", "Yuv", "Nuv", "Nuv"):
                rt.append(page.evaluate(CLICK_JS, [name, SV_JS]) / 1000.0)
                session.wait_idle(10)
                time.sleep(0.3)
    finally:
        if browser is not None:
            browser.close()
        if pw is not None:
            pw.stop()
        server.stop()

    print(f"\nshipid dashboard latency — {len(lat_all)} GUI changes on the sample tracks (KVLCC2), "
          f"debounce {dash.debounce * 1000:.0f} ms included")
    print(f"  coefficients + singular values sent : {stats(lat_fit)}")
    print(f"  all figures + plan view sent        : {stats(lat_all)}")
    if lat_tune:
        print(f"  hand tuning (slider -> prediction)  : {stats(lat_tune)}  (n = {len(lat_tune)})")
    if lat_bg:
        print(f"  while a refinement runs (manoeuvre / slider): {stats(lat_bg)}  (n = {len(lat_bg)}"
              f"{'' if bg_active else ', the refinement ended early'})")
    print(f"  machine: {os.cpu_count()} CPUs, load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if rt:
        print(f"  browser round trip (click -> plot)  : {stats(rt)}  (n = {len(rt)})")
    if usable is not None:
        print(f"  page usable in headless Chromium    : {usable:.2f} s (navigation -> first fit's table on screen)")
    every = [x for x in (lat_all, lat_tune, lat_bg) if len(x)]
    ok = all(np.median(x) <= 0.150 and np.percentile(x, 95) <= 0.300 for x in every) and (usable is None or usable <= 6.0)
    print(f"  targets (median <= 150 ms, p95 <= 300 ms, usable <= 6 s): {'met' if ok else 'NOT met'}")
    names = [k for k, _ in stages[0]] if stages else []
    if names:
        med = {k: statistics.median(dict(st).get(k, 0.0) for st in stages) * 1000 for k in names}
        print("  median per stage: " + ", ".join(f"{k} {v:.1f}" for k, v in med.items()) + " ms")
    slow = sorted(zip(lat_all, labels), reverse=True)[:3]
    print("  slowest changes: " + "; ".join(f"{lbl} {v * 1000:.0f} ms" for v, lbl in slow))
    for v, lbl in slow:
        st = stages[lat_all.index(v)] if v in lat_all and len(stages) == len(lat_all) else ()
        print(f"    {lbl}: " + ", ".join(f"{k} {x * 1000:.0f}" for k, x in st))
    if errors:
        print(f"  last state errors: {errors}")


if __name__ == "__main__":
    main()
