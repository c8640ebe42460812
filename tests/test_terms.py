"""Tests for engine.terms: names, regressors, term sets, presets, non-dimensionalisation."""

import itertools
import math
import re

import numpy as np
import pandas as pd
import pytest

from shipid.engine import columns as C
from shipid.engine.errors import InputError
from shipid.engine.regression import terms as T
from shipid.engine.regression.terms import (
    TermSet,
    dimensional_value,
    display_name,
    nondimensional_factor,
    parse_term,
    preset,
    regressor,
    regressor_matrix,
)

# Thesis Table K.1
RHO, L, D, U = 1025.0, 320.0, 20.8, 7.97382


# --------------------------------------------------------------------------------------------------
# parsing
# --------------------------------------------------------------------------------------------------

def test_lar35_has_35_terms_9_13_13():
    s = preset("lar35")
    assert len(s) == 35
    assert [len(s.by_equation(e)) for e in "XYN"] == [9, 13, 13]
    assert s.names == T.LAR35


@pytest.mark.parametrize("name", T.LAR35)
def test_parse_all_lar35_names(name):
    t = parse_term(name)
    assert t.name == name
    assert t.equation == name[0]
    # factors reproduce the name's product
    if name.endswith("dot"):
        assert t.factors == (name[1:],) and t.acceleration == name[1:] and t.a == t.b == 0
    else:
        assert t.acceleration is None
        assert t.a + t.b == len(t.factors)


@pytest.mark.parametrize("name,factors,a,b,acc", [
    ("Xudot", ("udot",), 0, 0, "udot"),
    ("Yvdot", ("vdot",), 0, 0, "vdot"),
    ("Nrdot", ("rdot",), 0, 0, "rdot"),
    ("Xuu", ("u", "u"), 2, 0, None),
    ("Xrvu", ("u", "v", "r"), 2, 1, None),
    ("Xvur", ("u", "v", "r"), 2, 1, None),
    ("Y|v|v", ("v", "|v|"), 2, 0, None),
    ("Yv|v|", ("v", "|v|"), 2, 0, None),
    ("N|r|v", ("v", "|r|"), 1, 1, None),
    ("N|r|r", ("r", "|r|"), 0, 2, None),
    ("Xu", ("u",), 1, 0, None),
    ("Xuuu", ("u", "u", "u"), 3, 0, None),
    ("Yuuv", ("u", "u", "v"), 3, 0, None),
    ("X|u|u", ("u", "|u|"), 2, 0, None),
    ("Nrrr", ("r", "r", "r"), 0, 3, None),
])
def test_parse_factors(name, factors, a, b, acc):
    t = parse_term(name)
    assert t.factors == factors
    assert (t.a, t.b, t.acceleration) == (a, b, acc)
    assert t.name == name  # the user's spelling is kept


def test_same_product_different_spelling():
    assert parse_term("Xrvu").key == parse_term("Xvur").key == parse_term("Xuvr").key
    assert parse_term("Xrvu").name == "Xrvu"
    assert parse_term("Y|v|r").key != parse_term("Y|r|v").key
    assert parse_term("Xrvu").tokens == ("r", "v", "u")


@pytest.mark.parametrize("bad,needle", [
    ("", "empty"),
    ("   ", "empty"),
    ("Xw", "Xw"),
    ("Zuu", "Zuu"),
    ("xuu", "xuu"),
    ("X", "no factors"),
    ("Xuudot", "Xuudot"),
    ("Xudotu", "Xudotu"),
    ("Xudotvdot", "Xudotvdot"),
    ("X|u", "X|u"),
    ("X|w|", "X|w|"),
    ("Xu u", "Xu u"),
    ("X_uu", "X_uu"),
    ("Xdot", "Xdot"),
])
def test_parse_errors_name_the_coefficient(bad, needle):
    with pytest.raises(InputError) as ei:
        parse_term(bad)
    assert needle in str(ei.value)


def test_unknown_token_error_lists_allowed_tokens():
    with pytest.raises(InputError) as ei:
        parse_term("Xw")
    msg = str(ei.value)
    for tok in ("u", "v", "r", "|u|", "|v|", "|r|", "udot", "vdot", "rdot", "X, Y or N"):
        assert tok in msg
    with pytest.raises(InputError) as ei:
        parse_term("Zuu")
    assert "X, Y, N" in str(ei.value)


def test_non_string_rejected():
    with pytest.raises(InputError):
        parse_term(3)


# --------------------------------------------------------------------------------------------------
# term sets
# --------------------------------------------------------------------------------------------------

def test_duplicates_by_product_rejected():
    with pytest.raises(InputError) as ei:
        TermSet.from_names(["Xuu", "Xrvu", "Xvur"])
    assert "Xvur" in str(ei.value) and "Xrvu" in str(ei.value)
    with pytest.raises(InputError) as ei:
        TermSet.from_names(["Y|v|v", "Yv|v|"])
    assert "Yv|v|" in str(ei.value)
    with pytest.raises(InputError) as ei:
        TermSet.from_names(["Xuu", "Xuu"])
    assert "twice" in str(ei.value)
    # same factors in different equations are different terms
    assert len(TermSet.from_names(["Yuv", "Nuv"])) == 2


def test_termset_queries():
    s = preset("lar35")
    assert [t.name for t in s.by_equation("X")] == list(T.LAR35[:9])
    with pytest.raises(InputError):
        s.by_equation("Z")
    assert "Xvur" in s and "Xrvu" in s and "Xw" not in s and "Xu" not in s
    assert s.find("Xvur").name == "Xrvu"


def test_without():
    s = preset("lar35")
    s2 = s.without(["Xuuu", "Y|r|v", "Xvur"])  # any spelling of a member
    assert len(s2) == 32
    assert "Xuuu" not in s2 and "Xrvu" not in s2 and "Y|r|v" not in s2
    assert len(s) == 35  # immutable
    assert len(s.without("Xuuu")) == 34
    with pytest.raises(InputError) as ei:
        s.without(["Xu"])           # parses, but not a member
    assert "Xu" in str(ei.value) and "lar35" in str(ei.value)
    with pytest.raises(InputError) as ei:
        s.without(["Xw"])
    assert "Xw" in str(ei.value)


def test_from_names_string_and_empty():
    s = TermSet.from_names("Xudot, Xuu\nYvdot  Yuv", name="mine")
    assert s.names == ("Xudot", "Xuu", "Yvdot", "Yuv") and s.name == "mine"
    with pytest.raises(InputError):
        TermSet.from_names([])


def test_from_file(tmp_path):
    p = tmp_path / "set.txt"
    p.write_text("# my set\nXudot\nXuu, Xuuu   # resistance\n\nY|v|v,Yuv,\nNrdot\n")
    s = TermSet.from_file(p)
    assert s.names == ("Xudot", "Xuu", "Xuuu", "Y|v|v", "Yuv", "Nrdot")
    assert s.name == "set"
    bad = tmp_path / "bad.txt"
    bad.write_text("Xuu\n\nXuu, Xw\n")
    with pytest.raises(InputError) as ei:
        TermSet.from_file(bad)
    assert "line 3" in str(ei.value) and "Xw" in str(ei.value) and "bad.txt" in str(ei.value)
    dup = tmp_path / "dup.txt"
    dup.write_text("Xrvu\nXvur\n")
    with pytest.raises(InputError) as ei:
        TermSet.from_file(dup)
    assert "dup.txt" in str(ei.value) and "Xvur" in str(ei.value)
    with pytest.raises(InputError) as ei:
        TermSet.from_file(tmp_path / "missing.txt")
    assert "missing.txt" in str(ei.value)
    empty = tmp_path / "empty.txt"
    empty.write_text("# nothing\n")
    with pytest.raises(InputError):
        TermSet.from_file(empty)


def test_presets():
    assert set(T.preset_names()) == {"lar35", "taylor3", "linear", "mmg"}
    lin = preset("linear")
    assert lin.names == ("Xudot", "Xu", "Yvdot", "Yv", "Yr", "Nrdot", "Nv", "Nr")
    assert preset("LAR35").names == T.LAR35
    with pytest.raises(InputError) as ei:
        preset("abkowitz")
    assert "abkowitz" in str(ei.value) and "lar35" in str(ei.value) and "taylor3" in str(ei.value)


def test_taylor3_symmetry_and_content():
    s = preset("taylor3")
    assert [len(s.by_equation(e)) for e in "XYN"] == [10, 11, 11]
    for t in s:
        if t.is_acceleration:
            continue
        # number of (v, r) factors: even for X, odd for Y and N (port/starboard symmetry)
        n_vr = sum(f in ("v", "|v|", "r", "|r|") for f in t.factors)
        assert n_vr % 2 == (0 if t.equation == "X" else 1), t.name
        assert t.order <= 3
    accs = {t.name for t in s if t.is_acceleration}
    assert accs == {"Xudot", "Yvdot", "Nrdot"}
    # eqs. 4.35-4.37 terms without delta, constants, even Y/N terms and cross added masses
    expect_x = {"Xu", "Xuu", "Xuuu", "Xvv", "Xrr", "Xrv", "Xvvu", "Xrru", "Xrvu"}
    assert {t.name for t in s.by_equation("X")} - {"Xudot"} == expect_x
    for eq in "YN":
        names = {t.name[1:] for t in s.by_equation(eq)} - {"vdot", "rdot"}
        assert names == {"v", "r", "vu", "ru", "vuu", "ruu", "vvv", "rrr", "rrv", "vvr"}


# --------------------------------------------------------------------------------------------------
# regressors
# --------------------------------------------------------------------------------------------------

KIN = {
    C.U: np.array([2.0, 3.0, -1.0]),
    C.V: np.array([-0.5, 0.2, 0.0]),
    C.R: np.array([0.1, -0.3, 0.25]),
    C.UDOT: np.array([0.01, -0.02, 0.03]),
    C.VDOT: np.array([0.4, 0.5, 0.6]),
    C.RDOT: np.array([-1e-3, 2e-3, 3e-3]),
}


@pytest.mark.parametrize("name,expected", [
    ("Xudot", [0.01, -0.02, 0.03]),
    ("Yvdot", [0.4, 0.5, 0.6]),
    ("Nrdot", [-1e-3, 2e-3, 3e-3]),
    ("Xu", [2.0, 3.0, -1.0]),
    ("Xuu", [4.0, 9.0, 1.0]),
    ("X|u|u", [4.0, 9.0, -1.0]),
    ("Xuuu", [8.0, 27.0, -1.0]),
    ("Xrvu", [2.0 * -0.5 * 0.1, 3.0 * 0.2 * -0.3, 0.0]),
    ("Xvr", [-0.05, -0.06, 0.0]),
    ("Y|v|v", [-0.25, 0.04, 0.0]),
    ("Y|r|v", [0.1 * -0.5, 0.3 * 0.2, 0.0]),
    ("Y|v|r", [0.5 * 0.1, 0.2 * -0.3, 0.0]),
    ("N|r|r", [0.01, -0.09, 0.0625]),
    ("Yuur", [4 * 0.1, 9 * -0.3, 1 * 0.25]),
    ("Nrrv", [0.01 * -0.5, 0.09 * 0.2, 0.0]),
    ("Yvvv", [-0.125, 0.008, 0.0]),
])
def test_regressor_values(name, expected):
    np.testing.assert_allclose(regressor(name, KIN), expected, rtol=1e-14, atol=1e-15)
    df = pd.DataFrame(KIN)
    np.testing.assert_allclose(regressor(name, df), expected, rtol=1e-14, atol=1e-15)


def test_regressor_does_not_alias_input():
    df = pd.DataFrame(KIN)
    x = regressor("Xu", df)
    x[:] = 99.0
    assert df[C.U].iloc[0] == 2.0


def test_regressor_missing_column():
    with pytest.raises(InputError) as ei:
        regressor("Xudot", {C.U: np.ones(3)})
    assert "Xudot" in str(ei.value) and C.UDOT in str(ei.value)


def test_regressor_matrix():
    names = ["Xudot", "Xuu", "Xrvu"]
    A = regressor_matrix(names, KIN)
    assert A.shape == (3, 3)
    for j, n in enumerate(names):
        np.testing.assert_array_equal(A[:, j], regressor(n, KIN))
    A2 = regressor_matrix(preset("lar35").by_equation("Y"), pd.DataFrame(KIN))
    assert A2.shape == (3, 13)


# --------------------------------------------------------------------------------------------------
# non-dimensionalisation
# --------------------------------------------------------------------------------------------------

def _all_names(max_order=3):
    """Every X/Y/N product of up to max_order velocity/rate factors, plus all accelerations."""
    out = []
    for eq in "XYN":
        for n in range(1, max_order + 1):
            for combo in itertools.combinations_with_replacement(["u", "v", "r", "|u|", "|v|", "|r|"], n):
                out.append(eq + "".join(combo))
        out += [eq + a for a in ("udot", "vdot", "rdot")]
    return out


ALL_NAMES = _all_names()


def _random_state(rng, n=7):
    return {
        C.U: rng.uniform(-3, 8, n), C.V: rng.uniform(-2, 2, n), C.R: rng.uniform(-0.05, 0.05, n),
        C.UDOT: rng.uniform(-0.1, 0.1, n), C.VDOT: rng.uniform(-0.1, 0.1, n),
        C.RDOT: rng.uniform(-1e-3, 1e-3, n),
    }


def _primed_product(name, kin, L_, U_):
    """Π(primed factors), with the primes computed here from the rule of
    docs/conventions.md#non-dimensional-values (not the module)."""
    scale = {"u": U_, "v": U_, "r": U_ / L_,
             "udot": U_ ** 2 / L_, "vdot": U_ ** 2 / L_, "rdot": U_ ** 2 / L_ ** 2}
    col = {"u": C.U, "v": C.V, "r": C.R, "udot": C.UDOT, "vdot": C.VDOT, "rdot": C.RDOT}
    body = name[1:]
    if body.endswith("dot"):
        toks = [body]
    else:
        toks = re.findall(r"\|[uvr]\||[uvr]", body)
    out = np.ones_like(kin[C.U])
    for t in toks:
        base = t.strip("|")
        x = kin[col[base]] / scale[base]
        out = out * (np.abs(x) if t.startswith("|") else x)
    return out


def test_factor_reproduces_force_from_primed_model():
    """F = ½ρ L^k d U² c' Π(primed factors) must equal c Π(factors) with c = c'/factor."""
    rng = np.random.default_rng(1)
    for name in ALL_NAMES:
        rho, L_, d_, U_ = rng.uniform(900, 1100), rng.uniform(3, 400), rng.uniform(0.1, 25), rng.uniform(0.3, 12)
        kin = _random_state(rng)
        cp = rng.uniform(-2, 2)
        k = 2 if name[0] == "N" else 1
        F = 0.5 * rho * L_ ** k * d_ * U_ ** 2 * cp * _primed_product(name, kin, L_, U_)
        c = dimensional_value(name, cp, rho, L_, d_, U_)
        np.testing.assert_allclose(c * regressor(name, kin), F, rtol=1e-12, atol=1e-12 * np.max(np.abs(F)),
                                   err_msg=name)
        assert math.isclose(c * nondimensional_factor(name, rho, L_, d_, U_), cp, rel_tol=1e-13)


# SI dimensions (mass, length, time) of quantities
_FACTOR_DIM = {"u": (0, 1, -1), "v": (0, 1, -1), "r": (0, 0, -1),
               "udot": (0, 1, -2), "vdot": (0, 1, -2), "rdot": (0, 0, -2)}


def _coefficient_dim(name):
    """Dimension (M, L, T) of a coefficient: [force or moment] / Π[factors]."""
    m, ln, t = (1, 2, -2) if name[0] == "N" else (1, 1, -2)
    body = name[1:]
    toks = [body] if body.endswith("dot") else re.findall(r"[uvr]", body.replace("|", ""))
    for tok in toks:
        dm, dl, dt = _FACTOR_DIM[tok]
        m, ln, t = m - dm, ln - dl, t - dt
    return m, ln, t


def test_primed_value_invariant_under_change_of_units():
    """Measure mass, length, time in other units: the primed value must not change."""
    rng = np.random.default_rng(2)
    for name in ALL_NAMES:
        rho, L_, d_, U_ = 1025.0, rng.uniform(3, 400), rng.uniform(0.1, 25), rng.uniform(0.3, 12)
        c = rng.uniform(-1, 1) * 10 ** rng.uniform(-3, 12)
        sM, sL, sT = rng.uniform(0.01, 100, 3)  # 1 kg = sM new mass units, etc.
        m, ln, t = _coefficient_dim(name)
        c_new = c * sM ** m * sL ** ln * sT ** t
        p_old = c * nondimensional_factor(name, rho, L_, d_, U_)
        p_new = c_new * nondimensional_factor(name, rho * sM / sL ** 3, L_ * sL, d_ * sL, U_ * sL / sT)
        assert math.isclose(p_old, p_new, rel_tol=1e-11), name


def test_froude_scaling():
    """Model at scale 1/λ with the same ρ and the same primed values (Froude similarity):
    mass scales λ³, length λ, time √λ, so c_full / c_model = λ^(3m + l + t/2)."""
    lam = 45.714
    for name in ALL_NAMES:
        m, ln, t = _coefficient_dim(name)
        cp = 0.123
        c_full = dimensional_value(name, cp, RHO, 320.0, 20.8, 7.9739)
        c_model = dimensional_value(name, cp, RHO, 320.0 / lam, 20.8 / lam, 7.9739 / math.sqrt(lam))
        assert math.isclose(c_full / c_model, lam ** (3 * m + ln + t / 2), rel_tol=1e-12), name


def test_design_rule_special_cases():
    q = 0.5 * RHO * D
    assert math.isclose(nondimensional_factor("Xudot", RHO, L, D, U), 1 / (q * L ** 2))
    assert math.isclose(nondimensional_factor("Yvdot", RHO, L, D, U), 1 / (q * L ** 2))
    assert math.isclose(nondimensional_factor("Nrdot", RHO, L, D, U), 1 / (q * L ** 4))
    assert math.isclose(nondimensional_factor("Yrdot", RHO, L, D, U), 1 / (q * L ** 3))
    assert math.isclose(nondimensional_factor("Nvdot", RHO, L, D, U), 1 / (q * L ** 3))
    # X' = X U^(a+b-2) / (½ρ L^(1+b) d), N one more L
    for name in ALL_NAMES:
        t = parse_term(name)
        if t.is_acceleration:
            continue
        k = 2 if t.equation == "N" else 1
        expect = U ** (t.a + t.b - 2) / (q * L ** (k + t.b))
        assert math.isclose(nondimensional_factor(t, RHO, L, D, U), expect, rel_tol=1e-14), name


# Appendix K, as printed (powers of U and L in the scaling); all 35 scaling formulas are right
# (the misprints are the K.23 label and the units of K.29, K.33-K.35, see test_appendix_k_units).
APPENDIX_K = {
    "Xudot": (0, 2), "Xuu": (0, 1), "Xuuu": (1, 1), "Xvv": (0, 1), "Xrr": (0, 3), "Xvr": (0, 2),
    "Xuvv": (1, 1), "Xrvu": (1, 2), "Xurr": (1, 3),
    "Yvdot": (0, 2), "Yuv": (0, 1), "Yur": (0, 2), "Yuur": (1, 2), "Yuuv": (1, 1), "Yvvv": (1, 1),
    "Yrrr": (1, 4), "Yrrv": (1, 3), "Yvvr": (1, 2), "Y|v|v": (0, 1), "Y|r|v": (0, 2),
    "Y|v|r": (0, 2), "Y|r|r": (0, 3),
    "Nrdot": (0, 4), "Nuv": (0, 2), "Nur": (0, 3), "Nuur": (1, 3), "Nuuv": (1, 2), "Nvvv": (1, 2),
    "Nrrr": (1, 5), "Nrrv": (1, 4), "Nvvr": (1, 3), "N|v|v": (0, 2), "N|r|v": (0, 3),
    "N|v|r": (0, 3), "N|r|r": (0, 4),
}
# Appendix K units with the misprints corrected (printed: Nrrr [kg m m^2 s], N|r|v [kg],
# N|v|r [kg], N|r|r [kg m])
APPENDIX_K_UNITS = {
    "Xudot": "kg", "Xuu": "kg/m", "Xuuu": "kg s/m^2", "Xvv": "kg/m", "Xrr": "kg m", "Xvr": "kg",
    "Xuvv": "kg s/m^2", "Xrvu": "kg s/m", "Xurr": "kg s",
    "Yvdot": "kg", "Yuv": "kg/m", "Yur": "kg", "Yuur": "kg s/m", "Yuuv": "kg s/m^2",
    "Yvvv": "kg s/m^2", "Yrrr": "kg m s", "Yrrv": "kg s", "Yvvr": "kg s/m", "Y|v|v": "kg/m",
    "Y|r|v": "kg", "Y|v|r": "kg", "Y|r|r": "kg m",
    "Nrdot": "kg m^2", "Nuv": "kg", "Nur": "kg m", "Nuur": "kg s", "Nuuv": "kg s/m",
    "Nvvv": "kg s/m", "Nrrr": "kg m^2 s", "Nrrv": "kg m s", "Nvvr": "kg s", "N|v|v": "kg",
    "N|r|v": "kg m", "N|v|r": "kg m", "N|r|r": "kg m^2",
}


@pytest.mark.parametrize("name", T.LAR35)
def test_appendix_k_formulas(name):
    p, q = APPENDIX_K[name]
    expect = U ** p / (0.5 * RHO * L ** q * D)
    assert math.isclose(nondimensional_factor(name, RHO, L, D, U), expect, rel_tol=1e-14)
    assert T.scale_exponents(name) == (p, q)


@pytest.mark.parametrize("name", T.LAR35)
def test_appendix_k_units(name):
    assert T.si_unit(name) == APPENDIX_K_UNITS[name]
    m, ln, t = _coefficient_dim(name)  # independent check of the corrected units
    unit = APPENDIX_K_UNITS[name]
    assert unit.startswith("kg") and m == 1
    num, _, den = unit.partition("/")

    def powers(s, sym):
        tot = 0
        for tok in s.split():
            if tok.startswith(sym):
                tot += int(tok.split("^")[1]) if "^" in tok else 1
        return tot
    assert powers(num, "m") - powers(den, "m") == ln
    assert powers(num, "s") - powers(den, "s") == t


# Thesis Table L.2 (dimensional, 10/10 zig-zag) and Table 8.3 (primed), Table K.1 scales.
TABLE_L2 = {
    "Xudot": -2.2174e7, "Xuu": -7.6277e4, "Xvv": -1.7232e6, "Xrr": -1.9238e10,
    "Xvr": -3.9136e8, "Xuvv": 1.0870e5, "Xrvu": 2.4520e7, "Xurr": 1.1708e9,
    "Yvdot": -2.7762e8, "Yuv": -1.6568e6, "Yur": 8.9529e6, "Yuur": 3.7678e6, "Yuuv": 3.3360e4,
    "Yvvv": 7.8820e6, "Yrrr": 2.9089e13, "Yrrv": 5.7268e11, "Yvvr": 3.8801e9,
    "Y|v|v": -8.5194e5, "Y|r|v": 7.8446e7, "Y|v|r": -6.1387e7, "Y|r|r": 1.9175e10,
    "Nrdot": -1.4321e12, "Nuv": -1.0253e8, "Nur": -1.0185e10, "Nuur": -4.3452e8,
    "Nuuv": -3.3551e6, "Nvvv": -1.0429e9, "Nrrr": -3.6233e15, "Nrrv": -7.1146e13,
    "Nvvr": -4.7906e11, "N|v|v": 8.7185e7, "N|r|v": -7.2511e9, "N|v|r": 5.8581e9,
    "N|r|r": -1.8265e12,
}
TABLE_83 = {
    "Xudot": -0.020314, "Xuu": -0.022361, "Xvv": -0.505162, "Xrr": -0.055075,
    "Xvr": -0.358526, "Xuvv": 0.254096, "Xrvu": 0.179115, "Xurr": 0.026726,
    "Yvdot": -0.254329, "Yuv": -0.485691, "Yur": 0.008202, "Yuur": 0.027523, "Yuuv": 0.077980,
    "Yvvv": 18.424394, "Yrrr": 2.075088, "Yrrv": 13.072945, "Yvvr": 28.343265,
    "Y|v|v": -0.249748, "Y|r|v": 0.071865, "Y|v|r": -0.056236, "Y|r|r": 0.054895,
    "Nrdot": -0.012812, "Nuv": -0.093928, "Nur": -0.029157, "Nuur": -0.009919,
    "Nuuv": -0.024508, "Nvvv": -7.618022, "Nrrr": -0.807732, "Nrrv": -5.075244,
    "Nvvr": -10.935739, "N|v|v": 0.079871, "N|r|v": -0.020759, "N|v|r": 0.016771,
    "N|r|r": -0.016340,
}


@pytest.mark.parametrize("name", sorted(TABLE_L2))
def test_thesis_table_L2_to_table_8_3(name):
    """Table L.2 values (5 digits) converted with Table K.1 reproduce Table 8.3 (Xuuu excluded)."""
    primed = T.nondimensional_value(name, TABLE_L2[name], RHO, L, D, U)
    assert math.isclose(primed, TABLE_83[name], rel_tol=1e-4, abs_tol=1e-6)
    back = dimensional_value(name, TABLE_83[name], RHO, L, D, U)
    assert math.isclose(back, TABLE_L2[name], rel_tol=1e-4, abs_tol=1e-6 / nondimensional_factor(name, RHO, L, D, U))


def test_thesis_straight_run_and_xuuu_misprint():
    """Table L.1 -> Table 8.2: Xudot' and Xuu' ≈ -0.022 as printed; Table 8.2's Xuuu' is L times
    too small (the thesis used L² for Xuuu although K.3 prints the correct L)."""
    f = lambda n, x: T.nondimensional_value(n, x, RHO, L, D, U)  # noqa: E731
    assert math.isclose(f("Xudot", -2.4016e7), -0.022001, rel_tol=5e-5)
    assert math.isclose(f("Xuu", -7.5046e4), -0.022000, rel_tol=5e-5)
    ours = f("Xuuu", -6.8400e-2)
    printed = -4.996520e-10
    assert math.isclose(ours, -6.84e-2 * U / (0.5 * RHO * L * D), rel_tol=1e-14)
    assert math.isclose(ours / printed, L, rel_tol=1e-3)


def test_mmg_correspondence():
    """MMG hull terms are written in primed variables at the actual speed; with u = U (v ≪ U) the
    polynomial terms with the extra u factors give the same force and the same primed value."""
    q = 0.5 * RHO * L * D
    # MMG primed values, KVLCC2 (docs/mmg_model.md#kvlcc2-parameters)
    mmg = {("Y", "v"): -0.315, ("Y", "r"): 0.083, ("N", "v"): -0.137, ("N", "r"): -0.049,
           ("Y", "vvv"): -1.607, ("Y", "vvr"): 0.379, ("Y", "rrr"): 0.008,
           ("X", "vv"): -0.040, ("X", "vr"): 0.002, ("X", "rr"): 0.011}
    # polynomial equivalents: pad with u factors to total order 2 (order ≥ 2 unchanged)
    equiv = {("Y", "v"): "Yuv", ("Y", "r"): "Yur", ("N", "v"): "Nuv", ("N", "r"): "Nur",
             ("Y", "vvv"): "Yvvv", ("Y", "vvr"): "Yvvr", ("Y", "rrr"): "Yrrr",
             ("X", "vv"): "Xvv", ("X", "vr"): "Xvr", ("X", "rr"): "Xrr"}
    # explicit: Y = ½ρLdU² Y'v v/U = ½ρLd U Y'v v = Yuv u v at u = U  =>  Yuv = ½ρLd Y'v
    assert math.isclose(dimensional_value("Yuv", -0.315, RHO, L, D, U), q * -0.315, rel_tol=1e-14)
    for (eq, pw), cp in mmg.items():
        name = equiv[(eq, pw)]
        v, r = 1e-4 * U, 3e-5 * U / L  # small v: the actual speed equals U to 5e-9
        u = U
        Ua = math.hypot(u, v)
        vp, rp = v / Ua, r * L / Ua
        k = L if eq == "N" else 1.0
        F_mmg = q * k * Ua ** 2 * cp * vp ** pw.count("v") * rp ** pw.count("r")
        c = dimensional_value(name, cp, RHO, L, D, U)
        kin = {C.U: np.array([u]), C.V: np.array([v]), C.R: np.array([r])}
        F_poly = c * regressor(name, kin)[0]
        assert math.isclose(F_poly, F_mmg, rel_tol=1e-6), name
        # and the primed value of the polynomial coefficient is the MMG primed value
        assert math.isclose(T.nondimensional_value(name, c, RHO, L, D, U), cp, rel_tol=1e-14)


def test_bad_scales():
    for field, args in (("rho", (0, L, D, U)), ("L", (RHO, -1, D, U)), ("d", (RHO, L, float("nan"), U)),
                        ("U", (RHO, L, D, "x"))):
        with pytest.raises(InputError) as ei:
            nondimensional_factor("Xuu", *args)
        assert field in str(ei.value)


def test_dimensional_value_vectorised_and_inverse():
    cp = np.array([-0.1, 0.2, 0.3])
    c = dimensional_value("Nrrv", cp, RHO, L, D, U)
    np.testing.assert_allclose(T.nondimensional_value("Nrrv", c, RHO, L, D, U), cp, rtol=1e-14)


# --------------------------------------------------------------------------------------------------
# display
# --------------------------------------------------------------------------------------------------

def test_display_name():
    assert display_name("Xudot") == "X\u1d64\u0307"
    assert display_name("Xrvu") == "X\u1d63\u1d65\u1d64"         # user's order
    assert display_name("Y|v|v") == "Y|\u1d65|\u1d65"
    assert display_name("Xudot", "latex") == "X_{\\dot{u}}"
    assert display_name("N|r|v", "latex") == "N_{|r|v}"
    assert display_name("Nrdot", "html") == "N<sub>r\u0307</sub>"
    assert display_name("Xrvu", "plain") == "X_rvu"
    with pytest.raises(InputError):
        display_name("Xuu", "fancy")


def test_named_extensions_of_a_preset():
    """'lar35+Yuu,Nuu' instead of typing 37 names; '-' removes, matched by product; errors name the set."""
    from shipid.engine.regression import term_set

    ext = term_set("lar35+Yuu,Nuu")
    assert ext.names == T.LAR35 + ("Yuu", "Nuu") and ext.name == "lar35+Yuu,Nuu"
    trimmed = term_set("lar35+Yuu-Xuuu,Xvur")                 # Xvur is lar35's Xrvu by product
    assert "Xuuu" not in trimmed and "Xrvu" not in trimmed and "Yuu" in trimmed and len(trimmed) == 34
    for bad, needle in (("lar35+", "nothing after"), ("lar35+Xuu", "already in the set"), ("lar35-Yuu", "not in term set")):
        with pytest.raises(InputError, match=needle):
            term_set(bad)
