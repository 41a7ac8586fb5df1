"""The solvers: warm starts, IPOPT with the pinv polytope, the active-set SQP, g_F on its cone."""

from __future__ import annotations

import numpy as np
import pytest

from planners import plan
from planners.ball_rows import active_columns
from rfp_sim.polytope.cone import Cone


def test_warm_start_reproduces_the_plan(lwr):
    first = plan(lwr, "gA", intervals=6)
    again = plan(lwr, "gA", intervals=6, warm_start=first)
    assert again.meta.iterations < first.meta.iterations
    assert again.meta.objective_value == pytest.approx(first.meta.objective_value,
                                                          rel=1e-6)


def test_ge_with_pinv_converges(lwr):
    traj = plan(lwr, "gE", intervals=6, polytope="pinv")
    assert traj.meta.success and traj.meta.polytope == "pinv"


@pytest.mark.parametrize(("objective", "hessian"), [
    ("gA", "exact"), ("gA", "limited-memory"), ("gE", "limited-memory")])
def test_sqp_converges(lwr, objective, hessian):
    """Active set (sqpmethod + daqp) reaches a local optimum; slower than IPOPT (paper §7.1).

    With the exact (convexified) Hessian gE crawls (see the planner report); with L-BFGS, the
    paper's setup, it converges.
    """
    traj = plan(lwr, objective, intervals=4, solver="sqp", hessian=hessian, max_iter=3000)
    assert traj.meta.success and traj.meta.max_constraint_violation < 1e-7
    assert traj.meta.hessian == hessian
    ipopt = plan(lwr, objective, intervals=4)
    assert traj.meta.objective_value == pytest.approx(ipopt.meta.objective_value, rel=0.05)


def test_gf_converges_and_beats_ge_on_its_cone(lwr):
    """g_F maximises the cone ∩ residual-polytope volume: larger than g_E's on that cone."""
    from rfp_sim.margins import node_torques
    from rfp_sim.polytope.volume import cone_volume

    cone = Cone.from_angle(0.0, 30.0)
    lim = lwr.limits
    cols = list(active_columns(lwr))
    totals = {}
    for obj in ("gE", "gF"):
        traj = plan(lwr, obj, intervals=4)
        assert traj.meta.success, traj.meta.status
        jac = np.stack([lwr.ee_jacobian(q)[:, cols] for q in traj.q])
        tau = node_torques(traj, lwr)[:, cols]
        totals[obj] = float(np.sum(cone_volume(jac, tau, lim.tau_min[cols], lim.tau_max[cols],
                                               cone)))
    assert totals["gF"] > totals["gE"]
