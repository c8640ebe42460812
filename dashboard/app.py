"""The shipid browser dashboard (viser): one `Session` per connected browser.

``main(host, port, tracks_dir, ship_name)`` is what ``shipid dashboard`` calls; it prints the URL
and blocks until Ctrl-C.  `Dashboard(server, tracks, ship)` can be built in-process (tests,
benchmarks): it registers the connect/disconnect callbacks, and `new_session(gui, scene)` builds
a session on any GUI/scene API (``server.gui``/``server.scene`` work like ``client.gui``/``client.scene``).
"""
from __future__ import annotations

import signal
import socket
import sys
import threading
import time
import traceback

from shipid.engine.errors import InputError
from shipid.engine.io import tracks_in_dir
from shipid.engine.samples import sample_tracks_dir
from shipid.engine.ship import load_ship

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


def freeze_startup_objects() -> None:
    """Move everything alive after start-up (modules, plotly's validators, the tracks) out of the
    cyclic garbage collector's reach: a full collection over them took up to 120 ms, landing in
    random GUI updates."""
    import gc
    gc.collect()
    gc.freeze()


class Dashboard:
    def __init__(self, server, tracks, ship, *, debounce: float = 0.05):
        self._blas = limit_blas_threads()
        if not tracks:
            raise InputError("the dashboard needs at least one track")
        self.server, self.tracks, self.ship = server, list(tracks), ship
        self.debounce = debounce
        self.references = ReferenceCache(ship)       # MMG reference runs: shared, ship-only input
        self.sessions: dict = {}                      # client_id -> Session
        self._lock = threading.Lock()
        freeze_startup_objects()
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)

    def close(self) -> None:
        """Stop the sessions and restore the BLAS thread count (in-process use: tests, benchmarks)."""
        with self._lock:
            sessions, self.sessions = list(self.sessions.values()), {}
        for s in sessions:
            s.close()
        if self._blas is not None:
            self._blas.restore_original_limits()
            self._blas = None

    def new_session(self, gui, scene, client=None) -> Session:
        return Session(gui, scene, self.ship, self.tracks, client=client, references=self.references,
                       debounce=self.debounce)

    def _on_connect(self, client) -> None:
        try:
            s = self.new_session(client.gui, client.scene, client=client)
        except Exception as exc:                                   # noqa: BLE001 - keep the server up
            traceback.print_exc()
            try:
                client.add_notification("Internal error", f"could not start the session: {exc}", color="red")
            except Exception:
                pass
            return
        with self._lock:
            self.sessions[client.client_id] = s

    def _on_disconnect(self, client) -> None:
        with self._lock:
            s = self.sessions.pop(client.client_id, None)
        if s is not None:
            s.close()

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


def serve(host: str = "127.0.0.1", port: int = 8080, tracks_dir=None, ship_name: str | None = None, mapping=None):
    """Start the server (non-blocking); returns (server, dashboard)."""
    import viser
    ship, tracks = load_inputs(tracks_dir, ship_name, mapping)
    server = viser.ViserServer(host=host, port=int(port), label="shipid", verbose=False)
    dash = Dashboard(server, tracks, ship)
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


if __name__ == "__main__":                                  # python -m shipid.dashboard.app [port]
    main(port=int(sys.argv[1]) if len(sys.argv) > 1 else 8080)
