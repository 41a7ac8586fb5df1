"""The scene parts: whiteboard geometry, its reachability, and the payload's inertia."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from rfp_sim.errors import ModelError
from rfp_sim.model.robot import Robot
from rfp_sim.model.scene import Payload, Whiteboard


def _ik(robot: Robot, target: np.ndarray, q0: np.ndarray, iters: int = 200) -> np.ndarray:
    """Damped least squares on the EE point, clamped to the joint ranges (test-only)."""
    q = q0.copy()
    lim = robot.limits
    for _ in range(iters):
        err = target - robot.ee_position(q)
        if np.linalg.norm(err) < 1e-10:
            break
        jac = robot.ee_jacobian(q, full=True)
        q = q + jac.T @ np.linalg.solve(jac @ jac.T + 1e-6 * np.eye(3), err)
        q = np.clip(q, lim.q_min, lim.q_max)
    return q


def test_default_whiteboard_geometry():
    board = Whiteboard()
    np.testing.assert_allclose(board.normal, [-1, 0, 0])
    np.testing.assert_allclose(board.corners[:, 0], 0.55)
    np.testing.assert_allclose(np.sort(board.corners[:, 1]), [-0.35, -0.35, 0.35, 0.35])
    np.testing.assert_allclose(np.sort(board.corners[:, 2]), [0.25, 0.25, 0.65, 0.65])
    assert board.contains(np.array([0.55, 0.1, 0.5]))
    assert not board.contains(np.array([0.56, 0.1, 0.5]))
    assert not board.contains(np.array([0.55, 0.4, 0.5]))
    assert board.plane_distance(np.array([0.5, 0.0, 0.0])) == pytest.approx(0.05)


@pytest.mark.parametrize("name", ["kuka_lwr4", "kuka_iiwa14"])
@pytest.mark.parametrize("payload", [0.0, 2.0])
def test_whiteboard_reachable(robot_of, name, payload):
    robot = robot_of(name, payload)
    board = robot.whiteboard
    q0 = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 0.6, 0.0])
    for target in [*board.corners, board.center]:
        q = _ik(robot, target, q0)
        assert np.linalg.norm(robot.ee_position(q) - target) < 1e-8
        assert np.all(q >= robot.limits.q_min) and np.all(q <= robot.limits.q_max)
        # gravity torques there stay well inside the limits (the board is a feasible task)
        assert np.all(np.abs(robot.gravity_torques(q)) < 0.8 * robot.limits.tau_max)


def test_whiteboard_geom_in_mujoco_matches_rectangle(lwr):
    robot = lwr
    geom = robot.mj_model.geom("whiteboard")
    data = robot.new_data()
    mujoco.mj_forward(robot.mj_model, data)
    half = geom.size
    np.testing.assert_allclose(half[1:], [0.35, 0.20])
    # the board's front face is the plane of R
    into_board = data.geom_xmat[geom.id].reshape(3, 3)[:, 0]
    np.testing.assert_allclose(into_board, -robot.whiteboard.normal, atol=1e-12)
    front = data.geom_xpos[geom.id] - into_board * half[0]
    assert robot.whiteboard.plane_distance(front) == pytest.approx(0.0, abs=1e-12)
    assert geom.contype == 0 and geom.conaffinity == 0


def test_payload_inertia_is_a_solid_cylinder():
    payload = Payload(mass_kg=2.0, radius_m=0.03, length_m=0.1)
    robot = Robot.load("kuka_lwr4", payload=payload)
    body = robot.mj_model.body("kuka_lwr4/rfp_payload")
    assert body.mass[0] == pytest.approx(2.0)
    np.testing.assert_allclose(body.inertia, [2 * (3 * 0.03**2 + 0.1**2) / 12] * 2
                               + [2 * 0.03**2 / 2])
    data = robot.new_data()
    mujoco.mj_forward(robot.mj_model, data)
    np.testing.assert_allclose(data.xipos[body.id], data.site_xpos[robot.mj_site_id],
                               atol=1e-12)


@pytest.mark.parametrize("kwargs", [{"mass_kg": 0.0}, {"mass_kg": -1.0},
                                    {"radius_m": float("nan")}])
def test_bad_payload(kwargs):
    with pytest.raises(ModelError, match="payload"):
        Payload(**kwargs)


def test_bad_whiteboard():
    with pytest.raises(ModelError, match="orthogonal"):
        Whiteboard(u_axis=(0, 1, 0), w_axis=(0, 1, 0))
    with pytest.raises(ModelError, match="half sizes"):
        Whiteboard(half_width_m=0.0)
