"""Hostile clients against a real dashboard server, through viser 1.1's own websocket protocol.

`Client` speaks the protocol like the browser does (viser/client/src/WebsocketClientWorker.ts):
it connects with the ``viser-v<version>`` subprotocol, sends msgpack messages (a camera message
first, which makes the server build the session; then ``GuiUpdateMessage`` /
``FileTransferStartUpload`` / ``FileTransferPart`` as crafted as we like) and decodes the server's
frames (zstd-compressed msgpack, infra/_infra.py `_message_producer`) to learn the controls' ids
and see the notifications and value resets sent back.

Checked: every control rejects out-of-range, NaN, inf, wrong-type and huge values (and updates of
anything but the value) with a notification, keeps its value and stays usable, with bounded
memory; the contour slider flood of the probe; uploads capped while their parts arrive; the
session cap; a closed session's memory, thread and temporary files released; a busy port is an
InputError; an upload being read does not hold up another session.
"""
from __future__ import annotations

import asyncio
import gc
import math
import socket
import threading
import time
import weakref
from pathlib import Path

import numpy as np
import pytest

viser = pytest.importorskip("viser")
websockets = pytest.importorskip("websockets")
msgspec = pytest.importorskip("msgspec")
zstandard = pytest.importorskip("zstandard")

from shipid.dashboard import app as app_mod  # noqa: E402 - after the importorskips
from shipid.dashboard import scene as S  # noqa: E402 - after the importorskips
from shipid.dashboard.app import Dashboard, load_inputs  # noqa: E402 - after the importorskips
from shipid.dashboard.controls import track_label  # noqa: E402 - after the importorskips
from shipid.dashboard.guard import Limits  # noqa: E402 - after the importorskips
from shipid.engine.errors import InputError  # noqa: E402 - after the importorskips
from shipid.engine.io import write_track  # noqa: E402 - after the importorskips
from shipid.engine.regression.terms import display_name  # noqa: E402 - after the importorskips

MB = 1024 * 1024
CAMERA = {"type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [0.0, 0.0, 5000.0],
          "fov": 0.4, "near": 0.1, "far": 1e6, "image_height": 900, "image_width": 1400,
          "look_at": [0.0, 0.0, 0.0], "up_direction": [0.0, 0.0, 1.0]}
INPUTS = {"GuiSliderMessage": "number", "GuiNumberMessage": "number", "GuiCheckboxMessage": "checkbox",
          "GuiDropdownMessage": "choice", "GuiButtonGroupMessage": "choice", "GuiButtonMessage": "button",
          "GuiUploadButtonMessage": "upload", "GuiProgressBarMessage": "other", "GuiTextMessage": "text"}
HUGE = "x" * 1_000_000
BAD = {   # beyond these, numbers also get values just outside their own min / max
    "number": [math.nan, math.inf, -math.inf, 1e308, -1e308, 2 ** 63 - 1, -2 ** 63, "10", True, None, [1.0],
               {"v": 1}, HUGE, b"\x00" * 1000],
    "checkbox": ["true", 1, 0, None, math.nan, [True], {"v": True}, HUGE, 2 ** 63 - 1],
    "choice": ["not an option", "", 5, None, True, math.nan, ["lar35"], {"v": 1}, HUGE],
    "button": [False, "click", 5, None, math.nan, [True], HUGE],
    "upload": [{"name": "a.csv", "content": b"t_s\n0\n"}, "a.csv", True, None, b"x" * 1000],
    "other": [1e9, math.nan, "x"],
    "text": [5, None, HUGE],
}
EXTRA = [{"value": 1, "max": 1e12}, {"disabled": False}, {"min": -1e300}, {}]   # not just a value


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_mb() -> float:
    return _status("VmRSS")


def _status(key: str) -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) / 1024
    raise KeyError(key)


def reset_peak() -> None:
    """Reset VmHWM (the peak RSS) to the current RSS (Linux clear_refs)."""
    Path("/proc/self/clear_refs").write_text("5")


def decode(frame: bytes) -> list:
    n_inner, n_comp = int.from_bytes(frame[:8], "little"), int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16:16 + n_comp], max_output_size=n_inner)
    return msgspec.msgpack.decode(inner)["messages"]


class Client:
    """A browser stand-in speaking viser's websocket protocol (see module docstring)."""

    def __init__(self, port: int):
        self.url = f"ws://127.0.0.1:{port}"
        self.controls: dict = {}      # uuid -> creation message
        self.notes: list = []         # (title, body) of NotificationShowMessage
        self.updates: list = []       # (uuid, updates) of GuiUpdateMessage from the server
        self.acks: list = []
        self.removed: list = []

    async def __aenter__(self):
        self.ws = await websockets.connect(self.url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None,
                                           ping_interval=None)
        self.reader = asyncio.create_task(self._read())
        await self.send(CAMERA)
        return self

    async def __aexit__(self, *exc):
        self.reader.cancel()
        await self.ws.close()

    async def _read(self):
        try:
            async for frame in self.ws:
                for m in decode(frame):
                    t = m.get("type")
                    if t in INPUTS:
                        self.controls[m["uuid"]] = m
                    elif t == "GuiRemoveMessage":
                        self.controls.pop(m["uuid"], None)
                    elif t == "NotificationShowMessage":
                        self.notes.append((m["props"]["title"], m["props"]["body"]))
                    elif t == "GuiUpdateMessage":
                        self.updates.append((m["uuid"], m["updates"]))
                        ctl = self.controls.get(m["uuid"])
                        if ctl is not None:                      # props (a slider's max, ...) change too
                            for k, v in m["updates"].items():
                                if k == "value":
                                    ctl["value"] = v
                                else:
                                    ctl.setdefault("props", {})[k] = v
                    elif t == "FileTransferPartAck":
                        self.acks.append(m)
                    elif t == "RemoveNotificationMessage":
                        self.removed.append(m["uuid"])
        except websockets.ConnectionClosed:
            pass

    async def send(self, msg: dict):
        await self.ws.send(msgspec.msgpack.encode(msg))

    async def update(self, uuid: str, updates):
        await self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": updates})

    def uuid(self, label: str) -> str:
        return next(u for u, m in self.controls.items() if m.get("props", {}).get("label") == label)

    def label(self, uuid: str) -> str:
        return self.controls[uuid].get("props", {}).get("label") or "control"

    async def until(self, pred, timeout: float = 30.0, what: str = ""):
        end = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > end:
                raise AssertionError(f"timed out waiting for {what or pred}")
            await asyncio.sleep(0.02)


@pytest.fixture(scope="module")
def inputs():
    return load_inputs(None, "kvlcc2")


@pytest.fixture
def served(inputs):
    """A fresh server + dashboard per test (port, dashboard); small limits so the caps are cheap to hit."""
    ship, tracks = inputs
    port = free_port()
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    # (a notice per control is checked: ~150 controls with the hand-tuning sliders, more than the
    # default burst of 100 rejection notices per 10 s, which bounds a flood, not this test)
    dash = Dashboard(server, tracks, ship, limits=Limits(max_sessions=3, max_upload_bytes=1 * MB, notify_burst=400))
    yield port, dash
    dash.close()
    server.stop()


async def session_of(dash, client: Client, n: int = 1):
    """The session of the n-th client (connection order), once its first fit is on the wire."""
    await client.until(lambda: len(dash.sessions) >= n, what="session")
    s = list(dash.sessions.values())[n - 1]
    assert await asyncio.to_thread(s.wait_idle, 60)
    await client.until(lambda: any(m.get("props", {}).get("label") == "8 largest only"
                                   for m in client.controls.values()), what="the whole GUI")
    return s


def handles_of(session) -> dict:
    return dict(session.client.gui._gui_input_handle_from_uuid)


def test_every_control_rejects_hostile_values(served):
    port, dash = served

    async def scenario():
        async with Client(port) as c:
            s = await session_of(dash, c)
            handles = handles_of(s)
            assert set(handles) <= set(c.controls), "a control the client never saw"
            # 'Ridge k' is disabled while 'Ridge auto' is on: switch it on (a valid value) to test its bounds
            await c.update(c.uuid("Ridge auto"), {"value": False})
            await c.until(lambda: s.settings.ridge == 0.0, what="ridge on")
            assert await asyncio.to_thread(s.wait_idle, 30)
            before = {u: h.value for u, h in handles.items()}
            settings = s.settings
            rss0 = rss_mb()
            reset_peak()
            n_updates = len(c.updates)
            sent: dict = {}
            for uuid, msg in c.controls.items():
                kind = INPUTS[msg["type"]]
                bad = list(BAD[kind])
                if kind == "number":
                    p = msg["props"]
                    lo, hi, step = p.get("min"), p.get("max"), p.get("step") or 1.0
                    bad += [v for v in ((lo - 10 * step - 1) if lo is not None else None,
                                        (hi + 10 * step + 1) if hi is not None else None) if v is not None]
                    if p["label"] == "Contours (s)":
                        bad += [1e-6, 0.0, -10.0]
                for v in bad:
                    await c.update(uuid, {"value": v})
                for extra in EXTRA:
                    await c.update(uuid, extra)
                sent[uuid] = len(bad) + len(EXTRA)
            labels = {c.label(u) for u in sent}
            await c.until(lambda: {b.split(":")[0] for t, b in c.notes if t == "Value rejected"} >= labels,
                          timeout=60, what="a rejection notice for every control")
            assert await asyncio.to_thread(s.wait_idle, 30)
            peak = _status("VmHWM")
            for uuid, h in handles.items():                        # nothing reached the state
                assert h.value == before[uuid], c.label(uuid)
                assert s.rejections.count.get(c.label(uuid), 0) >= sent[uuid], c.label(uuid)
            assert s.settings == settings and s.view["interval"] == 90.0
            assert not [b for t, b in c.notes if t == "Internal error"]
            # the client was sent its last good values back
            reset_to = {u for u, upd in c.updates[n_updates:] if "value" in upd}
            kinds = {u: INPUTS[m["type"]] for u, m in c.controls.items()}
            assert {u for u in handles if kinds[u] in ("number", "checkbox", "choice")} <= reset_to
            assert peak - rss0 < 200, f"peak RSS grew by {peak - rss0:.0f} MB"
            # and everything still works: a valid value goes through
            await c.update(c.uuid("Contours (s)"), {"value": 50})
            T = float(s.result.reference.data["t_s"].iloc[-1])
            await c.until(lambda: s.view["interval"] == 50.0 and len(s.plan.contours[0]) == int(T // 50) + 1,
                          what="valid interval drawn")
            await c.update(c.uuid(display_name("Xuu", "unicode")), {"value": False})
            await c.until(lambda: "Xuu" not in s.settings.terms, what="valid checkbox")
            assert await asyncio.to_thread(s.wait_idle, 30)
            assert "Xuu" not in s.result.fit.names
    asyncio.run(scenario())


def test_contour_flood_is_bounded(served):
    """The probe: "Contours (s)" = 1e-6 (GUI minimum 10) took the server to 11.6 GB in 30 s."""
    port, dash = served

    async def scenario():
        async with Client(port) as c:
            s = await session_of(dash, c)
            n0 = len(s.plan.contours[0])
            rss0 = rss_mb()
            reset_peak()
            u = c.uuid("Contours (s)")
            t0 = time.monotonic()
            for k in range(1000):
                await c.update(u, {"value": (1e-6, math.nan, -math.inf, 1e-300)[k % 4]})
            await c.until(lambda: s.rejections.count.get("Contours (s)", 0) >= 1000, what="all rejected")
            assert time.monotonic() - t0 < 20
            assert _status("VmHWM") - rss0 < 200
            assert len(s.plan.contours[0]) == n0 and s.view["interval"] == 90.0
            # the notice is sent while the server still works through the flood: wait for it to arrive
            await c.until(lambda: any(t == "Value rejected" for t, _ in c.notes), what="a rejection notice")
            notes = [b for t, b in c.notes if t == "Value rejected"]
            assert 1 <= len(notes) <= 20                         # rate-limited, not one per message
    asyncio.run(scenario())


def test_sizes_are_capped_before_allocation(inputs):
    """Second line of defence if a value got past the checks: the plan-view sizes are bounded."""
    ship, tracks = inputs
    df = tracks[0].data
    t0 = time.perf_counter()
    for iv in (1e-6, 1e-300, 5e-324):
        assert len(S.contour_polygons(df, ship.L, 58.0, iv)) == S.MAX_CONTOURS
    for iv in (math.nan, math.inf, -math.inf, 0.0, -1.0, None, "ten", [10.0]):
        assert S.contour_polygons(df, ship.L, 58.0, iv) == []
    assert time.perf_counter() - t0 < 2.0
    bad = df.copy()
    bad.loc[bad.index[5], "x_m"] = math.inf
    bad.loc[bad.index[6], "y_m"] = math.nan
    assert all(math.isfinite(v) for v in S.bounds([bad], cap_df=bad))


def test_in_process_values_are_checked_too(served):
    """The callback layer (guard.bind) checks values set in-process, without the websocket hook."""
    port, dash = served
    s = dash.new_session(dash.server.gui, dash.server.scene)
    try:
        assert s.wait_idle(60)
        c = s.controls
        for v in (1e-6, math.nan, math.inf, 1e9):
            c.interval.value = v
            assert c.interval.value == 90.0 and s.plan.interval == 90.0
        c.rank["X"].value = 99
        assert c.rank["X"].value == 9
        c.thr["N"].value = -3.3                                  # off the 0.5 grid: snapped
        assert c.thr["N"].value == -3.5 and dict(s.settings.log_rcond)["N"] == -3.5
        assert s.rejections.count["Contours (s)"] == 4 and s.rejections.count["rank X"] == 1
        assert any(t == "Value rejected" and "Contours (s)" in b for t, b in s.notifications)
    finally:
        s.close()


def test_uploads_are_capped_while_receiving(served, tmp_path):
    port, dash = served                                          # limit: 1 MB

    async def scenario():
        async with Client(port) as c:
            s = await session_of(dash, c)
            states = s.client.gui._current_file_upload_states
            up = c.uuid("Upload track (CSV or SIMMAN .dat)")
            rss0 = rss_mb()
            reset_peak()

            def start(tid, size, parts, name="big.csv"):
                return c.send({"type": "FileTransferStartUpload", "source_component_uuid": up, "transfer_uuid": tid,
                               "filename": name, "mime_type": "text/csv", "part_count": parts, "size_bytes": size})

            def part(tid, i, data):
                return c.send({"type": "FileTransferPart", "source_component_uuid": up, "transfer_uuid": tid,
                               "part_index": i, "content": data})

            chunk = b"0,1,2,3,4,5\n" * (512 * 1024 // 12)
            # 1. announced 200 MB: refused at the start, its parts dropped unbuffered
            await start("t-big", 200 * MB, 400)
            await c.until(lambda: any("200.0 MB is over the 1 MB limit" in b for _, b in c.notes), what="size refusal")
            for i in range(40):
                await part("t-big", i, chunk)
            assert any(a["transfer_uuid"] == "t-big" for a in c.acks) and "upload-t-big" in c.removed
            # 2. announced 600 kB, sends more: aborted as the bytes arrive
            await start("t-liar", 600_000, 2)
            for i in range(3):
                await part("t-liar", i, chunk)
            await c.until(lambda: any("more data than the upload announced" in b for _, b in c.notes), what="abort")
            # 3. absurd part count; 4. a second transfer while one is in flight
            await start("t-parts", 1000, 10 ** 9)
            await c.until(lambda: any("1000000000 parts" in b for _, b in c.notes), what="part-count refusal")
            await start("t-a", 700_000, 2)
            await part("t-a", 0, chunk)
            await start("t-b", 1000, 1, name="other.csv")
            await c.until(lambda: any("another upload" in b for _, b in c.notes), what="one at a time")
            await asyncio.sleep(0.3)
            assert set(states) == {"t-a"}                         # nothing else buffered
            assert _status("VmHWM") - rss0 < 200
            await part("t-a", 1, chunk)                           # over its 700 kB: aborted, freed
            await c.until(lambda: not states, what="t-a aborted")
            # 5. a real track in 64 kB parts is read and added
            tr = s.tracks["zigzag_10_10_port"]
            data = write_track(tr, tmp_path / "trial.csv").read_bytes()
            assert len(data) < MB
            await start("t-ok", len(data), math.ceil(len(data) / 65536), name="trial.csv")
            for i in range(math.ceil(len(data) / 65536)):
                await part("t-ok", i, data[i * 65536:(i + 1) * 65536])
            await c.until(lambda: any(t == "Track loaded" and b.startswith("trial:") for t, b in c.notes), timeout=60,
                          what="track loaded")
            assert "trial" in s.tracks and s.tracks["trial"].meta.source == "upload trial.csv"
            await c.until(lambda: any(m.get("props", {}).get("label") == "trial" for m in c.controls.values()),
                          what="its checkbox")
            assert not states and dash._upload_budget.used == 0  # every byte accounted for
            # the in-process path refuses an oversize file without reading it
            assert s.add_upload("huge.csv", b"0" * (MB + 1)) is None
            assert "over the 1 MB limit" in s.notifications[-1][1]
    asyncio.run(scenario())


def test_session_cap(served):
    port, dash = served                                          # at most 3 sessions

    async def scenario():
        clients = [Client(port) for _ in range(4)]
        for cl in clients[:3]:
            await cl.__aenter__()
        await clients[0].until(lambda: len(dash.sessions) == 3, what="3 sessions")
        await clients[3].__aenter__()
        await clients[3].until(lambda: any(t == "Server full" for t, _ in clients[3].notes), what="server full")
        assert len(dash.sessions) == 3 and dash.refused == 1
        await clients[0].__aexit__()
        await clients[0].until(lambda: len(dash.sessions) == 2, what="a session closed")
        async with Client(port) as again:
            await again.until(lambda: len(dash.sessions) == 3, what="a free slot used")
            assert not any(t == "Server full" for t, _ in again.notes)
        for cl in clients[1:]:
            await cl.__aexit__()
    asyncio.run(scenario())


def test_closed_session_releases_memory_thread_and_files(served, tmp_path):
    port, dash = served

    async def scenario():
        async with Client(port) as c:
            s = await session_of(dash, c)
            tr = s.tracks["zigzag_10_10_port"]
            name = await asyncio.to_thread(s.add_upload, "mine.csv", write_track(tr, tmp_path / "mine.csv").read_bytes())
            assert name == "mine" and s._tmp is not None and s._tmp.is_dir() and s._tmp.parent == dash.tmp
            worker, tmp = s._worker, s._tmp
            ref = weakref.ref(s)
            del s
        await asyncio.sleep(0.1)
        end = time.monotonic() + 15
        while (dash.sessions or worker.is_alive()) and time.monotonic() < end:
            await asyncio.sleep(0.05)
        return ref, worker, tmp

    ref, worker, tmp = asyncio.run(scenario())
    assert not dash.sessions and not worker.is_alive() and not tmp.exists()
    for _ in range(50):
        gc.collect()
        if ref() is None:
            break
        time.sleep(0.1)
    assert ref() is None, f"the closed session is still referenced by {[type(r).__name__ for r in gc.get_referrers(ref())]}"
    root = dash.tmp
    dash.close()
    assert not root.exists()


def test_memory_returns_after_clients_leave(served):
    """Cycles of clients that connect, interact and leave: the server's RSS comes back to within
    10 % of its level with one client."""
    port, dash = served
    dash.limits = Limits(max_sessions=8, max_upload_bytes=1 * MB)

    async def interact(c, s):
        for label, value in ((display_name("Xuu", "unicode"), False), ("h (s)", 2.0), ("Predict", "Zig-zag 10°/10° starboard"),
                             (track_label("zigzag_20_20_port"), True), ("Contours (s)", 30)):
            await c.update(c.uuid(label), {"value": value})
            await asyncio.sleep(0.1)
        assert await asyncio.to_thread(s.wait_idle, 60)
        await asyncio.to_thread(s.export, "html")

    async def scenario():
        async with Client(port) as c:
            s = await session_of(dash, c)
            await interact(c, s)
            await asyncio.sleep(2.0)
            one = rss_mb()
        levels = []
        for cycle in range(3):
            clients = [Client(port) for _ in range(6)]
            for k, cl in enumerate(clients):
                await cl.__aenter__()
            await clients[0].until(lambda: len(dash.sessions) == 6, timeout=60, what="6 sessions")
            for cl, s in zip(clients, list(dash.sessions.values())):
                await cl.until(lambda: "8 largest only" in {m.get("props", {}).get("label")
                                                              for m in cl.controls.values()}, what="GUI")
                await interact(cl, s)
            busy = rss_mb()
            for cl in clients:
                await cl.__aexit__()
            await clients[0].until(lambda: not dash.sessions, what="all closed")
            await asyncio.sleep(3.0)                              # the reclaim runs 1 s after the last leaves
            levels.append((busy, rss_mb()))
        return one, levels

    one, levels = asyncio.run(scenario())
    print(f"RSS one client {one:.0f} MB; (6 clients, after they left) per cycle: "
          + ", ".join(f"({b:.0f}, {a:.0f})" for b, a in levels))
    after = levels[-1][1]
    assert after <= 1.10 * one, f"one client {one:.0f} MB; (busy, after) per cycle {levels}"


def test_busy_port_is_an_input_error():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(InputError, match=f"port {port} .*in use"):
            app_mod.serve("127.0.0.1", port)
        with pytest.raises(InputError, match=f"port {port} "):
            app_mod.main("127.0.0.1", port)
    with pytest.raises(InputError, match="0..65535"):
        app_mod.check_port("127.0.0.1", 70000)
    with pytest.raises(InputError, match="number"):
        app_mod.check_port("127.0.0.1", "eighty")


def test_limits_from_environment():
    lim = Limits.from_env({"SHIPID_DASHBOARD_MAX_SESSIONS": "4", "SHIPID_DASHBOARD_MAX_UPLOAD_MB": "2.5"})
    assert lim.max_sessions == 4 and lim.max_upload_bytes == int(2.5 * MB)
    assert Limits.from_env({}) == Limits()
    with pytest.raises(InputError, match="SHIPID_DASHBOARD_MAX_SESSIONS"):
        Limits.from_env({"SHIPID_DASHBOARD_MAX_SESSIONS": "many"})
    with pytest.raises(InputError, match="> 0"):
        Limits.from_env({"SHIPID_DASHBOARD_MAX_UPLOAD_MB": "0"})


def test_an_upload_being_read_does_not_hold_up_another_session(served, tmp_path):
    """Session A uploads a large file (read in a child process); session B's GUI changes are
    handled and refitted meanwhile, as fast as without the upload."""
    port, dash = served
    dash.limits = Limits(max_upload_bytes=60 * MB)
    tracks = dash.tracks
    src = write_track(tracks[0], tmp_path / "one.csv").read_text().splitlines()
    header, rows = src[0], src[1:]
    T = float(tracks[0].data["t_s"].iloc[-1]) + 1.0
    body = []
    for k in range(120):                                         # ~25-30 MB of track
        for r in rows:
            t, rest = r.split(",", 1)
            body.append(f"{float(t) + k * T:.1f},{rest}")
    big = (header + "\n" + "\n".join(body) + "\n").encode()
    assert len(big) > 10 * MB
    a = dash.new_session(dash.server.gui, dash.server.scene)
    b = dash.new_session(dash.server.gui, dash.server.scene)
    try:
        assert a.wait_idle(60) and b.wait_idle(60)

        def changes(values):
            lat = []
            for h in values:
                t0 = time.perf_counter()
                b.controls.h.value = h
                assert b.wait_idle(30)
                lat.append(time.perf_counter() - t0)
            return lat

        alone = changes((1.1, 1.2, 1.3, 1.4))
        done = threading.Event()
        out = {}

        def upload():
            out["name"] = a.add_upload("long.csv", big)
            done.set()
        t = threading.Thread(target=upload)
        t.start()
        time.sleep(0.3)
        during = []
        k = 0
        while not done.is_set() and k < 12:
            during += changes((1.5 + 0.05 * k,))
            k += 1
        t.join(120)
        assert out["name"] == "long", a.notifications[-3:]
        assert during, "the upload finished before B changed anything"
        med_alone, med_during = float(np.median(alone)), float(np.median(during))
        print(f"B's change -> refit: alone {[round(x, 3) for x in alone]} s, during A's upload "
              f"{[round(x, 3) for x in during]} s")
        assert med_during < max(0.6, 3 * med_alone), (alone, during)
    finally:
        a.close()
        b.close()
