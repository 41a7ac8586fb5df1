"""`rfp-sim plan` / `rfp-sim margins` end to end, failure modes, and the derivative pieces of
the polytope objectives checked against independent computations."""

from __future__ import annotations

import json

import casadi as cs
import numpy as np
import pytest

from planners import plan
from planners.ball_rows import active_columns
from planners.baseline import pipeline_radius
from planners.initial_guess import IkSolver
from planners.objectives_volume import VolumeCallback
from planners.problem import ProblemError, Task
from rfp_sim.cli import main
from rfp_sim.polytope import largest_ball, largest_ball_lp
from rfp_sim.polytope.cone import Cone
from rfp_sim.polytope.symbolic_rows import pinv_rows, squared_norms
from rfp_sim.robot import Robot
from rfp_sim.trajectory import Trajectory


@pytest.fixture(scope="module")
def lwr() -> Robot:
    return Robot.load("kuka_lwr4")


def test_plan_and_margins_cli(tmp_path, capsys):
    out = tmp_path / "ge.npz"
    assert main(["plan", "--objective", "gE", "--intervals", "6", "--out", str(out), "--json"]) == 0
    meta = json.loads(capsys.readouterr().out)
    assert meta["objective"] == "gE" and meta["status"] == "Solve_Succeeded"
    traj = Trajectory.load(out)
    assert traj.num_nodes == 7 and traj.meta.polytope == "exact"
    assert main(["margins", str(out), "--json"]) == 0
    margins = json.loads(capsys.readouterr().out)
    assert len(margins["margin_n"]) == 7
    assert sum(margins["margin_n"]) == pytest.approx(meta["objective_value"], rel=1e-6)


def test_trapezoidal_cli_plan_is_its_own_motion(tmp_path, capsys):
    """--integrator trapezoidal: q_{k+1} − q_k = h (v_k + v_{k+1})/2 at every node; the
    smoothing term leaves the reported objective equal to the sum of the margins."""
    out = tmp_path / "ge.npz"
    assert main(["plan", "--objective", "gE", "--intervals", "6", "--integrator", "trapezoidal",
                 "--smoothing", "0.1", "--out", str(out), "--json"]) == 0
    meta = json.loads(capsys.readouterr().out)
    assert meta["integrator"] == "trapezoidal" and meta["smoothing"] == 0.1
    traj = Trajectory.load(out)
    h = np.diff(traj.t)[:, None]
    np.testing.assert_allclose(np.diff(traj.q, axis=0), h * (traj.v[1:] + traj.v[:-1]) / 2,
                               atol=1e-8)
    assert main(["margins", str(out), "--json"]) == 0
    margins = json.loads(capsys.readouterr().out)
    assert sum(margins["margin_n"]) == pytest.approx(meta["objective_value"], rel=1e-6)
    assert main(["plan", "--objective", "gA", "--integrator", "rk4", "--out", str(out)]) == 2
    assert "argument --integrator: invalid choice: 'rk4'" in capsys.readouterr().err


@pytest.mark.parametrize("args", [
    ["--board-half-size", "2", "1", "--end", "1.9", "0"],  # p_F out of reach
    ["--board-center", "2.5", "0", "0.45"],  # the whole rectangle out of reach
    ["--torque-scale", "0.05"],  # torque bounds that cannot hold the arm against gravity
    ["--velocity-scale", "0.02"],  # velocity bounds too tight for the stroke in 1 s
])
def test_infeasible_requests_exit_nonzero_and_write_nothing(tmp_path, capsys, args):
    out = tmp_path / "never.npz"
    assert main(["plan", "--objective", "gA", "--intervals", "6", "--out", str(out), *args]) != 0
    err = capsys.readouterr().err
    assert "status" in err and "Infeasible" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_keep_failed_writes_a_marked_trajectory(tmp_path):
    out = tmp_path / "failed.npz"
    code = main(["plan", "--objective", "gA", "--intervals", "4", "--torque-scale", "0.05",
                 "--keep-failed", "--out", str(out)])
    assert code != 0 and Trajectory.load(out).failed


def test_endpoint_outside_the_rectangle_is_refused():
    with pytest.raises(ProblemError, match="outside the whiteboard"):
        Task(start_st_m=(0.5, 0.0))


@pytest.mark.parametrize("robot_name", ["kuka_lwr4", "kuka_iiwa14"])
@pytest.mark.parametrize("payload", [0.0, 2.0])
def test_default_targets_are_reachable(robot_name, payload):
    robot = Robot.load(robot_name, payload=payload)
    ik = IkSolver(robot)
    task = Task(robot.whiteboard)
    for p in (task.p_start_m, task.p_end_m):
        np.testing.assert_allclose(robot.ee_position(ik(p)), p, atol=1e-9)


def test_warm_start_reproduces_the_plan(lwr):
    first = plan(lwr, "gA", intervals=6)
    again = plan(lwr, "gA", intervals=6, warm_start=first)
    assert again.meta.iterations < first.meta.iterations
    assert again.meta.objective_value == pytest.approx(first.meta.objective_value,
                                                          rel=1e-6)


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


def test_verbose_progress_reports_the_papers_objective(tmp_path, capsys):
    """One line per iteration; the last objective is the reported value (Σ radii [N])."""
    out = tmp_path / "ge.npz"
    assert main(["plan", "--objective", "gE", "--intervals", "6", "--verbose", "--json",
                 "--out", str(out)]) == 0
    captured = capsys.readouterr()
    meta = json.loads(captured.out)
    rows = [line.split() for line in captured.err.splitlines() if line.startswith("plan gE:")]
    assert rows[0][2:] == ["iter", "objective", "infeasibility"]
    iterations = [int(r[2]) for r in rows[1:]]
    assert iterations == list(range(len(iterations))) and iterations[-1] == meta["iterations"]
    assert float(rows[-1][3]) == pytest.approx(meta["objective_value"], rel=1e-6)
