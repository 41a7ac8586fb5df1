r"""Margins: largest-ball radii of the residual force polytope, of a plan and of logged states.

The **margin** [N] of a state is the radius of the largest EE-centred ball inside the residual
force polytope :math:`P'(q, \tau)`: the magnitude of the largest force from *any* direction
the arm can resist within its torque limits while it needs τ for its own motion (paper §5.1;
the closed forms of :mod:`rfp_sim.polytope`).

**Node torques** (the one convention of the project). A plan on M nodes has torques
:math:`\tau_1..\tau_{M-1}`; at the last node the torque is the holding torque of the final
rest pose, :math:`\bar\tau_M = g(q_M) = h(q_M, 0)` (v_M = 0), which is also what a tracking
controller applies once the plan has ended. :func:`node_torques` builds
:math:`\bar\tau = [\tau_1, .., \tau_{M-1}, g(q_M)]`; the planner's symbolic node torques
(:mod:`rfp_sim.planners.transcription`) follow the same rule.

* :func:`plan_margins` — per node of a planned trajectory (the evaluation of the paper's §7.2),
  with the robot's physical torque limits (not a planning ``torque_scale``). Used by
  ``rfp-sim margins`` and the planner tests; :func:`node_margins` is its node part alone
  (the recordings' planned-margin points). It also reports the margins **along the motion**
  :meth:`~rfp_sim.plan.trajectory.Trajectory.sample` reproduces, with torque
  :math:`\tau(t) = M(q)\,a + h(q, v)` of that motion: at each node both one-sided values
  (``margin_before_n`` with the acceleration of the interval that ends there, g(q_1) at the
  first node where the arm rests before the start; ``margin_after_n`` with the interval that
  starts there, g(q_M) at the last) — a trapezoidal plan's acceleration jumps at every node —
  and the minimum and time-mean over the whole motion, the rest poses at both ends included.
  The minimum is found on a grid of :data:`GRID_POINTS` per interval refined by a bounded
  scalar search around each interval's smallest grid value; the mean is Simpson's rule on
  that grid.
* :func:`state_margins` — per logged simulator state, built on the **required torque**
  :math:`\tau_{req} = M(q)\,a_{ref} + h(q, v)` of the plant: the torque this state needs to
  follow the reference, before feedback and before any disturbance. Not τ_cmd: under a force f
  the controller already commands about :math:`\tau_{req} - J^\top f`, so a polytope built on
  τ_cmd would count f twice. ``inside_exact`` (f ∈ A(q, τ_req)) says whether computed torque
  can balance f within the limits, i.e. it predicts saturation. The **directional margins**
  ``directional_margin_exact_n`` / ``_pinv_n`` are the largest magnitude along the current
  force's direction f/|f| that stays in the exact / pinv set
  (:func:`~rfp_sim.polytope.directional_margin`): |f| above the exact one means f is outside,
  whereas the margin (ball radius, the worst direction) can be far below |f| for an
  admissible push from a strong direction.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import minimize_scalar

from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.polytope import Ball, largest_ball
from rfp_sim.polytope.compiled_margins import StateMargins as StateMargins
from rfp_sim.polytope.compiled_margins import state_margin_arrays

#: Grid points per interval (odd, for Simpson's rule) of the margins along the motion.
GRID_POINTS = 17


class NodeMargins(NamedTuple):
    """Margins of a plan [N]: at the node torques τ̄_k ``margin_n`` (M,) with unit worst
    ``direction`` (M, m); along the motion, both one-sided values at each node (M,) and the
    minimum (at ``motion_min_t_s`` [s]) and time-mean over the motion."""

    t: np.ndarray
    margin_n: np.ndarray
    direction: np.ndarray
    margin_before_n: np.ndarray
    margin_after_n: np.ndarray
    motion_min_n: float
    motion_min_t_s: float
    motion_mean_n: float

    @property
    def mean_n(self) -> float:
        """Mean over the nodes [N]."""
        return float(np.mean(self.margin_n))

    @property
    def min_n(self) -> float:
        """Smallest node margin [N]."""
        return float(np.min(self.margin_n))

    @property
    def area_n_s(self) -> float:
        """Area under the margin curve over the motion [N s]: time-mean times duration."""
        return self.motion_mean_n * float(self.t[-1] - self.t[0])


def stack_node_torques(tau: np.ndarray, q_end: np.ndarray, robot: Robot) -> np.ndarray:
    """τ̄ (M, n) [N m] from the plan's τ (M−1, n) and the final configuration q_M (n,)."""
    return np.vstack([tau, robot.gravity_torques(q_end)[None, :]])


def node_torques(traj: Trajectory, robot: Robot) -> np.ndarray:
    """τ̄ (M, n) [N m]: τ_1..τ_{M−1} of the plan, then g(q_M)."""
    return stack_node_torques(traj.tau, traj.q[-1], robot)


def node_margins(traj: Trajectory, robot: Robot, method: str = "exact", *,
                 residual: bool = True) -> Ball:
    """Largest balls of P'(q_k, τ̄_k) (of P(q_k) with ``residual=False``) at the M nodes alone:
    radius (M,) [N] and unit worst direction (M, m) — :func:`plan_margins` without the
    motion."""
    traj.check_robot(robot)
    lim = robot.limits
    jac = robot.ee_jacobians(traj.q)  # (M, m, n)
    tau = node_torques(traj, robot) if residual else None
    return largest_ball(jac, tau, lim.tau_min, lim.tau_max, method)


def plan_margins(traj: Trajectory, robot: Robot, method: str = "exact", *,
                 residual: bool = True) -> NodeMargins:
    """Margins of P'(q, τ) (of P(q) with ``residual=False``) at the nodes and along the
    motion (module docstring)."""
    lim = robot.limits
    ball = node_margins(traj, robot, method, residual=residual)
    tau = node_torques(traj, robot) if residual else None
    jac_end = robot.ee_jacobian(traj.q[-1])  # (m, n)

    def margin(t: np.ndarray, side: str) -> np.ndarray:  # along the motion, (K,) [N]
        return motion_margins(traj, robot, t, method, side=side, residual=residual)

    t = traj.t
    rest_start = float(margin(t[:1], "left")[0])  # at rest before t_1: g(q_1)
    rest_end = float(largest_ball(jac_end, None if tau is None else tau[-1], lim.tau_min,
                                  lim.tau_max, method).radius_n)
    s = np.linspace(0.0, 1.0, GRID_POINTS)
    grid = t[:-1, None] + s[None, :] * np.diff(t)[:, None]  # (M-1, S) [s]
    values = np.concatenate([margin(grid[:, :1], "right")[:, None],
                             margin(grid[:, 1:], "left").reshape(len(grid), -1)], axis=1)
    before = np.concatenate([[rest_start], values[:, -1]])
    after = np.concatenate([values[:, 0], [rest_end]])
    best_t, best = float(t[0]), rest_start
    if rest_end < best:
        best_t, best = float(t[-1]), rest_end
    for j, row in enumerate(values):
        i = int(np.argmin(row))
        if row[i] < best:
            best_t, best = float(grid[j, i]), float(row[i])
        lo, hi = grid[j, max(i - 1, 0)], grid[j, min(i + 1, GRID_POINTS - 1)]
        found = minimize_scalar(lambda x: float(margin(np.array([x]), "left")[0]),
                                bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-10 * (1.0 + abs(hi))})
        if found.fun < best:
            best_t, best = float(found.x), float(found.fun)
    h = np.diff(t)[:, None]
    simpson = (values[:, :-1:2] + 4.0 * values[:, 1::2] + values[:, 2::2]).sum(axis=1)
    mean = float(np.sum(h[:, 0] * simpson / (3.0 * (GRID_POINTS - 1))) / traj.duration)
    return NodeMargins(t.copy(), np.asarray(ball.radius_n), np.asarray(ball.direction),
                       before, after, best, best_t, mean)


def motion_margins(traj: Trajectory, robot: Robot, t: np.ndarray, method: str = "exact", *,
                   side: str = "right", residual: bool = True) -> np.ndarray:
    """Margins (K,) [N] of the motion :meth:`~rfp_sim.plan.trajectory.Trajectory.sample` gives at
    times t (K,) [s] (``side`` as there), with τ(t) = M(q)a + h(q, v) of that motion."""
    lim = robot.limits
    ref = traj.sample(np.asarray(t, float).ravel(), side)
    J = robot.ee_jacobians(ref.q)  # (K, m, n)
    torque = robot.inverse_dynamics_rows(*ref)
    return np.asarray(largest_ball(J, torque if residual else None, lim.tau_min,
                                   lim.tau_max, method).radius_n)


def state_margins(robot: Robot, jac_full: np.ndarray, tau_required: np.ndarray,
                  f_world: np.ndarray, *, directional: bool = True) -> StateMargins:
    """Margins of K states: jac_full (K, 3, n) EE point Jacobians, τ_req (K, n) [N m],
    f_world (K, 3) [N]; one :func:`~rfp_sim.polytope.compiled_margins.state_margin_arrays`
    call (compiled where built, each method's rows built once; the directional margins are
    skipped with ``directional=False``: NaN)."""
    lim = robot.limits
    axes = list(robot.task_axes)
    J = jac_full[:, axes, :]  # (K, m, n)
    if J.shape[0] == 0:
        return StateMargins.undefined(0)
    found = state_margin_arrays(J, tau_required, lim.tau_min, lim.tau_max, f_world[:, axes],
                                directional=directional)
    return found
