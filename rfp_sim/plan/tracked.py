"""How the plans that the scenarios, the demo, the environment and the studies track are made.

Plans made on the fly are tracked, so they use the transcription whose motion the simulator
reproduces with the planned torques (trapezoidal, see :mod:`rfp_sim.planners.transcription`), as the
smoothest motion that keeps 95 % of the objective's gain over g_A
(``PlanningProblem.smoothing``). :func:`rfp_sim.planners.tracking.tracking_plan` plans them.
"""

from __future__ import annotations

#: Objective planned when a command gets neither a plan file nor an objective.
DEFAULT_OBJECTIVE = "gE"
#: Transcription of a tracked plan (``PlanningProblem.integrator``).
PLAN_INTEGRATOR = "trapezoidal"
#: Smoothing tie-break of a tracked plan (``PlanningProblem.smoothing``).
PLAN_SMOOTHING = 0.05
