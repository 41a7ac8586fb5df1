"""Solving a transcribed problem: IPOPT or ``sqpmethod`` + daqp, g_F's restarts, and the
smoothing tie-break.

:func:`solve` is the one entry point: a problem with ``smoothing > 0`` is solved by
:func:`~rfp_sim.planners.solve.tie_break.smoothed_solve` (the objective first, then the smoothest plan
that keeps its gain), any other by :func:`~rfp_sim.planners.solve.single.solve_single`.
"""

from __future__ import annotations

from rfp_sim.planners.problem import PlanningProblem
from rfp_sim.planners.solve.single import solve_single
from rfp_sim.planners.solve.tie_break import smoothed_solve
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory


def solve(problem: PlanningProblem, robot: Robot, *, warm_start: Trajectory | None = None,
          progress: bool = False, history: bool = False) -> Trajectory:
    """The plan of ``problem`` on ``robot``; raises :class:`~rfp_sim.errors.PlanningFailed` if
    it does not converge. ``progress`` prints a line per iteration; ``history`` records the
    objective and infeasibility of every iterate into ``meta.history``; neither changes the
    solve."""
    if problem.smoothing > 0.0:
        return smoothed_solve(problem, robot, warm_start=warm_start, progress=progress,
                              history=history)
    return solve_single(problem, robot, warm_start=warm_start, progress=progress,
                        history=history)
