"""Physics agrees with the margin: the largest-ball radius is the force the arm can hold.

Holding a configuration (v = 0, τ_required = g(q)), a sustained force along the worst direction
of the ``exact`` set, ramped in over 0.3 s, is held without saturating any joint at 0.9× the
radius and saturates at least one joint at 1.1× (f is the force of the environment on the EE,
so the joints must supply g − Jᵀf). Computed torque with integral action brings the error back
to zero, so the steady torque is exactly g(q) − J(q)ᵀf. The pinv radius of the redundant arm is
larger; the same test along its own worst direction shows that it overestimates.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers.trajectories import Q_START, hold

from rfp_sim.controllers import ComputedTorque, design_gains
from rfp_sim.disturbance.profiles import Step
from rfp_sim.polytope import largest_ball
from rfp_sim.sim import simulate


@pytest.fixture(scope="module")
def setup(lwr):
    robot = lwr
    lim = robot.limits
    J, g = robot.ee_jacobian(Q_START), robot.gravity_torques(Q_START)
    balls = {m: largest_ball(J, g, lim.tau_min, lim.tau_max, m) for m in ("exact", "pinv")}
    return robot, hold(robot, Q_START, 1.0), balls


def _force(setup, method: str, scale: float) -> np.ndarray:
    """The pushing force (3,) [N]: ``scale`` × the method's radius along its worst direction."""
    ball = setup[2][method]
    return scale * ball.radius_n * ball.direction


def _needed_torque(setup, method: str, scale: float) -> np.ndarray:
    """g(q) − J(q)ᵀ f (n,) [N m]: what the joints must supply to hold the pose under f."""
    robot = setup[0]
    return (robot.gravity_torques(Q_START)
            - robot.ee_jacobian(Q_START).T @ _force(setup, method, scale))


def _within_limits(robot, tau: np.ndarray) -> bool:
    lim = robot.limits
    return bool(np.all((tau >= lim.tau_min) & (tau <= lim.tau_max)))


def _push(setup, method: str, scale: float):
    robot, traj, balls = setup
    ball = balls[method]
    controller = ComputedTorque(robot, design_gains(60.0, 1.0, robot.nq, integral=True))
    push = Step(ball.direction, scale * ball.radius_n, onset_s=0.1, rise_s=0.3)
    return simulate(robot, traj, controller, push)


def test_exact_radius_is_what_the_arm_holds(setup):
    robot = setup[0]
    below = _push(setup, "exact", 0.9)
    assert not below.diverged and not below.saturated.any()
    assert below.err_joint_rad[-1] < 1e-3  # it really holds the configuration
    assert below.inside_exact.all()
    np.testing.assert_allclose(below.f_ext[-1], _force(setup, "exact", 0.9), atol=1e-9)
    # with the error back at zero the steady torque is the statics of the held pose
    np.testing.assert_allclose(below.tau_applied[-1], _needed_torque(setup, "exact", 0.9),
                               atol=0.05 * robot.limits.tau_max.min())
    above = _push(setup, "exact", 1.1)
    assert not _within_limits(robot, _needed_torque(setup, "exact", 1.1))
    assert above.saturated.any()
    assert not above.inside_exact[-1]


def test_pinv_radius_overestimates_for_the_redundant_arm(setup):
    robot, _, balls = setup
    assert balls["pinv"].radius_n > balls["exact"].radius_n
    # 0.9 r_pinv lies inside the exact ball at this pose: the statics allow it, and it is held
    assert 0.9 * balls["pinv"].radius_n < balls["exact"].radius_n
    assert _within_limits(robot, _needed_torque(setup, "pinv", 0.9))
    below = _push(setup, "pinv", 0.9)
    assert not below.saturated.any()
    # on the pinv ball's boundary, along its worst direction: outside A, so it cannot be held
    for scale in (1.0, 1.1):
        assert not _within_limits(robot, _needed_torque(setup, "pinv", scale))
        assert _push(setup, "pinv", scale).saturated.any()
