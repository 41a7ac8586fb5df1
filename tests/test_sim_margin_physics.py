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
from trajfixtures import Q_START, hold

from controllers import ComputedTorque, design_gains
from rfp_sim.disturbances import Step
from rfp_sim.polytope import largest_ball
from rfp_sim.robot import Robot
from rfp_sim.sim import simulate


@pytest.fixture(scope="module")
def setup():
    robot = Robot.load("kuka_lwr4")
    lim = robot.limits
    J, g = robot.ee_jacobian(Q_START), robot.gravity_torques(Q_START)
    balls = {m: largest_ball(J, g, lim.tau_min, lim.tau_max, m) for m in ("exact", "pinv")}
    return robot, hold(robot, Q_START, 1.0), balls


def _push(setup, method: str, scale: float):
    robot, traj, balls = setup
    ball = balls[method]
    controller = ComputedTorque(robot, design_gains(60.0, 1.0, robot.nq, integral=True))
    push = Step(ball.direction, scale * ball.radius_n, onset_s=0.1, rise_s=0.3)
    log = simulate(robot, traj, controller, push)
    peak = np.max(np.abs(log.tau_cmd) / robot.limits.tau_max)
    print(f"\n{method} radius {ball.radius_n:.2f} N, {scale:.2f}x: saturated joints "
          f"{np.flatnonzero(log.saturated.any(axis=0)).tolist()}, peak |tau_cmd|/limit "
          f"{peak:.3f}, final joint error {log.err_joint_rad[-1]:.2e} rad")
    return log


def test_exact_radius_is_what_the_arm_holds(setup):
    below = _push(setup, "exact", 0.9)
    assert not below.diverged and not below.saturated.any()
    assert below.err_joint_rad[-1] < 1e-3  # it really holds the configuration
    assert below.inside_exact.all()
    above = _push(setup, "exact", 1.1)
    assert above.saturated.any()
    assert not above.inside_exact[-1]


def test_pinv_radius_overestimates_for_the_redundant_arm(setup):
    _, _, balls = setup
    assert balls["pinv"].radius_n > balls["exact"].radius_n
    below = _push(setup, "pinv", 0.9)  # 0.9 r_pinv < r_exact here: held
    assert not below.saturated.any()
    at = _push(setup, "pinv", 1.0)  # inside the pinv ball, outside A: cannot be held
    assert at.saturated.any()
    above = _push(setup, "pinv", 1.1)
    assert above.saturated.any()
