"""Offline trajectory optimisation of the paper's §6: direct transcription, g_A–g_F, IPOPT/SQP.

Modules: :mod:`~planners.problem` (what to plan), :mod:`~planners.transcription` (the NLP),
:mod:`~planners.objectives.build` / :mod:`~planners.objectives.ball` /
:mod:`~planners.objectives.volume` (costs), :mod:`~planners.solve.single` (solvers → Trajectory),
:mod:`~planners.initial_guess`, :mod:`~planners.objectives.paper_baseline` (paper-faithful
derivatives),
:mod:`~planners.cache` (plans reused across runs). The robot a plan was made for is
:func:`rfp_sim.plan.plant.robot_for_plan`; its margins are :mod:`rfp_sim.plan.margins`.

``planners.plan`` and ``planners.planning_problem`` (:mod:`planners.api`) are imported on first
use, so that the problem's names (``planners.problem``) load without CasADi.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from planners.cone_spec import ConeSpec as ConeSpec
from planners.problem import OBJECTIVES as OBJECTIVES
from planners.problem import PlanningProblem as PlanningProblem
from planners.problem import ProblemError as ProblemError
from planners.problem import Task as Task

if TYPE_CHECKING:
    from planners.api import plan as plan
    from planners.api import planning_problem as planning_problem


def __getattr__(name: str) -> object:
    if name in ("plan", "planning_problem"):
        from planners import api

        return getattr(api, name)
    raise AttributeError(f"module 'planners' has no attribute {name!r}")
