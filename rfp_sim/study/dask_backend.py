"""A study's episodes on Dask: a new ``LocalCluster``, or the user's scheduler.

Every failure of the cluster ends in one line, never in Dask's traceback:

- a malformed or ``http://`` address: when the backend is made (:mod:`rfp_sim.study.dask_address`);
- an unreachable scheduler: :meth:`DaskBackend.check` connects once with a short timeout
  (:data:`~rfp_sim.study.dask_address.DEFAULT_CONNECT_TIMEOUT_S`, ``--dask-timeout`` for slow
  clusters) before the study's folder is made, so nothing is left behind;
- a scheduler lost mid-study: :class:`~rfp_sim.errors.ResumableError` (the rows that finished
  are on disk; the same command resumes);
- a batch of episodes whose workers keep dying (``distributed.scheduler.allowed-failures`` of
  them, an out-of-memory worker for instance): :class:`~rfp_sim.errors.RfpSimError` naming its
  episodes;
- a worker without ``rfp_sim``, or with another version of it: named before any episode runs.

Dask's own log lines: none with ``quiet``; else a user's cluster's warnings and errors and a
LocalCluster's errors. Those of a lost connection are always dropped (the one line says it).

Dask is imported only when this backend runs: local studies never load it.
"""

from __future__ import annotations

import logging
import math
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from rfp_sim.errors import ResumableError, RfpSimError, RfpSimWarning
from rfp_sim.study.dask_address import DEFAULT_CONNECT_TIMEOUT_S, scheduler_address
from rfp_sim.study.episode import EpisodeTask
from rfp_sim.study.episode_batch import BATCH_SIZE, batches, check_batch_size, describe, run_batch

if TYPE_CHECKING:
    from distributed import Client

_SILENT = logging.CRITICAL + 1


def installed_version() -> str:
    """``rfp_sim.__version__`` where this runs (called on each Dask worker)."""
    import rfp_sim

    return rfp_sim.__version__


@contextmanager
def dask_log_level(level: int) -> Iterator[None]:
    """Dask's loggers (``distributed`` and each ``distributed.*`` that has its own level) at
    ``level`` while the block runs; their levels are restored afterwards."""
    names = ["distributed"] + [n for n in logging.root.manager.loggerDict
                               if n.startswith("distributed.")]
    loggers = [logging.getLogger(n) for n in names]
    before = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(max(level, lg.level))
    try:
        yield
    finally:
        for lg, lv in zip(loggers, before, strict=True):
            lg.setLevel(lv)


@dataclass(frozen=True)
class DaskBackend:
    """A new local Dask cluster of ``local_workers``, or the scheduler at ``scheduler`` (an
    address or a scheduler file, :func:`~rfp_sim.study.dask_address.scheduler_address`); one
    Dask task per batch of at most ``batch_size`` episodes."""

    local_workers: int | None = None
    scheduler: str | None = None
    processes: bool = True  # LocalCluster workers as processes (False: threads, for tests)
    connect_timeout_s: float = DEFAULT_CONNECT_TIMEOUT_S  # [s] to reach the scheduler
    quiet: bool = True  # no Dask log lines (else as the module docstring says)
    batch_size: int = BATCH_SIZE

    def __post_init__(self) -> None:
        if (self.local_workers is None) == (self.scheduler is None):
            raise RfpSimError("a Dask backend needs either local_workers or a scheduler address")
        if self.local_workers is not None and self.local_workers < 1:
            raise RfpSimError(f"Dask local workers must be >= 1, got {self.local_workers}")
        if not (isinstance(self.connect_timeout_s, int | float)
                and math.isfinite(self.connect_timeout_s) and self.connect_timeout_s > 0):
            raise RfpSimError(f"--dask-timeout must be a positive number of seconds, got "
                              f"{self.connect_timeout_s!r}")
        check_batch_size(self.batch_size)
        if self.scheduler is not None:
            scheduler_address(self.scheduler)  # a malformed address fails here, before any work

    def describe(self) -> str:
        if self.scheduler is not None:
            return f"Dask scheduler {scheduler_address(self.scheduler).source}"
        return f"Dask LocalCluster of {self.local_workers} workers"

    def check(self) -> None:
        """Connect to the scheduler and disconnect: an unreachable one fails here, within
        ``connect_timeout_s`` (a LocalCluster has nothing to check)."""
        if self.scheduler is None:
            return
        with dask_log_level(_SILENT):
            client = self._connect()
            client.close()

    def _connect(self) -> Client:
        from distributed import Client

        where = scheduler_address(self.scheduler or "")
        try:
            return Client(where.address, timeout=self.connect_timeout_s, set_as_default=False)
        except (OSError, TimeoutError) as err:
            reason = _first_line(err)
            if "timed out" in reason.lower() or isinstance(err, TimeoutError):
                reason = f"no answer within {self.connect_timeout_s:g} s"
            raise RfpSimError(
                f"cannot reach the Dask scheduler {where.source} ({reason}); check that it "
                "runs and the address (tcp://HOST:PORT, port 8786 by default), or give a slow "
                "cluster more time with --dask-timeout") from None

    @contextmanager
    def _client(self) -> Iterator[Client]:
        """A client of the user's scheduler or of a new LocalCluster, closed afterwards."""
        if self.local_workers is None:
            client = self._connect()
            try:
                yield client
            finally:
                _close(client)
            return
        from distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=self.local_workers, threads_per_worker=1,
                               processes=self.processes, dashboard_address=None,
                               silence_logs=self._log_level())
        try:
            client = Client(cluster, set_as_default=False)
            try:
                yield client
            finally:
                _close(client)
        finally:
            cluster.close()

    def results(self, tasks: Sequence[EpisodeTask]) -> Iterator[dict[str, Any]]:
        from distributed import as_completed

        with dask_log_level(self._log_level()), self._client() as client:
            self._check_workers(client)
            work = batches(tasks, self.batch_size)
            futures = client.map(run_batch, work, pure=False)
            keys = {f.key: b.keys for f, b in zip(futures, work, strict=True)}
            try:
                for future in as_completed(futures, loop=client.loop):
                    yield from self._rows(future, keys[future.key])
            finally:
                if client.status == "running":
                    client.cancel(futures)

    def _rows(self, future: Any, episodes: Sequence[str]) -> list[dict[str, Any]]:
        """The rows of the finished future of the batch of ``episodes`` (their keys); a lost
        scheduler or a batch that killed its workers becomes one line (the study keeps the
        rows it has)."""
        from distributed import KilledWorker
        from distributed.client import FutureCancelledError

        try:
            return future.result()
        except FutureCancelledError as err:
            raise ResumableError(
                f"lost the Dask scheduler {self._where()} ({err.reason}); the finished "
                "episodes are kept: run the same command again to resume") from None
        except KilledWorker as err:
            raise RfpSimError(
                f"{describe(episodes)} {'was' if len(episodes) == 1 else 'were'} tried on "
                f"{err.allowed_failures + 1} Dask workers and each died while running "
                f"{'it' if len(episodes) == 1 else 'them'} (out of memory?); the finished "
                "episodes are kept. See the workers' logs") from None
        except ModuleNotFoundError as err:
            raise RfpSimError(_missing_on_worker(err)) from None

    def _check_workers(self, client: Client) -> None:
        """Warn when no worker is connected yet; refuse workers without this rfp_sim."""
        import rfp_sim

        if not client.nthreads():
            warnings.warn(f"the Dask scheduler {self._where()} has no workers yet; the "
                          "episodes wait until one connects (dask worker ADDRESS)",
                          RfpSimWarning, stacklevel=2)
            return
        try:
            versions = client.run(installed_version)
        except ModuleNotFoundError as err:
            raise RfpSimError(_missing_on_worker(err)) from None
        other = {w: v for w, v in versions.items() if v != rfp_sim.__version__}
        if other:
            worker, version = sorted(other.items())[0]
            raise RfpSimError(
                f"Dask worker {worker} has rfp-sim {version}, this process "
                f"{rfp_sim.__version__} ({len(other)} of {len(versions)} workers differ): "
                "install the same version on every worker")

    def _log_level(self) -> int:
        """Dask's log lines shown: none when quiet; else errors of a LocalCluster (its
        start-up and shut-down are this command's business) and warnings of a user's
        cluster (a worker lost, a task retried)."""
        if self.quiet:
            return _SILENT
        return logging.ERROR if self.scheduler is None else logging.WARNING

    def _where(self) -> str:
        if self.scheduler is None:
            return "of the LocalCluster"
        return scheduler_address(self.scheduler).source


def _missing_on_worker(err: ModuleNotFoundError) -> str:
    return (f"a Dask worker cannot import {err.name or err}: install rfp-sim (the same "
            "version, with its dependencies) in every worker's environment")


def _close(client: Client) -> None:
    """Close ``client``; after a lost connection quietly and without waiting for it."""
    if client.status in ("running", "connecting"):
        with dask_log_level(_SILENT):
            client.close(timeout=2)


def _first_line(err: BaseException) -> str:
    return str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
