"""Reading an uploaded track in a child process: the server's memory, its GIL and its other
sessions are not at the mercy of one file.

`read_upload(path, ...)` runs the engine loader (shipid CSV or SIMMAN .dat, engine.io.load_track)
and the differentiability check in a process forked from a forkserver that has the engine
imported (~50 ms to start), with a cap on the memory it may add (``RLIMIT_AS``), a lower CPU
priority, and a wall-clock timeout after which it is killed.  The parsed `Track` comes back
pickled; the peak memory of parsing is returned to the system when the child exits.  Where no
forkserver is available the file is read in-process.
"""
from __future__ import annotations

import multiprocessing
import os
import sys
import threading
from dataclasses import replace

from shipid.engine.errors import InputError
from shipid.engine.io import load_track
from shipid.engine.kinematics import track_kinematics
from shipid.engine.track import Track

MB = 1024 * 1024
_ctx = None
_ctx_lock = threading.Lock()


def _context():
    global _ctx
    with _ctx_lock:
        if _ctx is None:
            try:
                ctx = multiprocessing.get_context("forkserver")
                # each child re-imports the main module (multiprocessing's spawn preparation): have
                # the forkserver import it once, so that costs nothing per upload
                main = getattr(sys.modules.get("__main__"), "__spec__", None)
                name = getattr(main, "name", "") or ""
                extra = [name] if name and not name.endswith("__main__") else []
                ctx.set_forkserver_preload([__name__] + extra)
            except ValueError:                                     # pragma: no cover - no forkserver
                ctx = False
            _ctx = ctx
        return _ctx


def parse(path: str, h: float, rudder_sign: str, max_rows: int, scale: float | None = None) -> Track:
    """Load and check one uploaded file (in whatever process runs this).  scale: the model scale of
    a shipid CSV that came without its sidecar (a sidecar, or a SIMMAN file, says its own)."""
    from shipid.engine.io.shipid_csv import sidecar_path
    tr = load_track(path)
    csv = str(path).lower().endswith(".csv")
    if scale is not None and csv and not sidecar_path(path).exists() and tr.meta.scale != float(scale):
        tr = Track(tr.data, replace(tr.meta, scale=float(scale)))
    if len(tr.data) > max_rows:
        raise InputError(f"{len(tr.data)} rows; the dashboard takes at most {max_rows} rows per track")
    if rudder_sign == "port" and tr.meta.rudder_sign == "starboard" and csv and not sidecar_path(path).exists():
        df = tr.data.copy()
        df["delta_rad"] = -df["delta_rad"]
        tr = Track(df, replace(tr.meta, rudder_sign="port"))
    track_kinematics(tr, h)                            # enough samples to differentiate?
    return tr


def _vm_size() -> int:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _child(conn, path, h, rudder_sign, max_rows, memory, scale=None) -> None:
    try:
        os.nice(10)
    except OSError:
        pass
    try:
        import resource
        if memory and _vm_size():
            limit = _vm_size() + int(memory)
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    except (ImportError, ValueError, OSError):
        pass
    try:
        out = ("ok", parse(path, h, rudder_sign, max_rows, scale))
    except InputError as e:
        out = ("input", str(e))
    except MemoryError:
        out = ("input", f"reading it needs more than {memory / MB:.0f} MB of memory")
    except Exception as e:                                         # noqa: BLE001 - reported to the parent
        out = ("error", f"{type(e).__name__}: {e}")
    try:
        conn.send(out)
    except MemoryError:
        conn.send(("input", f"the track is too large to hand over ({memory / MB:.0f} MB limit)"))
    conn.close()


def read_upload(path, h: float, rudder_sign: str = "starboard", *, timeout: float = 120.0,
                memory: int = 2048 * MB, max_rows: int = 500_000, scale: float | None = None) -> Track:
    """The track in the uploaded file at `path`; InputError for anything wrong with it
    (including taking longer than `timeout` seconds or more than `memory` bytes to read)."""
    ctx = _context()
    if not ctx:                                                    # pragma: no cover
        return parse(str(path), h, rudder_sign, max_rows, scale)
    recv, send = ctx.Pipe(duplex=False)
    p = ctx.Process(target=_child, args=(send, str(path), float(h), rudder_sign, int(max_rows), int(memory),
                                         None if scale is None else float(scale)),
                    name="shipid-upload-reader", daemon=True)
    started = False
    try:
        p.start()
        started = True
        send.close()
        if not recv.poll(timeout):
            raise InputError(f"reading it took longer than {timeout:g} s; stopped")
        try:
            kind, value = recv.recv()
        except (EOFError, OSError):
            p.join(5.0)
            raise InputError(f"the reader stopped without an answer (exit code {p.exitcode}); "
                             "the file may be too large") from None
    finally:
        recv.close()
        if started:
            if p.is_alive():
                p.kill()
            p.join(5.0)
            try:
                p.close()
            except ValueError:                                     # pragma: no cover - still running
                pass
        else:
            send.close()
    if kind == "ok":
        return value
    if kind == "input":
        raise InputError(value)
    raise RuntimeError(value)
