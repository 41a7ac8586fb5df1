"""The closed loop in MuJoCo: tracking of planned trajectories, forces at the EE point,
saturation, determinism, control period, margins and divergence."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers.oracles import lp_radius
from helpers.trajectories import min_jerk

from rfp_sim.controllers import ComputedTorque, TorqueSaturation, design_gains
from rfp_sim.disturbance.profiles import Impulse, Noise, RandomPushes, Step
from rfp_sim.errors import SimulationError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.tracked import PLAN_INTEGRATOR, PLAN_SMOOTHING
from rfp_sim.sim import SimConfig, StepHooks, simulate, summarize


@pytest.fixture(scope="module")
def robot(lwr) -> Robot:
    return lwr


@pytest.fixture(scope="module")
def planned(robot, plans):
    """g_A and g_E on the default task (N = 10, T = 1 s), with the paper's Euler and with
    the trapezoidal transcription the scenarios use (``rfp_sim.experiment.inputs``); the session's
    plans, shared with ``test_planner.py``."""
    out = {obj: plans(robot, obj, integrator="euler") for obj in ("gA", "gE")}
    for obj in ("gA", "gE"):
        out[f"{obj}-trapezoidal"] = plans(robot, obj, integrator=PLAN_INTEGRATOR,
                                          smoothing=PLAN_SMOOTHING)
    return out


def _controller(robot: Robot, **kw) -> ComputedTorque:
    return ComputedTorque(robot, design_gains(50.0, 1.0, robot.nq, integral=True), **kw)


@pytest.mark.parametrize("objective", ["gA", "gE", "gA-trapezoidal", "gE-trapezoidal"])
def test_undisturbed_tracking_of_planned_trajectory(robot, planned, objective):
    traj = planned[objective]
    log = simulate(robot, traj, _controller(robot))
    assert not log.diverged and log.steps_completed == 1000
    assert log.err_joint_rad.max() <= 1e-3
    assert not log.saturated.any()
    board = robot.whiteboard
    at_nodes = np.abs(board.plane_distance(log.ee_actual[::100]))  # t = 0, 0.1, ..., 0.9 s
    assert at_nodes.max() <= 1e-3
    # between the nodes the plan itself may leave the plane (R binds only at the nodes); the
    # simulated EE follows the planned path there too
    off_plane = board.plane_distance(log.ee_actual) - board.plane_distance(log.ee_planned)
    assert np.abs(off_plane).max() <= 1e-3


@pytest.mark.parametrize("objective", ["gA-trapezoidal", "gE-trapezoidal"])
def test_trapezoidal_plans_keep_their_margins_in_the_loop(robot, planned, objective):
    """For a trapezoidal plan the simulated state right after each node t_k needs the planned
    τ_k, so its residual-ball radius equals the planned one (an LP on the plan's q_k, τ_k).
    (At t_k itself a_ref jumps; one step later the state has moved by O(1 ms).)"""
    traj = planned[objective]
    log = simulate(robot, traj, _controller(robot))
    lim = robot.limits
    for k in range(traj.num_nodes - 1):
        step = round(float(traj.t[k]) / log.dt_s) + 1
        radius = lp_radius(robot.ee_jacobian(traj.q[k]), traj.tau[k], lim.tau_min, lim.tau_max)
        assert log.margin_exact_n[step] == pytest.approx(radius, abs=0.5)


def test_force_lands_at_the_ee_point(robot):
    """qfrc_applied equals J_site(q)ᵀ f from mj_jacSite at every pushed step."""
    traj = min_jerk(robot)
    checked = []

    def check(k: int, data: mujoco.MjData) -> None:
        jac = np.zeros((3, robot.mj_model.nv))
        mujoco.mj_jacSite(robot.mj_model, data, jac, None, robot.mj_site_id)
        f = force[k]
        np.testing.assert_allclose(data.qfrc_applied, jac.T @ f, atol=1e-9)
        assert np.all(data.xfrc_applied == 0.0)
        checked.append(k)

    push = Impulse([0.3, -0.5, 0.8], 80.0)
    force = push.force_world(np.arange(1000) * 1e-3)
    simulate(robot, traj, _controller(robot), push, hooks=StepHooks(before_step=[check]))
    assert len(checked) == 1000


def test_saturation_clips_what_mujoco_applies(robot):
    """A tight limit: τ_applied = clip(τ_cmd) and equals MuJoCo's actuator_force."""
    traj = min_jerk(robot)
    lim = robot.limits
    tight = TorqueSaturation(0.1 * lim.tau_min, 0.1 * lim.tau_max)
    forces = []
    hooks = StepHooks(after_step=[lambda k, d: forces.append(d.actuator_force.copy())])
    log = simulate(robot, traj, _controller(robot, saturation=tight), None,
                   SimConfig(duration_s=0.3), hooks=hooks)
    assert log.saturated.any()
    np.testing.assert_array_equal(log.tau_applied, np.clip(log.tau_cmd, tight.tau_min,
                                                           tight.tau_max))
    np.testing.assert_array_equal(log.saturated, (log.tau_cmd < tight.tau_min)
                                  | (log.tau_cmd > tight.tau_max))
    np.testing.assert_allclose(np.array(forces), log.tau_applied, atol=1e-12)
    assert np.all(np.abs(np.array(forces)) <= 0.1 * lim.tau_max + 1e-12)


def test_same_seed_same_arrays(robot):
    traj = min_jerk(robot)

    def run(seed: int):
        rng = np.random.default_rng(seed)
        dist = RandomPushes.draw(rng, 3, window_s=(0.0, 1.0)) + \
            Noise.draw(rng, std_n=5.0, cutoff_hz=10.0, duration_s=1.0)
        return simulate(robot, traj, _controller(robot), dist)

    a, b, c = run(11), run(11), run(12)
    assert a.equal(b)
    assert not np.array_equal(a.f_ext, c.f_ext)


def test_control_period_holds_torque(robot):
    traj = min_jerk(robot)
    log = simulate(robot, traj, _controller(robot), None,
                   SimConfig(control_period_s=0.004, duration_s=0.2))
    blocks = log.tau_cmd.reshape(-1, 4, robot.nq)
    assert np.all(blocks == blocks[:, :1])
    assert log.err_joint_rad.max() < 1e-2
    with pytest.raises(SimulationError, match="whole multiple"):
        SimConfig(control_period_s=0.0025)


def test_margins_are_the_exact_formula_of_the_current_state(robot):
    """Spot checks with Pinocchio: τ_req = ID(q, v, a_ref), r = min_i slack_i / ‖J_i‖."""
    traj = min_jerk(robot)
    log = simulate(robot, traj, _controller(robot), Impulse(45.0, 200.0))
    lim = robot.limits
    for k in (0, 250, 500, 999):
        tau = robot.inverse_dynamics(log.q[k], log.v[k], log.a_ref[k])
        np.testing.assert_allclose(log.tau_required[k], tau, atol=1e-8)
        J = robot.ee_jacobian(log.q[k])
        slack = np.minimum(tau - lim.tau_min, lim.tau_max - tau)
        radius = np.min(slack / np.linalg.norm(J, axis=0))
        assert log.margin_exact_n[k] == pytest.approx(radius, rel=1e-9)
        needed = tau - J.T @ log.f_ext[k]
        inside = np.all((needed >= lim.tau_min) & (needed <= lim.tau_max))
        assert log.inside_exact[k] == inside
    assert np.all(log.margin_pinv_n >= log.margin_exact_n - 1e-9)  # A ⊆ P'_pinv


def test_a_runaway_ends_the_run_and_keeps_the_partial_log(robot):
    """A 100 kN push throws the arm: a physical runaway (see test_runaway_outcome.py)."""
    traj = min_jerk(robot)
    log = simulate(robot, traj, _controller(robot), Step([0, 0, 1.0], 1e5, onset_s=0.3))
    assert log.thrown_off and "runaway" in log.thrown_off_reason and not log.diverged
    assert 300 <= log.steps_completed < 400
    assert log.q.shape == (log.steps_completed, robot.nq)
    assert np.all(np.isfinite(log.q))
    s = summarize(log)
    assert s.thrown_off and not s.diverged and s.steps_completed == log.steps_completed


def test_mujoco_instability_warning_stops_the_run(robot):
    traj = min_jerk(robot)
    log = simulate(robot, traj, _controller(robot), Step([0, 0, 1.0], 1e14, onset_s=0.3),
                   SimConfig(runaway_speed_factor=1e30))
    assert log.diverged and "BADQACC" in log.divergence_reason
    assert log.steps_completed == 301  # the step whose acceleration blew up is the last kept
    np.testing.assert_allclose(log.q[-1], log.q_ref[-1], atol=1e-3)
