"""The report's joint-range excursion between nodes, against the closed form of a motion that
passes a limit between two nodes inside the range."""

from __future__ import annotations

import numpy as np
import pytest

from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.reproduce.joint_range import range_excursion


def test_an_excursion_between_nodes_is_found_where_the_closed_form_puts_it(lwr):
    """Joint 3 starts and ends 0.01 rad below its upper limit at 0.2 rad/s in, 0.2 out, over
    h = 1 s: with constant acceleration a = −0.4 rad/s² (the trapezoidal motion) it peaks at
    t = 0.5 s, q_max − 0.01 + 0.2·0.5 − 0.2·0.5² = q_max + 0.04 rad."""
    n, j = lwr.nq, 2
    q = np.zeros((2, n))
    q[:, j] = lwr.limits.q_max[j] - 0.01
    v = np.zeros((2, n))
    v[:, j] = (0.2, -0.2)
    traj = Trajectory(t=np.array([0.0, 1.0]), q=q, v=v, tau=np.zeros((1, n)),
                      meta={"integrator": "trapezoidal"})
    found = range_excursion(traj, lwr)
    assert found.node_rad == pytest.approx(-0.01, abs=1e-12)  # the nodes: inside by 0.01 rad
    # 1e-12: the peak is at a sample time (0.5 s) and the motion is a quadratic there
    assert found.motion_rad == pytest.approx(0.04, abs=1e-12)
    assert (found.joint, found.t_s) == (j + 1, pytest.approx(0.5, abs=1e-12))
