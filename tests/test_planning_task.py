"""The planning task on the whiteboard: endpoints on the rectangle, reachable defaults."""

from __future__ import annotations

import numpy as np
import pytest

from rfp_sim.planners.initial_guess import IkSolver
from rfp_sim.planners.problem import ProblemError, Task


def test_endpoint_outside_the_rectangle_is_refused():
    with pytest.raises(ProblemError, match="outside the whiteboard"):
        Task(start_st_m=(0.5, 0.0))


@pytest.mark.parametrize("robot_name", ["kuka_lwr4", "kuka_iiwa14"])
@pytest.mark.parametrize("payload", [0.0, 2.0])
def test_default_targets_are_reachable(robot_of, robot_name, payload):
    robot = robot_of(robot_name, payload)
    ik = IkSolver(robot)
    task = Task(robot.whiteboard)
    for p in (task.p_start_m, task.p_end_m):
        np.testing.assert_allclose(robot.ee_position(ik(p)), p, atol=1e-9)
