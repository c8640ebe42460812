"""`shipid validate` pictures: a self-contained HTML page (plotly, embedded) and a PNG (PIL) of each
track's plan view and time series, measured vs predicted at the measured condition vs replayed.

Pure presentation of an `engine.validate.Validation`; every number comes from the engine.
"""
from __future__ import annotations

import html
import io
import math

import numpy as np
import plotly.io as pio
from PIL import Image, ImageDraw
from plotly.offline import get_plotlyjs

from shipid.engine import columns as C
from shipid.engine.io.output import write_text

from .figures import PRED_COLOR, REF_COLOR, _base_layout, _fig
from .snapshot import _font, rasterise

REPLAY_COLOR = "#2b8a3e"
_RGB = {"measured": (29, 53, 87), "prediction": (232, 89, 12), "replay": (43, 138, 62)}
_SERIES = ((C.PSI, "ψ (deg)", 180 / math.pi), (C.R, "r (deg/s)", 180 / math.pi), (C.U, "u (m/s)", 1.0),
           (C.V, "v (m/s)", 1.0), (C.DELTA, "δ (deg)", 180 / math.pi))
_STYLE = {"measured": (REF_COLOR, "solid"), "prediction": (PRED_COLOR, "dash"), "replay": (REPLAY_COLOR, "dot")}


def _frames(tv):
    out = [("measured", tv.measured_track.data if tv.measured_track is not None else None)]
    out += [(r.label, r.track.data if r.track is not None else None) for r in tv.runs]
    return [(lab, df) for lab, df in out if df is not None and len(df) > 1]


def _plan(tv):
    traces = []
    for lab, df in _frames(tv):
        color, dash = _STYLE[lab]
        traces.append(dict(type="scatter", x=df[C.Y].to_numpy()[::4], y=df[C.X].to_numpy()[::4], mode="lines", name=lab,
                           line=dict(color=color, width=1.8, dash=dash)))
    lay = _base_layout(f"{tv.track}: plan view (north up)", hovermode="closest",
                       xaxis=dict(title=dict(text="y, east (m)")),
                       yaxis=dict(title=dict(text="x, north (m)"), scaleanchor="x", scaleratio=1))
    return _fig(traces, lay)


def _series(tv):
    n = len(_SERIES)
    lay, traces, gap = {}, [], 0.035
    h = (1 - gap * (n - 1)) / n
    for i, (col, label, k) in enumerate(_SERIES):
        ax = "" if i == 0 else str(i + 1)
        top = 1 - i * (h + gap)
        lay[f"yaxis{ax}"] = dict(domain=[top - h, top], title=dict(text=label, font=dict(size=10)))
        lay[f"xaxis{ax}"] = dict(anchor=f"y{ax}", matches="x" if i else None, showticklabels=(i == n - 1))
        for lab, df in _frames(tv):
            if col not in df:
                continue
            color, dash = _STYLE[lab]
            y = df[col].to_numpy()
            y = (np.unwrap(y) if col == C.PSI else y) * k
            traces.append(dict(type="scatter", x=df[C.T].to_numpy()[::2], y=y[::2], mode="lines", name=lab,
                               legendgroup=lab, showlegend=(i == 0), line=dict(color=color, width=1.4, dash=dash),
                               xaxis=f"x{ax}", yaxis=f"y{ax}"))
    lay[f"xaxis{n}"]["title"] = dict(text="t (s)")
    return _fig(traces, _base_layout(f"{tv.track}: time series", height=760, **lay))


def validation_html(val, ship) -> str:
    parts = [f"<h1>Validation of {html.escape(val.coefficients)}</h1>",
             f"<p class='meta'>ship {html.escape(ship.name)} (L = {ship.L:g} m, scale 1:{ship.scale:g}); "
             "prediction = the fitted set at each track's measured condition; replay = the fitted set driven by "
             "the track's measured rudder and rps</p>",
             "<pre>" + html.escape(val.table()) + "</pre>"]
    for tv in val.tracks:
        parts.append(f"<h2>{html.escape(tv.track)}</h2><p>{html.escape(tv.condition)}</p>")
        for fig in (_plan(tv), _series(tv)):
            parts.append(pio.to_html(fig, include_plotlyjs=False, full_html=False))
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>shipid validation</title>"
            f"<script>{get_plotlyjs()}</script><style>body{{font-family:Helvetica,Arial,sans-serif;max-width:1100px;"
            "margin:20px auto}} pre{font-size:12px;background:#f6f6f6;padding:8px}</style></head><body>"
            + "\n".join(parts) + "</body></html>")


def write_validation_html(val, ship, path, overwrite=False):
    return write_text(path, validation_html(val, ship), overwrite=overwrite, flag="--force")


def _chart(d: ImageDraw.ImageDraw, box, frames, col, label, k):
    x0, y0, x1, y1 = box
    d.rectangle(box, outline=(200, 200, 200))
    series = []
    for lab, df in frames:
        if col in df:
            y = df[col].to_numpy()
            series.append((lab, df[C.T].to_numpy(), (np.unwrap(y) if col == C.PSI else y) * k))
    if not series:
        return
    t_lo = min(s[1][0] for s in series)
    t_hi = max(s[1][-1] for s in series)
    v_lo = min(float(np.min(s[2])) for s in series)
    v_hi = max(float(np.max(s[2])) for s in series)
    if v_hi - v_lo < 1e-12:
        v_hi, v_lo = v_hi + 1, v_lo - 1
    pad = 0.06 * (v_hi - v_lo)
    v_lo, v_hi = v_lo - pad, v_hi + pad

    def px(t, v):
        return (x0 + (t - t_lo) / max(t_hi - t_lo, 1e-9) * (x1 - x0), y1 - (v - v_lo) / (v_hi - v_lo) * (y1 - y0))
    if v_lo < 0 < v_hi:
        d.line([px(t_lo, 0), px(t_hi, 0)], fill=(225, 225, 225))
    for lab, t, y in series:
        step = max(1, len(t) // 1200)
        d.line([px(a, b) for a, b in zip(t[::step], y[::step])], fill=_RGB[lab], width=2)
    f = _font(12)
    d.text((x0 + 4, y0 + 2), label, fill=(40, 40, 40), font=f)
    d.text((x0 + 4, y1 - 16), f"{v_lo:.3g}", fill=(110, 110, 110), font=f)
    d.text((x0 + 4, y0 + 16), f"{v_hi:.3g}", fill=(110, 110, 110), font=f)
    d.text((x1 - 90, y1 - 16), f"t {t_lo:.0f}-{t_hi:.0f} s", fill=(110, 110, 110), font=f)


def validation_png(val, ship, width=1600, row_height=620) -> bytes:
    """One row per track: plan view (measured vs prediction) on the left, psi, r, u, v on the right."""
    rows = len(val.tracks)
    img = Image.new("RGB", (width, row_height * rows + 40), (255, 255, 255))
    d = ImageDraw.Draw(img)
    d.text((12, 10), f"shipid validate {val.coefficients}: measured (blue), prediction at the measured condition "
           f"(orange), replay (green)", fill=(30, 30, 30), font=_font(16))
    plan_w = int(width * 0.42)
    for i, tv in enumerate(val.tracks):
        top = 40 + i * row_height
        frames = _frames(tv)
        meas = dict(frames).get("measured")
        pred = dict(frames).get("prediction", dict(frames).get("replay"))
        plan, _, _ = rasterise(meas, pred, ship.L, ship.particulars.B, 1e9, size=(plan_w, row_height - 10))
        img.paste(plan, (0, top))
        d.text((10, top + 6), tv.track, fill=(20, 20, 20), font=_font(14))
        n = 4
        ch = (row_height - 30) // n
        for j, (col, label, k) in enumerate(_SERIES[:n]):
            _chart(d, (plan_w + 20, top + 10 + j * ch, width - 14, top + 4 + (j + 1) * ch), frames, col, label, k)
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue()


def write_validation_png(val, ship, path, overwrite=False):

    from shipid.engine.io.output import check_output

    path = check_output(path, overwrite)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(validation_png(val, ship))
    tmp.replace(path)
    return path


def heading_figure(tv):
    """Measured vs predicted (and replayed) heading over time of one `TrackValidation` (None: empty)."""
    traces = []
    if tv is not None:
        for lab, df in _frames(tv):
            color, dash = _STYLE[lab]
            y = np.unwrap(df[C.PSI].to_numpy()) * 180 / math.pi
            traces.append(dict(type="scatter", x=df[C.T].to_numpy()[::2], y=y[::2], mode="lines", name=lab,
                               line=dict(color=color, width=1.6, dash=dash)))
    title = f"{tv.track}: heading, measured vs predicted" if tv is not None else "heading (press 'Validate')"
    return _fig(traces, _base_layout(title, xaxis=dict(title=dict(text="t (s)")),
                                     yaxis=dict(title=dict(text="ψ (deg)"))))


def track_tables_html(val) -> str:
    """One table per track: the engine's `Validation.table()` text of that track alone."""
    if val is None:
        return ""
    from shipid.engine.validate import Validation

    parts = [f"<p style='font-size:12px'>validation of <b>{html.escape(val.coefficients)}</b> "
             f"(ship {html.escape(val.ship)}) on {len(val.tracks)} track(s): measured, prediction at the measured "
             "condition, replay of the measured rudder and rps (differences in brackets)</p>"]
    for tv in val.tracks:
        text = Validation(val.coefficients, val.ship, (tv,)).table().split("\n", 2)[-1]
        parts.append(f"<h4 style='margin:6px 0 2px 0'>{html.escape(tv.track)}</h4>"
                     f"<pre style='font-size:10.5px;overflow-x:auto;background:#f6f6f6;padding:4px;margin:0'>"
                     f"{html.escape(text)}</pre>")
    return "".join(parts)
