"""The solvers: warm starts, IPOPT with the pinv polytope, the active-set SQP, g_F on its cone."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.oracles import lp_radius

from rfp_sim.planners import plan
from rfp_sim.planners.objectives.ball_rows import active_columns
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.polytope.cone import Cone


def test_warm_start_reproduces_the_plan(lwr):
    first = plan(lwr, "gA", intervals=6, integrator="euler")
    again = plan(lwr, "gA", intervals=6, integrator="euler", warm_start=first)
    assert again.meta.iterations < first.meta.iterations
    assert again.meta.objective_value == pytest.approx(first.meta.objective_value,
                                                          rel=1e-6)


def test_ge_with_pinv_converges(lwr):
    traj = plan(lwr, "gE", intervals=6, polytope="pinv")
    assert traj.meta.success and traj.meta.polytope == "pinv"


def _assert_plan_feasible(robot: Robot, traj: Trajectory) -> None:
    """The plan meets its constraints, re-evaluated with Pinocchio (the NLP used CasADi)."""
    meta, lim = traj.meta, robot.limits
    h = np.diff(traj.t)
    np.testing.assert_allclose(robot.ee_position(traj.q[0]), meta.task.p_start_m, atol=1e-7)
    np.testing.assert_allclose(robot.ee_position(traj.q[-1]), meta.task.p_end_m, atol=1e-7)
    np.testing.assert_allclose(traj.v[[0, -1]], 0.0, atol=1e-9)
    board = robot.whiteboard
    for q in traj.q:
        assert abs(np.dot(board.normal, robot.ee_position(q) - board.center)) < 1e-6
    for k in range(len(traj.tau)):
        accel = (traj.v[k + 1] - traj.v[k]) / h[k]
        np.testing.assert_allclose(robot.inverse_dynamics(traj.q[k], traj.v[k], accel),
                                   traj.tau[k], atol=1e-6)
        step = (traj.v[k] + traj.v[k + 1]) / 2 if meta.integrator == "trapezoidal" else traj.v[k]
        np.testing.assert_allclose(traj.q[k + 1] - traj.q[k], h[k] * step, atol=1e-8)
    assert np.all(traj.tau <= lim.tau_max + 1e-7) and np.all(traj.tau >= lim.tau_min - 1e-7)
    assert np.all(np.abs(traj.v) <= lim.v_max + 1e-7)
    assert np.all(traj.q <= lim.q_max + 1e-7) and np.all(traj.q >= lim.q_min - 1e-7)


def _objective_value(robot: Robot, traj: Trajectory, objective: str) -> float:
    """g_A, g_B,sym or g_E of a plan, computed from its arrays (g_E by an LP per node)."""
    if objective == "gA":
        return float(np.sum(traj.tau**2))
    lim = robot.limits
    tau = np.vstack([traj.tau, [robot.gravity_torques(traj.q[-1])]])  # node torques (M, n)
    if objective == "gB_sym":
        rho2 = (0.5 * (lim.tau_max - lim.tau_min)) ** 2
        return float(np.sum((lim.tau_max - tau) * (tau - lim.tau_min) / rho2))
    cols = list(active_columns(robot))
    return sum(lp_radius(robot.ee_jacobian(q)[:, cols], t[cols], lim.tau_min[cols],
                         lim.tau_max[cols]) for q, t in zip(traj.q, tau, strict=True))


@pytest.mark.parametrize("objective", ["gA", "gB_sym", "gE"])
def test_sqp_converges(lwr, objective):
    """Active set (sqpmethod + daqp, convexified exact Hessian — the default of ``--solver
    sqp``) converges; its plan is feasible and its objective is what it reports, both by an
    independent evaluation. SQP and IPOPT may end in different local optima from the same
    guess, so the values are only required to be of the same quality (within 2 %)."""
    traj = plan(lwr, objective, intervals=4, solver="sqp", max_iter=3000)
    assert traj.meta.success and traj.meta.hessian == "exact"
    _assert_plan_feasible(lwr, traj)
    value = traj.meta.objective_value
    assert value == pytest.approx(_objective_value(lwr, traj, objective), rel=1e-6)
    ipopt = plan(lwr, objective, intervals=4).meta.objective_value
    worse = (value - ipopt) if objective == "gA" else (ipopt - value)  # gA is minimised
    assert worse <= 0.02 * abs(ipopt)


def _assert_one_sided_torques_within_limits(robot: Robot, traj: Trajectory) -> None:
    """The motion's torque just before each node and mid-interval, by Pinocchio's inverse
    dynamics of the piecewise-quadratic q (constant a_k = (v_{k+1} − v_k)/h per interval)."""
    lim, h = robot.limits, np.diff(traj.t)
    accel = np.diff(traj.v, axis=0) / h[:, None]  # (N, n)
    torques = []
    for k in range(len(h)):
        half = 0.5 * h[k]
        torques.append(robot.inverse_dynamics(traj.q[k + 1], traj.v[k + 1], accel[k]))  # before
        torques.append(robot.inverse_dynamics(traj.q[k] + half * traj.v[k]
                                              + 0.5 * half**2 * accel[k],
                                              traj.v[k] + half * accel[k], accel[k]))  # middle
    torques_nm = np.array(torques)  # (2N, n)
    assert np.all(torques_nm <= lim.tau_max + 1e-6) and np.all(torques_nm >= lim.tau_min - 1e-6)


def test_sqp_converges_on_the_default_transcription_at_n6(lwr):
    """g_A at N = 6, trapezoidal with the one-sided torque rows (the default): a fixed
    inertia-correcting δ stalled here (flat self-motion directions). The regularised step
    (δ ≥ c‖∇L‖) converges to a feasible plan — checked with Pinocchio, not the solver's
    report — whose Σ τᵀτ is IPOPT's on the same problem."""
    traj = plan(lwr, "gA", intervals=6, solver="sqp")
    assert traj.meta.success and traj.meta.integrator == "trapezoidal"
    _assert_plan_feasible(lwr, traj)
    _assert_one_sided_torques_within_limits(lwr, traj)
    value = _objective_value(lwr, traj, "gA")
    assert traj.meta.objective_value == pytest.approx(value, rel=1e-6)
    ipopt = plan(lwr, "gA", intervals=6)
    _assert_one_sided_torques_within_limits(lwr, ipopt)
    assert value == pytest.approx(_objective_value(lwr, ipopt, "gA"), rel=1e-5)


def test_sqp_limited_memory_converges(lwr):
    """The paper's setting, damped BFGS (10 pairs) in the SQP, converges for g_A."""
    traj = plan(lwr, "gA", intervals=4, solver="sqp", hessian="limited-memory", max_iter=3000)
    assert traj.meta.success and traj.meta.hessian == "limited-memory"
    _assert_plan_feasible(lwr, traj)


def test_gf_converges_and_beats_ge_on_its_cone(lwr):
    """g_F maximises the cone ∩ residual-polytope volume: larger than g_E's on that cone."""
    from rfp_sim.plan.margins import node_torques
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
