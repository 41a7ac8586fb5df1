"""Solve times with their spread: repeated, interleaved solves, CPU and wall time, the load.

A :class:`Sample` is one solve of one planning problem from its initial guess: the wall time
(``time.perf_counter``) and the CPU time of this process (``time.process_time``) over the
whole solve call — the NLP's construction included — the machine's 1-minute load average
when it started, and whether it converged. The report's §7.1 times every problem
:func:`repeat` ``repeats`` times in rounds (problem 1, 2, …, then again), so that a change of
the machine's load spreads over all problems instead of biasing one, and prints the median and
the range.

Samples are stored beside the plan cache (``$XDG_CACHE_HOME/rfp-sim/timings``), one JSON file
per problem under the plan's own cache key (:func:`rfp_sim.planners.cache.cache_key`), so a re-run of
the report reuses them and prints when and under which load they were taken; the first
sample is the solve that made the cached plan (:func:`timed_plan`). A problem whose first
sample took more than ``budget_cpu_s`` of CPU time is not repeated (the report says so): the
paper pipeline's finite-difference solves cost minutes each.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import NamedTuple

import numpy as np

from rfp_sim.planners.api import planning_problem
from rfp_sim.planners.cache import cache_dir, cache_key, cache_path, failed_path
from rfp_sim.planners.problem import PlanningProblem
from rfp_sim.planners.solve import solve
from rfp_sim.errors import PlanningFailed
from rfp_sim.model.robot import Robot
from rfp_sim.process.files import OutputError, write_json_atomic


class Sample(NamedTuple):
    """One timed solve."""

    wall_s: float
    cpu_s: float
    load_1min: float  # os.getloadavg()[0] when the solve started
    started: str  # ISO 8601, UTC
    converged: bool


class Spread(NamedTuple):
    """Median and range of a problem's samples [s]."""

    samples: int
    cpu_median_s: float
    cpu_min_s: float
    cpu_max_s: float
    wall_median_s: float
    wall_min_s: float
    wall_max_s: float
    load_min: float
    load_max: float


def spread(samples: Sequence[Sample]) -> Spread | None:
    """The spread of ``samples`` (None for none)."""
    if not samples:
        return None
    cpu = np.array([s.cpu_s for s in samples])
    wall = np.array([s.wall_s for s in samples])
    load = np.array([s.load_1min for s in samples])
    return Spread(len(samples), float(np.median(cpu)), float(cpu.min()), float(cpu.max()),
                  float(np.median(wall)), float(wall.min()), float(wall.max()),
                  float(load.min()), float(load.max()))


def timing_path(robot: Robot, problem: PlanningProblem) -> Path:
    """Where the samples of ``problem`` on ``robot`` are stored."""
    return (cache_dir().parent / "timings"
            / f"{robot.name}-{problem.objective}-{cache_key(robot, problem)[:16]}.json")


def load(robot: Robot, problem: PlanningProblem) -> list[Sample]:
    """The stored samples ([] when none or unreadable)."""
    try:
        rows = json.loads(timing_path(robot, problem).read_text())["samples"]
        return [Sample(float(r["wall_s"]), float(r["cpu_s"]), float(r["load_1min"]),
                       str(r["started"]), bool(r["converged"])) for r in rows]
    except (OSError, ValueError, KeyError, TypeError):
        return []


def _store(robot: Robot, problem: PlanningProblem, samples: list[Sample]) -> None:
    # best effort, like the plan cache: the report still has this run's samples
    with contextlib.suppress(OSError, OutputError):
        write_json_atomic(timing_path(robot, problem),
                          {"problem": problem.to_meta(),
                           "samples": [s._asdict() for s in samples]})


def _clock() -> tuple[float, float, float, str]:
    return (time.perf_counter(), time.process_time(), os.getloadavg()[0],
            datetime.now(UTC).isoformat(timespec="seconds"))


def _sample(start: tuple[float, float, float, str], converged: bool) -> Sample:
    wall, cpu, load_1min, started = start
    return Sample(time.perf_counter() - wall, time.process_time() - cpu, load_1min, started,
                  converged)


def timed_plan(robot: Robot, objective: str, plan: Callable[[], object],
               **plan_kwargs: object) -> object:
    """``plan()`` (a cached plan of ``objective`` with ``plan_kwargs``); when it is not in the
    plan cache yet, the solve that makes it is stored as the problem's first sample."""
    _, problem = planning_problem(robot, objective, **plan_kwargs)  # type: ignore[arg-type]
    entry = cache_path(robot, problem)
    cached = entry.is_file() or failed_path(entry).is_file()
    start = _clock()
    try:
        result = plan()
    except PlanningFailed:
        if not cached and not load(robot, problem):
            _store(robot, problem, [_sample(start, False)])
        raise
    if not cached and not load(robot, problem):
        _store(robot, problem, [_sample(start, True)])
    return result


def timed_solve(robot: Robot, problem: PlanningProblem) -> Sample:
    """One fresh solve of ``problem`` (no cache), timed."""
    start = _clock()
    try:
        solve(problem, robot)
    except PlanningFailed:
        return _sample(start, False)
    return _sample(start, True)


def repeat(problems: Sequence[tuple[Robot, PlanningProblem]], repeats: int, *,
           budget_cpu_s: float, use_stored: bool = True,
           progress: Callable[[str], None] = lambda message: None) -> list[list[Sample]]:
    """``repeats`` samples of every problem, in interleaved rounds (module docstring); a
    problem whose first sample exceeds ``budget_cpu_s`` keeps that one."""
    samples = [load(robot, problem) if use_stored else [] for robot, problem in problems]
    for round_ in range(repeats):
        for i, (robot, problem) in enumerate(problems):
            mine = samples[i]
            if len(mine) > round_ or (mine and mine[0].cpu_s > budget_cpu_s):
                continue
            progress(f"timing {problem.objective} ({problem.solver}, {problem.payload_kg:g} kg)"
                     f" {round_ + 1}/{repeats}")
            mine.append(timed_solve(robot, problem))
            _store(robot, problem, mine)
    return samples
