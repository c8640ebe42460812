"""Plotly figures and HTML tables of engine results: pure functions, no GUI state.

Figures are built with explicit axis domains (no ``make_subplots``, which costs ~60 ms) and with
decimated series so that a full refresh serialises in a few milliseconds.
"""
from __future__ import annotations

import html
import math

import numpy as np
import plotly.graph_objects as go

from shipid.engine import columns as C
from shipid.engine.regression import reference_primed
from shipid.engine.regression.terms import display_name, parse_term, si_unit

EQ_COLORS = {"X": "#1f77b4", "Y": "#2ca02c", "N": "#d62728"}
REF_COLOR = "#1d3557"        # reference: dark blue
PRED_COLOR = "#e8590c"       # prediction: orange
FONT = dict(family="Inter, Helvetica, Arial, sans-serif", size=11, color="#222")
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
           "#7f7f7f", "#bcbd22", "#17becf", "#393b79", "#637939", "#8c6d31", "#843c39",
           "#7b4173", "#3182bd")
_DEG = 180.0 / math.pi


_AXIS = dict(gridcolor="#e9ecef", linecolor="#adb5bd", zerolinecolor="#ced4da", ticks="outside",
             tickcolor="#adb5bd", ticklen=3, automargin=True, title=dict(standoff=6))
#: a small explicit template (the full plotly_white template costs ~20 ms per figure to validate/copy)
TEMPLATE = dict(layout=dict(paper_bgcolor="white", plot_bgcolor="white", xaxis=_AXIS, yaxis=_AXIS,
                            colorway=list(("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd")),
                            hoverlabel=dict(font=dict(size=11))))


def _fig(data: list, layout: dict) -> go.Figure:
    """A plotly Figure from plain trace/layout dicts without validation (~10x faster); the dicts
    are built here, so they are valid by construction (checked in the tests with validation)."""
    return go.Figure(data=data, layout=layout, _validate=False)


def _base_layout(title: str, **kw) -> dict:
    lay = dict(template=TEMPLATE, font=FONT, title=dict(text=title, x=0.01, xanchor="left",
                                                        font=dict(size=13)),
               margin=dict(l=62, r=12, t=42, b=44), hovermode="x unified",
               legend=dict(orientation="h", yanchor="bottom", y=1.0, xanchor="right", x=1.0,
                           font=dict(size=10)))
    lay.update(kw)
    return lay


def _decimate(a: np.ndarray, n: int = 600) -> np.ndarray:
    step = max(1, int(math.ceil(len(a) / n)))
    return a[::step]


def _f32(a) -> np.ndarray:
    """float32 arrays: half the bytes and half the serialisation time of float64 (plotly base64)."""
    return np.asarray(a, dtype=np.float32)


def _x(t: np.ndarray) -> dict:
    """x0/dx for a uniform time grid (one array less per trace), else the float32 array."""
    t = np.asarray(t, float)
    if len(t) > 2:
        d = np.diff(t)
        if np.allclose(d, d[0], rtol=1e-6, atol=1e-9):
            return dict(x0=float(t[0]), dx=float(d[0]))
    return dict(x=_f32(t))


# ---------------------------------------------------------------------------------- SVD

def singular_values_figure(result, thresholds: dict | None = None) -> go.Figure:
    """Singular values of the column-scaled regression matrix per equation (log scale), the
    truncation threshold as a dashed line, kept values filled, discarded values open."""
    thresholds = dict(thresholds or {})
    traces = []
    tiny = 1e-17
    for e in (result.equations if result is not None else ()):
        s = np.asarray(e.singular_values, float)
        if s.size == 0:
            continue
        idx = np.arange(1, s.size + 1)
        kept = idx <= e.rank
        shift = {"X": -0.12, "Y": 0.0, "N": 0.12}[e.equation]     # Y and N often coincide: side by side
        col = EQ_COLORS[e.equation]
        kappa = "∞" if not math.isfinite(e.condition_number) else f"{e.condition_number:.3g}"
        name = f"{e.equation}: rank {e.rank}/{s.size}, κ = {kappa}"
        y = np.maximum(s, tiny)
        traces.append(dict(type="scatter", x=idx + shift, y=y, mode="lines+markers", name=name, legendgroup=e.equation,
                                 line=dict(color=col, width=1.5), uid=f"sv{e.equation}",
                                 marker=dict(size=np.where(kept, 7, 9), color=np.where(kept, col, "white").tolist(),
                                             line=dict(color=col, width=1.5)),
                                 customdata=idx, hovertemplate=f"{e.equation}: σ%{{customdata}} = %{{y:.3e}}<extra></extra>"))
        thr = thresholds.get(e.equation, e.threshold)
        if thr and thr > 0:
            traces.append(dict(type="scatter", x=[0.6, s.size + 0.4], y=[thr, thr], mode="lines", name=f"{e.equation} threshold",
                                     legendgroup=e.equation, showlegend=False, uid=f"thr{e.equation}",
                                     line=dict(color=col, width=1.2, dash="dash"),
                                     hovertemplate=f"{e.equation} threshold %{{y:.2e}}<extra></extra>"))
    fig = _fig(traces, _base_layout(
        "Singular values of the column-scaled regression matrix", hovermode="closest",
        legend=dict(orientation="h", yanchor="top", y=-0.2, x=0, font=dict(size=10)),
        margin=dict(l=62, r=12, t=36, b=86),
        xaxis=dict(title=dict(text="index i (–)"), dtick=1, zeroline=False),
        yaxis=dict(title=dict(text="σᵢ (–)"), type="log", exponentformat="power"),
        annotations=[dict(text="dashed: truncation threshold · open markers: discarded", xref="paper",
                          yref="paper", x=0, y=1.0, yanchor="bottom", showarrow=False,
                          font=dict(size=9, color="#666"))]))
    return fig


# ---------------------------------------------------------------------------------- tables

_TABLE_CSS = (
    "<style>"
    ".sid-t{border-collapse:collapse;width:100%;font-size:11.5px;font-family:Inter,Helvetica,Arial,sans-serif}"
    ".sid-t th{background:#f1f3f5;text-align:right;padding:3px 6px;border-bottom:1px solid #ccc;position:sticky;top:0}"
    ".sid-t th:first-child,.sid-t td:first-child{text-align:left}"
    ".sid-t th:last-child,.sid-t td:last-child{padding-right:18px}"  # clear of the panel's scrollbar
    ".sid-t td{padding:2px 6px;text-align:right;border-bottom:1px solid #eee;font-variant-numeric:tabular-nums;"
    "white-space:nowrap}"
    ".sid-t tr.eq td{background:#f8f9fa;font-weight:600;text-align:left;color:#333}"
    ".sid-t .u{color:#777;font-size:10.5px}"
    ".sid-ok{color:#2b8a3e}.sid-mid{color:#e67700}.sid-bad{color:#c92a2a;font-weight:600}"
    ".sid-note{font-size:11px;color:#555;margin:4px 0 8px 0}"
    ".sid-nc{color:#868e96}"
    ".sid-banner{background:#fff4e6;border-left:4px solid #e8590c;padding:6px 8px;margin:4px 0 8px 0;font-size:12px}"
    ".sid-t tr.sid-hl td{background:#fff3bf}.sid-t tr.sid-hl td:first-child{box-shadow:inset 4px 0 #f08c00}"
    ".sid-w{color:#e67700;font-size:10.5px;font-weight:600}"
    ".sid-hlnote{background:#fff9db;border-left:4px solid #f08c00;padding:5px 8px;margin:4px 0 6px 0;font-size:11.5px}"
    ".sid-err{background:#fff5f5;border-left:4px solid #c92a2a;padding:6px 8px;margin:4px 0 8px 0;font-size:12px}"
    "</style>")


def _fmt(x, digits=4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–" if x is None else str(x)
    if x == 0:
        return "0"
    return f"{x:.{digits}g}" if 1e-3 <= abs(x) < 1e5 else f"{x:.{digits - 1}e}"


_SUP = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


def pretty_unit(unit: str) -> str:
    """'kg s/m^2' -> 'kg s/m²'."""
    import re
    return re.sub(r"\^(-?\d+)", lambda m: m.group(1).translate(_SUP), unit)


def _err_class(pct: float) -> str:
    a = abs(pct)
    return "sid-ok" if a < 5 else "sid-mid" if a < 25 else "sid-bad"


def coefficient_rows(result, ship) -> list[dict]:
    """One dict per coefficient: name, equation, unit, value, primed, std_error, ref, err_pct, unresolved."""
    if result is None:
        return []
    nd = dict(result.nondimensional)
    ref = reference_primed(ship, result.names) if ship.hull is not None else {}
    weak = {n for e in result.equations for u in e.unresolved for n, _ in u.weights}
    rows = []
    for name, val in result.coefficients:
        r = ref.get(name)
        p = nd[name]
        err = (p - r) / abs(r) * 100.0 if r not in (None, 0) else None
        rows.append(dict(name=name, equation=parse_term(name).equation, unit=si_unit(name), value=val,
                         primed=p, std_error=result.std_error(name), ref=r, err_pct=err,
                         unresolved=name in weak))
    return rows


def coefficient_table_html(result, ship, highlight=None) -> str:
    """The coefficient table.  Where every coefficient of the set has an MMG counterpart the Error
    column compares them one by one; otherwise the first-order equivalents are shown for
    orientation and the Error column is marked "not comparable" (the comparison is at force
    level, `reference_forces_html`).  highlight: a weak direction (`pipeline.Direction`) whose
    coefficients are highlighted (rows of class ``sid-hl``, with their weight)."""
    if result is None:
        return _TABLE_CSS + "<div class='sid-err'>No fit: see the notification for the reason.</div>"
    from .pipeline import comparable_one_to_one
    hl = ({n: w for n, w in highlight.weights} if highlight is not None else {})
    rows = coefficient_rows(result, ship)
    has_ref = any(r["ref"] is not None for r in rows)
    one_to_one = has_ref and comparable_one_to_one(result.names, ship)
    head = ["Coefficient", "Value (SI)", "Unit", "Primed ′", "Std. error (SI)"]
    rec = getattr(result, "ensemble", None)
    if rec is not None:
        head.append(f"{100 * rec.level:g} % interval (SI)")
    if has_ref:
        head += ["Reference ′", "Error" if one_to_one else "Error: <span class='sid-nc'>not comparable</span>"]
    out = [_TABLE_CSS]
    if highlight is not None:
        out.append(f"<div class='sid-hlnote'>Highlighted: {html.escape(direction_label(highlight))} — the weight "
                   "of each coefficient in the direction (primed, largest = 1) is shown after its name.</div>")
    out += ["<table class='sid-t'><thead><tr>", *[f"<th>{h}</th>" for h in head], "</tr></thead><tbody>"]
    eq_now = None
    for r in rows:
        if r["equation"] != eq_now:
            eq_now = r["equation"]
            e = result.equation(eq_now)
            r2 = "–" if e.r2 is None else f"{e.r2:.6f}"
            eq_title = {'X': 'Surge force X', 'Y': 'Sway force Y', 'N': 'Yaw moment N'}[eq_now]
            out.append(f"<tr class='eq'><td colspan='{len(head)}'>{eq_title}"
                       f" <span class='u'>— rank {e.rank}/{len(e.names)}, R² = {r2}</span></td></tr>")
        mark = (" <span title='part of an unresolved direction (see SVD tab)' style='color:#e67700'>⚠</span>"
                if r["unresolved"] else "")
        w = hl.get(r["name"]) if r["equation"] == (highlight.equation if highlight is not None else None) else None
        if w is not None:
            mark += f" <span class='sid-w'>{'−' if w < 0 else '+'}{abs(w):.2g}</span>"
        cells = [f"{display_name(r['name'], 'html')}{mark}", _fmt(r["value"]),
                 f"<span class='u'>{html.escape(pretty_unit(r['unit']))}</span>", _fmt(r["primed"]), _fmt(r["std_error"], 3)]
        if rec is not None:
            iv = rec.interval(r["name"])
            cells.append("–" if iv is None else f"{_fmt(iv[0], 3)} … {_fmt(iv[1], 3)}")
        if has_ref:
            if r["ref"] is None:
                cells += ["–", "–"]
            elif not one_to_one:
                cells += [f"<span class='sid-nc'>{_fmt(r['ref'])}</span>", "<span class='sid-nc'>n/c</span>"]
            else:
                pct = r["err_pct"]
                cells += [_fmt(r["ref"]), "–" if pct is None else f"<span class='{_err_class(pct)}'>{pct:+.1f} %</span>"]
        tr = (f"<tr class='sid-hl' data-coef='{html.escape(r['name'])}'>" if w is not None else "<tr>")
        out.append(tr + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    out.append("</tbody></table>")
    if one_to_one:
        note = ("Primed values: forces by ½ρLdU², moments by ½ρL²dU² (U = approach speed). Reference: the ship "
                "file's MMG derivatives (engine.identify.mmg_equivalent); every coefficient of this set has one.")
    elif has_ref:
        note = ("Primed values: forces by ½ρLdU², moments by ½ρL²dU² (U = approach speed). This set does not map "
                "1:1 onto the ship file's MMG derivatives (it has terms the MMG model lacks, which share the "
                "force with the matching ones), so its coefficients are <b>not comparable</b> one by one: the "
                "grey reference values are first-order equivalents for orientation; the comparison is at force "
                "level below.")
    else:
        note = "Primed values: forces by ½ρLdU², moments by ½ρL²dU² (U = approach speed)."
    if rec is not None:
        note += (f" Interval: {100 * rec.level:g} % {rec.interval_rule} bootstrap interval of the {len(rec.members)} "
                 f"members ({rec.method}"
                 + (f", {rec.failed} failed" if rec.failed else "") + ").")
    out.append(f"<div class='sid-note'>{note}</div>")
    return "".join(out)


def reference_forces_html(ref_forces) -> str:
    """RMS difference of the fitted hull force from the MMG reference hull force over the fitted
    data, per equation (`pipeline.reference_force_difference`)."""
    if not ref_forces:
        return ""
    out = [_TABLE_CSS, "<table class='sid-t' style='margin-top:4px'><thead><tr><th>Hull force vs MMG reference "
           "(fitted data)</th><th>RMS difference</th><th>RMS reference</th><th>Difference</th></tr></thead><tbody>"]
    for eq, diff, ref in ref_forces:
        unit = "N m" if eq == "N" else "N"
        pct = 100.0 * diff / ref if ref > 0 else None
        cell = "–" if pct is None else f"<span class='{_err_class(pct)}'>{pct:.2f} %</span>"
        out.append(f"<tr><td>{EQ_TITLES[eq]}</td><td>{_fmt(diff, 3)} <span class='u'>{unit}</span></td>"
                   f"<td>{_fmt(ref, 3)} <span class='u'>{unit}</span></td><td>{cell}</td></tr>")
    out.append("</tbody></table><div class='sid-note'>Hull force: the sum of the fitted contributions; "
               "reference: the ship file's MMG hull force with the added-mass terms the regression keeps on "
               "the hull side (X_H − m_x u̇ + m_y v r, Y_H − m_y v̇ − m_x u r, N_H − J_z ṙ), on the same rows. "
               "Difference relative to the reference's RMS.</div>")
    return "".join(out)


def diagnostics_html(result) -> str:
    if result is None:
        return ""
    head = ["Equation", "Rows", "Rank", "κ (scaled)", "κ (unscaled)", "Residual RMS", "R²"]
    out = [_TABLE_CSS, "<table class='sid-t'><thead><tr>", *[f"<th>{h}</th>" for h in head], "</tr></thead><tbody>"]
    for e in result.equations:
        unit = "N m" if e.equation == "N" else "N"
        out.append("<tr>" + "".join(f"<td>{c}</td>" for c in [
            f"<b style='color:{EQ_COLORS[e.equation]}'>{e.equation}</b>", e.n_rows, f"{e.rank}/{len(e.names)}",
            _fmt(e.condition_number, 3), _fmt(e.condition_number_unscaled, 3),
            f"{_fmt(e.residual_rms, 3)} <span class='u'>{unit}</span>",
            "–" if e.r2 is None else f"{e.r2:.6f}"]) + "</tr>")
    out.append("</tbody></table>")
    warn = [f"{e.equation}: {w}" for e in result.equations for w in e.warnings]
    if warn:
        out.append("<div class='sid-banner'>" + "<br>".join(html.escape(w) for w in warn) + "</div>")
    return "".join(out)


_SUB = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")


def _sci(x: float) -> str:
    """1.2·10⁻³"""
    if not (x > 0 and math.isfinite(x)):
        return "0"
    e = math.floor(math.log10(x))
    m = x / 10 ** e
    return f"{m:.2g}·10{str(e).translate(_SUP)}" if e else f"{m:.2g}"


def direction_words(d) -> str:
    """One weak direction in words, its combination written once."""
    comb = ""
    for k, (n, w) in enumerate(d.weights[:5]):
        sign = ("−" if w < 0 else "") if k == 0 else (" − " if w < 0 else " + ")
        coef = "" if abs(abs(w) - 1) < 5e-4 else f"{abs(w):.3g} "
        comb += f"{sign}{coef}{display_name(n, 'unicode')}′"
    if len(d.weights) > 5:
        comb += " …"
    names = [display_name(n, "unicode") + "′" for n, _ in d.weights]
    if len(d.weights) == 1:
        what = f"{names[0]} on its own"
    elif len(d.weights) == 2:
        what = f"{names[0]} and {names[1]} together: the data barely separate them along {comb}"
    else:
        what = f"the combination {comb}"
    if d.discarded:
        how = ("⚠ discarded by the chosen rank — the fit sets it to zero" if d.by_rank else
               "⚠ below the threshold — the fit sets it to zero")
    elif d.rel < 1e-2:
        how = "weakly determined"
    else:
        how = "determined"
    return f"{how}: {what}"


def direction_label(d) -> str:
    """A weak direction in one line (the SVD tab's highlight choice): equation, σᵢ/σ_max, coefficients."""
    names = ", ".join(display_name(n, "unicode") + "′" for n, _ in d.weights[:6]) + (" …" if len(d.weights) > 6 else "")
    return f"{'⚠ ' if d.discarded else ''}{d.equation} σ{str(d.index).translate(_SUB)}/σ_max = {_sci(d.rel)}: {names}"


def weak_directions_markdown(result, weak=()) -> str:
    """The weakest directions of every equation, always (smallest scaled singular values, at
    least WEAK_K per equation and every one the fit discarded), flagged where below the threshold."""
    if result is None:
        return ""
    from .pipeline import WEAK_K
    lines = [f"**Weakest directions** — per equation the {WEAK_K} smallest singular values σᵢ/σ_max of the "
             "column-scaled regression matrix, and what the data leave undetermined there"]
    by_eq = {}
    for d in weak:
        by_eq.setdefault(d.equation, []).append(d)
    for e in result.equations:
        ds = sorted(by_eq.get(e.equation, ()), key=lambda d: d.rel)
        if not ds:
            continue
        for d in ds:
            lines.append(f"- **{d.equation}** σ{str(d.index).translate(_SUB)}/σ_max = {_sci(d.rel)}"
                         f" — {direction_words(d)}")
    if not weak:
        for e in result.equations:           # (the weakest directions could not be computed)
            for u in e.unresolved:
                lines.append(f"- **{e.equation}** (σ = {u.singular_value:.2e}): {u.words}")
    n_flag = sum(1 for d in weak if d.discarded)
    lines.append("" if n_flag else "\nNone is below the threshold: every equation has full rank with the current "
             "threshold / rank.")
    return "\n".join(lines)


def unresolved_markdown(result) -> str:
    """The directions the fit discarded (engine words), each combination once."""
    if result is None:
        return ""
    lines = ["**Unresolved directions** — coefficient combinations the selected data cannot determine"]
    for e in result.equations:
        for u in e.unresolved:
            lines.append(f"- **{e.equation}** (σ = {u.singular_value:.2e}): {u.words}")
    if len(lines) == 1:
        lines.append("- none with the current threshold / rank")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------- IMO

_TURN_ROWS = (("advance_L", "Advance", "L"), ("transfer_L", "Transfer", "L"),
              ("tactical_diameter_L", "Tactical diameter", "L"),
              ("steady_turning_diameter_L", "Steady turning diameter", "L"),
              ("time_to_90_s", "Time to 90° heading change", "s"),
              ("time_to_180_s", "Time to 180° heading change", "s"),
              ("initial_turning_distance_L", "Distance to 10° heading change", "L"))
_IMO_NAMES = {"advance": "Advance ≤ 4.5 L", "tactical_diameter": "Tactical diameter ≤ 5 L",
              "initial_turning": "Initial turning ≤ 2.5 L",
              "zigzag_10_first_overshoot": "10/10 first overshoot", "zigzag_10_second_overshoot": "10/10 second overshoot",
              "zigzag_20_first_overshoot": "20/20 first overshoot ≤ 25°"}


def imo_table_html(metrics_ref: dict | None, metrics_pred: dict | None, prediction=None,
                   errors: tuple = (), labels: tuple = ("Reference", "Prediction")) -> str:
    out = [_TABLE_CSS]
    for stage, msg in errors:
        out.append(f"<div class='sid-err'><b>{html.escape(stage)}:</b> {html.escape(msg)}</div>")
    if prediction is not None and prediction.diverged:
        why = prediction.reason.split(": ", 1)[-1] if ": " in prediction.reason else prediction.reason
        out.append(f"<div class='sid-banner'><b>Prediction diverged at t = {prediction.t_stop:.1f} s</b> "
                   f"({html.escape(why)}). The fitted set is unstable for this manoeuvre; the curves stop "
                   "there.</div>")
    mr, mp = metrics_ref or {}, metrics_pred or {}
    kind = mr.get("manoeuvre") or mp.get("manoeuvre")
    rows = []
    if kind == "turning":
        rows = [(lbl, unit, mr.get(k), mp.get(k)) for k, lbl, unit in _TURN_ROWS]
    elif kind == "zigzag":
        n = max(len(mr.get("overshoot_deg") or []), len(mp.get("overshoot_deg") or []))
        for i in range(n):
            a = (mr.get("overshoot_deg") or [])[i:i + 1]
            b = (mp.get("overshoot_deg") or [])[i:i + 1]
            rows.append((f"Overshoot {i + 1}", "°", a[0] if a else None, b[0] if b else None))
        rows.append(("Distance to 10° heading change", "L", mr.get("initial_turning_distance_L"),
                     mp.get("initial_turning_distance_L")))
    if rows:
        out.append(f"<table class='sid-t'><thead><tr><th>Figure</th><th>Unit</th><th>{labels[0]}</th>"
                   f"<th>{labels[1]}</th><th>Difference</th></tr></thead><tbody>")
        for lbl, unit, a, b in rows:
            d = "–"
            if a is not None and b is not None and a != 0:
                pct = (b - a) / abs(a) * 100
                d = f"<span class='{_err_class(pct)}'>{pct:+.1f} %</span>"
            out.append(f"<tr><td>{lbl}</td><td><span class='u'>{unit}</span></td><td>{_fmt(a)}</td>"
                       f"<td>{_fmt(b)}</td><td>{d}</td></tr>")
        out.append("</tbody></table>")
    imo_r, imo_p = mr.get("imo") or {}, mp.get("imo") or {}
    keys = [k for k in _IMO_NAMES if k in imo_r or k in imo_p]
    if keys:
        out.append("<table class='sid-t' style='margin-top:6px'><thead><tr><th>IMO MSC.137(76)</th><th>Limit</th>"
                   f"<th>{labels[0]}</th><th>{labels[1]}</th></tr></thead><tbody>")
        for k in keys:
            a, b = imo_r.get(k) or {}, imo_p.get(k) or {}
            lim = a.get("limit", b.get("limit"))
            unit = {"deg": "°"}.get(a.get("unit", b.get("unit", "")), a.get("unit", b.get("unit", "")))

            def cell(c):
                if not c or c.get("value") is None:
                    return "–"
                ok = c.get("pass")
                sym = "<span class='sid-ok'>✓</span>" if ok else "<span class='sid-bad'>✗</span>"
                return f"{_fmt(c['value'])} {sym}"
            out.append(f"<tr><td>{_IMO_NAMES[k]}</td><td>{_fmt(lim)} <span class='u'>{unit}</span></td>"
                       f"<td>{cell(a)}</td><td>{cell(b)}</td></tr>")
        out.append("</tbody></table>")
    if not rows and not keys:
        notes = (mr.get("notes") or []) + (mp.get("notes") or [])
        msg = "; ".join(dict.fromkeys(notes)) or "no rudder manoeuvre"
        out.append(f"<div class='sid-note'>No IMO figures for this manoeuvre ({html.escape(msg)}).</div>")
    return "".join(out)


# ---------------------------------------------------------------------------------- baseline

def baseline_html(baseline, fit, metrics_cur, metrics_base, ship) -> str:
    """Baseline vs current, side by side: coefficients (difference), singular values, IMO figures."""
    if baseline is None:
        return (_TABLE_CSS + "<div class='sid-note'>No baseline. <b>Pin as baseline</b> (left panel, "
                "<i>Baseline</i>) keeps the current fit; the next fits are compared with it here and its "
                "prediction is drawn in the plan view (violet).</div>")
    out = [_TABLE_CSS, f"<div class='sid-note'><b>Baseline {html.escape(baseline.label)}</b>, pinned at "
           f"{html.escape(baseline.when)}; tracks {html.escape(', '.join(baseline.settings.tracks))}.</div>"]
    if fit is None:
        out.append("<div class='sid-err'>No current fit to compare.</div>")
        return "".join(out)
    b, c = dict(baseline.fit.coefficients), dict(fit.coefficients)
    names = list(dict.fromkeys([n for n, _ in baseline.fit.coefficients] + [n for n, _ in fit.coefficients]))
    out.append("<table class='sid-t'><thead><tr><th>Coefficient</th><th>Baseline (SI)</th><th>Current (SI)</th>"
               "<th>Difference</th></tr></thead><tbody>")
    n_changed = 0
    for n in names:
        vb, vc = b.get(n), c.get(n)
        if vb is not None and vc is not None:
            if vb == vc:
                d = "<span class='sid-ok'>same</span>"
            else:
                n_changed += 1
                pct = (vc - vb) / abs(vb) * 100 if vb else float("inf")
                d = f"<span class='{_err_class(pct)}'>{pct:+.2f} %</span>" if math.isfinite(pct) else "new ≠ 0"
        else:
            n_changed += 1
            d = "<span class='sid-mid'>" + ("off now" if vc is None else "new") + "</span>"
        out.append(f"<tr><td>{display_name(n, 'html')}</td><td>{'off' if vb is None else _fmt(vb)}</td>"
                   f"<td>{'off' if vc is None else _fmt(vc)}</td><td>{d}</td></tr>")
    out.append("</tbody></table>")
    out.append(f"<div class='sid-note'>{n_changed} of {len(names)} coefficients differ.</div>")
    out.append("<table class='sid-t'><thead><tr><th>Equation</th><th>Rank (baseline → current)</th>"
               "<th>κ baseline</th><th>κ current</th><th>σ_min/σ_max baseline</th><th>σ_min/σ_max current"
               "</th></tr></thead><tbody>")
    for eb in baseline.fit.equations:
        ec = fit.equation(eb.equation)

        def rel(e):
            return _fmt(e.singular_values[-1] / e.singular_values[0], 3) if e.singular_values else "–"
        out.append(f"<tr><td><b style='color:{EQ_COLORS[eb.equation]}'>{eb.equation}</b></td>"
                   f"<td>{eb.rank}/{len(eb.names)} → {ec.rank}/{len(ec.names)}</td>"
                   f"<td>{_fmt(eb.condition_number, 3)}</td><td>{_fmt(ec.condition_number, 3)}</td>"
                   f"<td>{rel(eb)}</td><td>{rel(ec)}</td></tr>")
    out.append("</tbody></table><div style='height:6px'></div>")
    out.append(imo_table_html(metrics_base, metrics_cur, labels=("Baseline", "Current")))
    return "".join(out)


# ---------------------------------------------------------------------------------- time series

def _stacked(n: int, gap: float = 0.035) -> tuple[list, dict]:
    h = (1.0 - gap * (n - 1)) / n
    doms, lay = [], {}
    for i in range(n):
        top = 1.0 - i * (h + gap)
        doms.append((top - h, top))
    for i, d in enumerate(doms):
        k = "" if i == 0 else str(i + 1)
        lay[f"yaxis{k}"] = dict(domain=list(d), anchor=f"x{k}", zeroline=False)
        lay[f"xaxis{k}"] = dict(anchor=f"y{k}", showticklabels=(i == n - 1), zeroline=False)
        if i:
            lay[f"xaxis{k}"]["matches"] = "x"
    lay[f"xaxis{n if n > 1 else ''}"]["title"] = dict(text="t (s)")
    return doms, lay


TS_ROWS = ((C.U, "u (m/s)", 1.0), (C.V, "v (m/s)", 1.0), (C.R, "r (°/s)", _DEG), (C.PSI, "ψ (°)", _DEG),
           (C.DELTA, "δ (°)", _DEG))


#: time-series rows -> the column of the band table (engine.bands: angles already in degrees)
BAND_COLS = {C.U: "u_mps", C.V: "v_mps", C.R: "r_degps", C.PSI: "psi_deg", C.DELTA: "delta_deg"}
BAND_FILL = "rgba(232, 89, 12, 0.18)"


def _band_traces(bands, col: str, ax: str) -> list:
    """The prediction band of one time-series row: lower edge, then the upper edge filled to it."""
    key = BAND_COLS.get(col)
    if bands is None or not bands.drawn or key is None:
        return []
    d = bands.time
    t = _decimate(d[C.T].to_numpy())
    lo, hi = _decimate(d[key + "_lo"].to_numpy()), _decimate(d[key + "_hi"].to_numpy())
    name = f"{100 * bands.level:g} % band"
    common = dict(type="scatter", **_x(t), mode="lines", line=dict(width=0, color=BAND_FILL), xaxis=f"x{ax}",
                  yaxis=f"y{ax}", legendgroup="band", hoverinfo="skip")
    return [dict(common, y=_f32(lo), showlegend=False, uid=f"{col}-blo"),
            dict(common, y=_f32(hi), fill="tonexty", fillcolor=BAND_FILL, name=name, showlegend=False,
                 uid=f"{col}-bhi")]


def time_series_figure(ref_df, pred_df, ref_name="reference", pred_name="prediction", bands=None) -> go.Figure:
    """Stacked time series; bands: engine.bands.TrackBands of the prediction (drawn behind it)."""
    _, lay = _stacked(len(TS_ROWS))
    traces = []
    for i, (col, label, k) in enumerate(TS_ROWS):
        ax = "" if i == 0 else str(i + 1)
        lay[f"yaxis{ax}"]["title"] = dict(text=label, font=dict(size=10))
        traces += _band_traces(bands, col, ax)
        for df, name, color, dash in ((ref_df, ref_name, REF_COLOR, "solid"), (pred_df, pred_name, PRED_COLOR, "dash")):
            if df is None or col not in df.columns:
                continue
            t = _decimate(df[C.T].to_numpy())
            y = _decimate(df[col].to_numpy())
            y = (np.unwrap(y) if col == C.PSI else y) * k
            traces.append(dict(type="scatter", **_x(t), y=_f32(y), mode="lines", name=name, legendgroup=name, showlegend=(i == 0),
                                     line=dict(color=color, width=1.6, dash=dash), xaxis=f"x{ax}", yaxis=f"y{ax}",
                                     uid=f"{col}-{name[:4]}", hovertemplate="%{y:.4g}"))
    title = "Time series — reference vs prediction"
    if bands is not None and bands.drawn:     # in the title: a third legend entry would wrap onto it
        title += f" (shaded: {100 * bands.level:g} % band)"
    lay = _base_layout(title, **lay)
    lay["margin"] = dict(l=62, r=12, t=48, b=40)
    return _fig(traces, lay)


# ---------------------------------------------------------------------------------- forces

def _si_scale(vmax: float, moment: bool) -> tuple[float, str]:
    base = "N m" if moment else "N"
    for k, p in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if vmax >= k:
            return k, p + base
    return 1.0, base


EQ_TITLES = {"X": "Surge force X", "Y": "Sway force Y", "N": "Yaw moment N"}


CURSOR_NAME = "time cursor"


def time_cursor(t: float | None, t_range: tuple | None) -> list[dict]:
    """The layout shapes of a vertical line at time t (the plan view's time slider); hidden when t
    is outside `t_range` (layout shapes count in plotly's autorange: it would widen the axis)."""
    if t is None or t_range is None:
        return []
    inside = t_range[0] - 1e-9 <= t <= t_range[1] + 1e-9
    return [dict(type="line", name=CURSOR_NAME, xref="x", yref="paper", x0=float(t), x1=float(t), y0=0.0, y1=1.0,
                 visible=bool(inside), layer="above", line=dict(color="#7048e8", width=1.5, dash="dot"))]


def forces_figure(parts: dict | None, eq: str, label: str = "", top: int | None = None,
                  cursor: float | None = None) -> go.Figure:
    """Per-coefficient contributions c_i·φ_i to one equation over time (thesis Figs. 8.9–8.16),
    with the hull total, the known (propeller + rudder) force and the rigid-body side; `cursor`:
    a vertical line at that time (the time slider's)."""
    if not parts or eq not in parts:
        return _fig([], _base_layout(f"{EQ_TITLES[eq]} — no data"))
    df = parts[eq]
    step = max(1, int(math.ceil(len(df) / 600)))
    df = df.iloc[::step] if step > 1 else df
    t = df[C.T].to_numpy()
    xs = _x(t)
    coef = [c for c in df.columns if c not in (C.T, "hull_total", "known", "rigid_body")]
    if top:
        rms = {c: float(np.sqrt(np.mean(df[c].to_numpy() ** 2))) for c in coef}
        coef = sorted(coef, key=lambda c: -rms[c])[:top]
    extra = [c for c in ("hull_total", "known", "rigid_body") if c in df.columns]
    vmax = max([float(np.max(np.abs(df[c].to_numpy()))) for c in coef + extra] + [1e-30])
    k, unit = _si_scale(vmax, eq == "N")
    traces = []
    for i, c in enumerate(coef):
        traces.append(dict(type="scatter", **xs, y=_f32(df[c].to_numpy() / k), mode="lines", name=display_name(c, "html"),
                                 uid=f"f{c}", line=dict(width=1.3, color=PALETTE[i % len(PALETTE)]),
                                 hovertemplate="%{y:.4g}"))
    styles = {"hull_total": ("hull total Σ", dict(color="#000", width=2.2)),
              "known": ("propeller + rudder", dict(color="#868e96", width=1.8, dash="dash")),
              "rigid_body": ("rigid body (inertia)", dict(color="#000", width=1.4, dash="dot"))}
    for c in extra:
        name, line = styles[c]
        traces.append(dict(type="scatter", **xs, y=_f32(df[c].to_numpy() / k), mode="lines", name=name, uid=f"f{c}", line=line,
                                 hovertemplate="%{y:.4g}"))
    title = f"{EQ_TITLES[eq]} — contributions on {label}" if label else EQ_TITLES[eq]
    lay = _base_layout(title, hovermode="x", xaxis=dict(title=dict(text="t (s)")),
                       yaxis=dict(title=dict(text=f"{eq} contribution ({unit})")),
                       legend=dict(orientation="v", x=1.01, y=1.0, xanchor="left", font=dict(size=10)),
                       margin=dict(l=62, r=8, t=36, b=40),
                       shapes=time_cursor(cursor, (float(t[0]), float(t[-1])) if len(t) else None))
    return _fig(traces, lay)


def contribution_ranking(parts: dict | None, eq: str) -> list[tuple[str, float]]:
    """[(coefficient, RMS of its contribution c_i·φ_i), ...] of one equation, largest first."""
    if not parts or eq not in parts:
        return []
    df = parts[eq]
    coef = [c for c in df.columns if c not in (C.T, "hull_total", "known", "rigid_body")]
    rms = [(c, float(np.sqrt(np.mean(np.square(df[c].to_numpy(float)))))) for c in coef]
    return sorted(rms, key=lambda cr: -cr[1])


def forces_summary_figure(parts: dict | None, label: str = "", top: int | None = None) -> go.Figure:
    """Per equation, each coefficient's RMS contribution on the chosen kinematics as a sorted
    bar chart (largest on top; the `top` largest only if given), with the hull total's RMS for scale."""
    traces, lay = [], {}
    doms = ((0.0, 0.28), (0.36, 0.64), (0.72, 1.0))
    annotations = []
    for i, eq in enumerate(EQS_ORDER):
        ranking = contribution_ranking(parts, eq)
        if top:
            ranking = ranking[:top]
        k = "" if i == 0 else str(i + 1)
        if ranking:
            total = float(np.sqrt(np.mean(np.square(parts[eq]["hull_total"].to_numpy(float)))))
            sc, unit = _si_scale(max(v for _, v in ranking) or 1e-30, eq == "N")
            names = [display_name(c, "html") for c, _ in ranking][::-1]
            vals = [v / sc for _, v in ranking][::-1]
            pct = [100 * v / total if total > 0 else 0.0 for _, v in ranking][::-1]
            traces.append(dict(type="bar", orientation="h", x=vals, y=names, name=eq, uid=f"rms{eq}",
                               marker=dict(color=EQ_COLORS[eq]), xaxis=f"x{k}", yaxis=f"y{k}", showlegend=False,
                               customdata=pct,
                               hovertemplate=f"%{{y}}: %{{x:.4g}} {unit} (%{{customdata:.0f}} % of the hull total's RMS)"
                                             "<extra></extra>"))
            lay[f"xaxis{k}"] = dict(domain=list(doms[i]), anchor=f"y{k}", title=dict(text=f"RMS {eq} ({unit})"),
                                    zeroline=False, rangemode="tozero")
            annotations.append(dict(text=f"{EQ_TITLES[eq]} · hull total RMS {total / sc:.3g} {unit}", xref="paper",
                                    yref="paper", x=doms[i][0], y=1.0, yanchor="bottom", xanchor="left",
                                    showarrow=False, font=dict(size=10, color="#444")))
        else:
            lay[f"xaxis{k}"] = dict(domain=list(doms[i]), anchor=f"y{k}")
        lay[f"yaxis{k}"] = dict(anchor=f"x{k}", automargin=True, tickfont=dict(size=10), type="category")
    title = "RMS contribution per coefficient" + (f" — {label}" if label else "")
    layout = _base_layout(title, hovermode="closest", bargap=0.25, annotations=annotations,
                          margin=dict(l=50, r=10, t=48, b=40), **lay)
    return _fig(traces, layout)


EQS_ORDER = ("X", "Y", "N")


# ---------------------------------------------------------------------------------- plan (report)

def plan_figure(ref_df, pred_df, contours_ref=None, contours_pred=None, ref_name="reference",
                pred_name="prediction", bands=None) -> go.Figure:
    """Plan view for the HTML report: east to the right, north up, equal scale, metres; bands: the
    envelope of the prediction over a bootstrap ensemble (engine.bands.TrackBands)."""
    traces = []
    if bands is not None and bands.drawn:
        poly = bands.plan[:: max(1, len(bands.plan) // 3000)]
        traces.append(dict(type="scatter", x=list(poly[:, 1]) + [poly[0, 1]], y=list(poly[:, 0]) + [poly[0, 0]],
                           mode="lines", fill="toself", fillcolor=BAND_FILL, line=dict(width=0.5, color=BAND_FILL),
                           name=f"{100 * bands.level:g} % envelope of the prediction", hoverinfo="skip"))
    for df, name, color, dash, cont in ((ref_df, ref_name, REF_COLOR, "solid", contours_ref),
                                        (pred_df, pred_name, PRED_COLOR, "dash", contours_pred)):
        if df is None:
            continue
        traces.append(dict(type="scatter", x=_decimate(df[C.Y].to_numpy(), 1500), y=_decimate(df[C.X].to_numpy(), 1500),
                                 mode="lines", name=name, line=dict(color=color, width=1.8, dash=dash)))
        if cont is not None and len(cont):
            xs, ys = [], []
            for poly in cont:
                xs += list(poly[:, 0]) + [poly[0, 0], None]
                ys += list(poly[:, 1]) + [poly[0, 1], None]
            traces.append(dict(type="scatter", x=xs, y=ys, mode="lines", fill="toself", name=f"{name} contours",
                                     line=dict(color=color, width=1), opacity=0.6, showlegend=False,
                                     hoverinfo="skip"))
    lay = _base_layout("Plan view (north up)", hovermode="closest",
                       xaxis=dict(title=dict(text="y, east (m)"), zeroline=False),
                       yaxis=dict(title=dict(text="x, north (m)"), scaleanchor="x", scaleratio=1, zeroline=False))
    return _fig(traces, lay)


# ---------------------------------------------------------------------------------- refinement, hand tuning

def set_banner_html(fit, refined=None) -> str:
    """What the coefficient table shows: the SVD fit, the refined set (output error) and/or a
    hand-tuned one; '' for a plain SVD fit."""
    if fit is None:
        return ""
    prov = dict(fit.provenance)
    parts = []
    if "refine" in prov:
        info = dict(prov["refine"])
        parts.append(f"<b>Refined set</b> (output error, {html.escape(str(info.get('status', 'accepted')))}): objective "
                     f"{_fmt(info.get('objective_before'), 3)} → {_fmt(info.get('objective_after'), 3)}"
                     + ("; factors " + ", ".join(f"{html.escape(n)} {v:.4g}" for n, v in fit.factors)
                        if fit.factors else ""))
    elif refined is not None:
        parts.append(f"<b>SVD set</b> — refinement {html.escape(refined.result.status)}: "
                     f"{html.escape(refined.result.reason)}")
    if "hand_tuned" in prov:
        ch = dict(prov["hand_tuned"]).get("changes", ())
        parts.append("<b>Hand-tuned</b>: " + ", ".join(
            f"{display_name(c['coefficient'], 'html')} ×{c['factor']:.2f}" for c in ch))
    if not parts:
        return ""
    return _TABLE_CSS + "<div class='sid-banner'>" + "<br>".join(parts) + "</div>"


def refinement_html(refined, job=None) -> str:
    """The Refinement tab: status and reason, the multiple-shooting RMS per track and signal before
    and after, the factors, the largest coefficient changes and how the standard manoeuvres moved."""
    from shipid.engine.refine.settings import SIGNALS
    if refined is None:
        msg = "No refinement of the current fit yet: <b>Refine (output error)</b> in the control panel."
        if job is not None and job.active:
            msg = f"Refinement running: {html.escape(job.text)} ({100 * job.fraction:.0f} %)."
        elif job is not None and job.state in ("cancelled", "failed"):
            msg = f"Last refinement {job.state}: {html.escape(job.text)}. The SVD fit is shown."
        return _TABLE_CSS + f"<div class='sid-note'>{msg}</div>"
    res = refined.result
    cls = "sid-banner" if res.accepted else "sid-err"
    head = (f"<div class='{cls}'><b>Refinement {html.escape(res.status)}</b>"
            + (f": {html.escape(res.reason)}" if res.reason else "")
            + f"<br>objective {_fmt(res.cost_before, 4)} → {_fmt(res.cost_after, 4)}, {res.evaluations} evaluations, "
            f"{res.seconds:.1f} s · " + ("the refined set is used for predictions and tables"
                                          if res.accepted else "the SVD set is kept") + "</div>")
    cols = "".join(f"<th>{s} ({html.escape(u)})<br>before</th><th>after</th>" for s, u in SIGNALS)
    rows = []
    for te in res.tracks:
        cells = []
        for s, _ in SIGNALS:
            b, a = te.before[s], te.after[s]
            cl = "sid-ok" if a < b * 0.999 else "sid-bad" if a > b * 1.001 else ""
            cells.append(f"<td>{_fmt(b, 3)}</td><td class='{cl}'>{_fmt(a, 3)}</td>")
        div = ""
        if te.diverged_before or te.diverged_after:
            div = f" <span class='u'>diverged segments {len(te.diverged_before)} → {len(te.diverged_after)}</span>"
        rows.append(f"<tr><td>{html.escape(te.track)}{div}</td>" + "".join(cells) + "</tr>")
    table = ("<div class='sid-note'>Multiple-shooting RMS error per track (before = SVD set, after = refined)</div>"
             f"<table class='sid-t sid-refine'><thead><tr><th>Track</th>{cols}</tr></thead><tbody>"
             + "".join(rows) + "</tbody></table>")
    ch = sorted(res.changes, key=lambda c: -abs(c[2] - c[1]) / max(abs(c[1]), 1e-12))
    ch_rows = "".join(f"<tr><td>{display_name(n, 'html') if n[0] in 'XYN' else html.escape(n)}</td><td>{_fmt(a)}</td>"
                      f"<td>{_fmt(b)}</td><td>{(b - a) / abs(a) * 100 if a else 0:+.1f} %</td></tr>"
                      for n, a, b in ch[:12])
    changes = ("<div class='sid-note'>Largest changes (SI; factors dimensionless)</div><table class='sid-t'><thead><tr>"
               "<th>Parameter</th><th>SVD</th><th>refined</th><th>change</th></tr></thead><tbody>"
               f"{ch_rows}</tbody></table>")
    checks = ""
    if res.checks:
        checks = "<div class='sid-note'>Standard manoeuvres with the refined set: " + "; ".join(
            f"{html.escape(c[0])} {'<b>diverges</b>' if c[1] else 'ok'}" for c in res.checks) + "</div>"
    return _TABLE_CSS + head + table + changes + checks + _shifts_html(res.shifts)


def _shifts_html(shifts) -> str:
    """The standard manoeuvres' tactical diameters and overshoots, SVD set -> refined set, with the
    share of each outside the fitted envelope; a large move there is marked (engine Shift.large)."""
    if not shifts:
        return ""
    names = {"tactical_diameter_L": ("Tactical diameter", "L"), "overshoot_1_deg": ("Overshoot 1", "°"),
             "overshoot_2_deg": ("Overshoot 2", "°")}
    rows = []
    for sh in sorted(shifts, key=lambda x: not x.large):
        name, unit = names.get(sh.figure, (sh.figure, ""))
        ch = f"{100 * sh.change:+.1f} %" if unit == "L" else f"{sh.change:+.2f}°"
        cl = " class='sid-bad'" if sh.large else ""
        rows.append(f"<tr{cl}><td>{html.escape(sh.manoeuvre)}</td><td>{name}</td><td>{_fmt(sh.svd, 3)} {unit}</td>"
                    f"<td>{_fmt(sh.refined, 3)} {unit}</td><td>{ch}</td><td>{100 * sh.outside:.0f} %</td></tr>")
    n_large = sum(sh.large for sh in shifts)
    note = (f"{n_large} moved where the fitted data do not reach (highlighted): nothing in the fit says whether "
            "the refined or the SVD set is right there; a trial there decides it." if n_large else
            "No large move outside the fitted data.")
    return ("<div class='sid-note'>Standard manoeuvres, SVD set → refined set. " + note + "</div>"
            "<table class='sid-t sid-shifts'><thead><tr><th>Manoeuvre</th><th>Figure</th><th>SVD</th><th>refined</th>"
            "<th>change</th><th>outside envelope</th></tr></thead><tbody>" + "".join(rows) + "</tbody></table>")


# ---------------------------------------------------------------------------------- uncertainty

def bands_html(bands, note: str = "") -> str:
    """The IMO figures of the prediction with their band over the bootstrap ensemble, and how many
    members diverged (never hidden); `note` when an ensemble exists but gives no band here."""
    if bands is None:
        return f"<div class='sid-note'>{html.escape(note)}</div>" if note else ""
    names = {"advance_L": "Advance", "transfer_L": "Transfer", "tactical_diameter_L": "Tactical diameter",
             "overshoot_1_deg": "Overshoot 1", "overshoot_2_deg": "Overshoot 2"}
    units = {"advance_L": "L", "transfer_L": "L", "tactical_diameter_L": "L", "overshoot_1_deg": "°",
             "overshoot_2_deg": "°"}
    cls = "sid-note" if bands.drawn else "sid-banner"
    out = [_TABLE_CSS, f"<div class='{cls}'><b>Bootstrap bands:</b> {html.escape(bands.reason)}.</div>"]
    f = bands.figures
    if bands.drawn and f is not None and len(f):
        out.append(f"<table class='sid-t'><thead><tr><th>Figure</th><th>Unit</th><th>Prediction</th>"
                   f"<th>{100 * bands.level:g} % band</th></tr></thead><tbody>")
        for _, r in f.iterrows():
            out.append(f"<tr><td>{names.get(r.figure, r.figure)}</td><td><span class='u'>{units.get(r.figure, '')}"
                       f"</span></td><td>{_fmt(r.point)}</td><td>{_fmt(r.lo)} … {_fmt(r.hi)}</td></tr>")
        out.append("</tbody></table>")
    return "".join(out)
