"""Dashboard soak: N browsers for M minutes against one server; failures, latency, server memory.

    python benchmarks/dashboard_soak.py [--clients 10] [--minutes 5] [--sample 3] [--seed 1]

Starts the dashboard as its own process (this script with ``--serve``: `shipid.dashboard.app`
on the sample tracks, KVLCC2, recording each session's server-side latencies) and drives it
with headless Debian Chromium through Playwright (one browser, one context = one dashboard
session per client; DESIGN §9).  Each client, with a few seconds of
"thinking" between actions, toggles coefficients (Model tab), ticks / unticks the tracks merged
into the fit (Data tab) and exports (coefficients JSON / CSV, HTML report, plan-view PNG); every
90-180 s it closes its page and opens a new one (sessions come and go as people do).

Phases: one client alone (its RSS is the "one-client level"), then all N clients for --minutes,
then everyone leaves and the server is watched for 15 s more.

Prints: failures (an interaction that timed out or raised, a page error, a traceback or internal
error in the server's log), latency percentiles per interaction (measured in the page: click ->
plotly holds the new singular values; exports: click -> file downloaded; and in the server: GUI
change -> all figures sent, as benchmarks/dashboard_latency.py measures it), page-usable times, and
the server's RSS (and CPU) over time, with the one-client level, the peak and the level 15 s after
all clients left.
"""
from __future__ import annotations

import argparse
import asyncio
import os
import random
import signal
import socket
import statistics
import subprocess
import sys
import threading
import time
import urllib.request
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]
SV_SIG = """() => {
  const gd = [...document.querySelectorAll('.js-plotly-plot')].find(
      g => g.layout && g.layout.title && String(g.layout.title.text).startsWith('Singular values'));
  if (!gd || !gd._fullData) return null;
  return JSON.stringify(gd._fullData.filter(t => t.mode === 'lines+markers')
      .map(t => [t.legendgroup, Array.from(t.y || []).map(v => +Number(v).toPrecision(6))]));
}"""
# click a checkbox by its label and time, in the page, until plotly holds new singular values
CLICK_JS = """async ([label, sigSource, timeoutMs]) => {
  const sig = eval(sigSource);
  const lab = [...document.querySelectorAll('label')].find(l => l.textContent === label);
  if (!lab) throw new Error('no checkbox labelled ' + label);
  const input = document.getElementById(lab.htmlFor);
  const before = sig();
  const t0 = performance.now();
  input.click();
  return await new Promise((resolve, reject) => {
    const tick = () => {
      const v = sig();
      if (v !== null && v !== before) resolve(performance.now() - t0);
      else if (performance.now() - t0 > timeoutMs) reject(new Error('no plot update within ' + timeoutMs + ' ms'));
      else setTimeout(tick, 5);
    };
    tick();
  });
}"""
TRACKS = ("acceleration", "zigzag_10_10_starboard", "zigzag_10_10_port", "zigzag_20_20_starboard",
          "zigzag_20_20_port", "turning_35_starboard", "turning_35_port")
DEFAULT_TRACKS = {"acceleration", "zigzag_10_10_starboard", "zigzag_20_20_starboard", "turning_35_starboard"}
COEFS = ("Xuu", "Xvv", "Xrr", "Xvr", "Xuvv", "Yuv", "Yur", "Yvvv", "Yrrr", "Y|v|v", "Nuv", "Nur", "Nvvv",
         "Nrrr", "N|r|r")
EXPORTS = (("Coefficients (JSON)", 3), ("Coefficients (CSV)", 1), ("HTML report", 2), ("Plan view (PNG)", 1))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Monitor:
    """Samples the server process's RSS and CPU every `every` seconds."""

    def __init__(self, pid: int, every: float):
        self.pid, self.every = pid, every
        self.samples: list = []          # (t, rss MB, cpu %, clients, phase)
        self.phase, self.clients = "start", 0
        self.t_left = 0.0                # when the last client left (s since t0)
        self._stop = threading.Event()
        self.t0 = time.monotonic()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def rss(self) -> float:
        for line in Path(f"/proc/{self.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
        return float("nan")

    def _cpu(self) -> float:
        f = Path(f"/proc/{self.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")

    def _run(self):
        last_t, last_c = time.monotonic(), self._cpu()
        while not self._stop.wait(self.every):
            try:
                t, c = time.monotonic(), self._cpu()
                cpu = 100 * (c - last_c) / max(t - last_t, 1e-9)
                last_t, last_c = t, c
                self.samples.append((t - self.t0, self.rss(), cpu, self.clients, self.phase))
            except (OSError, IndexError, ValueError):
                return

    def start(self):
        self._thread.start()

    def stop(self):
        self._stop.set()
        self._thread.join(5)

    def level(self, phase: str, last: int = 3) -> float:
        xs = [s[1] for s in self.samples if s[4] == phase][-last:]
        return statistics.mean(xs) if xs else float("nan")


class Stats:
    def __init__(self):
        self.lat = defaultdict(list)
        self.failures: list = []
        self.actions = 0

    def fail(self, who: str, what: str):
        self.failures.append((time.monotonic(), who, what.splitlines()[0][:200]))


async def client_loop(i: int, browser, url: str, end: float, stats: Stats, mon: Monitor, rng: random.Random,
                      think=(2.0, 5.0), lifetime=(90.0, 180.0)):
    who = f"client {i}"
    while time.monotonic() < end - 10:
        ctx = await browser.new_context(viewport={"width": 1280, "height": 800}, accept_downloads=True)
        page = await ctx.new_page()
        page.on("pageerror", lambda e, who=who: stats.fail(who, f"page error: {e}"))
        mon.clients += 1
        try:
            t0 = time.monotonic()
            await page.goto(url)
            await page.get_by_text("Surge force X").first.wait_for(timeout=180_000)
            await page.get_by_role("tab", name="SVD").click()
            await page.wait_for_function(f"({SV_SIG})() !== null", timeout=120_000)
            stats.lat["page usable"].append(time.monotonic() - t0)
            ticked, off = set(DEFAULT_TRACKS), set()
            leave = min(end, time.monotonic() + rng.uniform(*lifetime))
            tab = None
            while time.monotonic() < leave:
                kind = rng.choices(("coefficient", "track", "export"), weights=(5, 3, 2))[0]
                try:
                    if kind == "coefficient":
                        name = rng.choice(COEFS)
                        if tab != "Model":
                            await page.get_by_role("tab", name="Model").click()
                            tab = "Model"
                        ms = await page.evaluate(CLICK_JS, [name, SV_SIG, 60_000])
                        off ^= {name}
                        stats.lat["toggle coefficient"].append(ms / 1000)
                    elif kind == "track":
                        cands = [t for t in TRACKS if t not in ticked or len(ticked) > 1]
                        name = rng.choice(cands)
                        if tab != "Data":
                            await page.get_by_role("tab", name="Data").click()
                            tab = "Data"
                        ms = await page.evaluate(CLICK_JS, [name, SV_SIG, 60_000])
                        ticked ^= {name}
                        stats.lat["change tracks"].append(ms / 1000)
                    else:
                        label = rng.choices([e for e, _ in EXPORTS], weights=[w for _, w in EXPORTS])[0]
                        if tab != "Export":
                            await page.get_by_role("tab", name="Export").click()
                            tab = "Export"
                        t1 = time.monotonic()
                        async with page.expect_download(timeout=90_000) as dl:
                            await page.get_by_role("button", name=label).click()
                        d = await dl.value
                        if await d.failure():
                            raise RuntimeError(f"download failed: {await d.failure()}")
                        await d.path()
                        stats.lat[f"export {label}"].append(time.monotonic() - t1)
                    stats.actions += 1
                except Exception as e:                             # noqa: BLE001 - counted
                    stats.fail(who, f"{kind}: {type(e).__name__}: {e}")
                    tab = None
                await asyncio.sleep(rng.uniform(*think))
        except Exception as e:                                     # noqa: BLE001 - counted
            stats.fail(who, f"page: {type(e).__name__}: {e}")
        finally:
            mon.clients -= 1
            await ctx.close()


def pct(xs, q):
    return sorted(xs)[min(len(xs) - 1, int(round(q / 100 * (len(xs) - 1))))]


async def run(args, url: str, mon: Monitor, stats: Stats):
    from playwright.async_api import async_playwright
    async with async_playwright() as pw:
        browser = await pw.chromium.launch(executable_path="/usr/bin/chromium", headless=True, args=ARGS)
        rng = random.Random(args.seed)
        # phase 1: one client alone
        mon.phase = "one client"
        await client_loop(0, browser, url, time.monotonic() + args.warm, stats, mon, random.Random(rng.random()),
                          lifetime=(1e9, 1e9))
        mon.phase = "one client left"
        await asyncio.sleep(15)
        # phase 2: N clients, started a second apart
        mon.phase = f"{args.clients} clients"
        end = time.monotonic() + 60 * args.minutes
        tasks = []
        for i in range(args.clients):
            tasks.append(asyncio.create_task(client_loop(i + 1, browser, url, end, stats, mon,
                                                         random.Random(rng.random()))))
            await asyncio.sleep(1.0)
        await asyncio.gather(*tasks)
        mon.phase, mon.t_left = "all left", time.monotonic() - mon.t0
        await asyncio.sleep(15.5)
        await browser.close()


def _interrupt(*_):
    raise KeyboardInterrupt


def serve(port: int, stats_path: str) -> None:
    """The server process (``--serve``): the dashboard as `shipid dashboard` runs it, plus a record
    of every session's server-side latencies (GUI change -> all its figures sent), written to
    `stats_path` as JSON when it is stopped (SIGTERM)."""
    import json

    import viser

    from shipid.dashboard import app

    lat: list = []
    lock = threading.Lock()

    class Recorded(app.Dashboard):
        def _on_disconnect(self, client):
            s = self.sessions.get(client.client_id)
            if s is not None:
                with lock:
                    lat.extend(s.latencies[1:])              # [0] is the session's first fit
            super()._on_disconnect(client)

    ship, tracks = app.load_inputs(None, None)
    server = viser.ViserServer(host="127.0.0.1", port=app.check_port("127.0.0.1", port), verbose=False)
    dash = Recorded(server, tracks, ship)
    print(f"serving {len(tracks)} tracks on {port}", flush=True)
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        with lock:
            for s in list(dash.sessions.values()):
                lat.extend(s.latencies[1:])
            Path(stats_path).write_text(json.dumps({"latencies": lat}))
        server.stop()
        dash.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=10)
    ap.add_argument("--minutes", type=float, default=5.0)
    ap.add_argument("--warm", type=float, default=45.0, help="seconds of the one-client phase")
    ap.add_argument("--sample", type=float, default=3.0, help="seconds between RSS samples")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--serve", type=int, metavar="PORT", help=argparse.SUPPRESS)   # the server process
    ap.add_argument("--stats", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.serve:
        return serve(args.serve, args.stats)

    port = free_port()
    log = Path(os.environ.get("TMPDIR", "/tmp")) / f"shipid_soak_server_{port}.log"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.setdefault("SHIPID_DASHBOARD_MAX_SESSIONS", str(max(16, args.clients + 2)))
    stats_path = log.with_suffix(".json")
    with open(log, "w") as logf:
        server = subprocess.Popen([sys.executable, __file__, "--serve", str(port), "--stats", str(stats_path)],
                                  cwd=ROOT, env=env, stdout=logf, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    end = time.monotonic() + 120
    while time.monotonic() < end:
        try:
            with urllib.request.urlopen(url, timeout=2):
                break
        except OSError:
            if server.poll() is not None:
                sys.exit(f"server exited: see {log}")
            time.sleep(0.3)
    mon = Monitor(server.pid, args.sample)
    start_rss = mon.rss()
    mon.start()
    stats = Stats()
    t0 = time.monotonic()
    try:
        asyncio.run(run(args, url, mon, stats))
    finally:
        mon.stop()
        server.send_signal(signal.SIGTERM)
        try:
            server.wait(30)
        except subprocess.TimeoutExpired:
            server.kill()
    wall = time.monotonic() - t0

    text = log.read_text(errors="replace")
    for line in text.splitlines():
        if "Traceback" in line or "internal error" in line.lower():
            stats.fail("server", line)

    print(f"\nshipid dashboard soak — {args.clients} clients × {args.minutes:g} min (Chromium, Playwright), "
          f"seed {args.seed}, {wall / 60:.1f} min in all, {os.cpu_count()} CPUs")
    print(f"  interactions: {stats.actions}   failures: {len(stats.failures)}")
    for t, who, what in stats.failures[:15]:
        print(f"    {t - t0:6.0f} s  {who}: {what}")
    if len(stats.failures) > 15:
        print(f"    … {len(stats.failures) - 15} more")
    print("  latency (s)                     n      p50     p95     max")
    allx = []
    for k in sorted(stats.lat):
        xs = stats.lat[k]
        if k != "page usable" and not k.startswith("export"):
            allx += xs
        print(f"    {k:28s} {len(xs):4d}  {pct(xs, 50):7.3f} {pct(xs, 95):7.3f} {max(xs):7.3f}")
    if allx:
        print(f"    {'GUI changes (all)':28s} {len(allx):4d}  {pct(allx, 50):7.3f} {pct(allx, 95):7.3f} {max(allx):7.3f}")
    try:
        import json
        srv = json.loads(stats_path.read_text())["latencies"]
    except (OSError, ValueError, KeyError):
        srv = []
    if srv:
        print(f"    {'server: change -> all sent':28s} {len(srv):4d}  {pct(srv, 50):7.3f} {pct(srv, 95):7.3f} "
              f"{max(srv):7.3f}   (in the server, 50 ms debounce included)")
    s = mon.samples
    one = mon.level("one client")
    peak = max((x[1] for x in s), default=float("nan"))
    after = [x for x in s if x[4] == "all left"]
    after15 = after[-1][1] if after else float("nan")
    print(f"  server RSS (MB): at start {start_rss:.0f}, one client {one:.0f}, after it left "
          f"{mon.level('one client left', 1):.0f}, peak {peak:.0f} ({args.clients} clients), "
          f"{after[-1][0] - mon.t_left if after else 0:.0f} s after all left {after15:.0f} "
          f"= {100 * (after15 / one - 1):+.1f} % vs one client")
    print("  RSS over time (t s, MB, server CPU %, clients, phase):")
    last_print = -1e9
    for t, rss, cpu, n, ph in s:
        if t - last_print >= 15 or ph == "all left":
            print(f"    {t:6.0f} {rss:7.0f} {cpu:6.0f}% {n:3d}  {ph}")
            last_print = t
    print(f"  server log: {log}")


if __name__ == "__main__":
    main()
