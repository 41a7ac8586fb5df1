"""Run a study: the missing episodes on a backend, rows persisted as they finish, then outputs.

:func:`run_study` is the Python API of ``rfp-sim study``::

    from rfp_sim.study import run_study
    table = run_study(objectives=["gA", "gE"], disturbance="impulse",
                      sweep={"direction": range(0, 360, 30), "peak": range(100, 501, 100)},
                      out="sweep/", workers=2)           # a pyarrow.Table, one row per episode

While it runs, ``summary.json`` is rewritten every :data:`SUMMARY_EVERY_S` with the rows so
far (``"complete": false``); the Parquet, CSV and plots are written at the end.
Interrupting it (Ctrl-C) stops the backend, writes the outputs of the finished rows and
re-raises ``KeyboardInterrupt``; the same call later computes only the missing episodes.
"""

from __future__ import annotations

import numbers
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa

from rfp_sim.env.settings import EpisodeSettings
from rfp_sim.env.setup import load_trajectory
from rfp_sim.errors import EpisodeError, RfpSimError
from rfp_sim.model.robot import cached_robot
from rfp_sim.process.files import write_json_atomic
from rfp_sim.process.interrupts import interrupt_handled
from rfp_sim.study.backends import Backend, DaskBackend, LocalBackend
from rfp_sim.study.dask_address import DEFAULT_CONNECT_TIMEOUT_S
from rfp_sim.study.episode import ERROR, row_identity
from rfp_sim.study.episode_batch import BATCH_SIZE
from rfp_sim.study.plots import RatesAlong, failure_rate_plot, sweep_polar_plot
from rfp_sim.study.rows import to_table
from rfp_sim.study.spec import (
    MAX_TASKS,
    StudySpec,
    TrajectorySource,
    check_axes,
    check_counts,
    check_size,
)
from rfp_sim.study.store import StudyStore, study_folder
from rfp_sim.study.summary import per_trajectory, rate_axis, rates_along, seeded_settings
from rfp_sim.study.sweep_onsets import sweep_onsets

#: How often a running study rewrites its summary.json with the rows so far [s].
SUMMARY_EVERY_S = 10.0


class StudyInterrupted(KeyboardInterrupt):
    """Ctrl-C during a study, after its finished rows were written."""

    def __init__(self, finished: int, total: int) -> None:
        super().__init__(f"{finished} of {total} episodes finished")
        self.finished, self.total = finished, total


def _sources(trajectories: Sequence[str | os.PathLike[str]], objectives: Sequence[str],
             settings: EpisodeSettings) -> list[TrajectorySource]:
    """Plans by file (label: the file's stem; each on its own model unless ``robot`` is set)
    and by objective (planned once, cached)."""
    payload = float(settings.payload_kg)
    out = []
    for path in trajectories:
        label = Path(path).stem
        of_file = settings.replace(trajectory=path)
        traj = load_trajectory(of_file, cached_robot(of_file.robot_name, payload))
        out.append(TrajectorySource(label, traj, os.fspath(path)))
    robot = cached_robot(settings.robot_name, payload)
    for objective in objectives:
        traj = load_trajectory(settings.replace(trajectory=None, objective=objective), robot)
        out.append(TrajectorySource(objective, traj, f"objective {objective}"))
    return out


def make_spec(*, trajectories: Sequence[str | os.PathLike[str]] = (),
              objectives: Sequence[str] = (), disturbance: str = "impulse",
              params: Mapping[str, float] | None = None,
              sweep: Mapping[str, Sequence[float]] | None = None, episodes: int = 1,
              seed: int = 0, max_tasks: int = MAX_TASKS, measure_onset: bool = False,
              **settings: Any) -> StudySpec:
    """The :class:`StudySpec` of :func:`run_study`'s arguments (plans loaded or made);
    ``measure_onset`` adds the bisected onset of each row's push (:mod:`rfp_sim.study.onsets`).

    Every setting, fixed parameter and sweep value is checked, and the number of episodes
    against ``max_tasks``, before any plan is loaded or made; that each push acts within each
    plan's run once the plans are there."""
    base = EpisodeSettings().replace(**settings)
    sweep = {k: _numbers(f"sweep {k}", vals) for k, vals in (sweep or {}).items()}
    if not (trajectories or objectives):
        raise RfpSimError("a study needs --traj files or --objective names")
    spec_params = dict(params or {})
    check_counts(episodes, seed)
    check_axes(disturbance, spec_params, sweep)
    check_size(len(trajectories) + len(objectives), sweep, episodes, max_tasks)
    return StudySpec(_sources(trajectories, objectives, base), base, disturbance, spec_params,
                     sweep, episodes, seed, max_tasks, bool(measure_onset))


def _numbers(name: str, values: Sequence[object]) -> list[float]:
    """A sweep axis as floats; a value that is not a number is named."""
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise RfpSimError(f"{name} values must be numbers, got {v!r}")
        out.append(float(v))
    return out


def run_study(*, out: str | os.PathLike[str], workers: int = 1, dask_local: int | None = None,
              dask_scheduler: str | None = None, quiet: bool = True,
              batch_size: int = BATCH_SIZE, **spec_args: Any) -> pa.Table:
    """Run (or resume) the study of ``spec_args`` (:func:`make_spec`) into ``out``, in batches
    of at most ``batch_size`` episodes (:mod:`rfp_sim.study.episode_batch`; the rows do not
    depend on it)."""
    study_folder(out)  # before any plan is made
    backend = backend_for(workers, dask_local, dask_scheduler, quiet=quiet,
                          batch_size=batch_size)
    backend.check()  # an unreachable scheduler fails before any plan is made
    spec = make_spec(**spec_args)
    return execute(spec, out, backend, quiet=quiet)


def backend_for(workers: int, dask_local: int | None, dask_scheduler: str | None, *,
                dask_timeout_s: float = DEFAULT_CONNECT_TIMEOUT_S, quiet: bool = True,
                batch_size: int = BATCH_SIZE) -> Backend:
    """Local processes, or Dask (``dask_timeout_s`` [s] to reach a scheduler; ``quiet``: no
    Dask log lines), running batches of at most ``batch_size`` episodes."""
    if dask_local is not None and dask_scheduler is not None:
        raise RfpSimError("give --dask-local or --dask-scheduler, not both")
    if dask_local is not None or dask_scheduler is not None:
        return DaskBackend(local_workers=dask_local, scheduler=dask_scheduler,
                           connect_timeout_s=dask_timeout_s, quiet=quiet,
                           batch_size=batch_size)
    return LocalBackend(workers, batch_size)


def execute(spec: StudySpec, out: str | os.PathLike[str], backend: Backend, *,
            quiet: bool = True) -> pa.Table:
    """Run the missing episodes of ``spec`` on ``backend``; write and return the table.

    An episode that could not run (its error record, :mod:`rfp_sim.study.episode`) stops the
    study: the finished rows are written, then :class:`~rfp_sim.errors.EpisodeError` says which
    episode, why, how many are kept and how to resume.
    """
    tasks = spec.tasks()
    order = [t.key for t in tasks]
    by_key = {t.key: t for t in tasks}
    backend.check()  # before the folder is made: a backend that cannot run leaves nothing
    store = StudyStore(out, spec.fingerprint(), spec.describe())
    rows = store.load(lambda key: row_identity(by_key[key]) if key in by_key else None)
    done = {r["key"] for r in rows}
    pending = [t for t in tasks if t.key not in done]
    from tqdm import tqdm

    bar = tqdm(total=len(tasks), initial=len(done), disable=quiet, file=sys.stderr,
               unit="episode", desc="study", dynamic_ncols=True)
    interrupted, error = False, None
    next_summary = time.monotonic() + SUMMARY_EVERY_S
    results = backend.results(pending) if pending else iter(())
    try:
        for row in results:
            if ERROR in row:  # an error record: the episode could not run
                error = row[ERROR]
                break
            rows.append(row)  # first: a Ctrl-C between the two leaves the row in the table
            store.append(row)  # (and, if not yet on disk, it is recomputed on resume)
            bar.update(1)
            if time.monotonic() >= next_summary:
                write_json_atomic(store.folder / "summary.json",
                                  summary_record(spec, to_table(rows, order)))
                next_summary = time.monotonic() + SUMMARY_EVERY_S
    except KeyboardInterrupt:
        interrupted = True
        interrupt_handled()  # the finished episodes are written below, then reported
    finally:
        try:
            close = getattr(results, "close", None)
            if close is not None:
                close()  # stops the backend's other episodes
        finally:
            bar.close()
            store.close()
            table = write_outputs(spec, store, to_table(rows, order))
    if interrupted:
        raise StudyInterrupted(table.num_rows, len(tasks))
    if error is not None:
        raise EpisodeError(f"{error}; the study stopped: {table.num_rows} of {len(tasks)} "
                           f"episodes finished and kept in {store.folder}, rerun the same "
                           "command to resume once the cause is fixed") from None
    return table


def summary_record(spec: StudySpec, table: pa.Table) -> dict[str, Any]:
    """The summary JSON of the rows in ``table`` (``complete`` once every episode is in)."""
    return _summary(spec, table)[0]


def _summary(spec: StudySpec, table: pa.Table) -> tuple[dict[str, Any], RatesAlong | None]:
    """:func:`summary_record` and the failure rates along the swept axis it holds."""
    seeded = seeded_settings(spec) if table.num_rows else {}
    total = spec.task_count
    record: dict[str, Any] = {
        "episodes_total": total, "episodes_finished": table.num_rows,
        "complete": table.num_rows == total, "study": spec.describe(),
        "per_trajectory": per_trajectory(table, seeded) if table.num_rows else {}}
    along = _rates_along(spec, table, seeded) if table.num_rows else None
    if along is not None:
        record["failure_rate_along"] = {"axis": along.axis, "unit": along.unit,
                                        "per_trajectory": along.per_trajectory}
    return record, along


def write_outputs(spec: StudySpec, store: StudyStore, table: pa.Table) -> pa.Table:
    """Parquet, CSV, summary JSON and plots of the rows in ``table``."""
    store.write_tables(table)
    record, along = _summary(spec, table)
    summary = record["per_trajectory"]
    if summary:
        failure_rate_plot(summary, store.folder / "failure_rate.png", along)
    onsets = sweep_onsets(spec, table)
    if onsets:
        record["sweep_onsets"] = {k: o.as_json() for k, o in onsets.items()}
        sweep_polar_plot(onsets, store.folder / "sweep_polar.png")
    write_json_atomic(store.folder / "summary.json", record)
    return table


def _rates_along(spec: StudySpec, table: pa.Table, seeded: Mapping[int, bool]
                 ) -> RatesAlong | None:
    """The failure rates along the study's :func:`rate_axis` (None without a sweep)."""
    axis = rate_axis(spec.sweep)
    if axis is None:
        return None
    unit = (table.schema.field(axis).metadata or {}).get(b"unit", b"").decode()
    return RatesAlong(axis, unit, rates_along(table, axis, seeded,
                                              other_axes=len(spec.sweep) > 1))
