"""The demo's push rule: its direction maximises the gap between two plans' static directional
margins, each margin checked against an LP on MuJoCo's inverse dynamics."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.oracles import mujoco_inverse_dynamics
from scipy.optimize import linprog

from rfp_sim.plan.demo_push import demo_push, fibonacci_directions

LATTICE = 200  # a coarse lattice keeps the LP oracle's cost to a second


def _lp_margin(robot, traj, t_s: float, u: np.ndarray) -> float:
    """max s s.t. τ_min <= τ − Jᵀ (s u) <= τ_max at both one-sided states of the motion at t_s
    (the smaller), by HiGHS; τ from MuJoCo."""
    values = []
    for side in ("left", "right"):
        ref = traj.sample(t_s, side)
        tau = mujoco_inverse_dynamics(robot, ref.q, ref.v, ref.a)
        g = robot.ee_jacobian(ref.q).T @ u  # (n,) torque per newton along u
        lim = robot.limits
        res = linprog([-1.0], A_ub=np.concatenate([g, -g])[:, None],
                      b_ub=np.concatenate([tau - lim.tau_min, lim.tau_max - tau]),
                      bounds=[(0.0, None)], method="highs")
        assert res.status == 0
        values.append(float(res.x[0]))
    return min(values)


@pytest.fixture(scope="module")
def case(lwr, plans):
    a, e = plans(lwr, "gA", intervals=3), plans(lwr, "gE", intervals=3)
    return a, e, demo_push(lwr, a, e, lattice_points=LATTICE)


def test_margins_of_the_push_are_the_lp_ones(lwr, case):
    a, e, push = case
    u = push.direction_world
    assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-12)
    assert push.peak_time_s == 0.5
    # 1e-6 relative: the closed form and HiGHS agree to solver tolerance
    assert push.margin_a_n == pytest.approx(_lp_margin(lwr, a, 0.5, u), rel=1e-6)
    assert push.margin_e_n == pytest.approx(_lp_margin(lwr, e, 0.5, u), rel=1e-6)


def test_no_lattice_direction_has_a_larger_gap(lwr, case):
    """The rule maximises over the lattice, then refines: the LP gap at every lattice
    direction is at most the returned one."""
    a, e, push = case
    gaps = [_lp_margin(lwr, e, 0.5, u) - _lp_margin(lwr, a, 0.5, u)
            for u in fibonacci_directions(LATTICE)]
    assert max(gaps) <= push.gap_n * (1 + 1e-6) + 1e-6


def test_lattice_is_unit_and_spread():
    u = fibonacci_directions(500)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-12)
    assert np.linalg.norm(u.mean(axis=0)) < 0.01  # no hemisphere favoured
