"""A pool of worker processes that stop silently when the command stops, and never hang.

The command line routes SIGINT and SIGTERM through a Python handler that raises
:class:`~rfp_sim.process.interrupts.Interrupted`. A forked worker inherits that handler, so a
SIGTERM from the parent or a Ctrl-C in the terminal (SIGINT to the whole process group) would
raise it inside the worker and print the worker's traceback. :func:`worker_pool` gives each
worker its own dispositions instead:

- SIGINT ignored: Ctrl-C is the parent's to handle (it stops the pool and reports);
- SIGTERM at its default action: the worker ends at once, in Python or native code, without a
  word (its episode is unfinished and nothing of it is kept, so there is nothing to clean up).

The two signals are blocked in the parent while the workers are forked, so a signal that
arrives in that window waits in the parent (and is handled there once the pool exists) instead
of reaching a child that still has the parent's handler.

Each worker has its own pipe to the parent and gets one task at a time; the parent waits on
the pipes and on the workers' process sentinels together. Nothing is shared between workers:
``multiprocessing.Pool`` shares one task queue and one result queue, each behind a lock, and a
worker killed while it holds one (waiting for a task, or writing a result) leaves the lock
taken for good, so ``Pool.terminate`` — and the interpreter's exit, which runs it again — then
wait forever (CPython gh-96062). Here a worker that dies (the OOM killer, a crash in native
code, a signal) is seen at once and raises :class:`WorkerDied` naming how, and stopping the
pool only signals and joins processes.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import signal
import threading
import traceback
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from typing import Any, TypeVar

from rfp_sim.errors import RfpSimError

_SIGNALS = {signal.SIGINT, signal.SIGTERM}
#: How long a stopped worker may take to end after SIGTERM before it is killed [s].
STOP_WAIT_S = 5.0
T = TypeVar("T")


class WorkerDied(RfpSimError):
    """A worker process ended while the pool was working (killed, or crashed)."""


def quiet_worker() -> None:
    """A worker's dispositions: SIGINT ignored, SIGTERM ends the process silently; both
    unblocked."""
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


def _serve(conn: Connection) -> None:
    """A worker's loop: ``(func, index, item)`` in, ``(index, ok, value)`` out, until ``None``
    or the parent's end of the pipe closes. An exception travels as the value, with the
    worker's traceback as a note."""
    quiet_worker()
    while True:
        try:
            task = conn.recv()
        except EOFError:
            return
        if task is None:
            return
        func, index, item = task
        try:
            reply = (index, True, func(item))
        except Exception as e:  # the parent re-raises it
            e.add_note("in a worker process:\n" + traceback.format_exc().rstrip())
            reply = (index, False, e)
        try:
            conn.send(reply)
        except Exception as e:  # a value or an exception that does not pickle
            conn.send((index, False, RfpSimError(
                f"a worker's result could not be sent back: {type(e).__name__}: {e}")))


class WorkerPool:
    """Started worker processes (:attr:`workers`) and the parent's end of their pipes."""

    def __init__(self, workers: list[BaseProcess], conns: list[Connection]) -> None:
        self.workers, self._conns = workers, conns

    def imap(self, func: Callable[[Any], T], items: Iterable[Any]) -> Iterator[T]:
        """``func`` of each item, in order."""
        pending: dict[int, T] = {}
        next_index = 0
        for index, value in self._results(func, items):
            pending[index] = value
            while next_index in pending:
                yield pending.pop(next_index)
                next_index += 1

    def imap_unordered(self, func: Callable[[Any], T], items: Iterable[Any]) -> Iterator[T]:
        """``func`` of each item, as they finish."""
        for _, value in self._results(func, items):
            yield value

    def map(self, func: Callable[[Any], T], items: Iterable[Any]) -> list[T]:
        return list(self.imap(func, items))

    def _results(self, func: Callable[[Any], T], items: Iterable[Any]
                 ) -> Iterator[tuple[int, T]]:
        """(index, value) of each item as it finishes; one task per worker at a time. A worker
        that finishes gets its next task before its value is handed over, so it works while
        the caller handles the value."""
        tasks = enumerate(items)
        busy: dict[Connection, BaseProcess] = {}
        idle = list(zip(self._conns, self.workers, strict=True))
        exhausted = False

        def dispatch() -> None:
            nonlocal exhausted
            while idle and not exhausted:
                task = next(tasks, None)
                if task is None:
                    exhausted = True
                    break
                conn, worker = idle.pop()
                conn.send((func, *task))
                busy[conn] = worker

        while True:
            dispatch()
            if not busy:
                return
            by_sentinel = {w.sentinel: w for w in busy.values()}
            ready = wait([*busy, *by_sentinel])
            for conn in [r for r in ready if isinstance(r, Connection) and r in busy]:
                try:
                    index, ok, value = conn.recv()
                except EOFError:
                    continue  # the worker died: its sentinel says how
                worker = busy.pop(conn)
                idle.append((conn, worker))
                if not ok:
                    raise value
                dispatch()
                yield index, value
            for worker in (by_sentinel[r] for r in ready if r in by_sentinel):
                if worker in busy.values():
                    worker.join()
                    raise WorkerDied(f"worker process {worker.pid} "
                                     f"{_how(int(worker.exitcode or 0))}")

    def close(self) -> None:
        """Tell every worker to end after its task and wait for them (results nobody asked
        for are read and dropped, so no worker waits to send one); a worker that does not end
        within :data:`STOP_WAIT_S` is terminated."""
        for conn in self._conns:
            with contextlib.suppress(OSError):  # that worker has ended already
                conn.send(None)
        for conn, worker in zip(self._conns, self.workers, strict=True):
            while wait([conn, worker.sentinel], STOP_WAIT_S) == [conn]:
                try:
                    conn.recv()
                except EOFError:
                    break
            worker.join(STOP_WAIT_S)
        self.terminate()  # none is left unless one hung: then it is ended

    def terminate(self) -> None:
        """End every worker now: SIGTERM (silent, their default), SIGKILL for any still
        alive after :data:`STOP_WAIT_S`."""
        for worker in self.workers:
            if worker.exitcode is None:
                worker.terminate()
        for worker in self.workers:
            worker.join(STOP_WAIT_S)
            if worker.exitcode is None:
                worker.kill()
                worker.join()
        self._close_pipes()

    def _close_pipes(self) -> None:
        for conn in self._conns:
            conn.close()


@contextmanager
def worker_pool(processes: int) -> Iterator[WorkerPool]:
    """A :class:`WorkerPool` of ``processes`` :func:`quiet_worker` s.

    On a clean exit every worker finishes and exits on its own; on an error or an interrupt
    they are terminated (SIGTERM: the workers end silently).
    """
    ctx: Any = multiprocessing.get_context(start_method())  # typeshed's BaseContext has no Process
    workers: list[BaseProcess] = []
    conns: list[Connection] = []
    with _signals_blocked():
        for _ in range(processes):
            mine, theirs = ctx.Pipe()
            worker = ctx.Process(target=_serve, args=(theirs,), daemon=True)
            worker.start()
            theirs.close()
            workers.append(worker)
            conns.append(mine)
    pool = WorkerPool(workers, conns)
    try:
        yield pool
    except BaseException:
        pool.terminate()
        raise
    pool.close()
