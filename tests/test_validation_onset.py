"""Margin validation: the bisected saturation onset in MuJoCo against the directional margins.

Physics, not the code's own numbers: the closed loop runs in MuJoCo under a slowly ramped push
(raised cosine over 150 ms) with a stiff computed-torque loop (ω = 200 rad/s, integral action),
and the measured onset is compared with the largest-ball radius from
:func:`~rfp_sim.polytope.largest_ball` (a different closed form from the static prediction of
:func:`~rfp_sim.prediction.predict_onset`). On a held configuration the exact radius along the
worst direction predicts the onset within 1 %; on a moving trapezoidal plan within 2 %. The
pinv zonotope of the redundant arm promises more than the loop delivers; a soft loop under a
fast ramp saturates well below the quasi-static prediction.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers.trajectories import Q_START, bang_bang, hold

from rfp_sim.controllers import ComputedTorque, design_gains
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.polytope import directional_margin, largest_ball
from rfp_sim.prediction import predict_onset
from rfp_sim.prediction.instants import plan_instants, reference_at, worst_direction
from rfp_sim.prediction.onset import saturation_onset
from rfp_sim.prediction.pushes import ImpulsePush, RampPush

SLOW = RampPush(rise_s=0.15)


@pytest.fixture(scope="module")
def robot(lwr):
    return lwr


def _stiff(robot: Robot, bandwidth: float = 200.0) -> ComputedTorque:
    return ComputedTorque(robot, design_gains(bandwidth, 1.0, robot.nq, integral=True))


def _worst(robot: Robot, q: np.ndarray, tau: np.ndarray):
    lim = robot.limits
    return largest_ball(robot.ee_jacobian(q), tau, lim.tau_min, lim.tau_max, "exact")


def test_held_configuration_saturates_at_the_exact_radius(robot):
    traj = hold(robot, Q_START, 1.0)
    ball = _worst(robot, Q_START, robot.gravity_torques(Q_START))
    res = saturation_onset(robot, traj, _stiff(robot), ball.direction, 0.4, push=SLOW)
    assert res.onset_high_n <= 1.01 * res.onset_low_n  # bracketed to 1 %
    assert abs(res.onset_n / ball.radius_n - 1.0) < 0.01
    exact, pinv = (predict_onset(robot, traj, _stiff(robot), ball.direction, 0.4, push=SLOW,
                                 method=method) for method in ("static", "pinv"))
    np.testing.assert_allclose(exact.onset_n, ball.radius_n, rtol=1e-9)
    assert pinv.relative_error(res.onset_n) > 0.03  # the zonotope overestimates here
    assert res.simulations <= 8  # started from the predicted bracket


def test_moving_trapezoidal_plan_stiff_loop_slow_ramp(robot):
    traj = bang_bang(robot)
    t_star = 0.45  # between nodes: the planned torque is continuous there
    ref = reference_at(traj, t_star)
    ball = _worst(robot, ref.q, robot.inverse_dynamics(ref.q, ref.v, ref.a))
    res = saturation_onset(robot, traj, _stiff(robot), ball.direction, t_star, push=SLOW)
    assert abs(res.onset_n / ball.radius_n - 1.0) < 0.02


def test_soft_loop_fast_ramp_saturates_below_the_prediction(robot):
    """Feedback lag: ω = 30 rad/s under a 50 ms ramp overshoots the quasi-static torque."""
    traj = bang_bang(robot)
    ref = reference_at(traj, 0.45)
    ball = _worst(robot, ref.q, robot.inverse_dynamics(ref.q, ref.v, ref.a))
    res = saturation_onset(robot, traj, _stiff(robot, 30.0), ball.direction, 0.45,
                           push=RampPush(rise_s=0.05))
    assert res.onset_n < 0.98 * ball.radius_n


def test_impulse_profile_and_left_side(robot):
    """The paper's impulse shape brackets too; a node's left side uses the previous interval."""
    traj = bang_bang(robot)
    left, right = reference_at(traj, 0.5, "left"), reference_at(traj, 0.5, "right")
    np.testing.assert_allclose(left.a, -right.a)  # +a before the middle node, −a after
    end_left, end_right = reference_at(traj, 1.0, "left"), reference_at(traj, 1.0, "right")
    np.testing.assert_allclose(end_left.a, right.a)  # last interval decelerates
    assert not end_right.a.any() and not end_right.v.any()  # at rest after the plan
    np.testing.assert_allclose(end_right.q, traj.q[-1])
    res = saturation_onset(robot, traj, _stiff(robot), np.array([0.0, -1.0, 0.0]), 0.5,
                           push=ImpulsePush(0.02))
    assert res.onset_low_n < res.onset_high_n <= 1.01 * res.onset_low_n


def test_instants_and_worst_direction(robot, planar):
    """Both sides of every node and each interval's middle; the worst direction's directional
    margin is the largest-ball radius (two closed forms), also for a 2-D task space."""
    traj = bang_bang(robot)
    inst = plan_instants(traj)
    assert len(inst) == 1 + 3 * (traj.num_nodes - 1)
    assert inst[0] == (0.0, "right") and inst[-2:] == [(1.0, "left"), (1.0, "right")]
    assert np.all(np.diff([i.t_s for i in inst]) >= 0)
    q = np.array([0.3, 0.6, -0.4])
    ref = reference_at(hold(planar, q, 1.0), 0.5)
    u = worst_direction(planar, ref)
    ball = _worst(planar, q, planar.gravity_torques(q))
    off_plane = [a for a in range(3) if a not in planar.task_axes]
    assert np.isclose(np.linalg.norm(u), 1.0) and np.all(u[off_plane] == 0.0)
    lim = planar.limits
    margin = directional_margin(planar.ee_jacobian(ref.q), planar.gravity_torques(q),
                                lim.tau_min, lim.tau_max, u[list(planar.task_axes)])
    np.testing.assert_allclose(margin, ball.radius_n, rtol=1e-9)


@pytest.mark.parametrize("kwargs, message", [
    ({"t_s": 1.5}, "outside the plan"),
    ({"direction": np.zeros(3)}, "force direction must be a finite nonzero vector"),
    ({"rtol": 0.0}, "rtol and bracket must lie in (0, 1)"),
])
def test_bad_input_names_the_problem(robot, kwargs, message):
    traj = hold(robot, Q_START, 1.0)
    args = {"direction": np.array([0.0, 0.0, -1.0]), "t_s": 0.5, **kwargs}
    with pytest.raises(RfpSimError, match=message.replace("(", r"\(").replace(")", r"\)")):
        saturation_onset(robot, traj, _stiff(robot), **args)
