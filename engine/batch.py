"""One executor interface for batches (ensembles, studies, fleets).

``run_batch(func, items, workers=..., scheduler=...)`` maps a picklable function over items and
returns the results in the order of the items:

- ``workers=1`` (and no scheduler): serial, in this process;
- ``workers=N`` (N > 1, no scheduler): N local processes (``concurrent.futures.ProcessPoolExecutor``,
  no cluster needed, one BLAS thread each); ``workers=None`` uses ``os.cpu_count()``;
- ``scheduler="tcp://host:port"``: the Dask distributed cluster at that address;
- ``scheduler="local"``: a Dask ``LocalCluster`` with ``workers`` processes (one thread each),
  started for the batch and closed after it.

Dask (``pip install 'shipid[dask]'``) is imported only when a scheduler is given.  The results do
not depend on the executor: every item carries what it needs (its own seed), so seeded work gives
the same results serial and parallel.  A progress line is drawn on stderr, only when stderr is a
terminal and only once the batch has run for more than `PROGRESS_AFTER_S` seconds.
"""
from __future__ import annotations

import os
import sys
import time
from typing import Any, Callable, Iterable, Sequence

from .errors import InputError

__all__ = ["run_batch", "check_executor", "PROGRESS_AFTER_S", "CONNECT_TIMEOUT_S"]

#: a batch that has run longer than this shows its progress line (on a terminal)
PROGRESS_AFTER_S = 2.0
#: seconds to wait for a Dask scheduler to answer before giving up with an InputError
CONNECT_TIMEOUT_S = 5.0


def check_executor(workers: int | None, scheduler: str | None) -> None:
    """InputError unless `workers` is None or a whole number >= 1 and `scheduler` is None, 'local' or
    'tcp://host:port' (checked before any work)."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers must be a whole number >= 1, got {workers!r}")
    if scheduler is None or scheduler == "local":
        return
    if not isinstance(scheduler, str) or not scheduler.startswith(("tcp://", "tls://")) \
            or ":" not in scheduler.split("://", 1)[1]:
        raise InputError(f"scheduler must be 'local' or an address tcp://host:port, got {scheduler!r}")


class _Progress:
    def __init__(self, total: int, desc: str, stream=None):
        self.total, self.desc = total, desc
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = time.perf_counter()
        self.shown = False
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def update(self, done: int) -> None:
        el = time.perf_counter() - self.t0
        if not self.tty or el < PROGRESS_AFTER_S:
            return
        frac = done / max(self.total, 1)
        bar = "#" * int(30 * frac)
        eta = el / frac - el if frac > 0 else float("nan")
        self.stream.write(f"\r  {self.desc} [{bar:<30}] {done}/{self.total}  {el:5.0f} s, ~{eta:4.0f} s left ")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            self.stream.write("\r" + " " * 78 + "\r")
            self.stream.flush()


def run_batch(func: Callable[[Any], Any], items: Iterable[Any], *, workers: int | None = 1,
              scheduler: str | None = None, desc: str = "batch", progress: Callable | None = None,
              stream=None) -> list:
    """``[func(item) for item in items]``, on the executor chosen by `workers` and `scheduler`.

    Parameters
    ----------
    func : callable
        A picklable (module-level) function of one item.
    items : iterable
        Picklable items; each should carry its own seed if the work is random.
    workers : int or None
        1: serial in this process (default); N > 1: N local processes; None: ``os.cpu_count()``.
        With ``scheduler="local"``: the number of Dask worker processes.
    scheduler : str, optional
        ``"tcp://host:port"`` (a running Dask scheduler) or ``"local"`` (a Dask LocalCluster).
    desc : str
        Label of the progress line.
    progress : callable(done, total), optional
        Called after each finished item (e.g. by the dashboard).
    stream : file, optional
        Where the progress line goes (default stderr; drawn only on a terminal).

    Returns
    -------
    list
        The results in the order of `items`.

    Raises
    ------
    InputError
        Bad `workers` / `scheduler`, Dask not installed, or a scheduler that does not answer within
        `CONNECT_TIMEOUT_S`.
    """
    check_executor(workers, scheduler)
    items = list(items)
    n = len(items)
    bar = _Progress(n, desc, stream)
    results: list = [None] * n

    def done(k: int) -> None:
        bar.update(k)
        if progress is not None:
            progress(k, n)

    try:
        if scheduler is not None:
            _run_dask(func, items, workers, scheduler, results, done)
        elif (workers or os.cpu_count() or 1) == 1 or n <= 1:
            for i, it in enumerate(items):
                results[i] = func(it)
                done(i + 1)
        else:
            _run_processes(func, items, workers or os.cpu_count() or 1, results, done)
    finally:
        bar.close()
    return results


def _one_thread() -> None:
    """Worker initializer: one BLAS/OpenMP thread per process (N processes on N cores; the linear
    algebra would otherwise start as many threads as cores in every process and oversubscribe)."""
    os.environ.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - optional
        return
    threadpool_limits(1)


def _run_processes(func, items, workers, results, done) -> None:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # 'spawn' would re-import the caller's __main__; fork (Linux) starts faster and needs no guard
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    with ProcessPoolExecutor(max_workers=min(workers, len(items)), mp_context=ctx, initializer=_one_thread) as ex:
        futs = {ex.submit(func, it): i for i, it in enumerate(items)}
        k = 0
        for f in as_completed(futs):
            results[futs[f]] = f.result()
            k += 1
            done(k)


def _dask():
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise InputError("a Dask scheduler needs the optional dependency: pip install 'shipid[dask]' "
                         "(dask[distributed])") from None
    import distributed

    return distributed


def _run_dask(func, items, workers, scheduler, results, done) -> None:
    distributed = _dask()
    cluster = None
    try:
        if scheduler == "local":
            cluster = distributed.LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                               processes=True, dashboard_address=None, silence_logs=40)
            client = distributed.Client(cluster)
        else:
            try:
                client = distributed.Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
            except (OSError, TimeoutError) as e:
                raise InputError(f"the Dask scheduler at {scheduler} does not answer ({e.__class__.__name__} "
                                 f"within {CONNECT_TIMEOUT_S:g} s): start it (dask scheduler) or check the "
                                 "address") from None
        with client:
            futs = client.map(func, items, pure=False)
            index = {f.key: i for i, f in enumerate(futs)}
            k = 0
            for f in distributed.as_completed(futs):
                results[index[f.key]] = f.result()
                k += 1
                done(k)
    finally:
        if cluster is not None:
            cluster.close()


def chunks(seq: Sequence, n: int) -> list:
    """`seq` split into at most `n` consecutive chunks of near-equal size (for coarse tasks)."""
    n = max(1, min(n, len(seq)))
    q, r = divmod(len(seq), n)
    out, i = [], 0
    for k in range(n):
        j = i + q + (k < r)
        out.append(list(seq[i:j]))
        i = j
    return out
