r"""The rule that picks ``rfp-sim demo``'s push: where g_E's plan reaches furthest beyond g_A's.

The demo shows the paper's impulse (§7.3: 350 N peak at t = 0.5 s) on a torque-minimal plan
(g_A) and on a residual-polytope plan (g_E). Its push direction is not picked by hand but by a
rule applied to whichever two plans are current:

    **the unit force direction û (world) that maximises the gap**
    :math:`s^*_E(\hat u) - s^*_A(\hat u)` **between the two plans' static directional margins
    at the push's peak time t_p,**

where :math:`s^*_X(\hat u)` [N] is the largest force along û inside the exact residual force
polytope :math:`P'(q_X(t_p), \tau_X(t_p))` of plan X (:func:`rfp_sim.polytope.
directional_margin`), at the configuration of the motion the plan describes
(:meth:`~rfp_sim.plan.trajectory.Trajectory.sample`) and its torque
:math:`\tau = M(q)\,a + h(q, v)`. Where the acceleration jumps at t_p (a node of a
trapezoidal plan) the smaller of the two one-sided margins counts. The maximum is taken over
a Fibonacci lattice of :data:`LATTICE_POINTS` unit directions, refined by a Nelder–Mead search
in (azimuth, elevation) from the lattice's best point.

The rule uses neither the peak magnitude nor a simulation, so whether the push so chosen
separates the two plans (g_A cannot resist it, g_E can) is a test of the plans, not of the
choice: ``rfp-sim reproduce`` runs that test.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import minimize

from rfp_sim.errors import RfpSimError
from rfp_sim.model.robot import Robot
from rfp_sim.plan.trajectory import Trajectory
from rfp_sim.polytope import directional_margin

#: The paper's impulse peaks at t = 0.5 s after the start (§7.3, Fig. 9) [s].
PAPER_PEAK_TIME_S = 0.5
#: Directions of the lattice the maximum is sought on.
LATTICE_POINTS = 2000


class DemoPush(NamedTuple):
    """The push the rule picks and the margins behind it."""

    direction_world: np.ndarray  # (3,) unit force direction, world axes
    peak_time_s: float  # t_p after the plans' first node [s]
    margin_a_n: float  # s*_A(û) [N], plan A's static directional margin at t_p
    margin_e_n: float  # s*_E(û) [N]

    @property
    def gap_n(self) -> float:
        """s*_E(û) − s*_A(û) [N], the maximised gap."""
        return self.margin_e_n - self.margin_a_n


def fibonacci_directions(count: int) -> np.ndarray:
    """``count`` unit vectors (count, 3) spread evenly over the sphere (golden-angle
    spiral)."""
    if count < 1:
        raise RfpSimError(f"count must be >= 1 direction, got {count}")
    k = np.arange(count) + 0.5
    z = 1.0 - 2.0 * k / count
    azimuth = np.pi * (1.0 + 5.0**0.5) * k
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(azimuth), r * np.sin(azimuth), z], axis=1)


def _states(robot: Robot, traj: Trajectory, t_s: float) -> tuple[np.ndarray, np.ndarray]:
    """EE Jacobians (2, 3, n) and torques (2, n) of the motion at t_s, both sides."""
    jac, torque = [], []
    for side in ("left", "right"):
        ref = traj.sample(t_s, side)
        jac.append(robot.ee_jacobian(ref.q))
        torque.append(robot.inverse_dynamics(ref.q, ref.v, ref.a))
    return np.stack(jac), np.stack(torque)


def static_directional_margins(robot: Robot, traj: Trajectory, peak_time_s: float,
                               directions: np.ndarray) -> np.ndarray:
    """s*(û) [N] of ``traj`` at ``peak_time_s`` after its first node for each unit direction
    (D, 3): the smaller one-sided exact directional margin there, (D,)."""
    if robot.task_dim != 3:
        raise RfpSimError(f"the demo's push is a 3-D force; robot {robot.name!r} has a "
                          f"task space of dimension {robot.task_dim}")
    traj.check_robot(robot)
    jac, torque = _states(robot, traj, float(traj.t[0]) + peak_time_s)
    u = np.asarray(directions, dtype=float).reshape(-1, 3)  # (D, 3)
    lim = robot.limits
    sides = [np.asarray(directional_margin(np.repeat(jac[i][None], len(u), 0),
                                           np.repeat(torque[i][None], len(u), 0),
                                           lim.tau_min, lim.tau_max, u, "exact"))
             for i in range(2)]
    return np.minimum(*sides)


def _unit_from_angles(angles: np.ndarray) -> np.ndarray:
    azimuth, elevation = angles
    return np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
                     np.sin(elevation)])


def demo_push(robot: Robot, plan_a: Trajectory, plan_e: Trajectory, *,
              peak_time_s: float = PAPER_PEAK_TIME_S,
              lattice_points: int = LATTICE_POINTS) -> DemoPush:
    """The demo's push for plans ``plan_a`` (g_A) and ``plan_e`` (g_E) on ``robot`` (module
    docstring): the direction of the largest gap s*_E − s*_A at ``peak_time_s``."""
    def gap(u: np.ndarray) -> np.ndarray:
        a = static_directional_margins(robot, plan_a, peak_time_s, u)
        e = static_directional_margins(robot, plan_e, peak_time_s, u)
        return np.where(np.isfinite(a) & np.isfinite(e), e - a, -np.inf)

    lattice = fibonacci_directions(lattice_points)
    values = gap(lattice)
    if not np.isfinite(values).any():
        raise RfpSimError("both plans' residual polytopes are unbounded along every direction "
                          "at the push time; no push separates them")
    best = lattice[int(np.argmax(values))]
    start = np.array([np.arctan2(best[1], best[0]), np.arcsin(np.clip(best[2], -1.0, 1.0))])
    found = minimize(lambda x: -float(gap(_unit_from_angles(x)[None])[0]), start,
                     method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-6})
    u = _unit_from_angles(found.x) if -found.fun > values.max() else best
    a = float(static_directional_margins(robot, plan_a, peak_time_s, u[None])[0])
    e = float(static_directional_margins(robot, plan_e, peak_time_s, u[None])[0])
    return DemoPush(u / np.linalg.norm(u), float(peak_time_s), a, e)
