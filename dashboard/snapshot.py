"""PNG of the plan view: the browser's render of the 3-D view (``client.get_render``) with the
legend, north arrow and scale bar drawn on top (scene labels are HTML overlays, not in the
render).  Without a connected browser (or if it does not answer) the plan is rasterised here
from the same geometry, so the export always works.
"""
from __future__ import annotations

import io
import math

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from shipid.engine import columns as C

from .scene import BASE_RGB, OUTSIDE_RGB, PRED_FILL, PRED_RGB, REF_FILL, REF_RGB, contour_polygons, nice_step


def _font(size: int):
    for name in ("DejaVuSans.ttf", "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"):
        try:
            return ImageFont.truetype(name, size)
        except OSError:
            continue
    return ImageFont.load_default()


def _overlay(img: Image.Image, names, m_per_px: float | None, note: str, colors=None, k: float = 1.0) -> Image.Image:
    """Legend, north arrow and scale bar; k: the image's pixels per logical pixel (2 for a 2x PNG)."""
    d = ImageDraw.Draw(img)
    f, fs = _font(int(15 * k)), _font(int(12 * k))
    x0, y0 = 14 * k, 12 * k
    colors = list(colors or (REF_RGB, PRED_RGB))
    names = list(names)[:len(colors)]
    w = 14 * k + max(d.textlength(n, font=f) for n in names) + 56 * k
    w = max(w, d.textlength(note, font=fs) + 12 * k)
    h = 22 * k * len(names) + 22 * k
    d.rectangle([x0 - 6 * k, y0 - 6 * k, x0 + w, y0 + h], fill=(255, 255, 255), outline=(200, 200, 200))
    for i, (n, rgb) in enumerate(zip(names, colors)):
        y = y0 + 10 * k + 22 * k * i
        d.line([x0, y, x0 + 40 * k, y], fill=rgb, width=int(4 * k))
        d.text((x0 + 48 * k, y - 9 * k), n, fill=(20, 20, 20), font=f)
    d.text((x0, y0 + h - 18 * k), note, fill=(90, 90, 90), font=fs)
    # north arrow
    W, H = img.size
    ax, ay = W - 40 * k, 30 * k
    d.polygon([(ax, ay - 16 * k), (ax - 9 * k, ay + 12 * k), (ax, ay + 6 * k), (ax + 9 * k, ay + 12 * k)],
              fill=(40, 40, 40))
    d.text((ax - 5 * k, ay + 14 * k), "N", fill=(40, 40, 40), font=f)
    if m_per_px and math.isfinite(m_per_px) and m_per_px > 0:
        length = nice_step(m_per_px * W / 4, 1)
        px = length / m_per_px
        bx, by = W - 30 * k - px, H - 30 * k
        d.rectangle([bx - 8 * k, by - 22 * k, bx + px + 8 * k, by + 8 * k], fill=(255, 255, 255))
        d.line([bx, by, bx + px, by], fill=(30, 30, 30), width=int(3 * k))
        d.line([bx, by - 6 * k, bx, by + 4 * k], fill=(30, 30, 30), width=int(2 * k))
        d.line([bx + px, by - 6 * k, bx + px, by + 4 * k], fill=(30, 30, 30), width=int(2 * k))
        d.text((bx + px / 2 - 20 * k, by - 20 * k), f"{length:g} m", fill=(30, 30, 30), font=fs)
    return img


def _ticks(img: Image.Image, centre, mpp: float, step: float | None = None) -> None:
    """Coordinate labels (m) of the grid lines along the lower and left edges of a top-down image
    whose centre pixel shows scene point `centre` (east, north)."""
    d = ImageDraw.Draw(img)
    f = _font(11)
    W, H = img.size
    ce, cn = centre
    step = step or nice_step(mpp * max(W, H), 8)
    while (W * mpp) / step > 7:                       # at most ~7 labels across
        step *= 2
    for e in np.arange(math.ceil((ce - W / 2 * mpp) / step) * step, ce + W / 2 * mpp, step):
        x = W / 2 + (e - ce) / mpp
        if 20 < x < W - 260:                       # clear of the scale bar
            d.text((x + 3, H - 46), f"{e:.0f}", fill=(90, 90, 90), font=f)
    for n in np.arange(math.ceil((cn - H / 2 * mpp) / step) * step, cn + H / 2 * mpp, step):
        y = H / 2 - (n - cn) / mpp
        if 110 < y < H - 60:                       # clear of the legend and the east labels
            d.text((4, y + 2), f"{n:.0f}", fill=(90, 90, 90), font=f)
    d.text((W / 2 - 40, H - 20), "y, east (m) →", fill=(60, 60, 60), font=f)
    d.text((4, 90), "↑ x, north (m)", fill=(60, 60, 60), font=f)


def rasterise(ref_df, pred_df, L: float, B: float, interval: float, size=(1400, 1000), k: float = 1.0):
    """Draw the plan (north up, equal scale) with PIL; returns (image, metres per pixel, centre).
    k: pixels per logical pixel (margins, labels and line widths grow with it)."""
    W, H = size
    img = Image.new("RGB", size, (255, 255, 255))
    d = ImageDraw.Draw(img)
    es, ns = [], []
    for df in (ref_df, pred_df):
        if df is not None and len(df):
            es += [df[C.Y].min(), df[C.Y].max()]
            ns += [df[C.X].min(), df[C.X].max()]
    if not es:
        return img, 1.0, (0.0, 0.0)
    e0, e1, n0, n1 = min(es), max(es), min(ns), max(ns)
    span = max((e1 - e0) / max(W - 160 * k, 16), (n1 - n0) / max(H - 200 * k, 16), 1e-6)
    mpp = span * 1.0
    ce, cn = (e0 + e1) / 2, (n0 + n1) / 2

    def px(e, n):
        return (W / 2 + (e - ce) / mpp, H / 2 + 40 * k - (n - cn) / mpp)

    step = nice_step(max(e1 - e0, n1 - n0), 8)
    for e in np.arange(math.floor((ce - W / 2 * mpp) / step) * step, ce + W / 2 * mpp, step):
        x, _ = px(e, cn)
        d.line([x, 0, x, H], fill=(225, 229, 233))
        d.text((x + 2 * k, H - 16 * k), f"{e:.0f}", fill=(120, 120, 120), font=_font(int(11 * k)))
    for n in np.arange(math.floor((cn - H / 2 * mpp) / step) * step, cn + H / 2 * mpp, step):
        _, y = px(ce, n)
        d.line([0, y, W, y], fill=(225, 229, 233))
        d.text((2 * k, y + 2 * k), f"{n:.0f}", fill=(120, 120, 120), font=_font(int(11 * k)))
    for df, rgb, fill in ((ref_df, REF_RGB, REF_FILL), (pred_df, PRED_RGB, PRED_FILL)):
        if df is None or len(df) < 2:
            continue
        for poly in contour_polygons(df, L, B, interval):
            d.polygon([px(e, n) for e, n in poly], fill=fill, outline=rgb)
        pts = [px(e, n) for e, n in zip(df[C.Y].to_numpy()[::2], df[C.X].to_numpy()[::2])]
        d.line(pts, fill=rgb, width=max(1, int(3 * k)))
    return img, mpp, (ce, cn)


MAX_RENDER = 4096      # px: the largest side of a render asked from (and accepted back from) a browser
# a browser's answer is decoded by PIL (imageio): refuse decompression bombs well below PIL's default
Image.MAX_IMAGE_PIXELS = min(Image.MAX_IMAGE_PIXELS or MAX_RENDER ** 2, MAX_RENDER ** 2)
RENDER_FAR = 1000.0   # viser 1.1's get_render camera has hard-wired near = 0.01, far = 1000 (scene units)


def render_pose(look_at, height: float, fov: float) -> dict:
    """Straight-down camera for ``get_render`` with the same ground footprint as a camera at
    `height` with field of view `fov`, but inside the render camera's far plane: a plane parallel
    to the image is imaged without distortion at any focal length, so a closer camera with a wider
    angle gives the same picture.  wxyz (0, 1, 0, 0): OpenCV camera looking down -Z, image up = +Y
    (north)."""
    d = min(max(height, 1.0), 0.9 * RENDER_FAR)
    half = math.tan(fov / 2) * max(height, 1.0)
    fov_r = min(2 * math.atan(half / d), math.radians(170.0))
    cx, cy, cz = (float(v) for v in look_at)
    return dict(position=(cx, cy, cz + d), wxyz=(0.0, 1.0, 0.0, 0.0), fov=fov_r)


def plan_png(session) -> bytes:
    r = session.result
    ref_df = r.reference.data if r is not None and r.reference is not None else None
    pred_df = r.prediction.track.data if r is not None and r.prediction is not None else None
    names = (r.reference_label if r is not None and r.reference_label else "reference", "prediction — fitted set")
    iv = session.view.get("interval", 60.0)
    note = f"ship contours every {iv:g} s · grid and axes in metres (x north, y east)"
    img = None
    client = session.client
    if client is not None:
        try:
            cam = client.camera                    # (its size is what the browser reports)
            w, h = (min(max(int(v), 64), MAX_RENDER) for v in (cam.image_width, cam.image_height))
            height = float(cam.position[2] - cam.look_at[2])
            fov = float(cam.fov)
            if not (math.isfinite(height) and 1e-3 < height < 1e9 and 1e-4 < fov < math.pi
                    and all(math.isfinite(float(v)) and abs(float(v)) < 1e9 for v in cam.look_at)):
                raise ValueError("camera pose out of range")
            pose = render_pose(cam.look_at, height, fov)
            with session._scene_lock:
                session.plan.set_labels_visible(False)
                try:
                    arr = client.get_render(height=h, width=w, transport_format="jpeg", timeout=15.0, **pose)
                finally:
                    session.plan.set_labels_visible(True)
            arr = np.asarray(arr)
            if arr.ndim != 3 or arr.shape[0] > MAX_RENDER or arr.shape[1] > MAX_RENDER:
                raise ValueError(f"render of shape {arr.shape}")
            img = Image.fromarray(arr.astype(np.uint8, copy=False)).convert("RGB")
            mpp = 2 * height * math.tan(float(cam.fov) / 2) / img.size[1]
            centre = (float(cam.look_at[0]), float(cam.look_at[1]))
        except Exception:                                  # no answer from the browser: rasterise
            img = None
    img_from_browser = img is not None
    if img is None:
        img, mpp, centre = rasterise(ref_df, pred_df, session.ship.L, session.ship.particulars.B, iv)
    else:
        _ticks(img, centre, mpp, session.plan.grid_step)
    colors = None
    if img_from_browser:        # the legend of what the browser drew (baseline, envelope segments)
        entries = getattr(session.plan, "legend_entries", ())
        pal = {"baseline": BASE_RGB, "prediction outside": OUTSIDE_RGB, "prediction": PRED_RGB}
        if entries:
            names = list(entries)
            colors = [next((c for k, c in pal.items() if n.startswith(k)), REF_RGB) for n in names]
    img = _overlay(img, names, mpp, note, colors)
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue()
