"""The solves of the report's §7.1: every objective, solver and payload, in both pipelines.

Each run plans with a pipeline of :mod:`~rfp_sim.reproduce.pipelines` through the plan cache
with the solver's iteration history, so a re-run reuses the plans and their Fig. 6 curves and
the other sections get the same plans:

* the **paper pipeline** — the paper's problem and derivatives; its active-set solves of
  g_D–g_F are left out in the full run (finite-difference gradients with sqpmethod: the paper's
  own took 590–19 903 s, ours would take hours), named in the table;
* **our pipeline without its tie-break** — our problem as planned for tracking, but without
  the smoothing solve that follows (a further IPOPT solve whichever solver came first, so it
  would blur the comparison of solvers).

A solve that does not converge is a :class:`Run` with ``success`` false and the solver's
status, its counters and history taken from :class:`~rfp_sim.errors.PlanningFailed`; the
cache remembers it too (``remember_failure``), so a re-run reports it without solving again.
Every problem is then timed :attr:`Settings.solve_repeats` times (:mod:`.solve_timing`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import NamedTuple

from rfp_sim.planners.api import planning_problem
from rfp_sim.errors import PlanningFailed
from rfp_sim.model.robot import Robot
from rfp_sim.plan.meta import HistoryMeta, PlanMeta
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.reproduce import solve_timing
from rfp_sim.reproduce.pipelines import FD_OBJECTIVES, Pipeline, pipeline_plan
from rfp_sim.reproduce.plans import Settings
from rfp_sim.reproduce.solve_timing import Spread


class Run(NamedTuple):
    """One solve's outcome (counters are None where the solver did not report them)."""

    pipeline: str  # "paper" or "ours"
    payload_kg: float
    solver: str
    objective: str  # the paper's name (g_B: the pipeline's own, see Pipeline.g_b)
    status: str
    success: bool
    iterations: int | None
    attempts: int | None
    solve_s: float | None  # wall, the solver alone, of the solve that made the plan
    build_s: float | None
    function_evals: int | None  # objective evaluations (sqpmethod: f and g together)
    gradient_evals: int | None  # objective gradients (sqpmethod: with the constraint Jacobian)
    jacobian_evals: int | None  # constraint Jacobians
    pipeline_calls: int | None  # paper FD mode: polytope pipelines, differences included
    objective_value: float | None  # the paper's units at the returned iterate
    history: HistoryMeta | None
    timing: Spread | None  # the repeated solves (CPU and wall, whole solve call)


class LeftOut(NamedTuple):
    pipeline: str
    solver: str
    objectives: tuple[str, ...]
    reason: str


def solver_pipelines(cfg: Settings) -> tuple[Pipeline, Pipeline]:
    """(paper, ours) as §7.1 runs them: ours without the smoothing tie-break."""
    paper, ours = cfg.pipelines()
    return paper, replace(ours, smoothing=0.0, label="our pipeline without the tie-break")


def left_out(pipeline: Pipeline) -> LeftOut | None:
    """The solves of ``pipeline`` §7.1 does not run, and why (None: all run)."""
    if pipeline.finite_differences:
        return LeftOut(pipeline.name, "sqp", FD_OBJECTIVES,
                       "active set with finite-difference gradients of g_D–g_F: the paper's "
                       "own took 590–19 903 s each (Table 1) and ours would take hours")
    return None


def _run(key: tuple[str, float, str, str], meta: PlanMeta, success: bool,
         timing: Spread | None) -> Run:
    evals = meta.n_evals or {}
    return Run(*key, status=meta.status or "unknown", success=success,
               iterations=meta.iterations, attempts=meta.attempts, solve_s=meta.solve_time_s,
               build_s=meta.build_time_s, function_evals=evals.get("f"),
               gradient_evals=evals.get("grad_f"), jacobian_evals=evals.get("jac_g"),
               pipeline_calls=evals.get("pipeline_calls"), objective_value=meta.objective_value,
               history=meta.history, timing=timing)


def solve_one(robot: Robot, objective: str, solver: str, pipeline: Pipeline, cfg: Settings, *,
              use_cache: bool = True) -> Run:
    """Plan once (through the cache); a failed solve is a Run with ``success`` false."""
    key = (pipeline.name, robot.payload.mass_kg if robot.payload else 0.0, solver, objective)
    try:
        traj = pipeline_plan(robot, objective, pipeline, cfg.intervals, solver=solver,
                             use_cache=use_cache, cone_kwargs=cfg.gf_direction.plan_kwargs())
    except PlanningFailed as e:
        last = e.stats.get("trajectory")
        if isinstance(last, Trajectory):
            return _run(key, last.meta, False, None)
        return Run(*key, status=str(e), success=False, iterations=None, attempts=None,
                   solve_s=None, build_s=None, function_evals=None, gradient_evals=None,
                   jacobian_evals=None, pipeline_calls=None, objective_value=None,
                   history=None, timing=None)
    return _run(key, traj.meta, True, None)


def combos(cfg: Settings) -> list[tuple[Pipeline, float, str, str]]:
    """(pipeline, payload, solver, objective) of every solve §7.1 runs, in run order."""
    out = []
    for pipeline in solver_pipelines(cfg):
        skip = left_out(pipeline)
        for kg in cfg.payloads_kg:
            for solver in cfg.solvers:
                for objective in cfg.objectives:
                    if skip and solver == skip.solver and objective in skip.objectives:
                        continue
                    out.append((pipeline, kg, solver, objective))
    return out


def problem_of(robot: Robot, objective: str, solver: str, pipeline: Pipeline,
               cfg: Settings) -> tuple[Robot, object]:
    """The planning problem of one run (what the timing store is keyed on)."""
    name = pipeline.objective(objective)
    kwargs = {"intervals": cfg.intervals, **pipeline.plan_kwargs(name, solver)}
    if name == "gF":
        kwargs.update(cfg.gf_direction.plan_kwargs())
    return planning_problem(robot, name, **kwargs)


def all_runs(robot_name: str, cfg: Settings, *, use_cache: bool = True,
             progress: Callable[[str], None] = lambda message: None) -> list[Run]:
    """Every solve of :func:`combos`, then their interleaved timing repeats."""
    robots = {kg: Robot.load(robot_name, payload=kg) for kg in cfg.payloads_kg}
    runs = []
    for pipeline, kg, solver, objective in combos(cfg):
        progress(f"§7.1: {objective} with {solver} ({pipeline.name}), {kg:g} kg")
        runs.append(solve_one(robots[kg], objective, solver, pipeline, cfg,
                              use_cache=use_cache))
    problems = [problem_of(robots[kg], objective, solver, pipeline, cfg)
                for pipeline, kg, solver, objective in combos(cfg)]
    samples = solve_timing.repeat(problems, cfg.solve_repeats,  # type: ignore[arg-type]
                                  budget_cpu_s=cfg.solve_budget_cpu_s, use_stored=use_cache,
                                  progress=progress)
    return [r._replace(timing=solve_timing.spread(s)) for r, s in zip(runs, samples,
                                                                      strict=True)]
