"""g_F converges from hard cones of the benchmark's direction grid (the pinv zonotope with the
2 kg payload, which stalled before the volume's Hessian was taken in the node variables), and
the plan is a first-order (KKT) point of the problem, checked independently of the planner's
derivatives: the volume's gradient by central differences of the volume of the planner's rows
(:mod:`rfp_sim.polytope.symbolic_rows`, evaluated numerically) ∩ the cone as the convex hull of
its vertices (:meth:`HPolytope.volume`: none of the callback's incidence, area formulas or
differences), the constraints' Jacobian from CasADi, and multipliers of the right sign on the
constraints within ``ACTIVE_TOL`` of a bound from a bounded least-squares fit."""

from __future__ import annotations

import casadi as cs
import numpy as np
import pytest
from scipy.optimize import lsq_linear

from rfp_sim.planners import plan
from rfp_sim.planners.api import planning_problem
from rfp_sim.planners.initial_guess import warm_start_guess
from rfp_sim.planners.objectives.ball_rows import active_columns
from rfp_sim.planners.transcription import torque_limits, transcribe
from rfp_sim.polytope import HPolytope
from rfp_sim.polytope.symbolic_rows import residual_rows

#: Distance to a bound, relative to 1 + |bound|, within which a constraint counts as active
#: (IPOPT ends at an interior point: a bound with a small multiplier keeps a slack ~ μ/λ).
ACTIVE_TOL = 1e-3


def _volume_gradient(robot, problem, nlp, x: np.ndarray) -> np.ndarray:
    """∇_x Σ_k vol(P'(q_k, τ̄_k) ∩ C_k) by central differences, node by node."""
    tau_min, tau_max = torque_limits(problem, robot)
    q_sym, tau_sym = cs.SX.sym("q", robot.nq), cs.SX.sym("tau", robot.nq)
    rows = cs.Function("rows", [q_sym, tau_sym], list(residual_rows(
        problem.polytope, robot.casadi.ee_jacobian(q_sym), tau_sym, tau_min, tau_max,
        active_columns(robot))))
    cones = [HPolytope(*c.halfspaces()) for c in problem.cone.cones(problem.num_points)]

    def node_volumes(blocks: dict, nodes: np.ndarray) -> np.ndarray:
        q = blocks["q"].T  # (M, n)
        tau = np.vstack([blocks["tau"].T, robot.gravity_torques(q[-1])])  # τ̄_M = g(q_M)
        volumes = []
        for k in nodes:
            A, b = (np.asarray(r) for r in rows(q[k], tau[k]))
            volumes.append(HPolytope(A, b.ravel()).intersect(cones[k]).volume())
        return np.array(volumes)

    base = nlp.unpack(x)
    grad = np.zeros(len(x))
    for i in range(len(x)):
        h = 1e-6 * (1.0 + abs(x[i]))
        plus, minus = x.copy(), x.copy()
        plus[i] += h
        minus[i] -= h
        up, down = nlp.unpack(plus), nlp.unpack(minus)
        nodes = np.flatnonzero(np.any(up["q"] != base["q"], axis=0))  # a q_k moved
        nodes = np.union1d(nodes, np.flatnonzero(np.any(up["tau"] != base["tau"], axis=0)))
        if len(nodes):
            grad[i] = np.sum(node_volumes(up, nodes) - node_volumes(down, nodes)) / (2 * h)
    return grad


def kkt_residual(robot, problem, traj) -> float:
    """min over sign-feasible multipliers of ‖∇f + J_gᵀλ_g + λ_x‖∞ / ‖∇f‖∞ at the plan, for
    the minimised f = −Σ V (unscaled)."""
    nlp, _ = transcribe(problem, robot)
    x = nlp.pack(warm_start_guess(robot, problem, traj))
    grad_f = -_volume_gradient(robot, problem, nlp, x)
    g = np.asarray(cs.Function("g", [nlp.x], [nlp.g])(x)).ravel()
    jac = np.asarray(cs.Function("jac_g", [nlp.x], [cs.jacobian(nlp.g, nlp.x)])(x))
    rows, lower, upper = [], [], []
    for values, lb, ub, gradients in ((g, nlp.lbg, nlp.ubg, jac), (x, nlp.lbx, nlp.ubx,
                                                                  np.eye(len(x)))):
        equal = lb == ub
        at_ub = ~equal & (ub - values <= ACTIVE_TOL * (1.0 + np.abs(ub)))
        at_lb = ~equal & (values - lb <= ACTIVE_TOL * (1.0 + np.abs(lb)))
        for mask, lo, hi in ((equal, -np.inf, np.inf), (at_ub, 0.0, np.inf),
                             (at_lb, -np.inf, 0.0)):
            rows.append(gradients[mask])
            lower += [lo] * int(mask.sum())
            upper += [hi] * int(mask.sum())
    active = np.vstack(rows)  # (A, n)
    fit = lsq_linear(active.T, -grad_f, bounds=(lower, upper))
    return float(np.abs(grad_f + active.T @ fit.x).max() / np.abs(grad_f).max())


@pytest.mark.parametrize("direction_deg", [0.0, 135.0])
def test_gf_pinv_with_payload_converges_to_a_kkt_point(lwr_payload, direction_deg):
    options = {"intervals": 10, "polytope": "pinv", "one_sided": False,
               "cone_direction_deg": direction_deg}
    traj = plan(lwr_payload, "gF", **options)
    assert traj.meta.success and traj.meta.attempts == 1, traj.meta.status
    _, problem = planning_problem(lwr_payload, "gF", **options)
    assert kkt_residual(lwr_payload, problem, traj) <= 1e-5


def test_gf_first_start_stops_at_its_cap_then_starts_from_the_ga_plan(monkeypatch, lwr):
    """A first start stopped at GF_FIRST_START_MAX_ITER is followed by the second start from
    the g_A plan, whose iterations are counted on top; the plan records the problem's own
    max_iter."""
    import rfp_sim.planners.solve.single as solve_module

    monkeypatch.setattr(solve_module, "GF_FIRST_START_MAX_ITER", 3)
    options = {"intervals": 4, "one_sided": False}
    traj = plan(lwr, "gF", **options)
    assert traj.meta.success and traj.meta.attempts == 2 and traj.meta.max_iter == 500
    start = plan(lwr, "gA", **options)
    second = plan(lwr, "gF", warm_start=start, **options)
    assert traj.meta.iterations == 3 + second.meta.iterations
    assert np.allclose(traj.q, second.q)


def test_gf_restarts_from_the_ge_plan_when_the_ga_start_fails(monkeypatch, lwr):
    """If the start from the g_A plan fails as well, the solve restarts from the g_E plan;
    every failed attempt's iterations are counted and the plan is the g_E-started one."""
    import rfp_sim.planners.solve.single as solve_module
    from rfp_sim.errors import PlanningFailed

    real = solve_module._solve_once
    monkeypatch.setattr(solve_module, "GF_FIRST_START_MAX_ITER", 3)

    def ga_start_fails(problem, robot, *, warm_start=None, **kw):
        if warm_start is not None and warm_start.meta.objective == "gA":
            raise PlanningFailed("the g_A start fails here",
                                 stats={"attempts": 1, "iterations": 7, "solve_time_s": 0.0})
        return real(problem, robot, warm_start=warm_start, **kw)

    monkeypatch.setattr(solve_module, "_solve_once", ga_start_fails)
    options = {"intervals": 4, "one_sided": False}
    traj = plan(lwr, "gF", **options)
    assert traj.meta.success and traj.meta.attempts == 3
    monkeypatch.setattr(solve_module, "_solve_once", real)
    from_ge = plan(lwr, "gF", warm_start=plan(lwr, "gE", **options), **options)
    assert traj.meta.iterations == 3 + 7 + from_ge.meta.iterations
    assert np.allclose(traj.q, from_ge.q)


def test_pinv_gf_starts_off_the_zonotope_kink(lwr):
    """The board-path guess of the default seed has J_1 ∥ J_3 at its first node (a kink of the
    pinv volume); the pinv g_F guess has no two parallel active columns at any node and still
    puts the EE on p_I and p_F."""
    from rfp_sim.planners.initial_guess import board_path_guess

    def smallest_sine(q: np.ndarray) -> float:
        J = lwr.ee_jacobian(q)[:, list(active_columns(lwr))]
        unit = J / np.linalg.norm(J, axis=0)
        return min(float(np.linalg.norm(np.cross(unit[:, i], unit[:, j])))
                   for i in range(unit.shape[1]) for j in range(i + 1, unit.shape[1]))

    _, default = planning_problem(lwr, "gF", intervals=6, polytope="exact")
    _, pinv = planning_problem(lwr, "gF", intervals=6, polytope="pinv")
    assert smallest_sine(board_path_guess(lwr, default)["q"][:, 0]) < 1e-9
    q = board_path_guess(lwr, pinv)["q"]
    assert min(smallest_sine(qk) for qk in q.T) > 1e-4
    for node, target in ((0, pinv.task.p_start_m), (-1, pinv.task.p_end_m)):
        assert np.linalg.norm(lwr.ee_position(q[:, node]) - target) < 1e-8
