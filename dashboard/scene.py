"""Plan view in the viser 3-D scene: north up, metres, camera high above with a narrow field of view.

Scene mapping: scene X = east = track y_m, scene Y = north = track x_m, scene Z up (right-handed
east-north-up).  A heading psi (clockwise from north, seen from above) is a rotation by -psi about
scene Z.  Geometry helpers are pure functions (tested without a browser).
"""
from __future__ import annotations

import math

import numpy as np

from shipid.engine import columns as C

REF_RGB = (29, 53, 87)
PRED_RGB = (232, 89, 12)
REF_FILL = (120, 160, 210)
PRED_FILL = (250, 170, 120)
FOV = math.radians(22.0)
Z_GRID, Z_CONTOUR, Z_TRACK, Z_MARKER = 0.0, 1.0, 2.0, 3.0
MAX_CONTOURS = 400      # ship contours drawn per track (the first ones, from the track's start)
MAX_LABELS = 200        # coordinate labels per axis of the grid


# ---------------------------------------------------------------------------------- geometry

def hull_outline(L: float, B: float) -> np.ndarray:
    """Ship outline in body axes (x forward, y starboard), midship at the origin, pointed bow.
    Convex polygon, counter-clockwise seen from above with x up / y right."""
    h = 0.5 * B
    half = [(-0.5 * L, 0.80 * h), (-0.44 * L, h), (0.22 * L, h), (0.36 * L, 0.86 * h),
            (0.45 * L, 0.52 * h), (0.5 * L, 0.0)]
    port = [(x, -y) for x, y in reversed(half[:-1])]
    return np.array(half + port, float)


def body_to_scene(outline: np.ndarray, x: float, y: float, psi: float) -> np.ndarray:
    """Outline (K, 2) in body axes -> (K, 2) scene (east, north) at earth position x (north), y (east)."""
    c, s = math.cos(psi), math.sin(psi)
    xb, yb = outline[:, 0], outline[:, 1]
    north = x + xb * c - yb * s
    east = y + xb * s + yb * c
    return np.column_stack([east, north])


def heading_wxyz(psi: float) -> tuple:
    """Quaternion (w, x, y, z) rotating the north-pointing body outline to heading psi."""
    return (math.cos(-psi / 2), 0.0, 0.0, math.sin(-psi / 2))


def sample_state(df, t: float) -> tuple[float, float, float] | None:
    """(x, y, psi) of a track at time t (linear interpolation; None outside the track)."""
    if df is None or len(df) == 0:
        return None
    tt = df[C.T].to_numpy()
    if t < tt[0] - 1e-9 or t > tt[-1] + 1e-9:
        return None
    psi = np.unwrap(df[C.PSI].to_numpy())
    return (float(np.interp(t, tt, df[C.X].to_numpy())), float(np.interp(t, tt, df[C.Y].to_numpy())),
            float(np.interp(t, tt, psi)))


def contour_polygons(df, L: float, B: float, interval: float, max_count: int = MAX_CONTOURS) -> list[np.ndarray]:
    """Ship outlines (scene east/north) every `interval` seconds along a track, from its start
    (at most `max_count`, counted before anything is allocated)."""
    try:
        interval = float(interval)
    except (TypeError, ValueError):
        return []
    if df is None or len(df) < 2 or not math.isfinite(interval) or interval <= 0:
        return []
    outline = hull_outline(L, B)
    t = df[C.T].to_numpy()
    span = float(t[-1] - t[0])
    if not math.isfinite(span) or span < 0:
        return []
    count = span / interval                           # inf for a denormal interval
    n = int(count + 1e-9) + 1 if count < max_count else int(max_count)
    tq = t[0] + interval * np.arange(n)
    x = np.interp(tq, t, df[C.X].to_numpy())
    y = np.interp(tq, t, df[C.Y].to_numpy())
    psi = np.interp(tq, t, np.unwrap(df[C.PSI].to_numpy()))
    return [body_to_scene(outline, a, b, c) for a, b, c in zip(x, y, psi)]


def polygons_mesh(polys: list[np.ndarray], z: float) -> tuple[np.ndarray, np.ndarray]:
    """Fan triangulation of convex polygons -> (vertices (V, 3), faces (F, 3))."""
    verts, faces = [], []
    base = 0
    for p in polys:
        k = len(p)
        cen = p.mean(axis=0)
        verts.append(np.vstack([cen, p]))
        for i in range(k):
            faces.append((base, base + 1 + i, base + 1 + (i + 1) % k))
        base += k + 1
    if not verts:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32)
    v = np.vstack(verts)
    return (np.column_stack([v, np.full(len(v), z)]).astype(np.float32), np.asarray(faces, np.uint32))


def polygons_segments(polys: list[np.ndarray], z: float) -> np.ndarray:
    segs = []
    for p in polys:
        q = np.roll(p, -1, axis=0)
        segs.append(np.stack([np.column_stack([p, np.full(len(p), z)]), np.column_stack([q, np.full(len(q), z)])], 1))
    return np.concatenate(segs).astype(np.float32) if segs else np.zeros((0, 2, 3), np.float32)


def track_segments(df, z: float, max_points: int = 3000) -> np.ndarray:
    step = max(1, int(math.ceil(len(df) / max_points)))
    e = df[C.Y].to_numpy()[::step]
    n = df[C.X].to_numpy()[::step]
    if len(df) and step > 1:
        e, n = np.append(e, df[C.Y].iloc[-1]), np.append(n, df[C.X].iloc[-1])
    p = np.column_stack([e, n, np.full(len(e), z)])
    return np.stack([p[:-1], p[1:]], axis=1).astype(np.float32)


def nice_step(span: float, target: int = 8) -> float:
    raw = max(span, 1e-9) / target
    mag = 10 ** math.floor(math.log10(raw))
    for m in (1, 2, 5, 10):
        if m * mag >= raw:
            return m * mag
    return 10 * mag


def bounds(dfs, cap_df=None) -> tuple[float, float, float, float]:
    """(east_min, east_max, north_min, north_max) of the tracks; a diverging prediction (cap_df) is
    clipped to three times the reference extent so the view stays on the reference."""
    es, ns = [], []
    for df in dfs:
        if df is not None and len(df):
            e, n = _finite(df[C.Y]), _finite(df[C.X])
            if len(e) and len(n):
                es += [e.min(), e.max()]
                ns += [n.min(), n.max()]
    if not es:
        return (-500.0, 500.0, -500.0, 500.0)
    b = [min(es), max(es), min(ns), max(ns)]
    if cap_df is not None and len(cap_df):
        span = max(b[1] - b[0], b[3] - b[2], 100.0)
        ce, cn = 0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])
        e = np.clip(_finite(cap_df[C.Y]), ce - 1.5 * span, ce + 1.5 * span)
        n = np.clip(_finite(cap_df[C.X]), cn - 1.5 * span, cn + 1.5 * span)
        if len(e) and len(n):
            b = [min(b[0], e.min()), max(b[1], e.max()), min(b[2], n.min()), max(b[3], n.max())]
    return tuple(float(v) for v in b)


def _finite(col) -> np.ndarray:
    a = np.asarray(col, float)
    return a[np.isfinite(a)]


# ---------------------------------------------------------------------------------- the view

class PlanView:
    """The plan view of one session, drawn with its own scene API (client.scene, or server.scene in tests)."""

    def __init__(self, scene, ship, prefix: str = "/plan"):
        self.scene, self.ship, self.p = scene, ship, prefix.rstrip("/")
        self.L, self.B = ship.L, ship.particulars.B
        self.ref_df = self.pred_df = None
        self.box = (-500.0, 500.0, -500.0, 500.0)
        self.contours = ([], [])
        self.markers = {}
        self.time_label = None
        self._grid_key = None
        self.grid_step = None
        self._labels: dict = {}
        self._legend = ("reference", "prediction", "")
        self._legend_box = None
        self._note_key = None
        self._drawn: dict = {}             # (track key, part) -> what it was drawn from
        self._contours: dict = {}
        self.interval = 60.0
        outline = hull_outline(self.L, self.B)
        # marker outline in scene axes at psi = 0 (body x forward -> north = scene Y)
        self._marker_poly = np.column_stack([outline[:, 1], outline[:, 0]])
        try:
            scene.set_up_direction("+z")
        except Exception:                                    # pragma: no cover - older viser
            pass

    def release(self) -> None:
        """Drop the tracks and geometry held for redrawing (the session ended)."""
        self.ref_df = self.pred_df = None
        self.contours = ([], [])
        self._contours.clear()
        self._drawn.clear()

    # -- drawing -------------------------------------------------------------------------
    def update(self, ref_df, pred_df, interval: float, ref_name: str, pred_name: str, stop_note: str = ""):
        """Redraw what changed: tracks, contours, grid and legend (unchanged tracks are not resent)."""
        self.ref_df, self.pred_df = ref_df, pred_df
        self.box = bounds([ref_df], cap_df=pred_df)
        self._draw_grid()
        for df, key, rgb in ((ref_df, "ref", REF_RGB), (pred_df, "pred", PRED_RGB)):
            self._draw_track(key, df, rgb)
        if (ref_name, pred_name, stop_note) != self._legend or self._legend_box != self.box:
            self._legend, self._legend_box = (ref_name, pred_name, stop_note), self.box
            self._draw_legend(ref_name, pred_name, stop_note)
            self._note_key = None
        self.set_interval(interval)

    def _draw_track(self, key: str, df, rgb) -> None:
        if self._drawn.get((key, "track"), False) is df:
            return
        self._drawn[(key, "track")] = df
        name = f"{self.p}/{key}/track"
        if df is None or len(df) < 2:
            self.scene.add_line_segments(name, np.zeros((1, 2, 3), np.float32), rgb, visible=False)
        else:
            self.scene.add_line_segments(name, track_segments(df, Z_TRACK), rgb,
                                         thickness=2.5 if key == "ref" else 2.2, thickness_units="screen")

    def set_interval(self, interval: float):
        """Draw the ship contours every `interval` seconds (and the legend note that states it)."""
        sc, p = self.scene, self.p
        self.interval = float(interval)
        for df, key, rgb, fill in ((self.ref_df, "ref", REF_RGB, REF_FILL), (self.pred_df, "pred", PRED_RGB, PRED_FILL)):
            old = self._drawn.get((key, "contours"))
            if old is not None and old[0] is df and old[1] == self.interval:
                continue
            self._drawn[(key, "contours")] = (df, self.interval)
            cp = contour_polygons(df, self.L, self.B, interval)
            self._contours[key] = cp
            if not cp:
                sc.add_mesh_simple(f"{p}/{key}/contours", np.zeros((3, 3), np.float32), np.zeros((1, 3), np.uint32),
                                   visible=False)
                sc.add_line_segments(f"{p}/{key}/outlines", np.zeros((1, 2, 3), np.float32), rgb, visible=False)
                continue
            v, f = polygons_mesh(cp, Z_CONTOUR)
            sc.add_mesh_simple(f"{p}/{key}/contours", v, f, color=fill, opacity=0.55, side="double",
                               cast_shadow=False, receive_shadow=False, material="toon3")
            sc.add_line_segments(f"{p}/{key}/outlines", polygons_segments(cp, Z_CONTOUR + 0.2), rgb,
                                 thickness=1.2, thickness_units="screen")
        self.contours = (self._contours.get("ref", []), self._contours.get("pred", []))
        if self._note_key != (self.interval, self.box):
            self._note_key = (self.interval, self.box)
            self._draw_note()

    def set_time(self, t: float):
        """Move the ship markers of both tracks to time t (hidden where a track has no data)."""
        sc, p = self.scene, self.p
        for df, key, rgb in ((self.ref_df, "ref", REF_RGB), (self.pred_df, "pred", PRED_RGB)):
            st = sample_state(df, t)
            h = self.markers.get(key)
            if h is None:
                v, f = polygons_mesh([self._marker_poly], 0.0)
                # the prediction's marker is translucent and above, so a marker hidden under the
                # other still shows where the two ships coincide
                h = sc.add_mesh_simple(f"{p}/{key}/marker", v, f, color=rgb, side="double", cast_shadow=False,
                                       receive_shadow=False, material="toon3",
                                       opacity=0.7 if key == "pred" else None)
                self.markers[key] = h
            if st is None:
                h.visible = False
                continue
            x, y, psi = st
            h.position = (y, x, Z_MARKER + (0.5 if key == "pred" else 0.0))
            h.wxyz = heading_wxyz(psi)
            h.visible = True
        x0, y0, dx, dy = self._legend_xy()
        pos = (x0, y0 + dy, 4.0)
        if self.time_label is None:
            self.time_label = self._label(f"{p}/legend/time", f"t = {t:.0f} s", position=pos,
                                           anchor="center-left", font_screen_scale=1.05)
        else:
            self.time_label.text = f"t = {t:.0f} s"
            self.time_label.position = pos

    def _draw_grid(self):
        e0, e1, n0, n1 = self.box
        span = max(e1 - e0, n1 - n0, 200.0)
        step = nice_step(span, 8)            # ~8 sections per span: the label loops below are short
        pad = 1.5 * span
        ge0, ge1 = math.floor((e0 - pad) / step) * step, math.ceil((e1 + pad) / step) * step
        gn0, gn1 = math.floor((n0 - pad) / step) * step, math.ceil((n1 + pad) / step) * step
        # viser draws section lines outward from the grid's centre: an even number of sections puts
        # the centre, and so every section line, on a multiple of the step (under the labels)
        if round((ge1 - ge0) / step) % 2:
            ge1 += step
        if round((gn1 - gn0) / step) % 2:
            gn1 += step
        key = (ge0, ge1, gn0, gn1, step) + tuple(round(v / step, 1) for v in self.box)
        if key == self._grid_key:
            return
        self._grid_key = key
        self.grid_step = step
        sc, p = self.scene, self.p
        w, h = ge1 - ge0, gn1 - gn0
        sc.add_grid(f"{p}/grid", width=w, height=h, plane="xy", cell_size=step / 5, section_size=step,
                    cell_color=(226, 230, 234), section_color=(170, 178, 186), cell_thickness=0.8,
                    section_thickness=1.2, position=((ge0 + ge1) / 2, (gn0 + gn1) / 2, Z_GRID),
                    fade_distance=1e9, fade_strength=0.0, shadow_opacity=0.0)
        # coordinate labels just outside the data box (inside the camera view), at section lines
        if getattr(self, "_axes", None) is not None:
            self._axes.remove()                      # drops the old labels with it
            self._labels = {k: v for k, v in self._labels.items() if not k.startswith(f"{p}/axes/")}
        self._axes = sc.add_frame(f"{p}/axes", show_axes=False)
        le, ln = e0 - 0.06 * span, n0 - 0.06 * span
        i = 0
        for e in np.arange(math.ceil(le / step) * step, e1 + 0.1 * span, step)[:MAX_LABELS]:
            self._label(f"{p}/axes/e{i}", f"{e:.0f}", position=(e, ln, 0.5), anchor="top-center",
                         font_screen_scale=0.8)
            i += 1
        j = 0
        for n in np.arange(math.ceil(ln / step) * step, n1 + 0.1 * span, step)[:MAX_LABELS]:
            self._label(f"{p}/axes/n{j}", f"{n:.0f}", position=(le, n, 0.5), anchor="center-right",
                         font_screen_scale=0.8)
            j += 1
        self._label(f"{p}/axes/etitle", "y, east (m) →", position=((e0 + e1) / 2, ln - 0.06 * span, 0.5),
                     anchor="top-center", font_screen_scale=0.9)
        self._label(f"{p}/axes/ntitle", "↑ x, north (m)", position=(le, n1 + 0.1 * span, 0.5),
                     anchor="bottom-right", font_screen_scale=0.9)
        self.grid_box = (ge0, ge1, gn0, gn1)

    def _legend_xy(self):
        e0, e1, n0, n1 = self.box
        span = max(e1 - e0, n1 - n0, 200.0)
        return e0, n1 + 0.12 * span, 0.08 * span, 0.045 * span

    def _draw_note(self):
        x0, y0, dx, dy = self._legend_xy()
        note = f"ship contours every {self.interval:g} s · L = {self.L:g} m, B = {self.B:g} m"
        self._label(f"{self.p}/legend/note", note, position=(x0, y0 - 2 * dy, 4.0), anchor="center-left",
                             font_screen_scale=0.8)

    def _draw_legend(self, ref_name: str, pred_name: str, stop_note: str):
        sc, p = self.scene, self.p
        x0, y0, dx, dy = self._legend_xy()
        for i, (name, rgb) in enumerate(((ref_name, REF_RGB), (pred_name, PRED_RGB))):
            y = y0 - i * dy
            seg = np.array([[[x0, y, 4.0], [x0 + dx, y, 4.0]]], np.float32)
            h = sc.add_line_segments(f"{p}/legend/line{i}", seg, rgb, thickness=4, thickness_units="screen")
            self._labels[f"{p}/legend/line{i}"] = (h, True)      # overlay-only: hidden for renders
            self._label(f"{p}/legend/text{i}", name, position=(x0 + 1.15 * dx, y, 4.0), anchor="center-left",
                         font_screen_scale=0.95)
        self._label(f"{p}/legend/stop", stop_note or " ", position=(x0, y0 - 2.8 * dy, 4.0),
                    anchor="center-left", font_screen_scale=0.9, visible=bool(stop_note))

    def _label(self, name: str, text: str, visible: bool = True, **kw):
        h = self.scene.add_label(name, text, visible=visible, **kw)
        self._labels[name] = (h, visible)
        return h

    def set_labels_visible(self, on: bool) -> None:
        """Hide the HTML labels (e.g. for ``get_render``, which draws them at a wrong scale) or
        restore them."""
        for h, want in list(self._labels.values()):
            try:
                h.visible = bool(want and on)
            except Exception:                                      # pragma: no cover - node gone
                pass

    # -- camera --------------------------------------------------------------------------
    def camera_pose(self, aspect: float = 1.6) -> dict:
        e0, e1, n0, n1 = self.box
        span_e, span_n = (e1 - e0) * 1.5 + 1.0, (n1 - n0) * 1.75 + 1.0
        tan = math.tan(FOV / 2)
        H = max(span_n / 2 / tan, span_e / 2 / (tan * max(aspect, 0.2)), 500.0)
        ce, cn = (e0 + e1) / 2, (n0 + n1) / 2 + 0.1 * (n1 - n0)
        return dict(position=(ce, cn - 1e-3 * H, H), look_at=(ce, cn, 0.0), fov=FOV, near=0.2 * H, far=5.0 * H)

    def fit_camera(self, camera) -> None:
        try:
            aspect = float(camera.aspect)          # as the browser reports it
        except Exception:
            aspect = 1.6
        aspect = min(max(aspect, 0.2), 10.0) if math.isfinite(aspect) else 1.6
        pose = self.camera_pose(aspect)
        if float(camera.max_orbit_distance) < 20 * pose["position"][2]:
            camera.max_orbit_distance = 20 * pose["position"][2]
        camera.far = pose["far"]
        camera.near = pose["near"]
        camera.fov = pose["fov"]
        camera.up_direction = (0.0, 0.0, 1.0)
        camera.position = pose["position"]        # position first: it drags look_at along,
        camera.look_at = pose["look_at"]          # then aim at the centre (viser 1.1 semantics)
