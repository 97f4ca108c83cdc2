"""Worker processes for the rollouts: bounded, quiet on Ctrl-C, never left behind.

:func:`worker_count` caps a requested number of workers at the machine's cores;
:func:`worker_pool` is a context manager around a
:class:`concurrent.futures.ProcessPoolExecutor` whose workers ignore SIGINT (the
parent alone handles Ctrl-C, so no worker prints a traceback) and which, when
the block ends by an exception (an interrupt included), cancels what is queued
and terminates its processes instead of waiting for them.
"""

from __future__ import annotations

import contextlib
import os
import signal
from concurrent.futures import ProcessPoolExecutor

__all__ = ["worker_count", "worker_pool"]


def worker_count(requested: int) -> int:
    """``requested`` capped at the cores this process may use (at least 1).

    Examples
    --------
    >>> worker_count(1)
    1
    >>> worker_count(10 ** 6) <= (os.cpu_count() or 1)
    True
    """
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(int(requested), cores))


def _ignore_interrupt():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def worker_pool(workers: int):
    """A process pool of ``workers`` processes (``None`` for fewer than 2).

    On a normal exit the pool is shut down after its work; on an exception
    its queued work is cancelled and its processes are terminated.

    Examples
    --------
    >>> with worker_pool(1) as executor:                 # one worker: run in this process
    ...     executor is None
    True
    """
    if workers < 2:
        yield None
        return
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_interrupt)
    try:
        yield pool
    except BaseException:
        procs = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            with contextlib.suppress(Exception):
                p.terminate()
        for p in procs:
            with contextlib.suppress(Exception):
                p.join(timeout=5)
        raise
    pool.shutdown()
