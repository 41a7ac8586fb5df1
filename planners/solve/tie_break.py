r"""The smoothing tie-break, solved second: the smoothest plan that keeps the objective's gain.

A weighted sum :math:`f + w \sum_k h \lVert a_k \rVert^2` lets the penalty decide how much of
the objective is given up, and that share depends on the objective (g_C's ~1e-7 is drowned by
any weight; g_B as written trades most of its gain away). The tie-break is therefore
lexicographic. With f the minimised cost (−value for a maximised objective) and ε the
problem's ``smoothing``:

1. solve the problem without it: :math:`x^*`, :math:`f^* = f(x^*)`;
2. solve g_A on the same problem (the minimum-torque plan :math:`x_A`); the objective's
   improvement over it is :math:`\Delta = f(x_A) - f^*`;
3. from :math:`x^*`, with IPOPT:

.. math::

    \min_x \; \frac{S(x)}{S(x^*)}, \quad S(x) = \textstyle\sum_{k=1}^{M-1} h \lVert a_k
    \rVert^2, \quad a_k = (v_{k+1} - v_k)/h \quad \text{s.t. the plan's constraints,} \quad
    \frac{f(x) - f^*}{\Delta} \le \varepsilon

so the smoothed plan keeps at least 1 − ε of the improvement over g_A, whatever the
objective's unit or size. Where the objective is flat (the ball objectives in the LWR's wrist
joints) the smoothness is gained for free. The third solve is local: started at x* with the
bounds active there barely relaxed (:data:`WARM_START`), it usually ends at a smoother plan
near x* that keeps more than 1 − ε. Nothing is traded when there is no improvement to
give up (Δ ≤ 0, and g_A itself): the plan is the unsmoothed one. If the third solve fails,
the unsmoothed plan is returned with a warning (its ``meta.smoothing`` is 0).

The third solve starts at x* (IPOPT options :data:`WARM_START`) and uses IPOPT's exact
Hessian (the objective's part from
:func:`~rfp_sim.planners.derivatives.lagrangian_hessian.lagrangian_hessian`,
weighted by the multiplier of the retention row), or L-BFGS where the problem asks for it,
whatever the problem's solver. The
plan's ``iterations``, ``attempts``, ``solve_time_s`` and ``build_time_s`` count all three
solves; ``n_evals`` and ``history`` are the first solve's, ``status`` the third's.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import asdict, replace

import casadi as cs
import numpy as np

from rfp_sim.planners.derivatives.lagrangian_hessian import Symbolic
from rfp_sim.planners.objectives.build import build_objective
from rfp_sim.planners.objectives.term import ObjectiveTerm
from rfp_sim.planners.problem import PlanningProblem
from rfp_sim.planners.solve.progress import IterationWatch, ProgressPrinter
from rfp_sim.planners.solve.single import (
    FEASIBILITY_TOL,
    cost_nlp,
    solve_single,
    solver_options,
    to_trajectory,
)
from rfp_sim.planners.transcription import TrajectoryVariables, Transcription, transcribe
from rfp_sim.errors import RfpSimWarning
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.process.interrupts import deferred_signals

#: IPOPT options for the third solve, which starts at the feasible optimum x*: variables on
#: their bounds are pushed into the interior by 1e-8 only (IPOPT's default, 1e-2, moves them
#: far enough to break the equality rows), and the barrier starts small.
WARM_START = {"bound_push": 1e-8, "bound_frac": 1e-8, "mu_init": 1e-4}


def smoothness(problem: PlanningProblem, var: TrajectoryVariables) -> cs.SX:
    """S = Σ_k h ‖a_k‖² [rad²/s³] over the M − 1 intervals."""
    h = problem.step_s
    accel = (var.v[:, 1:] - var.v[:, :-1]) / h  # (n, M-1) [rad/s²]
    return h * cs.sumsqr(accel)


def _packed(nlp: Transcription, term: ObjectiveTerm, blocks: dict[str, np.ndarray]) -> np.ndarray:
    """x of the trajectory ``blocks`` (q, v, τ), the objective's extra blocks at their tight
    values (where the cost is the plan's objective)."""
    guess = {name: blocks[name] for name in ("q", "v", "tau")}
    guess.update(term.initial(guess))
    return nlp.pack(guess)


def _blocks(traj: Trajectory) -> dict[str, np.ndarray]:
    return {"q": traj.q.T, "v": traj.v.T, "tau": traj.tau.T}


def smoothed_solve(problem: PlanningProblem, robot: Robot, *,
                   warm_start: Trajectory | None = None, progress: bool = False,
                   history: bool = False) -> Trajectory:
    """The plan of ``problem`` (``smoothing`` ε > 0) by the three solves of the module
    docstring."""
    sharp_problem = replace(problem, smoothing=0.0)
    sharp = solve_single(sharp_problem, robot, warm_start=warm_start, progress=progress,
                  history=history)
    unchanged = replace(sharp, meta=replace(sharp.meta, smoothing=problem.smoothing))
    if problem.objective == "gA":
        return unchanged
    reference = solve_single(replace(sharp_problem, objective="gA", solver="ipopt", hessian="exact",
                              baseline=None), robot)
    start = time.perf_counter()
    nlp, var = transcribe(replace(sharp_problem, solver="ipopt"), robot)
    if problem.baseline == "paper":
        from rfp_sim.planners.objectives.paper_baseline import build_paper_objective

        term = build_paper_objective(nlp, var)
    else:
        term = build_objective(nlp, var)
    cost = cost_nlp(nlp, term, 1.0)
    cost_of = cs.Function("cost", [cost["x"]], [cost["f"]])
    x_star = _packed(nlp, term, _blocks(sharp))
    f_star = float(cost_of(x_star))
    improvement = float(cost_of(_packed(nlp, term, _blocks(reference)))) - f_star
    if not (np.isfinite(improvement) and improvement > 0.0):
        return unchanged
    solver, lbg, ubg, _opts = _smoothing_solver(nlp, term, var, cost, x_star, f_star, improvement,
                                                progress)
    build_s = time.perf_counter() - start
    solve_start = time.perf_counter()
    with deferred_signals():
        sol = solver(x0=np.clip(x_star, nlp.lbx, nlp.ubx), lbx=nlp.lbx, ubx=nlp.ubx,
                     lbg=lbg, ubg=ubg)
    solve_s = time.perf_counter() - solve_start
    raw = solver.stats()
    x_opt = np.asarray(sol["x"]).ravel()
    violation = nlp.constraint_violation(x_opt)
    if not (raw.get("success", False) and violation <= FEASIBILITY_TOL):
        warnings.warn(f"the smoothing tie-break of {problem.objective} on {robot.name} did not "
                      f"converge (IPOPT status {raw.get('return_status', 'unknown')}); "
                      "returning the unsmoothed plan", RfpSimWarning, stacklevel=2)
        return sharp
    kept = float(cost_of(_packed(nlp, term, nlp.unpack(x_opt))))
    runs = (sharp.meta, reference.meta)
    stats = {
        "status": str(raw.get("return_status", "unknown")), "success": True,
        "iterations": sum(m.iterations or 0 for m in runs) + int(raw["iter_count"]),
        "attempts": sum(m.attempts or 1 for m in runs) + 1,
        "n_evals": sharp.meta.n_evals or {},
        "solve_time_s": sum(m.solve_time_s or 0.0 for m in runs) + solve_s,
        "build_time_s": sum(m.build_time_s or 0.0 for m in runs) + build_s,
        "objective_value": kept if term.sense == "min" else -kept,
        "objective_scale": sharp.meta.objective_scale, "max_constraint_violation": violation,
    }
    if history and sharp.meta.history is not None:
        stats["history"] = asdict(sharp.meta.history)
    return to_trajectory(nlp, x_opt, problem, robot, stats, failed=False)


def _smoothing_solver(nlp: Transcription, term: ObjectiveTerm, var: TrajectoryVariables,
                      cost: dict, x_star: np.ndarray, f_star: float, improvement: float,
                      progress: bool) -> tuple[cs.Function, np.ndarray, np.ndarray, dict]:
    """IPOPT for min S/S* s.t. the plan's rows and (f − f*)/Δ ≤ ε, its row bounds and its
    options (which hold the iteration callback: keep them while the solver runs)."""
    problem = nlp.problem
    smooth = smoothness(problem, var)
    s_star = float(cs.Function("s", [nlp.x], [smooth])(x_star))
    smooth_scaled = smooth / max(s_star, 1e-12)
    x = cost["x"]
    f = smooth_scaled if x is nlp.x else cs.Function("s", [nlp.x], [smooth_scaled])(x)
    g = cs.vertcat(cost["g"], (cost["f"] - f_star) / improvement)
    lbg = np.concatenate([nlp.lbg, [-np.inf]])
    ubg = np.concatenate([nlp.ubg, [problem.smoothing]])
    watch = (ProgressPrinter(len(x_star), len(lbg), nlp.lbx, nlp.ubx, lbg, ubg,
                             label=f"smooth {problem.objective}")
             if progress else IterationWatch(len(x_star), len(lbg)))
    opts = solver_options(nlp, term, {"x": x, "f": cost["f"] / improvement, "g": cost["g"]},
                          watch)
    opts["ipopt"].update(WARM_START)
    opts["jac_g"] = _jacobian_with_retention_row(opts["jac_g"], x, g[len(nlp.lbg)])
    if "hess_lag" in opts:
        opts["hess_lag"] = _with_retention_row(opts["hess_lag"], nlp.x, smooth_scaled,
                                               len(nlp.lbg))
    return cs.nlpsol("smoothing", "ipopt", {"x": x, "f": f, "g": g}, opts), lbg, ubg, opts


def _jacobian_with_retention_row(jac_g: cs.Function, x: Symbolic, row: Symbolic) -> cs.Function:
    """``jac_g`` of the third solve: the plan's rows' (call by call), then the retention row's
    gradient from its own graph (SX, or MX through g_F's callbacks)."""
    retention = cs.Function("retention", [x], [row, cs.gradient(row, x).T])
    x_mx, p = cs.MX.sym("x", x.shape[0]), cs.MX.sym("p", 0, 1)
    g, jac = jac_g(x_mx, p)
    r, grad = retention(x_mx)
    return cs.Function("jac_g", [x_mx, p], [cs.vertcat(g, r), cs.vertcat(jac, grad)],
                       ["x", "p"], ["g", "jac_g_x"])


def _with_retention_row(hess_cost: cs.Function, x_sx: cs.SX, smooth: cs.SX,
                        ng: int) -> cs.Function:
    """``hess_lag`` of the third solve from the first's (whose objective is f/Δ): the
    retention row's multiplier weights f/Δ's Hessian, λ_f weights the constant ∇²S."""
    hess_smooth = cs.DM(cs.triu(cs.evalf(cs.hessian(smooth, x_sx)[0])))
    x, p = cs.MX.sym("x", x_sx.shape[0]), cs.MX.sym("p", 0, 1)
    lam_f, lam_g = cs.MX.sym("lam_f"), cs.MX.sym("lam_g", ng + 1)
    hess = hess_cost(x, p, lam_g[ng], lam_g[:ng]) + lam_f * hess_smooth
    return cs.Function("hess_lag", [x, p, lam_f, lam_g], [hess],
                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
