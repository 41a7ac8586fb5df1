"""Episodes of a study run in batches: K episodes of one slot stepped together on one
:class:`~rfp_sim.sim.batch.BatchLoop`.

:func:`batches` cuts a study's task list into :class:`EpisodeBatch` es — runs of consecutive
tasks of one slot (study, plan and setting: :func:`~rfp_sim.study.episode.slot_of`), at most
``size`` each — so the batches depend only on the task list and ``size``, never on the backend
or the number of workers. :func:`run_batch` runs one: the K tasks' arms share the slot's plant,
plan, configuration and disturbance draw (each arm draws its push from its episode's seed at
reset) and each has its own controller object (a controller keeps state). The batch's loop is
built once per process, slot and K, and reused across batches. Each arm's run equals the same
episode run alone (:mod:`rfp_sim.sim.batch`: to about 1e-12 of scale, elementwise arithmetic
on (K, ·) arrays), and its row is built by the same code as
:func:`~rfp_sim.study.episode.run_episode`'s, so a batch gives each task the row
``run_episode`` gives it. Each arm's log is taken on its own
(:meth:`~rfp_sim.sim.batch.BatchLoop.log`: the margins of one run's rows per call, as
``run_episode`` computes them): the margins are vectorised over the rows already, so one call
over all K runs' rows costs no less per row and holds K times the temporaries.

Errors are ``run_episode``'s: if any part of the batched run raises one of
:data:`~rfp_sim.study.episode.EPISODE_ERRORS` (one arm's disturbance that cannot be drawn, a
plan that does not fit), the batch's tasks run again one by one with ``run_episode``, so the
task at fault gets its error record and the others their rows. The batch's loop is then built
anew for the next batch (the failed run may have left it half reset).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from rfp_sim.env.setup import EpisodeParts, episode_controller
from rfp_sim.errors import RfpSimError
from rfp_sim.sim.batch import Arm, BatchLoop
from rfp_sim.sim.failure import FailureMonitor
from rfp_sim.study import episode
from rfp_sim.study.episode import (
    EPISODE_ERRORS,
    EpisodeTask,
    Slot,
    episode_row,
    run_episode,
    slot_of,
)

#: Episodes per batch by default: K arms stepped together cost less per arm-step than one
#: (the per-step glue is shared) up to about this K; beyond it the rows of a batch wait longer
#: to be written and a stopped study loses more unfinished work.
BATCH_SIZE = 16
#: Batch loops kept per process (slot and K; the oldest is dropped): a study runs its slots
#: in order, so a worker needs its current slot's one or two sizes.
LOOPS_KEPT = 4


@dataclass(frozen=True, eq=False)
class EpisodeBatch:
    """Tasks of one slot, run together by :func:`run_batch` (in this order)."""

    tasks: tuple[EpisodeTask, ...]

    def __post_init__(self) -> None:
        if not self.tasks:
            raise RfpSimError("a batch of episodes needs at least one task")
        slots = {slot_of(t) for t in self.tasks}
        if len(slots) != 1:
            raise RfpSimError(f"a batch's tasks must share one study, plan and setting; "
                              f"{self.tasks[0].key} and {self.tasks[-1].key} do not")

    @property
    def keys(self) -> list[str]:
        return [t.key for t in self.tasks]


def check_batch_size(size: object) -> None:
    """A batch size is an integer >= 1."""
    if isinstance(size, bool) or not (isinstance(size, int) and size >= 1):
        raise RfpSimError(f"the batch size must be an integer >= 1, got {size!r}")


def batches(tasks: Sequence[EpisodeTask], size: int = BATCH_SIZE) -> list[EpisodeBatch]:
    """``tasks`` cut into runs of consecutive tasks of one slot, at most ``size`` each (in
    the tasks' order)."""
    check_batch_size(size)
    out: list[EpisodeBatch] = []
    run: list[EpisodeTask] = []
    for task in tasks:
        if run and (len(run) == size or slot_of(task) != slot_of(run[0])):
            out.append(EpisodeBatch(tuple(run)))
            run = []
        run.append(task)
    if run:
        out.append(EpisodeBatch(tuple(run)))
    return out


def describe(keys: Sequence[str]) -> str:
    """``episode KEY``, or ``episodes FIRST to LAST (K)`` for a batch of several."""
    if len(keys) == 1:
        return f"episode {keys[0]}"
    return f"episodes {keys[0]} to {keys[-1]} ({len(keys)})"


_loops: dict[tuple[Slot, int], BatchLoop] = {}  # per process: built batch loops


def _loop_for(batch: EpisodeBatch, parts: EpisodeParts) -> BatchLoop:
    """The batch loop of ``batch``'s slot with one arm per task, built once per process."""
    task = batch.tasks[0]
    key = (slot_of(task), len(batch.tasks))
    loop = _loops.get(key)
    if loop is None:
        if len(_loops) >= LOOPS_KEPT:
            del _loops[next(iter(_loops))]
        one = parts.loop
        arms = [Arm(parts.robot, parts.trajectory, episode_controller(task.settings, parts.robot),
                    one.disturbance) for _ in batch.tasks]
        loop = _loops[key] = BatchLoop(arms, one.config)
    return loop


def run_batch(batch: EpisodeBatch) -> list[dict[str, Any]]:
    """The row or error record of each of ``batch``'s tasks, in its order (module
    docstring)."""
    tasks = batch.tasks
    if len(tasks) == 1:
        return [run_episode(tasks[0])]
    try:
        # each task's parts, looked up as run_episode does (one object: they share a slot),
        # so a task whose parts cannot be built sends the batch to the one-by-one fallback
        parts, *_ = [episode._parts_for(t) for t in tasks]
        loop = _loop_for(batch, parts)
        loop.reset([t.seed for t in tasks])
        loop.step(int(loop.steps_planned.max()))
        logs = [loop.log(i) for i in range(len(tasks))]  # margins per arm (module docstring)
        failures = [FailureMonitor(parts.criteria, log.dt_s).check(log) for log in logs]
    except EPISODE_ERRORS:
        _loops.pop((slot_of(tasks[0]), len(tasks)), None)
        return [run_episode(t) for t in tasks]
    return [episode_row(t, parts, log, failure)
            for t, log, failure in zip(tasks, logs, failures, strict=True)]
