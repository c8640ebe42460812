"""Track column names (SI inside the engine) and their file (unit-suffixed) equivalents.

Inside the engine a track is a pandas DataFrame with these SI column names.  In CSV files angles
are written in degrees (``psi_deg``, ``delta_deg``, ``r_degps``, ``rdot_degps2``); every other
column is written as is.  Frames and signs: docs/conventions.md#earth-and-body-frames (x north, y east, psi clockwise from north,
body x forward / y starboard, origin midship; positive rudder turns to starboard).
"""
import math as _math

T = "t_s"
X = "x_m"
Y = "y_m"
PSI = "psi_rad"
U = "u_mps"
V = "v_mps"
R = "r_radps"
UDOT = "udot_mps2"
VDOT = "vdot_mps2"
RDOT = "rdot_radps2"
DELTA = "delta_rad"
N_PROP = "n_rps"
# known / measured forces (body frame, about midship)
FX = "X_N"
FY = "Y_N"
FN = "N_Nm"
THRUST = "thrust_N"
# force components written by the simulator
X_H, X_P, X_R = "X_H_N", "X_P_N", "X_R_N"
Y_H, Y_R = "Y_H_N", "Y_R_N"
N_H, N_R = "N_H_Nm", "N_R_Nm"

REQUIRED = (T, X, Y, PSI, DELTA, N_PROP)
STATE = (X, Y, PSI, U, V, R)

# SI column -> (file column, factor from SI to file unit)
_DEG = 180.0 / _math.pi
TO_FILE = {
    PSI: ("psi_deg", _DEG),
    R: ("r_degps", _DEG),
    RDOT: ("rdot_degps2", _DEG),
    DELTA: ("delta_deg", _DEG),
}
FROM_FILE = {f: (si, 1.0 / k) for si, (f, k) in TO_FILE.items()}
