"""MuJoCo, Pinocchio and adam/CasADi describe the same robot (issue 2).

At 100 random states per model, with and without payload: Pinocchio rnea = mj_inverse,
crba = mj_fullM, the EE Jacobian = mj_jacSite, and adam's M, h, J, FK = Pinocchio's, each to 1e-8.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from rfp_sim.errors import ModelError
from rfp_sim.model.compose import bundled_robots
from rfp_sim.model.robot import Robot

N_STATES = 100
TOL = 1e-8
CASES = [(name, payload) for name in bundled_robots() for payload in (0.0, 2.0)]


@pytest.fixture(scope="module", params=CASES, ids=[f"{n}-{p:g}kg" for n, p in CASES])
def robot_and_states(request, robot_of):
    name, payload = request.param
    robot = robot_of(name, payload)
    rng = np.random.default_rng(1234)
    lim = robot.limits
    q = rng.uniform(lim.q_min, lim.q_max, size=(N_STATES, robot.nq))
    v = rng.uniform(-lim.v_max, lim.v_max, size=(N_STATES, robot.nq))
    a = rng.uniform(-10.0, 10.0, size=(N_STATES, robot.nq))
    return robot, q, v, a


def _mj_state(robot: Robot, data: mujoco.MjData, q, v, a=None) -> None:
    data.qpos[:] = q
    data.qvel[:] = v
    if a is not None:
        data.qacc[:] = a


def test_rnea_equals_mj_inverse(robot_and_states):
    robot, qs, vs, accs = robot_and_states
    data = robot.new_data()
    for q, v, a in zip(qs, vs, accs, strict=True):
        _mj_state(robot, data, q, v, a)
        mujoco.mj_inverse(robot.mj_model, data)
        tau_pin = pin.rnea(robot.pin_model, robot.pin_data, q, v, a)
        np.testing.assert_allclose(tau_pin, data.qfrc_inverse, rtol=0, atol=TOL)
        np.testing.assert_allclose(robot.inverse_dynamics(q, v, a), data.qfrc_inverse,
                                   rtol=0, atol=TOL)


def test_row_batched_views_equal_mujoco(robot_and_states):
    """``inverse_dynamics_rows`` and ``ee_jacobians`` over all states at once against
    ``mj_inverse`` and ``mj_jacSite`` per state (TOL as above); bad shapes name the input."""
    robot, qs, vs, accs = robot_and_states
    data = robot.new_data()
    tau_rows, jac_rows = robot.inverse_dynamics_rows(qs, vs, accs), robot.ee_jacobians(qs,
                                                                                     full=True)
    jac_mj = np.zeros((3, robot.nq))
    for k, (q, v, a) in enumerate(zip(qs, vs, accs, strict=True)):
        _mj_state(robot, data, q, v, a)
        mujoco.mj_inverse(robot.mj_model, data)
        np.testing.assert_allclose(tau_rows[k], data.qfrc_inverse, rtol=0, atol=TOL)
        mujoco.mj_jacSite(robot.mj_model, data, jac_mj, None, robot.mj_site_id)
        np.testing.assert_allclose(jac_rows[k], jac_mj, rtol=0, atol=TOL)
    np.testing.assert_allclose(robot.ee_jacobians(qs), jac_rows[:, list(robot.task_axes)],
                               rtol=0, atol=TOL)
    with pytest.raises(ModelError, match=r"v must have shape \(K,"):
        robot.inverse_dynamics_rows(qs, vs[:, :2], accs)
    with pytest.raises(ModelError, match="same rows"):
        robot.inverse_dynamics_rows(qs, vs[:3], accs)


def test_mass_matrix_equals_mj_full_m(robot_and_states):
    robot, qs, vs, _ = robot_and_states
    data = robot.new_data()
    mass_mj = np.zeros((robot.nq, robot.nq))
    for q, v in zip(qs, vs, strict=True):
        _mj_state(robot, data, q, v)
        mujoco.mj_forward(robot.mj_model, data)
        mujoco.mj_fullM(robot.mj_model, data, mass_mj)
        np.testing.assert_allclose(robot.mass_matrix(q), mass_mj, rtol=0, atol=TOL)


def test_ee_jacobian_and_position_equal_mujoco(robot_and_states):
    robot, qs, vs, _ = robot_and_states
    data = robot.new_data()
    jac_mj = np.zeros((3, robot.nq))
    for q, v in zip(qs, vs, strict=True):
        _mj_state(robot, data, q, v)
        mujoco.mj_forward(robot.mj_model, data)
        mujoco.mj_jacSite(robot.mj_model, data, jac_mj, None, robot.mj_site_id)
        np.testing.assert_allclose(robot.ee_jacobian(q, full=True), jac_mj, rtol=0, atol=TOL)
        np.testing.assert_allclose(robot.ee_jacobian(q), jac_mj[list(robot.task_axes)],
                                   rtol=0, atol=TOL)
        np.testing.assert_allclose(robot.ee_position(q), data.site_xpos[robot.mj_site_id],
                                   rtol=0, atol=TOL)


def test_forward_dynamics_equals_mujoco(robot_and_states):
    robot, qs, vs, accs = robot_and_states
    data = robot.new_data()
    for q, v, tau in zip(qs, vs, accs * 5.0, strict=True):
        _mj_state(robot, data, q, v)
        data.qfrc_applied[:] = tau
        mujoco.mj_forward(robot.mj_model, data)
        np.testing.assert_allclose(robot.forward_dynamics(q, v, tau), data.qacc,
                                   rtol=1e-9, atol=TOL)


def test_casadi_equals_pinocchio(robot_and_states):
    robot, qs, vs, accs = robot_and_states
    sym = robot.casadi
    for q, v, a in zip(qs, vs, accs, strict=True):
        np.testing.assert_allclose(np.array(sym.mass_matrix(q)), robot.mass_matrix(q),
                                   rtol=0, atol=TOL)
        np.testing.assert_allclose(np.array(sym.bias_forces(q, v)).ravel(),
                                   robot.bias_forces(q, v), rtol=0, atol=TOL)
        np.testing.assert_allclose(np.array(sym.ee_jacobian(q)), robot.ee_jacobian(q),
                                   rtol=0, atol=TOL)
        np.testing.assert_allclose(np.array(sym.ee_position(q)).ravel(), robot.ee_position(q),
                                   rtol=0, atol=TOL)
        np.testing.assert_allclose(np.array(sym.inverse_dynamics(q, v, a)).ravel(),
                                   robot.inverse_dynamics(q, v, a), rtol=0, atol=TOL)
        tau = robot.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(np.array(sym.forward_dynamics(q, v, tau)).ravel(), a,
                                   rtol=1e-8, atol=1e-7)


def test_payload_in_all_three_views(lwr, lwr_payload):
    bare, loaded = lwr, lwr_payload
    assert loaded.mass_kg == pytest.approx(bare.mass_kg + 2.0, abs=1e-12)
    # Pinocchio merges the fixed base into the universe; the moving bodies gain the payload
    gain = pin.computeTotalMass(loaded.pin_model) - pin.computeTotalMass(bare.pin_model)
    assert gain == pytest.approx(2.0, abs=1e-12)
    q = np.array([0.3, 0.8, -0.2, -1.1, 0.4, 0.7, 0.0])
    # gravity torque difference at joint 2 = the payload's weight times its lever arm
    dg = loaded.gravity_torques(q) - bare.gravity_torques(q)
    ee = loaded.ee_position(q)
    lever = np.cross(ee - loaded.pin_data.oMi[2].translation, [0.0, 0.0, -9.81 * 2.0])
    axis2 = loaded.pin_data.oMi[2].rotation @ np.array([0.0, 1.0, 0.0])
    assert dg[1] == pytest.approx(-lever @ axis2, rel=1e-9)
    dg_sym = (np.array(loaded.casadi.bias_forces(q, np.zeros(7))).ravel()
              - np.array(bare.casadi.bias_forces(q, np.zeros(7))).ravel())
    np.testing.assert_allclose(dg_sym, dg, atol=1e-9)
