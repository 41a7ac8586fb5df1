"""The paper's objectives evaluated numerically on a finished plan (no CasADi), for tests."""

from __future__ import annotations

import numpy as np

from rfp_sim.planners.objectives.ball_rows import active_columns
from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import node_torques
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.polytope import Cone, cone_volume, largest_ball


def _sides(traj: Trajectory, robot: Robot, one_sided: bool) -> list[np.ndarray]:
    """Node torques (M, n), and the motion's torques just before each node if one-sided."""
    sides = [node_torques(traj, robot)]
    if one_sided:
        acc = np.diff(traj.v, axis=0) / np.diff(traj.t)[:, None]
        sides.append(np.stack([robot.gravity_torques(traj.q[0])] + [
            robot.inverse_dynamics(traj.q[k], traj.v[k], acc[k - 1])
            for k in range(1, traj.num_nodes)]))
    return sides


def objective_value(name: str, traj: Trajectory, robot: Robot, *, one_sided: bool = True,
                    cone: Cone | None = None) -> float:
    """g_A … g_F of ``traj`` in the paper's units (gE/gF one-sided for trapezoidal plans)."""
    lim = robot.limits
    jac = np.stack([robot.ee_jacobian(q) for q in traj.q])  # (M, 3, n)
    one_sided = one_sided and traj.integrator == "trapezoidal"
    tau = node_torques(traj, robot)
    if name == "gA":
        return float(np.sum(traj.tau ** 2))
    if name == "gB":
        return float(np.sum((tau - lim.tau_max) ** 2))
    if name == "gB_sym":
        rho2 = (0.5 * (lim.tau_max - lim.tau_min)) ** 2
        return float(np.sum((lim.tau_max - tau) * (tau - lim.tau_min) / rho2))
    if name == "gC":
        w2 = 1.0 / np.maximum(np.abs(lim.tau_min), np.abs(lim.tau_max)) ** 2
        return float(np.sum(np.sqrt(np.linalg.det(np.einsum("kin,n,kjn->kij", jac, w2, jac)))))
    if name == "gD":
        return float(np.sum(largest_ball(jac, None, lim.tau_min, lim.tau_max).radius_n))
    if name == "gE":
        radii = [largest_ball(jac, t, lim.tau_min, lim.tau_max).radius_n
                 for t in _sides(traj, robot, one_sided)]
        return float(np.sum(np.min(radii, axis=0)))
    cols = list(active_columns(robot))
    cone = cone or Cone.from_angle(0.0, 30.0)
    volumes = [cone_volume(jac[:, :, cols], t[:, cols], lim.tau_min[cols], lim.tau_max[cols],
                           cone) for t in _sides(traj, robot, one_sided)]
    return float(np.sum(np.mean(volumes, axis=0)))
