"""A pool of worker processes that stop silently when the command stops.

The command line routes SIGINT and SIGTERM through a Python handler that raises
:class:`~rfp_sim.process.interrupts.Interrupted`. A forked worker inherits that handler, so
``Pool.terminate()`` (which sends SIGTERM) or a Ctrl-C in the terminal (SIGINT to the whole
process group) would raise it inside the worker, and ``multiprocessing`` prints the worker's
traceback. :func:`worker_pool` gives each worker its own dispositions instead:

- SIGINT ignored: Ctrl-C is the parent's to handle (it stops the pool and reports);
- SIGTERM at its default action: the worker ends at once, in Python or native code, without a
  word (its episode is unfinished and nothing of it is kept, so there is nothing to clean up).

The two signals are blocked in the parent while the workers are forked, so a signal that
arrives in that window waits in the parent (and is handled there once the pool exists) instead
of reaching a child that still has the parent's handler.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.pool
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_SIGNALS = {signal.SIGINT, signal.SIGTERM}


def quiet_worker() -> None:
    """Pool initializer: SIGINT ignored, SIGTERM ends the process silently; both unblocked."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _SIGNALS)


@contextmanager
def _signals_blocked() -> Iterator[None]:
    """Block SIGINT and SIGTERM in this thread while the block runs (main thread only: other
    threads never run Python signal handlers)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)


def start_method() -> str:
    """``fork`` where the platform has it (workers start with the models already imported),
    else ``spawn``."""
    return "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"


@contextmanager
def worker_pool(processes: int) -> Iterator[multiprocessing.pool.Pool]:
    """A ``multiprocessing`` pool of ``processes`` :func:`quiet_worker` s.

    On a clean exit the pool is closed and joined (each worker finishes and exits on its own);
    on an error or an interrupt it is terminated (SIGTERM: the workers end silently).
    """
    ctx = multiprocessing.get_context(start_method())
    with _signals_blocked():
        pool = ctx.Pool(processes, initializer=quiet_worker)
    try:
        yield pool
    except BaseException:
        pool.terminate()
        pool.join()
        raise
    pool.close()
    pool.join()
