"""The ship file, field by field: unit, whether it is required, what it feeds, and its check.

One table serves the reader (`files.ship_from_dict` validates with it) and the documentation
(README "Ship files" is generated from `markdown_table()` and a test keeps the two equal), so the
documented fields are the ones read.  Non-dimensional values are MMG primes: forces by
1/2 rho L d U^2, moments by 1/2 rho L^2 d U^2, added masses m_x, m_y by 1/2 rho L^2 d, J_z by
1/2 rho L^4 d, lengths x_P, x_H, x_R, l_R by L_pp (docs/mmg_model.md#ship-files).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FileField:
    section: str       # TOML section ("" = top level)
    key: str
    unit: str
    required: str      # "required", "optional: ...", or how it may be replaced
    feeds: str         # what the value is used for
    check: str = ""    # "positive" | "nonneg" | "fraction" (in [0, 1)) | "angle" (0 < x <= 90) | "range" ([low, high])


_F = FileField
FIELDS = (
    _F("", "name", "text", "optional: 'ship'", "the ship's name in tracks, coefficient files and reports"),
    _F("", "description", "text", "optional", "shown in the dashboard and reports"),
    _F("", "scale", "-", "optional: 1 (full scale)", "model scale lambda; checked against each track's scale", "positive"),
    _F("", "base", "text", "optional", "build this ship by Froude-scaling another ship file or preset "
       "(then only name, description, scale, rho, approach_speed are read)"),
    _F("", "rho", "kg/m^3", "optional, with base: the base's", "water density of the Froude-scaled ship", "positive"),
    _F("", "approach_speed", "m/s", "optional, with base: the base's, Froude-scaled", "approach speed of the "
       "Froude-scaled ship", "positive"),
    _F("particulars", "L_pp", "m", "required", "length: non-dimensionalisation, hull forces, IMO figures in L", "positive"),
    _F("particulars", "B", "m", "required", "beam: hull contours in the dashboard, added-mass priors", "positive"),
    _F("particulars", "d", "m", "required", "draught: non-dimensionalisation, added-mass priors", "positive"),
    _F("particulars", "displacement", "m^3", "required", "volume: the mass (m = rho x volume unless given), "
       "surge added-mass prior", "positive"),
    _F("particulars", "x_G", "m", "required", "CG forward of midship: rigid-body terms of the equations of motion"),
    _F("particulars", "C_b", "-", "optional (only the added-mass priors need it)", "block coefficient: "
       "added-mass priors (Clarke et al. 1983)", "positive"),
    _F("particulars", "rho", "kg/m^3", "required", "water density: mass, every force", "positive"),
    _F("mass", "m", "kg", "optional: rho x displacement", "mass: equations of motion", "positive"),
    _F("mass", "k_zz", "-", "one of k_zz, I_zG", "yaw radius of gyration / L_pp: I_zG = m (k_zz L_pp)^2", "positive"),
    _F("mass", "I_zG", "kg m^2", "one of k_zz, I_zG", "yaw moment of inertia about the CG", "positive"),
    _F("mass", "m_x", "- (1/2 rho L^2 d)", "required", "surge added mass: MMG reference model", "nonneg"),
    _F("mass", "m_y", "- (1/2 rho L^2 d)", "required", "sway added mass: MMG reference model", "nonneg"),
    _F("mass", "J_z", "- (1/2 rho L^4 d)", "required", "added yaw inertia: MMG reference model", "nonneg"),
    _F("propeller", "D_P", "m", "required", "propeller diameter: thrust, rudder inflow", "positive"),
    _F("propeller", "t_P", "-", "required", "thrust deduction: X_P = (1 - t_P) T", "fraction"),
    _F("propeller", "w_P0", "-", "required", "wake fraction in straight motion", "fraction"),
    _F("propeller", "x_P", "- (L_pp)", "required", "propeller position: wake change in drift and yaw"),
    _F("propeller", "k0", "-", "required", "K_T(J) = k0 + k1 J + k2 J^2 (open water)"),
    _F("propeller", "k1", "-", "required", "K_T(J), linear term"),
    _F("propeller", "k2", "-", "required", "K_T(J), quadratic term"),
    _F("propeller", "C1", "-", "required", "wake correction in drift (YY2015 eq. 16)", "positive"),
    _F("propeller", "C2_pos", "-", "required", "wake correction C2 for beta_P > 0"),
    _F("propeller", "C2_neg", "-", "required", "wake correction C2 for beta_P <= 0"),
    _F("rudder", "A_R", "m^2", "required", "rudder area: rudder normal force", "positive"),
    _F("rudder", "H_R", "m", "required", "rudder span: eta = D_P / H_R", "positive"),
    _F("rudder", "t_R", "-", "required", "steering resistance deduction: X_R", "fraction"),
    _F("rudder", "a_H", "-", "required", "hull force induced by the rudder: Y_R, N_R"),
    _F("rudder", "x_H", "- (L_pp)", "required", "position of that hull force: N_R"),
    _F("rudder", "x_R", "- (L_pp)", "required", "rudder position: N_R"),
    _F("rudder", "epsilon", "-", "required", "wake ratio rudder/propeller: rudder inflow u_R", "positive"),
    _F("rudder", "kappa", "-", "required", "propeller slipstream factor: rudder inflow u_R"),
    _F("rudder", "l_R", "- (L_pp)", "required", "effective rudder position for the flow straightening: v_R"),
    _F("rudder", "gamma_R_neg", "-", "required", "flow straightening for beta_R < 0: v_R"),
    _F("rudder", "gamma_R_pos", "-", "required", "flow straightening for beta_R >= 0: v_R"),
    _F("rudder", "f_alpha", "-", "required", "rudder lift gradient: normal force F_N", "positive"),
    _F("rudder", "rate_deg_s", "deg/s", "required", "steering-gear rate: every simulated manoeuvre", "positive"),
    _F("rudder", "max_deg", "deg", "required", "largest rudder angle", "angle"),
    _F("hull", "R0", "- (1/2 rho L d U^2)", "section optional: without it only fitted sets can be "
       "simulated", "MMG hull: straight-ahead resistance"),
    *(_F("hull", k, "- (1/2 rho L d U^2)" if k[0] != "N" else "- (1/2 rho L^2 d U^2)", "required with [hull]",
         "MMG hull derivative (reference model, rps trim)")
      for k in ("X_vv", "X_vr", "X_rr", "X_vvvv", "Y_v", "Y_r", "Y_vvv", "Y_vvr", "Y_vrr", "Y_rrr",
                "N_v", "N_r", "N_vvv", "N_vvr", "N_vrr", "N_rrr")),
    _F("operation", "approach_speed", "m/s", "required", "approach speed: default speed of every manoeuvre, "
       "U of the primes, rps trim", "positive"),
    *(_F("envelope", k, u, "section optional (written by `shipid fit --ship-out`)",
         f"[low, high] {what} of the data the ship was identified from: simulations report where they leave it",
         "range")
      for k, u, what in (("drift_deg", "deg", "drift angle"), ("yaw_rate_nd", "- (r L / U)", "yaw rate"),
                         ("speed_ratio", "- (U / approach_speed)", "speed ratio"), ("rudder_deg", "deg", "rudder angle"))),
)


def fields_of(section: str) -> tuple[FileField, ...]:
    return tuple(f for f in FIELDS if f.section == section)


def field_of(section: str, key: str) -> FileField:
    return next(f for f in FIELDS if f.section == section and f.key == key)


def markdown_table() -> str:
    """The README table of the ship file's fields."""
    rows = ["| section | field | unit | required | feeds |", "|---|---|---|---|---|"]
    for f in FIELDS:
        rows.append(f"| {f'[{f.section}]' if f.section else '(top)'} | `{f.key}` | {f.unit} | {f.required} | {f.feeds} |")
    return "\n".join(rows)
