"""The eq. 2 check equals τ̄_k − Jᵀf computed with MuJoCo alone (mj_jacSite, qfrc_bias); the
run summary's peak torque ratios are MuJoCo's applied actuator torques over the limits.

The reference uses no Pinocchio: the node Jacobians come from ``mj_jacSite`` at the EE site, the
last node's holding torque from MuJoCo's bias force at zero velocity, and the limits from the
actuators' ``ctrlrange`` × ``gear``.
"""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
from helpers.trajectories import min_jerk

from rfp_sim.controllers import ComputedTorque, design_gains
from rfp_sim.cli import main
from rfp_sim.disturbance.profiles import Impulse, resolve_direction
from rfp_sim.model.robot import Robot
from rfp_sim.plan.static_torques import static_torques, torque_ratio
from rfp_sim.sim import SimConfig, StepHooks, simulate, summarize


@pytest.fixture(scope="module")
def setup(lwr):
    robot = lwr
    return robot, min_jerk(robot)


def _mujoco_check(robot: Robot, traj, f_nodes: np.ndarray):
    """τ̄_k − J_kᵀ f_k (M, n) and τ_limit (n,) from MuJoCo's model and data only."""
    model = robot.mj_model
    data = mujoco.MjData(model)
    jacp = np.zeros((3, model.nv))
    out = np.empty((traj.num_nodes, robot.nq))
    for k, q in enumerate(traj.q):
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        mujoco.mj_jacSite(model, data, jacp, None, robot.mj_site_id)
        tau_k = traj.tau[k] if k < len(traj.tau) else data.qfrc_bias[:robot.nq]  # g(q_M)
        out[k] = tau_k - jacp[:, :robot.nq].T @ f_nodes[k]
    act = robot.actuator_ids
    limit = model.actuator_ctrlrange[act, 1] * model.actuator_gear[act, 0]
    return out, limit


def test_eq2_equals_mujoco_jacobian_transpose(setup):
    robot, traj = setup
    push = Impulse(direction=90.0, peak_n=350.0, center_s=0.5, width_s2=0.02)
    check = static_torques(traj, robot, push)
    f_nodes = 350.0 * np.exp(-((traj.t - 0.5) ** 2) / 0.02)[:, None] * np.array([0, -1.0, 0])
    np.testing.assert_allclose(check.force_world_n, f_nodes, atol=1e-9)
    tau_mj, limit = _mujoco_check(robot, traj, f_nodes)
    np.testing.assert_allclose(check.tau_nm, tau_mj, atol=1e-8)
    np.testing.assert_allclose(check.ratio, tau_mj / limit, atol=1e-10)  # symmetric limits
    np.testing.assert_array_equal(check.exceeds, np.abs(tau_mj) > limit)
    np.testing.assert_allclose(check.peak_ratio, np.max(np.abs(tau_mj) / limit, axis=0))
    assert not check.within_limits  # 350 N from the left needs more than joint 1 has
    assert check.violations() == [tuple(x) for x in np.argwhere(np.abs(tau_mj) > limit)]


def test_array_forces_and_asymmetric_ratio():
    ratio = torque_ratio(np.array([[-4.0, 0.0, 6.0]]), np.array([-4.0, -2.0, 2.0]),
                         np.array([2.0, 2.0, 6.0]))
    np.testing.assert_allclose(ratio, [[-1.0, 0.0, 1.0]])


def test_cli_prints_the_check(setup, tmp_path, capsys):
    robot, traj = setup
    path = traj.save(tmp_path / "mj.npz")
    assert main(["torques", str(path), "--constant", "40", "--direction-vector", "0", "0", "-1",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    f_nodes = np.tile([0.0, 0.0, -40.0], (traj.num_nodes, 1))
    tau_mj, limit = _mujoco_check(robot, traj, f_nodes)
    np.testing.assert_allclose(out["ratio"], tau_mj / limit, atol=1e-10)
    assert out["within_limits"] == bool(np.all(np.abs(tau_mj) <= limit))
    assert main(["torques", str(path), "--impulse", "350", "--direction", "90"]) == 0
    text = capsys.readouterr().out
    check = static_torques(traj, robot, Impulse(90.0, 350.0))
    nodes = sorted({k + 1 for k, _ in check.violations()})
    assert f"exceeds the torque limits at {len(nodes)} of {traj.num_nodes} nodes" in text
    np.testing.assert_allclose(resolve_direction(90.0), [0.0, -1.0, 0.0], atol=1e-15)


@pytest.mark.parametrize("argv, message", [
    (["--width", "0"], "argument --width: must be a positive number"),
    (["--impulse", "nan"], "argument --impulse: must be a finite number"),
    (["--impulse", "-1"], "argument --impulse"),
    (["--constant", "-40"], "argument --constant"),
    (["--impulse", "1e300"], "argument --impulse: must be at most 1e+06 N"),
    (["--constant", "2e6"], "argument --constant: must be at most 1e+06 N"),
    (["--center", "5"], "--center 5 s lies outside the plan's"),
    (["--direction", "90", "--direction-vector", "1", "0", "0"],
     "--direction-vector: not allowed with argument --direction"),
    (["--bogus"], "rfp-sim torques: error: unrecognized arguments: --bogus"),
])
def test_cli_bad_number_exits_2(setup, tmp_path, capsys, argv, message):
    _, traj = setup
    path = traj.save(tmp_path / "mj.npz")
    assert main(["torques", str(path), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_cli_robot_evaluates_the_plan_on_another_model(setup, tmp_path, capsys, robot_of):
    """``--robot`` warns once and checks against that model's MuJoCo Jacobians and limits."""
    _, traj = setup
    path = traj.save(tmp_path / "mj.npz")
    assert main(["torques", str(path), "--constant", "40", "--robot", "kuka_lwr4_isir",
                 "--json"]) == 0
    captured = capsys.readouterr()
    assert "using kuka_lwr4_isir" in captured.err and len(captured.err.splitlines()) == 1
    out = json.loads(captured.out)
    other = robot_of("kuka_lwr4_isir")
    tau_mj, limit = _mujoco_check(other, traj, np.array(out["force_world_n"]))
    last = len(traj.tau)  # the final node's holding torque is the other model's
    np.testing.assert_allclose(out["ratio"][last], tau_mj[last] / limit, atol=1e-10)
    assert out["robot"] == "kuka_lwr4_isir"


def test_cli_zero_direction_exits_2(setup, tmp_path, capsys):
    _, traj = setup
    path = traj.save(tmp_path / "mj.npz")
    assert main(["torques", str(path), "--direction-vector", "0", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert "--direction-vector" in err and err.count("\n") == 1


def test_cli_missing_plan_exits_2(tmp_path, capsys):
    assert main(["torques", str(tmp_path / "none.npz")]) == 2
    assert "not found" in capsys.readouterr().err


def test_run_summary_peak_torque_ratios_match_mujoco(setup):
    """Peak |τ_applied|/τ_lim is MuJoCo's own actuator torque; the command goes beyond 1."""
    robot, traj = setup
    model = robot.mj_model
    act = robot.actuator_ids
    limit = model.actuator_ctrlrange[act, 1] * model.actuator_gear[act, 0]
    applied = []
    hooks = StepHooks(after_step=[lambda k, d: applied.append(d.qfrc_actuator[:robot.nq].copy())])
    controller = ComputedTorque(robot, design_gains(50.0, 1.0, robot.nq, integral=True))
    log = simulate(robot, traj, controller, Impulse(90.0, 250.0),
                   SimConfig(duration_s=0.7, compute_margins=False), hooks=hooks)
    assert not log.diverged
    s = summarize(log, robot.limits)
    np.testing.assert_allclose(s.peak_tau_applied_ratio,
                               np.max(np.abs(np.array(applied)) / limit, axis=0), rtol=1e-12)
    sat = log.saturated.any(axis=0)
    assert sat.any() and np.all(np.array(s.peak_tau_cmd_ratio)[sat] > 1.0)
    assert np.all(np.array(s.peak_tau_applied_ratio) <= 1.0 + 1e-12)
    assert summarize(log).peak_tau_cmd_ratio is None  # no limits given
