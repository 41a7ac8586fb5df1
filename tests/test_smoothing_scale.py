"""The smoothing tie-break is added after the objective is scaled, so it does not swamp small
objectives (g_C is ~1e-7): a smoothed plan keeps its objective's improvement over g_A."""

from __future__ import annotations

import pytest
from helpers.objective_values import objective_value

from planners import plan
from scenarios.inputs import PLAN_SMOOTHING


@pytest.fixture(scope="module")
def setting(lwr):
    return lwr, plan(lwr, "gA", intervals=6)


@pytest.mark.parametrize("objective", [
    "gC", "gD", "gE",
    pytest.param("gB", marks=pytest.mark.xfail(strict=True, reason="eq. 15 as written rides "
                                               "the torque limits; smoothing pulls it back")),
    pytest.param("gB_sym", marks=pytest.mark.xfail(strict=True, reason="improves on g_A by "
                                                   "2e-4 of its value only")),
])
def test_smoothed_plan_keeps_the_improvement_over_ga(setting, objective):
    robot, ga = setting
    sharp = plan(robot, objective, intervals=6)
    smooth = plan(robot, objective, intervals=6, smoothing=PLAN_SMOOTHING)
    values = [objective_value(objective, t, robot) for t in (ga, sharp, smooth)]
    # the reported value is the objective without the penalty (numeric evaluation agrees)
    assert smooth.meta.objective_value == pytest.approx(values[2], rel=1e-6)
    assert values[2] - values[0] >= 0.9 * (values[1] - values[0])
