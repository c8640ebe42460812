"""Manoeuvre-design advice in the dashboard (issue 10): the results tab 'Advice'.

"Advise next trial" runs `engine.advise.advise` of the session's current SVD fit on the tracks
merged into it, on the session's task executor (not the recompute worker, so the GUI stays
responsive), and shows the ranked candidate trials with what each adds: the smallest scaled
singular value per equation after / before, the log-det gain, and which weak directions it
resolves, in words.  The dashboard adds no physics: the ranking is the engine's (docs/advise.md).
"""
from __future__ import annotations

import html
import math

from shipid.engine.errors import InputError

RANK_BY = {"smallest singular value": "min_sv", "D-optimality (log det)": "d_opt",
           "smallest singular value per minute": "min_sv_per_min", "log det per minute": "d_opt_per_min",
           "certainty of the predicted manoeuvre": "target"}
INTRO = ("**Which trial next?** Each candidate trial is predicted with the current SVD fit, its regression "
         "rows are added to those of the selected tracks, and the candidates are ranked by what they add "
         "(docs/advise.md).")
TOP = 8


def _f(x, digits: int = 3) -> str:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return "–"
    return "–" if not math.isfinite(x) else f"{x:.{digits}g}"


def advice_html(adv, top: int = TOP) -> str:
    """The ranked table (units in the header) and the words for the first `top` trials."""
    if adv is None:
        return ""
    eqs = list(adv.before)
    tgt = adv.target is not None
    head = ("<tr><th>#</th><th>Trial</th><th>Duration (s)</th>" + ("<th>target sd (×)</th>" if tgt else "")
            + "<th>σ<sub>min</sub> gain (×)</th>"
            + "".join(f"<th>{eq} (×)</th>" for eq in eqs) + "<th>log det gain</th></tr>")
    rows, words = [], []
    for _, r in adv.table.head(top).iterrows():
        if r["diverged"]:
            rows.append(f"<tr><td>{r['rank']}</td><td>{html.escape(str(r['trial']))}</td>"
                        f"<td>{_f(r['duration_s'], 4)}</td><td colspan='{len(eqs) + 2 + tgt}'>not rated</td></tr>")
            words.append(f"<li><b>{html.escape(str(r['trial']))}</b>: not rated: {html.escape(str(r['reason']))}</li>")
            continue
        rows.append(f"<tr><td>{r['rank']}</td><td>{html.escape(str(r['trial']))}</td><td>{_f(r['duration_s'], 4)}</td>"
                    + (f"<td><b>{_f(r['target_ratio'])}</b></td>" if tgt else "")
                    + f"<td>{'<b>' if not tgt else ''}{_f(r['min_sv_gain'])}{'</b>' if not tgt else ''}</td>"
                    + "".join(f"<td>{_f(r[f'ratio_{eq}'])}</td>" for eq in eqs)
                    + f"<td>{_f(r['d_opt'])}</td></tr>")
        words.append(f"<li><b>{html.escape(str(r['trial']))}</b>: {html.escape(str(r['resolves']))}</li>")
    before = ", ".join(f"{eq} {mn:.2e}" for eq, (mn, _) in adv.before.items())
    if tgt:
        out = adv.target.get("outside_envelope", 0.0)
        before += (f". Target: {adv.target['label']} = {adv.target['value']:.4g}"
                   + (f" ({100 * out:.0f} % of it outside the fitted envelope: an extrapolation)" if out > 0 else "")
                   + f", linearised sd now {adv.target['sd']:.3g}")
    return ("<div class='sid-note'>" + html.escape(f"Ranked by {adv.by}: {adv.criterion}. Current smallest scaled "
                                                   f"singular values: {before}.") + "</div>"
            + "<table class='sid-t sid-advice'><thead>" + head + "</thead><tbody>" + "".join(rows)
            + "</tbody></table>"
            + "<div class='sid-note'><b>What each adds</b> to the weakest directions of the current fit "
            + "(primed; " + "; ".join(html.escape(f"{d.label} = {d.combination}"
                                                   + (", unresolved" if d.unresolved else "")) for d in adv.weak)
            + "):</div>"
            + "<ol style='margin:2px 0 6px 18px;padding:0;font-size:12px'>" + "".join(words) + "</ol>"
            + (f"<div class='sid-note'>{len(adv.table) - top} more candidates ranked lower.</div>"
               if len(adv.table) > top else ""))


def target_of(manoeuvre_key: str):
    """The advice target for the dashboard's predicted manoeuvre: (manoeuvre, figure) of a standard
    turning circle (tactical diameter) or zig-zag (first overshoot); InputError otherwise."""
    from shipid.engine.advise import TARGET_FIGURES
    from shipid.engine.sim import TurningCircle, ZigZag

    from .pipeline import STANDARD

    kind, _, name = manoeuvre_key.partition(":")
    man = STANDARD[name][1] if kind == "std" and name in STANDARD else None
    if isinstance(man, TurningCircle):
        return man, TARGET_FIGURES["turning"]
    if isinstance(man, ZigZag):
        return man, TARGET_FIGURES["zigzag"]
    raise InputError("ranking by the certainty of the predicted manoeuvre needs a standard turning circle or "
                     "zig-zag in 'Predict' (Data tab)")


def compute_advice(session, by: str):
    """The engine's advice for the session's current SVD fit (raises InputError with the reason)."""
    from shipid.engine.advise import advise

    session.wait_idle(10.0)
    r = session.result
    if r is None or r.svd_fit is None:
        raise InputError("no fit to advise on: the current settings give no fit")
    tracks = [session.tracks[n] for n in r.settings.tracks if n in session.tracks]
    target = target_of(r.settings.manoeuvre) if by == "target" else None
    return advise(r.svd_fit, tracks, session.ship, by=by, target=target)


__all__ = ["RANK_BY", "INTRO", "advice_html", "compute_advice"]
