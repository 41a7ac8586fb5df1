r"""Solve a transcribed problem with IPOPT or ``sqpmethod`` + daqp; package a Trajectory.

Solvers (paper §7.1):

* ``ipopt`` — interior point (MUMPS) with the exact Hessian of the Lagrangian,
  :func:`~rfp_sim.planners.derivatives.lagrangian_hessian.lagrangian_hessian` (each node function of
  the constraints differentiated once; for g_F the volume's own block comes from differences
  of its exact gradient, :mod:`rfp_sim.planners.objectives.volume`). The paper-faithful baseline and
  ``hessian="limited-memory"`` use L-BFGS with a history of 10, as in the paper; since L-BFGS
  rarely meets the dual tolerance, they also stop at an acceptable level
  (:data:`LIMITED_MEMORY_STOP`: small relative objective change over feasible iterates with a
  small scaled optimality error). The baseline's forward-difference gradients of a nonsmooth
  geometric pipeline keep its optimality error far from any tolerance, so it has a stop of its
  own, :data:`PAPER_STOP`: successive iterates feasible to :data:`FEASIBILITY_TOL` whose
  objective no longer changes — stagnation, not a KKT test.
* ``sqp`` — CasADi ``sqpmethod`` (line search on an ℓ1 merit function) with the active-set QP
  solver ``daqp``. The Hessian is the exact Lagrangian Hessian made positive definite by
  :class:`~rfp_sim.planners.derivatives.sqp_hessian.ConvexifiedHessian`: an augmented Lagrangian on the
  active set plus δ I, δ at least :data:`~rfp_sim.planners.derivatives.sqp_hessian.PROXIMAL` · ‖∇ₓL‖∞.
  The floor on δ vanishes at a KKT point and keeps steps along directions where the model is
  flat short (they would leave the region where it is valid). A failed first attempt is
  repeated once from the initial guess with δ ≥
  :data:`~rfp_sim.planners.derivatives.sqp_hessian.RETRY_DELTA_MIN` (every step damped), and the
  metadata's ``iterations`` and evaluation counts sum both attempts (``attempts`` = 2). daqp's
  primal tolerance is 1e-12, since its default lets the SQP stall at violations of its own
  size. ``hessian="limited-memory"`` (and the baseline) use CasADi's damped BFGS, reset every
  10 iterations.

A SIGINT or SIGTERM during the solve is held
(:func:`rfp_sim.process.interrupts.deferred_signals`): the iteration callback stops the solver
at its next iteration and the signal is handled when the solve returns, so the native solver
never sees a raising Python handler.

The objective is multiplied by :math:`\sigma = M / |f(x_0)|` (its value at the initial guess),
so each node contributes O(1) whatever the objective's unit (N² m² for g_A, N⁻³ for g_C);
``objective_value`` in the metadata is the paper's unscaled value f. Problems with
``smoothing`` > 0 go through :func:`rfp_sim.planners.solve.tie_break.smoothed_solve`, which calls this
solve first (:func:`rfp_sim.planners.solve.solve` dispatches).

**Initial guess.** A warm start if given, otherwise the board-path guess of
:mod:`rfp_sim.planners.initial_guess`. g_F's volume is nonsmooth where facets meet, and no single
start converges for every cone: a g_F solve (not the baseline) from the board-path guess that
fails is repeated from the g_A plan of the same problem (IPOPT, no smoothing) and then from its
g_E plan (:data:`GF_RESTART_FROM`). With IPOPT the first start is capped at
:data:`GF_FIRST_START_MAX_ITER` iterations, since a first start that has not converged by then
is stalled. The plan's ``attempts``, ``iterations`` and ``solve_time_s`` include the failed
attempts; if all fail, the first failure is raised.

A solve that does not succeed raises :class:`~rfp_sim.errors.PlanningFailed` carrying the
problem, the solver stats and, under ``stats["trajectory"]``, the last iterate as a trajectory
marked ``failed`` (for ``--keep-failed``).
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import NamedTuple

import casadi as cs
import numpy as np

from rfp_sim.planners.derivatives.call_groups import group_calls
from rfp_sim.planners.derivatives.lagrangian_hessian import lagrangian_hessian
from rfp_sim.planners.derivatives.sqp_hessian import RETRY_DELTA_MIN, ConvexifiedHessian
from rfp_sim.planners.derivatives.stage_hessian import constraint_hessian
from rfp_sim.planners.derivatives.stage_jacobian import constraint_jacobian, objective_constraint_jacobian
from rfp_sim.planners.initial_guess import board_path_guess, warm_start_guess
from rfp_sim.planners.objectives.build import build_objective
from rfp_sim.planners.objectives.term import ObjectiveTerm
from rfp_sim.planners.problem import PlanningProblem
from rfp_sim.planners.solve.progress import IterationRecorder, IterationWatch, ProgressPrinter
from rfp_sim.planners.transcription import Transcription, transcribe
from rfp_sim.errors import PlanningFailed
from rfp_sim.model.robot import Robot
from rfp_sim.plan.meta import PlanMeta
from rfp_sim.plan.node_times import uniform_node_times
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.process.interrupts import deferred_signals, signal_pending

#: Largest constraint violation accepted from a "successful" solve [m, rad, N m].
FEASIBILITY_TOL = 1e-7

#: The plans a g_F solve restarts from, in order, when its first start fails (module docstring).
GF_RESTART_FROM = ("gA", "gE")
#: IPOPT iterations of a g_F solve's first start before the second start (module docstring).
GF_FIRST_START_MAX_ITER = 200

#: IPOPT's acceptable-level stop of the L-BFGS runs (module docstring): 5 successive iterates
#: feasible to 1e-9, with a scaled optimality error below 1e-3 and the objective changing by
#: less than 1e-5 (relative) from one to the next.
LIMITED_MEMORY_STOP = {"acceptable_tol": 1e-3, "acceptable_iter": 5,
                       "acceptable_dual_inf_tol": 1e10, "acceptable_constr_viol_tol": 1e-9,
                       "acceptable_obj_change_tol": 1e-5}
#: The paper-faithful baseline's stop (module docstring): no optimality condition.
PAPER_STOP = {**LIMITED_MEMORY_STOP, "acceptable_tol": 1e10, "acceptable_iter": 3,
              "acceptable_constr_viol_tol": FEASIBILITY_TOL}

#: Evaluation counters in the metadata ← CasADi stats keys (IPOPT, then sqpmethod, which
#: evaluates f with g and ∇f with the constraint Jacobian in one call each).
_COUNT_KEYS = {"f": ("n_call_nlp_f", "n_call_nlp_fg"),
               "grad_f": ("n_call_nlp_grad_f", "n_call_nlp_jac_fg"),
               "g": ("n_call_nlp_g", "n_call_nlp_fg"),
               "jac_g": ("n_call_nlp_jac_g", "n_call_nlp_jac_fg"),
               "hess_l": ("n_call_nlp_hess_l",), "qp": ("n_call_QP",)}


def _counts(raw: dict) -> dict:
    out = {}
    for name, keys in _COUNT_KEYS.items():
        found = [raw[k] for k in keys if k in raw]
        if found:
            out[name] = int(found[0])
    return out


def solver_options(nlp: Transcription, term: ObjectiveTerm, nlp_dict: dict,
                   watch: IterationWatch, max_iter: int | None = None) -> dict:
    problem = nlp.problem
    opts: dict = {"print_time": False, "iteration_callback": watch}
    calls = group_calls(nlp)  # once, for the constraints' Jacobian and Hessian
    if problem.solver == "ipopt":
        ipopt = {"print_level": 0, "sb": "yes",
                 "max_iter": int(problem.max_iter if max_iter is None else max_iter),
                 "tol": problem.tol, "constr_viol_tol": 1e-10}
        if term.limited_memory or problem.hessian == "limited-memory":
            ipopt.update(hessian_approximation="limited-memory", limited_memory_max_history=10,
                         **(PAPER_STOP if problem.baseline == "paper" else LIMITED_MEMORY_STOP))
        opts["ipopt"] = ipopt
        opts["jac_g"] = constraint_jacobian(nlp, calls)
        if "hessian_approximation" not in ipopt:
            opts["hess_lag"] = lagrangian_hessian(nlp, nlp_dict["x"], nlp_dict["f"], calls)
        return opts
    opts.update(qpsol="daqp", max_iter=int(problem.max_iter), print_header=False,
                print_iteration=False, print_status=False, tol_pr=1e-10,
                tol_du=max(problem.tol, 1e-8),
                qpsol_options={"error_on_fail": False, "daqp": {"primal_tol": 1e-12}})
    if term.limited_memory or problem.hessian == "limited-memory":
        opts["hessian_approximation"] = "limited-memory"
        opts["lbfgs_memory"] = 10
    opts["jac_fg"] = objective_constraint_jacobian(nlp, nlp_dict["x"], nlp_dict["f"], calls)
    if "hessian_approximation" not in opts:
        opts["hess_lag"] = ConvexifiedHessian(nlp_dict["x"], nlp_dict["f"], nlp_dict["g"],
                                              constraint_hessian(nlp, calls),
                                              nlp.lbg == nlp.ubg, nlp.lbx, nlp.ubx)
    return opts


def cost_nlp(nlp: Transcription, term: ObjectiveTerm, scale: float) -> dict:
    """``nlpsol``'s {x, f = σ·cost, g}: SX, or MX when the cost goes through callbacks."""
    x, g = nlp.x, nlp.g
    sx_cost = scale * term.cost if term.cost is not None else cs.SX(0)
    if term.mx_cost is None:
        return {"x": x, "f": sx_cost, "g": g}
    x_mx = cs.MX.sym("x", x.shape[0])
    g_mx = cs.Function("constraints", [x], [g])(x_mx)
    f_mx = scale * term.mx_cost(x_mx) + cs.Function("cost_sx", [x], [sx_cost])(x_mx)
    return {"x": x_mx, "f": f_mx, "g": g_mx}


def _cost_at(nlp: Transcription, term: ObjectiveTerm, x: np.ndarray) -> float:
    """The unscaled cost at the solver's x."""
    nlp_dict = cost_nlp(nlp, term, 1.0)
    return float(cs.Function("f0", [nlp_dict["x"]], [nlp_dict["f"]])(x))


def solve_single(problem: PlanningProblem, robot: Robot, *,
                 warm_start: Trajectory | None = None, progress: bool = False,
                 history: bool = False) -> Trajectory:
    """Transcribe, solve and return the plan; raises PlanningFailed if it does not converge
    (g_F without a warm start first tries a second start, module docstring).

    ``progress`` prints a line per iteration; ``history`` records the objective and the
    infeasibility at each iterate into ``meta.history`` (:class:`~rfp_sim.planners.solve.progress.
    IterationRecorder`; one row per call: the initial point and every iteration of each
    attempt, so ``iterations + attempts`` rows; after a repeated g_F solve, whose counts
    include the failed start, only the last start's rows). Neither changes the solve.
    """
    second_start = warm_start is None and problem.objective == "gF" and problem.baseline is None
    cap = (min(int(problem.max_iter), GF_FIRST_START_MAX_ITER)
           if second_start and problem.solver == "ipopt" else None)
    try:
        return _solve_once(problem, robot, warm_start=warm_start, progress=progress,
                           history=history, max_iter=cap)
    except PlanningFailed as failure:
        if not second_start:
            raise
        first = failure
    spent = [first.stats]  # the failed attempts, counted into the plan that converges
    for start_objective in GF_RESTART_FROM:
        try:
            start_plan = _solve_once(replace(problem, objective=start_objective, solver="ipopt",
                                             hessian="exact", smoothing=0.0), robot)
            traj = _solve_once(problem, robot, warm_start=start_plan, progress=progress,
                               history=history)
            break
        except PlanningFailed as failure:
            spent.append(failure.stats)
    else:
        raise first from None
    meta = traj.meta
    return replace(traj, meta=replace(
        meta, attempts=(meta.attempts or 1) + sum(int(e.get("attempts", 1)) for e in spent),
        iterations=(meta.iterations or 0) + sum(int(e.get("iterations", 0)) for e in spent),
        solve_time_s=(meta.solve_time_s or 0.0)
        + sum(float(e.get("solve_time_s", 0.0)) for e in spent)))


class _Start(NamedTuple):
    """A transcribed problem ready for the solver: its NLP, cost, scaled start and bounds."""

    nlp: Transcription
    term: ObjectiveTerm
    x0: np.ndarray  # (nx,) initial guess, packed
    scale: float  # solver's f = scale · cost, so that |f(x0)| = number of nodes
    to_value: float  # solver's f -> the paper's units (sign of a maximised objective)


def _start(problem: PlanningProblem, robot: Robot, warm_start: Trajectory | None) -> _Start:
    """Transcribe, build the objective (the paper-faithful one for ``baseline="paper"``), pack
    the initial guess (a warm start, or the board path) and scale the cost at it."""
    nlp, var = transcribe(problem, robot)
    if problem.baseline == "paper":
        from rfp_sim.planners.objectives.paper_baseline import build_paper_objective

        term = build_paper_objective(nlp, var)
    else:
        term = build_objective(nlp, var)
    guess = board_path_guess(robot, problem) if warm_start is None else warm_start_guess(
        robot, problem, warm_start)
    guess.update(term.start(guess))
    x0 = nlp.pack(guess)
    f0 = _cost_at(nlp, term, x0)
    scale = problem.num_points / abs(f0) if np.isfinite(f0) and abs(f0) > 1e-12 else 1.0
    return _Start(nlp, term, x0, scale, (1.0 if term.sense == "min" else -1.0) / scale)


def _iteration_watch(start: _Start, problem: PlanningProblem, *, progress: bool,
                     history: bool) -> IterationWatch:
    """The solver's iteration callback: progress lines, a recorded history, or only the
    signal check."""
    nlp, nx, ng = start.nlp, len(start.x0), len(start.nlp.lbg)
    bounds = (nlp.lbx, nlp.ubx, nlp.lbg, nlp.ubg)
    if progress:
        return ProgressPrinter(nx, ng, *bounds, label=f"plan {problem.objective}",
                               objective_factor=start.to_value)
    if history:
        return IterationRecorder(nx, ng, *bounds, objective_factor=start.to_value)
    return IterationWatch(nx, ng)


class _Run(NamedTuple):
    """What the solver returned: x, its objective value [paper's units], stats, timings."""

    x: np.ndarray  # (nx,)
    value: float
    raw: dict  # the solver's stats (counts summed over a second SQP attempt)
    violation: float  # max constraint violation at x
    build_s: float
    solve_s: float


def _run_solver(start: _Start, problem: PlanningProblem, watch: IterationWatch,
                max_iter: int | None, started_s: float) -> _Run:
    """Build the ``nlpsol`` and solve from x0; a failed SQP attempt with the convexified
    Hessian is repeated once with δ ≥ ``RETRY_DELTA_MIN`` (module docstring). A signal stops
    the solver at its next iteration."""
    nlp, x0 = start.nlp, start.x0
    lbx, ubx, lbg, ubg = nlp.lbx, nlp.ubx, nlp.lbg, nlp.ubg
    plugin = "ipopt" if problem.solver == "ipopt" else "sqpmethod"
    with deferred_signals():
        try:
            nlp_dict = cost_nlp(nlp, start.term, start.scale)
            opts = solver_options(nlp, start.term, nlp_dict, watch,  # keeps its callbacks alive
                                  max_iter)
            solver = cs.nlpsol("planner", plugin, nlp_dict, opts)
            build_s = time.perf_counter() - started_s
            solve_start = time.perf_counter()
            sol = solver(x0=np.clip(x0, lbx, ubx), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
            raw = solver.stats()
            x = np.asarray(sol["x"]).ravel()
            violation = nlp.constraint_violation(x)
            hessian = opts.get("hess_lag")
            if isinstance(hessian, ConvexifiedHessian) and not signal_pending() and not (
                    raw.get("success", False) and violation <= FEASIBILITY_TOL):
                first = raw
                hessian.delta_min = RETRY_DELTA_MIN
                if isinstance(watch, IterationRecorder):
                    watch.new_attempt()
                sol = solver(x0=np.clip(x0, lbx, ubx), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
                raw = {**solver.stats()}
                for key in ("iter_count", *(k for keys in _COUNT_KEYS.values() for k in keys)):
                    if key in raw and key in first:
                        raw[key] = raw[key] + first[key]
                raw["attempts"] = 2
                x = np.asarray(sol["x"]).ravel()
                violation = nlp.constraint_violation(x)
            solve_s = time.perf_counter() - solve_start
        except RuntimeError as e:  # (a held signal, handled as the block ends, wins)
            raise PlanningFailed(f"{plugin} raised an error: {e}", problem=problem) from e
    return _Run(x, float(sol["f"]) * start.to_value, raw, violation, build_s, solve_s)


def _solve_once(problem: PlanningProblem, robot: Robot, *,
                warm_start: Trajectory | None = None, progress: bool = False,
                history: bool = False, max_iter: int | None = None) -> Trajectory:
    started_s = time.perf_counter()
    start = _start(problem, robot, warm_start)
    watch = _iteration_watch(start, problem, progress=progress, history=history)
    run = _run_solver(start, problem, watch, max_iter, started_s)
    raw, violation = run.raw, run.violation
    status = str(raw.get("return_status", "unknown"))
    success = bool(raw.get("success", False)) and violation <= FEASIBILITY_TOL
    stats = {
        "status": status, "success": success,
        "iterations": int(raw.get("iter_count", -1)), "attempts": int(raw.get("attempts", 1)),
        "n_evals": {**_counts(raw), **term_counts(start.term)},
        "solve_time_s": run.solve_s, "build_time_s": run.build_s,
        "objective_value": run.value, "objective_scale": start.scale,
        "max_constraint_violation": violation,
    }
    if history and isinstance(watch, IterationRecorder):
        stats["history"] = history_meta(watch)
    traj = to_trajectory(start.nlp, run.x, problem, robot, stats, failed=not success)
    if not success:
        plugin = "ipopt" if problem.solver == "ipopt" else "sqpmethod"
        why = status if raw.get("success", False) is False else (
            f"{status} but the constraint violation is {violation:.3g}")
        raise PlanningFailed(
            f"planning {problem.objective} on {robot.name} did not converge: solver "
            f"{plugin} status {why} after {stats['iterations']} iterations "
            f"(max constraint violation {violation:.3g})",
            problem=problem, stats={**stats, "trajectory": traj})
    return traj


def history_meta(recorder: IterationRecorder) -> dict:
    """The recorded iterations as ``meta.history`` (a non-finite value as None)."""
    recorded = recorder.history()

    def finite(values: tuple[float, ...]) -> list[float | None]:
        return [v if np.isfinite(v) else None for v in values]

    return {"objective": finite(recorded.objective),
            "infeasibility": finite(recorded.infeasibility), "attempt": list(recorded.attempt)}


def term_counts(term: ObjectiveTerm) -> dict:
    """Evaluation counters kept by callback-based objectives (empty otherwise)."""
    counter = getattr(term, "counter", None)
    return dict(counter) if counter else {}


def to_trajectory(nlp: Transcription, x: np.ndarray, problem: PlanningProblem, robot: Robot,
                  stats: dict, *, failed: bool) -> Trajectory:
    """A :class:`Trajectory` with the metadata of docs/design.md §6."""
    blocks = nlp.unpack(x)
    meta = {
        **problem.to_meta(), "robot": robot.name, "joint_names": list(robot.joint_names),
        "payload_kg": robot.payload_kg, "ee_site": robot.ee_site,
        "model_source": robot.source, "model_sha256": robot.sha256,
        "task_axes": list(robot.task_axes), **stats, "failed": failed,
        "node_torque_at_end": "gravity g(q_M): the holding torque of the final rest pose",
        "dynamics": "explicit Euler, inverse-dynamics form",
    }
    t = uniform_node_times(problem.duration_s, problem.num_points - 1)  # exact (kT)/N
    return Trajectory(t=t, q=blocks["q"].T, v=blocks["v"].T, tau=blocks["tau"].T,
                      meta=PlanMeta.from_json(meta))
