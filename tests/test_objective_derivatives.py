"""The derivative pieces of the polytope objectives against independent computations: the symbolic
pinv rows against the LP radius, the volume callback's gradient and Hessian against finite
differences."""

from __future__ import annotations

import casadi as cs
import numpy as np
import pytest

from planners.ball_rows import active_columns
from planners.baseline import pipeline_radius
from planners.node_volume import NodeRows
from planners.objectives_volume import VolumeCallback
from rfp_sim.polytope import largest_ball, largest_ball_lp
from rfp_sim.polytope.cone import Cone
from rfp_sim.polytope.symbolic_rows import pinv_rows, residual_rows, squared_norms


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


def _node_volume(robot, method: str, cone: Cone) -> tuple[VolumeCallback, cs.Function]:
    """g_F's callback of one node and z → (V, ∇V, ∇²V) through CasADi, as the planner uses it."""
    lim = robot.limits
    q_sym, tau_sym = cs.SX.sym("q", 7), cs.SX.sym("tau", 7)
    rows = residual_rows(method, robot.casadi.ee_jacobian(q_sym), tau_sym, lim.tau_min,
                         lim.tau_max, active_columns(robot))
    cb = VolumeCallback("v", NodeRows.from_expressions(cs.vertcat(q_sym, tau_sym), *rows),
                        [cone], {})
    z = cs.MX.sym("z", 14)
    hess, grad = cs.hessian(cb(z), z)
    return cb, cs.Function("d", [z], [grad, hess])


@pytest.mark.parametrize("method", ["exact", "pinv"])
def test_volume_callback_derivatives_match_finite_differences(lwr, method):
    """∇V against differences of V, and ∇²V against differences of ∇V with the polytope's
    incidence recomputed at every point (a fresh qhull call), in z = (q, τ). The pinv zonotope
    of the LWR has coincident facet planes at every q (joints 1–3 and 3–5 have coplanar
    columns): differences taken in the rows (A, b) instead of z break them and gave a Hessian
    wrong by up to 100×, on which IPOPT stalled."""
    q = np.array([-0.39, 0.46, 0.02, -1.36, 0.003, 0.86, 0.0])
    z0 = np.concatenate([q, lwr.gravity_torques(q)])
    cb, derivatives = _node_volume(lwr, method, Cone.from_angle(0.0, 30.0))
    grad, hess = (np.asarray(v) for v in derivatives(z0))
    grad = grad.ravel()
    assert float(cb(z0)) > 0.0 and np.linalg.norm(grad) > 0.0
    fd_grad, fd_hess = np.zeros(14), np.zeros((14, 14))
    for i in range(14):
        h = 1e-6 * (1.0 + abs(z0[i]))
        zp, zm = z0.copy(), z0.copy()
        zp[i] += h
        zm[i] -= h
        fd_grad[i] = (float(cb(zp)) - float(cb(zm))) / (2 * h)
        fd_hess[:, i] = (np.asarray(derivatives(zp)[0]).ravel()
                         - np.asarray(derivatives(zm)[0]).ravel()) / (2 * h)
    assert np.abs(grad - fd_grad).max() <= 1e-6 * np.abs(fd_grad).max()
    # both sides are differences of the gradient (steps 1e-6); the pinv zonotope's coincident
    # planes coincide to rounding, which limits the reference to ~4e-7 whatever its step
    assert np.abs(hess - fd_hess).max() <= 1e-6 * np.abs(fd_hess).max()


@pytest.mark.parametrize("method", ["exact", "pinv"])
def test_one_volume_callback_for_many_nodes(lwr, method):
    """The batched callback of g_F over nodes with different cones against independent
    volumes node by node: the V-rep pipeline (hull of the vertices ∩ cone) at three interior
    states — the value is their sum, the gradient their central differences, the Hessian
    block diagonal with each block the single-node callback's — and, for a fourth node with τ
    at a limit (no interior apex: the Chebyshev LP's point), the numeric H-rep's volume."""
    from planners.baseline import pipeline_volume
    from rfp_sim.polytope import HPolytope, residual_halfspaces

    lim = lwr.limits
    q_sym, tau_sym = cs.SX.sym("q", 7), cs.SX.sym("tau", 7)
    rows = NodeRows.from_expressions(cs.vertcat(q_sym, tau_sym), *residual_rows(
        method, lwr.casadi.ee_jacobian(q_sym), tau_sym, lim.tau_min, lim.tau_max,
        active_columns(lwr)))
    cones = [Cone.from_angle(0.0, 30.0), Cone.from_vector(np.array([0.3, -0.2, -1.0]), 25.0),
             Cone.from_angle(200.0, 30.0), Cone.from_angle(90.0, 30.0)]
    qs = [np.array([-0.39, 0.46, 0.02, -1.36, 0.003, 0.86, 0.0]),
          np.array([0.2, 0.8, -0.3, -1.1, 0.4, 0.5, 0.1]),
          np.array([-0.1, 0.3, 0.5, -1.6, -0.2, 1.0, 0.0]),
          np.array([0.3, 0.6, 0.1, -1.2, 0.1, 0.7, 0.0])]
    taus = [lwr.gravity_torques(q) * s for q, s in zip(qs, (1.0, 0.5, 1.0, 1.0), strict=True)]
    taus[3][1] = lim.tau_max[1]  # joint 2 at its limit
    nodes = [np.concatenate([q, t]) for q, t in zip(qs, taus, strict=True)]
    z0 = np.concatenate(nodes)
    cb = VolumeCallback("v", rows, cones, {})
    z = cs.MX.sym("z", 56)
    hess, grad = cs.hessian(cb(z), z)
    grad, hess = (np.asarray(cs.densify(v)) for v in cs.Function("d", [z], [grad, hess])(z0))

    def pipeline(zk: np.ndarray, k: int) -> float:
        return pipeline_volume(lwr.ee_jacobian(zk[:7]), zk[7:], lim.tau_min, lim.tau_max,
                               method, cones[k])

    A, b = residual_halfspaces(lwr.ee_jacobian(qs[3]), taus[3], lim.tau_min, lim.tau_max, method)
    cone_A, cone_b = cones[3].halfspaces()
    at_limit = HPolytope(np.vstack([A, cone_A]), np.concatenate([b, cone_b])).volume()
    rel = 1e-9 if method == "exact" else 1e-4  # pinv: |D| smoothed (symbolic_rows.ABS_RTOL)
    assert at_limit > 0.0
    assert float(cb(z0)) == pytest.approx(
        sum(pipeline(nodes[k], k) for k in range(3)) + at_limit, rel=rel)
    fd_grad = np.zeros(42)
    for i in range(42):
        k, j = divmod(i, 14)
        h = 1e-6 * (1.0 + abs(z0[i]))
        up, down = nodes[k].copy(), nodes[k].copy()
        up[j] += h
        down[j] -= h
        fd_grad[i] = (pipeline(up, k) - pipeline(down, k)) / (2 * h)
    assert np.abs(grad.ravel()[:42] - fd_grad).max() <= 10 * rel * np.abs(fd_grad).max()
    for k in range(4):
        span = slice(14 * k, 14 * (k + 1))
        _, derivatives = _node_volume(lwr, method, cones[k])
        block = np.asarray(derivatives(nodes[k])[1])
        assert np.abs(hess[span, span] - block).max() <= 1e-9 * max(np.abs(block).max(), 1.0)
        assert not np.delete(hess[span], np.arange(14 * k, 14 * (k + 1)), axis=1).any()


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


@pytest.mark.parametrize(("objective", "integrator", "one_sided"),
                         [("gA", "trapezoidal", None), ("gE", "euler", None),
                          ("gE", "trapezoidal", True)])
def test_stage_jacobian_equals_casadis_jacobian_of_the_whole_graph(lwr, objective, integrator,
                                                                   one_sided):
    """The constraint Jacobian assembled call by call = cs.jacobian of g at random points, and
    its sparsity holds every nonzero of the whole-graph Jacobian."""
    from planners.api import planning_problem
    from planners.objectives import build_objective
    from planners.stage_jacobian import constraint_jacobian, objective_constraint_jacobian
    from planners.transcription import transcribe

    _, problem = planning_problem(lwr, objective, intervals=3, integrator=integrator,
                                  one_sided=one_sided)
    nlp, var = transcribe(problem, lwr)
    term = build_objective(nlp, var)
    x, g = nlp.x, nlp.g
    whole = cs.Function("whole", [x], [g, cs.jacobian(g, x), term.cost, cs.gradient(term.cost, x)])
    staged = constraint_jacobian(nlp)
    with_f = objective_constraint_jacobian(nlp, x, term.cost)
    ref_sparsity = cs.jacobian(g, x).sparsity()
    assert ref_sparsity.is_subset(staged.sparsity_out(1))
    rng = np.random.default_rng(2)
    for _ in range(3):
        x0 = rng.uniform(-1.0, 1.0, x.shape[0])
        g_ref, jac_ref, f_ref, grad_ref = (np.asarray(cs.densify(v)) for v in whole(x0))
        g_val, jac = (np.asarray(cs.densify(v)) for v in staged(x0, []))
        assert np.array_equal(g_val, g_ref)
        assert np.abs(jac - jac_ref).max() <= 1e-12 * np.abs(jac_ref).max()
        f_val, grad, g_val2, jac2 = (np.asarray(cs.densify(v)) for v in with_f(x0, []))
        assert f_val == pytest.approx(f_ref, rel=1e-12)
        assert np.abs(grad - grad_ref).max() <= 1e-12 * max(np.abs(grad_ref).max(), 1e-300)
        assert np.array_equal(g_val2, g_val) and np.array_equal(jac2, jac)
