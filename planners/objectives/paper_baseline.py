r"""Paper-faithful derivative setup for g_D–g_F (``baseline="paper"``), the measured baseline.

The paper (§7.1) evaluated its polytope objectives through computational geometry and gave
the NLP solver **finite-difference objective gradients** and an **L-BFGS Hessian with 10
pairs**, while the constraint Jacobians came from AD. This mode does the same:

* per node k a CasADi :class:`PipelineCallback` of (q_k, τ̄_k) evaluates the geometry:
  the Jacobian J(q_k) (Pinocchio), a V-representation — for ``pinv`` the 2ⁿ residual-box
  vertices mapped by :math:`J^{+T}` (the paper's eq. 2), for ``exact`` the vertices of the
  admissible set by qhull ``HalfspaceIntersection`` — then the H-rep of their hull by qhull
  ``ConvexHull`` and the radius by a HiGHS LP (g_D, g_E), or the volume of the hull ∩ cone
  (g_F);
* its gradient is CasADi's forward finite difference (``enable_fd``) of that pipeline;
* IPOPT/SQP use ``limited-memory`` Hessians (history 10).

One callback per node means each finite-difference perturbation re-runs the pipeline of one
node only (the paper's solver perturbed the whole objective), so this baseline is, if
anything, *faster* than the paper's setup; the speed ratio against the exact-derivative
formulation is therefore conservative.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as cs
import numpy as np

from rfp_sim.planners.objectives.term import ObjectiveTerm
from rfp_sim.planners.transcription import TrajectoryVariables, Transcription, torque_limits
from rfp_sim.errors import PolytopeError
from rfp_sim.model.robot import Robot
from rfp_sim.polytope import HPolytope, largest_ball_lp
from rfp_sim.polytope.ball import halfspace_ball_lp
from rfp_sim.polytope.cone import Cone
from rfp_sim.polytope.halfspaces import convex_hull, halfspace_vertices

#: Forward-difference step of the objective gradient.
FD_STEP = 1e-6


def pipeline_radius(J: np.ndarray, tau: np.ndarray | None, tau_min: np.ndarray,
                    tau_max: np.ndarray, method: str) -> float:
    """Radius [N] by V-rep → qhull hull → LP (see the module docstring)."""
    if method == "pinv":
        return float(largest_ball_lp(J, tau, tau_min, tau_max, "pinv").radius_n)
    torque = np.zeros(J.shape[1]) if tau is None else tau
    hull = convex_hull(_exact_vertices(J, torque, tau_min, tau_max))
    return float(halfspace_ball_lp(hull.equations[:, :-1], -hull.equations[:, -1]).radius_n)


def _exact_vertices(J: np.ndarray, tau: np.ndarray, tau_min: np.ndarray,
                    tau_max: np.ndarray) -> np.ndarray:
    """Vertices of the admissible set by qhull, around the origin (interior when τ is strictly
    inside its limits); zero columns of J give no rows."""
    A = np.vstack([J.T, -J.T])
    b = np.concatenate([tau - tau_min, tau_max - tau])
    used = np.linalg.norm(A, axis=1) > 1e-12
    if np.any(b[used] <= 0.0):
        raise PolytopeError("τ is on or beyond a limit: the origin is not interior")
    return halfspace_vertices(A[used], b[used], np.zeros(J.shape[0]))


def pipeline_volume(J: np.ndarray, tau: np.ndarray, tau_min: np.ndarray, tau_max: np.ndarray,
                    method: str, cone: Cone) -> float:
    """Volume [N³] of the V-rep hull ∩ cone (the hull's H-rep stacked with the cone's)."""
    if method == "pinv":
        pinv_t = np.linalg.pinv(J).T
        n = J.shape[1]
        pick = ((np.arange(2**n)[:, None] >> np.arange(n)) & 1).astype(bool)
        points = (tau - np.where(pick, tau_max, tau_min)) @ pinv_t.T
    else:
        points = _exact_vertices(J, tau, tau_min, tau_max)
    hull = convex_hull(points)
    cone_A, cone_b = cone.halfspaces()
    both = HPolytope(np.vstack([hull.equations[:, :-1], cone_A]),
                     np.concatenate([-hull.equations[:, -1], cone_b]))
    return both.volume()


class PipelineCallback(cs.Callback):
    """Objective term of one node from (q_k, τ̄_k), derivative by forward differences."""

    def __init__(self, name: str, robot: Robot, kind: str, method: str,
                 limits: tuple[np.ndarray, np.ndarray], counter: dict,
                 cone: Cone | None = None) -> None:
        cs.Callback.__init__(self)
        self.robot, self.kind, self.method = robot, kind, method
        self.limits, self.counter, self.cone = limits, counter, cone
        self.construct(name, {"enable_fd": True, "fd_method": "forward",
                              "fd_options": {"h": FD_STEP, "h_iter": 0}})

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> cs.Sparsity:
        return cs.Sparsity.dense(self.robot.nq)

    def get_sparsity_out(self, i: int) -> cs.Sparsity:
        return cs.Sparsity.dense(1)

    def eval(self, arg: Sequence[cs.DM]) -> list:
        self.counter["pipeline_calls"] = self.counter.get("pipeline_calls", 0) + 1
        q = np.asarray(arg[0]).ravel()
        tau = np.asarray(arg[1]).ravel()
        J = self.robot.ee_jacobian(np.clip(q, self.robot.limits.q_min, self.robot.limits.q_max))
        lo, hi = self.limits
        try:
            if self.kind == "gF":
                assert self.cone is not None  # the constructor sets it for g_F
                value = pipeline_volume(J, tau, lo, hi, self.method, self.cone)
            else:
                value = pipeline_radius(J, tau if self.kind == "gE" else None, lo, hi,
                                        self.method)
        except PolytopeError:  # empty/flat/unbounded at a wild iterate
            value = 0.0
        return [cs.DM(value)]


def build_paper_objective(nlp: Transcription, var: TrajectoryVariables) -> ObjectiveTerm:
    """−Σ_k (radius or volume) through :class:`PipelineCallback`; L-BFGS Hessian."""
    problem, robot = nlp.problem, nlp.robot
    limits = torque_limits(problem, robot)
    # g_F's cone C(t_k) per node, from its angle or its vectors (one, or one per node)
    cones: list[Cone | None] = (list(problem.cone.cones(problem.num_points))
                                if problem.objective == "gF" else [None] * problem.num_points)
    counter: dict = {}
    callbacks = [PipelineCallback(f"pipeline_{k}", robot, problem.objective, problem.polytope,
                                  limits, counter, cones[k]) for k in range(problem.num_points)]
    args_fn = cs.Function("node_args", [nlp.x],
                          [e for k in range(problem.num_points)
                           for e in (var.q[:, k], var.node_tau[:, k])])

    def mx_cost(x_mx: cs.MX) -> cs.MX:
        parts = args_fn(x_mx)
        return -sum((cb(parts[2 * k], parts[2 * k + 1]) for k, cb in enumerate(callbacks)),
                    cs.MX(0))

    term = ObjectiveTerm(cost=None, value=None, sense="max", mx_cost=mx_cost,
                         limited_memory=True)
    term.counter = counter  # type: ignore[attr-defined]
    term.callbacks = callbacks  # type: ignore[attr-defined]  # keep alive while solving
    return term
