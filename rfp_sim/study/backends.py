"""Where a study's episodes run: local processes, or a Dask cluster (the same tasks).

Both take the study's :class:`~rfp_sim.study.episode.EpisodeTask` s and yield rows as episodes
finish (in completion order; the study sorts them). Every task is self-contained — its plan,
settings, disturbance and seed — so the rows do not depend on the backend or the number of
workers.

- :class:`LocalBackend` — ``workers`` = 1 runs in this process; more use a
  ``multiprocessing`` pool (``fork`` where available, so workers start with the models already
  imported; workers ignore Ctrl-C, which the study handles).
- :class:`DaskBackend` — ``distributed.Client`` on a new ``LocalCluster`` of ``local_workers``
  single-threaded worker processes, or on the user's scheduler at ``scheduler``
  (``tcp://HOST:8786``); its workers must be able to import ``rfp_sim`` (the same environment).
"""

from __future__ import annotations

import logging
import multiprocessing
import signal
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from rfp_sim.errors import RfpSimError
from rfp_sim.study.episode import EpisodeTask, run_episode


class Backend(Protocol):
    """Runs tasks and yields their rows as they finish."""

    def results(self, tasks: Sequence[EpisodeTask]) -> Iterator[dict[str, Any]]: ...

    def describe(self) -> str: ...


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@dataclass(frozen=True)
class LocalBackend:
    """This process (1 worker) or a pool of ``workers`` processes."""

    workers: int = 1

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise RfpSimError(f"workers must be >= 1, got {self.workers}")

    def describe(self) -> str:
        return f"{self.workers} local process" + ("es" if self.workers > 1 else "")

    def results(self, tasks: Sequence[EpisodeTask]) -> Iterator[dict[str, Any]]:
        if self.workers == 1 or len(tasks) <= 1:
            for task in tasks:
                yield run_episode(task)
            return
        methods = multiprocessing.get_all_start_methods()
        ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
        pool = ctx.Pool(min(self.workers, len(tasks)), initializer=_ignore_sigint)
        try:
            yield from pool.imap_unordered(run_episode, tasks, chunksize=1)
            pool.close()
        finally:
            pool.terminate()
            pool.join()


@dataclass(frozen=True)
class DaskBackend:
    """A new local Dask cluster of ``local_workers``, or the scheduler at ``scheduler``."""

    local_workers: int | None = None
    scheduler: str | None = None
    processes: bool = True  # LocalCluster workers as processes (False: threads, for tests)

    def __post_init__(self) -> None:
        if (self.local_workers is None) == (self.scheduler is None):
            raise RfpSimError("a Dask backend needs either local_workers or a scheduler address")
        if self.local_workers is not None and self.local_workers < 1:
            raise RfpSimError(f"Dask local workers must be >= 1, got {self.local_workers}")

    def describe(self) -> str:
        if self.scheduler is not None:
            return f"Dask scheduler {self.scheduler}"
        return f"Dask LocalCluster of {self.local_workers} workers"

    def results(self, tasks: Sequence[EpisodeTask]) -> Iterator[dict[str, Any]]:
        from distributed import Client, LocalCluster, as_completed

        cluster = None
        try:
            if self.local_workers is not None:
                cluster = LocalCluster(n_workers=self.local_workers, threads_per_worker=1,
                                       processes=self.processes, dashboard_address=None,
                                       silence_logs=logging.ERROR)
                client = Client(cluster)
            else:
                client = Client(self.scheduler, timeout="20s")
        except (OSError, TimeoutError) as err:
            if cluster is not None:
                cluster.close()
            raise RfpSimError(f"cannot reach the Dask scheduler {self.scheduler} ({err}); "
                              "check the address (tcp://HOST:8786) and that it is running"
                              ) from None
        futures = client.map(run_episode, list(tasks), pure=False)
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            client.cancel(futures)
            client.close()
            if cluster is not None:
                cluster.close()
