"""The planned EE path a run logs: FK of the reference rows, computed once per plan.

The path is checked against MuJoCo's own forward kinematics of the same rows (Pinocchio makes
it; the two agree to ~1e-15 m, so 1e-10 m is rounding, not a model difference); the cache is
checked by identity: a second run of the plan gets the same array, another plant its own, and
a plan that is gone leaves no entry behind.
"""

from __future__ import annotations

import gc

import mujoco
import numpy as np
from helpers.trajectories import min_jerk

from rfp_sim.controllers import default_controller
from rfp_sim.model.robot import Robot
from rfp_sim.sim import buffers, simulate


def test_planned_path_is_fk_of_the_reference_and_made_once_per_plan(lwr):
    traj = min_jerk(lwr)
    first = simulate(lwr, traj, default_controller(lwr))
    model, data = lwr.mj_model, mujoco.MjData(lwr.mj_model)
    for k in range(0, first.steps_completed, 97):
        data.qpos[:] = first.q_ref[k]
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(first.ee_planned[k], data.site_xpos[lwr.mj_site_id],
                                   atol=1e-10)
    rows = first.steps_completed + 1
    key = (id(lwr), 1e-3, rows)
    path = buffers._PLANNED_EE[id(traj)][key][1]
    simulate(lwr, traj, default_controller(lwr))
    assert buffers._PLANNED_EE[id(traj)][key][1] is path  # the second run reused it
    assert not path.flags.writeable
    other = Robot.load(lwr.name)  # another plant object (of the same model)
    simulate(other, traj, default_controller(other))
    assert (id(other), 1e-3, rows) in buffers._PLANNED_EE[id(traj)]  # its own entry
    plan_id = id(traj)
    del traj
    gc.collect()
    assert plan_id not in buffers._PLANNED_EE
