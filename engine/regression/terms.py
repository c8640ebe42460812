"""Regressor terms: coefficient names, their regressor columns, term sets and non-dimensionalisation.

A coefficient name is an equation letter (``X``, ``Y`` or ``N``) followed by its factors, e.g.
``Xudot``, ``Xuu``, ``Xrvu``, ``Yvdot``, ``Y|v|v``, ``N|r|r`` (docs/conventions.md#coefficient-names).  The factors are

    velocities      u  v  |u|  |v|      (m/s)
    rates           r  |r|              (rad/s)
    accelerations   udot  vdot  rdot    (m/s², m/s², rad/s²)
    speed           U  /U               (m/s, s/m): U = √(u² + v²) and its inverse

The coefficient multiplies the product of its factors: ``Xrvu`` contributes ``Xrvu · r·v·u`` to the
surge force X, ``N|v|r`` contributes ``N|v|r · |v|·r`` to the yaw moment N.  An acceleration factor
only appears alone (``Xudot``; a term such as ``Xuudot`` is rejected): the hydrodynamic force is
taken linear in the accelerations and uncoupled from the velocities (thesis App. B, assumptions 1-2).
The speed factors write the MMG hull of Yasukawa & Yoshimura (2015, eqs. 9-11), non-dimensional
with the actual speed U, as a linear regression: ``YvU`` is ``½ρLd·Y'v`` in ``Y'v v' ½ρLdU² =
½ρLd·Y'v·v·U`` and ``Yvvr/U`` is ``½ρL²d·Y'vvr`` (the ``mmg`` preset; docs/identification.md#mmg-form).
A name may hold ``U`` or ``/U`` (several times), not both (they would cancel).

The name keeps the user's spelling (``Xrvu`` stays ``Xrvu``; ``Y|v|v`` and ``Yv|v|`` are both
accepted), but two names for the same product in one set (``Xrvu`` and ``Xvur``) are an error.

Non-dimensional ("primed") values follow docs/conventions.md#non-dimensional-values / thesis App. K; see
:func:`nondimensional_factor` for the derivation and the Appendix K misprints.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from .. import columns as C
from ..errors import InputError
from ..io.limits import FILE_LIMITS as _LIMITS

EQUATIONS = ("X", "Y", "N")
VELOCITY_FACTORS = ("u", "|u|", "v", "|v|")
RATE_FACTORS = ("r", "|r|")
ACCELERATION_FACTORS = ("udot", "vdot", "rdot")
#: the speed U = sqrt(u^2 + v^2) and its inverse (MMG hull terms, Yasukawa & Yoshimura 2015 eqs. 9-11)
SPEED_FACTORS = ("U", "/U")
#: every factor, in the canonical order used for ``Term.factors``
FACTORS = VELOCITY_FACTORS + RATE_FACTORS + ACCELERATION_FACTORS + SPEED_FACTORS
_ORDER = {f: i for i, f in enumerate(FACTORS)}

#: factor -> SI kinematics column it is evaluated on
FACTOR_COLUMN = {
    "u": C.U, "|u|": C.U,
    "v": C.V, "|v|": C.V,
    "r": C.R, "|r|": C.R,
    "udot": C.UDOT, "vdot": C.VDOT, "rdot": C.RDOT,
}
#: factor -> every SI kinematics column it needs (U and /U need u and v)
FACTOR_COLUMNS = {**{f: (c,) for f, c in FACTOR_COLUMN.items()}, "U": (C.U, C.V), "/U": (C.U, C.V)}
#: m/s: the speed below which /U is evaluated as 1/TINY_U (the simulator's guard, engine/sim/kernel.py)
TINY_U = 1e-9

#: parser limits (docs/measured_data.md#input-limits; io.limits.FILE_LIMITS 'term_factors', 'terms'):
#: factors per name (|u|^8 at 1000 m/s is 1e24, its square 1e48: finite), characters per name
#: (8 factors of 3 characters and the equation letter, with room), coefficients per set
MAX_FACTORS = _LIMITS["term_factors"][0]
MAX_NAME_CHARS = _LIMITS["term_chars"][0]
MAX_TERMS = _LIMITS["terms"][0]


def _short(text: str, n: int = 40) -> str:
    return text if len(text) <= n else text[:n] + "..."


_ALLOWED_TEXT = (
    "a coefficient name is an equation letter X, Y or N followed by factors from "
    "u, v, r, |u|, |v|, |r| and the speed U or its inverse /U (any number, e.g. Xuu, Xrvu, Y|v|v, "
    "YvU, Yvvr/U) or a single acceleration udot, vdot, rdot alone (e.g. Xudot, Yvdot, Nrdot)"
)


# --------------------------------------------------------------------------------------------------
# Terms
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Term:
    """One regression term / coefficient.

    name:          the user's spelling (``Xrvu``)
    equation:      ``'X'``, ``'Y'`` or ``'N'`` (N is the yaw moment)
    factors:       the factors in canonical order (``('u', 'v', 'r')`` for Xrvu)
    a:             number of velocity factors (u, v, |u|, |v|)
    b:             number of rate factors (r, |r|)
    acceleration:  ``'udot'``/``'vdot'``/``'rdot'`` for an added-mass term, else None
    tokens:        the factors in the user's order (for display)
    s:             net power of the speed U (number of ``U`` minus number of ``/U`` factors)
    """

    name: str
    equation: str
    factors: tuple[str, ...]
    a: int
    b: int
    acceleration: str | None = None
    tokens: tuple[str, ...] = ()
    s: int = 0

    @property
    def key(self) -> tuple[str, tuple[str, ...]]:
        """Identity of the product: equal for ``Xrvu`` and ``Xvur``."""
        return (self.equation, self.factors)

    @property
    def is_moment(self) -> bool:
        return self.equation == "N"

    @property
    def is_acceleration(self) -> bool:
        return self.acceleration is not None

    @property
    def order(self) -> int:
        """Polynomial order (number of factors)."""
        return len(self.factors)

    @property
    def columns(self) -> tuple[str, ...]:
        """SI kinematics columns the regressor needs."""
        return tuple(dict.fromkeys(c for f in self.factors for c in FACTOR_COLUMNS[f]))

    @property
    def has_speed(self) -> bool:
        """True for a term with a speed factor U or /U (an MMG-form term)."""
        return any(f in SPEED_FACTORS for f in self.factors)

    def __str__(self) -> str:  # pragma: no cover - trivial
        return self.name


def _tokenize(body: str, name: str) -> list[str]:
    """Split the factor part of a name greedily: accelerations, then /U, then |x|, then single letters."""
    tokens: list[str] = []
    i = 0
    while i < len(body):
        rest = body[i:]
        for acc in ACCELERATION_FACTORS:
            if rest.startswith(acc):
                tokens.append(acc)
                i += len(acc)
                break
        else:
            if rest.startswith("/U"):
                tokens.append("/U")
                i += 2
                continue
            if rest[0] == "|":
                tok = rest[:3]
                if len(tok) == 3 and tok[1] in "uvr" and tok[2] == "|":
                    tokens.append(tok)
                    i += 3
                    continue
                raise InputError(
                    f"coefficient {name!r}: bad absolute-value factor at {rest!r} "
                    f"(allowed: |u|, |v|, |r|); {_ALLOWED_TEXT}"
                )
            if rest[0] in "uvrU":
                tokens.append(rest[0])
                i += 1
                continue
            raise InputError(
                f"coefficient {name!r}: unknown factor at {rest!r}; {_ALLOWED_TEXT}"
            )
    return tokens


def parse_term(name: str | Term) -> Term:
    """Parse a coefficient name such as ``'Xrvu'``, ``'Y|v|v'`` or ``'Nrdot'`` into a :class:`Term`.

    Strict: no spaces or underscores inside a name, the equation letter is upper case, at least one
    factor, an acceleration factor only alone.  Raises :class:`InputError` naming the coefficient.
    A :class:`Term` is returned unchanged.
    """
    if isinstance(name, Term):
        return name
    if not isinstance(name, str):
        raise InputError(f"coefficient name must be a string, got {_short(repr(name))}")
    return _parse_name(name)


@functools.lru_cache(maxsize=4096)
def _parse_name(name: str) -> Term:
    """`parse_term` of a string (cached: a fit's cross-validation builds hundreds of models from the
    same names; Term is frozen, and an invalid name raises every time, nothing is cached for it)."""
    name = name.strip()
    if not name:
        raise InputError(f"empty coefficient name; {_ALLOWED_TEXT}")
    if len(name) > MAX_NAME_CHARS:
        raise InputError(f"coefficient {_short(repr(name))} has {len(name)} characters, more than the limit of "
                         f"{MAX_NAME_CHARS} (at most {MAX_FACTORS} factors); {_ALLOWED_TEXT}")
    eq, body = name[0], name[1:]
    if eq not in EQUATIONS:
        raise InputError(
            f"coefficient {name!r}: equation letter {eq!r} is not one of X, Y, N; {_ALLOWED_TEXT}"
        )
    if not body:
        raise InputError(f"coefficient {name!r} has no factors; {_ALLOWED_TEXT}")
    tokens = _tokenize(body, name)
    accs = [t for t in tokens if t in ACCELERATION_FACTORS]
    if accs and len(tokens) > 1:
        raise InputError(
            f"coefficient {name!r}: an acceleration factor ({accs[0]}) must stand alone "
            f"(e.g. {eq}{accs[0]}); products of accelerations with other factors are not supported"
        )
    if len(tokens) > MAX_FACTORS:
        raise InputError(f"coefficient {name!r} has {len(tokens)} factors, more than the limit of {MAX_FACTORS} "
                         "(a product of that order overflows floating point on real data)")
    if "U" in tokens and "/U" in tokens:
        raise InputError(f"coefficient {name!r}: U and /U in one name cancel; write the product without them "
                         f"(e.g. Yvvr/U, not Yvvr/UU)")
    if tokens and all(t == "/U" for t in tokens):
        raise InputError(f"coefficient {name!r}: /U needs another factor (e.g. Yvvv/U); {_ALLOWED_TEXT}")
    factors = tuple(sorted(tokens, key=_ORDER.__getitem__))
    a = sum(t in VELOCITY_FACTORS for t in tokens)
    b = sum(t in RATE_FACTORS for t in tokens)
    s = tokens.count("U") - tokens.count("/U")
    return Term(name=name, equation=eq, factors=factors, a=a, b=b,
                acceleration=accs[0] if accs else None, tokens=tuple(tokens), s=s)


# --------------------------------------------------------------------------------------------------
# Regressors
# --------------------------------------------------------------------------------------------------

def _column(kin, col: str, term: Term) -> np.ndarray:
    try:
        x = kin[col]
    except (KeyError, IndexError, ValueError) as exc:
        raise InputError(
            f"coefficient {term.name!r} needs kinematics column {col!r}, which is missing"
        ) from exc
    return np.asarray(x, dtype=float)


def regressor(term: str | Term, kin: Mapping) -> np.ndarray:
    """The regressor column φ = product of the term's factors, evaluated on ``kin``.

    ``kin`` is a mapping or DataFrame with the SI columns u_mps, v_mps, r_radps, udot_mps2,
    vdot_mps2, rdot_radps2 (only those the term needs).  Returns a float array (a copy).
    """
    term = parse_term(term)
    out = None
    cache: dict[str, np.ndarray] = {}
    for f in term.factors:
        for col in FACTOR_COLUMNS[f]:
            if col not in cache:
                cache[col] = _column(kin, col, term)
        if f in SPEED_FACTORS:
            speed = np.hypot(cache[C.U], cache[C.V])
            x = speed if f == "U" else 1.0 / np.maximum(speed, TINY_U)
        else:
            x = cache[FACTOR_COLUMN[f]]
        if f.startswith("|"):
            x = np.abs(x)
        out = x.copy() if out is None else out * x
    return out


def regressor_matrix(terms: Iterable[str | Term], kin: Mapping) -> np.ndarray:
    """Stack the regressors of ``terms`` as the columns of an (n_samples, n_terms) matrix."""
    terms = [parse_term(t) for t in terms]
    if not terms:
        raise InputError("no coefficients given for the regression matrix")
    cols = [regressor(t, kin) for t in terms]
    n = {c.shape for c in cols}
    if len(n) != 1:
        raise InputError(f"kinematics columns have different lengths: {sorted(n)}")
    return np.column_stack(cols)


# --------------------------------------------------------------------------------------------------
# Term sets
# --------------------------------------------------------------------------------------------------

_SPLIT = re.compile(r"[,\s;]+")


def _names_from_text(text: str, where: str) -> list[tuple[str, str]]:
    """(name, location) pairs from text: one name per line or separated by commas, ``#`` comments."""
    out = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        line = line.split("#", 1)[0]
        for tok in _SPLIT.split(line):
            if tok:
                out.append((tok, f"{where} line {lineno}"))
    return out


@dataclass(frozen=True)
class TermSet:
    """An ordered set of terms (a coefficient set to identify), e.g. the thesis' 35-term ``lar35``.

    Duplicate names and two spellings of the same product (``Xrvu``, ``Xvur``) are rejected.
    """

    name: str
    terms: tuple[Term, ...]

    def __post_init__(self):
        if len(self.terms) > MAX_TERMS:
            raise InputError(f"term set {_short(repr(self.name))}: {len(self.terms)} coefficients, more than the "
                             f"limit of {MAX_TERMS}")
        terms = tuple(parse_term(t) for t in self.terms)
        object.__setattr__(self, "terms", terms)
        seen: dict = {}
        for t in terms:
            if t.key in seen:
                other = seen[t.key]
                what = "appears twice" if other == t.name else f"is the same product as {other!r}"
                raise InputError(f"term set {_short(repr(self.name))}: coefficient {t.name!r} {what}")
            seen[t.key] = t.name

    # construction ---------------------------------------------------------------------------------
    @classmethod
    def from_names(cls, names: Iterable[str] | str, name: str = "custom") -> "TermSet":
        """Build a set from a list of names (or one string of comma/newline-separated names)."""
        if isinstance(names, str):
            pairs = _names_from_text(names, "names")
        else:
            pairs = [(n, "names") for n in names]
        if not pairs:
            raise InputError(f"term set {_short(repr(name))}: no coefficients given")
        if len(pairs) > MAX_TERMS:
            raise InputError(f"term set {_short(repr(name))}: {len(pairs)} coefficients, more than the limit of "
                             f"{MAX_TERMS}")
        return cls(name, tuple(parse_term(n) for n, _ in pairs))

    @classmethod
    def from_file(cls, path, name: str | None = None) -> "TermSet":
        """Read a text file: one name per line or comma-separated; ``#`` starts a comment."""
        from ..io.text import read_text  # the one encoding policy (strict UTF-8, errors located)

        p = Path(path)
        text = read_text(p, "utf-8", kind="text_bytes")
        pairs = _names_from_text(text, str(p))
        if not pairs:
            raise InputError(f"coefficient list file {str(p)!r}: no coefficient names found")
        terms = []
        for n, where in pairs:
            try:
                terms.append(parse_term(n))
            except InputError as exc:
                raise InputError(f"{where}: {exc}") from exc
        try:
            return cls(name or p.stem, tuple(terms))
        except InputError as exc:
            raise InputError(f"coefficient list file {str(p)!r}: {exc}") from exc

    # queries --------------------------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.terms)

    def by_equation(self, equation: str) -> tuple[Term, ...]:
        """The terms of one equation (``'X'``, ``'Y'`` or ``'N'``), in set order."""
        if equation not in EQUATIONS:
            raise InputError(f"equation {equation!r} is not one of X, Y, N")
        return tuple(t for t in self.terms if t.equation == equation)

    def find(self, name: str | Term) -> Term:
        """The member with the same product as ``name`` (any spelling); InputError if absent."""
        key = parse_term(name).key
        for t in self.terms:
            if t.key == key:
                return t
        raise InputError(
            f"coefficient {name if isinstance(name, str) else name.name!r} is not in term set "
            f"{self.name!r} (members: {', '.join(self.names)})"
        )

    def without(self, names: Iterable[str] | str) -> "TermSet":
        """A copy with the given coefficients switched off (matched by product, any spelling)."""
        if isinstance(names, (str, Term)):
            names = [names]
        drop = {self.find(n).key for n in names}
        return TermSet(self.name, tuple(t for t in self.terms if t.key not in drop))

    def __len__(self) -> int:
        return len(self.terms)

    def __iter__(self):
        return iter(self.terms)

    def __contains__(self, name) -> bool:
        try:
            key = parse_term(name).key
        except InputError:
            return False
        return any(t.key == key for t in self.terms)


# --------------------------------------------------------------------------------------------------
# Presets
# --------------------------------------------------------------------------------------------------

LAR35 = (
    # X (9)
    "Xudot", "Xuu", "Xuuu", "Xvv", "Xrr", "Xvr", "Xuvv", "Xrvu", "Xurr",
    # Y (13)
    "Yvdot", "Yuv", "Yur", "Yuur", "Yuuv", "Yvvv", "Yrrr", "Yrrv", "Yvvr",
    "Y|v|v", "Y|r|v", "Y|v|r", "Y|r|r",
    # N (13)
    "Nrdot", "Nuv", "Nur", "Nuur", "Nuuv", "Nvvv", "Nrrr", "Nrrv", "Nvvr",
    "N|v|v", "N|r|v", "N|v|r", "N|r|r",
)

TAYLOR3 = (
    # X, eq. 4.35 (even in (v, r)): 10
    "Xudot", "Xu", "Xuu", "Xuuu", "Xvv", "Xrr", "Xrv", "Xvvu", "Xrru", "Xrvu",
    # Y, eq. 4.36 (odd in (v, r)): 11
    "Yvdot", "Yv", "Yr", "Yvu", "Yru", "Yvuu", "Yruu", "Yvvv", "Yrrr", "Yrrv", "Yvvr",
    # N, eq. 4.37 (odd in (v, r)): 11
    "Nrdot", "Nv", "Nr", "Nvu", "Nru", "Nvuu", "Nruu", "Nvvv", "Nrrr", "Nrrv", "Nvvr",
)
TAYLOR3_DOC = """Third-order Taylor hull terms, thesis eqs. 4.35-4.37 (Triantafyllou & Hover), 32 terms.

Kept (thesis spelling):
  X: Xudot, Xu, Xuu, Xuuu, Xvv, Xrr, Xrv, Xvvu, Xrru, Xrvu
  Y: Yvdot, Yv, Yr, Yvu, Yru, Yvuu, Yruu, Yvvv, Yrrr, Yrrv, Yvvr
  N: Nrdot, Nv, Nr, Nvu, Nru, Nvuu, Nruu, Nvvv, Nrrr, Nrrv, Nvvr
Left out, and why:
  * every term with δ (X_δδ, X_rδ, X_vδ, X_δδu, X_rδu, X_vδu, X_rvδ; Y/N_δ, _δu, _δuu, _δδδ,
    _rrδ, _vvδ, _vrδ (printed "vrd"), _δδr, _δδv): the rudder force is a known force X_R, Y_R, N_R
    from the rudder model (docs/identification.md#known-forces), not a hull regressor;
  * the constants X_e, Y_e, N_e: no regressor column (a bias), and the regression equations of
    docs/identification.md#regression-equations / thesis 6.1-6.3 have none; the u-polynomial Xu, Xuu, Xuuu models the resistance;
  * Y_u, Y_uu, N_u, N_uu: even in (v, r).  Port/starboard symmetry makes Y and N odd functions
    of (v, r, δ) — a ship sailing straight ahead feels no side force or yaw moment — so these
    vanish.  (Eqs. 4.36/4.37 and App. B.4/B.6 keep them, and B.4/B.6 also keep Y_vr, N_vr: the
    appendix zeroes only the pure squares Y_vv, Y_rr, so its symmetry argument is incomplete.)
    Likewise X keeps only even functions of (v, r): X_v, X_r, X_uv, X_ur are zero (App. B.1).
  * Y_ṙ and N_v̇ (the cross-coupled added masses in 4.36/4.37): the regression equations
    (thesis 6.2-6.3, docs/identification.md#regression-equations) and the re-simulation mass matrix use only Y_v̇ and N_ṙ; the
    parser accepts ``Yrdot``/``Nvdot`` if a user wants them.
"""

LINEAR = ("Xudot", "Xu", "Yvdot", "Yv", "Yr", "Nrdot", "Nv", "Nr")

#: the MMG standard method's hull (Yasukawa & Yoshimura 2015 eqs. 9-11) with R0 and the added masses,
#: as linear regressors (v' = v/U, r' = rL/U; docs/identification.md#mmg-form):
#:   X_H = ½ρLdU²(-R0' + X'vv v'² + X'vr v'r' + X'rr r'² + X'vvvv v'⁴)
#:       = XUU U² + Xvv v² + Xvr v r + Xrr r² + Xvvvv/U/U v⁴/U²,          XUU' = -R0'
#:   Y_H = ½ρLdU²(Y'v v' + Y'r r' + Y'vvv v'³ + Y'vvr v'²r' + Y'vrr v'r'² + Y'rrr r'³)
#:       = YvU vU + YrU rU + Yvvv/U v³/U + Yvvr/U v²r/U + Yvrr/U vr²/U + Yrrr/U r³/U,   N likewise
#: and every primed value is the MMG derivative itself (each term is of degree 2 in the speed).
MMG = (
    # X (6)
    "Xudot", "XUU", "Xvv", "Xvr", "Xrr", "Xvvvv/U/U",
    # Y (7)
    "Yvdot", "YvU", "YrU", "Yvvv/U", "Yvvr/U", "Yvrr/U", "Yrrr/U",
    # N (7)
    "Nrdot", "NvU", "NrU", "Nvvv/U", "Nvvr/U", "Nvrr/U", "Nrrr/U",
)

PRESETS: dict[str, tuple[str, ...]] = {"lar35": LAR35, "taylor3": TAYLOR3, "linear": LINEAR, "mmg": MMG}
PRESET_DOCS = {
    "lar35": "thesis low-aspect-ratio lift set, eqs. 6.1-6.3 (35 coefficients)",
    "taylor3": TAYLOR3_DOC,
    "linear": "linear hull model with added masses (8 coefficients)",
    "mmg": "MMG standard-method hull (Yasukawa & Yoshimura 2015 eqs. 9-11) with R0 and the added masses, "
           "fitted with the MMG equations of motion; writes a ship file (20 coefficients)",
}


def is_mmg_form(names: Iterable[str | Term]) -> bool:
    """True when a set is in the MMG form: it has a term with a speed factor (U or /U).

    Such a set is fitted and simulated with the MMG equations of motion (Yasukawa & Yoshimura 2015
    eqs. 4-6), in which the added masses also act in the coupling terms, (m - Yvdot) v r in surge
    and (m - Xudot) u r in sway (m_x = -Xudot, m_y = -Yvdot), instead of leaving m_y v r and
    -m_x u r to be absorbed by the hull's v r and u r terms (docs/identification.md#mmg-form)."""
    return any(parse_term(n).has_speed for n in names)


def preset_names() -> tuple[str, ...]:
    return tuple(PRESETS)


def preset(name: str) -> TermSet:
    """A named preset term set: ``lar35``, ``taylor3``, ``linear`` or ``mmg`` (case-insensitive)."""
    key = name.strip().lower() if isinstance(name, str) else name
    if key not in PRESETS:
        raise InputError(
            f"unknown coefficient preset {name!r}; known presets: {', '.join(PRESETS)}"
        )
    return TermSet.from_names(PRESETS[key], name=key)


# --------------------------------------------------------------------------------------------------
# Non-dimensionalisation
# --------------------------------------------------------------------------------------------------

def scale_exponents(term: str | Term) -> tuple[int, int]:
    """Exponents (p, q) with ``nondimensional_factor = U**p / (½ ρ L**q d)``.

    A speed factor U scales like a velocity (U = U'·U), /U like its inverse, so they add s (the
    net power of U) to p; every term of the ``mmg`` preset then has p = 0: its primed value does not
    depend on the reference speed and equals the MMG derivative (Yasukawa & Yoshimura 2015 eqs. 9-11)."""
    t = parse_term(term)
    c = int(t.acceleration in ("udot", "vdot"))  # scaled by U²/L
    e = int(t.acceleration == "rdot")            # scaled by U²/L²
    k = 2 if t.is_moment else 1                  # force ½ρLdU², moment ½ρL²dU²
    p = t.a + t.s + t.b + 2 * c + 2 * e - 2
    q = k + t.b + c + 2 * e
    return p, q


def _check_scales(rho, L, d, U):
    for field, x in (("rho", rho), ("L", L), ("d", d), ("U", U)):
        try:
            ok = math.isfinite(float(x)) and float(x) > 0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise InputError(f"non-dimensionalisation: {field} must be a positive number, got {x!r}")


def nondimensional_factor(term: str | Term, rho: float, L: float, d: float, U: float) -> float:
    """Factor f with ``primed = value * f`` (docs/conventions.md#non-dimensional-values, thesis App. K).

    Derivation.  A term contributes F = c · Π(factors).  Primed quantities: F' = F/(½ρLdU²)
    (X, Y) or F/(½ρL²dU²) (N); u, v, |u|, |v| = (·)' U; r, |r| = (·)' U/L; u̇, v̇ = (·)' U²/L;
    ṙ = (·)' U²/L².  With a velocity, b rate factors, c ∈ {0,1} a u̇/v̇ and e ∈ {0,1} an ṙ:

        F = c · U^(a+b+2c+2e) L^-(b+c+2e) Π(primed factors) = ½ρ L^k d U² · c' · Π(primed factors)

    so c' = c · U^(a+b+2c+2e-2) / (½ρ L^(k+b+c+2e) d), k = 1 for X, Y and 2 for N.  Special
    cases: X' = X·U^(a+b-2)/(½ρL^(1+b)d); Xudot' = Xudot/(½ρL²d), Yvdot' = Yvdot/(½ρL²d),
    Nrdot' = Nrdot/(½ρL⁴d) (and Yrdot' = Yrdot/(½ρL³d), Nvdot' = Nvdot/(½ρL³d)).

    Speed factors: U = U'·U_ref and /U = (1/U')/U_ref add their net power s to the exponent of U:
    c' = c · U^(a+s+b+2c+2e-2) / (½ρ L^(k+b+c+2e) d).  So XUU' = XUU/(½ρLd) = -R0',
    YvU' = YvU/(½ρLd) = Y'v, Yvvr/U' = (Yvvr/U)/(½ρL²d) = Y'vvr, NrU' = NrU/(½ρL³d) = N'r: the
    MMG hull derivatives (Yasukawa & Yoshimura 2015 eqs. 9-11), for any reference speed.

    Thesis Appendix K (35 low-aspect-ratio coefficients) against this rule — every scaling formula
    agrees; the misprints are in labels and units:
      K.23  left side printed N'_r; it is N'_ṙ (the right side, N_ṙ/(½ρL⁴d), is right).
      K.29  unit of N_rrr printed [kg m m² s]; correct [kg m² s] (N m · s³).
      K.33  unit of N_|r|v printed [kg]; correct [kg m] (N m / (m/s · 1/s)).
      K.34  unit of N_|v|r printed [kg]; correct [kg m].
      K.35  unit of N_|r|r printed [kg m]; correct [kg m²] (N m · s²).
    Text: "accelerations by U²/L" — angular acceleration (U²/L², implied by K.23) is not stated.
    Table K.1: U = 7.97382 m/s is 15.5 kn with 1 kn = 0.51444 m/s (exact 7.973889 m/s).
    Tables 8.2-8.5 (primed) against Tables L.1-L.4 (dimensional) with Table K.1: all 34 other
    coefficients reproduce to the printed digits, but X'_uuu is L = 320 times too small
    (e.g. Table L.1 X_uuu = -6.84e-2 → X'_uuu = X_uuu U/(½ρLd) = -1.599e-7, printed -4.9965e-10
    = X_uuu U/(½ρL²d)), i.e. the thesis program used L² instead of L for X_uuu although K.3 is
    right.  Those tables also mislabel X'_u̇ as X'_u, Y'_v̇ as Y'_v (Y'_i), N'_ṙ as N'_r.
    """
    p, q = scale_exponents(term)
    _check_scales(rho, L, d, U)
    return float(U) ** p / (0.5 * float(rho) * float(L) ** q * float(d))


def nondimensional_value(term: str | Term, value, rho: float, L: float, d: float, U: float):
    """Primed value of a dimensional coefficient: ``value * nondimensional_factor(...)``."""
    return value * nondimensional_factor(term, rho, L, d, U)


def dimensional_value(term: str | Term, primed, rho: float, L: float, d: float, U: float):
    """Dimensional (SI) value of a primed coefficient: the inverse of :func:`nondimensional_value`."""
    return primed / nondimensional_factor(term, rho, L, d, U)


def si_unit(term: str | Term) -> str:
    """SI unit of the dimensional coefficient, e.g. ``'kg s/m'`` for Xrvu (as in thesis App. K)."""
    t = parse_term(term)
    p, q = scale_exponents(t)
    # c has dimension [½ρL^q d] / [U^p] = kg m^(q+1-3) / (m/s)^p = kg m^(q-2-p) s^p
    m, s = q - 2 - p, p
    num, den = ["kg"], []
    for sym, ex in (("m", m), ("s", s)):
        if ex > 0:
            num.append(sym if ex == 1 else f"{sym}^{ex}")
        elif ex < 0:
            den.append(sym if ex == -1 else f"{sym}^{-ex}")
    return " ".join(num) + ("/" + " ".join(den) if len(den) == 1 else
                            "/(" + " ".join(den) + ")" if den else "")


# --------------------------------------------------------------------------------------------------
# Display
# --------------------------------------------------------------------------------------------------

_UNICODE_SUB = {"u": "\u1d64", "v": "\u1d65", "r": "\u1d63"}  # ᵤ ᵥ ᵣ
_DOT = "\u0307"  # combining dot above


def display_name(term: str | Term, style: str = "unicode") -> str:
    """Name for the UI, in the user's factor order.

    style ``'unicode'``: ``Xᵤ̇``, ``Xᵣᵥᵤ``, ``Y|ᵥ|ᵥ`` (subscript letters, combining dot);
    ``'html'``: ``X<sub>u̇</sub>`` (plotly); ``'latex'``: ``X_{\\dot{u}}``, ``Y_{|v|v}``;
    ``'plain'``: ``X_udot``, ``Y_|v|v``.
    """
    t = parse_term(term)
    toks = t.tokens or t.factors
    if style == "plain":
        return f"{t.equation}_{''.join(toks)}"
    if style == "latex":
        parts = [f"\\dot{{{x[0]}}}" if x in ACCELERATION_FACTORS else x for x in toks]
        return f"{t.equation}_{{{''.join(parts)}}}"
    if style == "html":
        parts = [x[0] + _DOT if x in ACCELERATION_FACTORS else x for x in toks]
        return f"{t.equation}<sub>{''.join(parts)}</sub>"
    if style == "unicode":
        parts = []
        for x in toks:
            if x in ACCELERATION_FACTORS:
                parts.append(_UNICODE_SUB[x[0]] + _DOT)
            elif x in SPEED_FACTORS:          # no subscript capital U in Unicode: written as it is
                parts.append(x)
            elif x.startswith("|"):
                parts.append("|" + _UNICODE_SUB[x[1]] + "|")
            else:
                parts.append(_UNICODE_SUB[x])
        return t.equation + "".join(parts)
    raise InputError(f"display style {style!r} is not one of unicode, html, latex, plain")


__all__ = [
    "EQUATIONS", "FACTORS", "VELOCITY_FACTORS", "RATE_FACTORS", "ACCELERATION_FACTORS", "SPEED_FACTORS",
    "FACTOR_COLUMN", "FACTOR_COLUMNS", "Term", "parse_term", "regressor", "regressor_matrix", "TermSet",
    "LAR35", "TAYLOR3", "LINEAR", "MMG", "PRESETS", "preset", "preset_names", "is_mmg_form",
    "scale_exponents", "nondimensional_factor", "nondimensional_value", "dimensional_value",
    "si_unit", "display_name",
]


def term_set(spec, exclude=()) -> TermSet:
    """The coefficient set a user names: a TermSet; a preset name (lar35, taylor3, linear, mmg); a preset
    extended or trimmed by names, ``"lar35+Yuu,Nuu"`` or ``"lar35+Yuu,Nuu-Xuuu"``; the path of a text
    file of names; or names separated by commas.  Minus the coefficients in `exclude` (names or
    comma-separated strings, matched by product)."""
    if isinstance(spec, TermSet):
        ts = spec
    elif not isinstance(spec, str) or not spec.strip():
        raise InputError(f"coefficient set: expected a preset ({', '.join(PRESETS)}), a file or names, got {spec!r}")
    elif spec.strip().lower() in PRESETS:
        ts = preset(spec)
    elif Path(spec).is_file():
        ts = TermSet.from_file(spec)
    elif re.match(r"^\s*[A-Za-z0-9_]+\s*[+-]", spec) and re.split(r"[+-]", spec, maxsplit=1)[0].strip().lower() in PRESETS:
        ts = _extended(spec)
    else:
        ts = TermSet.from_names(spec, name="custom")
    if isinstance(exclude, str):
        exclude = [exclude]
    drop = [n for e in exclude for n in str(e).split(",") if n.strip()]
    return ts.without([n.strip() for n in drop]) if drop else ts


def _extended(spec: str) -> TermSet:
    """'lar35+Yuu,Nuu-Xuuu': a preset plus (+) and minus (-) comma-separated names, left to right."""
    parts = re.split(r"([+-])", spec.replace(" ", ""))
    ts = preset(parts[0])
    for op, names in zip(parts[1::2], parts[2::2]):
        items = [n for n in names.split(",") if n]
        if not items:
            raise InputError(f"coefficient set {spec!r}: nothing after '{op}'")
        if op == "+":
            have = {t.key for t in ts.terms}
            new = [parse_term(n) for n in items]
            dup = [t.name for t in new if t.key in have]
            if dup:
                raise InputError(f"coefficient set {spec!r}: {', '.join(dup)} already in the set")
            ts = TermSet(ts.name, ts.terms + tuple(new))
        else:
            ts = ts.without(items)
    return TermSet(spec.replace(" ", ""), ts.terms)
