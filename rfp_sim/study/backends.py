"""Where a study's episodes run: local processes, or a Dask cluster (the same tasks).

Both take the study's :class:`~rfp_sim.study.episode.EpisodeTask` s, cut them into batches of
at most ``batch_size`` episodes of one plan and setting
(:func:`~rfp_sim.study.episode_batch.batches`), run each batch on one batched loop
(:func:`~rfp_sim.study.episode_batch.run_batch`) and yield its rows as batches finish (in
completion order; the study sorts them). Every task is self-contained — its plan, settings,
disturbance and seed — and the batches depend only on the task list and ``batch_size``, so
the rows do not depend on the backend or the number of workers.

- :class:`LocalBackend` — ``workers`` = 1 (or a single batch) runs in this process; more use a
  :func:`~rfp_sim.process.worker_pool.worker_pool` (``fork`` where available, after
  :func:`~rfp_sim.study.episode.warm_up` has built the first episode's loop here, so workers
  start with every module imported and the robot composed; workers ignore Ctrl-C, which
  the study handles, and end silently when the pool is terminated; a worker that dies stops
  the study in one line, where a bare ``multiprocessing`` pool would wait forever).
- :class:`~rfp_sim.study.dask_backend.DaskBackend` — ``distributed.Client`` on a new
  ``LocalCluster`` of ``local_workers`` single-threaded worker processes, or on the user's
  scheduler (``tcp://HOST:8786`` or a scheduler file); its workers must be able to import
  ``rfp_sim`` (the same version: docs/studies.md).

:meth:`Backend.check` runs before the study's folder is made: a backend that cannot run (an
unreachable scheduler) fails there and leaves nothing behind.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from rfp_sim.errors import RfpSimError
from rfp_sim.process.worker_pool import WorkerDied, worker_pool
from rfp_sim.study.dask_backend import DaskBackend as DaskBackend
from rfp_sim.study.episode import EpisodeTask, warm_up
from rfp_sim.study.episode_batch import BATCH_SIZE, batches, check_batch_size, run_batch


class Backend(Protocol):
    """Runs tasks and yields their rows as they finish."""

    def results(self, tasks: Sequence[EpisodeTask]) -> Iterator[dict[str, Any]]: ...

    def describe(self) -> str: ...

    def check(self) -> None: ...


@dataclass(frozen=True)
class LocalBackend:
    """This process (1 worker) or a pool of ``workers`` processes, each running batches of at
    most ``batch_size`` episodes."""

    workers: int = 1
    batch_size: int = BATCH_SIZE

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise RfpSimError(f"workers must be >= 1, got {self.workers}")
        check_batch_size(self.batch_size)

    def describe(self) -> str:
        return f"{self.workers} local process" + ("es" if self.workers > 1 else "")

    def check(self) -> None:
        """Nothing to check: local processes can always start."""

    def results(self, tasks: Sequence[EpisodeTask]) -> Iterator[dict[str, Any]]:
        work = batches(tasks, self.batch_size)
        if self.workers == 1 or len(work) <= 1:
            for batch in work:
                yield from run_batch(batch)
            return
        warm_up(tasks)  # the forked workers inherit the imports and the composed robot
        try:
            with worker_pool(min(self.workers, len(work))) as pool:
                for rows in pool.imap_unordered(run_batch, work):
                    yield from rows
        except WorkerDied as died:
            raise RfpSimError(f"a study {died}; the finished episodes are kept: run the same "
                              "command again to resume") from None
