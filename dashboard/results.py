"""The results panel of one session (right dock): coefficients, SVD diagnostics, manoeuvre, forces.

`ResultsPanel.show(results)` rebuilds only the outputs whose inputs changed (identity of the
cached engine objects) and keeps the last content of every output in ``self.content`` so tests
can read exactly what was sent to the browser.
"""
from __future__ import annotations

from . import figures as F
from .guard import bind
from .pipeline import EQS, PREDICTION


class ResultsPanel:
    def __init__(self, session, gui):
        self.s, self.gui = session, gui
        self.content: dict = {}        # output name -> last figure / html / markdown sent
        self._keys: dict = {}          # output name -> inputs it was built from
        self.panel = gui.add_panel()
        with self.panel.add_tab("Coefficients"):
            self.set_html = gui.add_html("")
            self.coef_html = gui.add_html(F.coefficient_table_html(None, session.ship))
            self.refcmp_html = gui.add_html("")
        with self.panel.add_tab("SVD"):
            self.sv_plot = gui.add_plotly(F.singular_values_figure(None), aspect=0.72)
            self.diag_html = gui.add_html("")
            self.unres_md = gui.add_markdown("")
        with self.panel.add_tab("Manoeuvre"):
            self.imo_html = gui.add_html("")
            self.ts_plot = gui.add_plotly(F.time_series_figure(None, None), aspect=1.35)
        with self.panel.add_tab("Refinement"):
            self.refine_html = gui.add_html(F.refinement_html(None))
        with self.panel.add_tab("Baseline"):
            self.base_html = gui.add_html(F.baseline_html(None, None, None, None, session.ship))
        with self.panel.add_tab("Forces"):
            self.forces_on = gui.add_dropdown("Forces on", ("(automatic)",), initial_value="(automatic)",
                                              hint="kinematics the contributions c_i·φ_i are evaluated on: the fitted "
                                                   "data of a selected track, or the predicted manoeuvre")
            self.top = gui.add_checkbox("8 largest only", False, hint="show only the 8 largest contributions (RMS)")
            self.forces_md = gui.add_markdown("")
            self.f_summary = gui.add_plotly(F.forces_summary_figure(None), aspect=0.75)
            self.f_plot = {eq: gui.add_plotly(F.forces_figure(None, eq), aspect=0.62) for eq in EQS}
        quiet = session.controls.quiet
        bind(self.forces_on, lambda e: self._on_forces_on(), session, quiet)
        bind(self.top, lambda e: self.s.request(), session, quiet)

    def release(self) -> None:
        """Forget the content sent (the session ended)."""
        self.content.clear()
        self._keys.clear()

    def _on_forces_on(self):
        v = self.forces_on.value
        self.s.set(forces_on="" if v == "(automatic)" else PREDICTION if v.startswith("predicted") else v)

    def dock(self):
        self.panel.dock_right()

    def _changed(self, name: str, *inputs) -> bool:
        """True (and remember the inputs) unless every input is the same object / equal scalar tuple."""
        old = self._keys.get(name)
        plain = (tuple, int, float, str, bool, type(None))
        if old is not None and len(old) == len(inputs) and all(
                a is b or (isinstance(a, plain) and type(a) is type(b) and a == b) for a, b in zip(old, inputs)):
            return False
        self._keys[name] = inputs
        return True

    def _send(self, name: str, handle, value):
        self.content[name] = value
        if hasattr(handle, "figure"):
            handle.figure = value
        else:
            handle.content = value

    def show(self, r, part: str = "all") -> list[str]:
        """Push the results (``part='fit'``: only the outputs of the fit); returns the names sent."""
        ship = self.s.ship
        sent = []
        fit = r.fit
        if self._changed("coefficients", fit):
            self._send("coefficients", self.coef_html, F.coefficient_table_html(fit, ship))
            sent.append("coefficients")
        if self._changed("set_banner", fit, r.refine):
            self._send("set_banner", self.set_html, F.set_banner_html(fit, r.refine))
            sent.append("set_banner")
        thr = r.thresholds
        if self._changed("singular_values", fit, thr):
            self._send("singular_values", self.sv_plot, F.singular_values_figure(fit, dict(thr)))
            self._send("diagnostics", self.diag_html, F.diagnostics_html(fit))
            sent += ["singular_values", "diagnostics"]
        self.show_refinement(r.refine)
        if part == "fit":
            return sent
        if self._changed("unresolved", fit, r.weak):
            self._send("unresolved", self.unres_md, F.weak_directions_markdown(fit, r.weak))
            sent.append("unresolved")
        if self._changed("reference_forces", r.reference_forces):
            self._send("reference_forces", self.refcmp_html, F.reference_forces_html(r.reference_forces))
            sent.append("reference_forces")
        errors = tuple(e for e in r.errors if e[0] != "forces")
        if self._changed("imo", r.metrics_ref, r.metrics_pred, r.prediction, errors):
            self._send("imo", self.imo_html, F.imo_table_html(r.metrics_ref, r.metrics_pred, r.prediction, errors))
            sent.append("imo")
        if self._changed("time_series", r.reference, r.prediction):
            pred_df = r.prediction.track.data if r.prediction is not None else None
            ref_df = self.s.pipeline.kinematics(r.reference, r.settings.h) if r.reference is not None else None
            self._send("time_series", self.ts_plot,
                       F.time_series_figure(ref_df, pred_df, ref_name=r.reference_label or "reference",
                                            pred_name="prediction (fitted set)"))
            sent.append("time_series")
        base = self.s.baseline
        base_pred = self.s.baseline_prediction(r) if base is not None else None
        if self._changed("baseline", base, fit, base_pred, r.metrics_pred):
            m_base = self.s.pipeline.metrics(base_pred.track) if base_pred is not None else None
            self._send("baseline", self.base_html, F.baseline_html(base, fit, r.metrics_pred, m_base, ship))
            sent.append("baseline")
        top = 8 if self.top.value else None
        if self._changed("forces", r.forces, top):
            self._send("forces_summary", self.f_summary, F.forces_summary_figure(r.forces, r.forces_label, top=top))
            for eq in EQS:
                self._send(f"forces_{eq}", self.f_plot[eq], F.forces_figure(r.forces, eq, r.forces_label, top=top))
            msg = [e[1] for e in r.errors if e[0] == "forces"]
            self._send("forces_note", self.forces_md,
                       (f"Contributions on the **{r.forces_label}**. Click legend entries to toggle curves."
                        if r.forces else "") + (f"\n\n⚠ {msg[0]}" if msg else ""))
            sent.append("forces")
        self._sync_forces_options(r)
        return sent

    def show_refinement(self, refined=None) -> None:
        """The Refinement tab (also called by the session while a refinement runs)."""
        job = self.s.refine_job
        state = (job.state, round(job.fraction, 2)) if job is not None else None
        if self._changed("refinement", refined, state):
            self._send("refinement", self.refine_html, F.refinement_html(refined, job))

    def _sync_forces_options(self, r):
        opts = ("(automatic)",) + tuple(r.settings.tracks) + ("predicted manoeuvre",)
        if tuple(self.forces_on.options) != opts:
            with self.s.controls.quiet:
                self.forces_on.options = opts
                want = r.settings.forces_on
                self.forces_on.value = ("predicted manoeuvre" if want == PREDICTION else
                                        want if want in opts else "(automatic)")
