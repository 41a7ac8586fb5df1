"""Run a study: the missing episodes on a backend, rows persisted as they finish, then outputs.

:func:`run_study` is the Python API of ``rfp-sim study``::

    from rfp_sim.study import run_study
    table = run_study(objectives=["gA", "gE"], disturbance="impulse",
                      sweep={"direction": range(0, 360, 30), "peak": range(100, 501, 100)},
                      out="sweep/", workers=2)           # a pyarrow.Table, one row per episode

Interrupting it (Ctrl-C) stops the backend, writes the outputs of the finished rows and
re-raises ``KeyboardInterrupt``; the same call later computes only the missing episodes.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa

from rfp_sim.env.settings import EpisodeSettings
from rfp_sim.env.setup import load_trajectory
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import cached_robot
from rfp_sim.process.files import write_json_atomic
from rfp_sim.process.interrupts import interrupt_handled
from rfp_sim.study.backends import Backend, DaskBackend, LocalBackend
from rfp_sim.study.plots import failure_rate_plot, sweep_polar_plot
from rfp_sim.study.rows import to_table
from rfp_sim.study.spec import StudySpec, TrajectorySource, check_axes, check_counts
from rfp_sim.study.store import StudyStore
from rfp_sim.study.summary import per_trajectory
from rfp_sim.study.sweep_onsets import sweep_onsets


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
              seed: int = 0, measure_onset: bool = False, **settings: Any) -> StudySpec:
    """The :class:`StudySpec` of :func:`run_study`'s arguments (plans loaded or made);
    ``measure_onset`` adds the bisected onset of each row's push (:mod:`rfp_sim.study.onsets`)."""
    base = EpisodeSettings().replace(**settings)
    sweep = {k: [float(v) for v in vals] for k, vals in (sweep or {}).items()}
    if not (trajectories or objectives):
        raise RfpSimError("a study needs --traj files or --objective names")
    spec_params = dict(params or {})
    check_counts(episodes, seed)  # before any plan is loaded or made
    check_axes(disturbance, spec_params, sweep)
    return StudySpec(_sources(trajectories, objectives, base), base, disturbance, spec_params,
                     sweep, episodes, seed, bool(measure_onset))


def run_study(*, out: str | os.PathLike[str], workers: int = 1, dask_local: int | None = None,
              dask_scheduler: str | None = None, quiet: bool = True,
              **spec_args: Any) -> pa.Table:
    """Run (or resume) the study of ``spec_args`` (:func:`make_spec`) into ``out``."""
    spec = make_spec(**spec_args)
    backend = backend_for(workers, dask_local, dask_scheduler)
    return execute(spec, out, backend, quiet=quiet)


def backend_for(workers: int, dask_local: int | None, dask_scheduler: str | None) -> Backend:
    if dask_local is not None and dask_scheduler is not None:
        raise RfpSimError("give --dask-local or --dask-scheduler, not both")
    if dask_local is not None or dask_scheduler is not None:
        return DaskBackend(local_workers=dask_local, scheduler=dask_scheduler)
    return LocalBackend(workers)


def execute(spec: StudySpec, out: str | os.PathLike[str], backend: Backend, *,
            quiet: bool = True) -> pa.Table:
    """Run the missing episodes of ``spec`` on ``backend``; write and return the table."""
    tasks = spec.tasks()
    order = [t.key for t in tasks]
    store = StudyStore(out, spec.fingerprint(), spec.describe())
    rows = [r for r in store.finished() if r["key"] in set(order)]
    done = {r["key"] for r in rows}
    pending = [t for t in tasks if t.key not in done]
    from tqdm import tqdm

    bar = tqdm(total=len(tasks), initial=len(done), disable=quiet, file=sys.stderr,
               unit="episode", desc="study", dynamic_ncols=True)
    interrupted = False
    try:
        for row in backend.results(pending) if pending else ():
            rows.append(row)  # first: a Ctrl-C between the two leaves the row in the table
            store.append(row)  # (and, if not yet on disk, it is recomputed on resume)
            bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
        interrupt_handled()  # the finished episodes are written below, then reported
    finally:
        bar.close()
        store.close()
        table = write_outputs(spec, store, to_table(rows, order))
    if interrupted:
        raise StudyInterrupted(table.num_rows, len(tasks))
    return table


def write_outputs(spec: StudySpec, store: StudyStore, table: pa.Table) -> pa.Table:
    """Parquet, CSV, summary JSON and plots of the rows in ``table``."""
    store.write_tables(table)
    summary = per_trajectory(table) if table.num_rows else {}
    total = len(spec.tasks())
    record: dict[str, Any] = {"episodes_total": total, "episodes_finished": table.num_rows,
                              "complete": table.num_rows == total, "study": spec.describe(),
                              "per_trajectory": summary}
    if summary:
        failure_rate_plot(summary, store.folder / "failure_rate.png")
    onsets = sweep_onsets(spec, table)
    if onsets:
        record["sweep_onsets"] = {k: o.as_json() for k, o in onsets.items()}
        sweep_polar_plot(onsets, store.folder / "sweep_polar.png")
    write_json_atomic(store.folder / "summary.json", record)
    return table
