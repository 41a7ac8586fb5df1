r"""g_D and g_E (eqs. 17–18): Σ of largest-ball radii, exact derivatives by an epigraph.

One extra variable :math:`s_k \ge 0` per node k = 1..M bounds the radius of node k's
polytope from below through the rows of :mod:`rfp_sim.polytope.symbolic_rows`:

.. math::

    \max_{\xi, s} \sum_{k=1}^M s_k \quad \text{s.t.} \quad
    s_k \sqrt{\lVert a_{k,r} \rVert^2 + \epsilon^2} \le b_{k,r} \quad \forall r, \qquad
    s_k \ge 0

At an optimum every :math:`s_k` equals :math:`\min_r b_{k,r} / \lVert a_{k,r} \rVert` (up to
the ε = :data:`NORM_EPS` smoothing, relative ε²/2‖a‖² < 1e-10 on binding rows), the radius [N] of
:mod:`rfp_sim.polytope.ball`: smooth, exact, no min() inside the objective. g_D uses the force
polytope P(q_k) (τ = 0), g_E the residual force polytope P'(q_k, τ̄_k) — with one-sided
margins (:attr:`~rfp_sim.planners.problem.PlanningProblem.one_sided_margins`) s_k is bounded by the
rows of both sides of node k, so it is the smaller of the motion's margins there. s_k ≥ 0
loses nothing: a feasible plan keeps τ̄_k within its limits, so every radius is ≥ 0.

Rows are divided by :math:`\tau_{ref}` (the largest torque limit) so that their values are
O(1) for the solver; this changes no solution.
"""

from __future__ import annotations

import casadi as cs
import numpy as np

from rfp_sim.plan.margins import stack_node_torques
from rfp_sim.planners.objectives.ball_rows import active_columns
from rfp_sim.planners.objectives.term import ObjectiveTerm
from rfp_sim.planners.transcription import TrajectoryVariables, Transcription, torque_limits
from rfp_sim.polytope import largest_ball
from rfp_sim.polytope.symbolic_rows import residual_rows, squared_norms

#: Smoothing of the row norms, ‖a‖ ≈ √(‖a‖² + ε²) ≥ ‖a‖ (conservative) [m, or m⁴ for pinv].
NORM_EPS = 1e-6


def _ball_term(nlp: Transcription, var: TrajectoryVariables, residual: bool) -> ObjectiveTerm:
    problem, robot = nlp.problem, nlp.robot
    tau_min, tau_max = torque_limits(problem, robot)
    columns = active_columns(robot)
    M = problem.num_points
    tau_ref = float(np.max(np.maximum(np.abs(tau_min), np.abs(tau_max))))
    radius = nlp.add_variable("ball_radius", (1, M), 0.0, np.inf)
    # one node function of (q, τ, s), and one of (q, v, a, s) with τ = ID(q, v, a) inside for
    # the torques that are not variables (g(q_M); just before each node), called at every
    # node with arguments affine in x: their derivatives are built once for all nodes
    # (planners.derivatives.stage_jacobian, planners.derivatives.stage_hessian)
    q_s, v_s, a_s = (cs.SX.sym(name, robot.nq) for name in ("q", "v", "a"))
    tau_s, s_s = cs.SX.sym("tau", robot.nq), cs.SX.sym("s")

    def rows_of(tau: cs.SX) -> cs.SX:
        A, b = residual_rows(problem.polytope, robot.casadi.ee_jacobian(q_s), tau, tau_min,
                             tau_max, columns)
        return (s_s * cs.sqrt(squared_norms(A) + NORM_EPS**2) - b) / tau_ref

    zero = np.zeros(robot.nq)
    if not residual:
        rows = cs.Function("ball_rows", [q_s, s_s], [rows_of(cs.SX.zeros(robot.nq))])
        for k in range(M):
            nlp.add_call(f"ball_{k}_0", rows, (var.q[:, k], radius[0, k]), -np.inf, 0.0)
    else:
        rows = cs.Function("ball_rows", [q_s, tau_s, s_s], [rows_of(tau_s)])
        rows_dyn = cs.Function("ball_rows_dynamics", [q_s, v_s, a_s, s_s], [
            rows_of(robot.casadi.inverse_dynamics(q_s, v_s, a_s))])
        q, v, h = var.q, var.v, problem.step_s
        for k in range(M):
            if k < M - 1:  # τ_k, a variable
                nlp.add_call(f"ball_{k}_0", rows, (q[:, k], var.tau[:, k], radius[0, k]),
                             -np.inf, 0.0)
            else:  # g(q_M) = ID(q_M, 0, 0)
                nlp.add_call(f"ball_{k}_0", rows_dyn, (q[:, k], zero, zero, radius[0, k]),
                             -np.inf, 0.0)
            if var.before_tau is not None:  # g(q_1), then ID(q_k, v_k, a_{k−1})
                v_k, a_k = (zero, zero) if k == 0 else (v[:, k], (v[:, k] - v[:, k - 1]) / h)
                nlp.add_call(f"ball_{k}_1", rows_dyn, (q[:, k], v_k, a_k, radius[0, k]),
                             -np.inf, 0.0)

    def initial(guess: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        q = guess["q"].T  # (M, n)
        node_tau = stack_node_torques(guess["tau"].T, q[-1], robot)
        jac = robot.ee_jacobians(q)  # (M, m, n)
        r = largest_ball(jac, node_tau if residual else None, tau_min, tau_max,
                         problem.polytope).radius_n
        if residual and var.before_tau is not None:  # the smaller of both sides
            acc = np.diff(guess["v"].T, axis=0) / problem.step_s  # (M-1, n)
            before = np.vstack([robot.gravity_torques(q[0])] + [
                robot.inverse_dynamics(q[k], guess["v"][:, k], acc[k - 1])
                for k in range(1, len(q))])
            r = np.minimum(r, largest_ball(jac, before, tau_min, tau_max,
                                           problem.polytope).radius_n)
        return {"ball_radius": np.clip(np.nan_to_num(r, nan=0.0, posinf=0.0), 0.0, None)
                [None, :]}

    value = cs.sum2(radius)
    return ObjectiveTerm(cost=-value, value=value, sense="max", initial=initial, interior=0.99)


def g_d(nlp: Transcription, var: TrajectoryVariables) -> ObjectiveTerm:
    """Σ_k B_r(P(q_k)) [N]: largest ball of the force polytope (eq. 17)."""
    return _ball_term(nlp, var, residual=False)


def g_e(nlp: Transcription, var: TrajectoryVariables) -> ObjectiveTerm:
    """Σ_k B_r(P'(q_k, τ̄_k)) [N]: largest ball of the residual force polytope (eq. 18)."""
    return _ball_term(nlp, var, residual=True)
