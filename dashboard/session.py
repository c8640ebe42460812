"""One user's dashboard: per-client state, GUI, plan view and a debounced recompute worker.

State: ``settings`` (a frozen `pipeline.Settings`), the session's own tracks (the shared sample
tracks plus its uploads), the view (contour interval, time) and the latest ``result``.  GUI
callbacks only call `set(...)`, which replaces the settings under the lock and `request()`s a
recompute.  A per-session worker thread waits until no request came for ``debounce`` seconds (at
most ``max_delay`` after the first one, so a dragged slider still updates), snapshots the
settings, runs the pipeline and pushes what changed.  Work slower than ``busy_after`` shows a busy
bar; every error becomes a notification and the worker carries on.

Slow one-off work (exports, reading an upload) runs through `submit` on an executor shared by
the sessions, one task at a time per session, so it never occupies viser's callback threads nor
delays another user's GUI changes; uploads are parsed in a child process (`uploads`).  `close()`
(on disconnect) stops the worker and drops the caches, results and temporary files.
"""
from __future__ import annotations

import itertools
import math
import re
import shutil
import sys
import tempfile
import threading
import time
import traceback
from collections import OrderedDict, deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

from shipid.engine.errors import InputError
from shipid.engine.io.coeffile import to_csv, to_json
from shipid.engine.track import Track

from . import uploads
from .controls import Controls
from .guard import Budget, ClientGuard, Limits, Notifier
from .pipeline import Pipeline, Results, default_settings, manoeuvre_options
from .refinement import RefinedSet, RefineJob, fit_part, refine_threads
from .results import ResultsPanel
from .scene import PlanView, view_is_plan
from .uncertainty import BootstrapSession

_ids = itertools.count(1)
LOG_LEN = 10_000            # entries kept in each per-session log (latencies, stage log, notifications)


STRAY_RECHECK_S = 0.6      # a tilted plan view that is no drag, still there this long: fit again
RAIL_PX = 36               # viser's rail of a minimised docked column


def layout_for(window_w: int) -> tuple[int, int, bool]:
    """(control panel width, results panel width, results panel minimised) for a browser window
    `window_w` px wide: the two docks take at most half of it."""
    w = max(int(window_w or 1600), 320)
    if w < 1250:
        return max(240, min(320, int(0.3 * w))), 520, True
    left = int(min(max(0.22 * w, 280), 370))
    right = int(min(max(0.5 * w - left, 320), 640))
    return left, right, False


@dataclass(frozen=True)
class Baseline:
    """A pinned fit: what the current one is compared with."""
    label: str
    fit: object                 # FitResult
    settings: object            # pipeline.Settings it was fitted with
    metrics_pred: dict | None   # IMO figures of its prediction when pinned
    when: str


class _Log(list):
    """A list that keeps its last `LOG_LEN` // 2 entries once it reaches `LOG_LEN`."""

    def append(self, item) -> None:
        super().append(item)
        if len(self) >= LOG_LEN:
            del self[: LOG_LEN // 2]


class Session(BootstrapSession):
    def __init__(self, gui, scene, ship, tracks, *, client=None, references=None, debounce: float = 0.05,
                 max_delay: float = 0.25, busy_after: float = 0.3, limits: Limits | None = None,
                 executor: ThreadPoolExecutor | None = None, upload_slots: threading.Semaphore | None = None,
                 upload_budget: Budget | None = None, tmp_root: Path | None = None,
                 refine_slots: threading.Semaphore | None = None):
        self.id = next(_ids)
        self.gui, self.scene, self.client, self.ship = gui, scene, client, ship
        self.limits = limits or Limits()
        self.tracks: "OrderedDict[str, Track]" = OrderedDict((t.name, t) for t in tracks)
        self.settings = default_settings(list(self.tracks.values()), ship)
        self.view = {"interval": 90.0, "time": 0.0, "3d": False}   # '3d': tilting allowed
        self.pipeline = Pipeline(ship, references)
        self.result: Results | None = None
        self.notifications: list = _Log()   # (title, body) in order
        self.downloads: list = _Log()       # (file name, bytes); only the name and size with a browser
        self.latencies: list = _Log()       # s, first request of a batch -> all its outputs sent
        self.latencies_fit: list = _Log()   # s, first request of a batch -> coefficients + SVD sent
        self.last_sent: list = []
        self.stage_log: list = _Log()       # per recompute: ((stage, seconds), ...)
        self.busy_count = self.compute_count = 0
        self.snaps = 0                      # tilted / rotated plan views turned back to top-down
        self.baseline: Baseline | None = None
        self._baseline_n = 0
        self.refined: RefinedSet | None = None   # the last refinement of the current fit (accepted or not)
        self.refine_job: RefineJob | None = None
        self.refine_log: list = _Log()      # (state, status, seconds) of every refinement that ended
        self._refine_n = 0
        self._refine_slots = refine_slots or threading.Semaphore(1)
        self.refine_fn = None               # engine refine (tests may wrap it)
        self.hand_log: list = _Log()        # every hand change: (time, coefficient, factor before, after)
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
        self._own_executor = executor is None
        self._executor = executor or ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"shipid-tasks-{self.id}")
        self._upload_slots = upload_slots or threading.Semaphore(1)
        self._tasks: deque = deque()      # (kind, fn) queued or running, run one at a time
        self._task_running = False
        self._busy_told: dict = {}        # task kind -> when a 'Busy' notice was last shown
        self._tmp_root = Path(tmp_root) if tmp_root is not None else None
        self._tmp: Path | None = None     # this session's upload folder, made on the first upload
        self._sidecars: dict = {}         # stem -> bytes of an uploaded .meta.json awaiting its CSV
        self.rejections = Notifier(self, self.limits)
        self.guard = None
        if client is not None:            # check what the browser sends before any control exists
            self.guard = ClientGuard(self, client, self.limits, upload_budget)
            self.guard.install()

        try:
            gui.configure_theme(show_share_button=False, brand_color=(29, 53, 87), control_width="large")
        except Exception:                                          # pragma: no cover - theme is cosmetic
            pass
        self.controls = Controls(self, gui)
        self.panel = ResultsPanel(self, gui)
        self.layout: tuple | None = None  # (left width, right width, right minimised) last sent
        self._window_w = None             # browser window width (px) the layout was made for
        self._layout_t = time.monotonic()  # when the layout was last sent
        self._layout_candidate = None     # (window width estimate, since when) awaiting confirmation
        self._canvas_before = None        # canvas width (px) reported when the layout was sent
        try:
            gui.main_panel.dock_left()
            self.panel.dock()
            w = None
            if client is not None:        # the first camera message: canvas = window (nothing docked yet)
                try:
                    w = int(client.camera.image_width)
                except Exception:                                  # noqa: BLE001 - not reported yet
                    w = None
            self.apply_layout(w or 1600)
        except Exception:                                          # pragma: no cover - layout is cosmetic
            pass
        self.plan = PlanView(scene, ship, prefix=f"/plan{self.id}")
        self._fitted_pose = None          # (aspect, position) of our last camera fit
        self._stray_timer = None          # pending `_recheck_stray_view`
        self.refits = 0                   # stray tilted views replaced by a camera fit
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
        self.panel.set_cursor(float(t))

    def set_interval(self, interval: float) -> None:
        self.view["interval"] = float(interval)
        with self._scene_lock:
            self.plan.set_interval(float(interval))

    def fit_camera(self) -> None:
        if self.client is not None:
            with self._scene_lock:
                self.plan.fit_camera(self.client.camera)

    # ---------------------------------------------------------------- baseline
    def pin_baseline(self) -> None:
        """Pin the current fit as the baseline the next fits are compared with (coefficients, singular
        values, predicted track, IMO figures)."""
        self.wait_idle(10.0)
        r = self.result
        if r is None or r.fit is None:
            raise InputError("nothing to pin: the current settings give no fit")
        with self._lock:
            self._baseline_n += 1
            s = r.settings
            label = f"#{self._baseline_n} {s.preset}, {len(r.fit.coefficients)} coeff., h = {s.h:g} s"
            self.baseline = Baseline(label, r.fit, r.settings, r.metrics_pred, time.strftime("%H:%M:%S"))
        self.controls.show_baseline(self.baseline)
        self.request()

    def clear_baseline(self) -> None:
        with self._lock:
            self.baseline = None
        self.controls.show_baseline(None)
        self.request()

    def baseline_prediction(self, r: Results):
        """The baseline set's prediction of the current manoeuvre (memoised), or None."""
        b = self.baseline
        if b is None or r is None:
            return None
        try:
            s = replace(b.settings, manoeuvre=r.settings.manoeuvre)
            return self.pipeline.predict(s, ("baseline", id(b.fit)), b.fit, dict(self.tracks))
        except InputError:
            return None

    # ---------------------------------------------------------------- refinement
    def start_refine(self, options=None) -> RefineJob | None:
        """Refine the current SVD fit on the selected tracks in the background (`RefineJob`):
        progress in the control panel, Cancel stops it; when it ends the refined set (if accepted)
        replaces the fit for predictions and tables until the fit settings change."""
        def make(r, tracks, still_valid):
            opts = options if options is not None else self.controls.refine_options()
            if opts.threads is None:
                opts = replace(opts, threads=refine_threads())
            return RefineJob(r.svd_fit, tracks, self.ship, r.data, opts, still_valid=still_valid,
                             on_progress=self._refine_progress, on_done=self._refine_done, slots=self._refine_slots,
                             refine_fn=self.refine_fn)
        return self._launch("refine_job", "refinement", self.controls.show_refine, make)

    def cancel_refine(self, reason: str = "cancelled") -> bool:
        return self._cancel("refine_job", self.controls.show_refine, reason)

    def wait_refine(self, timeout: float = 60.0) -> bool:
        """Block until the running refinement ended (tests)."""
        return self._wait("refine_job", timeout)

    def _refine_progress(self, job: RefineJob) -> None:
        if not self._closed and job is self.refine_job:
            self.controls.show_refine(self)
            r = self.result
            self.panel.show_refinement(r.refine if r is not None else None)

    def _refine_done(self, job: RefineJob) -> None:
        if self._closed:
            return
        self.refine_log.append((job.state, getattr(job.result, "status", ""), job.seconds))
        if job.state == "done":
            res = job.result
            with self._lock:
                valid = fit_part(self.settings) == job.start_settings
                if valid:
                    self._refine_n += 1
                    self.refined = RefinedSet(self._refine_n, job.svd, res, job.start_settings, job.options)
            if not valid:
                self.notify("Refinement discarded", "the fit settings changed while it ran.", color="orange")
            elif res.accepted:
                moved = sum(sh.large for sh in res.shifts)
                self.notify("Refinement accepted", f"{res.status}: objective {res.cost_before:.4g} → "
                            f"{res.cost_after:.4g} in {res.seconds:.1f} s; the refined set is used for the predictions "
                            "and tables (results tab 'Refinement')."
                            + (f" It moved {moved} standard-manoeuvre figure(s) where the fitted data do not reach: "
                               "see the table there." if moved else ""),
                            color="orange" if moved else "green", seconds=12.0 if moved else 8.0)
            else:
                self.notify(f"Refinement {res.status}", f"{res.reason}. The SVD set is kept.", color="orange",
                            seconds=15.0)
        elif job.state == "cancelled":
            self.notify("Refinement cancelled", f"{job.text}; the fit shown is still the SVD set.", color="orange",
                        seconds=6.0)
        elif job.state == "failed":
            if isinstance(job.error, InputError):
                self.notify("Refinement failed", str(job.error), color="red", seconds=12.0)
            else:
                self.report_error(job.error, getattr(job, "traceback", ""))
        self.controls.show_refine(self)
        self.request()

    # ---------------------------------------------------------------- hand tuning
    def set_scale(self, name: str, factor: float) -> None:
        """Hand tuning: the fitted value of `name` times `factor` (1 = as fitted); recorded in
        `hand_log` (a slider drag is one entry: consecutive changes of the same coefficient merge)."""
        factor = round(float(factor), 6)
        with self._lock:
            sc = dict(self.settings.scales)
            old = sc.get(name, 1.0)
            if factor == old:
                return
            if factor == 1.0:
                sc.pop(name, None)
            else:
                sc[name] = factor
            now = time.time()
            last = self.hand_log[-1] if self.hand_log else None
            if last is not None and last[1] == name and now - last[4] < 2.0:
                self.hand_log[-1] = (last[0], name, last[2], factor, now)
            else:
                self.hand_log.append((now, name, old, factor, now))
            scales = tuple((n, sc[n]) for n in sorted(sc))
        self.set(scales=scales)

    def reset_scales(self, names=None) -> None:
        """Back to the fitted values: the coefficients `names` (all when None)."""
        with self._lock:
            sc = dict(self.settings.scales)
            for n in (list(sc) if names is None else names):
                if n in sc:
                    self.hand_log.append((time.time(), n, sc[n], 1.0, time.time()))
                    sc.pop(n)
            scales = tuple((n, sc[n]) for n in sorted(sc))
        self.controls.show_scales(dict(scales))
        self.set(scales=scales)

    def hand_history(self) -> tuple:
        """Every hand change, for the provenance of an exported set: ({time, coefficient, from, to}, ...)."""
        return tuple({"time": time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(t)), "coefficient": n,
                      "from": a, "to": b} for t, n, a, b, _ in list(self.hand_log))

    def export_fit(self):
        """The current set as exported: a hand-tuned one with the history of the hand changes."""
        r = self.result
        fit = r.fit
        prov = dict(fit.provenance)
        if "hand_tuned" in prov:
            entry = dict(prov["hand_tuned"])
            entry["history"] = self.hand_history()
            fit = replace(fit, provenance=tuple((k, entry if k == "hand_tuned" else v) for k, v in fit.provenance))
        return fit

    def apply_layout(self, window_w: int) -> None:
        """Dock widths for a browser window `window_w` px wide (`layout_for`): the plan view keeps
        at least half the width; below 1250 px the results panel starts minimised (its rail
        expands it)."""
        lay = layout_for(window_w)
        self._window_w = int(window_w)
        if lay == self.layout:
            return
        old, self.layout = self.layout, lay
        self._layout_t = time.monotonic()
        try:
            self._canvas_before = int(self.client.camera.image_width) if self.client is not None else None
        except Exception:                                          # noqa: BLE001 - not reported yet
            self._canvas_before = None
        left, right, mini = lay
        self.gui.main_panel.set_width(left)
        self.panel.panel.set_width(right)
        if mini:
            self.panel.panel.minimize()
        elif old is not None and old[2]:
            self.panel.panel.expand()

    def _check_layout(self, camera) -> None:
        """Re-make the layout when the canvas shows the window changed width (or the docks squeeze
        the canvas to viser's 120 px minimum, which hides the window width)."""
        if self.layout is None:
            return
        c = int(camera.image_width)
        left, right, mini = self.layout
        if c <= 130:                      # squeezed: the window width is unknown, go compact
            if not mini or left > 260:
                self.apply_layout(min(self._window_w or 1000, 1000))
            return
        # (with the results panel minimised by us the user may have expanded it: the estimate
        # would be wrong, and re-minimising would fight them; so only a wider window counts then)
        if time.monotonic() - self._layout_t < 2.0:
            return                        # the docks are still being applied: transient canvas sizes
        if self._canvas_before is not None:
            # the canvas still as wide as when the docks were sent: the browser has not applied them
            # yet (a freshly loaded page can take more than 4 s), so the estimate would be wrong
            if abs(c - self._canvas_before) <= 2:
                self._layout_candidate = None
                return
            self._canvas_before = None
        w = c + left + (RAIL_PX if mini else right)
        wider = bool(self._window_w) and w > 1.15 * self._window_w
        narrower = not mini and c < 0.3 * w
        if not (wider or narrower):
            self._layout_candidate = None
            return
        # act on an estimate only when a report 1.5 s later confirms it (docks being resized by
        # the browser give transient canvas sizes, the more so on a loaded machine)
        now, cand = time.monotonic(), self._layout_candidate
        if cand is None or abs(cand[0] - w) > 0.05 * w:
            self._layout_candidate = (w, now)
            if self.client is not None:   # the camera may send nothing more: look again then
                t = threading.Timer(1.6, lambda: None if self._closed else self._check_layout(self.client.camera))
                t.daemon = True
                t.start()
        elif now - cand[1] >= 1.5:
            self._layout_candidate = None
            self.apply_layout(w)

    def set_3d(self, on: bool) -> None:
        """Allow tilting the plan view (a 3-D view) or return to the plan: top-down, north up,
        about the same point at the same distance."""
        self.view["3d"] = bool(on)
        if self.client is not None:
            with self._scene_lock:
                cam = self.client.camera
                if not on:
                    self.plan.snap_to_plan(cam)
                self._show_overlay(cam)

    def _show_overlay(self, cam) -> None:
        look = tuple(float(v) for v in cam.look_at)
        dist = math.dist(tuple(float(v) for v in cam.position), look)
        self.plan.set_view(look, dist, float(cam.fov), float(cam.aspect), plan=not self.view["3d"])

    def close(self) -> None:
        """Stop the worker and the queued tasks, drop the caches, results and upload folder."""
        with self._cond:
            if self._closed:
                return
            self._closed = True
            self._tasks.clear()
            self._cond.notify_all()
            job = self.refine_job
            boot = self.boot_job
        for j in (job, boot):
            if j is not None:
                j.cancel("the session ended")
        if threading.current_thread() is not self._worker:
            self._worker.join(5.0)
        if self.guard is not None:
            self.guard.uninstall()
        if self._own_executor:
            self._executor.shutdown(wait=False, cancel_futures=True)
        with self._lock:
            self.pipeline.clear()
            self.result = self._last_pred = None
            self.downloads.clear()
        self.panel.release()
        with self._scene_lock:
            self.plan.release()
        try:
            from viser._gui_handles import UploadedFile
            self.controls.upload._impl.value = UploadedFile("", b"")      # the last file's bytes
        except Exception:                                          # noqa: BLE001 - best effort
            pass
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)

    @property
    def closed(self) -> bool:
        return self._closed

    # ---------------------------------------------------------------- slow one-off tasks
    def submit(self, kind: str, fn, *, dedupe: bool = True, what: str = "") -> bool:
        """Run `fn()` on the task executor after this session's earlier tasks (exports, uploads);
        a task of the same `kind` already queued (``dedupe``) or a full queue refuses it with a
        notification.  Errors become notifications.  Returns whether it was queued."""
        with self._cond:
            if self._closed:
                return False
            busy = (dedupe and any(k == kind for k, _ in self._tasks)) or len(self._tasks) >= 4
            if not busy:
                self._tasks.append((kind, fn))
                start, self._task_running = not self._task_running, True
        if busy:
            now = time.monotonic()
            if now - self._busy_told.get(kind, -1e9) > 2.0:          # a click flood: one notice
                self._busy_told[kind] = now
                self.notify("Busy", f"{what or kind} is still being prepared; try again when it is done.",
                            color="orange", seconds=5.0)
            return False
        if start:
            try:
                self._executor.submit(self._drain_tasks)
            except RuntimeError:                                   # executor shut down: server stopping
                with self._cond:
                    self._tasks.clear()
                    self._task_running = False
                    self._cond.notify_all()
                return False
        return True

    def _drain_tasks(self) -> None:
        while True:
            with self._cond:
                if not self._tasks or self._closed:
                    self._tasks.clear()
                    self._task_running = False
                    self._cond.notify_all()
                    return
                kind, fn = self._tasks[0]
            try:
                fn()
            except Exception as exc:                               # noqa: BLE001 - tasks must not escape
                self.report_error(exc, traceback.format_exc())
            finally:
                with self._cond:
                    if self._tasks and self._tasks[0][1] is fn:
                        self._tasks.popleft()

    @property
    def upload_busy(self) -> bool:
        """An upload is queued or being read (the guard refuses another transfer meanwhile)."""
        with self._lock:
            return any(k.startswith("upload") for k, _ in self._tasks)

    def wait_tasks(self, timeout: float = 30.0) -> bool:
        """Block until the queued tasks are done (tests, benchmarks)."""
        end = time.monotonic() + timeout
        with self._cond:
            while self._task_running:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True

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
        if self.client is not None:
            self.downloads.append((name, len(data)))
            self.client.send_file_download(name, data, save_immediately=True)
        else:
            self.downloads.append((name, data))

    def export(self, kind: str) -> None:
        from . import report, snapshot
        self.wait_idle(5.0)
        r = self.result
        if kind in ("json", "csv", "html", "screenshot") and (r is None or r.fit is None):
            raise InputError("nothing to export yet: the current settings give no fit")
        stem = f"{self.ship.name}_{r.settings.preset}" if r is not None else self.ship.name
        if kind == "json":
            self.download(f"{stem}_coefficients.json", (to_json(self.export_fit()) + "\n").encode())
        elif kind == "csv":
            self.download(f"{stem}_coefficients.csv", to_csv(self.export_fit()).encode())
        elif kind == "html":
            self.download(f"{stem}_report.html", report.build_report(self).encode())
        elif kind == "png":
            self.download(f"{stem}_plan_view.png", snapshot.plan_png(self))
        elif kind == "screenshot":
            from . import screenshot
            size = screenshot.parse_size(self.controls.shot_size.value)
            scale = screenshot.parse_scale(self.controls.shot_scale.value)
            self.download(f"{stem}_dashboard_{size[0]}x{size[1]}@{scale:g}x.png",
                          screenshot.screenshot_png(self, size, scale))
        else:
            raise InputError(f"unknown export '{kind}'")

    def add_upload(self, filename: str, content: bytes, rudder_sign: str = "starboard",
                   scale: float | None = None) -> str | None:
        """Validate an uploaded track (shipid CSV, or a SIMMAN 2008 HSVA/MARIN .dat file detected by
        engine.loaders); add it to this session only. Returns its name or None.

        The file is read in a child process (`uploads.read_upload`: memory cap, timeout, one
        upload at a time for the whole server); files over ``limits.max_upload_bytes`` are refused
        unread.  rudder_sign: convention of a shipid CSV uploaded without its sidecar ('port'
        negates delta, like a sidecar saying so would).

        A sidecar ``<stem>.meta.json`` uploaded before its CSV is kept for it (name, ship, scale,
        rudder convention, as the engine reads it).  scale: the model scale of a CSV without a
        sidecar (default: the ship's).  A track at another scale than the ship is Froude-scaled to
        the ship's scale (engine froude_scale_track), with a notice; never taken as full scale."""
        from shipid.engine.io.shipid_csv import SIDECAR_SUFFIX
        from shipid.engine.track import froude_scale_track
        base = Path(filename or "upload.csv").name[:200]
        safe = re.sub(r"[^A-Za-z0-9_.-]", "_", base) or "upload.csv"
        if safe.lower().endswith(SIDECAR_SUFFIX):
            if len(content) > min(self.limits.max_upload_bytes, 1024 * 1024):
                self.notify("Upload rejected", f"{base}: a sidecar over 1 MB", color="red", seconds=12.0)
                return None
            stem = safe[: -len(SIDECAR_SUFFIX)]
            with self._lock:
                self._sidecars[stem] = content
                while len(self._sidecars) > 32:
                    self._sidecars.pop(next(iter(self._sidecars)))
            self.notify("Sidecar kept", f"{base}: used for the next upload of {stem}.csv", color="blue")
            return None
        if not safe.lower().endswith((".csv", ".dat")):
            self.notify("Upload rejected", f"{base}: expected a .csv track or a SIMMAN .dat file", color="red",
                        seconds=12.0)
            return None
        cap = self.limits.max_upload_bytes
        if len(content) > cap:
            self.notify("Upload rejected", f"{base}: {len(content) / 2 ** 20:.1f} MB is over the "
                        f"{cap / 2 ** 20:g} MB limit", color="red", seconds=15.0)
            return None
        if rudder_sign not in ("starboard", "port"):
            raise InputError(f"rudder sign must be 'starboard' or 'port', got {rudder_sign!r}")
        with self._lock:
            if self._closed:
                return None
            if self._tmp is None:
                self._tmp = Path(tempfile.mkdtemp(prefix=f"session{self.id}-", dir=self._tmp_root))
            path = self._tmp / safe
        path.write_bytes(content)
        side = None
        with self._lock:
            side_bytes = self._sidecars.pop(Path(safe).stem, None) if safe.lower().endswith(".csv") else None
        if side_bytes is not None:
            side = path.with_name(Path(safe).stem + SIDECAR_SUFFIX)
            side.write_bytes(side_bytes)
        ship_scale = float(self.ship.scale)
        try:
            with self._upload_slots:
                if self._closed:
                    return None
                tr = uploads.read_upload(path, self.settings.h, rudder_sign, timeout=self.limits.upload_timeout,
                                         memory=self.limits.upload_memory, max_rows=self.limits.upload_rows,
                                         scale=ship_scale if scale is None else float(scale))
            if abs(tr.meta.scale / ship_scale - 1.0) > 1e-6:
                old = tr.meta.scale
                tr = froude_scale_track(tr, ship_scale)
                self.notify("Track scaled", f"{base} is at scale 1:{old:g}, the ship '{self.ship.name}' at 1:"
                            f"{ship_scale:g}: Froude-scaled to the ship's scale.", color="blue", seconds=10.0)
        except InputError as e:
            self.notify("Upload rejected", f"{base}: " + str(e).replace(str(path), base), color="red", seconds=15.0)
            return None
        finally:
            path.unlink(missing_ok=True)
            if side is not None:
                side.unlink(missing_ok=True)
        if self._closed:
            return None
        with self._lock:
            name = tr.name
            for k in itertools.count(2):
                if name not in self.tracks:
                    break
                name = f"{tr.name}_{k}"
            tr = Track(tr.data, replace(tr.meta, name=name, source=f"upload {base}"))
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
                settings, t_first, refined = self.settings, self._t_first, self.refined
                ensemble = self.ensemble_set
                self._batch_t0 = t_first
                refit, self._refit_camera = self._refit_camera, False
                self._dirty, self._t_first, self._computing = False, None, True
            timer = threading.Timer(self.busy_after, self._show_busy)
            timer.daemon = True
            timer.start()
            try:
                self._compute(settings, refit, refined, ensemble)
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

    def _compute(self, settings, refit: bool, refined=None, ensemble=None) -> None:
        t0 = time.perf_counter()
        r = self.pipeline.run(settings, dict(self.tracks), on_fit=self._push_fit, refined=refined,
                              ensemble=ensemble)
        self.compute_count += 1
        if self._closed:                                 # the browser left meanwhile
            return
        if refined is not None and r.refine is None:     # the fit settings changed: the refined set is void
            with self._lock:
                dropped = self.refined is refined
                if dropped:
                    self.refined = None
            if dropped:
                if refined.result.accepted:
                    self.notify("Refined set discarded", "the fit settings changed; the fit shown is the SVD fit of "
                                "the new settings (refine it again if needed).", color="orange", seconds=8.0)
                self.controls.show_refine(self)
        if ensemble is not None and r.ensemble is None and fit_part(settings) != ensemble.settings:
            with self._lock:                             # the fit settings changed: the ensemble is void
                dropped = self.ensemble_set is ensemble
                if dropped:
                    self.ensemble_set = None
            if dropped:
                self.notify("Bootstrap ensemble discarded", "the fit settings changed; run the bootstrap again for "
                            "intervals and bands of the new fit.", color="orange", seconds=8.0)
                self.controls.show_bootstrap(self)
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
        """The browser's camera moved.  Plan view (not '3D view'): a tilt or a rotation (an
        ordinary drag) is turned back to top-down north-up about the same point at the same
        distance, so only pan and zoom remain; the north arrow and scale bar follow.  Refit when
        the canvas changes shape (panels docking, window resize) while the camera is still where
        we put it; a camera the user moved is left alone."""
        if self._closed:
            return
        stray = False
        try:
            with self._scene_lock:
                if not self.view["3d"]:
                    if self.plan.orbited(camera):
                        if self.plan.snap_to_plan(camera):
                            self.snaps += 1
                    else:
                        stray = not view_is_plan(camera.wxyz)
                self._show_overlay(camera)
        except Exception:                                          # noqa: BLE001 - cosmetic
            pass
        if stray:
            self._recheck_stray_view()
        try:
            self._check_layout(camera)
        except Exception:                                          # noqa: BLE001 - cosmetic
            pass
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
        pinned = self.baseline                     # (another thread may clear it meanwhile)
        base = self.baseline_prediction(r) if pinned is not None else None
        base_df = base.track.data if base is not None else None
        exc = tuple((e.t_start, e.t_end) for e in r.excursions)
        changed = (old is None or old.reference is not r.reference or old.prediction is not r.prediction
                   or base_df is not self.plan.base_df or exc != self.plan.excursions
                   or (r.bands if r.bands is not None and r.bands.drawn else None) is not self.plan.band)
        with self._scene_lock:
            if changed:
                note = ""
                if r.prediction is not None and r.prediction.diverged:
                    note = f"⚠ prediction {r.prediction.reason}"
                base_name = f"baseline — {pinned.label}" if base_df is not None else ""
                self.plan.update(ref_df, pred_df, self.view["interval"], ref_name=r.reference_label or "reference",
                                 pred_name="prediction — fitted set", stop_note=note, base_df=base_df,
                                 base_name=base_name, excursions=exc, bands=r.bands)
                self.controls.set_legend(pred_df is not None and len(pred_df) >= 2,
                                         pinned.label if base_df is not None else "", bool(self.plan.excursions))
                ends = [float(df["t_s"].iloc[-1]) for df in (ref_df, pred_df, base_df) if df is not None and len(df)]
                self.controls.set_time_range(max(ends) if ends else 1.0)
                self.view["time"] = min(self.view["time"], float(self.controls.time.max))
                self.plan.set_time(self.view["time"])
            if refit and self.client is not None:
                self._fit_camera_checked(tries=4)

    def _recheck_stray_view(self) -> None:
        """A tilted pose in the plan view that is no drag of a plan pose: an intermediate one while
        our camera fit is applied (a later report shows the fit), or the browser's own initial camera
        when it mounted its viewer after our fit had been sent (the check of `_fit_camera_checked`
        saw only the pose we set).  If it is still there STRAY_RECHECK_S later, fit the camera again."""
        if self._stray_timer is not None or self._closed:
            return

        def check():
            self._stray_timer = None
            try:
                cam = self.client.camera
                if self._closed or self.view["3d"] or view_is_plan(cam.wxyz) or self.plan.orbited(cam):
                    return
            except Exception:                                      # noqa: BLE001 - camera gone
                return
            self.refits += 1
            self._fit_camera_checked(tries=2)
        self._stray_timer = threading.Timer(STRAY_RECHECK_S, check)
        self._stray_timer.daemon = True
        self._stray_timer.start()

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
