"""Offline trajectory optimisation of the paper's §6: direct transcription, g_A–g_F, IPOPT/SQP.

Modules: :mod:`~rfp_sim.planners.problem` (what to plan), :mod:`~rfp_sim.planners.transcription` (the NLP),
:mod:`~rfp_sim.planners.objectives.build` / :mod:`~rfp_sim.planners.objectives.ball` /
:mod:`~rfp_sim.planners.objectives.volume` (costs), :mod:`~rfp_sim.planners.solve.single` (solvers → Trajectory),
:mod:`~rfp_sim.planners.initial_guess`, :mod:`~rfp_sim.planners.objectives.paper_baseline` (paper-faithful
derivatives),
:mod:`~rfp_sim.planners.cache` (plans reused across runs). The robot a plan was made for is
:func:`rfp_sim.plan.plant.robot_for_plan`; its margins are :mod:`rfp_sim.plan.margins`.

``planners.plan`` and ``planners.planning_problem`` (:mod:`rfp_sim.planners.api`) are imported on first
use, so that the problem's names (``planners.problem``) load without CasADi.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rfp_sim.planners.cone_spec import ConeSpec as ConeSpec
from rfp_sim.planners.problem import OBJECTIVES as OBJECTIVES
from rfp_sim.planners.problem import PlanningProblem as PlanningProblem
from rfp_sim.planners.problem import ProblemError as ProblemError
from rfp_sim.planners.problem import Task as Task

if TYPE_CHECKING:
    from rfp_sim.planners.api import plan as plan
    from rfp_sim.planners.api import planning_problem as planning_problem


def __getattr__(name: str) -> object:
    if name in ("plan", "planning_problem"):
        from rfp_sim.planners import api

        return getattr(api, name)
    raise AttributeError(f"module 'planners' has no attribute {name!r}")
