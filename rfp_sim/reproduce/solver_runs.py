"""The solves of the report's §7.1: one plan per objective, solver, payload and derivative mode.

Every run plans the paper's problem on the report's robot (T = 1 s, the planners' default
trapezoidal transcription, the paper's torque and joint bounds without headroom, no
smoothing) through the plan cache with the solver's iteration history (``meta.history``), so
a re-run reuses the plans and their Fig. 6 curves.
A solve that does not converge is a :class:`Run` with ``success`` false and the solver's
status, its counters and history taken from :class:`~rfp_sim.errors.PlanningFailed`; the
cache remembers it too (``remember_failure``), so a re-run reports it without solving again.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

from planners.cache import cached_plan
from rfp_sim.errors import PlanningFailed
from rfp_sim.model.robot import Robot
from rfp_sim.plan.meta import HistoryMeta, PlanMeta
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.reproduce.paper_tables import PAPER_OBJECTIVES

#: Derivative modes: CasADi's exact derivatives, or the paper's finite differences + L-BFGS.
DERIVATIVES = ("exact", "paper")


@dataclass(frozen=True)
class SolverSettings:
    """Which solves the section runs (``--quick`` runs fewer)."""

    intervals: int
    payloads_kg: tuple[float, ...]
    objectives: tuple[str, ...]
    solvers: tuple[str, ...]
    max_iter: int  # per attempt, exact derivatives
    paper_objectives: tuple[str, ...]  # run again with the paper's derivatives (g_D–g_F)
    paper_solvers: tuple[str, ...]
    paper_max_iter: int

    def describe(self) -> str:
        paper = (f"the paper's finite-difference gradients + L-BFGS for "
                 f"{', '.join(self.paper_objectives)} with {', '.join(self.paper_solvers)} "
                 f"(at most {self.paper_max_iter} iterations)" if self.paper_objectives else
                 "no paper-faithful runs")
        return (f"N = {self.intervals} intervals; payloads "
                f"{', '.join(f'{kg:g} kg' for kg in self.payloads_kg)}; objectives "
                f"{', '.join(self.objectives)} with {', '.join(self.solvers)} and exact "
                f"derivatives (at most {self.max_iter} iterations per attempt); {paper}")


FULL = SolverSettings(intervals=10, payloads_kg=(0.0, 2.0), objectives=PAPER_OBJECTIVES,
                      solvers=("ipopt", "sqp"), max_iter=300, paper_objectives=("gD", "gE", "gF"),
                      paper_solvers=("ipopt",), paper_max_iter=60)
QUICK = SolverSettings(intervals=4, payloads_kg=(0.0,), objectives=("gA", "gE"),
                       solvers=("ipopt", "sqp"), max_iter=300, paper_objectives=("gE",),
                       paper_solvers=("ipopt",), paper_max_iter=20)


class Run(NamedTuple):
    """One solve's outcome (counters are None where the solver did not report them)."""

    payload_kg: float
    solver: str
    derivatives: str  # "exact" or "paper"
    objective: str
    status: str
    success: bool
    iterations: int | None
    attempts: int | None
    solve_s: float | None
    build_s: float | None
    function_evals: int | None  # objective evaluations (sqpmethod: f and g together)
    gradient_evals: int | None  # objective gradients (sqpmethod: with the constraint Jacobian)
    jacobian_evals: int | None  # constraint Jacobians
    pipeline_calls: int | None  # paper mode: polytope pipelines, finite differences included
    objective_value: float | None  # the paper's units at the returned iterate
    history: HistoryMeta | None


def _run(key: tuple[float, str, str, str], meta: PlanMeta, success: bool) -> Run:
    evals = meta.n_evals or {}
    return Run(*key, status=meta.status or "unknown", success=success,
               iterations=meta.iterations, attempts=meta.attempts, solve_s=meta.solve_time_s,
               build_s=meta.build_time_s, function_evals=evals.get("f"),
               gradient_evals=evals.get("grad_f"), jacobian_evals=evals.get("jac_g"),
               pipeline_calls=evals.get("pipeline_calls"), objective_value=meta.objective_value,
               history=meta.history)


def section_plan(robot: Robot, objective: str, solver: str, derivatives: str,
                 settings: SolverSettings, *, use_cache: bool = True) -> Trajectory:
    """The plan of one run, with its history (the cache's key; raises PlanningFailed)."""
    paper = derivatives == "paper"
    return cached_plan(robot, objective, use_cache=use_cache, history=True,
                       remember_failure=True, intervals=settings.intervals, solver=solver,
                       max_iter=settings.paper_max_iter if paper else settings.max_iter,
                       baseline="paper" if paper else None, torque_headroom=0.0,
                       range_headroom_rad=0.0)


def solve_one(robot: Robot, objective: str, solver: str, derivatives: str,
              settings: SolverSettings, *, use_cache: bool = True) -> Run:
    """Plan once (through the cache); a failed solve is a Run with ``success`` false."""
    key = (robot.payload.mass_kg if robot.payload else 0.0, solver, derivatives, objective)
    try:
        traj = section_plan(robot, objective, solver, derivatives, settings,
                            use_cache=use_cache)
    except PlanningFailed as e:
        last = e.stats.get("trajectory")
        if isinstance(last, Trajectory):
            return _run(key, last.meta, False)
        return Run(*key, status=str(e), success=False, iterations=None, attempts=None,
                   solve_s=None, build_s=None, function_evals=None, gradient_evals=None,
                   jacobian_evals=None, pipeline_calls=None, objective_value=None,
                   history=None)
    return _run(key, traj.meta, True)


def all_runs(robot_name: str, settings: SolverSettings, *, use_cache: bool = True,
             progress: Callable[[str], None] = lambda message: None) -> list[Run]:
    """Every combination of ``settings``, payload by payload, exact derivatives first."""
    runs = []
    for kg in settings.payloads_kg:
        robot = Robot.load(robot_name, payload=kg)
        combos = [(s, "exact", o) for s in settings.solvers for o in settings.objectives]
        combos += [(s, "paper", o) for s in settings.paper_solvers
                   for o in settings.paper_objectives]
        for solver, derivatives, objective in combos:
            progress(f"§7.1: {objective} with {solver} ({derivatives} derivatives), "
                     f"{kg:g} kg")
            runs.append(solve_one(robot, objective, solver, derivatives, settings,
                                  use_cache=use_cache))
    return runs
