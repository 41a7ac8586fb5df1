"""Table 3 of the paper: the time to evaluate each objective once, at a plan's own x.

Two ways per objective:

* **CasADi** — the objective as the planner hands it to the solver: the CasADi ``Function``
  of the NLP variables x that returns the cost and the constraint rows the objective adds
  (g_D, g_E: one epigraph row per polytope row and node, where the radius lives; g_F: the
  qhull volume callback over its nodes), evaluated at the x of the plan;
* **pipeline** (g_D–g_F) — the paper's computational-geometry route at the plan's nodes
  (:mod:`rfp_sim.planners.objectives.paper_baseline`): V-representation, qhull hull, then an LP for
  the ball or the volume of hull ∩ cone, summed over the nodes.

The CasADi function is called alternately at x and at x(1 + 1e-9), so that a callback's cache
of its last point (g_F) never answers a timed call.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import NamedTuple

import casadi as cs
import numpy as np

from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import node_torques
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.planners.initial_guess import warm_start_guess
from rfp_sim.planners.objectives.build import build_objective
from rfp_sim.planners.objectives.paper_baseline import pipeline_radius, pipeline_volume
from rfp_sim.planners.problem import PlanningProblem
from rfp_sim.planners.transcription import transcribe
from rfp_sim.polytope import Cone


class CallTimes(NamedTuple):
    """Median and range of repeated calls [ms], wall and CPU (``time.process_time``)."""

    wall_median_ms: float
    wall_min_ms: float
    wall_max_ms: float
    cpu_median_ms: float
    cpu_min_ms: float
    cpu_max_ms: float
    samples: int


class ObjectiveTiming(NamedTuple):
    objective: str
    payload_kg: float
    evaluated: str  # what one CasADi call computes
    casadi: CallTimes
    paper_route: CallTimes | None  # V-rep → qhull → LP / volume (g_D–g_F)
    value: float  # the paper's value at the plan (CasADi's cost, sign of the paper)
    pipeline_value: float | None


def call_times(run: Callable[[int], object], repeats: int) -> CallTimes:
    """Median and range [ms] of ``repeats`` calls ``run(i)``, wall and CPU."""
    wall, cpu = [], []
    for i in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        run(i)
        cpu.append((time.process_time() - c) * 1e3)
        wall.append((time.perf_counter() - w) * 1e3)
    return CallTimes(float(np.median(wall)), float(min(wall)), float(max(wall)),
                     float(np.median(cpu)), float(min(cpu)), float(max(cpu)), repeats)


def _casadi(problem: PlanningProblem, robot: Robot, traj: Trajectory
            ) -> tuple[cs.Function, np.ndarray, str, float]:
    nlp, var = transcribe(problem, robot)
    before = len(nlp.rows)
    term = build_objective(nlp, var)
    guess = warm_start_guess(robot, problem, traj)
    guess.update(term.initial(guess))
    x = nlp.pack(guess)
    rows = [row[1] for row in nlp.rows[before:]]
    x_mx = cs.MX.sym("x", nlp.x.shape[0])
    sx_out = [term.cost if term.cost is not None else cs.SX(0)] + (
        [cs.vertcat(*rows)] if rows else [])
    sx_fn = cs.Function("objective_sx", [nlp.x], sx_out)
    outputs = sx_fn(x_mx)
    parts = list(outputs) if isinstance(outputs, list | tuple) else [outputs]
    if term.mx_cost is not None:
        parts[0] = parts[0] + term.mx_cost(x_mx)
    fn = cs.Function("objective", [x_mx], parts)
    count = sum(int(r.shape[0]) for r in rows)
    what = "cost" + (f" + {count} epigraph rows" if count else "") + (
        f" (qhull volumes of {problem.num_points} nodes in one callback)"
        if term.mx_cost is not None else "")
    sign = 1.0 if term.sense == "min" else -1.0
    fn.keep_alive = term  # type: ignore[attr-defined]  # its callbacks live as long as fn
    return fn, x, what, sign * float(fn(x)[0] if len(parts) > 1 else fn(x))


class RouteInputs(NamedTuple):
    """What the paper's route reads at each node of a plan."""

    jac: np.ndarray  # (M, m, n) EE Jacobians
    tau: np.ndarray  # (M, n) node torques [N m]
    tau_min: np.ndarray  # (n,) [N m], the problem's torque scale applied
    tau_max: np.ndarray  # (n,) [N m]
    cones: list[Cone]  # C(t_k), from the cone's angle or its vectors (g_F)


def route_inputs(problem: PlanningProblem, robot: Robot, traj: Trajectory) -> RouteInputs:
    """The route's per-node inputs at the plan ``traj``."""
    return RouteInputs(robot.ee_jacobians(traj.q), node_torques(traj, robot),
                       robot.limits.tau_min * problem.torque_scale,
                       robot.limits.tau_max * problem.torque_scale,
                       problem.cone.cones(len(traj.q)))


def paper_route(problem: PlanningProblem, robot: Robot, traj: Trajectory
                ) -> Callable[[int], float] | None:
    """One evaluation of g_D–g_F by the paper's route, summed over the plan's nodes (None for
    another objective)."""
    objective = problem.objective
    if objective not in ("gD", "gE", "gF"):
        return None
    jac, tau, lo, hi, cones = route_inputs(problem, robot, traj)

    def run(i: int) -> float:
        if objective == "gF":
            return sum(pipeline_volume(J, t, lo, hi, problem.polytope, cone)
                       for J, t, cone in zip(jac, tau, cones, strict=True))
        return sum(pipeline_radius(J, t if objective == "gE" else None, lo, hi,
                                   problem.polytope) for J, t in zip(jac, tau, strict=True))

    return run


def time_objective(problem: PlanningProblem, robot: Robot, traj: Trajectory,
                   repeats: int) -> ObjectiveTiming:
    """Both evaluations of ``problem.objective`` at the plan ``traj`` (module docstring)."""
    fn, x, what, value = _casadi(problem, robot, traj)
    shifted = x * (1.0 + 1e-9)
    casadi_times = call_times(lambda i: fn(x if i % 2 == 0 else shifted), repeats)
    pipeline = paper_route(problem, robot, traj)
    p_times = p_value = None
    if pipeline is not None:
        p_value = float(pipeline(0))
        p_times = call_times(pipeline, repeats)
    kg = robot.payload.mass_kg if robot.payload else 0.0
    return ObjectiveTiming(problem.objective, kg, what, casadi_times, p_times, value, p_value)
