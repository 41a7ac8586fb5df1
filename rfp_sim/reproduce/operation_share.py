"""How much of a polytope objective's evaluation the Table 4 operations account for (§7.4).

The paper's route evaluates g_D–g_F node by node (:func:`~.objective_timing.paper_route`):
g_D the LP ball of the force polytope, g_E that of the residual polytope, g_F the volume of
the residual polytope ∩ its node's cone. :func:`operation_share` times that whole evaluation
and, in the same round, each Table 4 operation it is made of at every node, one call at a
time with its input built outside the timer (as Table 4 times them); the share is the
median over rounds of Σ(operation times) / evaluation time. Rounds interleave the two, so a
change of the machine's load falls on both alike. The operations are the route's own work,
so the share is near 1 by construction up to timing noise: what it checks is that Table 4's
per-operation costs account for Table 3's evaluation time, as the paper says they do. (g_F's
route builds P' as the qhull hull of its mapped vertices; Table 4's "residual force polytope"
builds the same set by hyperplane shifting, so g_F's share is of equivalent work, not the
identical calls.)
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable

import numpy as np

from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.planners.problem import PlanningProblem
from rfp_sim.polytope import HPolytope, cone_intersection, largest_ball_lp, residual_force_polytope
from rfp_sim.reproduce.objective_timing import paper_route, route_inputs

#: The Table 4 operations each objective's route is made of (rfp_sim.reproduce.polytope_timing's
#: names); the pinv LP ball builds its polytope itself, so it is g_D's and g_E's whole route.
OPERATIONS_OF = {"gD": ("largest inscribed ball, LP",),
                 "gE": ("largest inscribed ball, LP",),
                 "gF": ("residual force polytope", "volume of P' ∩ C")}


def _node_calls(problem: PlanningProblem, robot: Robot, traj: Trajectory
                ) -> list[list[Callable[[], object]]]:
    """Per node, the route's operations as calls on the route's inputs, prepared here."""
    jac, tau, lo, hi, cones = route_inputs(problem, robot, traj)
    method, objective = problem.polytope, problem.objective
    calls: list[list[Callable[[], object]]] = []
    if objective in ("gD", "gE"):
        for J, t in zip(jac, tau, strict=True):
            torque = t if objective == "gE" else None
            calls.append([functools.partial(largest_ball_lp, J, torque, lo, hi, method)])
        return calls
    for J, t, cone in zip(jac, tau, cones, strict=True):
        both = cone_intersection(residual_force_polytope(J, t, lo, hi, method), cone)
        calls.append([functools.partial(residual_force_polytope, J, t, lo, hi, method),
                      functools.partial(_volume, both.A, both.b)])
    return calls


def _volume(A: np.ndarray, b: np.ndarray) -> float:
    """Volume [N³] of A f <= b (the operation "volume of P' ∩ C")."""
    return HPolytope(A, b).volume()


def operation_share(problem: PlanningProblem, robot: Robot, traj: Trajectory,
                    rounds: int) -> float:
    """Median over ``rounds`` interleaved rounds of Σ operation CPU times / route CPU time
    (module docstring); g_D–g_F only."""
    if problem.objective not in OPERATIONS_OF:
        raise RfpSimError(f"no Table 4 operations for {problem.objective}; "
                          f"known: {', '.join(OPERATIONS_OF)}")
    route = paper_route(problem, robot, traj)
    assert route is not None
    nodes = _node_calls(problem, robot, traj)
    shares = []
    for i in range(max(int(rounds), 1)):
        start = time.process_time()
        route(i)
        whole = time.process_time() - start
        parts = 0.0
        for calls in nodes:
            for call in calls:
                start = time.process_time()
                call()
                parts += time.process_time() - start
        shares.append(parts / whole if whole > 0 else float("nan"))
    return float(np.median(shares))
