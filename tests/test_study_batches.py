"""Study episodes in batches: how a task list is cut, and each task's row from a batch against
the row :func:`~rfp_sim.study.episode.run_episode` gives it alone, with one episode of a batch
thrown off its path and one whose disturbance cannot be drawn.

The reference is ``run_episode``: the same task on its slot's one-arm loop. A batch's arms
are stepped elementwise on (K, ·) arrays, which rounds each entry as the one-arm loop does,
but the batched margins' library calls on stacked arrays may order a sum differently with the
shape (:mod:`rfp_sim.sim.batch`), so float columns compare to 1e-12 of their scale over the
rows; names, counts, flags and failure kinds exactly.
"""

from __future__ import annotations

import itertools
import math

import pytest
from helpers.trajectories import min_jerk

import rfp_sim.study.episode_batch as batch_module
from rfp_sim.cli import study as study_cli
from rfp_sim.disturbance.profiles import Step
from rfp_sim.disturbance.specs import DisturbanceSpec
from rfp_sim.env.settings import EpisodeSettings
from rfp_sim.errors import RfpSimError
from rfp_sim.study.episode import ERROR, run_episode
from rfp_sim.study.episode_batch import EpisodeBatch, batches, run_batch
from rfp_sim.study.spec import StudySpec, TrajectorySource

RTOL = 1e-12  # see the module docstring
PARAMS = {"peak_max": 400.0, "noise_std": 0.0}


@pytest.fixture(scope="module")
def plan(lwr):
    return min_jerk(lwr)


def _spec(plan, episodes: int, sweep: dict | None = None, seed: int = 11) -> StudySpec:
    sources = [TrajectorySource("minjerk", plan, "test"),
               TrajectorySource("minjerk_b", plan, "test")]
    return StudySpec(sources, EpisodeSettings(), "random", PARAMS, sweep or {}, episodes, seed)


def test_batches_are_runs_of_consecutive_tasks_of_one_slot(plan):
    tasks = _spec(plan, 5, {"pushes": [1.0, 2.0]}).tasks()  # 2 plans x 2 settings x 5
    expected = []  # by slot, then in chunks of 2
    for _, run in itertools.groupby(tasks, key=lambda t: (t.trajectory, t.setting)):
        run = list(run)
        expected += [[t.key for t in run[i:i + 2]] for i in range(0, len(run), 2)]
    assert [b.keys for b in batches(tasks, 2)] == expected
    assert len(expected) == 4 * 3  # 5 per slot: 2 + 2 + 1
    assert [b.keys for b in batches(tasks, 16)] == [[t.key for t in tasks[i:i + 5]]
                                                    for i in range(0, 20, 5)]
    with pytest.raises(RfpSimError, match="share one study, plan and setting"):
        EpisodeBatch((tasks[0], tasks[5]))
    with pytest.raises(RfpSimError, match="batch size must be an integer >= 1"):
        batches(tasks, 0)


def test_the_batch_default_agrees_with_the_parser():
    assert study_cli.BATCH_SIZE == batch_module.BATCH_SIZE


def _same_rows(batched: list[dict], alone: list[dict]) -> None:
    assert [r.keys() for r in batched] == [r.keys() for r in alone]
    for column in alone[0]:
        x, y = [r[column] for r in batched], [r[column] for r in alone]
        if not isinstance(y[0], float):
            assert x == y, column
            continue
        finite = [v for v in y if math.isfinite(v)]
        scale = max(map(abs, finite), default=0.0)
        assert [math.isnan(v) for v in x] == [math.isnan(v) for v in y], column
        assert [v for v in x if not math.isnan(v)] == pytest.approx(
            [v for v in y if not math.isnan(v)], rel=RTOL, abs=RTOL * scale), column


def test_a_batch_gives_each_task_the_row_of_its_episode(plan, monkeypatch):
    """Batch 1 (6 episodes): episode 2's push replaced by a 1e5 N step, which throws the arm
    off its path; batch 2 (4 episodes): episode 1's disturbance cannot be drawn, which gives
    its error record and the others their rows."""
    tasks = _spec(plan, 10).tasks()[:10]  # the first plan's slot
    first, second = batches(tasks, 6)
    thrown, broken = first.tasks[2].seed, second.tasks[1].seed
    real = DisturbanceSpec.draw

    def draw(self, rng, duration_s):
        seed = rng.bit_generator.seed_seq.entropy  # the episode's (default_rng(seed))
        if seed == broken:
            raise RfpSimError("this push cannot be drawn")
        if seed == thrown:
            return Step([0.0, 0.0, 1.0], 1e5, onset_s=0.3)
        return real(self, rng, duration_s)

    monkeypatch.setattr(DisturbanceSpec, "draw", draw)
    alone = [run_episode(t) for t in tasks]
    assert ERROR in alone[7] and sum(ERROR in r for r in alone) == 1
    planned = round(plan.duration / EpisodeSettings().dt_s)
    # thrown off: its run ended before the plan's end without a numerical divergence
    assert alone[2]["steps_completed"] < planned and not alone[2]["diverged"]
    assert alone[2]["failed"]
    assert {r["failed"] for r in alone[:6]} == {True, False}

    calls: list[str] = []

    def counted(task):
        calls.append(task.key)
        return run_episode(task)

    monkeypatch.setattr(batch_module, "run_episode", counted)
    rows = run_batch(first) + run_batch(first)  # the second on the kept loop
    assert calls == []  # every row from the batched loop
    _same_rows(rows, alone[:6] + alone[:6])
    rows = run_batch(second)
    assert calls == second.keys  # the batch failed: each task alone
    assert rows[1] == alone[7]  # the error record
    _same_rows(rows[:1] + rows[2:], alone[6:7] + alone[8:])
    calls.clear()
    monkeypatch.setattr(DisturbanceSpec, "draw", real)  # now every push can be drawn
    _same_rows(run_batch(second), [run_episode(t) for t in second.tasks])  # on a new loop
    assert calls == []
