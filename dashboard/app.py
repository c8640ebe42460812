"""The shipid browser dashboard (viser): one `Session` per connected browser.

``main(host, port, tracks_dir, ship_name)`` is what ``shipid dashboard`` calls; it prints the URL
and blocks until Ctrl-C.  `Dashboard(server, tracks, ship)` can be built in-process (tests,
benchmarks): it registers the connect/disconnect callbacks, and `new_session(gui, scene)` builds
a session on any GUI/scene API (``server.gui``/``server.scene`` work like ``client.gui``/``client.scene``).

The dashboard owns what its sessions share: the MMG reference runs, a small executor for slow
one-off tasks (exports, uploads), the one-upload-at-a-time slot, a temporary folder (removed on
`close()` and at exit) and the `guard.Limits` (at most ``max_sessions`` browsers; a further one
is told the server is full).  A session's memory is released when its browser leaves.
"""
from __future__ import annotations

import atexit
import ctypes
import ctypes.util
import errno
import functools
import gc
import shutil
import signal
import socket
import sys
import tempfile
import threading
import time
import traceback
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from shipid.engine.errors import InputError
from shipid.engine.io import tracks_in_dir
from shipid.engine.samples import sample_tracks_dir
from shipid.engine.ship import load_ship

from .guard import Budget, Limits
from .pipeline import ReferenceCache
from .session import Session


def limit_blas_threads():
    """One BLAS thread: the regression matrices are tall and thin (thousands x <= 13), where a
    multi-threaded OpenBLAS only adds wake-up latency spikes (measured 1 ms -> up to 90 ms per SVD
    on 2 cores) next to the server's own threads.  Uses threadpoolctl when installed."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:                                            # pragma: no cover
        return None
    return threadpool_limits(limits=1, user_api="blas")


def _libc():
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    except OSError:                                                # pragma: no cover - not glibc
        return None


def tune_malloc() -> None:
    """glibc: serve large blocks (numpy / pandas arrays) from their own mappings, returned to the
    system when freed, instead of the heap, whose threshold otherwise grows with the largest block
    freed and keeps freed arrays as unreturnable heap fragments (measured: +60..110 MB of RSS per
    cycle of six clients that came and left, never given back).  Also at most 4 malloc arenas."""
    libc = _libc()
    try:
        M_TRIM_THRESHOLD, M_MMAP_THRESHOLD, M_ARENA_MAX = -1, -3, -8
        libc.mallopt(M_MMAP_THRESHOLD, 256 * 1024)
        libc.mallopt(M_TRIM_THRESHOLD, 1024 * 1024)
        libc.mallopt(M_ARENA_MAX, 4)
    except (AttributeError, OSError):                              # pragma: no cover
        pass


def release_memory() -> None:
    """Collect the garbage of a closed session and hand free heap pages back to the system."""
    gc.collect()
    libc = _libc()
    try:
        libc.malloc_trim(0)
    except (AttributeError, OSError):                              # pragma: no cover
        pass


def freeze_startup_objects() -> None:
    """Move everything alive after start-up (modules, plotly's validators, the tracks) out of the
    cyclic garbage collector's reach: a full collection over them took up to 120 ms, landing in
    random GUI updates."""
    import gc
    gc.collect()
    gc.freeze()


class Dashboard:
    def __init__(self, server, tracks, ship, *, debounce: float = 0.05, limits: Limits | None = None):
        self._blas = limit_blas_threads()
        if not tracks:
            raise InputError("the dashboard needs at least one track")
        tune_malloc()
        self.server, self.tracks, self.ship = server, list(tracks), ship
        self.debounce = debounce
        self.limits = limits or Limits.from_env()
        self.references = ReferenceCache(ship)       # MMG reference runs: shared, ship-only input
        self.sessions: dict = {}                      # client_id -> Session
        self.refused = 0                              # browsers turned away (server full)
        self._lock = threading.Lock()
        self._starting = 0                            # sessions being built
        self._tasks = ThreadPoolExecutor(max_workers=4, thread_name_prefix="shipid-tasks")
        self._upload_slots = threading.Semaphore(1)   # uploads read one at a time (child process)
        self._upload_budget = Budget(2 * self.limits.max_upload_bytes)   # bytes being received, all sessions
        self._refine_slots = threading.Semaphore(1)   # refinements run one at a time (they load the CPUs)
        self.tmp = Path(tempfile.mkdtemp(prefix="shipid-dashboard-"))
        self._remove_tmp = functools.partial(shutil.rmtree, self.tmp, True)
        atexit.register(self._remove_tmp)
        self._reclaim = None
        freeze_startup_objects()
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)

    def close(self) -> None:
        """Stop the sessions, remove the temporary folder and restore the BLAS thread count."""
        with self._lock:
            sessions, self.sessions = list(self.sessions.values()), {}
        for s in sessions:
            s.close()
        self._tasks.shutdown(wait=False, cancel_futures=True)
        self._remove_tmp()
        atexit.unregister(self._remove_tmp)
        if self._blas is not None:
            self._blas.restore_original_limits()
            self._blas = None

    def new_session(self, gui, scene, client=None) -> Session:
        return Session(gui, scene, self.ship, self.tracks, client=client, references=self.references,
                       debounce=self.debounce, limits=self.limits, executor=self._tasks,
                       upload_slots=self._upload_slots, upload_budget=self._upload_budget, tmp_root=self.tmp,
                       refine_slots=self._refine_slots)

    def _on_connect(self, client) -> None:
        with self._lock:
            full = len(self.sessions) + self._starting >= self.limits.max_sessions
            if full:
                self.refused += 1
            else:
                self._starting += 1
        if full:
            try:
                client.gui.add_markdown(f"**The shipid dashboard is full**: {self.limits.max_sessions} sessions are "
                                        "open. Reload this page when someone has closed theirs.")
                client.add_notification("Server full", f"{self.limits.max_sessions} sessions are already open; "
                                        "reload the page later.", color="red", with_close_button=False)
            except Exception:                                      # noqa: BLE001 - client went away
                pass
            return
        try:
            s = self.new_session(client.gui, client.scene, client=client)
        except Exception as exc:                                   # noqa: BLE001 - keep the server up
            with self._lock:
                self._starting -= 1
            traceback.print_exc()
            try:
                client.add_notification("Internal error", f"could not start the session: {exc}", color="red")
            except Exception:
                pass
            return
        with self._lock:
            self._starting -= 1
            gone = client.client_id not in self.server.get_clients()
            if not gone:
                self.sessions[client.client_id] = s
        if gone:                                   # the browser left while its session was built
            s.close()

    def _on_disconnect(self, client) -> None:
        with self._lock:
            s = self.sessions.pop(client.client_id, None)
        if s is not None:
            s.close()
            self._schedule_reclaim()

    def _schedule_reclaim(self, delay: float = 1.0) -> None:
        """One `release_memory` after a burst of disconnects (a full collection takes ~0.1 s)."""
        with self._lock:
            if self._reclaim is not None:
                self._reclaim.cancel()
            self._reclaim = threading.Timer(delay, release_memory)
            self._reclaim.daemon = True
            self._reclaim.start()

    def wait_for_session(self, timeout: float = 30.0) -> Session:
        """The first browser session (benchmarks / end-to-end tests)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self._lock:
                if self.sessions:
                    return next(iter(self.sessions.values()))
            time.sleep(0.05)
        raise TimeoutError("no browser connected")


def _urls(host: str, port: int) -> list[str]:
    if host in ("0.0.0.0", "::", ""):
        names = ["127.0.0.1"]
        try:                       # the address of the default route (a UDP connect sends nothing)
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.connect(("10.255.255.255", 1))
                names.append(s.getsockname()[0])
        except OSError:
            pass
        names.append(socket.gethostname())
        return [f"http://{n}:{port}" for n in dict.fromkeys(names)]
    return [f"http://{host}:{port}"]


def load_inputs(tracks_dir, ship_name, mapping=None):
    """The ship and the tracks to serve: `tracks_dir` (any track files: shipid CSV, SIMMAN .dat, ...),
    or the sample tracks installed with shipid.  Without a ship name the ship is the one most tracks
    name (a preset or ship file, engine.ship.resolve_ship); tracks at another scale than the ship
    (e.g. the full-scale MARIN runs beside the HSVA model tests) are left out with a notice."""
    from collections import Counter

    from shipid.engine.errors import warn
    from shipid.engine.ship import resolve_ship

    tracks = tracks_in_dir(tracks_dir if tracks_dir is not None else sample_tracks_dir(), mapping=mapping)
    if ship_name:
        ship = load_ship(ship_name)
    else:
        named = Counter(t.meta.ship for t in tracks if t.meta.ship)
        common = named.most_common(1)[0][0] if named else None
        ship = resolve_ship(None, [t for t in tracks if t.meta.ship == common][:1], check=False)
    keep = [t for t in tracks if not t.meta.scale or abs(t.meta.scale / ship.scale - 1) <= 1e-6]
    for t in tracks:
        if t not in keep:
            warn(f"track '{t.name}' is at scale 1:{t.meta.scale:g}, ship '{ship.name}' at 1:{ship.scale:g}: "
                 "left out (open it with a ship of its scale, --ship)")
    if not keep:
        raise InputError(f"no track at the scale of ship '{ship.name}' (1:{ship.scale:g})")
    return ship, keep


def check_port(host: str, port) -> int:
    """The port as an int if the server can listen on it; InputError naming it otherwise (viser
    itself would silently take the next free port)."""
    try:
        p = int(port)
    except (TypeError, ValueError):
        raise InputError(f"port must be a number, got {port!r}") from None
    if not 0 <= p <= 65535:
        raise InputError(f"port must be within 0..65535, got {p}")
    if p == 0:
        return p
    try:
        infos = socket.getaddrinfo(host or None, p, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as e:
        raise InputError(f"cannot listen on host '{host}': {e.strerror}") from None
    for family, kind, proto, _, addr in infos:
        with socket.socket(family, kind, proto) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)     # as the server will
            if family == socket.AF_INET6:
                s.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 1)
            try:
                s.bind(addr)
            except OSError as e:
                if e.errno == errno.EADDRINUSE:
                    raise InputError(f"port {p} on {host} is already in use (another dashboard?); choose another "
                                     "port with --port") from None
                raise InputError(f"cannot listen on {host}:{p}: {e.strerror}") from None
    return p


def serve(host: str = "127.0.0.1", port: int = 8080, tracks_dir=None, ship_name: str | None = None, mapping=None,
          limits: Limits | None = None):
    """Start the server (non-blocking); returns (server, dashboard).  InputError if the port is
    taken, like any bad input."""
    import viser
    limits = limits or Limits.from_env()
    ship, tracks = load_inputs(tracks_dir, ship_name, mapping)
    port = check_port(host, port)
    server = viser.ViserServer(host=host, port=port, label="shipid", verbose=False)
    if port and server.get_port() != port:                 # taken between the check and the bind
        server.stop()
        raise InputError(f"port {port} on {host} is already in use (another dashboard?); choose another port "
                         "with --port")
    dash = Dashboard(server, tracks, ship, limits=limits)
    return server, dash


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(host: str = "127.0.0.1", port: int = 8080, tracks_dir=None, ship_name: str | None = None,
         mapping=None) -> None:
    """Serve the dashboard, print its URL and block until Ctrl-C."""
    server, dash = serve(host, port, tracks_dir, ship_name, mapping)
    try:                                  # `kill` stops it like Ctrl-C (only possible in the main thread)
        signal.signal(signal.SIGTERM, _interrupt)
    except ValueError:
        pass
    actual = server.get_port()
    print(f"shipid dashboard: {len(dash.tracks)} track(s), ship {dash.ship.name}", flush=True)
    for url in _urls(host, actual):
        print(f"  open {url}", flush=True)
    print("  (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("shipid dashboard: stopped", file=sys.stderr)
    finally:
        server.stop()
        dash.close()


if __name__ == "__main__":                                  # python -m shipid.dashboard.app [port]
    main(port=int(sys.argv[1]) if len(sys.argv) > 1 else 8080)
