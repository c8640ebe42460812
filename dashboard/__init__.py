"""shipid browser dashboard (viser + plotly); imports the engine, never the reverse.

Modules, one concern each:
    app        ``main(host, port, tracks_dir, ship_name)`` and `Dashboard` (one `Session` per browser)
    session    per-client state, debounced recompute worker, notifications, exports, uploads
    guard      server-side checks of what browsers send (values, uploads) and the `Limits`
    uploads    reading an uploaded track in a child process (memory cap, timeout)
    pipeline   settings -> fit -> prediction -> metrics / force decomposition (memoised engine calls)
    controls   the control panel (data, model, numerics, plan view, export)
    results    the results panel (coefficients, SVD, manoeuvre, forces)
    figures    plotly figures and HTML tables: pure functions of engine results
    scene      the plan view in the 3-D scene (north up, metres)
    refinement background output-error refinement (RefineJob) and hand tuning (tune_fit)
    report     self-contained HTML report (plotly.js embedded)
    snapshot   PNG of the plan view
"""
