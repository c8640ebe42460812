"""One user's dashboard: per-client state, GUI, plan view and a debounced recompute worker.

State: ``settings`` (a frozen `pipeline.Settings`), the session's own tracks (the shared sample
tracks plus its uploads), the view (contour interval, time) and the latest ``result``.  GUI
callbacks only call `set(...)`, which replaces the settings under the lock and `request()`s a
recompute.  A per-session worker thread waits until no request came for ``debounce`` seconds (at
most ``max_delay`` after the first one, so a dragged slider still updates), snapshots the
settings, runs the pipeline and pushes what changed.  Work slower than ``busy_after`` shows a busy
bar; every error becomes a notification and the worker carries on.
"""
from __future__ import annotations

import itertools
import re
import shutil
import sys
import tempfile
import threading
import time
import traceback
from collections import OrderedDict
from dataclasses import replace
from pathlib import Path

from shipid.engine.errors import InputError
from shipid.engine.io import load_track
from shipid.engine.io.coeffile import to_csv, to_json
from shipid.engine.kinematics import track_kinematics
from shipid.engine.track import Track

from .controls import Controls
from .pipeline import Pipeline, Results, default_settings, manoeuvre_options
from .results import ResultsPanel
from .scene import PlanView

_ids = itertools.count(1)


class Session:
    def __init__(self, gui, scene, ship, tracks, *, client=None, references=None, debounce: float = 0.05,
                 max_delay: float = 0.25, busy_after: float = 0.3):
        self.id = next(_ids)
        self.gui, self.scene, self.client, self.ship = gui, scene, client, ship
        self.tracks: "OrderedDict[str, Track]" = OrderedDict((t.name, t) for t in tracks)
        self.settings = default_settings(list(self.tracks.values()), ship)
        self.view = {"interval": 90.0, "time": 0.0}
        self.pipeline = Pipeline(ship, references)
        self.result: Results | None = None
        self.notifications: list = []     # (title, body) in order
        self.downloads: list = []         # (file name, bytes)
        self.latencies: list = []         # s, first request of a batch -> all its outputs sent
        self.latencies_fit: list = []     # s, first request of a batch -> coefficients + SVD sent
        self.last_sent: list = []
        self.stage_log: list = []         # per recompute: ((stage, seconds), ...)
        self.busy_count = self.compute_count = 0
        self.debounce, self.max_delay, self.busy_after = debounce, max_delay, busy_after
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._scene_lock = threading.RLock()
        self._dirty = self._computing = self._closed = False
        self._t_first = self._t_last = None
        self._batch_t0 = time.perf_counter()
        self._refit_camera = True
        self._last_errors: tuple = ()
        self._last_pred = None
        self._tmp = Path(tempfile.mkdtemp(prefix="shipid-upload-"))

        try:
            gui.configure_theme(show_share_button=False, brand_color=(29, 53, 87), control_width="large")
        except Exception:                                          # pragma: no cover - theme is cosmetic
            pass
        self.controls = Controls(self, gui)
        self.panel = ResultsPanel(self, gui)
        try:
            gui.main_panel.dock_left()
            gui.main_panel.set_width(370)
            self.panel.dock()
        except Exception:                                          # pragma: no cover - layout is cosmetic
            pass
        self.plan = PlanView(scene, ship, prefix=f"/plan{self.id}")
        self._fitted_pose = None          # (aspect, position) of our last camera fit
        if client is not None:
            try:                        # a plan view of a ship track needs kilometres of orbit range
                client.camera.max_orbit_distance = 1e6
                client.camera.far = 1e6
                client.camera.on_update(self._on_camera)
            except Exception:                                      # pragma: no cover
                pass
        self._worker = threading.Thread(target=self._run, name=f"shipid-session-{self.id}", daemon=True)
        self._worker.start()
        self.request()

    # ---------------------------------------------------------------- public API
    @property
    def figures(self) -> dict:
        """The last content sent for every output (plotly figures, HTML, markdown)."""
        return self.panel.content

    def manoeuvre_options(self):
        return manoeuvre_options(list(self.tracks.values()), self.ship)

    def set(self, refit_camera: bool = False, **changes) -> None:
        """Change settings (thread-safe) and schedule a debounced recompute."""
        with self._lock:
            new = replace(self.settings, **changes)
            if "terms" in changes or "preset" in changes:
                new = replace(new, rank=self.controls.sync_ranks(new.terms))
            self.settings = new
            if refit_camera:
                self._refit_camera = True
        self.request()

    def request(self) -> None:
        with self._cond:
            now = time.perf_counter()
            self._dirty = True
            self._t_first = self._t_first or now
            self._t_last = now
            self._cond.notify_all()

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Block until no recompute is pending or running (tests, benchmark)."""
        end = time.monotonic() + timeout
        with self._cond:
            while self._dirty or self._computing:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True

    def set_time(self, t: float) -> None:
        self.view["time"] = float(t)
        with self._scene_lock:
            self.plan.set_time(float(t))

    def set_interval(self, interval: float) -> None:
        self.view["interval"] = float(interval)
        with self._scene_lock:
            self.plan.set_interval(float(interval))

    def fit_camera(self) -> None:
        if self.client is not None:
            with self._scene_lock:
                self.plan.fit_camera(self.client.camera)

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        shutil.rmtree(self._tmp, ignore_errors=True)

    # ---------------------------------------------------------------- notifications, downloads
    def notify(self, title: str, body: str, color: str | None = None, seconds: float | None = 6.0) -> None:
        self.notifications.append((title, body))
        if self.client is not None:
            try:
                self.client.add_notification(title, body, color=color, auto_close_seconds=seconds)
            except Exception:                                      # pragma: no cover - client went away
                pass

    def report_error(self, exc: BaseException, tb: str = "") -> None:
        if isinstance(exc, InputError):
            self.notify("Input error", str(exc), color="red", seconds=12.0)
        else:
            print(f"shipid dashboard: internal error in session {self.id}:\n{tb}", file=sys.stderr, flush=True)
            self.notify("Internal error", f"{type(exc).__name__}: {exc}. The session carries on.", color="red",
                        seconds=None)

    def download(self, name: str, data: bytes) -> None:
        self.downloads.append((name, data))
        if self.client is not None:
            self.client.send_file_download(name, data, save_immediately=True)

    def export(self, kind: str) -> None:
        from . import report, snapshot
        self.wait_idle(5.0)
        r = self.result
        if kind in ("json", "csv", "html") and (r is None or r.fit is None):
            raise InputError("nothing to export yet: the current settings give no fit")
        stem = f"{self.ship.name}_{r.settings.preset}" if r is not None else self.ship.name
        if kind == "json":
            self.download(f"{stem}_coefficients.json", (to_json(r.fit) + "\n").encode())
        elif kind == "csv":
            self.download(f"{stem}_coefficients.csv", to_csv(r.fit).encode())
        elif kind == "html":
            self.download(f"{stem}_report.html", report.build_report(self).encode())
        elif kind == "png":
            self.download(f"{stem}_plan_view.png", snapshot.plan_png(self))
        else:
            raise InputError(f"unknown export '{kind}'")

    def add_upload(self, filename: str, content: bytes, rudder_sign: str = "starboard") -> str | None:
        """Validate an uploaded track (shipid CSV, or a SIMMAN 2008 HSVA/MARIN .dat file detected by
        engine.loaders); add it to this session only. Returns its name or None.

        rudder_sign: convention of a shipid CSV uploaded without its sidecar ('port' negates delta,
        like a sidecar saying so would)."""
        base = Path(filename or "upload.csv").name
        safe = re.sub(r"[^A-Za-z0-9_.-]", "_", base) or "upload.csv"
        if not safe.lower().endswith((".csv", ".dat")):
            self.notify("Upload rejected", f"{base}: expected a .csv track or a SIMMAN .dat file", color="red",
                        seconds=12.0)
            return None
        path = self._tmp / safe
        path.write_bytes(content)
        try:
            tr = load_track(path)
            if rudder_sign == "port" and tr.meta.rudder_sign == "starboard" and safe.lower().endswith(".csv"):
                df = tr.data.copy()
                df["delta_rad"] = -df["delta_rad"]
                tr = Track(df, replace(tr.meta, rudder_sign="port"))
            track_kinematics(tr, self.settings.h)          # enough samples to differentiate?
        except InputError as e:
            self.notify("Upload rejected", str(e).replace(str(path), base), color="red", seconds=15.0)
            return None
        finally:
            path.unlink(missing_ok=True)
        name = tr.name
        for k in itertools.count(2):
            if name not in self.tracks:
                break
            name = f"{tr.name}_{k}"
        if name != tr.name:
            tr = Track(tr.data, replace(tr.meta, name=name))
        tr = Track(tr.data, replace(tr.meta, source=f"upload {base}"))
        with self._lock:
            self.tracks[name] = tr
        self.controls.add_manoeuvre_option(f"Track: {name}", f"track:{name}")
        dur = float(tr.data["t_s"].iloc[-1] - tr.data["t_s"].iloc[0])
        self.notify("Track loaded", f"{name}: {len(tr.data)} rows, {dur:.0f} s. Tick it under 'Tracks merged into "
                    "the fit' or choose it as the manoeuvre to predict.", color="green")
        return name

    # ---------------------------------------------------------------- worker
    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._dirty and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                while True:                                      # debounce: coalesce a burst
                    now = time.perf_counter()
                    left = min(self._t_last + self.debounce, self._t_first + self.max_delay) - now
                    if left <= 0 or self._closed:
                        break
                    self._cond.wait(left)
                if self._closed:
                    return
                settings, t_first = self.settings, self._t_first
                self._batch_t0 = t_first
                refit, self._refit_camera = self._refit_camera, False
                self._dirty, self._t_first, self._computing = False, None, True
            timer = threading.Timer(self.busy_after, self._show_busy)
            timer.daemon = True
            timer.start()
            try:
                self._compute(settings, refit)
            except Exception as exc:                             # noqa: BLE001 - the worker must survive
                self.report_error(exc, traceback.format_exc())
            finally:
                timer.cancel()
                self._hide_busy()
                with self._cond:
                    self.latencies.append(time.perf_counter() - t_first)
                    self._computing = False
                    self._cond.notify_all()

    def _show_busy(self):
        self.busy_count += 1
        try:
            self.controls.busy.visible = True
            self.controls.set_status("computing…", "#e8590c")
        except Exception:                                          # pragma: no cover
            pass

    def _hide_busy(self):
        try:
            self.controls.busy.visible = False
        except Exception:                                          # pragma: no cover
            pass

    def _push_fit(self, partial: Results) -> None:
        """Phase 1: coefficients and singular values as soon as the fit is known."""
        self.last_sent = self.panel.show(partial, part="fit")
        if self.client is not None:
            self.client.flush()
        self.latencies_fit.append(time.perf_counter() - self._batch_t0)

    def _compute(self, settings, refit: bool) -> None:
        t0 = time.perf_counter()
        r = self.pipeline.run(settings, dict(self.tracks), on_fit=self._push_fit)
        self.compute_count += 1
        t1 = time.perf_counter()
        self.last_sent = self.last_sent + self.panel.show(r)
        t2 = time.perf_counter()
        old = self.result
        self.result = r
        self._update_plan(r, old, refit)
        if self.client is not None:
            self.client.flush()
        dt = time.perf_counter() - t0
        self.stage_log.append(r.timings + (("figures", t2 - t1), ("plan view", time.perf_counter() - t2),
                                            ("total", dt)))
        # status line and notifications
        if r.fit is None:
            self.controls.set_status("no fit — " + (r.errors[0][1] if r.errors else "?"), "#c92a2a")
        elif r.prediction is not None and r.prediction.diverged:
            self.controls.set_status(f"fitted; prediction {r.prediction.reason} · {dt * 1000:.0f} ms", "#e8590c")
        elif any(e.warnings for e in r.fit.equations):
            w = next(f"{e.equation}: {e.warnings[0]}" for e in r.fit.equations if e.warnings)
            self.controls.set_status(f"fitted with a warning — {w} · {dt * 1000:.0f} ms", "#e8590c")
        else:
            n = len(r.fit.coefficients)
            self.controls.set_status(f"fitted {n} coefficients on {len(settings.tracks)} track(s), "
                                     f"predicted · {dt * 1000:.0f} ms", "#2b8a3e")
        new_errors = tuple(e for e in r.errors if e not in self._last_errors)
        for stage, msg in new_errors:
            self.notify(f"Cannot compute the {stage}", msg, color="red", seconds=12.0)
        self._last_errors = r.errors
        if r.prediction is not None and r.prediction is not self._last_pred and r.prediction.diverged:
            self.notify("Prediction diverged", f"{r.prediction.reason} — the fitted set is unstable for this "
                        "manoeuvre.", color="orange", seconds=10.0)
        self._last_pred = r.prediction

    def _on_camera(self, camera) -> None:
        """Refit when the canvas changes shape (panels docking, window resize) while the camera
        is still where we put it; a camera the user moved is left alone."""
        try:
            fp = self._fitted_pose
            if fp is None or self._closed:
                return
            aspect, pos = fp
            have = tuple(float(v) for v in camera.position)
            untouched = all(abs(a - b) <= 1e-3 * abs(pos[2]) + 1.0 for a, b in zip(have, pos))
            if untouched and abs(float(camera.aspect) - aspect) > 0.03 * aspect:
                with self._scene_lock:
                    self.plan.fit_camera(camera)
                    self._fitted_pose = (float(camera.aspect), tuple(float(v) for v in camera.position))
        except Exception:                                          # noqa: BLE001 - cosmetic
            pass

    def _update_plan(self, r: Results, old: Results | None, refit: bool) -> None:
        ref_df = r.reference.data if r.reference is not None else None
        pred_df = r.prediction.track.data if r.prediction is not None else None
        changed = old is None or old.reference is not r.reference or old.prediction is not r.prediction
        with self._scene_lock:
            if changed:
                note = ""
                if r.prediction is not None and r.prediction.diverged:
                    note = f"⚠ prediction {r.prediction.reason}"
                self.plan.update(ref_df, pred_df, self.view["interval"], ref_name=r.reference_label or "reference",
                                 pred_name="prediction — fitted set", stop_note=note)
                ends = [float(df["t_s"].iloc[-1]) for df in (ref_df, pred_df) if df is not None and len(df)]
                self.controls.set_time_range(max(ends) if ends else 1.0)
                self.view["time"] = min(self.view["time"], float(self.controls.time.max))
                self.plan.set_time(self.view["time"])
            if refit and self.client is not None:
                self._fit_camera_checked(tries=4)

    def _fit_camera_checked(self, tries: int) -> None:
        """Fit the camera; a browser that is still mounting its viewer can drop the first camera
        messages, so check the pose it reports back a moment later and retry if it differs."""
        if self._closed or self.client is None:
            return
        with self._scene_lock:
            try:
                cam = self.client.camera
                self.plan.fit_camera(cam)
                want = tuple(float(v) for v in cam.position)
                self._fitted_pose = (float(cam.aspect), want)
            except Exception:                                      # camera not reported yet
                want = None

        def check():
            try:
                have = tuple(float(v) for v in self.client.camera.position)
                ok = want is not None and all(abs(a - b) <= 1e-3 * abs(want[2]) + 1.0 for a, b in zip(have, want))
            except Exception:
                ok = False
            if not ok and tries > 1:
                self._fit_camera_checked(tries - 1)
        t = threading.Timer(0.8, check)
        t.daemon = True
        t.start()
