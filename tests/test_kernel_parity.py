"""One implementation of the simulator, compiled or not (engine/sim/kernel.py).

The kernel is plain Python that numba compiles.  Run as Python (SHIPID_NO_NUMBA=1, in a
subprocess) and compiled (this process), every manoeuvre type of tests/kernel_cases.py -- turns,
zig-zags (reversal times), acceleration, schedules with and without the steering gear, a diverging
set, a harmonic external force; MMG and fitted models; RK4 and Euler -- on two differently
proportioned ships must agree to rounding: relative 1e-9 of each column's range (the same
floating-point operations; only the compiler's instruction order differs).
"""
import inspect
import os
import re
import subprocess
import sys
from pathlib import Path

import kernel_cases
import numpy as np
import pytest

from shipid.engine.sim import _jit, kernel, params

HERE = Path(__file__).resolve().parent


@pytest.mark.skipif(not _jit.COMPILED, reason="numba not installed: only the Python kernel exists")
def test_compiled_kernel_equals_python_kernel(tmp_path):
    out = tmp_path / "python.npz"
    env = dict(os.environ, SHIPID_NO_NUMBA="1")
    r = subprocess.run([sys.executable, str(HERE / "kernel_cases.py"), str(out)], env=env, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    py = np.load(out)
    nb = kernel_cases.arrays(kernel_cases.cases())
    assert sorted(py.files) == sorted(nb)
    diverged = sorted(k for k in nb if k.endswith("|diverged") and nb[k][0])
    assert diverged == ["ferry/zz20/diverging/rk4|diverged", "kvlcc2/zz20/diverging/rk4|diverged"]
    for key, b in nb.items():
        a = py[key]
        assert a.shape == b.shape, key
        if b.dtype == bool or b.size == 0:
            assert np.array_equal(a, b), key
            continue
        scale = np.nanmax(np.abs(b)) if np.isfinite(b).any() else 1.0
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * scale + 1e-300, equal_nan=True, err_msg=key)


def test_every_ship_field_reaches_the_kernel():
    """A field added to the Ship dataclasses is packed by name (params.py); the kernel must read it
    or say why not (kernel.NOT_FORCE_INPUTS), so the physics cannot silently ignore it."""
    src = inspect.getsource(kernel)
    read = set(re.findall(r"\bp\.(\w+)", src)) | set(re.findall(r"m\.ship\.(\w+)", src))
    missing = [f for f in params.FIELDS if f not in read and f not in kernel.NOT_FORCE_INPUTS]
    assert not missing, f"ship fields neither used by the kernel nor listed in NOT_FORCE_INPUTS: {missing}"
    stale = [f for f in kernel.NOT_FORCE_INPUTS if f not in params.FIELDS]
    assert not stale, f"NOT_FORCE_INPUTS names fields that do not exist: {stale}"


def test_parameters_are_packed_by_name():
    from shipid.engine.ship import load_ship

    ship = load_ship(kernel_cases.SHIPS["ferry"])
    p = params.pack_ship(ship)
    assert p.L_pp == ship.particulars.L_pp and p.f_alpha == ship.rudder.f_alpha and p.N_rrr == ship.hull.N_rrr
    assert p.m_y == ship.mass.m_y and p.I_z == pytest.approx(ship.mass.I_zG + ship.mass.m * ship.particulars.x_G ** 2)
    assert len(p) == len(params.FIELDS)


def test_a_changed_field_layout_is_a_new_type_for_numbas_cache():
    """numba caches compiled code keyed by argument types and compiles attribute access to fixed
    offsets: the packed type's name must change with the field layout, or a reordered dataclass
    would run old machine code that reads the wrong fields (seen once: a diverging case stopped
    diverging after C_b moved)."""
    import hashlib

    cls = params.SHIP_PARAMS
    assert cls.__name__ == "ShipParams_" + hashlib.sha1(",".join(params.FIELDS).encode()).hexdigest()[:12]
    assert getattr(params, cls.__name__) is cls
    # what a cache index of another layout refers to resolves to a class that matches nothing
    stale = params.ShipParams_0123456789ab
    assert stale is not cls and stale.__module__ == params.__name__
    assert params.ShipParams is not cls                  # the unhashed name of older versions, too
