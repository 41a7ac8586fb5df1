r"""The paper's static torque check (eq. 2): the torques a plan needs under a force profile.

The arm follows the planned motion under a force f [N] that the environment exerts on the EE
point when the joints supply (dynamics :math:`M\dot v + h = \tau + J^T f`)

.. math:: \tau^{static}_k = \bar\tau_k - J_k^T f(t_k)

at each node k, with :math:`\bar\tau_k` the node torque (the plan's τ_k, and the holding torque
g(q_M) at the last node — :func:`~rfp_sim.plan.margins.node_torques`) and J_k the 3×n linear
Jacobian of the EE point at q_k in world axes. This is the check of the paper's §7.3 (Figs 9–10):
static, node by node, no feedback and no deflection — the closed loop measures the rest.

Each torque is normalised by its limits with the map that sends τ_min to −1 and τ_max to +1,

.. math:: \rho_i = \frac{\tau_i - \tfrac12(\tau_{max,i} + \tau_{min,i})}
                        {\tfrac12(\tau_{max,i} - \tau_{min,i})}

(:math:`\rho = \tau / \tau_{lim}` for symmetric limits); :math:`|\rho| > 1` is outside the limits.
Force times are measured from the plan's first node, as in the simulator.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rfp_sim.disturbance.profiles import Disturbance
from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.margins import node_torques
from rfp_sim.plan.trajectory import Trajectory


def torque_ratio(tau: np.ndarray, tau_min: np.ndarray, tau_max: np.ndarray) -> np.ndarray:
    """ρ (…, n): τ [N m] mapped affinely so that τ_min → −1 and τ_max → +1 (module docstring)."""
    lo, hi = np.asarray(tau_min, dtype=float), np.asarray(tau_max, dtype=float)
    half = 0.5 * (hi - lo)
    if np.any(half <= 0):
        raise RfpSimError(f"torque limits must satisfy tau_min < tau_max, got {lo}, {hi}")
    return (np.asarray(tau, dtype=float) - 0.5 * (hi + lo)) / half


class StaticTorques(NamedTuple):
    """Eq. 2 at the M nodes of a plan: n joints, forces and torques per node."""

    t: np.ndarray  # (M,) [s] node times
    force_world_n: np.ndarray  # (M, 3) [N] f(t_k), world frame
    tau_nm: np.ndarray  # (M, n) [N m] τ̄_k − J_kᵀ f(t_k)
    ratio: np.ndarray  # (M, n) τ normalised by the limits: ±1 on them
    exceeds: np.ndarray  # (M, n) bool: τ < τ_min or τ > τ_max

    @property
    def peak_ratio(self) -> np.ndarray:
        """max_k |ρ_k,i| per joint, (n,)."""
        return np.max(np.abs(self.ratio), axis=0)

    @property
    def within_limits(self) -> bool:
        """True when no node needs a torque outside the limits."""
        return not bool(np.any(self.exceeds))

    def violations(self) -> list[tuple[int, int]]:
        """(node, joint) index pairs, 0-based, where the limits are exceeded, node-major."""
        return [(int(k), int(i)) for k, i in np.argwhere(self.exceeds)]


def node_forces(traj: Trajectory, force: Disturbance | np.ndarray) -> np.ndarray:
    """f(t_k) (M, 3) [N]: a disturbance sampled at the nodes, or an (M, 3) array checked."""
    if isinstance(force, Disturbance):
        f = np.asarray(force.force_world(traj.t - traj.t[0]), dtype=float)
    else:
        f = np.asarray(force, dtype=float)
    if f.shape != (traj.num_nodes, 3) or not np.all(np.isfinite(f)):
        raise RfpSimError(f"forces must be finite and of shape ({traj.num_nodes}, 3) "
                          f"(one world-frame force per node), got {f.shape}")
    return f


def static_torques(traj: Trajectory, robot: Robot,
                   force: Disturbance | np.ndarray) -> StaticTorques:
    """τ̄_k − J_kᵀ f(t_k) at every node of ``traj`` on ``robot``, normalised by its limits.

    ``force`` is a :class:`~rfp_sim.disturbance.profiles.Disturbance` (sampled at the node times,
    counted from the first node) or the node forces (M, 3) [N] themselves.
    """
    traj.check_robot(robot)
    f = node_forces(traj, force)  # (M, 3)
    jac = robot.ee_jacobians(traj.q, full=True)  # (M, 3, n)
    tau = node_torques(traj, robot) - np.einsum("kmn,km->kn", jac, f)  # (M, n)
    lim = robot.limits
    return StaticTorques(t=traj.t.copy(), force_world_n=f, tau_nm=tau,
                         ratio=torque_ratio(tau, lim.tau_min, lim.tau_max),
                         exceeds=(tau < lim.tau_min) | (tau > lim.tau_max))
