"""Screenshot report: one PNG of the whole dashboard view at a chosen size and scale.

Not a browser screenshot: the session's current state is drawn here with Pillow (no headless
browser, no kaleido), laid out like the dashboard — a header with the status, on the left the IMO
table and the coefficient table (as the control and results panels), in the middle the plan view
(`snapshot.rasterise`, north up, with legend, north arrow and scale bar), on the right the
singular values and the per-coefficient RMS force summary.  The same picture whatever the user's
browser window is (or whether a browser is connected at all).
"""
from __future__ import annotations

import io
import math

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from shipid.engine.regression.terms import display_name

from . import figures as F
from .pipeline import EQS

SIZES = ("1920×1080", "2560×1440", "1600×1000", "1366×768", "1280×720")
SCALES = ("2×", "1×")
MAX_PIXELS = 2560 * 1440 * 4          # the largest picture drawn (2560 × 1440 at 2×: ~44 MB of RGB)
LEFT, RIGHT = 0.28, 0.29               # column widths (fractions of the width) beside the plan view
HEADER = 40                            # header height (logical px)

_INK, _GREY, _LINE, _PANEL = (34, 34, 34), (110, 110, 110), (222, 226, 230), (248, 249, 250)
_BRAND = (29, 53, 87)
_EQ_RGB = {eq: tuple(int(F.EQ_COLORS[eq][i:i + 2], 16) for i in (1, 3, 5)) for eq in EQS}
_OK, _MID, _BAD = (43, 138, 62), (230, 119, 0), (201, 42, 42)
_HL = (255, 243, 191)


def parse_size(size: str) -> tuple[int, int]:
    w, h = size.replace("x", "×").split("×")
    return int(w), int(h)


def parse_scale(scale: str) -> float:
    return float(scale.rstrip("×x"))


def _font(size: float, bold: bool = False):
    names = ("DejaVuSans-Bold.ttf", "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf") if bold else \
        ("DejaVuSans.ttf", "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")
    for name in names:
        try:
            return ImageFont.truetype(name, max(6, int(round(size))))
        except OSError:
            continue
    return ImageFont.load_default()


def _fmt(x, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}g}"


def _err_rgb(pct: float):
    a = abs(pct)
    return _OK if a < 5 else _MID if a < 25 else _BAD


class _Canvas:
    """A PIL drawing with a scale factor k (logical px -> image px)."""

    def __init__(self, w: int, h: int, k: float):
        self.k = k
        self.img = Image.new("RGB", (int(round(w * k)), int(round(h * k))), (255, 255, 255))
        self.d = ImageDraw.Draw(self.img)

    def text(self, x, y, s, size=11.0, rgb=_INK, bold=False, anchor="la", max_w=None):
        f = _font(size * self.k, bold)
        s = str(s)
        if max_w is not None:                      # shorten to the width given (logical px)
            while len(s) > 1 and self.d.textlength(s, font=f) > max_w * self.k:
                s = s[:-2] + "…"
        self.d.text((x * self.k, y * self.k), s, fill=rgb, font=f, anchor=anchor)

    def rect(self, x0, y0, x1, y1, fill=None, outline=None, width=1.0):
        self.d.rectangle([x0 * self.k, y0 * self.k, x1 * self.k, y1 * self.k], fill=fill, outline=outline,
                         width=max(1, int(round(width * self.k))))

    def line(self, pts, rgb, width=1.0):
        self.d.line([(x * self.k, y * self.k) for x, y in pts], fill=rgb, width=max(1, int(round(width * self.k))))

    def dot(self, x, y, r, rgb, filled=True):
        k = self.k
        self.d.ellipse([(x - r) * k, (y - r) * k, (x + r) * k, (y + r) * k], fill=rgb if filled else (255, 255, 255),
                       outline=rgb, width=max(1, int(round(1.3 * k))))


def _title(c: _Canvas, x, y, w, s):
    c.text(x, y, s, 12.5, _INK, bold=True, max_w=w)
    c.line([(x, y + 18), (x + w, y + 18)], _LINE)
    return y + 24


def _table(c: _Canvas, x, y, w, head, rows, widths, size, row_h, y_max, shade=None, colors=None):
    """Rows of text cells; widths: fractions of w; returns the y below the table."""
    xs = [x + sum(widths[:i]) * w for i in range(len(widths) + 1)]
    c.rect(x, y, x + w, y + row_h, fill=(241, 243, 245))
    for i, h in enumerate(head):
        c.text(xs[i] + 3, y + row_h / 2, h, size, _GREY, bold=True, anchor="lm", max_w=xs[i + 1] - xs[i] - 4)
    y += row_h
    for j, row in enumerate(rows):
        if y + row_h > y_max:
            c.text(x + 3, y + row_h / 2, f"… {len(rows) - j} more rows", size, _GREY, anchor="lm")
            return y + row_h
        if isinstance(row, str):                       # an equation header row
            c.rect(x, y, x + w, y + row_h, fill=_PANEL)
            c.text(x + 3, y + row_h / 2, row, size, _INK, bold=True, anchor="lm", max_w=w - 6)
        else:
            if shade is not None and shade[j]:
                c.rect(x, y, x + w, y + row_h, fill=_HL)
            for i, cell in enumerate(row):
                rgb = (colors[j][i] if colors is not None and colors[j][i] is not None else _INK)
                c.text(xs[i] + 3, y + row_h / 2, cell, size, rgb, anchor="lm", max_w=xs[i + 1] - xs[i] - 4)
        c.line([(x, y + row_h), (x + w, y + row_h)], (238, 238, 238))
        y += row_h
    return y


def _imo_rows(mr: dict, mp: dict) -> list:
    kind = mr.get("manoeuvre") or mp.get("manoeuvre")
    rows = []
    if kind == "turning":
        rows = [(lbl, unit, mr.get(k), mp.get(k)) for k, lbl, unit in F._TURN_ROWS]
    elif kind == "zigzag":
        a, b = mr.get("overshoot_deg") or [], mp.get("overshoot_deg") or []
        rows = [(f"Overshoot {i + 1}", "°", a[i] if i < len(a) else None, b[i] if i < len(b) else None)
                for i in range(max(len(a), len(b)))]
    imo_r, imo_p = mr.get("imo") or {}, mp.get("imo") or {}
    for key, name in F._IMO_NAMES.items():
        if key in imo_r or key in imo_p:
            ra, rb = imo_r.get(key) or {}, imo_p.get(key) or {}
            rows.append((f"IMO {name}", "", ra.get("value"), rb.get("value")))
    return rows


def _draw_left(c: _Canvas, session, r, x, y, w, h):
    y_max = y + h
    y = _title(c, x, y, w, f"Prediction: {r.reference_label or r.settings.manoeuvre}")
    mr, mp = r.metrics_ref or {}, r.metrics_pred or {}
    rows, colors = [], []
    for lbl, unit, a, b in _imo_rows(mr, mp):
        pct = (b - a) / abs(a) * 100 if a not in (None, 0) and b is not None else None
        rows.append((lbl, unit, _fmt(a), _fmt(b), "–" if pct is None else f"{pct:+.1f} %"))
        colors.append((None, _GREY, None, None, None if pct is None else _err_rgb(pct)))
    if r.prediction is not None and r.prediction.diverged:
        c.text(x, y, f"⚠ prediction {r.prediction.reason}", 10.5, _BAD, max_w=w)
        y += 16
    if rows:
        y = _table(c, x, y, w, ("Figure", "Unit", "Reference", "Prediction", "Diff."), rows,
                   (0.40, 0.08, 0.18, 0.18, 0.16), 10.0, 17, y_max, colors=colors) + 12
    else:
        c.text(x, y, "No IMO figures for this manoeuvre.", 10.5, _GREY)
        y += 22
    fit = r.fit
    tuned = "hand_tuned" in dict(fit.provenance)
    refined = "refine" in dict(fit.provenance)
    y = _title(c, x, y, w, "Coefficients" + (" — hand-tuned set" if tuned else "") + (" (refined)" if refined else ""))
    hl = session.panel.highlighted()
    hl_w = {n: wt for n, wt in hl.weights} if hl is not None else {}
    body, shade, colors = [], [], []
    eq_now = None
    for row in F.coefficient_rows(fit, session.ship):
        if row["equation"] != eq_now:
            eq_now = row["equation"]
            e = fit.equation(eq_now)
            body.append(f"{F.EQ_TITLES[eq_now]} — rank {e.rank}/{len(e.names)}")
            shade.append(False)
            colors.append(None)
        mark = " ⚠" if row["unresolved"] else ""
        on = hl is not None and row["equation"] == hl.equation and row["name"] in hl_w
        if on:
            mark += f"  {hl_w[row['name']]:+.2g}"
        body.append((display_name(row["name"], "unicode") + mark, _fmt(row["value"]), _fmt(row["primed"]),
                     _fmt(row["std_error"], 3), _fmt(row["ref"])))
        shade.append(on)
        colors.append((_MID if on else None, None, None, _GREY, _GREY))
    n = len(body) + 1
    row_h = max(9.0, min(17.0, (y_max - y - 4) / max(n, 1)))
    _table(c, x, y, w, ("Coefficient", "Value (SI)", "Primed ′", "Std. err.", "Ref. ′"), body,
           (0.28, 0.20, 0.18, 0.17, 0.17), row_h * 0.6, row_h, y_max, shade=shade, colors=colors)


def _draw_plan(c: _Canvas, session, r, x, y, w, h):
    from . import snapshot
    ref_df = r.reference.data if r.reference is not None else None
    pred_df = r.prediction.track.data if r.prediction is not None else None
    iv = session.view.get("interval", 60.0)
    k = c.k
    size = (max(64, int(w * k)), max(64, int(h * k)))
    img, mpp, _ = snapshot.rasterise(ref_df, pred_df, session.ship.L, session.ship.particulars.B, iv, size=size, k=k)
    names = [r.reference_label or "reference"] + (["prediction — fitted set"] if pred_df is not None else [])
    img = snapshot._overlay(img, names, mpp, f"ship contours every {iv:g} s · metres (x north, y east)", k=k)
    c.img.paste(img, (int(x * k), int(y * k)))
    c.rect(x, y, x + w, y + h, outline=_LINE)


def _draw_singular_values(c: _Canvas, r, x, y, w, h):
    y0 = _title(c, x, y, w, "Singular values (column-scaled)")
    px0, px1, py0, py1 = x + 44, x + w - 8, y0 + 4, y + h - 34
    eqs = [e for e in r.fit.equations if len(e.singular_values)]
    if not eqs:
        return
    vals = np.concatenate([np.asarray(e.singular_values, float) for e in eqs])
    vals = vals[vals > 0]
    lo = math.floor(math.log10(max(vals.min(), 1e-17))) if vals.size else -3
    hi = math.ceil(math.log10(vals.max())) if vals.size else 1
    hi = max(hi, lo + 1)
    n_max = max(len(e.singular_values) for e in eqs)
    thr = dict(r.thresholds)

    def pt(i, s):
        ly = math.log10(max(s, 10.0 ** lo))
        return (px0 + (i - 0.5) / n_max * (px1 - px0), py1 - (ly - lo) / (hi - lo) * (py1 - py0))

    c.rect(px0, py0, px1, py1, outline=(173, 181, 189))
    step = max(1, (hi - lo) // 6)
    for e10 in range(lo, hi + 1, step):
        _, yy = pt(1, 10.0 ** e10)
        c.line([(px0, yy), (px1, yy)], (233, 236, 239))
        c.text(px0 - 4, yy, f"1e{e10}", 8.5, _GREY, anchor="rm")
    for i in range(1, n_max + 1):
        xx, _ = pt(i, 1.0)
        c.text(xx, py1 + 3, str(i), 8.5, _GREY, anchor="ma")
    for e in eqs:
        rgb = _EQ_RGB[e.equation]
        s = np.asarray(e.singular_values, float)
        pts = [pt(i + 1, v) for i, v in enumerate(s)]
        shift = {"X": -3.0, "Y": 0.0, "N": 3.0}[e.equation]
        pts = [(px + shift, py) for px, py in pts]
        c.line(pts, rgb, 1.5)
        for i, (px, py) in enumerate(pts):
            c.dot(px, py, 3.2, rgb, filled=i < e.rank)
        t = thr.get(e.equation, e.threshold)
        if t and t > 0 and lo <= math.log10(t) <= hi:
            _, ty = pt(1, t)
            for xx in np.arange(px0, px1, 8):
                c.line([(xx, ty), (min(xx + 4, px1), ty)], rgb, 1.0)
    lx = px0
    for e in eqs:
        kappa = "∞" if not math.isfinite(e.condition_number) else f"{e.condition_number:.3g}"
        s = f"{e.equation}: rank {e.rank}/{len(e.singular_values)}, κ = {kappa}"
        c.line([(lx, y + h - 12), (lx + 14, y + h - 12)], _EQ_RGB[e.equation], 2.0)
        c.text(lx + 18, y + h - 12, s, 8.5, _INK, anchor="lm")
        lx += (w - 44) / 3


def _draw_forces(c: _Canvas, r, x, y, w, h, top: int = 8):
    y = _title(c, x, y, w, "RMS contribution per coefficient" + (f" — {r.forces_label}" if r.forces_label else ""))
    if not r.forces:
        c.text(x, y, "no force decomposition", 10.5, _GREY)
        return
    block = (h - 24) / 3
    for eq in EQS:
        ranking = F.contribution_ranking(r.forces, eq)[:top]
        if not ranking:
            y += block
            continue
        total = float(np.sqrt(np.mean(np.square(r.forces[eq]["hull_total"].to_numpy(float)))))
        sc, unit = F._si_scale(max(v for _, v in ranking) or 1e-30, eq == "N")
        c.text(x, y, f"{F.EQ_TITLES[eq]} · hull total RMS {total / sc:.3g} {unit}", 9.5, (68, 68, 68))
        bh = (block - 20) / max(len(ranking), 1)
        vmax = max(v for _, v in ranking) or 1.0
        bx0, bx1 = x + 58, x + w - 60
        for i, (name, v) in enumerate(ranking):
            by = y + 16 + i * bh
            c.text(bx0 - 4, by + bh / 2, display_name(name, "unicode"), min(9.5, bh * 0.8), _INK, anchor="rm")
            c.rect(bx0, by + bh * 0.15, bx0 + (bx1 - bx0) * v / vmax, by + bh * 0.85, fill=_EQ_RGB[eq])
            c.text(bx0 + (bx1 - bx0) * v / vmax + 3, by + bh / 2, f"{v / sc:.3g} {unit}", min(8.5, bh * 0.75), _GREY,
                   anchor="lm")
        y += block


def screenshot_png(session, size: tuple[int, int] = (1920, 1080), scale: float = 2.0) -> bytes:
    """PNG of the session's dashboard view: `size` logical px (width, height) drawn at `scale`."""
    w, h = (int(v) for v in size)
    if not (320 <= w <= 4096 and 240 <= h <= 4096 and 0.5 <= scale <= 4 and w * h * scale ** 2 <= MAX_PIXELS):
        raise ValueError(f"screenshot size {w}×{h} at {scale:g}× is out of range")
    r = session.result
    if r is None or r.fit is None:
        raise ValueError("nothing to show yet: the current settings give no fit")
    c = _Canvas(w, h, scale)
    s = r.settings
    c.rect(0, 0, w, HEADER, fill=_BRAND)
    ship = session.ship
    c.text(12, HEADER / 2, "shipid", 16, (255, 255, 255), bold=True, anchor="lm")
    c.text(76, HEADER / 2, f"· {ship.name}: L = {ship.L:g} m, B = {ship.particulars.B:g} m, scale 1:{ship.scale:g}  ·  "
           f"{s.preset}, {len(r.fit.coefficients)} coefficients on {len(s.tracks)} track(s), h = {s.h:g} s  ·  "
           f"t = {session.view.get('time', 0.0):.0f} s", 11, (230, 236, 245), anchor="lm", max_w=w - 90)
    pad = 10
    lw, rw = int(LEFT * w), int(RIGHT * w)
    body_y, body_h = HEADER + pad, h - HEADER - 2 * pad
    _draw_left(c, session, r, pad, body_y, lw - 2 * pad, body_h)
    _draw_plan(c, session, r, lw, body_y, w - lw - rw, body_h)
    rx = w - rw + pad
    sv_h = int(0.38 * body_h)
    _draw_singular_values(c, r, rx, body_y, rw - 2 * pad, sv_h)
    top = 8 if getattr(getattr(session.panel, "top", None), "value", False) else 10
    _draw_forces(c, r, rx, body_y + sv_h + 8, rw - 2 * pad, body_h - sv_h - 8, top=top)
    buf = io.BytesIO()
    c.img.save(buf, format="PNG", optimize=False)
    return buf.getvalue()


__all__ = ["SCALES", "SIZES", "parse_scale", "parse_size", "screenshot_png"]
