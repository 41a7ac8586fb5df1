"""Controllers: gains from python-control, saturation, and the control laws against MuJoCo."""

from __future__ import annotations

import control
import mujoco
import numpy as np
import pytest

from rfp_sim.controllers import ComputedTorque, FeedforwardPD, PDGains, TorqueSaturation, design_gains
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Reference


@pytest.fixture(scope="module")
def robot(lwr) -> Robot:
    return lwr


@pytest.mark.parametrize(("w", "z"), [(30.0, 1.0), (50.0, 0.7), (10.0, 1.5)])
def test_pd_gains_place_closed_loop_poles(w, z):
    gains = design_gains(w, z, 3)
    np.testing.assert_allclose(gains.kp, w * w)
    np.testing.assert_allclose(gains.kd, 2 * z * w)
    closed = np.array([[0.0, 1.0], [-gains.kp[0], -gains.kd[0]]])  # (e, ė) under feedback
    poles = np.sort_complex(control.ss(closed, np.zeros((2, 1)), np.eye(2), 0).poles())
    expected = np.sort_complex(np.roots([1.0, 2 * z * w, w * w]))
    np.testing.assert_allclose(poles, expected, atol=1e-6 * w)


def test_lqr_gives_the_same_gains_and_needs_enough_damping():
    for z in (0.75, 1.0, 2.0):
        lqr, place = design_gains(40.0, z, 2, "lqr"), design_gains(40.0, z, 2)
        np.testing.assert_allclose(lqr[:2], place[:2], rtol=1e-8)
    with pytest.raises(RfpSimError, match="1/sqrt"):
        design_gains(40.0, 0.5, 2, "lqr")
    with pytest.raises(RfpSimError, match="valid methods"):
        design_gains(40.0, 1.0, 2, "magic")


def test_pid_gains_triple_pole():
    g = design_gains(20.0, 1.0, 1, integral=True)
    np.testing.assert_allclose([g.ki[0], g.kp[0], g.kd[0]], [20.0**3, 3 * 20.0**2, 3 * 20.0])


def test_saturation_clips_and_flags():
    sat = TorqueSaturation(np.array([-2.0, -1.0]), np.array([2.0, 1.0]))
    out = sat(np.array([3.0, -1.0]))
    np.testing.assert_array_equal(out.tau_applied, [2.0, -1.0])
    np.testing.assert_array_equal(out.saturated, [True, False])  # on the limit is not saturated
    with pytest.raises(RfpSimError):
        TorqueSaturation(np.array([1.0]), np.array([-1.0]))


def test_computed_torque_is_mujoco_inverse_dynamics(robot):
    """τ_cmd = M(q) a_cmd + h(q, v), checked with mj_inverse (MuJoCo, not Pinocchio)."""
    rng = np.random.default_rng(0)
    gains = design_gains(30.0, 1.0, robot.nq)
    ctrl = ComputedTorque(robot, gains, TorqueSaturation(np.full(7, -1e9), np.full(7, 1e9)))
    data = robot.new_data()
    for _ in range(5):
        q, v, qr, vr, ar = (rng.uniform(-1, 1, robot.nq) for _ in range(5))
        out = ctrl(q, v, Reference(qr, vr, ar))
        data.qpos[:], data.qvel[:] = q, v
        data.qacc[:] = ar + gains.kd * (vr - v) + gains.kp * (qr - q)
        mujoco.mj_inverse(robot.mj_model, data)
        np.testing.assert_allclose(out.tau_cmd, data.qfrc_inverse, atol=1e-8)
        assert not out.saturated.any()


def test_feedforward_pd_law(robot):
    rng = np.random.default_rng(1)
    gains = PDGains(np.full(7, 100.0), np.full(7, 10.0))
    ctrl = FeedforwardPD(robot, gains)
    q, v, qr, vr, ar = (rng.uniform(-0.5, 0.5, robot.nq) for _ in range(5))
    expected = robot.inverse_dynamics(qr, vr, ar) + 100.0 * (qr - q) + 10.0 * (vr - v)
    out = ctrl(q, v, Reference(qr, vr, ar))
    np.testing.assert_allclose(out.tau_cmd, expected, atol=1e-10)
    lim = robot.limits
    np.testing.assert_array_equal(out.tau_applied, np.clip(expected, lim.tau_min, lim.tau_max))


def test_integral_state_resets(robot):
    ctrl = ComputedTorque(robot, design_gains(30.0, 1.0, 7, integral=True))
    q = np.zeros(7)
    ref = Reference(np.full(7, 0.1), np.zeros(7), np.zeros(7))
    first = ctrl(q, q, ref).tau_cmd
    second = ctrl(q, q, ref).tau_cmd  # the integral grew
    assert not np.allclose(first, second)
    kp, _, ki = ctrl.gains  # after two steps ∫e dt = 2·e·Δt (rectangle rule)
    expected = robot.inverse_dynamics(q, q, kp * ref.q + ki * (2 * 1e-3 * ref.q))
    np.testing.assert_allclose(second, expected, atol=1e-9)
    ctrl.reset(1e-3)
    np.testing.assert_allclose(ctrl(q, q, ref).tau_cmd, first)
