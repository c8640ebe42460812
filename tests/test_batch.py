"""engine/batch.py: a worker that dies mid-batch (issue 10, bad input).

Its unfinished tasks re-run and the result is identical to the serial run; an item that keeps
killing its worker is a clear WorkerDiedError within bounded time, with no process left behind;
an exception raised by the work function itself propagates unchanged and is not retried.
"""
from __future__ import annotations

import importlib.util
import multiprocessing as mp
import os
import signal
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from shipid.engine.batch import MAX_ATTEMPTS, WorkerDiedError, run_batch
from shipid.engine.errors import InputError, ShipidWarning

HAVE_DASK = importlib.util.find_spec("distributed") is not None
needs_dask = pytest.mark.skipif(not HAVE_DASK, reason="dask[distributed] not installed (pip install 'shipid[dask]')")
VICTIM = 2


def _value(i: int) -> float:
    return float(np.random.default_rng([11, i]).normal(size=20).sum())


def _dies_once(item):
    """Item VICTIM kills its own process (SIGKILL, as the OOM killer would) the first time only."""
    i, marker = item
    if i == VICTIM:
        try:
            Path(marker).touch(exist_ok=False)
        except FileExistsError:
            pass
        else:
            os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.05)
    return _value(i)


def _always_dies(i):
    if i == VICTIM:
        os._exit(3)
    return _value(i)


def _raises(item):
    """Item VICTIM raises; every call of it is logged (one line each) so a retry would show."""
    i, log = item
    if i == VICTIM:
        with open(log, "a") as fh:
            fh.write("called\n")
        raise ValueError(f"bad item {i}")
    return _value(i)


def _children() -> set[int]:
    """pids of the live child processes of this one (the multiprocessing resource tracker aside)."""
    mp.active_children()                      # reaps finished multiprocessing children
    try:
        import psutil
    except ImportError:
        pids = set()
        for d in Path("/proc").iterdir():
            try:
                if d.name.isdigit() and (d / "stat").read_text().rsplit(")", 1)[1].split()[1] == str(os.getpid()) \
                        and "resource_tracker" not in (d / "cmdline").read_text():
                    pids.add(int(d.name))
            except (OSError, IndexError):
                pass
        return pids
    out = set()
    for p in psutil.Process().children(recursive=True):
        try:
            if p.status() != psutil.STATUS_ZOMBIE and "resource_tracker" not in " ".join(p.cmdline()):
                out.add(p.pid)
        except psutil.Error:
            pass
    return out


def _assert_no_children_left(before: set[int], within: float = 5.0) -> None:
    t0 = time.perf_counter()
    while (left := _children() - before) and time.perf_counter() - t0 < within:
        time.sleep(0.1)
    assert not left, f"child processes left running: {sorted(left)}"


SERIAL = [_value(i) for i in range(6)]


def test_batch_worker_killed_once_reruns_processes(tmp_path):
    before = _children()
    items = [(i, str(tmp_path / "killed")) for i in range(6)]
    with pytest.warns(ShipidWarning, match=r"worker died \(signal 9.*\); re-running \d+ unfinished task"):
        out = run_batch(_dies_once, items, workers=2)
    assert (tmp_path / "killed").exists()     # the kill did happen
    assert out == SERIAL == run_batch(_dies_once, items, workers=1)
    _assert_no_children_left(before)


@needs_dask
def test_batch_worker_killed_once_reruns_dask_local(tmp_path):
    before = _children()
    items = [(i, str(tmp_path / "killed")) for i in range(6)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShipidWarning)  # "1 Dask worker died": timing-dependent
        out = run_batch(_dies_once, items, workers=2, scheduler="local")
    assert (tmp_path / "killed").exists()
    assert out == SERIAL
    _assert_no_children_left(before, within=10)


@pytest.mark.parametrize("scheduler", [None, pytest.param("local", marks=needs_dask)])
def test_batch_item_that_always_kills_its_worker_is_a_clear_error(scheduler):
    before = _children()
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ShipidWarning)
        with pytest.raises(WorkerDiedError, match=rf"item {VICTIM}: its worker process died") as err:
            run_batch(_always_dies, range(5), workers=2, scheduler=scheduler)
    # a guard against retrying for ever, not a timing (benchmarks/ time things): ~3 s here, but 31 s in
    # one clean-clone CI run, where each of the MAX_ATTEMPTS new worker processes imports the fresh
    # install's packages without a bytecode cache
    assert time.perf_counter() - t0 < 120
    assert isinstance(err.value, InputError)
    assert f"{MAX_ATTEMPTS} times" in str(err.value)
    if scheduler is None:
        assert "exit code 3" in str(err.value)
    _assert_no_children_left(before, within=10)


def test_batch_exception_in_func_propagates_and_is_not_retried(tmp_path):
    before = _children()
    log = tmp_path / "calls.log"
    items = [(i, str(log)) for i in range(5)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", ShipidWarning)   # no "worker died": nothing was re-run
        with pytest.raises(ValueError, match=f"^bad item {VICTIM}$"):
            run_batch(_raises, items, workers=2)
    assert log.read_text() == "called\n"
    with pytest.raises(ValueError, match=f"^bad item {VICTIM}$"):
        run_batch(_raises, items, workers=1)         # the same as serial
    _assert_no_children_left(before)
