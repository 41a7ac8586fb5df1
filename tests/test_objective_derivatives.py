"""The derivative pieces of the polytope objectives against independent computations: the symbolic
pinv rows against the LP radius, the volume callback's gradient and Hessian against finite
differences."""

from __future__ import annotations

import casadi as cs
import numpy as np
import pytest

from rfp_sim.planners.objectives.ball_rows import active_columns
from rfp_sim.planners.objectives.node_volume import NodeRows
from rfp_sim.planners.objectives.paper_baseline import pipeline_radius
from rfp_sim.planners.objectives.volume import VolumeCallback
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
    volumes node by node — the V-rep pipeline (hull of the vertices ∩ cone) at three interior
    states and, for a fourth node with τ at a limit (no interior apex: the Chebyshev LP's
    point), the numeric H-rep's volume: the value is their sum, the gradient their central
    differences, and the Hessian block diagonal with each block the single-node callback's
    (itself checked against differences of the gradient with fresh qhull calls above)."""
    from rfp_sim.planners.objectives.paper_baseline import pipeline_volume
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

    def numeric(zk: np.ndarray, k: int) -> float:  # the numeric H-rep ∩ cone (any τ)
        A, b = residual_halfspaces(lwr.ee_jacobian(zk[:7]), zk[7:], lim.tau_min, lim.tau_max,
                                   method)
        cone_A, cone_b = cones[k].halfspaces()
        return HPolytope(np.vstack([A, cone_A]), np.concatenate([b, cone_b])).volume()

    reference = [pipeline, pipeline, pipeline, numeric]  # node 3: no V-rep at a limit
    rel = 1e-9 if method == "exact" else 1e-4  # pinv: |D| smoothed (symbolic_rows.ABS_RTOL)
    assert numeric(nodes[3], 3) > 0.0
    assert float(cb(z0)) == pytest.approx(sum(reference[k](nodes[k], k) for k in range(4)),
                                          rel=rel)
    fd_grad = np.zeros(56)
    for i in range(56):
        k, j = divmod(i, 14)
        h = 1e-6 * (1.0 + abs(z0[i]))
        up, down = nodes[k].copy(), nodes[k].copy()
        up[j] += h
        down[j] -= h
        fd_grad[i] = (reference[k](up, k) - reference[k](down, k)) / (2 * h)
    assert np.abs(grad.ravel() - fd_grad).max() <= 10 * rel * np.abs(fd_grad).max()
    for k in range(4):
        span = slice(14 * k, 14 * (k + 1))
        _, derivatives = _node_volume(lwr, method, cones[k])
        block = np.asarray(derivatives(nodes[k])[1])
        assert np.abs(hess[span, span] - block).max() <= 1e-9 * max(np.abs(block).max(), 1.0)
        assert not np.delete(hess[span], np.arange(14 * k, 14 * (k + 1)), axis=1).any()


@pytest.mark.parametrize(("objective", "integrator"), [("gA", "trapezoidal"), ("gE", "euler")])
def test_stage_hessian_equals_casadis_hessian_of_the_whole_graph(lwr, objective, integrator):
    """The constraints' Hessian assembled call by call = cs.hessian of λᵀg at random points."""
    from rfp_sim.planners.api import planning_problem
    from rfp_sim.planners.derivatives.stage_hessian import constraint_hessian
    from rfp_sim.planners.objectives.build import build_objective
    from rfp_sim.planners.transcription import transcribe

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
    from rfp_sim.planners.api import planning_problem
    from rfp_sim.planners.derivatives.stage_jacobian import (
        constraint_jacobian,
        objective_constraint_jacobian,
    )
    from rfp_sim.planners.objectives.build import build_objective
    from rfp_sim.planners.transcription import transcribe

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


def test_pinv_volume_where_two_jacobian_columns_are_parallel(lwr):
    """The default board path's first pose has q_3 = q_5 = 0 up to rounding, so J_1 ∥ J_3:
    that pair's pinv rows have a ≈ 0 and b = ±1e-16. Such a row is void, not a violated one
    (it once made the node's set count as empty, volume 0): the callback's volume at the two
    first nodes of that guess equals the V-rep pipeline's."""
    from rfp_sim.planners.api import planning_problem
    from rfp_sim.planners.initial_guess import board_path_guess
    from rfp_sim.planners.objectives.paper_baseline import pipeline_volume

    _, problem = planning_problem(lwr, "gE", intervals=3)  # the default seed (not pinv g_F's)
    guess = board_path_guess(lwr, problem)
    lim = lwr.limits
    q_sym, tau_sym = cs.SX.sym("q", 7), cs.SX.sym("tau", 7)
    rows = NodeRows.from_expressions(cs.vertcat(q_sym, tau_sym), *residual_rows(
        "pinv", lwr.casadi.ee_jacobian(q_sym), tau_sym, lim.tau_min, lim.tau_max,
        active_columns(lwr)))
    cone = Cone.from_angle(0.0, 30.0)
    qs, taus = guess["q"].T[:2], guess["tau"].T[:2]
    J0 = lwr.ee_jacobian(qs[0])
    assert np.linalg.norm(np.cross(J0[:, 0], J0[:, 2])) < 1e-12 * np.linalg.norm(J0) ** 2
    cb = VolumeCallback("v", rows, [cone, cone], {})
    value = float(cb(np.concatenate([np.concatenate([q, t]) for q, t in zip(qs, taus,
                                                                            strict=True)])))
    reference = sum(pipeline_volume(lwr.ee_jacobian(q), t, lim.tau_min, lim.tau_max, "pinv",
                                    cone) for q, t in zip(qs, taus, strict=True))
    assert value == pytest.approx(reference, rel=1e-4)  # pinv: |D| smoothed (ABS_RTOL)


def test_one_sided_gf_counts_both_sides_of_every_node(lwr):
    """g_F with one_sided=True at an arbitrary x: −cost = ½ Σ_k [V(q_k, τ̄_k) + V(q_k, τ⁻_k)],
    with the numeric H-rep volumes at the node torque (τ_k, g(q_M) at the end) and at the
    torque just before the node (g(q_1), then ID(q_k, v_k, a_{k−1})) from the robot's own
    dynamics."""
    from rfp_sim.planners.api import planning_problem
    from rfp_sim.planners.initial_guess import board_path_guess
    from rfp_sim.planners.objectives.build import build_objective
    from rfp_sim.planners.transcription import transcribe
    from rfp_sim.polytope import HPolytope, residual_halfspaces

    _, problem = planning_problem(lwr, "gF", intervals=3, one_sided=True,
                                  cone_direction_deg=45.0)
    nlp, var = transcribe(problem, lwr)
    term = build_objective(nlp, var)
    guess = board_path_guess(lwr, problem)
    rng = np.random.default_rng(4)
    guess["v"][:, 1:-1] += rng.normal(scale=0.05, size=guess["v"][:, 1:-1].shape)
    guess["tau"] += rng.normal(scale=2.0, size=guess["tau"].shape)
    x_mx = cs.MX.sym("x", nlp.x.shape[0])
    value = -float(cs.Function("f", [x_mx], [term.mx_cost(x_mx)])(nlp.pack(guess)))
    lim, h = lwr.limits, problem.step_s
    cone_A, cone_b = Cone.from_angle(45.0, 30.0).halfspaces()

    def volume(q: np.ndarray, tau: np.ndarray) -> float:
        A, b = residual_halfspaces(lwr.ee_jacobian(q), tau, lim.tau_min, lim.tau_max, "exact")
        return HPolytope(np.vstack([A, cone_A]), np.concatenate([b, cone_b])).volume()

    q, v, tau = guess["q"].T, guess["v"].T, guess["tau"].T  # (M, n), (M, n), (M−1, n)
    M = len(q)
    node = [tau[k] for k in range(M - 1)] + [lwr.gravity_torques(q[-1])]
    before = [lwr.gravity_torques(q[0])] + [
        lwr.inverse_dynamics(q[k], v[k], (v[k] - v[k - 1]) / h) for k in range(1, M)]
    reference = 0.5 * sum(volume(q[k], node[k]) + volume(q[k], before[k]) for k in range(M))
    assert value == pytest.approx(reference, rel=1e-9)


def test_paper_baseline_plans_gf_in_the_cone_of_its_vectors(lwr):
    """The finite-difference baseline's g_F term is −Σ_k V(P_k ∩ C(t_k)) with C(t_k) the
    problem's own cone: built from its vectors when given (here a downward push), not from
    its angle. Reference: the V-rep hull ∩ an independently built downward cone at each node
    of the board-path guess; the front cone gives a different sum, so the test tells the two
    apart."""
    from rfp_sim.planners.api import planning_problem
    from rfp_sim.planners.initial_guess import board_path_guess
    from rfp_sim.planners.objectives.paper_baseline import build_paper_objective, pipeline_volume
    from rfp_sim.planners.transcription import torque_limits, transcribe

    _, problem = planning_problem(lwr, "gF", intervals=3, polytope="pinv", baseline="paper",
                                  cone_vectors=(0.0, 0.0, -1.0))
    nlp, var = transcribe(problem, lwr)
    term = build_paper_objective(nlp, var)
    guess = board_path_guess(lwr, problem)
    x_mx = cs.MX.sym("x", nlp.x.shape[0])
    value = -float(cs.Function("f", [x_mx], [term.mx_cost(x_mx)])(nlp.pack(guess)))
    lo, hi = torque_limits(problem, lwr)
    qs = guess["q"].T  # (M, n)
    taus = np.vstack([guess["tau"].T, lwr.gravity_torques(qs[-1])])  # τ̄_M = g(q_M)

    def total(cone: Cone) -> float:
        return sum(pipeline_volume(lwr.ee_jacobian(q), t, lo, hi, "pinv", cone)
                   for q, t in zip(qs, taus, strict=True))

    down = total(Cone.from_vector(np.array([0.0, 0.0, -1.0]), 30.0, 8))
    front = total(Cone.from_angle(0.0, 30.0, 8))
    assert value == pytest.approx(down, rel=1e-9)  # same arithmetic, summed in another order
    assert abs(down - front) > 0.05 * max(down, front)
