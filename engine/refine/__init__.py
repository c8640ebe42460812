"""Output-error refinement of a fitted coefficient set (engine/refine/core.py: method and numerics;
docs/identification.md#output-error-refinement).  Importing this package does not load numba; the
refinement itself does."""
from __future__ import annotations

from .settings import SIGNALS, RefineSettings


def refine(result, tracks, ship, settings: RefineSettings = RefineSettings(), **kw):
    """Output-error refinement (see engine/refine/core.py `refine`)."""
    from .core import refine as _refine

    return _refine(result, tracks, ship, settings, **kw)


__all__ = ["RefineSettings", "SIGNALS", "refine"]
