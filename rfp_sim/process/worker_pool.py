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

``multiprocessing.Pool`` never notices a worker that dies mid-task (the OOM killer, a crash in
native code): it starts a replacement and waits for the lost result forever. The results of
:class:`WorkerPool` are watched instead: every :data:`POLL_S` the pool's workers are looked
at, and one that has died raises :class:`WorkerDied` naming how.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import multiprocessing.pool
import signal
import threading
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from multiprocessing.process import BaseProcess
from typing import Any, TypeVar

from rfp_sim.errors import RfpSimError

_SIGNALS = {signal.SIGINT, signal.SIGTERM}
#: How often the workers are looked at while waiting for a result [s].
POLL_S = 0.5
#: How long ``Pool.terminate`` may wait for the task queue's lock before it is freed [s].
TERMINATE_WAIT_S = 2.0
T = TypeVar("T")


class WorkerDied(RfpSimError):
    """A worker process ended while the pool was working (killed, or crashed)."""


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


def _how(code: int) -> str:
    """How a process ended, from its ``exitcode`` (negative: the signal that killed it)."""
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        hint = " (out of memory?)" if -code == signal.SIGKILL else ""
        return f"was killed by {name}{hint}"
    return f"exited with code {code}"


class WorkerPool:
    """A started pool and its worker processes; the ``imap`` s watch the workers."""

    def __init__(self, pool: multiprocessing.pool.Pool, workers: list[BaseProcess]) -> None:
        self.pool, self.workers = pool, workers

    def imap(self, func: Callable[[Any], T], items: Iterable[Any]) -> Iterator[T]:
        """``func`` of each item, in order."""
        return self._watched(self.pool.imap(func, items))

    def imap_unordered(self, func: Callable[[Any], T], items: Iterable[Any]) -> Iterator[T]:
        """``func`` of each item, as they finish."""
        return self._watched(self.pool.imap_unordered(func, items, chunksize=1))

    def map(self, func: Callable[[Any], T], items: Iterable[Any]) -> list[T]:
        return list(self.imap(func, items))

    def _watched(self, results: multiprocessing.pool.IMapIterator) -> Iterator[T]:
        while True:
            try:
                yield results.next(timeout=POLL_S)
            except StopIteration:
                return
            except multiprocessing.TimeoutError:
                dead = [w for w in self.workers if w.exitcode is not None]
                if dead:
                    raise WorkerDied(f"worker process {dead[0].pid} "
                                     f"{_how(int(dead[0].exitcode or 0))}") from None


@contextmanager
def worker_pool(processes: int) -> Iterator[WorkerPool]:
    """A :class:`WorkerPool` of ``processes`` :func:`quiet_worker` s.

    On a clean exit the pool is closed and joined (each worker finishes and exits on its own);
    on an error or an interrupt it is terminated (SIGTERM: the workers end silently).
    """
    ctx = multiprocessing.get_context(start_method())
    before = set(multiprocessing.active_children())
    with _signals_blocked():
        pool = ctx.Pool(processes, initializer=quiet_worker)
    workers = [p for p in multiprocessing.active_children() if p not in before]
    try:
        yield WorkerPool(pool, workers)
    except BaseException:
        _terminate(pool)
        raise
    pool.close()
    pool.join()


def _terminate(pool: multiprocessing.pool.Pool) -> None:
    """``pool.terminate()`` that cannot hang on a worker that died waiting for a task.

    An idle worker holds the task queue's read lock while it waits; one that is killed there
    (SIGTERM to the process group, the OOM killer) never releases it, and ``Pool.terminate``
    then blocks forever acquiring it (CPython gh-96062). The pool is terminated from a helper
    thread; if that has not finished after :data:`TERMINATE_WAIT_S` — live workers give the
    lock up at once when the pool sends them its sentinels, so only a dead one keeps it —
    the lock is released on the dead worker's behalf.
    """
    stopper = threading.Thread(target=pool.terminate, name="pool-terminate", daemon=True)
    stopper.start()
    stopper.join(TERMINATE_WAIT_S)
    if stopper.is_alive():
        lock = getattr(getattr(pool, "_inqueue", None), "_rlock", None)
        if lock is not None:
            with contextlib.suppress(ValueError):  # released meanwhile
                lock.release()
        stopper.join()
    pool.join()
