"""Planner results checked independently: MuJoCo re-integration, MuJoCo site positions, bounds,
and per-node ball radii by scipy's LP (the paper's Fig. 7 claim: g_E has the largest margin)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers.oracles import lp_radius

from rfp_sim.controllers import default_controller
from rfp_sim.planners.problem import RANGE_HEADROOM_RAD, TORQUE_HEADROOM
from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import node_torques
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.sim import simulate

OBJECTIVES = ("gA", "gB", "gB_sym", "gC", "gD", "gE")
#: Also planned with the paper's explicit Euler (the default is trapezoidal) and smoothing.
EULER = ("gA-euler", "gE-euler")


@pytest.fixture(scope="module")
def robots(lwr, lwr_payload) -> dict[float, Robot]:
    return {0.0: lwr, 2.0: lwr_payload}


@pytest.fixture(scope="module")
def planned(robots, plans) -> dict[tuple[str, float], Trajectory]:
    out = {(obj, kg): plans(robot, obj) for kg, robot in robots.items() for obj in OBJECTIVES}
    for kg, robot in robots.items():
        out[("gF", kg)] = plans(robot, "gF")
        for name in EULER:
            out[(name, kg)] = plans(robot, name.split("-")[0], integrator="euler",
                                    smoothing=0.1)
    return out


def _qpos_index(robot: Robot) -> np.ndarray:
    m = robot.mj_model
    return np.array([m.jnt_qposadr[m.joint(name).id] for name in robot.mj_joint_names])


@pytest.mark.parametrize("objective", OBJECTIVES + EULER)
def test_every_objective_converges_with_ipopt(planned, objective):
    for kg in (0.0, 2.0):
        meta = planned[(objective, kg)].meta
        assert meta.success and not meta.failed, meta.status
        assert meta.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        assert meta.max_constraint_violation < 1e-7


@pytest.mark.parametrize("objective", OBJECTIVES + EULER)
def test_mujoco_reintegration_task_and_bounds(planned, robots, objective):
    for kg, robot in robots.items():
        traj = planned[(objective, kg)]
        m, d = robot.mj_model, robot.new_data()
        idx = _qpos_index(robot)
        h = traj.t[1] - traj.t[0]
        q, v = traj.q[0].copy(), traj.v[0].copy()
        for k in range(traj.num_nodes - 1):
            d.qpos[idx], d.qvel[idx] = q, v
            d.ctrl[:] = 0.0
            d.qfrc_applied[:] = 0.0
            d.qfrc_applied[idx] = traj.tau[k]
            mujoco.mj_forward(m, d)
            v_next = v + h * d.qacc[idx]
            step = 0.5 * (v + v_next) if traj.integrator == "trapezoidal" else v
            q, v = q + h * step, v_next
            np.testing.assert_allclose(q, traj.q[k + 1], atol=1e-6)
            np.testing.assert_allclose(v, traj.v[k + 1], atol=1e-6)
        board = robot.whiteboard
        sites = []
        for qk in traj.q:
            d.qpos[idx] = qk
            mujoco.mj_kinematics(m, d)
            sites.append(d.site_xpos[robot.mj_site_id].copy())
        sites = np.array(sites)
        task = traj.meta.task
        np.testing.assert_allclose(sites[0], task.p_start_m, atol=1e-6)
        np.testing.assert_allclose(sites[-1], task.p_end_m, atol=1e-6)
        assert np.all(np.abs(board.plane_distance(sites)) < 1e-6)
        assert np.all(board.contains(sites, tol_m=1e-6))
        lim = robot.limits
        inset = RANGE_HEADROOM_RAD  # the default distance kept from the joint range's ends
        assert np.all(traj.q >= lim.q_min + inset - 1e-9)
        assert np.all(traj.q <= lim.q_max - inset + 1e-9)
        assert np.all(np.abs(traj.v) <= lim.v_max + 1e-9)
        keep = 1.0 - TORQUE_HEADROOM  # the default headroom left to the controller
        torques = np.vstack([traj.tau, robot.gravity_torques(traj.q[-1])])  # τ_k, g(q_M)
        assert np.all(torques >= keep * lim.tau_min - 1e-9)
        assert np.all(torques <= keep * lim.tau_max + 1e-9)
        np.testing.assert_allclose(traj.v[[0, -1]], 0.0, atol=1e-9)


def test_residual_ball_of_ge_beats_the_other_objectives(planned, robots):
    """Paper Fig. 7: the mean `exact` residual-ball radius of g_E is the largest."""
    for kg, robot in robots.items():
        lim = robot.limits
        means = {}
        for obj in ("gA", "gB", "gC", "gD", "gE"):
            traj = planned[(obj, kg)]
            taus = node_torques(traj, robot)
            radii = [lp_radius(robot.ee_jacobian(q), tau, lim.tau_min, lim.tau_max)
                     for q, tau in zip(traj.q, taus, strict=True)]
            means[obj] = float(np.mean(radii))
        for obj in ("gA", "gB", "gC", "gD"):
            assert means["gE"] >= means[obj], (kg, means)
        euler = {}
        for obj in EULER:  # the same claim with the paper's explicit Euler
            traj = planned[(obj, kg)]
            euler[obj] = float(np.mean([
                lp_radius(robot.ee_jacobian(q), tau, lim.tau_min, lim.tau_max)
                for q, tau in zip(traj.q, node_torques(traj, robot), strict=True)]))
        assert euler["gE-euler"] >= euler["gA-euler"], (kg, euler)


@pytest.mark.parametrize("name", ["gE", "gE-euler"])
def test_ge_objective_value_is_the_sum_of_lp_radii(planned, robots, name):
    """The epigraph variables equal the LP radii at the optimum (the reported value leaves the
    smoothing penalty out). A trapezoidal plan's acceleration jumps at each node: its g_E
    counts the smaller radius of the motion's torques just before and just after the node
    (inverse dynamics with a_{k-1} and a_k; g(q_1) and g(q_M) at rest)."""
    robot = robots[0.0]
    traj = planned[(name, 0.0)]
    lim = robot.limits
    taus = [node_torques(traj, robot)]
    if traj.integrator == "trapezoidal":
        acc = np.diff(traj.v, axis=0) / np.diff(traj.t)[:, None]
        taus.append([robot.gravity_torques(traj.q[0])] + [
            robot.inverse_dynamics(traj.q[k], traj.v[k], acc[k - 1])
            for k in range(1, traj.num_nodes)])
    radii = np.min([[lp_radius(robot.ee_jacobian(q), tau, lim.tau_min, lim.tau_max)
                     for q, tau in zip(traj.q, side, strict=True)] for side in taus], axis=0)
    assert traj.meta.objective_value == pytest.approx(float(np.sum(radii)), rel=1e-6)


def test_gb_as_written_pushes_torques_to_the_negative_limits(planned, robots):
    """Eq. (15) maximises (τ_lim − τ)²: it spends torque toward −τ_lim; gB_sym does not."""
    lim = robots[0.0].limits
    as_written = planned[("gB", 0.0)].tau / lim.tau_max
    corrected = planned[("gB_sym", 0.0)].tau / lim.tau_max
    assert as_written.mean() < corrected.mean()
    assert np.abs(as_written).mean() > 3 * np.abs(corrected).mean()


@pytest.mark.parametrize("objective", [*OBJECTIVES, "gF"])
def test_default_plans_are_tracked_without_saturation(planned, robots, objective):
    """Every objective's plan with the default (trapezoidal) transcription and torque
    headroom: computed torque follows it in MuJoCo without a push and no joint's torque
    saturates (g_B as written too, whose torques ride the headroom's bounds)."""
    for kg, robot in robots.items():
        traj = planned[(objective, kg)]
        assert traj.integrator == "trapezoidal"
        log = simulate(robot, traj, default_controller(robot))
        assert not log.diverged and log.steps_completed == 1000, kg
        assert not log.saturated.any(), (kg, log.saturated.mean())
