"""Identification (the fit): tracks -> regression matrices -> coefficients with SVD diagnostics (thesis ch. 6).

Per equation (thesis eqs. 6.1-6.8, with the rigid-body terms about midship, docs/identification.md#regression-equations):

    sum X_i phi_i + X_P + X_R = m (udot - v r - x_G r^2)
    sum Y_i phi_i + Y_R       = m (vdot + u r + x_G rdot)
    sum N_i phi_i + N_R       = I_z rdot + m x_G (vdot + u r),     I_z = I_zG + m x_G^2

i.e. A x = b with A the regressors and b the rigid-body side minus the known forces.  With
``xg=False`` the origin is taken at the CG (x_G = 0, I_z = I_zG), as the thesis effectively does.

Solving: the columns of A are scaled to unit norm, A_s = U S V^T, and x_s = V S^+ U^T b with the
singular values below ``rcond * s_max`` (or beyond a chosen rank) discarded, optionally with ridge
filter factors s^2 / (s^2 + k); then x = x_s / ||a_j||.  The discarded right singular vectors are the
*unresolved directions*: coefficient combinations the data cannot determine.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from ..errors import InputError
from ..ship import Ship, check_ship_for_tracks
from ..ship.files import ship_document
from ..track import Track
from .data import KN, KX, KY, default_h, default_h_rule, mmg_coupling, regression_data, rigid_body_side
from .settings import FitSettings
from .solve import EquationFit, solve_equation
from .terms import TermSet, is_mmg_form, nondimensional_factor, parse_term, regressor


@dataclass(frozen=True, repr=False)
class FitResult:
    """A fitted coefficient set with its diagnostics (what a coefficient file holds).

    ``to_frame()`` gives the coefficient table, ``summary()`` the text the CLI prints; in a
    notebook the set shows itself as that table.
    """
    ship: str
    set_name: str
    names: tuple                         # all fitted + fixed coefficient names, in set order
    coefficients: tuple                  # ((name, SI value), ...)
    nondimensional: tuple                # ((name, primed value), ...)
    equations: tuple                     # EquationFit for X, Y, N
    settings: FitSettings
    provenance: tuple                    # ((key, value), ...)
    xg: bool = True
    factors: tuple = ()                  # ((name, value), ...) rudder/propeller factors (engine/factors.py)
    ensemble: object = None              # EnsembleRecord of a bootstrap (engine/ensemble.py), or None

    @property
    def coefficient_dict(self) -> dict:
        return dict(self.coefficients)

    @property
    def primed_dict(self) -> dict:
        return dict(self.nondimensional)

    def equation(self, eq: str) -> EquationFit:
        return next(e for e in self.equations if e.equation == eq)

    def std_error(self, name: str) -> float | None:
        for e in self.equations:
            if name in e.names:
                return e.std_errors[e.names.index(name)]
        return None

    def to_frame(self) -> pd.DataFrame:
        """One row per coefficient (index: name): equation, SI value, unit, primed value, standard
        error (SI; NaN for a fixed coefficient), fixed (bool)."""
        from .terms import si_unit

        nd = dict(self.nondimensional)
        fixed = {n for e in self.equations for n, _ in e.fixed}
        rows = []
        for name, val in self.coefficients:
            se = self.std_error(name)
            rows.append({"name": name, "equation": parse_term(name).equation, "value_SI": val, "unit": si_unit(name),
                         "primed": nd[name], "std_error_SI": math.nan if se is None else se, "fixed": name in fixed})
        return pd.DataFrame(rows).set_index("name")

    def summary(self) -> str:
        """Readable fit summary: coefficients with primed values, condition numbers, unresolved words."""
        from .terms import si_unit

        prov = dict(self.provenance)
        lines = [f"coefficient set '{self.set_name}' for ship '{self.ship}' ({prov.get('rows')} rows, "
                 f"h = {prov.get('h_s'):g} s, x_G terms {'on' if self.xg else 'off'})"]
        rule = prov.get("h_rule")
        if rule and rule != "given":
            lines.append(f"  h: {rule}")
        if prov.get("known_used"):
            lines.append(f"  known forces ({prov.get('known')}): {prov['known_used']}")
        used = prov.get("filter_used") or {}
        if used and set(used.values()) != {prov.get("filter")}:
            kinds = sorted(set(used.values()))
            lines.append(f"  filter ({prov.get('filter')}): " + (kinds[0] if len(kinds) == 1 else
                         "; ".join(f"{k}: {v}" for k, v in used.items())))
        groups: dict = {}
        for name, why in (prov.get("measured") or {}).items():
            groups.setdefault(why, []).append(name)
        for why, names in groups.items():
            shown = ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
            lines.append(f"  measured: {shown} ({why})")
        if prov.get("equations_of_motion") == "mmg":
            lines.append("  equations of motion: MMG form (the added masses also act in (m - Yvdot) v r and "
                         "(m - Xudot) u r, Yasukawa & Yoshimura 2015 eqs. 4-5)")
        if prov.get("added_mass_used"):
            lines.append(f"  added masses ({prov.get('added_mass')}): {prov['added_mass_used']}")
        if prov.get("ridge_rule") and prov.get("ridge") is None:
            lines.append(f"  ridge (auto): {prov['ridge_rule']}")
        if self.factors:
            lines.append("  factors: " + ", ".join(f"{k} {v:.4g}" for k, v in self.factors))
        ref = prov.get("refine") or prov.get("refine_attempt")
        if isinstance(ref, dict) and ref.get("status"):
            lines.append(f"  refinement: {ref['status']}" + (f" ({ref['reason']})" if ref.get("reason") else ""))
        nd = dict(self.nondimensional)
        for e in self.equations:
            r2 = "n/a" if e.r2 is None else f"{e.r2:.6f}"
            lines.append(f"\n{e.equation}: rank {e.rank}/{len(e.names)}, condition number {e.condition_number:.3g} "
                         f"(unscaled {e.condition_number_unscaled:.3g}), residual RMS {e.residual_rms:.4g}, R2 {r2}")
            for n, v, se in zip(e.names, e.values, e.std_errors):
                lines.append(f"  {n:<8} {v:>14.6g} {si_unit(n):<10} primed {nd[n]:>12.6f}  +- {se:.3g}")
            for n, v in e.fixed:
                lines.append(f"  {n:<8} {v:>14.6g} {si_unit(n):<10} primed {nd[n]:>12.6f}  (fixed)")
            for u in e.unresolved:
                lines.append(f"  unresolved (s = {u.singular_value:.2e}): {u.words}")
            for w in e.warnings:
                lines.append(f"  warning: {w}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        eqs = ", ".join(f"{e.equation}: rank {e.rank}/{len(e.names)}" for e in self.equations)
        n_unres = sum(len(e.unresolved) for e in self.equations)
        return (f"FitResult(set '{self.set_name}', ship '{self.ship}', {len(self.coefficients)} coefficients, "
                f"{dict(self.provenance).get('rows')} rows; {eqs}; {n_unres} unresolved direction(s))")

    def _repr_html_(self) -> str:
        return f"<p>{self.__repr__()}</p>" + self.to_frame().to_html(float_format=lambda x: f"{x:.6g}")


def _envelope(data, ship) -> dict:
    from ..envelope import envelope

    return envelope(data, ship)


def _known_used(data) -> str:
    """'model: propeller and rudder models ...' (per track when the tracks differ)."""
    from .data import KNOWN_WORDS

    src = dict(data.attrs.get("known_sources", ()))
    kinds = sorted(set(src.values()))
    if not kinds:
        return ""
    if len(kinds) == 1:
        return f"{kinds[0]} ({KNOWN_WORDS.get(kinds[0], kinds[0])})"
    return "; ".join(f"{t}: {k}" for t, k in src.items())


def nondim_scales(ship: Ship) -> tuple[float, float, float, float]:
    p = ship.particulars
    return p.rho, p.L_pp, p.d, ship.approach_speed


@dataclass(frozen=True)
class EquationSystem:
    """One equation's regression system A x = b (weighted rows), ready to solve for any row subset."""
    eq: str
    terms: tuple          # Term, the fitted ones
    A: np.ndarray         # regressors (unweighted), one column per term
    b: np.ndarray         # rigid-body side minus known and fixed forces
    sw: np.ndarray        # sqrt of the row weights
    primed: tuple         # primed factor per term
    fixed: tuple          # ((name, value), ...) subtracted in b
    homogeneous: bool     # no known force acts in this equation
    coupling: tuple = ()  # MMG form: ((key of an added mass of another equation, phi), ...): b + value * phi

    @property
    def names(self) -> tuple:
        return tuple(t.name for t in self.terms)


class _Columns(dict):
    """The columns of a DataFrame as float arrays, each looked up once (read-only use: `regressor`)."""

    def __init__(self, df: pd.DataFrame):
        super().__init__()
        self._df = df

    def __missing__(self, col):
        if col not in self._df.columns:
            raise KeyError(col)
        v = self[col] = np.asarray(self._df[col], dtype=float)
        return v


def equation_systems(data: pd.DataFrame, ship: Ship, terms: TermSet, settings: FitSettings,
                     fixed: Mapping[str, float]) -> list[EquationSystem]:
    """The three regression systems of a fit (thesis eqs. 6.1-6.8), fixed coefficients subtracted."""
    fixed_terms = {}
    spelling = {t.key: t.name for t in terms}
    for name, val in fixed.items():
        t = parse_term(name)
        if not isinstance(val, (int, float)) or not math.isfinite(float(val)):
            raise InputError(f"fixed coefficient {name} is not finite")
        name = spelling.get(t.key, name)        # Xvur fixed in a set that spells it Xrvu
        fixed_terms[name] = (parse_term(name), float(val))
    fixed_keys = {t.key for t, _ in fixed_terms.values()}
    rhs = rigid_body_side(data, ship, settings.xg)
    # the MMG form: the added masses also act in the v r / u r coupling (docs/identification.md#mmg-form)
    coupling = mmg_coupling(data) if is_mmg_form(list(terms.names) + list(fixed_terms)) else {}
    known = {"X": data[KX].to_numpy(), "Y": data[KY].to_numpy(), "N": data[KN].to_numpy()}
    sw = np.sqrt(data["weight"].to_numpy()) if "weight" in data else np.ones(len(data))
    rho, L, d, U = nondim_scales(ship)
    cols = _Columns(data)               # each column converted once (a DataFrame lookup copies attrs)
    out = []
    for eq in ("X", "Y", "N"):
        b = rhs[eq] - known[eq]
        fx = []
        for name, (t, val) in fixed_terms.items():
            if t.equation == eq:
                b = b - val * regressor(t, cols)
                fx.append((name, val))
        eq_terms = tuple(t for t in terms.by_equation(eq) if t.key not in fixed_keys)
        A = (np.column_stack([regressor(t, cols) for t in eq_terms]) if eq_terms
             else np.zeros((len(data), 0)))
        if not np.all(np.isfinite(A)) or not np.all(np.isfinite(b)):
            raise InputError(f"equation {eq}: non-finite values in the regression data")
        out.append(EquationSystem(eq, eq_terms, A, b, sw, tuple(nondimensional_factor(t, rho, L, d, U) for t in eq_terms),
                                  tuple(fx), bool(not np.any(known[eq]) and np.any(rhs[eq])),
                                  (coupling[eq],) if eq in coupling else ()))
    return out


def solve_systems(systems: Sequence[EquationSystem], settings: FitSettings, rows: np.ndarray | None = None,
                  prior: Mapping[str, tuple[float, float]] | None = None) -> list[EquationFit]:
    """Solve each equation (on a boolean row mask, default all rows); prior: {name: (value, weight)}.

    Systems of a set in the MMG form carry the added-mass coupling of the MMG equations of motion
    (`EquationSystem.coupling`: Yvdot in the surge equation, Xudot in the sway equation).  They are
    solved in turn X, Y, N with the latest added masses moved to the known side, and the round is
    repeated until those added masses no longer change (a fixed point).  In surge the coupling
    regressor v r is the regressor of Xvr, so Xudot does not depend on Yvdot and two rounds settle
    it to rounding; MAX_COUPLING_ROUNDS only bounds a degenerate case (docs/identification.md#mmg-form).
    """
    if not any(sy.coupling for sy in systems):
        return [_solve_system(sy, settings, rows, prior, None) for sy in systems]
    values = {parse_term(n).key: float(v) for sy in systems for n, v in sy.fixed}
    sources = sorted({key for sy in systems for key, _ in sy.coupling})
    last = None
    for _ in range(MAX_COUPLING_ROUNDS):
        out = []
        for sy in systems:
            extra = sum(values.get(key, 0.0) * phi for key, phi in sy.coupling) if sy.coupling else None
            ef = _solve_system(sy, settings, rows, prior, extra)
            values.update((parse_term(n).key, float(v)) for n, v in zip(ef.names, ef.values))
            out.append(ef)
        now = np.array([values.get(k, 0.0) for k in sources])
        if last is not None and np.all(np.abs(now - last) <= 1e-12 * np.maximum(np.abs(now), 1e-300)):
            break
        last = now
    return out


#: most rounds of the MMG-form coupling iteration (`solve_systems`); two suffice when Xvr is in the set
MAX_COUPLING_ROUNDS = 25


def reduced_systems(systems: Sequence[EquationSystem], groups: np.ndarray,
                    block: int | None = None) -> tuple[list[EquationSystem], np.ndarray]:
    """The systems compressed group by group (e.g. per track) by a QR factorisation, and the group of
    each compressed row: what a cross-validation over whole groups solves hundreds of times.

    For each group g, sw_g A_g = Q_g R_g; the compressed rows are R_g, with right-hand side
    Q_g^T (sw_g b_g) and coupling regressors Q_g^T (sw_g phi_g) (the MMG form), padded with zero rows
    to one block size for all equations (`block` rows per group, default the most columns of an
    equation; give the same block to systems that must share a row mask).
    Any union of whole groups keeps A^T A and A^T b, hence the column norms, the singular values and
    the solution of the column-scaled truncated SVD, ridge and prior (`solve_equation`) to rounding;
    the residual diagnostics of a compressed solve are not the data's (only the coefficients are
    meant to be used).  Householder QR is backward stable column by column, so the unscaled columns
    lose nothing that the column scaling in `solve_equation` would keep.
    """
    groups = np.asarray(groups)
    ids = list(dict.fromkeys(groups.tolist()))
    block = block or max((sy.A.shape[1] for sy in systems), default=0) or 1
    if any(sy.A.shape[1] > block for sy in systems):
        raise ValueError("reduced_systems: block smaller than an equation's number of columns")
    members = [np.flatnonzero(groups == g) for g in ids]
    out = []
    for sy in systems:
        n_cols = sy.A.shape[1]
        A = np.zeros((block * len(ids), n_cols))
        b = np.zeros(block * len(ids))
        phis = [np.zeros(block * len(ids)) for _ in sy.coupling]
        for k, rows in enumerate(members):
            if not n_cols:
                continue
            w = sy.sw[rows]
            Q, R = np.linalg.qr(sy.A[rows] * w[:, None], mode="reduced")
            lo = k * block
            A[lo:lo + R.shape[0]] = R
            b[lo:lo + R.shape[0]] = Q.T @ (sy.b[rows] * w)
            for ph, (_, phi) in zip(phis, sy.coupling):
                ph[lo:lo + R.shape[0]] = Q.T @ (phi[rows] * w)
        coupling = tuple((key, ph) for ph, (key, _) in zip(phis, sy.coupling))
        out.append(replace(sy, A=A, b=b, sw=np.ones(len(b)), coupling=coupling))
    return out, np.repeat(np.asarray(ids, dtype=groups.dtype), block)


def _solve_system(sy: EquationSystem, settings: FitSettings, rows, prior, extra) -> EquationFit:
    """One equation; extra: the coupling force added to b (MMG form), unweighted, all rows."""
    b_all = sy.b if extra is None else sy.b + extra
    A, b, sw = (sy.A, b_all, sy.sw) if rows is None else (sy.A[rows], b_all[rows], sy.sw[rows])
    pr = {j: prior[n] for j, n in enumerate(sy.names) if prior and n in prior}
    ef = solve_equation(sy.eq, A * sw[:, None], b * sw, sy.names, rcond=settings.rcond_for(sy.eq),
                        rank=settings.rank_for(sy.eq), ridge=settings.ridge, solver=settings.solver,
                        primed_factors=sy.primed, fixed=sy.fixed, prior=pr or None)
    if np.any(sw != 1.0) and len(ef.values):   # report the residual in N (N m), not weighted
        res_u = b - A @ np.asarray(ef.values)
        ef = replace(ef, residual_rms=float(np.sqrt(np.mean(res_u ** 2))))
    return ef


def _warnings(ef: EquationFit, sy: EquationSystem, ship: Ship, mode: str, measured: bool = True) -> tuple:
    """Warnings a user can act on: a homogeneous equation; the errors-in-variables symptom (an added
    mass of the wrong sign or near -+m, from noise in the differentiated accelerations)."""
    out = []
    if sy.homogeneous:
        out.append(f"no known force acts in {sy.eq}: the equation is homogeneous, so the fit can only "
                   f"return the trivial balance (added masses ~ -m or +m); add a manoeuvre with "
                   f"propeller/rudder or external forces")
    m, Iz = ship.mass.m, ship.I_z
    for n_, v_ in zip(ef.names, ef.values):
        acc = parse_term(n_).acceleration
        if acc is None or n_[0] + acc not in ("Xudot", "Yvdot", "Nrdot"):
            continue
        ref = Iz if acc == "rdot" else m
        unit = "kg m^2" if acc == "rdot" else "kg"
        if v_ > 0 or abs(abs(v_) / ref - 1) < 0.1:
            what = "has the wrong sign (an added mass is positive, so the coefficient is < 0)" if v_ > 0 else \
                "is close to -" + ("I_z" if acc == "rdot" else "m")
            fix = ("use --added-mass ridge or --added-mass prior (Python: added_mass='ridge')" if mode == "fit"
                   else "the data do not support it: check the tracks or use --added-mass prior")
            why = ("the errors-in-variables symptom of noisy accelerations (the same noise on both sides of the "
                   "equation)" if measured else "the data do not determine it (too little acceleration in this "
                   "direction, or a term set that cannot represent the motion: add a manoeuvre that excites it)")
            out.append(f"{n_} = {v_:.4g} {unit} {what}: {why}; {fix}")
    return tuple(out)


def fit(tracks: Sequence[Track], ship: Ship, terms: TermSet, settings: FitSettings = FitSettings(), *,
        fixed: Mapping[str, float] | None = None, weights: Sequence[float] | None = None,
        data: pd.DataFrame | None = None, progress=None) -> FitResult:
    """Fit the coefficients of `terms` to the merged tracks (thesis §6.1, §7.7).

    fixed: coefficients known from an earlier fit (sequential use, thesis §7.7.1): their forces are
    subtracted and they are not refitted.  data: precomputed `regression_data` (the dashboard caches
    it per track selection and h/filter).  The added masses follow ``settings.added_mass``
    (`added_mass.resolve`): fitted, fixed at the empirical estimates or from a file, or fitted with
    a penalty centred on the estimates whose weight is given or chosen by cross-validation over the
    tracks.  progress: optional callable(fraction, text) for that cross-validation.
    """
    from .added_mass import resolve

    settings = settings.validated()
    if tracks:
        check_ship_for_tracks(ship, tracks)
    if len(terms) == 0:
        raise InputError("the coefficient set is empty: switch on at least one coefficient")
    if data is None:
        data = regression_data(tracks, ship, settings, weights)
    if "weight" in data and np.any(data["weight"].to_numpy() == 0):   # rows that do not count
        attrs = dict(data.attrs)
        data = data.loc[data["weight"].to_numpy() > 0].reset_index(drop=True)
        data.attrs.update(attrs)
    if len(data) == 0:
        raise InputError("no regression rows: every selected track has weight 0 or no samples")
    fixed = dict(fixed or {})
    am = resolve(settings, ship, terms, data, fixed, tracks=tracks, progress=progress)
    fixed.update(am.fixed)
    used = replace(settings, ridge=am.ridge)
    systems = equation_systems(data, ship, terms, used, fixed)
    eqs = []
    coeffs, primed = {}, {}
    for ef, sy in zip(solve_systems(systems, used, prior=am.prior), systems):
        w = _warnings(ef, sy, ship, am.mode, measured=bool(data.attrs.get("measured")))
        if w:
            ef = replace(ef, warnings=ef.warnings + w)
        eqs.append(ef)
        coeffs.update(zip(ef.names, ef.values))
        coeffs.update(ef.fixed)
    rho, L, d, U = nondim_scales(ship)
    fixed_names = [n for e in eqs for n, _ in e.fixed]
    names = tuple(dict.fromkeys(n for n in list(terms.names) + fixed_names if n in coeffs))
    for n in names:
        primed[n] = coeffs[n] * nondimensional_factor(parse_term(n), rho, L, d, U)
    prov = (("tracks", tuple(t.name for t in tracks) if tracks else data.attrs.get("tracks", ())),
            ("h_s", float(data.attrs.get("h_s", settings.h or default_h(ship, tracks)))),
            ("h_rule", data.attrs.get("h_rule", "given" if settings.h is not None else default_h_rule(ship, tracks))),
            ("filter", settings.filter), ("filter_used", dict(data.attrs.get("filters", ()))),
            ("measured", dict(data.attrs.get("measured", ()))),
            ("solver", settings.solver), ("rcond", settings.rcond),
            ("rank", dict(settings.rank)), ("rcond_eq", dict(settings.rcond_eq)), ("ridge", settings.ridge),
            ("ridge_used", am.ridge), ("ridge_rule", am.ridge_words),
            ("xg", settings.xg), ("known", settings.known), ("known_used", _known_used(data)),
            ("added_mass", settings.added_mass), ("added_mass_used", am.words),
            ("added_mass_values", tuple(sorted(am.values.items()))), ("added_mass_weight", am.weight),
            ("added_mass_cv", am.scores),
            ("equations_of_motion", "mmg" if is_mmg_form(names) else "rigid"),
            ("trim_edges", settings.trim_edges), ("ship", ship.name), ("ship_source", ship.source),
            ("ship_definition", ship_document(ship)),
            ("rows", int(len(data))), ("envelope", _envelope(data, ship)),
            ("weights", tuple(weights) if weights is not None else None),
            ("fixed", tuple(sorted((k, v) for k, v in fixed.items() if k not in am.fixed))))
    return FitResult(ship=ship.name, set_name=terms.name, names=names,
                     coefficients=tuple((n, coeffs[n]) for n in names),
                     nondimensional=tuple((n, primed[n]) for n in names),
                     equations=tuple(eqs), settings=settings, provenance=prov, xg=settings.xg)


# ----------------------------------------------------------------------------- reference values

def mmg_equivalent(ship: Ship) -> dict[str, float]:
    """Primed coefficients of the polynomial terms that the MMG model of the ship implies.

    At small drift u ~ U, so Yuv' ~ Y'v etc.; the added-mass terms of the MMG equations that the
    regression moves to the hull side give Xvr' = X'vr + m'_y and Yur' = Y'r - m'_x
    (docs/identification.md#absorbed-added-mass-terms), Xudot' = -m'_x, Yvdot' = -m'_y, Nrdot' = -J'_z,
    Xuu' = -R0', Xvv' = X'vv - R0' (from U^2 = u^2 + v^2).
    These are first-order equivalents for comparison tables, not exact identities.
    """
    h = ship.hull
    if h is None:
        return {}
    q = ship.half_rho_L2_d
    mx, my, Jz = ship.mass.m_x / q, ship.mass.m_y / q, ship.mass.J_z / (q * ship.L ** 2)
    ref = {"Xudot": -mx, "Xuu": -h.R0, "Xvv": h.X_vv - h.R0, "Xvr": h.X_vr + my, "Xrr": h.X_rr,
           "Yvdot": -my, "Yuv": h.Y_v, "Yv": h.Y_v, "Yur": h.Y_r - mx, "Yr": h.Y_r - mx,
           "Yvvv": h.Y_vvv, "Yvvr": h.Y_vvr, "Yrrv": h.Y_vrr, "Yrrr": h.Y_rrr,
           "Nrdot": -Jz, "Nuv": h.N_v, "Nv": h.N_v, "Nur": h.N_r, "Nr": h.N_r,
           "Nvvv": h.N_vvv, "Nvvr": h.N_vvr, "Nrrv": h.N_vrr, "Nrrr": h.N_rrr}
    return ref


def reference_primed(ship: Ship, names: Iterable[str]) -> dict[str, float | None]:
    """Reference primed value per name (by product, so Xrvu == Xvur), None where the MMG has none.

    For a set in the MMG form (`terms.is_mmg_form`) its coefficients are the MMG derivatives and
    added masses themselves (`mmg_form.mmg_form_equivalent`; Xvr' = X'vr without the m'_y the
    rigid form absorbs); other names keep their first-order equivalents."""
    names = list(names)
    ref = {parse_term(k).key: v for k, v in mmg_equivalent(ship).items()}
    if is_mmg_form(names):
        from .mmg_form import mmg_form_equivalent

        ref.update({parse_term(k).key: v for k, v in mmg_form_equivalent(ship).items()})
    return {n: ref.get(parse_term(n).key) for n in names}
