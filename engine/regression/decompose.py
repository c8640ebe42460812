"""Per-coefficient force contributions over a track (thesis §8.2, Figs. 8.9-8.16)."""
from __future__ import annotations

from typing import Mapping

import numpy as np
import pandas as pd

from .. import columns as C
from ..ship import Ship
from .data import KN, KX, KY, mmg_coupling, rigid_body_side
from .terms import is_mmg_form, parse_term, regressor


def decompose(coefficients: Mapping[str, float], kin: pd.DataFrame, ship: Ship, *, xg: bool = True,
              known: Mapping[str, np.ndarray] | None = None) -> dict[str, pd.DataFrame]:
    """Contribution c_i * phi_i of every coefficient to X (N), Y (N), N (N m) over time.

    kin: kinematics table with t_s, u, v, r and their derivatives (e.g. `identify.regression_data`
    or a simulated track).  Returns {'X'|'Y'|'N': DataFrame} with t_s, one column per coefficient,
    'hull_total' (sum of the contributions), 'known' (propeller + rudder, if available) and
    'rigid_body' (the inertial side of the regression equation): hull_total + known = rigid_body
    when the set reproduces the data exactly.  For a set in the MMG form 'rigid_body' includes the
    added-mass coupling of the MMG equations of motion, -m_y v r in X and +m_x u r in Y
    (`data.mmg_coupling`, docs/identification.md#mmg-form).
    """
    rhs = dict(rigid_body_side(kin, ship, xg))
    if is_mmg_form(coefficients):
        values = {parse_term(n).key: float(v) for n, v in coefficients.items()}
        for eq, (key, phi) in mmg_coupling(kin).items():
            rhs[eq] = rhs[eq] + values.get(key, 0.0) * phi
    if known is None and all(k in kin.columns for k in (KX, KY, KN)):
        known = {"X": kin[KX].to_numpy(), "Y": kin[KY].to_numpy(), "N": kin[KN].to_numpy()}
    out = {}
    for eq in ("X", "Y", "N"):
        cols = {C.T: kin[C.T].to_numpy()}
        total = np.zeros(len(kin))
        for name, val in coefficients.items():
            t = parse_term(name)
            if t.equation != eq:
                continue
            contrib = float(val) * regressor(t, kin)
            cols[name] = contrib
            total += contrib
        cols["hull_total"] = total
        if known is not None:
            cols["known"] = np.asarray(known[eq], float)
        cols["rigid_body"] = rhs[eq]
        out[eq] = pd.DataFrame(cols)
    return out


def contribution_rms(parts: Mapping[str, pd.DataFrame]) -> dict[str, float]:
    """RMS of each coefficient's contribution (N or N m): a ranking of influence."""
    res = {}
    for eq, df in parts.items():
        for c in df.columns:
            if c in (C.T, "hull_total", "known", "rigid_body"):
                continue
            res[c] = float(np.sqrt(np.mean(df[c].to_numpy() ** 2)))
    return res
