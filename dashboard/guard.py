"""Server-side checks of everything a browser sends: GUI values, uploads, the number of sessions.

viser sets a widget's value to whatever the websocket message says (a slider's min/max/step are
only enforced by the browser's widget), so one crafted message could set "Contours (s)" to 1e-6.
Two layers, one rule (`check_value`), derived from the widget itself (type, min/max/step,
options, disabled), so every control is covered without per-callback code:

* `ClientGuard` sits in front of viser's handlers on the client's websocket connection: a
  `GuiUpdateMessage` whose value is out of range or of the wrong type is dropped before viser
  stores it, with a notification, and the client is sent its last good value back (not while a
  number is being typed, see `_typing`); upload transfers are counted as their parts arrive and
  aborted beyond `Limits.max_upload_bytes`, and refused at their start when announced larger.
* `bind` wraps every on_update / on_click callback of the dashboard: the value is checked again
  (in-process use sets ``handle.value`` directly, and it is the fallback if viser's handler
  changes); a rejected value is replaced by the last good one and never reaches the callback.

`Limits` holds the caps; ``Limits.from_env()`` reads ``SHIPID_DASHBOARD_*`` variables (the
``shipid dashboard`` command has no flags for them).
"""
from __future__ import annotations

import dataclasses
import math
import os
import sys
import threading
import time
import traceback

from shipid.engine.errors import InputError

MB = 1024 * 1024
UPLOAD_PART_MIN = 1024          # bytes: a transfer may not announce more parts than size / this


@dataclasses.dataclass(frozen=True)
class Limits:
    """Caps on what clients can make the server hold or do."""
    max_sessions: int = 16               # concurrent browser sessions
    max_upload_bytes: int = 50 * MB      # one uploaded file
    upload_timeout: float = 120.0        # s to read and check one upload (in a child process)
    upload_memory: int = 2048 * MB       # address space the upload reader may add
    upload_rows: int = 500_000           # rows of one uploaded track (a 700k-row fit peaks at +0.7 GB)
    max_text: int = 1000                 # characters of a text value
    notify_every: float = 2.0            # s between two rejection notifications for one control
    notify_burst: int = 100              # rejection notifications per session and 10 s

    ENV = {"max_sessions": ("SHIPID_DASHBOARD_MAX_SESSIONS", int),
           "max_upload_bytes": ("SHIPID_DASHBOARD_MAX_UPLOAD_MB", lambda s: int(float(s) * MB)),
           "upload_timeout": ("SHIPID_DASHBOARD_UPLOAD_TIMEOUT_S", float),
           "upload_rows": ("SHIPID_DASHBOARD_UPLOAD_ROWS", int),
           "upload_memory": ("SHIPID_DASHBOARD_UPLOAD_MEMORY_MB", lambda s: int(float(s) * MB))}

    @classmethod
    def from_env(cls, environ=None, **overrides) -> "Limits":
        env = os.environ if environ is None else environ
        kw = {}
        for field, (var, conv) in cls.ENV.items():
            if env.get(var, "").strip():
                try:
                    kw[field] = conv(env[var])
                except ValueError:
                    raise InputError(f"{var}={env[var]!r} is not a number") from None
                if kw[field] <= 0:
                    raise InputError(f"{var} must be > 0, got {env[var]!r}")
        kw.update(overrides)
        return cls(**kw)


class Budget:
    """Bytes of uploads being received by all sessions together (thread-safe)."""

    def __init__(self, capacity: int):
        self.capacity, self.used = int(capacity), 0
        self._lock = threading.Lock()

    def take(self, n: int) -> bool:
        with self._lock:
            if self.used + n > self.capacity:
                return False
            self.used += n
            return True

    def give(self, n: int) -> None:
        with self._lock:
            self.used = max(0, self.used - n)


class Rejected(Exception):
    """A value a client sent that the control does not accept."""


def _short(v, n: int = 40) -> str:
    r = repr(v) if not isinstance(v, (bytes, bytearray)) else f"<{len(v)} bytes>"
    return r if len(r) <= n else r[: n - 1] + "…"


def _kind(handle) -> str:
    from viser import _gui_handles as H
    for cls, name in ((H.GuiCheckboxHandle, "checkbox"), (H.GuiSliderHandle, "number"),
                      (H.GuiNumberHandle, "number"), (H.GuiDropdownHandle, "choice"),
                      (H.GuiButtonGroupHandle, "choice"), (H.GuiTextHandle, "text"),
                      (H.GuiButtonHandle, "button"), (H.GuiUploadButtonHandle, "upload")):
        if isinstance(handle, cls):
            return name
    return "other"


def check_value(handle, value, limits: Limits | None = None):
    """The value `handle` accepts for `value` (numbers snapped to the step grid); raises Rejected."""
    limits = limits or Limits()
    kind = _kind(handle)
    if getattr(handle, "disabled", False):
        raise Rejected("the control is disabled")
    if kind == "checkbox":
        if type(value) is not bool:
            raise Rejected(f"expected true/false, got {_short(value)}")
        return value
    if kind == "button":
        if value is not True:
            raise Rejected(f"a button click sends true, got {_short(value)}")
        return value
    if kind == "choice":
        if not isinstance(value, str) or len(value) > limits.max_text:
            raise Rejected(f"expected one of its options, got {_short(value)}")
        if value not in tuple(handle.options):
            raise Rejected(f"{_short(value)} is not one of its options")
        return value
    if kind == "text":
        if not isinstance(value, str):
            raise Rejected(f"expected text, got {_short(value)}")
        if len(value) > limits.max_text:
            raise Rejected(f"text longer than {limits.max_text} characters")
        return value
    if kind == "number":
        if type(value) not in (int, float):
            raise Rejected(f"expected a number, got {_short(value)}")
        v = float(value)
        if not math.isfinite(v):
            raise Rejected(f"{_short(value)} is not a finite number")
        lo, hi = handle.min, handle.max
        tol = 1e-9 * max(1.0, abs(v))
        if lo is not None and v < float(lo) - tol or hi is not None and v > float(hi) + tol:
            rng = f"{'-∞' if lo is None else f'{float(lo):g}'} … {'∞' if hi is None else f'{float(hi):g}'}"
            raise Rejected(f"{v:g} is outside {rng}")
        step = float(handle.step or 0.0)
        if step > 0 and math.isfinite(step):
            base = float(lo) if lo is not None else 0.0
            v = base + round((v - base) / step) * step
            v = round(v, int(getattr(handle, "precision", 0) or 0) + 2)
        if lo is not None:
            v = max(v, float(lo))
        if hi is not None:
            v = min(v, float(hi))
        return int(round(v)) if type(handle.value) is int else v
    if kind == "upload":
        from viser._gui_handles import UploadedFile
        if not isinstance(value, UploadedFile) or not isinstance(value.content, bytes):
            raise Rejected("files arrive through an upload, not as a value")
        if len(value.content) > limits.max_upload_bytes:
            raise Rejected(f"{value.name}: {len(value.content) / MB:.1f} MB is over the "
                           f"{limits.max_upload_bytes / MB:g} MB limit")
        return value
    raise Rejected("this control takes no input")


class Notifier:
    """Rejection notifications, rate-limited per control and per session (a client sending
    thousands of bad values gets a bounded number of notifications)."""

    def __init__(self, session, limits: Limits):
        self.s, self.limits = session, limits
        self._last: dict = {}
        self._window: list = []
        self._lock = threading.Lock()
        self.count: dict = {}             # control label -> rejected values (tests, logs)
        self._pending: dict = {}          # control label -> Timer of a deferred (typing) notice

    TYPING_PAUSE = 1.5                    # s: a typed out-of-range number is reported only if it stays

    def reject(self, handle, reason: str, defer: bool = False) -> None:
        """Count a rejected value and notify (rate-limited).  ``defer``: a number being typed (``0``
        on the way to ``0.5``) is reported only if no other value of the control follows within
        `TYPING_PAUSE` -- the typist paused or left the field with it."""
        label = str(getattr(handle, "label", None) or "control")
        if defer:
            with self._lock:
                self.count[label] = self.count.get(label, 0) + 1
                old = self._pending.pop(label, None)
                timer = threading.Timer(self.TYPING_PAUSE, self._deferred, (handle, label, reason))
                timer.daemon = True
                self._pending[label] = timer
            if old is not None:
                old.cancel()
            timer.start()
            return
        self._notify(handle, label, reason)

    def settled(self, handle) -> None:
        """A valid value of the control arrived: drop its pending (typing) notice."""
        label = str(getattr(handle, "label", None) or "control")
        with self._lock:
            old = self._pending.pop(label, None)
        if old is not None:
            old.cancel()

    def _deferred(self, handle, label: str, reason: str) -> None:
        with self._lock:
            if self._pending.get(label) is None:
                return
            self._pending.pop(label, None)
        if not getattr(self.s, "closed", False):
            self._notify(handle, label, reason, count=False)

    def _notify(self, handle, label: str, reason: str, count: bool = True) -> None:
        now = time.monotonic()
        with self._lock:
            if count:
                self.count[label] = self.count.get(label, 0) + 1
            if now - self._last.get(label, -1e9) < self.limits.notify_every:
                return
            self._window = [t for t in self._window if now - t < 10.0]
            if len(self._window) >= self.limits.notify_burst:
                return
            self._last[label] = now
            self._window.append(now)
        self.s.notify("Value rejected", f"{label}: {reason}. Kept the previous value.", color="red",
                      seconds=8.0)


def bind(handle, fn, session, quiet, *, click: bool = False, limits: Limits | None = None):
    """Register `fn(event)` as the on_update (``click``: on_click) callback of `handle`, behind the
    checks: programmatic updates (``quiet``) are skipped, a value `check_value` rejects is replaced
    by the last good one with a notification, and an exception becomes a notification."""
    limits = limits or getattr(session, "limits", None) or Limits()
    kind = _kind(handle)
    keeps = kind not in ("button", "upload") and not click        # a value worth restoring
    good = [handle.value if keeps else None]

    def wrapped(event=None):
        if quiet.on:
            if keeps:
                good[0] = handle.value
            return
        try:
            value = True if kind == "button" else handle.value
            try:
                ok = check_value(handle, value, limits)
            except Rejected as r:
                if keeps:
                    with quiet:
                        try:
                            handle.value = good[0]
                        except Exception:                          # noqa: BLE001 - best effort
                            pass
                session.rejections.reject(handle, str(r))
                return
            if keeps:
                if ok != value or type(ok) is not type(value):
                    with quiet:
                        handle.value = ok
                good[0] = ok
            fn(event)
        except Exception as exc:   # noqa: BLE001 - a callback must never raise into viser
            session.report_error(exc, traceback.format_exc())

    register = handle.on_click if click else handle.on_upload if kind == "upload" else handle.on_update
    register(wrapped)
    return wrapped


def _typing(handle, updates) -> bool:
    """A finite number out of range in a typed number field: the person may be half-way through
    typing (``0`` on the way to ``0.05``), so the field is not reset under their fingers; it
    clamps itself to min..max when it loses focus, and the server keeps the last good value."""
    from viser._gui_handles import GuiNumberHandle
    v = updates.get("value") if isinstance(updates, dict) and list(updates) == ["value"] else None
    return isinstance(handle, GuiNumberHandle) and type(v) in (int, float) and math.isfinite(v)


class ClientGuard:
    """Checks in front of viser's handlers on one client's websocket connection (see module doc)."""

    STALE = 60.0                          # s without a part after which a transfer is dropped

    def __init__(self, session, client, limits: Limits, budget: Budget | None = None):
        self.s, self.client, self.limits = session, client, limits
        self.budget = budget or Budget(2 * limits.max_upload_bytes)
        self.gui = client.gui
        self.conn = None
        self._orig: dict = {}
        self._uploads: dict = {}          # transfer uuid -> [declared, received bytes, source uuid, last part]
        self.installed = False

    def install(self) -> bool:
        """Replace the client GUI's handlers for GUI updates and upload transfers by checked ones.
        Returns False (the `bind` layer still checks values) if viser's internals differ."""
        from viser import _messages as M
        try:
            gui = self.gui
            conn = gui._websock_interface
            pairs = ((M.GuiUpdateMessage, self._on_gui_update, gui._handle_gui_updates),
                     (M.FileTransferStartUpload, self._on_upload_start, gui._handle_file_transfer_start),
                     (M.FileTransferPart, self._on_upload_part, gui._handle_file_transfer_part))
            for cls, _, orig in pairs:
                if orig not in conn._incoming_handlers.get(cls, ()):
                    raise LookupError(f"{cls.__name__} handler not found")
            for cls, mine, orig in pairs:
                conn.unregister_handler(cls, orig)
                conn.register_handler(cls, mine)
                self._orig[cls] = orig
            self.conn = conn
            self.installed = True
        except Exception as exc:                                   # noqa: BLE001
            print(f"shipid dashboard: cannot check websocket messages in front of viser ({exc}); "
                  "values are still checked in the callbacks", file=sys.stderr, flush=True)
        return self.installed

    # -- GUI values ----------------------------------------------------------------------
    async def _on_gui_update(self, client_id, message) -> None:
        from viser import _messages as M
        uuid = message.uuid
        handle = self.gui._gui_input_handle_from_uuid.get(uuid) if isinstance(uuid, str) else None
        if handle is None or handle._impl.removed:
            return
        updates = message.updates
        try:
            if not isinstance(updates, dict) or list(updates) != ["value"]:
                keys = list(updates)[:3] if isinstance(updates, dict) else updates
                raise Rejected(f"only its value can be changed, got {_short(keys)}")
            value = check_value(handle, updates["value"], self.limits)
        except Rejected as r:
            typing = _typing(handle, updates)
            if not typing:
                self._restore(handle)
            self.s.rejections.reject(handle, str(r), defer=typing)
            return
        if handle is not None:
            self.s.rejections.settled(handle)
        await self._orig[M.GuiUpdateMessage](client_id, M.GuiUpdateMessage(uuid, {"value": value}))

    def _restore(self, handle) -> None:
        """Send the client its last good value (its widget shows what it sent)."""
        from viser import _messages as M
        try:
            if _kind(handle) not in ("button", "upload", "other"):
                self.conn.queue_message(M.GuiUpdateMessage(handle._impl.uuid, {"value": handle._impl.value}))
        except Exception:                                          # noqa: BLE001 - cosmetic
            pass

    # -- uploads -------------------------------------------------------------------------
    def _on_upload_start(self, client_id, message) -> None:
        from viser import _messages as M
        src = message.source_component_uuid
        handle = self.gui._gui_input_handle_from_uuid.get(src) if isinstance(src, str) else None
        if handle is None or _kind(handle) != "upload":
            return
        size, parts, tid = message.size_bytes, message.part_count, message.transfer_uuid
        name = message.filename if isinstance(message.filename, str) else "file"
        name = name[:120]
        cap = self.limits.max_upload_bytes
        reason = None
        if type(size) is not int or type(parts) is not int or not isinstance(tid, str) or size < 0 or parts < 0:
            reason = "malformed upload"
        elif size > cap:
            reason = f"{name}: {size / MB:.1f} MB is over the {cap / MB:g} MB limit"
        elif parts > max(1, math.ceil(size / UPLOAD_PART_MIN)) or (size > 0 and parts == 0):
            reason = f"{name}: malformed upload ({parts} parts for {size} bytes)"
        else:
            now = time.monotonic()
            for old, st in list(self._uploads.items()):         # a transfer that stopped sending
                if now - st[3] > self.STALE:
                    self._abort(old, f"no data for {self.STALE:g} s", notify=False)
            if self._uploads or getattr(self.s, "upload_busy", False):
                reason = f"{name}: another upload is still being received or read; try again when it is done"
            elif not self.budget.take(size):
                reason = f"{name}: the server is receiving other uploads; try again in a minute"
        if reason is not None:
            self._finish_in_browser(src, tid, size)
            self.s.notify("Upload rejected", reason, color="red", seconds=15.0)
            return
        self._uploads[tid] = [size, 0, src, time.monotonic()]
        self._orig[M.FileTransferStartUpload](client_id, message)
        if tid not in self.gui._current_file_upload_states:       # zero bytes: already complete
            self._done(tid)

    def _on_upload_part(self, client_id, message) -> None:
        from viser import _messages as M
        tid = message.transfer_uuid
        st = self._uploads.get(tid) if isinstance(tid, str) else None
        if st is None:
            return                               # unknown or aborted transfer: dropped
        content = message.content
        st[1] += len(content) if isinstance(content, (bytes, bytearray)) else 10 ** 12
        st[3] = time.monotonic()
        if st[1] > st[0] or st[1] > self.limits.max_upload_bytes:
            self._abort(tid, "more data than the upload announced" if st[1] <= self.limits.max_upload_bytes
                        else f"over the {self.limits.max_upload_bytes / MB:g} MB limit")
            return
        self._orig[M.FileTransferPart](client_id, message)
        if tid not in self.gui._current_file_upload_states:       # complete (or dropped by viser)
            self._done(tid)

    def _done(self, tid: str) -> None:
        st = self._uploads.pop(tid, None)
        if st is not None:
            self.budget.give(st[0])

    def _abort(self, tid: str, reason: str, notify: bool = True) -> None:
        size, _, src, _ = self._uploads[tid]
        self._done(tid)
        self.gui._current_file_upload_states.pop(tid, None)      # frees the parts received so far
        self._finish_in_browser(src, tid, size)
        if notify:
            self.s.notify("Upload rejected", f"upload aborted: {reason}", color="red", seconds=15.0)

    def _finish_in_browser(self, src, tid, size) -> None:
        """End the browser's progress display of a refused transfer (its button is disabled while
        a transfer is in progress)."""
        from viser import _messages as M
        try:
            size = int(size) if type(size) is int and size >= 0 else 0
            self.conn.queue_message(M.FileTransferPartAck(source_component_uuid=src, transfer_uuid=str(tid),
                                                          transferred_bytes=size, total_bytes=size))
            self.conn.queue_message(M.RemoveNotificationMessage(uuid=f"upload-{tid}"))
        except Exception:                                          # noqa: BLE001 - cosmetic
            pass

    def uninstall(self) -> None:
        for tid in list(self._uploads):
            self._done(tid)
        self._orig.clear()
        self.conn = None
