"""numba when it is installed (and not disabled by SHIPID_NO_NUMBA=1), plain Python otherwise.

The simulator's physics is written once (engine/sim/kernel.py) in the subset of Python that numba
compiles; without numba the same functions run as ordinary Python (about 100x slower, same
results to rounding: tests/test_kernel_parity.py).
"""
from __future__ import annotations

import os

COMPILED = False
if not os.environ.get("SHIPID_NO_NUMBA"):
    try:
        from numba import njit as _njit
        COMPILED = True
    except ImportError:  # pragma: no cover - exercised when numba is missing
        pass


def jit(func=None, *, inline: bool = False, nogil: bool = False):
    """Compile `func` with numba (cached on disk next to the module) when available; inline=True
    inlines a small function into its callers at numba's level; nogil=True releases the GIL while
    it runs (so threads can evaluate it in parallel, e.g. the refinement's Jacobian columns)."""
    if func is None:
        return lambda f: jit(f, inline=inline, nogil=nogil)
    if COMPILED:
        return _njit(cache=True, nogil=nogil, inline="always" if inline else "never")(func)
    return func
