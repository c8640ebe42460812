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
BASE_RGB = (112, 72, 232)     # pinned baseline's prediction: violet
OUTSIDE_RGB = (214, 51, 108)  # predicted segments outside the fitted envelope: crimson
PLAN_REFS = 4                 # recent plan poses a drag is recognised as an orbit of (PlanView.orbited)
SYMBOL_FRACTION = 0.03        # ship symbols are drawn at least this fraction of the track extent long
MIN_TICKS = 4                 # coordinate labels per axis over the data at least (when the grid allows)
TOPDOWN_COS = 0.9995          # |cos| of the view-to-nadir angle (~1.8 deg) below which a plan view is tilted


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


def band_strip(lo: np.ndarray, hi: np.ndarray, z: float, max_points: int = 1500) -> tuple[np.ndarray, np.ndarray]:
    """Triangle strip between two edges sampled alike ((k, 2) each, track x north / y east) ->
    (vertices (2k', 3) in scene east/north/up, faces (2(k'-1), 3)); a non-convex band needs a strip,
    not a fan."""
    k = min(len(lo), len(hi))
    if k < 2:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32)
    idx = np.unique(np.append(np.arange(0, k, max(1, int(math.ceil(k / max_points)))), k - 1))
    a, b = lo[idx], hi[idx]
    m = len(idx)
    v = np.vstack([np.column_stack([a[:, 1], a[:, 0]]), np.column_stack([b[:, 1], b[:, 0]])])
    i = np.arange(m - 1)
    f = np.vstack([np.column_stack([i, i + 1, m + i]), np.column_stack([i + 1, m + i + 1, m + i])])
    return np.column_stack([v, np.full(len(v), z)]).astype(np.float32), f.astype(np.uint32)


def track_segments(df, z: float, max_points: int = 3000) -> np.ndarray:
    step = max(1, int(math.ceil(len(df) / max_points)))
    e = df[C.Y].to_numpy()[::step]
    n = df[C.X].to_numpy()[::step]
    if len(df) and step > 1:
        e, n = np.append(e, df[C.Y].iloc[-1]), np.append(n, df[C.X].iloc[-1])
    p = np.column_stack([e, n, np.full(len(e), z)])
    return np.stack([p[:-1], p[1:]], axis=1).astype(np.float32)


def symbol_scale(L: float, box) -> int:
    """Factor by which the ship symbols (contours, markers) are drawn enlarged so that they stay
    readable on a long track: 1 when the ship is at least `SYMBOL_FRACTION` of the track's extent,
    else the smallest whole factor that makes it so."""
    e0, e1, n0, n1 = box
    span = max(e1 - e0, n1 - n0, 1e-9)
    if not (math.isfinite(span) and L > 0) or L >= SYMBOL_FRACTION * span:
        return 1
    return int(min(math.ceil(SYMBOL_FRACTION * span / L), 50))


def readable_interval(df, drawn_length: float, interval: float) -> float:
    """The contour interval actually drawn: `interval`, lengthened (in whole 10 s) where the ship
    would sail less than one drawn ship length between two contours, so they do not overlap."""
    try:
        interval = float(interval)
    except (TypeError, ValueError):
        return interval
    if df is None or len(df) < 2 or not math.isfinite(interval) or interval <= 0:
        return interval
    t = df[C.T].to_numpy()
    dur = float(t[-1] - t[0])
    dist = float(np.nansum(np.hypot(np.diff(df[C.X].to_numpy()), np.diff(df[C.Y].to_numpy()))))
    if not (dur > 0 and dist > 0 and math.isfinite(dist)):
        return interval
    need = drawn_length / (dist / dur)
    if interval >= need:
        return interval
    return float(min(math.ceil(need / 10.0) * 10.0, max(dur, interval)))


def axis_step(lo: float, hi: float, step: float) -> float:
    """Label step along one axis: the grid's section step, or its cell step (step / 5) when the
    labelled range lo..hi along this axis would get fewer than `MIN_TICKS` labels (the narrow
    axis of a long track)."""
    n = math.floor(hi / step) - math.ceil(lo / step) + 1
    return step if n >= MIN_TICKS else step / 5


def _same_pose(ref, pose) -> bool:
    """Same look-at point and distance, within what an orbit keeps (2 % of the distance; 0.5 m and
    1e-3 of it on the point)."""
    (l0, d0), (look, dist) = ref, pose
    return abs(dist - d0) <= 0.02 * d0 + 1e-3 and float(np.linalg.norm(np.asarray(look) - l0)) <= 1e-3 * d0 + 0.5


def view_is_plan(wxyz, tol: float = TOPDOWN_COS) -> bool:
    """True if a camera (OpenCV convention: looks along +Z, image up = -Y) looks straight down
    with north (scene +Y) up in the image."""
    w, x, y, z = (float(c) for c in wxyz)
    # z of column 2 (look direction) and y of column 1 (image down) of the rotation matrix
    look_z = 1 - 2 * (x * x + y * y)
    down_y = 1 - 2 * (x * x + z * z)
    return look_z <= -tol and -down_y >= tol


def plan_pose(look_at, distance: float) -> tuple:
    """(position, look_at) of a north-up top-down camera at `distance` above `look_at` (the
    tiny southward offset fixes the orbit controls' azimuth so that north is up)."""
    lx, ly, lz = (float(v) for v in look_at)
    d = max(float(distance), 1e-3)
    return (lx, ly - 1e-3 * d, lz + d), (lx, ly, lz)


def nice_below(x: float) -> float:
    """The largest 1, 2, 5 x 10^k not above x."""
    if not (x > 0 and math.isfinite(x)):
        return 1.0
    mag = 10 ** math.floor(math.log10(x))
    for m in (5, 2, 1):
        if m * mag <= x * (1 + 1e-9):
            return m * mag
    return mag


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
    """The plan view of one session, drawn with its own scene API (client.scene, or server.scene in tests).

    Tracks: 'ref' (reference), 'pred' (prediction of the fitted set), 'base' (prediction of a
    pinned baseline set, optional); the predicted segments outside the fit's state envelope are
    over-drawn in `OUTSIDE_RGB`.  Ship symbols are enlarged on long tracks (`symbol_scale`) and
    the contour interval lengthened where contours would overlap (`readable_interval`); the note
    under the legend says so.  A north arrow and a scale bar follow the camera (`set_view`)."""

    KEYS = ("ref", "pred", "base")

    def __init__(self, scene, ship, prefix: str = "/plan"):
        self.scene, self.ship, self.p = scene, ship, prefix.rstrip("/")
        self.L, self.B = ship.L, ship.particulars.B
        self.ref_df = self.pred_df = self.base_df = None
        self.box = (-500.0, 500.0, -500.0, 500.0)
        self.contours = ([], [])
        self.markers = {}
        self.time_label = None
        self._grid_key = None
        self.grid_step = None
        self.tick_steps = (None, None)      # (east, north) label steps of the grid
        self.ticks = ((), ())               # (east values, north values) labelled
        self._labels: dict = {}
        self._legend = None
        self._legend_box = None
        self.legend_entries: tuple = ()    # names in the legend, in order
        self._note_key = None
        self._drawn: dict = {}             # (track key, part) -> what it was drawn from
        self._contours: dict = {}
        self.interval = 60.0
        self.intervals: dict = {}          # track key -> contour interval drawn (s)
        self.symbol_k = 1                  # ship symbols drawn k times their size
        self.excursions: tuple = ()        # ((t_start, t_end), ...) of the prediction outside the envelope
        self.band = None                   # engine.bands.TrackBands drawn (None: no envelope shown)
        self.overlay: dict = {}            # what the north arrow and scale bar show: {'scale_m', 'visible', ...}
        self._overlay_nodes = None
        self.plan_pose = None              # (look_at, distance) of the last top-down pose (set or seen)
        self._plan_refs: list = []         # the last PLAN_REFS of them: a drag may orbit any (`orbited`)
        outline = hull_outline(self.L, self.B)
        # marker outline in scene axes at psi = 0 (body x forward -> north = scene Y)
        self._marker_poly = np.column_stack([outline[:, 1], outline[:, 0]])
        try:
            scene.set_up_direction("+z")
        except Exception:                                    # pragma: no cover - older viser
            pass

    def release(self) -> None:
        """Drop the tracks and geometry held for redrawing (the session ended)."""
        self.ref_df = self.pred_df = self.base_df = None
        self.contours = ([], [])
        self._contours.clear()
        self._drawn.clear()

    # -- drawing -------------------------------------------------------------------------
    def update(self, ref_df, pred_df, interval: float, ref_name: str, pred_name: str, stop_note: str = "",
               base_df=None, base_name: str = "", excursions=(), bands=None):
        """Redraw what changed: tracks, contours, grid and legend (unchanged tracks are not resent).
        excursions: ((t_start, t_end), ...) of the prediction outside the fitted envelope; bands:
        engine.bands.TrackBands of the prediction (its envelope is drawn under the tracks)."""
        self.ref_df, self.pred_df, self.base_df = ref_df, pred_df, base_df
        self.box = bounds([ref_df], cap_df=pred_df)
        k = symbol_scale(self.L, self.box)
        if k != self.symbol_k:
            self.symbol_k = k
            self._drawn = {key: v for key, v in self._drawn.items() if key[1] != "contours"}
            for h in self.markers.values():
                h.scale = float(k)
        self._draw_grid()
        for df, key, rgb in ((ref_df, "ref", REF_RGB), (pred_df, "pred", PRED_RGB), (base_df, "base", BASE_RGB)):
            self._draw_track(key, df, rgb)
        self._draw_excursions(pred_df, tuple(excursions or ()))
        self._draw_band(bands)
        drawn = lambda df: df is not None and len(df) >= 2          # noqa: E731
        legend = (ref_name if drawn(ref_df) else "", pred_name if drawn(pred_df) else "",
                  base_name if drawn(base_df) else "", bool(self.excursions), stop_note)
        if legend != self._legend or self._legend_box != self.box:
            self._legend, self._legend_box = legend, self.box
            self._draw_legend(*legend)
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
            self.scene.add_line_segments(name, track_segments(df, Z_TRACK + (0.1 if key == "base" else 0.0)), rgb,
                                         thickness=2.5 if key == "ref" else 2.2, thickness_units="screen")

    def _draw_band(self, bands) -> None:
        """The prediction's envelope over a bootstrap ensemble: a translucent strip between its edges."""
        if self._drawn.get(("pred", "band"), False) is bands:
            return
        self._drawn[("pred", "band")] = bands
        name = f"{self.p}/pred/band"
        self.band = bands if bands is not None and bands.drawn else None
        if self.band is None:
            self.scene.add_mesh_simple(name, np.zeros((3, 3), np.float32), np.zeros((1, 3), np.uint32), visible=False)
            return
        v, f = band_strip(*bands.sides(), Z_CONTOUR - 0.5)
        self.scene.add_mesh_simple(name, v, f, color=PRED_FILL, opacity=0.35, side="double", cast_shadow=False,
                                   receive_shadow=False)

    def _draw_excursions(self, pred_df, segs: tuple) -> None:
        """Over-draw the parts of the predicted track outside the fitted envelope."""
        key = (pred_df is not None and id(pred_df), segs)
        if self._drawn.get(("pred", "outside")) == key:
            return
        self._drawn[("pred", "outside")] = key
        name = f"{self.p}/pred/outside"
        pieces = []
        if pred_df is not None and len(pred_df) >= 2:
            t = pred_df[C.T].to_numpy()
            for a, b in segs:
                m = (t >= a - 1e-9) & (t <= b + 1e-9)
                if m.sum() >= 2:
                    pieces.append(track_segments(pred_df[m], Z_TRACK + 0.3, max_points=600))
        self.excursions = tuple(segs) if pieces else ()
        if pieces:
            self.scene.add_line_segments(name, np.concatenate(pieces), OUTSIDE_RGB, thickness=5.0,
                                         thickness_units="screen")
        else:
            self.scene.add_line_segments(name, np.zeros((1, 2, 3), np.float32), OUTSIDE_RGB, visible=False)

    def set_interval(self, interval: float):
        """Draw the ship contours every `interval` seconds (lengthened where they would overlap)
        and the legend note that states it."""
        sc, p = self.scene, self.p
        self.interval = float(interval)
        k = self.symbol_k
        for df, key, rgb, fill in ((self.ref_df, "ref", REF_RGB, REF_FILL), (self.pred_df, "pred", PRED_RGB, PRED_FILL)):
            old = self._drawn.get((key, "contours"))
            if old is not None and old[0] is df and old[1] == self.interval:
                continue
            self._drawn[(key, "contours")] = (df, self.interval)
            # enlarged symbols must not overlap; at true size the user's interval stands
            iv = readable_interval(df, k * self.L, self.interval) if k > 1 else self.interval
            self.intervals[key] = iv
            cp = contour_polygons(df, k * self.L, k * self.B, iv)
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
                                 thickness=1.4 if k > 1 else 1.2, thickness_units="screen")
        self.contours = (self._contours.get("ref", []), self._contours.get("pred", []))
        key = (self.interval, self.box, self.symbol_k, tuple(sorted(self.intervals.items())))
        if self._note_key != key:
            self._note_key = key
            self._draw_note()

    def set_time(self, t: float):
        """Move the ship markers of the tracks to time t (hidden where a track has no data)."""
        sc, p = self.scene, self.p
        for df, key, rgb in ((self.ref_df, "ref", REF_RGB), (self.pred_df, "pred", PRED_RGB),
                             (self.base_df, "base", BASE_RGB)):
            st = sample_state(df, t)
            h = self.markers.get(key)
            if h is None:
                if st is None:
                    continue
                v, f = polygons_mesh([self._marker_poly], 0.0)
                # the predictions' markers are translucent and above, so a marker hidden under the
                # other still shows where the ships coincide
                h = sc.add_mesh_simple(f"{p}/{key}/marker", v, f, color=rgb, side="double", cast_shadow=False,
                                       receive_shadow=False, material="toon3",
                                       opacity=None if key == "ref" else 0.7, scale=float(self.symbol_k))
                self.markers[key] = h
            if st is None:
                h.visible = False
                continue
            x, y, psi = st
            h.position = (y, x, Z_MARKER + {"ref": 0.0, "pred": 0.5, "base": 0.3}[key])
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
        # coordinate labels just outside the data box (inside the camera view), at grid lines: the
        # section lines, or the cell lines along an axis the data barely extend over
        if getattr(self, "_axes", None) is not None:
            self._axes.remove()                      # drops the old labels with it
            self._labels = {k: v for k, v in self._labels.items() if not k.startswith(f"{p}/axes/")}
        self._axes = sc.add_frame(f"{p}/axes", show_axes=False)
        le, ln = e0 - 0.06 * span, n0 - 0.06 * span
        se, sn = axis_step(le, e1 + 0.1 * span, step), axis_step(ln, n1 + 0.1 * span, step)
        self.tick_steps = (se, sn)
        east = np.arange(math.ceil(le / se) * se, e1 + 0.1 * span, se)[:MAX_LABELS]
        north = np.arange(math.ceil(ln / sn) * sn, n1 + 0.1 * span, sn)[:MAX_LABELS]
        self.ticks = (tuple(float(e) for e in east), tuple(float(n) for n in north))
        for i, e in enumerate(east):
            self._label(f"{p}/axes/e{i}", f"{e:.0f}", position=(e, ln, 0.5), anchor="top-center",
                        font_screen_scale=0.8)
        for j, n in enumerate(north):
            self._label(f"{p}/axes/n{j}", f"{n:.0f}", position=(le, n, 0.5), anchor="center-right",
                        font_screen_scale=0.8)
        self._label(f"{p}/axes/etitle", "y, east (m) →", position=((e0 + e1) / 2, ln - 0.06 * span, 0.5),
                    anchor="top-center", font_screen_scale=0.9)
        self._label(f"{p}/axes/ntitle", "↑ x, north (m)", position=(le, n1 + 0.1 * span, 0.5),
                    anchor="bottom-right", font_screen_scale=0.9)
        self.grid_box = (ge0, ge1, gn0, gn1)

    def _rows(self) -> int:
        lg = self._legend or ("", "", "", False, "")
        return max(2, bool(lg[0]) + bool(lg[1]) + bool(lg[2]) + bool(lg[3]))

    def _legend_xy(self):
        e0, e1, n0, n1 = self.box
        span = max(e1 - e0, n1 - n0, 200.0)
        dy = 0.045 * span
        return e0, n1 + 0.03 * span + self._rows() * dy, 0.08 * span, dy

    def _draw_note(self):
        x0, y0, dx, dy = self._legend_xy()
        iv = sorted(set(self.intervals.values())) or [self.interval]
        every = f"{self.interval:g} s" if iv == [self.interval] else (
            " / ".join(f"{v:g}" for v in iv) + f" s (asked {self.interval:g} s; lengthened so they do not overlap)")
        size = (f"ship drawn ×{self.symbol_k} (L = {self.L:g} m, B = {self.B:g} m)" if self.symbol_k > 1
                else f"L = {self.L:g} m, B = {self.B:g} m")
        self._label(f"{self.p}/legend/note", f"ship contours every {every} · {size}",
                    position=(x0, y0 - self._rows() * dy, 4.0), anchor="center-left", font_screen_scale=0.8)

    def _draw_legend(self, ref_name: str, pred_name: str, base_name: str, outside: bool, stop_note: str):
        sc, p = self.scene, self.p
        x0, y0, dx, dy = self._legend_xy()
        entries = [(n, rgb) for n, rgb in ((ref_name, REF_RGB), (pred_name, PRED_RGB)) if n]
        if base_name:
            entries.append((base_name, BASE_RGB))
        if outside:
            entries.append(("prediction outside the fitted envelope (extrapolation)", OUTSIDE_RGB))
        for i in range(4):
            line, text = f"{p}/legend/line{i}", f"{p}/legend/text{i}"
            if i >= len(entries):
                if line in self._labels:
                    sc.add_line_segments(line, np.zeros((1, 2, 3), np.float32), REF_RGB, visible=False)
                    self._labels[line] = (self._labels[line][0], False)
                    self._label(text, " ", visible=False, position=(x0, y0, 4.0))
                continue
            name, rgb = entries[i]
            y = y0 - i * dy
            seg = np.array([[[x0, y, 4.0], [x0 + dx, y, 4.0]]], np.float32)
            h = sc.add_line_segments(line, seg, rgb, thickness=4 if i < 3 else 6, thickness_units="screen")
            self._labels[line] = (h, True)      # overlay-only: hidden for renders
            self._label(text, name, position=(x0 + 1.15 * dx, y, 4.0), anchor="center-left",
                        font_screen_scale=0.95)
        self.legend_entries = tuple(n for n, _ in entries)
        self._label(f"{p}/legend/stop", stop_note or " ", position=(x0, y0 - (len(entries) + 0.8) * dy, 4.0),
                    anchor="center-left", font_screen_scale=0.9, visible=bool(stop_note))

    def _label(self, name: str, text: str, visible: bool = True, **kw):
        h = self.scene.add_label(name, text, visible=visible, **kw)
        self._labels[name] = (h, visible)
        return h

    def set_labels_visible(self, on: bool) -> None:
        """Hide the HTML labels and the overlay-only geometry (legend lines, north arrow, scale bar;
        e.g. for ``get_render``, which draws labels at a wrong scale) or restore them."""
        for h, want in list(self._labels.values()):
            try:
                h.visible = bool(want and on)
            except Exception:                                      # pragma: no cover - node gone
                pass

    # -- north arrow and scale bar ---------------------------------------------------------------
    def set_view(self, look_at, distance: float, fov: float, aspect: float, plan: bool = True) -> None:
        """Place the north arrow (top right) and the scale bar (bottom right) in the part of the
        plane the camera sees; hidden in the 3-D view, where no single scale holds."""
        sc, p = self.scene, self.p
        if self._overlay_nodes is None:
            tri = np.array([[0.0, 1.0, 0.0], [-0.45, -0.6, 0.0], [0.0, -0.25, 0.0], [0.45, -0.6, 0.0]], np.float32)
            arrow = sc.add_mesh_simple(f"{p}/overlay/north", tri, np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
                                       color=(40, 40, 40), side="double", cast_shadow=False, receive_shadow=False,
                                       material="toon3", visible=False)
            unit = np.array([[[-1, 0, 0], [0, 0, 0]], [[-1, -1, 0], [-1, 1, 0]], [[0, -1, 0], [0, 1, 0]],
                             [[-0.5, -0.6, 0], [-0.5, 0.6, 0]]], np.float32)
            bar = sc.add_line_segments(f"{p}/overlay/scale", unit, (30, 30, 30), thickness=3.0,
                                       thickness_units="screen", visible=False)
            nlab = sc.add_label(f"{p}/overlay/n", "N", anchor="top-center", font_screen_scale=1.1, visible=False)
            slab = sc.add_label(f"{p}/overlay/scale_text", " ", anchor="bottom-center", font_screen_scale=0.9,
                                visible=False)
            self._overlay_nodes = (arrow, bar, nlab, slab)
        arrow, bar, nlab, slab = self._overlay_nodes
        names = (f"{p}/overlay/north", f"{p}/overlay/scale", f"{p}/overlay/n", f"{p}/overlay/scale_text")
        try:
            d, fov, aspect = float(distance), float(fov), float(aspect)
            lx, ly, lz = (float(v) for v in look_at)
            ok = plan and all(math.isfinite(v) for v in (d, fov, aspect, lx, ly, lz)) and d > 0 and 0 < fov < math.pi
        except (TypeError, ValueError):
            ok = False
        if not ok:
            for n, h in zip(names, self._overlay_nodes):
                self._labels[n] = (h, False)
                h.visible = False
            self.overlay = {"visible": False}
            return
        hn = d * math.tan(fov / 2)                 # half the visible north extent (m)
        he = hn * max(min(aspect, 10.0), 0.1)      # half the visible east extent (m)
        length = nice_below(0.4 * he)              # ~ a fifth of the visible width
        z = lz + 5.0
        a = 0.05 * hn                              # arrow half-length
        ax, ay = lx + he - 0.08 * hn - a, ly + hn - 0.1 * hn - a
        bx, by = lx + he - 0.08 * hn, ly - hn + 0.1 * hn
        tick = 0.015 * hn
        state = dict(visible=True, scale_m=length, arrow=(ax, ay), bar=(bx - length, by, bx, by),
                     view_m=(2 * he, 2 * hn))
        if self.overlay == state:
            return
        self.overlay = state
        arrow.position, arrow.scale = (ax, ay, z), float(a)
        bar.position, bar.scale = (bx, by, z), (float(length), float(tick), 1.0)
        nlab.position = (ax, ay - 0.75 * a, z)
        slab.position = (bx - length / 2, by + 1.5 * tick, z)
        slab.text = f"{length:g} m" if length < 1000 else f"{length / 1000:g} km"
        for n, h in zip(names, self._overlay_nodes):
            self._labels[n] = (h, True)
            h.visible = True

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
        self._set_plan_pose(pose["look_at"], float(np.linalg.norm(np.subtract(pose["position"], pose["look_at"]))))
        self.set_view(pose["look_at"], pose["position"][2], pose["fov"], aspect)

    def _set_plan_pose(self, look, dist: float) -> None:
        self.plan_pose = (np.asarray(look, float), float(dist))
        refs = [r for r in self._plan_refs if not _same_pose(r, self.plan_pose)]   # a repeat moves to the end
        self._plan_refs = (refs + [self.plan_pose])[-PLAN_REFS:]

    def orbited(self, camera) -> bool:
        """True if a reported camera pose is an orbit of one of the recent plan poses (same look-at
        point, same distance: what a drag does) and so should spring back; a plan pose becomes the
        new reference.  Other poses (e.g. intermediate ones while our camera fit is applied) are
        left alone, so they never undo the fit.  Several references, not only the last: the browser
        may echo its pose from before our camera fit after the fit, and a drag at that moment
        orbits the fitted pose, not the echoed one (the first-drag race of stop 19)."""
        look = np.asarray(camera.look_at, float)
        dist = float(np.linalg.norm(np.asarray(camera.position, float) - look))
        if view_is_plan(camera.wxyz):
            self._set_plan_pose(look, dist)
            return False
        return any(_same_pose(ref, (look, dist)) for ref in self._plan_refs)

    def snap_to_plan(self, camera) -> bool:
        """Turn a tilted or rotated camera back to north-up top-down about the same look-at point
        at the same distance (pan and zoom are kept).  Returns whether it moved the camera."""
        if view_is_plan(camera.wxyz):
            return False
        look = np.asarray(camera.look_at, float)
        dist = float(np.linalg.norm(np.asarray(camera.position, float) - look))
        if not (math.isfinite(dist) and dist > 0 and np.all(np.isfinite(look))):
            return False
        pos, look_at = plan_pose(look, dist)
        camera.up_direction = (0.0, 0.0, 1.0)
        camera.position = pos
        camera.look_at = look_at
        self._set_plan_pose(look_at, dist)
        return True
