"""Margins along the motion of a trapezoidal plan: one-sided node values and the minimum."""

from __future__ import annotations

import numpy as np
import pytest

from rfp_sim.plan.margins import plan_margins
from rfp_sim.polytope import largest_ball


@pytest.fixture(scope="module")
def ge_trapezoidal(lwr_payload, plans):
    return lwr_payload, plans(lwr_payload, "gE", intervals=6, one_sided=False)


def _dense_margins(robot, traj, ts):
    """Margin of the inverse dynamics of the sampled motion at times ts (K,) [N]."""
    ref = traj.sample(ts)
    J = np.stack([robot.ee_jacobian(q) for q in ref.q])
    tau = np.stack([robot.inverse_dynamics(q, v, a) for q, v, a in zip(*ref, strict=True)])
    return largest_ball(J, tau, robot.limits.tau_min, robot.limits.tau_max).radius_n


def test_motion_minimum_equals_a_dense_grid(ge_trapezoidal):
    robot, traj = ge_trapezoidal
    margins = plan_margins(traj, robot)
    eps = 1e-9  # one-sided limits at the nodes, from inside each interval
    ts = np.concatenate([np.linspace(a + eps, b - eps, 1001)
                         for a, b in zip(traj.t[:-1], traj.t[1:], strict=True)])
    lim = robot.limits
    rest = [largest_ball(robot.ee_jacobian(q), robot.gravity_torques(q), lim.tau_min,
                         lim.tau_max).radius_n for q in traj.q[[0, -1]]]
    dense = min(float(np.min(_dense_margins(robot, traj, ts))), *rest)
    assert margins.motion_min_n == pytest.approx(dense, rel=1e-6)
    # one-sided values: the motion's torque just before / just after every inner node
    inner = traj.t[1:-1]
    assert margins.margin_before_n[1:-1] == pytest.approx(
        _dense_margins(robot, traj, inner - eps), rel=1e-6)
    assert margins.margin_after_n[1:-1] == pytest.approx(
        _dense_margins(robot, traj, inner + eps), rel=1e-6)
    # the acceleration jumps at the nodes, so the two sides differ by far more than 1e-6
    assert np.max(np.abs(margins.margin_before_n - margins.margin_after_n)) > 1.0
