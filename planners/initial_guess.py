r"""Initial guesses: inverse kinematics at p_I and p_F, interpolated in joint space; warm starts.

**IK.** For a target p the guess solves the small NLP (IPOPT, exact Hessian)

.. math::

    \min_q \lVert q - q_{seed} \rVert^2 \quad \text{s.t.} \quad FK(q) = p, \;
    q_{min} \le q \le q_{max}

from the documented seed :data:`SEED_CONFIGURATION` — elbow bent, wrist bent, flange toward
the board — with joint 1 turned toward the target, :math:`q_{seed,1} = \operatorname{atan2}
(p_y, p_x)`. The wrist is bent (q_6 = 0.8 rad) so that the guess is away from the singular
straight wrist.

**Guesses.** Both fill :math:`v_k = (q_{k+1} - q_k)/h` for k < M, :math:`v_M = 0`, and
:math:`\tau_k` by inverse dynamics with :math:`a_k = (v_{k+1} - v_k)/h`, so every Euler
defect holds exactly. For the ``trapezoidal`` integrator the velocities are central
differences :math:`(q_{k+1} - q_{k-1})/2h` (v_1 = v_M = 0), close to but not exactly on its
kinematic defects.

* :func:`board_path_guess` (default): IK at every node of the straight EE path on the board,
  each seeded by the previous node; feasible except possibly for v/τ bounds. The SQP solver
  needs a feasible start on this problem (from the joint-space guess its QPs blow up).
* :func:`ik_guess`: IK at p_I and p_F only, linear in joint space; violates v_1 = 0 and the
  board constraints between the end nodes.

**g_F with the pinv polytope.** The zonotope's volume
:math:`8 \sum_{i<j<k} \rho_i \rho_j \rho_k |\det(g_i, g_j, g_k)|` has a kink wherever two
generators are parallel, and the seed's zeros (q_3 = q_5 = 0) make J_1 ∥ J_3 on the LWR: its
board path would start exactly on the kink. For that problem every seed joint is moved by
:data:`PINV_VOLUME_SEED_OFFSET_RAD` first (the guess still satisfies every equality). Measured
on 12 pinv g_F plans at N = 10 (0°, 90°, 315°; both integrators and payloads): median 62 → 44
iterations, and the one plan that needed a second start no longer does.
"""

from __future__ import annotations

import casadi as cs
import numpy as np

from rfp_sim.planners.problem import PlanningProblem
from rfp_sim.errors import PlanningFailed
from rfp_sim.model.robot import Robot
from rfp_sim.plan.node_times import uniform_node_times
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.process.interrupts import deferred_signals

#: Seed of the IK (7-DoF arms) [rad]; joint 1 is replaced by the target's azimuth.
SEED_CONFIGURATION = np.array([0.0, 0.4, 0.0, -1.6, 0.0, 0.8, 0.0])
#: Offset of every seed joint [rad] for g_F with the pinv polytope (module docstring).
PINV_VOLUME_SEED_OFFSET_RAD = 1e-3


def seed_for(robot: Robot, target_m: np.ndarray) -> np.ndarray:
    """The IK seed (n,) [rad] for ``target_m``: :data:`SEED_CONFIGURATION`, turned toward it."""
    seed = np.zeros(robot.nq)
    k = min(robot.nq, SEED_CONFIGURATION.size)
    seed[:k] = SEED_CONFIGURATION[:k]
    seed[0] = np.arctan2(target_m[1], target_m[0])
    return np.clip(seed, robot.limits.q_min, robot.limits.q_max)


class IkSolver:
    """Position IK nearest a seed, :math:`\\min_q \\lVert q - q_{seed} \\rVert^2` s.t.
    :math:`FK(q) = p`, built once per robot (target and seed are NLP parameters)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        n = robot.nq
        q = cs.SX.sym("q", n)
        par = cs.SX.sym("p", 3 + n)  # target (3), seed (n)
        err = robot.casadi.ee_position(q) - par[:3]
        self.solver = cs.nlpsol(
            "ik", "ipopt", {"x": q, "p": par, "f": cs.sumsqr(q - par[3:]), "g": err},
            {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
             "ipopt.max_iter": 200, "ipopt.tol": 1e-12})

    def __call__(self, target_m: np.ndarray, seed: np.ndarray | None = None,
                 tol_m: float = 1e-6) -> np.ndarray:
        """Configuration (n,) [rad] with the EE at ``target_m`` (3,) [m], nearest ``seed``.

        Raises :class:`~rfp_sim.errors.PlanningFailed` when the target is out of reach.
        """
        robot = self.robot
        target = np.asarray(target_m, float)
        q0 = seed_for(robot, target) if seed is None else np.asarray(seed, float)
        # held: IPOPT polls Python's signals, and an interrupt it caught would be lost
        with deferred_signals():
            sol = self.solver(x0=q0, p=np.concatenate([target, q0]), lbx=robot.limits.q_min,
                              ubx=robot.limits.q_max, lbg=0.0, ubg=0.0)
        q_sol = np.asarray(sol["x"]).ravel()
        miss = float(np.linalg.norm(robot.ee_position(q_sol) - target))
        if miss > tol_m:
            status = self.solver.stats()["return_status"]
            raise PlanningFailed(
                f"inverse kinematics cannot reach {np.round(target, 4).tolist()} m with "
                f"{robot.name} (IK solver status {status}, closest miss {miss:.3g} m)",
                stats={"status": status, "ik_miss_m": miss})
        return q_sol


def inverse_kinematics(robot: Robot, target_m: np.ndarray,
                       seed: np.ndarray | None = None) -> np.ndarray:
    """One-off :class:`IkSolver` call (see there)."""
    return IkSolver(robot)(target_m, seed)


def _from_joint_path(robot: Robot, problem: PlanningProblem, q: np.ndarray
                     ) -> dict[str, np.ndarray]:
    """Blocks with v, τ that satisfy every Euler defect exactly for the node path q (M, n)."""
    M, h = problem.num_points, problem.step_s
    v = np.zeros_like(q)
    if problem.integrator == "trapezoidal":
        v[1:-1] = (q[2:] - q[:-2]) / (2 * h)  # central differences; v_1 = v_M = 0
    else:
        v[:-1] = np.diff(q, axis=0) / h  # q_{k+1} = q_k + h v_k; v_M = 0
    tau = np.array([robot.inverse_dynamics(q[k], v[k], (v[k + 1] - v[k]) / h)
                    for k in range(M - 1)])  # (M-1, n)
    return {"q": q.T, "v": v.T, "tau": tau.T}


def timing(num_points: int) -> np.ndarray:
    """Path parameter s_k ∈ [0, 1] of the board-path guess: s_1 = s_2 = 0 (so v_1 = 0), then
    the smoothstep :math:`3\\sigma^2 - 2\\sigma^3`, :math:`\\sigma = (k-2)/(M-2)`."""
    sigma = np.concatenate([[0.0], np.linspace(0.0, 1.0, num_points - 1)])
    return 3 * sigma**2 - 2 * sigma**3


def interpolate(robot: Robot, problem: PlanningProblem, q_start: np.ndarray,
                q_end: np.ndarray) -> dict[str, np.ndarray]:
    """Joint-space guess: q_k linear from q_start to q_end (M, n), v and τ as in the docstring."""
    s = np.linspace(0.0, 1.0, problem.num_points)[:, None]
    return _from_joint_path(robot, problem, (1 - s) * q_start + s * q_end)


def ik_guess(robot: Robot, problem: PlanningProblem) -> dict[str, np.ndarray]:
    """IK at p_I and p_F from the seed, interpolated linearly in joint space."""
    ik = IkSolver(robot)
    q_start = ik(problem.task.p_start_m)
    q_end = ik(problem.task.p_end_m, seed=q_start)
    return interpolate(robot, problem, q_start, q_end)


def board_path_guess(robot: Robot, problem: PlanningProblem) -> dict[str, np.ndarray]:
    """Feasible guess: IK at every node of the straight board path p_I → p_F (default).

    :math:`p_k = p_I + s_k (p_F - p_I)` with :func:`timing`; each IK is seeded with the
    previous node's solution (the first with the documented seed), so the joint path is
    continuous. The guess satisfies all equality constraints (Euler, endpoints, board
    plane) and v_1 = v_M = 0; only velocity or torque bounds can be violated.
    """
    ik = IkSolver(robot)
    p0, p1 = problem.task.p_start_m, problem.task.p_end_m
    q, seed = [], None
    if problem.objective == "gF" and problem.polytope == "pinv":  # off the kink (module doc)
        seed = np.clip(seed_for(robot, p0) + PINV_VOLUME_SEED_OFFSET_RAD, robot.limits.q_min,
                       robot.limits.q_max)
    for s in timing(problem.num_points):
        seed = ik(p0 + s * (p1 - p0), seed=seed)
        q.append(seed)
    return _from_joint_path(robot, problem, np.array(q))


def warm_start_guess(robot: Robot, problem: PlanningProblem,
                     traj: Trajectory) -> dict[str, np.ndarray]:
    """Blocks from a trajectory file, resampled (cubic Hermite) when its node count differs."""
    traj.check_robot(robot, source="warm start", content=False)  # a guess: any payload/board
    M = problem.num_points
    if traj.num_nodes == M:
        return {"q": traj.q.T, "v": traj.v.T, "tau": traj.tau.T}
    t = uniform_node_times(traj.duration, M - 1, float(traj.t[0]))
    ref = traj.sample(t)
    return {"q": ref.q.T, "v": ref.v.T, "tau": traj.nominal_torque(t[:-1]).T}
