"""The plans that the scenarios, the demo, the environment and the studies track."""

from __future__ import annotations

from rfp_sim.planners.cache import cached_plan
from rfp_sim.model.robot import Robot
from rfp_sim.plan.tracked import PLAN_INTEGRATOR, PLAN_SMOOTHING
from rfp_sim.plan.trajectory import Trajectory


def tracking_plan(robot: Robot, objective: str, *, use_cache: bool = True) -> Trajectory:
    """The plan the scenarios and the demo track: the default task and horizon, planned with
    :data:`~rfp_sim.plan.tracked.PLAN_INTEGRATOR` and
    :data:`~rfp_sim.plan.tracked.PLAN_SMOOTHING`, reused from the plan cache."""
    return cached_plan(robot, objective, use_cache=use_cache, integrator=PLAN_INTEGRATOR,
                       smoothing=PLAN_SMOOTHING)
