"""Regression: coefficient names and term sets (`terms`), fit settings (`settings`), regression
data (`data`), solving one equation with diagnostics (`solve`), the fit of a set (`fit`), the
per-coefficient force decomposition (`decompose`), a set in the MMG form as a ship file (`mmg_form`)."""
from .data import (
                   KN,
                   KNOWN_WORDS,
                   KX,
                   KY,
                   TRACK_COL,
                   default_h,
                   default_h_rule,
                   known_forces,
                   known_source,
                   regression_data,
                   rigid_body_side,
                   sampling_interval,
)
from .decompose import contribution_rms, decompose
from .fit import FitResult, fit, mmg_equivalent, nondim_scales, reference_primed
from .mmg_form import MMG_FIELDS, mmg_form_equivalent, ship_file_text, ship_from_fit, write_ship_file
from .settings import KNOWN_MODES, FitSettings, parse_rank
from .solve import EquationFit, Unresolved, solve_equation
from .terms import (
                    Term,
                    TermSet,
                    is_mmg_form,
                    nondimensional_factor,
                    parse_term,
                    preset,
                    preset_names,
                    regressor,
                    term_set,
)

__all__ = ["KX", "KY", "KN", "TRACK_COL", "default_h", "default_h_rule", "sampling_interval", "known_source", "KNOWN_WORDS",
           "known_forces", "regression_data", "rigid_body_side",
           "decompose", "contribution_rms", "FitResult", "fit", "mmg_equivalent", "nondim_scales",
           "reference_primed", "KNOWN_MODES", "FitSettings", "parse_rank", "EquationFit", "Unresolved",
           "solve_equation", "Term", "TermSet", "nondimensional_factor", "parse_term", "preset", "preset_names",
           "regressor", "term_set", "is_mmg_form", "MMG_FIELDS", "mmg_form_equivalent", "ship_from_fit",
           "ship_file_text", "write_ship_file"]
