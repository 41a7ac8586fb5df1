r"""Direct transcription of a :class:`~rfp_sim.planners.problem.PlanningProblem` into a CasADi NLP.

Variables (M = N + 1 mesh points, h = T / N): :math:`q_k, v_k` for k = 1..M and
:math:`\tau_k` for k = 1..M−1, all SX. Constraints:

* explicit-Euler defects in the **inverse-dynamics form** (equivalent to forward dynamics
  :math:`v_{k+1} = v_k + h M^{-1}(\tau_k - h(q_k, v_k))` because M(q) is invertible, and free of
  a symbolic :math:`M^{-1}`):

  .. math::

      q_{k+1} - q_k - h v_k = 0, \qquad
      M(q_k) \frac{v_{k+1} - v_k}{h} + h(q_k, v_k) - \tau_k = 0

  With ``integrator="trapezoidal"`` the kinematic defect is instead
  :math:`q_{k+1} - q_k - \tfrac{h}{2}(v_k + v_{k+1}) = 0`, exact for the constant acceleration
  :math:`a_k = (v_{k+1} - v_k)/h` of the (unchanged, explicit) dynamics defect. The plan is then
  a real motion — piecewise-quadratic q — and τ_k is exactly its inverse dynamics at t_k, which
  is what :meth:`rfp_sim.plan.trajectory.Trajectory.sample` reproduces for the simulator. Explicit
  Euler's kinematics admit no such motion: a smooth reference through its nodes needs torques
  that differ from the planned τ_k (tens of N m at N = 10).

* :math:`FK(q_1) = p_I`, :math:`FK(q_M) = p_F` (3 equalities each);
* the EE on the rectangle R at the interior nodes k = 3..M−1 (k = 2..M−1 for
  ``trapezoidal``): the plane equality :math:`n^\top (FK(q_k) - c) = 0` and the edges
  :math:`|u^\top(FK - c)| \le a`, :math:`|w^\top(FK - c)| \le b`. The end nodes are on R
  because p_I, p_F are given on R, and with Euler node 2 coincides with node 1
  (:math:`q_2 = q_1 + h v_1`, :math:`v_1 = 0`); repeating the plane equality there would make
  the constraint Jacobian rank-deficient (LICQ fails and IPOPT's multipliers diverge);
* :math:`v_1 = v_M = 0` as constraint rows, not as fixed variable bounds (daqp, the SQP's QP
  solver, fails on variables with equal lower and upper bounds); the bounds on q, v, τ as
  variable bounds;
* the arm can hold its final rest pose: :math:`\tau_{min} \le g(q_M) \le \tau_{max}`.

**One-sided torques.** With ``trapezoidal`` the acceleration, and so the torque of the
motion, jumps at every node: just after node k it is τ_k, just before it
:math:`M(q_k) a_{k-1} + h(q_k, v_k)` (g(q_1) at the first node, the rest before the start).
When :attr:`~rfp_sim.planners.problem.PlanningProblem.one_sided_margins` holds, these are
``before_tau``; they and the torque at the middle of each interval are kept within the
torque limits like τ_k, and g_E / g_F use both sides
(:mod:`rfp_sim.plan.margins` reports both).

**Node torques.** τ_M does not exist; objectives that sum over all M nodes (g_B, g_E, g_F)
use :math:`\bar\tau_M = g(q_M)`, the convention of :mod:`rfp_sim.plan.margins` (``node_tau``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as cs
import numpy as np

from rfp_sim.planners.problem import PlanningProblem
from rfp_sim.model.robot import Robot


@dataclass
class Block:
    """One named group of decision variables (rows, cols) with physical bounds.

    The solver sees ``sym``, the variable divided by ``scale`` (e.g. torques divided by their
    limits, so every variable is O(1)); ``expr = scale * sym`` is the physical quantity used in
    the constraints and objectives. ``lb``/``ub`` and all pack/unpack values are physical.
    """

    name: str
    sym: cs.SX
    lb: np.ndarray
    ub: np.ndarray
    scale: np.ndarray

    @property
    def expr(self) -> cs.SX:
        return cs.DM(self.scale) * self.sym


@dataclass(frozen=True)
class CallRows:
    r"""Rows ``start : start + size`` of g that are :math:`W \operatorname{vec}(fn(args)) + c(x)`
    with every argument and c affine in x: their Hessian is fn's, built once for all nodes
    (:mod:`rfp_sim.planners.derivatives.stage_hessian`). ``weights`` W is (size, outputs), or None for I."""

    start: int
    size: int
    fn: cs.Function
    args: tuple[cs.SX, ...]
    weights: np.ndarray | None = None
    affine: cs.SX | None = None


@dataclass
class Transcription:
    """An NLP under construction: variable blocks and constraint rows, all SX."""

    problem: PlanningProblem
    robot: Robot
    blocks: list[Block] = field(default_factory=list)
    rows: list[tuple[str, cs.SX, np.ndarray, np.ndarray]] = field(default_factory=list)
    calls: list[CallRows] = field(default_factory=list)

    # ------------------------------------------------------------------ building
    def add_variable(self, name: str, shape: tuple[int, int], lb: np.ndarray | float,
                     ub: np.ndarray | float, scale: np.ndarray | float = 1.0) -> cs.SX:
        """A new (rows, cols) block with element-wise physical bounds and scale (broadcast to
        its shape); returns the physical expression ``scale * sym``."""
        sym = cs.SX.sym(name, *shape)
        block = Block(name, sym, np.broadcast_to(lb, shape).astype(float),
                      np.broadcast_to(ub, shape).astype(float),
                      np.broadcast_to(scale, shape).astype(float))
        self.blocks.append(block)
        return block.expr

    def add_constraint(self, name: str, expr: cs.SX, lb: np.ndarray | Sequence[float] | float,
                       ub: np.ndarray | Sequence[float] | float) -> None:
        """Rows ``lb <= expr <= ub`` (expr flattened column-major)."""
        flat = cs.vec(expr)
        k = flat.shape[0]
        self.rows.append((name, flat, np.broadcast_to(lb, (k,)).astype(float),
                          np.broadcast_to(ub, (k,)).astype(float)))

    def add_call(self, name: str, fn: cs.Function, args: Sequence[cs.SX | np.ndarray],
                 lb: np.ndarray | Sequence[float] | float,
                 ub: np.ndarray | Sequence[float] | float, *,
                 weights: np.ndarray | None = None, affine: cs.SX | None = None) -> cs.SX:
        """Rows ``lb <= W vec(fn(*args)) + affine <= ub`` whose Hessian is taken per call
        (:class:`CallRows`); ``args`` and ``affine`` must be affine in x (a non-affine
        argument is still correct, only not cheaper). Returns the rows' expression."""
        out = cs.vertcat(*[cs.vec(o) for o in fn.call(list(args))])
        expr = out if weights is None else cs.mtimes(cs.DM(weights), out)
        if affine is not None:
            expr = expr + cs.vec(affine)
        start = sum(r[1].shape[0] for r in self.rows)
        self.add_constraint(name, expr, lb, ub)
        self.calls.append(CallRows(start, expr.shape[0], fn, tuple(cs.SX(a) for a in args),
                                   None if weights is None else np.asarray(weights, float),
                                   None if affine is None else cs.vec(affine)))
        return expr

    # ------------------------------------------------------------------ assembled NLP
    @property
    def x(self) -> cs.SX:
        return cs.vertcat(*[cs.vec(b.sym) for b in self.blocks])

    @property
    def lbx(self) -> np.ndarray:
        """Bounds of the solver's (scaled) variables."""
        return np.concatenate([(b.lb / b.scale).ravel(order="F") for b in self.blocks])

    @property
    def ubx(self) -> np.ndarray:
        return np.concatenate([(b.ub / b.scale).ravel(order="F") for b in self.blocks])

    @property
    def g(self) -> cs.SX:
        return cs.vertcat(*[r[1] for r in self.rows])

    @property
    def lbg(self) -> np.ndarray:
        return np.concatenate([r[2] for r in self.rows])

    @property
    def ubg(self) -> np.ndarray:
        return np.concatenate([r[3] for r in self.rows])

    def pack(self, values: dict[str, np.ndarray]) -> np.ndarray:
        """Physical block values (by name, each of its block's shape) → the solver's x."""
        return np.concatenate([(np.asarray(values[b.name], float).reshape(b.sym.shape)
                                / b.scale).ravel(order="F") for b in self.blocks])

    def unpack(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """The solver's x → physical block arrays, each of its block's shape."""
        out, start = {}, 0
        x = np.asarray(x, float).ravel()
        for b in self.blocks:
            size = b.sym.numel()
            out[b.name] = x[start:start + size].reshape(b.sym.shape, order="F") * b.scale
            start += size
        return out

    def constraint_violation(self, x: np.ndarray) -> float:
        """Largest violation at the solver's x of the rows and of the physical bounds
        [mixed units: m, rad, rad/s, N m; defect rows are in N m]."""
        g = np.asarray(cs.Function("g", [self.x], [self.g])(x)).ravel()
        viol_g = np.maximum(self.lbg - g, g - self.ubg)
        phys = np.concatenate([v.ravel(order="F") for v in self.unpack(x).values()])
        lb = np.concatenate([b.lb.ravel(order="F") for b in self.blocks])
        ub = np.concatenate([b.ub.ravel(order="F") for b in self.blocks])
        viol_x = np.maximum(lb - phys, phys - ub)
        return float(max(0.0, viol_g.max(initial=0.0), viol_x.max(initial=0.0)))


@dataclass(frozen=True)
class TrajectoryVariables:
    """The trajectory part of the NLP: q, v (n, M), τ (n, M−1), node torques (n, M), J_k."""

    q: cs.SX
    v: cs.SX
    tau: cs.SX
    node_tau: cs.SX  # (n, M): τ_1..τ_{M-1}, then g(q_M)
    jacobians: tuple[cs.SX, ...]  # M × (m, n) EE linear Jacobians
    #: (n, M) torque of the motion just before each node, or None unless the problem asks
    #: for one-sided margins: g(q_1), then M(q_k) a_{k-1} + h(q_k, v_k)
    before_tau: cs.SX | None = None


def transcribe(problem: PlanningProblem, robot: Robot) -> tuple[Transcription, TrajectoryVariables]:
    """Variables, dynamics defects, task constraints and bounds (see the module docstring)."""
    dyn = robot.casadi
    lim = robot.limits
    n, M, h = robot.nq, problem.num_points, problem.step_s
    board = problem.task.whiteboard
    v_max = lim.v_max * problem.velocity_scale
    tau_lo, tau_hi = torque_bounds(problem, robot)

    nlp = Transcription(problem, robot)
    tau_ref = np.maximum(np.abs(tau_lo), np.abs(tau_hi))  # (n,) [N m]
    inset = problem.range_headroom_rad
    q = nlp.add_variable("q", (n, M), (lim.q_min + inset)[:, None], (lim.q_max - inset)[:, None])
    v = nlp.add_variable("v", (n, M), -v_max[:, None], v_max[:, None])
    tau = nlp.add_variable("tau", (n, M - 1), tau_lo[:, None], tau_hi[:, None],
                           scale=tau_ref[:, None])

    zero = np.zeros(n)
    nlp.add_constraint("rest_start", v[:, 0], 0.0, 0.0)  # v_1 = v_M = 0 (paper eq. 10)
    nlp.add_constraint("rest_end", v[:, -1], 0.0, 0.0)
    trapezoidal = problem.integrator == "trapezoidal"
    for k in range(M - 1):
        accel = (v[:, k + 1] - v[:, k]) / h
        step = 0.5 * (v[:, k] + v[:, k + 1]) if trapezoidal else v[:, k]
        nlp.add_constraint(f"euler_q_{k}", q[:, k + 1] - q[:, k] - h * step, 0.0, 0.0)
        nlp.add_call(f"euler_v_{k}", dyn.inverse_dynamics, (q[:, k], v[:, k], accel), 0.0, 0.0,
                     affine=-tau[:, k])
        # (the torque defect stays in N m: a residual δ changes v_{k+1} by h M⁻¹ δ)

    ee = dyn.ee_position
    nlp.add_call("ee_start", ee, (q[:, 0],), problem.task.p_start_m, problem.task.p_start_m)
    nlp.add_call("ee_end", ee, (q[:, -1],), problem.task.p_end_m, problem.task.p_end_m)
    centre, normal, u_axis, w_axis = board.center, board.normal, board.u, board.w
    first = 1 if trapezoidal else 2  # Euler: node 2 equals node 1 (q_2 = q_1 + h v_1, v_1 = 0)
    # rows n·(p − c) = 0, |u·(p − c)| <= a, |w·(p − c)| <= b, written as bounds on n·p, u·p, w·p
    plane, edges = normal @ centre, np.array([u_axis @ centre, w_axis @ centre])
    half, edge_axes = np.array([board.half_width_m, board.half_height_m]), np.vstack([u_axis,
                                                                                       w_axis])
    for k in range(first, M - 1):
        nlp.add_call(f"board_plane_{k}", ee, (q[:, k],), plane, plane, weights=normal[None, :])
        nlp.add_call(f"board_edges_{k}", ee, (q[:, k],), edges - half, edges + half,
                     weights=edge_axes)

    # g(q_M): holding torque of the rest pose
    hold = nlp.add_call("hold_final", dyn.bias_forces, (q[:, -1], zero), tau_lo, tau_hi)
    before = None
    if problem.one_sided_margins:  # the acceleration jumps at each node of a trapezoidal plan
        # the motion's torque just before each node stays within the limits too (just after
        # node k it is τ_k, bounded as a variable), and at the middle of each interval
        # (q quadratic, a = a_k); one call per node, in node order
        before = cs.horzcat(dyn.bias_forces(q[:, 0], zero), *[
            nlp.add_call(f"tau_before_{k}", dyn.inverse_dynamics,
                         (q[:, k], v[:, k], (v[:, k] - v[:, k - 1]) / h), tau_lo, tau_hi)
            for k in range(1, M)])
        for k in range(M - 1):
            v_mid = 0.5 * (v[:, k] + v[:, k + 1])
            nlp.add_call(f"tau_middle_{k}", dyn.inverse_dynamics,
                         (q[:, k] + 0.25 * h * (v[:, k] + v_mid), v_mid,
                          (v[:, k + 1] - v[:, k]) / h), tau_lo, tau_hi)
    variables = TrajectoryVariables(
        q=q, v=v, tau=tau, node_tau=cs.horzcat(tau, hold),
        jacobians=tuple(dyn.ee_jacobian(q[:, k]) for k in range(M)), before_tau=before)
    return nlp, variables


def torque_limits(problem: PlanningProblem, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """(τ_min, τ_max) [N m] after ``torque_scale``, each (n,): the limits the objectives'
    residuals and margins are measured against."""
    s = problem.torque_scale
    return robot.limits.tau_min * s, robot.limits.tau_max * s


def torque_bounds(problem: PlanningProblem, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The planned torques' bounds (1 − r)(τ_min, τ_max) [N m], each (n,): the fraction r =
    ``torque_headroom`` of the limits is left to the tracking controller's feedback."""
    tau_min, tau_max = torque_limits(problem, robot)
    keep = 1.0 - problem.torque_headroom
    return keep * tau_min, keep * tau_max
