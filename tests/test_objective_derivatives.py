"""The derivative pieces of the polytope objectives against independent computations: the symbolic
pinv rows against the LP radius, the volume callback's gradient against finite differences."""

from __future__ import annotations

import casadi as cs
import numpy as np
import pytest

from planners.ball_rows import active_columns
from planners.baseline import pipeline_radius
from planners.objectives_volume import VolumeCallback
from rfp_sim.polytope import largest_ball, largest_ball_lp
from rfp_sim.polytope.cone import Cone
from rfp_sim.polytope.symbolic_rows import pinv_rows, squared_norms


def test_pinv_rows_give_the_zonotope_radius(lwr):
    """Symbolic pinv rows without a pseudo-inverse = the qhull/LP pipeline of the paper."""
    rng = np.random.default_rng(3)
    lim = lwr.limits
    cols = active_columns(lwr)
    assert cols == (0, 1, 2, 3, 4, 5)  # the EE lies on joint 7's axis
    J_sym, tau_sym = cs.SX.sym("J", 3, 7), cs.SX.sym("tau", 7)
    rows = pinv_rows(J_sym, tau_sym, lim.tau_min, lim.tau_max, cols)
    radius = cs.Function("r", [J_sym, tau_sym],
                         [cs.mmin(rows.b / cs.sqrt(squared_norms(rows.A)))])
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, 7)
        J = lwr.ee_jacobian(q)
        tau = lwr.gravity_torques(q) * 0.5
        reference = largest_ball_lp(J, tau, lim.tau_min, lim.tau_max, "pinv").radius_n
        smooth = float(radius(J, tau))  # |D| smoothed from below: conservative, tiny gap
        assert reference * (1 - 1e-3) <= smooth <= reference * (1 + 1e-12)
        assert pipeline_radius(J, tau, lim.tau_min, lim.tau_max, "exact") == pytest.approx(
            largest_ball(J, tau, lim.tau_min, lim.tau_max, "exact").radius_n, rel=1e-9)


def test_volume_callback_gradient_matches_finite_differences(lwr):
    q = np.array([0.0, 0.4, 0.0, -1.6, 0.0, 0.8, 0.0])
    J = lwr.ee_jacobian(q)[:, :6]
    tau = lwr.gravity_torques(q)[:6]
    lo, hi = lwr.limits.tau_min[:6], lwr.limits.tau_max[:6]
    A, b = np.vstack([J.T, -J.T]), np.concatenate([tau - lo, hi - tau])
    cone = Cone.from_angle(0.0, 30.0)
    cb = VolumeCallback("v", len(b), 3, cone, {})
    A_sym, b_sym = cs.MX.sym("A", len(b), 3), cs.MX.sym("b", len(b))
    grad = cs.Function("g", [A_sym, b_sym], [cs.gradient(cb(A_sym, b_sym), b_sym)])
    g = np.asarray(grad(A, b)).ravel()
    eps = 1e-3
    for i in np.flatnonzero(g):
        bp, bm = b.copy(), b.copy()
        bp[i] += eps
        bm[i] -= eps
        fd = (float(cb(A, bp)) - float(cb(A, bm))) / (2 * eps)
        assert g[i] == pytest.approx(fd, rel=1e-5)


@pytest.mark.parametrize(("objective", "integrator"), [("gA", "trapezoidal"), ("gE", "euler")])
def test_stage_hessian_equals_casadis_hessian_of_the_whole_graph(lwr, objective, integrator):
    """The constraints' Hessian assembled call by call = cs.hessian of λᵀg at random points."""
    from planners.api import planning_problem
    from planners.objectives import build_objective
    from planners.stage_hessian import constraint_hessian
    from planners.transcription import transcribe

    _, problem = planning_problem(lwr, objective, intervals=3, integrator=integrator)
    nlp, var = transcribe(problem, lwr)
    build_objective(nlp, var)
    x, g = nlp.x, nlp.g
    lam = cs.SX.sym("lam", g.shape[0])
    whole = cs.Function("whole", [x, lam], [cs.hessian(cs.dot(lam, g), x)[0]])
    staged = constraint_hessian(nlp)
    assert nlp.calls, "no rows were recorded as calls"
    rng = np.random.default_rng(1)
    for _ in range(3):
        x0, l0 = rng.uniform(-1.0, 1.0, x.shape[0]), rng.normal(size=g.shape[0])
        reference = np.asarray(whole(x0, l0))
        assert np.abs(np.asarray(staged(x0, l0)) - reference).max() <= 1e-12 * np.abs(
            reference).max()
